#!/usr/bin/env python3
"""Error and local wander of pose files against a pipesim run's truth (docs/rfid-localisation.md#smoother).

  tests/bench/pose_wander.py <deployment> <poses.csv> [more poses.csv ...]

For each pose file: the error e = pose (interpolated at truth/pose.csv's times, inside the file's
time span) - true chainage; prints MAE, RMS, max |e| and the wander: RMS of e(c + L) - e(c) over
true chainage c for lags L = 0.25 m and 1 m (what align-scans' per-window registration cannot
follow). Standard library only.
"""
import bisect
import csv
import math
import sys


def read(path, cols):
    with open(path) as f:
        r = csv.DictReader(f)
        return [tuple(float(row[c]) for c in cols) for row in r]


def interp(ts, xs, t):
    i = bisect.bisect_left(ts, t)
    if i <= 0:
        return xs[0]
    if i >= len(ts):
        return xs[-1]
    f = (t - ts[i - 1]) / (ts[i] - ts[i - 1]) if ts[i] > ts[i - 1] else 0.0
    return xs[i - 1] + f * (xs[i] - xs[i - 1])


def stats(dep, pose_path):
    truth = read(dep + "/truth/pose.csv", ["t_s", "chainage_m"])
    est = read(pose_path, ["t_s", "chainage_m"])
    ts = [p[0] for p in est]
    xs = [p[1] for p in est]
    rows = [(t, c, interp(ts, xs, t) - c) for t, c in truth if ts[0] <= t <= ts[-1]]
    e = [r[2] for r in rows]
    out = {
        "n": len(e),
        "mae_mm": 1e3 * sum(abs(v) for v in e) / len(e),
        "rms_mm": 1e3 * math.sqrt(sum(v * v for v in e) / len(e)),
        "max_mm": 1e3 * max(abs(v) for v in e),
        "mean_mm": 1e3 * sum(e) / len(e),
    }
    # Wander over true travel (robust to idle periods and either direction).
    travel = [0.0]
    for k in range(1, len(rows)):
        travel.append(travel[-1] + abs(rows[k][1] - rows[k - 1][1]))
    for lag in (0.25, 1.0):
        d, j = [], 0
        for i in range(len(rows)):
            while j < len(rows) and travel[j] < travel[i] + lag:
                j += 1
            if j >= len(rows):
                break
            d.append(e[j] - e[i])
        out["wander_%gm_mm" % lag] = 1e3 * math.sqrt(sum(v * v for v in d) / len(d)) if d else float("nan")
    return out


def main():
    if len(sys.argv) < 3:
        print(__doc__)
        return 2
    dep = sys.argv[1]
    for p in sys.argv[2:]:
        s = stats(dep, p)
        print("%s: MAE %.2f mm, RMS %.2f mm, max %.1f mm, mean %.2f mm, wander 0.25 m %.2f mm, 1 m %.2f mm (%d rows)" % (
            p, s["mae_mm"], s["rms_mm"], s["max_mm"], s["mean_mm"], s["wander_0.25m_mm"], s["wander_1m_mm"], s["n"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
