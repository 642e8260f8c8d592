#include "pipescan/rfid/slam.hpp"

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <cmath>
#include <map>
#include <numeric>
#include <random>
#include <set>
#include <thread>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/deploy/poses.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/rfid/gp_model.hpp"
#include "pipescan/rfid/slam_lab_model.hpp"

namespace pipescan::rfid {

void SlamOptions::register_options(cli::OptionSet& set) {
  set.add("keyframe-s", keyframe_s, "s", "pose variables (and output poses) every this many seconds", 0.01, 60.0);
  set.add("window-m", window_m, "m", "NCC window: this much travel of one (EPC, antenna)'s reads", 0.1, 20.0);
  set.add("window-step-m", window_step_m, "m", "NCC windows start this far apart along the travel", 0.05, 20.0);
  set.add("min-window-reads", min_window_reads, "reads", "windows with fewer reads are not matched", 3, 100000);
  set.add("ncc-step-m", ncc_step_m, "m", "offset grid of the NCC search (the peak is refined by a parabola)", 0.001, 0.5);
  set.add("min-ncc", min_ncc, "", "threshold on the normalised cross-correlation gamma (eq. 4.8)", -1.0, 1.0);
  set.add("min-confidence", min_confidence, "1/dB^4",
          "threshold on the confidence epsilon = ((1 + gamma) eta)^2, eta = 1 / mean squared misfit (eq. 4.9-4.10)", 0.0,
          1e9);
  set.add("min-ncc-margin", min_ncc_margin, "",
          "global search: the best gamma must beat the best other peak (> 0.2 m away) by this", 0.0, 2.0);
  set.add("detrend", detrend, "",
          "1: remove each window's linear trend (the attenuation, which differs between pipes and runs) before the "
          "NCC; 0: mean only, as the thesis",
          0, 1);
  set.add("stretch-std", stretch_std, "",
          "prior std of the field-to-lab signature stretch (one per run, around 1; 0: fixed at 1)", 0.0, 1.0);
  set.add("match-std-m", match_std_m, "m",
          "std of a match with gamma 0.9 and 1.5 dB rms misfit; variance scales as 1 / ((1 + gamma) eta)", 1e-4, 10.0);
  set.add("floor-dbm", floor_dbm, "dBm", "received and model signals are clipped to this (reads are censored)", -200.0,
          0.0);
  set.add("max-offset-m", max_offset_m, "m",
          "matches whose window centre is farther than this from the tag are dropped (far signals are weak and pull "
          "toward the tag)",
          0.1, 100.0);
  set.add("search-m", search_m, "m", "after the first solve, NCC searches +- this around the current estimate", 0.01,
          100.0);
  set.add("iterations", iterations, "", "match-and-solve rounds (the first searches each signature whole)", 1, 20);
  set.add("phase-iterations", phase_iterations, "",
          "then this many rounds matching the phase (carrier-aware, from a model with a phase map, e.g. gptrain's) "
          "around the solution; windows without a phase match keep their RSSI match",
          0, 20);
  set.add("phase-stretch-std", phase_stretch_std, "",
          "in the phase rounds: prior std of the field-to-lab pattern stretch (one per run; 0: fixed)", 0.0, 1.0);
  set.add("phase-max-offset-m", phase_max_offset_m, "m",
          "phase matches whose window centre is farther than this from the tag are dropped (the phase stays sharp far "
          "from the tag, unlike the RSSI)",
          0.1, 100.0);
  set.add("phase-search-m", phase_search_m, "m",
          "phase rounds search +- this around the current estimate (the phase wraps every ~21 cm)", 0.005, 1.0);
  set.add("phase-tag-search-m", phase_tag_search_m, "m",
          "phase rounds first align each tag's reads as a whole within +- this of the current map (the reads near the "
          "tag, where the phase turns, tell the wraps apart; 0: off)",
          0.0, 2.0);
  set.add("phase-step-m", phase_step_m, "m", "offset grid of the phase search (refined by a parabola)", 0.0005, 0.1);
  set.add("min-phase-coherence", min_phase_coherence, "",
          "a phase match needs this mean cos(measured - predicted phase) at its peak", -1.0, 1.0);
  set.add("phase-match-std-m", phase_match_std_m, "m",
          "std of a phase match with coherence 0.8; variance scales as (1 - coherence) / 0.2", 1e-5, 1.0);
  set.add("start-std-m", start_std_m, "m", "std of the prior on the start chainage of deployment.yml", 1e-4, 1e6);
  set.add("motion-std-m", motion_std_m, "m/sqrt(m)", "commanded-speed motion noise per sqrt(m) of travel", 1e-6, 1.0);
  set.add("accel-mps2", accel_mps2, "m/s^2", "speed steps are followed at about this rate (extra motion noise there)",
          0.001, 100.0);
  set.add("scale-prior-std", scale_prior_std, "", "odometry scale (wheel radius, slip) prior std around 1", 1e-6, 1.0);
  set.add("scale-walk-std", scale_walk_std, "", "std of the scale change from one segment to the next", 1e-6, 1.0);
  set.add("scale-segment-m", scale_segment_m, "m", "travel per odometry scale variable", 0.1, 1e6);
  set.flag("encoder", encoder, "also use odometry/encoder.csv increments (own scale variables)");
  set.add("encoder-std-m", encoder_std_m, "m/sqrt(m)", "encoder increment noise per sqrt(m) of travel", 1e-6, 1.0);
  set.add("tag-prior", tag_prior, "",
          "tag position priors: auto (rfid/tags.csv when present, e.g. planned positions), none, or a file "
          "epc,chainage_m[,std_m] (a previous rfidslam map)");
  set.add("tag-prior-std-m", tag_prior_std_m, "m", "std of a prior tag position that has no std_m column", 1e-4, 1e6);
  set.add("loss", loss, "", "robust loss on the matching factors: cauchy, huber or none");
  set.add("loss-scale", loss_scale, "sigma", "robust loss scale in match standard deviations", 0.01, 1000.0);
  set.add("false-matches", false_matches, "", "robustness tests: inject this many random high-confidence matches", 0,
          1000000);
  set.add("false-match-seed", false_match_seed, "", "seed of the injected false matches", 0L, 1000000000L);
  set.add("max-gap-m", max_gap_m, "m", "warn when no match covers this much travel", 0.1, 1e6);
  set.add("min-match-rate", min_match_rate, "",
          "error when fewer windows than this fraction match (the lab model does not fit the run)", 0.0, 1.0);
  set.add("max-outlier-frac", max_outlier_frac, "",
          "error when more of the matches than this fraction disagree with the solution (> 3 std): a wrong map, e.g. "
          "the robot facing the other way than in the lab run (1: never)",
          0.0, 1.0);
  set.add("handover-model", handover_model, "",
          "also write the lab model (a gptrain model file) moved onto the solved tag map: pflocalise's model for later "
          "runs of this pipe (known terrain)");
  set.add("threads", threads, "", "solver threads", 1, 64);
  set.flag("no-std", no_std, "skip the covariance (std_m written as 0)");
  set.add("matches", matches_csv, "",
          "also write every signal match to this CSV (t_s,epc,antenna,offset_m,ncc,eta,confidence,std_m,reads,"
          "residual_m,outlier,injected,phase)");
}

namespace {

using Clock = std::chrono::steady_clock;
double secs(Clock::time_point a) { return std::chrono::duration<double>(Clock::now() - a).count(); }

// Signed and absolute commanded travel as functions of time (cmd is a step function).
struct CmdTrack {
  std::vector<double> t, v, D, P;  // D(t_i) signed, P(t_i) path length
  explicit CmdTrack(const std::vector<deploy::SpeedCmd>& cmd) {
    double d = 0, p = 0;
    for (size_t i = 0; i < cmd.size(); ++i) {
      if (i > 0) {
        const double dt = cmd[i].t_s - cmd[i - 1].t_s;
        d += cmd[i - 1].speed_mps * dt;
        p += std::abs(cmd[i - 1].speed_mps) * dt;
      }
      t.push_back(cmd[i].t_s);
      v.push_back(cmd[i].speed_mps);
      D.push_back(d);
      P.push_back(p);
    }
  }
  // The step function holds v[i] on [t_i, t_{i+1}); before the first sample the robot stands.
  void at(double tq, double& d, double& p) const {
    if (tq <= t.front()) {
      d = 0, p = 0;
      return;
    }
    size_t i = size_t(std::upper_bound(t.begin(), t.end(), tq) - t.begin()) - 1;
    const double dt = tq - t[i];
    const double vi = i + 1 < t.size() ? v[i] : 0.0;  // after the last sample: stopped
    d = D[i] + vi * dt;
    p = P[i] + std::abs(vi) * dt;
  }
};

// A channel's signature against the robot-frame offset from the tag, clipped to the floor.
struct Signature {
  double lo = 0, step = 0.005;
  std::vector<double> v;
  double hi() const { return lo + double(v.size() - 1) * step; }
  double at(double o, double floor) const {
    const double u = (o - lo) / step;
    if (!(u >= 0 && u <= double(v.size() - 1))) return floor;
    const size_t i = std::min(size_t(u), v.size() - 2);
    const double f = u - double(i);
    return v[i] * (1 - f) + v[i + 1] * f;
  }
};

Signature make_signature(const SignalModel& m, int ch, int lab_direction, double floor) {
  Signature s;
  const auto [lo, hi] = m.support_m(ch);
  const double tag = m.tag_chainage_m(ch);
  if (!std::isfinite(tag) || !(hi > lo)) return s;
  // offset o = lab_direction * (x - tag)  ->  x = tag + lab_direction * o
  const double o1 = lab_direction * (lo - tag), o2 = lab_direction * (hi - tag);
  s.lo = std::min(o1, o2);
  const size_t n = size_t(std::floor((std::max(o1, o2) - s.lo) / s.step)) + 1;
  if (n < 3) return s;
  s.v.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const double o = s.lo + double(i) * s.step;
    const SignalPrediction p = m.predict(ch, tag + lab_direction * o, 0);
    s.v[i] = p.in_support ? std::max(p.rssi_mean_dbm, floor) : floor;
  }
  return s;
}

struct Channel {
  int tag = -1, antenna = 0, model_ch = -1;
  std::vector<double> t, rssi, phase, freq;  // freq_khz 0 when unknown
};

struct Window {
  int channel = -1;
  size_t k0 = 0, k1 = 0;  // reads [k0, k1)
  double t_c = 0;
};

// Keyframe interpolation: x(t) = (1 - w) x_j + w x_{j+1}.
struct Keyframes {
  double t0 = 0, dt = 0.25;
  size_t n = 0;
  void locate(double t, size_t& j, double& w) const {
    double u = (t - t0) / dt;
    u = std::clamp(u, 0.0, double(n - 1));
    j = std::min(size_t(u), n - 2);
    w = u - double(j);
  }
  double time(size_t j) const { return t0 + double(j) * dt; }
};

struct NccResult {
  bool ok = false;
  double tau = 0, gamma = -2, eta = 0, margin = 0;
};

// Normalised cross-correlation of reads r_k (at robot-frame offsets tau + rel_k) with the
// signature, for tau on a grid in [a, b]; parabola through the peak.
NccResult ncc_search(const Signature& sig, const std::vector<double>& r, const std::vector<double>& rel, double a,
                     double b, double step, double floor, bool want_margin, bool detrend) {
  NccResult out;
  const size_t n = r.size();
  if (sig.v.size() < 3 || n < 3 || !(b >= a)) return out;
  // Received signal, mean-removed and (detrend) with its linear trend along the window removed:
  // the trend is the attenuation, which differs between pipes and runs (water level), and
  // matching it pulls the peak toward the tag; the ripple is what identifies the position.
  double rm = 0, pm = 0;
  for (size_t k = 0; k < n; ++k) rm += r[k], pm += rel[k];
  rm /= double(n);
  pm /= double(n);
  double spp = 0, srp = 0;
  for (size_t k = 0; k < n; ++k) spp += (rel[k] - pm) * (rel[k] - pm), srp += (r[k] - rm) * (rel[k] - pm);
  detrend = detrend && spp > 1e-6;
  const double br = detrend ? srp / spp : 0.0;
  std::vector<double> rd(n), pc(n);
  double srr = 0;
  for (size_t k = 0; k < n; ++k) {
    pc[k] = rel[k] - pm;
    rd[k] = r[k] - rm - br * pc[k];
    srr += rd[k] * rd[k];
  }
  if (srr <= 1e-9) return out;
  // Correlation of rd with the model values v at shift tau (v's own mean and trend projected out).
  auto corr = [&](double tau, double* misfit) {
    double sm = 0, smm = 0, srm = 0, smp = 0;
    for (size_t k = 0; k < n; ++k) {
      const double v = sig.at(tau + rel[k], floor);
      sm += v;
      smm += v * v;
      srm += rd[k] * v;
      smp += v * pc[k];
    }
    const double vm = sm / double(n);
    double svv = smm - double(n) * vm * vm;
    if (detrend) svv -= smp * smp / spp;
    if (svv <= 1e-9) return -2.0;
    if (misfit) {  // eta's mean squared misfit of the two cleaned signals
      const double bv = detrend ? smp / spp : 0.0;
      double e2 = 0;
      for (size_t k = 0; k < n; ++k) {
        const double e = rd[k] - (sig.at(tau + rel[k], floor) - vm - bv * pc[k]);
        e2 += e * e;
      }
      *misfit = e2 / double(n);
    }
    return srm / std::sqrt(srr * svv);
  };
  const size_t m = size_t(std::floor((b - a) / step)) + 1;
  std::vector<double> g(m, -2.0);
  for (size_t i = 0; i < m; ++i) g[i] = corr(a + double(i) * step, nullptr);
  const size_t ib = size_t(std::max_element(g.begin(), g.end()) - g.begin());
  if (g[ib] <= -1.5) return out;
  double tau = a + double(ib) * step;
  if (ib > 0 && ib + 1 < m && g[ib - 1] > -1.5 && g[ib + 1] > -1.5) {
    const double den = g[ib - 1] - 2 * g[ib] + g[ib + 1];
    if (den < 0) tau += step * std::clamp(0.5 * (g[ib - 1] - g[ib + 1]) / den, -0.5, 0.5);
  }
  if (want_margin) {
    double other = -2;
    for (size_t i = 0; i < m; ++i)
      if (std::abs(double(i) - double(ib)) * step > 0.2) other = std::max(other, g[i]);
    out.margin = other > -1.5 ? g[ib] - other : 2.0;
  }
  // eta (eq. 4.9) per read on the cleaned signals: a lab-to-field level offset is no misfit.
  double msd = 0;
  const double gamma = corr(tau, &msd);
  if (gamma <= -1.5) return out;
  out.ok = true;
  out.tau = tau;
  out.gamma = std::max(gamma, g[ib]);
  out.eta = 1.0 / std::max(msd, 1e-4);
  return out;
}

// Phase match of one window: the mean cos of (measured - predicted phase) over the reads with a
// phase prediction, for the offset tau on a grid in [a, b] (the model's phase at the read's own
// carrier: it hops over 50 channels). The phase advances ~2 beta = 30 rad/m, so the peak is sharp
// (a 1 cm shift costs 0.3 rad) but repeats every ~21 cm: the search stays within half a wrap of
// the RSSI solution.
struct PhaseResult {
  bool ok = false;
  double tau = 0, coherence = -2;
  int reads = 0;
};
PhaseResult phase_search(const SignalModel& m, int ch, double lab_tag, int lab_dir, const double* phase,
                         const double* freq, const std::vector<double>& rel, double a, double b, double step) {
  PhaseResult out;
  const size_t n = rel.size();
  if (n < 3 || !(b >= a)) return out;
  const size_t g_n = size_t(std::floor((b - a) / step)) + 1;
  std::vector<double> g(g_n, -2.0);
  std::vector<int> cnt(g_n, 0);
  for (size_t i = 0; i < g_n; ++i) {
    const double tau = a + double(i) * step;
    double s = 0;
    int c = 0;
    for (size_t k = 0; k < n; ++k) {
      if (freq[k] <= 0) continue;
      const SignalPrediction p = m.predict(ch, lab_tag + lab_dir * (tau + rel[k]), freq[k]);
      if (!p.in_support || !p.has_phase) continue;
      s += std::cos(phase[k] - p.phase_mean_rad);
      ++c;
    }
    // Half the window's reads must have a prediction: the score is compared across shifts.
    if (2 * size_t(c) >= n) g[i] = s / double(c);
    cnt[i] = c;
  }
  const size_t ib = size_t(std::max_element(g.begin(), g.end()) - g.begin());
  if (g[ib] <= -1.5) return out;
  double tau = a + double(ib) * step;
  // A peak on the search edge is not a peak (the true one lies outside, or there is none).
  if (ib == 0 || ib + 1 == g_n || g[ib - 1] <= -1.5 || g[ib + 1] <= -1.5) return out;
  const double den = g[ib - 1] - 2 * g[ib] + g[ib + 1];
  if (den < 0) tau += step * std::clamp(0.5 * (g[ib - 1] - g[ib + 1]) / den, -0.5, 0.5);
  out.ok = true;
  out.tau = tau;
  out.coherence = g[ib];
  out.reads = cnt[ib];
  return out;
}

// ---- Ceres factors (all linear except the odometry scale product)
struct PriorCost {
  double mean, inv_std;
  template <class T>
  bool operator()(const T* x, T* r) const {
    r[0] = (x[0] - mean) * inv_std;
    return true;
  }
};
struct DiffCost {  // (a - b) / std
  double inv_std;
  template <class T>
  bool operator()(const T* a, const T* b, T* r) const {
    r[0] = (a[0] - b[0]) * inv_std;
    return true;
  }
};
struct MotionCost {  // x1 - x0 = direction * k * dD
  double dd, inv_std;
  template <class T>
  bool operator()(const T* x0, const T* x1, const T* k, T* r) const {
    r[0] = (x1[0] - x0[0] - k[0] * dd) * inv_std;
    return true;
  }
};
struct MatchCost {  // direction * ((1 - w) x0 + w x1 - tag) = stretch * offset   (eq. 4.11-4.12)
  double w, dir, offset, inv_std;
  template <class T>
  bool operator()(const T* x0, const T* x1, const T* tag, const T* stretch, T* r) const {
    r[0] = (dir * ((1 - w) * x0[0] + w * x1[0] - tag[0]) - stretch[0] * offset) * inv_std;
    return true;
  }
};

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

std::vector<SlamTagPrior> read_tag_priors(const std::string& path, double default_std_m) {
  io::CsvReader r(path, {"epc", "chainage_m"});
  const int c_std = r.column_index("std_m");
  std::vector<SlamTagPrior> out;
  std::set<std::string> seen;
  while (r.next()) {
    SlamTagPrior p;
    p.epc = std::string(r.str(0));
    std::transform(p.epc.begin(), p.epc.end(), p.epc.begin(), ::toupper);
    p.chainage_m = r.number(1);
    p.std_m = c_std >= 0 ? r.number(size_t(c_std)) : 0.0;
    if (c_std >= 0 && !(p.std_m >= 0)) r.fail(size_t(c_std), "expected std_m >= 0");
    if (p.std_m <= 0) p.std_m = default_std_m;
    if (!seen.insert(p.epc).second) r.fail(0, "EPC " + p.epc + " is listed twice");
    out.push_back(p);
  }
  return out;
}

SlamResult run_slam(const SlamInput& in, const SignalModel& model, const SlamOptions& opt) {
  const auto t_start = Clock::now();
  SlamResult res;
  const int dir = in.meta.direction >= 0 ? 1 : -1;
  if (in.cmd.size() < 2) throw DataError("odometry/cmd.csv", "needs at least 2 rows (the commanded speed is the motion model)");
  if (opt.encoder && in.encoder.size() < 2) throw DataError("odometry/encoder.csv", "needs at least 2 rows for --encoder");
  if (opt.window_step_m > opt.window_m) throw UsageError("--window-step-m must not exceed --window-m");
  if (opt.loss != "cauchy" && opt.loss != "huber" && opt.loss != "none")
    throw UsageError("--loss: expected cauchy, huber or none, got '" + opt.loss + "'");
  const CmdTrack cmd(in.cmd);

  // The lab's direction: a lab run drives its deployment direction; SignalModel gives the tag's
  // lab chainage, and the signature is taken in the robot frame (offset ahead of the tag > 0).
  const int lab_dir = 1;

  // ---- channels and tags
  std::map<std::string, int> tag_of;
  std::map<std::pair<int, int>, int> chan_of;  // (model channel) -> our channel
  std::vector<Channel> chans;
  std::set<std::string> unknown_epcs;
  size_t reads_used = 0;
  for (const auto& r : in.reads) {
    const int mc = model.channel(r.epc, r.antenna);
    if (mc < 0) {
      unknown_epcs.insert(r.epc);
      continue;
    }
    auto [it, added] = tag_of.emplace(r.epc, int(res.all_epcs.size()));
    if (added) res.all_epcs.push_back(r.epc);
    auto [ic, cadd] = chan_of.emplace(std::make_pair(mc, 0), int(chans.size()));
    if (cadd) {
      Channel c;
      c.tag = it->second;
      c.antenna = r.antenna;
      c.model_ch = mc;
      chans.push_back(c);
    }
    chans[size_t(ic->second)].t.push_back(r.t_s);
    chans[size_t(ic->second)].rssi.push_back(std::max(r.rssi_dbm, opt.floor_dbm));
    chans[size_t(ic->second)].phase.push_back(r.phase_rad);
    chans[size_t(ic->second)].freq.push_back(std::isfinite(r.freq_khz) ? r.freq_khz : 0.0);
    ++reads_used;
  }
  // EPCs the model knows for another antenna only are unknown channels, not unknown tags.
  for (const auto& e : res.all_epcs) unknown_epcs.erase(e);
  if (chans.empty())
    throw DataError(in.reads_path, "none of the " + std::to_string(unknown_epcs.size()) +
                                       " EPCs read is in the lab model: nothing to match (a lab model of other tags?)");
  for (const auto& r : in.reads)
    if (tag_of.count(r.epc) && model.channel(r.epc, r.antenna) < 0) unknown_epcs.erase(r.epc);
  std::vector<std::vector<size_t>> chans_of_tag(res.all_epcs.size());
  for (size_t c = 0; c < chans.size(); ++c) chans_of_tag[size_t(chans[c].tag)].push_back(c);
  std::vector<Signature> sigs(chans.size());
  for (size_t c = 0; c < chans.size(); ++c) sigs[c] = make_signature(model, chans[c].model_ch, lab_dir, opt.floor_dbm);
  const int n_tags = int(res.all_epcs.size());
  // Phase rounds need a model with a phase map (gptrain's; the kernel lab model has none).
  bool model_phase = false;
  for (size_t c = 0; c < chans.size() && !model_phase; ++c) {
    const double lt = model.tag_chainage_m(chans[c].model_ch);
    for (size_t k = 0; k < chans[c].t.size() && !model_phase; k += std::max<size_t>(1, chans[c].t.size() / 20))
      if (chans[c].freq[k] > 0 && std::isfinite(lt))
        for (double o = -1; o <= 1 && !model_phase; o += 0.1)
          model_phase = model.predict(chans[c].model_ch, lt + o, chans[c].freq[k]).has_phase;
  }
  const int phase_rounds = model_phase ? opt.phase_iterations : 0;
  if (!model_phase && opt.phase_iterations > 0)
    log::info("the lab model has no phase map (or the reads no carrier): RSSI matching only");

  // ---- keyframes over the run
  double t0 = in.cmd.front().t_s, t1 = in.cmd.back().t_s;
  if (!in.reads.empty()) {
    t0 = std::min(t0, in.reads.front().t_s);
    t1 = std::max(t1, in.reads.back().t_s);
  }
  Keyframes kf;
  kf.t0 = t0;
  kf.dt = opt.keyframe_s;
  kf.n = std::max<size_t>(2, size_t(std::ceil((t1 - t0) / opt.keyframe_s - 1e-9)) + 1);
  std::vector<double> Dk(kf.n), Pk(kf.n), Ek(kf.n, 0);
  for (size_t j = 0; j < kf.n; ++j) cmd.at(kf.time(j), Dk[j], Pk[j]);
  if (opt.encoder)
    for (size_t j = 0; j < kf.n; ++j) Ek[j] = deploy::distance_at(in.encoder, kf.time(j));
  auto path_at = [&](double t) {
    double d, p;
    cmd.at(t, d, p);
    return p;
  };
  const double travel_m = Pk.back();
  if (!(travel_m > 0)) throw DataError("odometry/cmd.csv", "the commanded speed is zero throughout: no travel to localise");

  // Odometry scale segments by path length.
  std::vector<int> seg(kf.n - 1);
  for (size_t j = 0; j + 1 < kf.n; ++j) seg[j] = int(std::floor(Pk[j] / opt.scale_segment_m));
  const int n_seg = seg.back() + 1;

  // Extra motion noise where the speed steps (the robot follows at ~accel).
  std::vector<double> acc_var(kf.n - 1, 0.0);
  for (size_t i = 1; i < cmd.t.size(); ++i) {
    const double dv = std::abs(cmd.v[i] - cmd.v[i - 1]);
    if (dv <= 0) continue;
    const double ramp = dv / opt.accel_mps2;
    size_t j0, j1;
    double w;
    kf.locate(cmd.t[i], j0, w);
    kf.locate(cmd.t[i] + ramp + opt.keyframe_s, j1, w);
    for (size_t j = j0; j <= j1 && j + 1 < kf.n; ++j) acc_var[j] += std::pow(0.5 * dv * opt.keyframe_s, 2) + 1e-8;
  }

  // ---- windows
  std::vector<Window> wins;
  for (size_t c = 0; c < chans.size(); ++c) {
    const Channel& ch = chans[c];
    std::vector<double> P(ch.t.size());
    for (size_t k = 0; k < ch.t.size(); ++k) P[k] = path_at(ch.t[k]);
    if (P.empty()) continue;
    size_t k0 = 0;
    for (double a = P.front(); a <= P.back(); a += opt.window_step_m) {
      while (k0 < P.size() && P[k0] < a) ++k0;
      size_t k1 = k0;
      while (k1 < P.size() && P[k1] <= a + opt.window_m) ++k1;
      if (int(k1 - k0) < opt.min_window_reads) continue;
      if (P[k1 - 1] - P[k0] < 0.6 * opt.window_m) continue;
      Window w;
      w.channel = int(c);
      w.k0 = k0;
      w.k1 = k1;
      w.t_c = ch.t[(k0 + k1) / 2];
      wins.push_back(w);
    }
  }
  if (wins.empty())
    throw DataError(in.reads_path, "no (EPC, antenna) has " + std::to_string(opt.min_window_reads) + " reads within " +
                                       io::format_double(opt.window_m) + " m of travel: nothing to match");

  // ---- state
  std::vector<double> x(kf.n), tag(size_t(n_tags), 0.0), kscale(size_t(n_seg), 1.0), kenc(size_t(n_seg), 1.0);
  std::vector<bool> tag_known(size_t(n_tags), false);
  // The field's signatures against the lab's: one stretch per run (the run's lining radius and
  // moisture move the modes' wavelengths; ~0.5 % between runs of one pipe). Field offset =
  // stretch * lab offset; the NCC works in lab units, the graph estimates the stretch.
  double stretch = 1.0;
  for (size_t j = 0; j < kf.n; ++j) x[j] = in.meta.start_chainage_m + dir * Dk[j];
  std::vector<const SlamTagPrior*> prior_of(size_t(n_tags), nullptr);
  for (const auto& p : in.tag_priors) {
    auto it = tag_of.find(p.epc);
    if (it != tag_of.end()) prior_of[size_t(it->second)] = &p;
  }
  auto x_at = [&](double t) {
    size_t j;
    double w;
    kf.locate(t, j, w);
    return (1 - w) * x[j] + w * x[j + 1];
  };

  // Injected false matches (fixed once): a random tag, time and offset within its signature.
  std::vector<SlamMatch> injected;
  {
    std::mt19937_64 rng(uint64_t(opt.false_match_seed) * 0x9E3779B97F4A7C15ull + 7);
    std::uniform_real_distribution<double> u(0, 1);
    for (int i = 0; i < opt.false_matches; ++i) {
      const size_t c = size_t(u(rng) * double(chans.size())) % chans.size();
      if (sigs[c].v.empty()) continue;
      SlamMatch m;
      m.tag = chans[c].tag;
      m.antenna = chans[c].antenna;
      m.t_s = t0 + u(rng) * (t1 - t0);
      m.offset_m = sigs[c].lo + u(rng) * (sigs[c].hi() - sigs[c].lo);
      m.injected = true;
      injected.push_back(m);
    }
  }

  std::vector<SlamMatch> matches;
  nlohmann::json iters = nlohmann::json::array();
  double ncc_s = 0, solve_s = 0;
  size_t first_accepted = 0;
  const double kRef = (1 + 0.9) / (1.5 * 1.5);  // (1 + gamma) eta of the reference match
  ceres::Solver::Summary last_summary;
  std::unique_ptr<ceres::Problem> problem;
  std::vector<ceres::ResidualBlockId> match_blocks;

  for (int it = 0; it < opt.iterations + phase_rounds; ++it) {
    const auto tn = Clock::now();
    matches.clear();
    size_t phase_matches = 0;
    size_t tried = 0, rejected_far = 0, rejected_ncc = 0, rejected_conf = 0, rejected_margin = 0;
    // The NCC of every window, in parallel (windows are independent; results by index, so the
    // output does not depend on the thread count).
    std::vector<NccResult> ncc(wins.size());
    std::vector<PhaseResult> ph(wins.size());
    // Phase rounds: each tag's reads as a whole against its phase pattern, for a common shift of
    // the tag within +- phase_tag_search_m. Far from the tag the phase only advances (any whole
    // wrap fits as well); near the tag it turns, which singles out one wrap. The windows then
    // search around the aligned tag.
    std::vector<double> tag_shift(size_t(n_tags), 0.0);
    if (it >= opt.iterations && opt.phase_tag_search_m > 0) {
      const size_t g_n = size_t(std::floor(2 * opt.phase_tag_search_m / opt.phase_step_m)) + 1;
      auto align = [&](size_t i0, size_t i1) {
        std::vector<double> S(g_n), C(g_n);
        for (size_t i = i0; i < i1; ++i) {
          if (!tag_known[i]) continue;
          std::fill(S.begin(), S.end(), 0.0);
          std::fill(C.begin(), C.end(), 0.0);
          for (size_t c : chans_of_tag[i]) {
            const Channel& ch = chans[c];
            const double lab_tag = model.tag_chainage_m(ch.model_ch);
            for (size_t k = 0; k < ch.t.size(); ++k) {
              if (ch.freq[k] <= 0) continue;
              const double o = dir * (x_at(ch.t[k]) - tag[i]) / stretch;
              if (std::abs(o) > opt.phase_max_offset_m + opt.phase_tag_search_m) continue;
              for (size_t g = 0; g < g_n; ++g) {
                const double d = -opt.phase_tag_search_m + double(g) * opt.phase_step_m;
                const SignalPrediction p = model.predict(ch.model_ch, lab_tag + lab_dir * (o + d), ch.freq[k]);
                if (!p.in_support || !p.has_phase) continue;
                S[g] += std::cos(ch.phase[k] - p.phase_mean_rad);
                C[g] += 1;
              }
            }
          }
          const double cmax = *std::max_element(C.begin(), C.end());
          if (cmax < 10) continue;
          double best = -2;
          for (size_t g = 0; g < g_n; ++g)
            if (C[g] >= 0.8 * cmax && S[g] / C[g] > best) {
              best = S[g] / C[g];
              tag_shift[i] = -opt.phase_tag_search_m + double(g) * opt.phase_step_m;
            }
        }
      };
      const size_t nt = std::max<size_t>(1, std::min<size_t>(size_t(opt.threads), size_t(n_tags)));
      std::vector<std::thread> pool;
      for (size_t i = 0; i < nt; ++i) pool.emplace_back(align, size_t(n_tags) * i / nt, size_t(n_tags) * (i + 1) / nt);
      for (auto& th : pool) th.join();
    }
    std::vector<char> global_of(wins.size(), 0);
    auto work = [&](size_t w0, size_t w1) {
      std::vector<double> r, rel;
      for (size_t wi = w0; wi < w1; ++wi) {
        const Window& w = wins[wi];
        const Channel& ch = chans[size_t(w.channel)];
        const Signature& sg = sigs[size_t(w.channel)];
        if (sg.v.size() < 3) continue;
        r.assign(ch.rssi.begin() + long(w.k0), ch.rssi.begin() + long(w.k1));
        rel.resize(r.size());
        const double xc = x_at(w.t_c);
        double rmin = 1e300, rmax = -1e300;
        for (size_t k = 0; k < r.size(); ++k) {
          rel[k] = dir * (x_at(ch.t[w.k0 + k]) - xc) / stretch;
          rmin = std::min(rmin, rel[k]);
          rmax = std::max(rmax, rel[k]);
        }
        const bool global = !(it > 0 && tag_known[size_t(ch.tag)]);
        global_of[wi] = global;
        double a = sg.lo - rmin, b = sg.hi() - rmax;
        if (!global) {
          const double pred = dir * (xc - tag[size_t(ch.tag)]) / stretch;
          a = std::max(a, pred - opt.search_m);
          b = std::min(b, pred + opt.search_m);
        }
        ncc[wi] = ncc_search(sg, r, rel, a, b, opt.ncc_step_m, opt.floor_dbm, global, opt.detrend);
        if (it >= opt.iterations && !global) {
          const double pred = dir * (xc - tag[size_t(ch.tag)]) / stretch + tag_shift[size_t(ch.tag)];
          const double lab_tag = model.tag_chainage_m(ch.model_ch);
          ph[wi] = phase_search(model, ch.model_ch, lab_tag, lab_dir, ch.phase.data() + w.k0, ch.freq.data() + w.k0,
                                rel, pred - opt.phase_search_m, pred + opt.phase_search_m, opt.phase_step_m);
        }
      }
    };
    {
      const size_t nt = std::max<size_t>(1, std::min<size_t>(size_t(opt.threads), wins.size()));
      std::vector<std::thread> pool;
      for (size_t i = 0; i < nt; ++i) pool.emplace_back(work, wins.size() * i / nt, wins.size() * (i + 1) / nt);
      for (auto& th : pool) th.join();
    }
    for (size_t wi = 0; wi < wins.size(); ++wi) {
      const Window& w = wins[wi];
      const Channel& ch = chans[size_t(w.channel)];
      if (sigs[size_t(w.channel)].v.size() < 3) continue;
      ++tried;
      const bool global = global_of[wi];
      const NccResult& nr = ncc[wi];
      if (ph[wi].ok && ph[wi].coherence >= opt.min_phase_coherence &&
          std::abs(ph[wi].tau) <= opt.phase_max_offset_m) {
        SlamMatch m;
        m.t_s = w.t_c;
        m.tag = ch.tag;
        m.antenna = ch.antenna;
        m.offset_m = ph[wi].tau;
        m.ncc = ph[wi].coherence;
        m.phase = true;
        m.reads = ph[wi].reads;
        m.std_m = opt.phase_match_std_m * std::sqrt(std::max(1 - ph[wi].coherence, 0.02) / 0.2);
        matches.push_back(m);
        ++phase_matches;
        continue;
      }
      if (!nr.ok || nr.gamma < opt.min_ncc) {
        ++rejected_ncc;
        continue;
      }
      const double eps = std::pow((1 + nr.gamma) * nr.eta, 2);
      if (eps < opt.min_confidence) {
        ++rejected_conf;
        continue;
      }
      if (std::abs(nr.tau) > opt.max_offset_m) {
        ++rejected_far;
        continue;
      }
      if (global && nr.margin < opt.min_ncc_margin) {
        ++rejected_margin;
        continue;
      }
      SlamMatch m;
      m.t_s = w.t_c;
      m.tag = ch.tag;
      m.antenna = ch.antenna;
      m.offset_m = nr.tau;
      m.ncc = nr.gamma;
      m.eta = nr.eta;
      m.confidence = eps;
      m.reads = int(w.k1 - w.k0);
      m.std_m = opt.match_std_m * std::sqrt(kRef / ((1 + nr.gamma) * nr.eta));
      matches.push_back(m);
    }
    ncc_s += secs(tn);
    if (it == 0) {
      first_accepted = matches.size();
      const double rate_all = tried ? double(matches.size() + rejected_far) / double(tried) : 0.0;
      if (matches.empty() || rate_all < opt.min_match_rate)
        throw DataError(in.reads_path,
                        "only " + std::to_string(matches.size()) + " of " + std::to_string(tried) +
                            " signal windows match the lab model (gamma >= --min-ncc " + io::format_double(opt.min_ncc) +
                            ", epsilon >= --min-confidence " + io::format_double(opt.min_confidence) +
                            "; --min-match-rate " + io::format_double(opt.min_match_rate) +
                            "): the lab model does not fit this run (other tags or robot, or the robot facing the "
                            "other way than in the lab run?)");
      // Tag initial values: the median of what the matches say.
      std::vector<std::vector<double>> say(static_cast<size_t>(n_tags));
      for (const auto& m : matches) say[size_t(m.tag)].push_back(x_at(m.t_s) - dir * m.offset_m);
      for (int i = 0; i < n_tags; ++i) {
        if (!say[size_t(i)].empty()) {
          tag[size_t(i)] = median(say[size_t(i)]);
          tag_known[size_t(i)] = true;
        } else if (prior_of[size_t(i)]) {
          tag[size_t(i)] = prior_of[size_t(i)]->chainage_m;
        }
      }
    }
    if (!injected.empty()) {
      double med_std = 0;
      {
        std::vector<double> s;
        for (const auto& m : matches) s.push_back(m.std_m);
        med_std = s.empty() ? opt.match_std_m : median(s);
      }
      for (SlamMatch m : injected) {
        m.std_m = med_std;
        m.ncc = 0.9;
        m.confidence = std::pow(kRef, 2);
        matches.push_back(m);
      }
    }

    // ---- graph
    const auto ts = Clock::now();
    problem = std::make_unique<ceres::Problem>();
    ceres::Problem& pb = *problem;
    pb.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorCost, 1, 1>(
                            new PriorCost{in.meta.start_chainage_m, 1.0 / opt.start_std_m}),
                        nullptr, &x[0]);
    for (size_t j = 0; j + 1 < kf.n; ++j) {
      const double dd = Dk[j + 1] - Dk[j];
      const double var = opt.motion_std_m * opt.motion_std_m * std::abs(Pk[j + 1] - Pk[j]) + acc_var[j] + 1e-10;
      pb.AddResidualBlock(new ceres::AutoDiffCostFunction<MotionCost, 1, 1, 1, 1>(
                              new MotionCost{dir * dd, 1.0 / std::sqrt(var)}),
                          nullptr, &x[j], &x[j + 1], &kscale[size_t(seg[j])]);
      if (opt.encoder) {
        const double de = Ek[j + 1] - Ek[j];
        const double ve = opt.encoder_std_m * opt.encoder_std_m * std::abs(de) + 1e-10;
        pb.AddResidualBlock(new ceres::AutoDiffCostFunction<MotionCost, 1, 1, 1, 1>(
                                new MotionCost{dir * de, 1.0 / std::sqrt(ve)}),
                            nullptr, &x[j], &x[j + 1], &kenc[size_t(seg[j])]);
      }
    }
    for (int s = 0; s < n_seg; ++s) {
      pb.AddResidualBlock(
          new ceres::AutoDiffCostFunction<PriorCost, 1, 1>(new PriorCost{1.0, 1.0 / opt.scale_prior_std}), nullptr,
          &kscale[size_t(s)]);
      if (s > 0)
        pb.AddResidualBlock(new ceres::AutoDiffCostFunction<DiffCost, 1, 1, 1>(new DiffCost{1.0 / opt.scale_walk_std}),
                            nullptr, &kscale[size_t(s)], &kscale[size_t(s - 1)]);
      if (opt.encoder) {
        pb.AddResidualBlock(
            new ceres::AutoDiffCostFunction<PriorCost, 1, 1>(new PriorCost{1.0, 1.0 / opt.scale_prior_std}), nullptr,
            &kenc[size_t(s)]);
        if (s > 0)
          pb.AddResidualBlock(
              new ceres::AutoDiffCostFunction<DiffCost, 1, 1, 1>(new DiffCost{1.0 / opt.scale_walk_std}), nullptr,
              &kenc[size_t(s)], &kenc[size_t(s - 1)]);
      }
    }
    // The phase resolves the pattern's scale (a 0.3 % stretch moves the phase 2 m from the tag
    // by 0.2 rad); the RSSI ripple hardly does. Without a stretch variable a stretched field
    // pattern scales the whole map, against the tag priors.
    const double stretch_std = it >= opt.iterations ? opt.phase_stretch_std : opt.stretch_std;
    if (stretch_std > 0)
      pb.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorCost, 1, 1>(new PriorCost{1.0, 1.0 / stretch_std}),
                          nullptr, &stretch);
    std::vector<bool> in_problem(size_t(n_tags), false);
    match_blocks.clear();
    for (const auto& m : matches) {
      size_t j;
      double w;
      kf.locate(m.t_s, j, w);
      ceres::LossFunction* loss = nullptr;
      if (opt.loss == "cauchy") loss = new ceres::CauchyLoss(opt.loss_scale);
      if (opt.loss == "huber") loss = new ceres::HuberLoss(opt.loss_scale);
      match_blocks.push_back(pb.AddResidualBlock(new ceres::AutoDiffCostFunction<MatchCost, 1, 1, 1, 1, 1>(new MatchCost{
                                                     w, double(dir), m.offset_m, 1.0 / m.std_m}),
                                                 loss, &x[j], &x[j + 1], &tag[size_t(m.tag)], &stretch));
      in_problem[size_t(m.tag)] = true;
    }
    for (int i = 0; i < n_tags; ++i)
      if (in_problem[size_t(i)] && prior_of[size_t(i)])
        pb.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorCost, 1, 1>(new PriorCost{
                                prior_of[size_t(i)]->chainage_m, 1.0 / prior_of[size_t(i)]->std_m}),
                            nullptr, &tag[size_t(i)]);
    if (stretch_std <= 0 && pb.HasParameterBlock(&stretch)) pb.SetParameterBlockConstant(&stretch);
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    so.num_threads = opt.threads;
    so.max_num_iterations = 100;
    so.function_tolerance = 1e-10;
    so.gradient_tolerance = 1e-12;
    so.parameter_tolerance = 1e-10;
    so.logging_type = ceres::SILENT;
    ceres::Solve(so, &pb, &last_summary);
    solve_s += secs(ts);
    if (!last_summary.IsSolutionUsable())
      throw DataError(in.reads_path, "the pose graph did not solve: " + last_summary.message);
    for (int i = 0; i < n_tags; ++i)
      if (in_problem[size_t(i)]) tag_known[size_t(i)] = true;
    iters.push_back({{"windows", tried},
                     {"phase_matches", phase_matches},
                     {"matches", matches.size() - injected.size()},
                     {"rejected_ncc", rejected_ncc},
                     {"rejected_confidence", rejected_conf},
                     {"rejected_margin", rejected_margin},
                     {"rejected_far", rejected_far},
                     {"cost", last_summary.final_cost},
                     {"solver_iterations", last_summary.iterations.size()}});
    log::debug("iteration " + std::to_string(it + 1) + ": " + std::to_string(matches.size()) + " matches of " +
               std::to_string(tried) + " windows, cost " + io::format_double(last_summary.final_cost));
  }

  // ---- residuals, inliers
  std::vector<int> inl(size_t(n_tags), 0);
  for (auto& m : matches) {
    m.residual_m = dir * (x_at(m.t_s) - tag[size_t(m.tag)]) - stretch * m.offset_m;
    m.outlier = std::abs(m.residual_m) > 3 * m.std_m;
    if (!m.outlier) ++inl[size_t(m.tag)];
  }

  {
    size_t real = 0, bad = 0;
    for (const auto& m : matches)
      if (!m.injected) ++real, bad += m.outlier;
    if (real > 0 && double(bad) > opt.max_outlier_frac * double(real))
      throw DataError(in.reads_path,
                      std::to_string(bad) + " of " + std::to_string(real) +
                          " signal matches disagree with the solved map by more than 3 std (--max-outlier-frac " +
                          io::format_double(opt.max_outlier_frac) +
                          "): the lab model does not fit this run (the robot facing the other way than in the lab run, "
                          "another robot, or other tags?); no map written");
  }

  // ---- covariance
  std::vector<double> xstd(kf.n, 0.0), tstd(size_t(n_tags), 0.0);
  double cov_s = 0;
  if (!opt.no_std) {
    const auto tc = Clock::now();
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::SPARSE_QR;
    co.num_threads = opt.threads;
    co.apply_loss_function = true;
    ceres::Covariance cov(co);
    // Marginals of every keyframe are what costs (the inverse's columns); beyond 4000
    // keyframes take every stride-th and interpolate: std varies slowly along the travel.
    const size_t stride = std::max<size_t>(1, (kf.n + 3999) / 4000);
    std::vector<size_t> at;
    for (size_t j = 0; j < kf.n; j += stride) at.push_back(j);
    if (at.back() != kf.n - 1) at.push_back(kf.n - 1);
    std::vector<std::pair<const double*, const double*>> blocks;
    for (size_t j : at) blocks.push_back({&x[j], &x[j]});
    for (int i = 0; i < n_tags; ++i)
      if (problem->HasParameterBlock(&tag[size_t(i)])) blocks.push_back({&tag[size_t(i)], &tag[size_t(i)]});
    if (!cov.Compute(blocks, problem.get()))
      throw DataError(in.reads_path, "the pose graph's covariance could not be computed (rank deficient); use --no-std");
    double v;
    for (size_t j : at) {
      cov.GetCovarianceBlock(&x[j], &x[j], &v);
      xstd[j] = std::sqrt(std::max(v, 0.0));
    }
    for (size_t q = 0; q + 1 < at.size(); ++q)
      for (size_t j = at[q] + 1; j < at[q + 1]; ++j) {
        const double f = double(j - at[q]) / double(at[q + 1] - at[q]);
        xstd[j] = (1 - f) * xstd[at[q]] + f * xstd[at[q + 1]];
      }
    for (int i = 0; i < n_tags; ++i)
      if (problem->HasParameterBlock(&tag[size_t(i)])) {
        cov.GetCovarianceBlock(&tag[size_t(i)], &tag[size_t(i)], &v);
        tstd[size_t(i)] = std::sqrt(std::max(v, 0.0));
      }
    cov_s = secs(tc);
  }

  // ---- outputs
  for (size_t j = 0; j < kf.n; ++j) {
    if (!std::isfinite(x[j]) || !std::isfinite(xstd[j]))
      throw DataError(in.reads_path, "the solution is not finite at keyframe " + std::to_string(j));
    // Micrometres: the last bits of a sparse solve depend on the thread count.
    res.poses.push_back({kf.time(j), std::round(x[j] * 1e6) / 1e6, std::round(xstd[j] * 1e6) / 1e6});
  }
  std::vector<std::string> no_match;
  for (int i = 0; i < n_tags; ++i) {
    if (inl[size_t(i)] == 0) {
      no_match.push_back(res.all_epcs[size_t(i)]);
      continue;
    }
    res.tags.push_back({res.all_epcs[size_t(i)], tag[size_t(i)], tstd[size_t(i)], inl[size_t(i)]});
  }
  std::sort(res.tags.begin(), res.tags.end(),
            [](const SlamTag& a, const SlamTag& b) { return std::tie(a.chainage_m, a.epc) < std::tie(b.chainage_m, b.epc); });
  res.matches = matches;

  // Gaps: stretches of travel without an inlier match.
  nlohmann::json gaps = nlohmann::json::array();
  {
    std::vector<double> p;
    p.push_back(0);
    for (const auto& m : matches)
      if (!m.outlier && !m.injected) p.push_back(path_at(m.t_s));
    p.push_back(travel_m);
    std::sort(p.begin(), p.end());
    for (size_t i = 1; i < p.size(); ++i)
      if (p[i] - p[i - 1] > opt.max_gap_m) {
        gaps.push_back({{"from_travel_m", p[i - 1]}, {"to_travel_m", p[i]}});
        log::warn("no signal match over " + io::format_fixed(p[i] - p[i - 1], 1) + " m of travel (" +
                  io::format_fixed(p[i - 1], 1) + ".." + io::format_fixed(p[i], 1) +
                  " m): poses there come from odometry only (see their std_m)");
      }
  }
  if (!unknown_epcs.empty())
    log::warn(std::to_string(unknown_epcs.size()) + " EPC(s) read but not in the lab model (stray tags or tags " +
              "missing from the lab run): their reads are not used");
  if (!no_match.empty())
    log::warn(std::to_string(no_match.size()) + " modelled tag(s) read but never matched: not in the map (first " +
              no_match.front() + ")");

  size_t outliers = 0, inj_out = 0;
  for (const auto& m : matches) {
    if (m.outlier && !m.injected) ++outliers;
    if (m.outlier && m.injected) ++inj_out;
  }
  auto& S = res.summary;
  S["reads"] = in.reads.size();
  S["reads_used"] = reads_used;
  S["channels"] = chans.size();
  S["tags_read"] = n_tags;
  S["tags_mapped"] = res.tags.size();
  S["tags_unmatched"] = no_match;
  S["epcs_not_in_model"] = unknown_epcs.size();
  S["keyframes"] = kf.n;
  S["scale_segments"] = n_seg;
  S["windows"] = wins.size();
  S["matches_first_iteration"] = first_accepted;
  S["matches"] = matches.size() - injected.size();
  S["outliers"] = outliers;
  S["injected_false_matches"] = injected.size();
  S["injected_flagged_outlier"] = inj_out;
  S["iterations"] = iters;
  S["gaps"] = gaps;
  S["travel_m"] = travel_m;
  S["odometry_scale_mean"] = std::accumulate(kscale.begin(), kscale.end(), 0.0) / double(kscale.size());
  S["tag_priors"] = in.tag_priors.size();
  S["signature_stretch"] = stretch;
  S["phase_rounds"] = phase_rounds;
  S["ncc_s"] = ncc_s;
  S["solve_s"] = solve_s;
  S["covariance_s"] = cov_s;
  S["total_s"] = secs(t_start);
  S["linear_solver"] = "SPARSE_NORMAL_CHOLESKY";
  return res;
}

std::unique_ptr<SignalModel> load_lab_model(const std::string& path) {
  namespace fs = std::filesystem;
  if (fs::is_directory(path)) return train_lab_model(path);
  if (!fs::exists(path)) throw DataError(path, "no such lab model (a lab deployment folder or a model file)");
  return std::make_unique<GpModel>(GpModel::load(path));  // gptrain's model file
}

}  // namespace pipescan::rfid
