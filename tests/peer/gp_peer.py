#!/usr/bin/python3
"""Peer check of pipescan's GP (libcore rfid/gp.hpp) against scikit-learn.

  gp_peer.py check <model.json> <predictions.csv> [--rtol 1e-6]
      For every channel of a gptrain model file: rebuild scikit-learn's
      GaussianProcessRegressor(ConstantKernel(sf^2) * RBF(l) + WhiteKernel(sn^2), optimizer=None)
      on the same training points (y - mean_dbm; a point averaging c reads gets alpha =
      sn^2 (1/c - 1) on the diagonal, so its noise is sn^2/c as in pipescan) and compare
        - the log marginal likelihood with the model file's "lml",
        - the predictive mean and variance (incl. the noise) with predictions.csv
          (columns channel,x_m,mean_dbm,var_db2 written by pipescan's exact Gp::predict).
      Exit 0 when all agree to --rtol (relative), 1 otherwise, 77 when sklearn is missing.

  gp_peer.py bench <model.json> [--channels N]
      Times scikit-learn fitting the same channels with its own optimiser (L-BFGS-B, 2 restarts)
      and prints CPU seconds (for docs/benchmarks.md).
"""
import json
import sys
import time

try:
    import numpy as np
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import ConstantKernel, RBF, WhiteKernel
except ImportError as e:  # the CTest skips
    print("gp_peer: scikit-learn/numpy not available (%s): skipped" % e)
    sys.exit(77)


def channel_data(ch):
    r = ch["rssi"]
    x = np.asarray(r["x_m"], float).reshape(-1, 1)
    y = np.asarray(r["y_dbm"], float) - r["mean_dbm"]
    c = np.asarray(r["count"], float)
    return x, y, c, r


def fixed_gpr(ch):
    x, y, c, r = channel_data(ch)
    sn2 = r["sigma_n_db"] ** 2
    kernel = (ConstantKernel(r["sigma_f_db"] ** 2, "fixed") * RBF(r["length_m"], "fixed")
              + WhiteKernel(sn2, "fixed"))
    gpr = GaussianProcessRegressor(kernel=kernel, alpha=sn2 * (1.0 / c - 1.0), optimizer=None,
                                   normalize_y=False)
    gpr.fit(x, y)
    return gpr


def rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


def check(model_path, pred_path, rtol):
    model = json.load(open(model_path))
    chans = model["channels"]
    preds = {}
    with open(pred_path) as f:
        header = f.readline().strip().split(",")
        assert header == ["channel", "x_m", "mean_dbm", "var_db2"], header
        for line in f:
            c, x, m, v = line.strip().split(",")
            preds.setdefault(int(c), []).append((float(x), float(m), float(v)))
    worst = {"lml": 0.0, "mean": 0.0, "var": 0.0}
    for i, ch in enumerate(chans):
        gpr = fixed_gpr(ch)
        worst["lml"] = max(worst["lml"], rel(ch["rssi"]["lml"], gpr.log_marginal_likelihood_value_))
        if i in preds:
            p = np.asarray(preds[i])
            mean, std = gpr.predict(p[:, :1], return_std=True)
            mean = mean + ch["rssi"]["mean_dbm"]
            worst["mean"] = max(worst["mean"], float(np.max(np.abs(p[:, 1] - mean) / np.abs(mean))))
            worst["var"] = max(worst["var"], float(np.max(np.abs(p[:, 2] - std ** 2) / std ** 2)))
    ok = all(v <= rtol for v in worst.values())
    print("gp_peer: %d channels, %d with predictions; worst relative difference: LML %.2e, mean %.2e, "
          "variance %.2e (tolerance %.0e): %s" % (len(chans), len(preds), worst["lml"], worst["mean"],
                                                   worst["var"], rtol, "ok" if ok else "MISMATCH"))
    return 0 if ok else 1


def bench(model_path, n_channels):
    model = json.load(open(model_path))
    chans = model["channels"][:n_channels] if n_channels > 0 else model["channels"]
    t0 = time.process_time()
    for ch in chans:
        x, y, c, r = channel_data(ch)
        sd = float(np.std(y))
        kernel = ConstantKernel(sd ** 2) * RBF(0.1) + WhiteKernel((sd / 3) ** 2)
        gpr = GaussianProcessRegressor(kernel=kernel, alpha=1e-10, n_restarts_optimizer=2, random_state=0)
        gpr.fit(x, y)
    dt = time.process_time() - t0
    n = sum(len(ch["rssi"]["x_m"]) for ch in chans)
    print("gp_peer bench: sklearn fitted %d channels (%d points) in %.2f s CPU" % (len(chans), n, dt))
    return 0


def main(argv):
    if len(argv) >= 4 and argv[1] == "check":
        rtol = float(argv[argv.index("--rtol") + 1]) if "--rtol" in argv else 1e-6
        return check(argv[2], argv[3], rtol)
    if len(argv) >= 3 and argv[1] == "bench":
        n = int(argv[argv.index("--channels") + 1]) if "--channels" in argv else 0
        return bench(argv[2], n)
    print(__doc__)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv))
