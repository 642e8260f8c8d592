// rfidslam's solver (rfid/slam.hpp): the stages of run_slam. Reads are grouped by the model's
// channels, keyframes and odometry laid over the run, each channel's reads cut into windows;
// then rounds of matching every window (RSSI NCC, later the phase) and solving the pose graph
// (slam_graph.cpp); finally outliers, covariances and the result.
#include "pipescan/rfid/slam.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <random>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/core/threads.hpp"
#include "slam_internal.hpp"

namespace pipescan::rfid {

namespace {

using namespace slam_detail;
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
  double path_at(double tq) const {
    double d, p;
    at(tq, d, p);
    return p;
  }
};

void check_input(const SlamInput& in, const SlamOptions& opt) {
  if (in.cmd.size() < 2) throw DataError("odometry/cmd.csv", "needs at least 2 rows (the commanded speed is the motion model)");
  if (opt.encoder && in.encoder.size() < 2) throw DataError("odometry/encoder.csv", "needs at least 2 rows for --encoder");
  if (opt.window_step_m > opt.window_m) throw UsageError("--window-step-m must not exceed --window-m");
  if (opt.loss != "cauchy" && opt.loss != "huber" && opt.loss != "none")
    throw UsageError("--loss: expected cauchy, huber or none, got '" + opt.loss + "'");
}

// ---- stage 1: the reads by (EPC, antenna) channel of the model, and the tags

Channels group_channels(const SlamInput& in, const SignalModel& model, const SlamOptions& opt) {
  Channels out;
  std::map<std::pair<int, int>, int> chan_of;  // (model channel) -> our channel
  std::vector<Channel>& chans = out.list;
  for (const auto& r : in.reads) {
    const int mc = model.channel(r.epc, r.antenna);
    if (mc < 0) {
      out.unknown_epcs.insert(r.epc);
      continue;
    }
    auto [it, added] = out.tag_of.emplace(r.epc, int(out.epcs.size()));
    if (added) out.epcs.push_back(r.epc);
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
    ++out.reads_used;
  }
  // EPCs the model knows for another antenna only are unknown channels, not unknown tags.
  for (const auto& e : out.epcs) out.unknown_epcs.erase(e);
  if (chans.empty())
    throw DataError(in.reads_path, "none of the " + std::to_string(out.unknown_epcs.size()) +
                                       " EPCs read is in the lab model: nothing to match (a lab model of other tags?)");
  for (const auto& r : in.reads)
    if (out.tag_of.count(r.epc) && model.channel(r.epc, r.antenna) < 0) out.unknown_epcs.erase(r.epc);
  out.of_tag.resize(out.epcs.size());
  for (size_t c = 0; c < chans.size(); ++c) out.of_tag[size_t(chans[c].tag)].push_back(c);
  out.sigs.resize(chans.size());
  for (size_t c = 0; c < chans.size(); ++c)
    out.sigs[c] = make_signature(model, chans[c].model_ch, kLabDir, opt.floor_dbm);
  // Phase rounds need a model with a phase map (gptrain's; the kernel lab model has none).
  bool model_phase = false;
  for (size_t c = 0; c < chans.size() && !model_phase; ++c) {
    const double lt = model.tag_chainage_m(chans[c].model_ch);
    for (size_t k = 0; k < chans[c].t.size() && !model_phase; k += std::max<size_t>(1, chans[c].t.size() / 20))
      if (chans[c].freq[k] > 0 && std::isfinite(lt))
        for (double o = -1; o <= 1 && !model_phase; o += 0.1)
          model_phase = model.predict(chans[c].model_ch, lt + o, chans[c].freq[k]).has_phase;
  }
  out.phase_rounds = model_phase ? opt.phase_iterations : 0;
  if (!model_phase && opt.phase_iterations > 0)
    log::info("the lab model has no phase map (or the reads no carrier): RSSI matching only");
  return out;
}

// ---- stage 2: keyframes over the run and the odometry at them

Odometry keyframe_odometry(const SlamInput& in, const CmdTrack& cmd, const SlamOptions& opt) {
  Odometry od;
  od.t0 = in.cmd.front().t_s;
  od.t1 = in.cmd.back().t_s;
  if (!in.reads.empty()) {
    od.t0 = std::min(od.t0, in.reads.front().t_s);
    od.t1 = std::max(od.t1, in.reads.back().t_s);
  }
  Keyframes& kf = od.kf;
  kf.t0 = od.t0;
  kf.dt = opt.keyframe_s;
  kf.n = std::max<size_t>(2, size_t(std::ceil((od.t1 - od.t0) / opt.keyframe_s - 1e-9)) + 1);
  od.D.resize(kf.n);
  od.P.resize(kf.n);
  od.E.assign(kf.n, 0);
  for (size_t j = 0; j < kf.n; ++j) cmd.at(kf.time(j), od.D[j], od.P[j]);
  if (opt.encoder)
    for (size_t j = 0; j < kf.n; ++j) od.E[j] = deploy::distance_at(in.encoder, kf.time(j));
  od.travel_m = od.P.back();
  if (!(od.travel_m > 0)) throw DataError("odometry/cmd.csv", "the commanded speed is zero throughout: no travel to localise");

  // Odometry scale segments by path length.
  od.seg.resize(kf.n - 1);
  for (size_t j = 0; j + 1 < kf.n; ++j) od.seg[j] = int(std::floor(od.P[j] / opt.scale_segment_m));
  od.n_seg = od.seg.back() + 1;

  // Extra motion noise where the speed steps (the robot follows at ~accel).
  od.acc_var.assign(kf.n - 1, 0.0);
  for (size_t i = 1; i < cmd.t.size(); ++i) {
    const double dv = std::abs(cmd.v[i] - cmd.v[i - 1]);
    if (dv <= 0) continue;
    const double ramp = dv / opt.accel_mps2;
    size_t j0, j1;
    double w;
    kf.locate(cmd.t[i], j0, w);
    kf.locate(cmd.t[i] + ramp + opt.keyframe_s, j1, w);
    for (size_t j = j0; j <= j1 && j + 1 < kf.n; ++j) od.acc_var[j] += std::pow(0.5 * dv * opt.keyframe_s, 2) + 1e-8;
  }
  return od;
}

// ---- stage 3: windows of each channel's reads, every window_step_m of travel

std::vector<Window> make_windows(const std::vector<Channel>& chans, const CmdTrack& cmd, const SlamOptions& opt,
                                 const std::string& reads_path) {
  std::vector<Window> wins;
  for (size_t c = 0; c < chans.size(); ++c) {
    const Channel& ch = chans[c];
    std::vector<double> P(ch.t.size());
    for (size_t k = 0; k < ch.t.size(); ++k) P[k] = cmd.path_at(ch.t[k]);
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
    throw DataError(reads_path, "no (EPC, antenna) has " + std::to_string(opt.min_window_reads) + " reads within " +
                                    io::format_double(opt.window_m) + " m of travel: nothing to match");
  return wins;
}

// ---- stage 4: the initial estimate (commanded travel from the start chainage) and the priors

void init_state(State& s, const SlamInput& in, const Channels& ch, const Odometry& od, int dir) {
  const size_t n_tags = size_t(ch.n_tags());
  s.x.resize(od.kf.n);
  s.tag.assign(n_tags, 0.0);
  s.kscale.assign(size_t(od.n_seg), 1.0);
  s.kenc.assign(size_t(od.n_seg), 1.0);
  s.tag_known.assign(n_tags, false);
  s.stretch = 1.0;
  for (size_t j = 0; j < od.kf.n; ++j) s.x[j] = in.meta.start_chainage_m + dir * od.D[j];
  s.prior_of.assign(n_tags, nullptr);
  for (const auto& p : in.tag_priors) {
    auto it = ch.tag_of.find(p.epc);
    if (it != ch.tag_of.end()) s.prior_of[size_t(it->second)] = &p;
  }
}

// Injected false matches (fixed once): a random tag, time and offset within its signature.
std::vector<SlamMatch> injected_matches(const Channels& ch, const Odometry& od, const SlamOptions& opt) {
  std::vector<SlamMatch> injected;
  std::mt19937_64 rng(uint64_t(opt.false_match_seed) * 0x9E3779B97F4A7C15ull + 7);
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < opt.false_matches; ++i) {
    const size_t c = size_t(u(rng) * double(ch.list.size())) % ch.list.size();
    if (ch.sigs[c].v.empty()) continue;
    SlamMatch m;
    m.tag = ch.list[c].tag;
    m.antenna = ch.list[c].antenna;
    m.t_s = od.t0 + u(rng) * (od.t1 - od.t0);
    m.offset_m = ch.sigs[c].lo + u(rng) * (ch.sigs[c].hi() - ch.sigs[c].lo);
    m.injected = true;
    injected.push_back(m);
  }
  return injected;
}

// After the first round: enough windows must match ...
void check_first_round(const Context& c, const Round& r) {
  const SlamOptions& opt = c.opt;
  const double rate_all = r.tried ? double(r.matches.size() + r.rejected_far) / double(r.tried) : 0.0;
  if (r.matches.empty() || rate_all < opt.min_match_rate)
    throw DataError(c.in.reads_path,
                    "only " + std::to_string(r.matches.size()) + " of " + std::to_string(r.tried) +
                        " signal windows match the lab model (gamma >= --min-ncc " + io::format_double(opt.min_ncc) +
                        ", epsilon >= --min-confidence " + io::format_double(opt.min_confidence) +
                        "; --min-match-rate " + io::format_double(opt.min_match_rate) +
                        "): the lab model does not fit this run (other tags or robot, or the robot facing the "
                        "other way than in the lab run?)");
}

// ... and the tags start at the median of what their matches say (else at their prior).
void init_tags(const Context& c, const std::vector<SlamMatch>& matches, State& s) {
  const int n_tags = c.ch.n_tags();
  std::vector<std::vector<double>> say(static_cast<size_t>(n_tags));
  for (const auto& m : matches) say[size_t(m.tag)].push_back(s.x_at(c.od.kf, m.t_s) - c.dir * m.offset_m);
  for (int i = 0; i < n_tags; ++i) {
    if (!say[size_t(i)].empty()) {
      s.tag[size_t(i)] = median(say[size_t(i)]);
      s.tag_known[size_t(i)] = true;
    } else if (s.prior_of[size_t(i)]) {
      s.tag[size_t(i)] = s.prior_of[size_t(i)]->chainage_m;
    }
  }
}

// The injected false matches join every round with the round's median std.
void add_injected(std::vector<SlamMatch>& matches, const std::vector<SlamMatch>& injected, const SlamOptions& opt) {
  if (injected.empty()) return;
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

// ---- stage 6: the rounds: match, solve; re-match around the solution, solve; ...

struct Rounds {
  std::vector<SlamMatch> matches;  // of the last round, injected ones included
  Graph graph;                     // the last solve
  nlohmann::json iterations = nlohmann::json::array();
  size_t first_accepted = 0;
  double ncc_s = 0, solve_s = 0;
};

Rounds run_rounds(const Context& c, const std::vector<SlamMatch>& injected, State& s) {
  const SlamOptions& opt = c.opt;
  Rounds out;
  for (int it = 0; it < opt.iterations + c.ch.phase_rounds; ++it) {
    const auto tn = Clock::now();
    Round r = match_round(c, s, it);
    out.ncc_s += secs(tn);
    if (it == 0) {
      out.first_accepted = r.matches.size();
      check_first_round(c, r);
      init_tags(c, r.matches, s);
    }
    add_injected(r.matches, injected, opt);

    const auto ts = Clock::now();
    // The phase resolves the pattern's scale (a 0.3 % stretch moves the phase 2 m from the tag
    // by 0.2 rad); the RSSI ripple hardly does. Without a stretch variable a stretched field
    // pattern scales the whole map, against the tag priors.
    const double stretch_std = it >= opt.iterations ? opt.phase_stretch_std : opt.stretch_std;
    out.graph = solve_graph(c.od, r.matches, c.in.meta.start_chainage_m, c.dir, stretch_std, opt, c.in.reads_path, s);
    out.solve_s += secs(ts);
    for (int i = 0; i < c.ch.n_tags(); ++i)
      if (out.graph.in_problem[size_t(i)]) s.tag_known[size_t(i)] = true;
    out.iterations.push_back({{"windows", r.tried},
                              {"phase_matches", r.phase_matches},
                              {"matches", r.matches.size() - injected.size()},
                              {"rejected_ncc", r.rejected_ncc},
                              {"rejected_confidence", r.rejected_conf},
                              {"rejected_margin", r.rejected_margin},
                              {"rejected_far", r.rejected_far},
                              {"cost", out.graph.final_cost},
                              {"solver_iterations", out.graph.solver_iterations}});
    log::debug("iteration " + std::to_string(it + 1) + ": " + std::to_string(r.matches.size()) + " matches of " +
               std::to_string(r.tried) + " windows, cost " + io::format_double(out.graph.final_cost));
    out.matches = std::move(r.matches);
  }
  return out;
}

// ---- stage 7: residuals and inliers; a map that too many matches disagree with is refused

std::vector<int> flag_outliers(const Context& c, const State& s, std::vector<SlamMatch>& matches) {
  std::vector<int> inl(size_t(c.ch.n_tags()), 0);
  for (auto& m : matches) {
    m.residual_m = c.dir * (s.x_at(c.od.kf, m.t_s) - s.tag[size_t(m.tag)]) - s.stretch * m.offset_m;
    m.outlier = std::abs(m.residual_m) > 3 * m.std_m;
    if (!m.outlier) ++inl[size_t(m.tag)];
  }
  size_t real = 0, bad = 0;
  for (const auto& m : matches)
    if (!m.injected) ++real, bad += m.outlier;
  if (real > 0 && double(bad) > c.opt.max_outlier_frac * double(real))
    throw DataError(c.in.reads_path,
                    std::to_string(bad) + " of " + std::to_string(real) +
                        " signal matches disagree with the solved map by more than 3 std (--max-outlier-frac " +
                        io::format_double(c.opt.max_outlier_frac) +
                        "): the lab model does not fit this run (the robot facing the other way than in the lab run, "
                        "another robot, or other tags?); no map written");
  return inl;
}

// ---- stage 8: the result: poses at the keyframes, the tag map, gaps and the summary

// Stretches of travel without an inlier match (warned).
nlohmann::json match_gaps(const Context& c, const CmdTrack& cmd, const std::vector<SlamMatch>& matches) {
  nlohmann::json gaps = nlohmann::json::array();
  std::vector<double> p;
  p.push_back(0);
  for (const auto& m : matches)
    if (!m.outlier && !m.injected) p.push_back(cmd.path_at(m.t_s));
  p.push_back(c.od.travel_m);
  std::sort(p.begin(), p.end());
  for (size_t i = 1; i < p.size(); ++i)
    if (p[i] - p[i - 1] > c.opt.max_gap_m) {
      gaps.push_back({{"from_travel_m", p[i - 1]}, {"to_travel_m", p[i]}});
      log::warn("no signal match over " + io::format_fixed(p[i] - p[i - 1], 1) + " m of travel (" +
                io::format_fixed(p[i - 1], 1) + ".." + io::format_fixed(p[i], 1) +
                " m): poses there come from odometry only (see their std_m)");
    }
  return gaps;
}

// Poses and tags into `res`; returns the EPCs read but never matched.
std::vector<std::string> fill_map(const Context& c, const State& s, const Uncertainty& u, const std::vector<int>& inl,
                                  SlamResult& res) {
  const Keyframes& kf = c.od.kf;
  for (size_t j = 0; j < kf.n; ++j) {
    if (!std::isfinite(s.x[j]) || !std::isfinite(u.x_std[j]))
      throw DataError(c.in.reads_path, "the solution is not finite at keyframe " + std::to_string(j));
    // Micrometres: the last bits of a sparse solve depend on the thread count.
    res.poses.push_back({kf.time(j), std::round(s.x[j] * 1e6) / 1e6, std::round(u.x_std[j] * 1e6) / 1e6});
  }
  std::vector<std::string> no_match;
  for (int i = 0; i < c.ch.n_tags(); ++i) {
    if (inl[size_t(i)] == 0) {
      no_match.push_back(res.all_epcs[size_t(i)]);
      continue;
    }
    res.tags.push_back({res.all_epcs[size_t(i)], s.tag[size_t(i)], u.tag_std[size_t(i)], inl[size_t(i)]});
  }
  std::sort(res.tags.begin(), res.tags.end(),
            [](const SlamTag& a, const SlamTag& b) { return std::tie(a.chainage_m, a.epc) < std::tie(b.chainage_m, b.epc); });
  return no_match;
}

nlohmann::json make_summary(const Context& c, const State& s, const Rounds& r, const std::vector<SlamMatch>& injected,
                            const std::vector<std::string>& no_match, const nlohmann::json& gaps, double cov_s,
                            const SlamResult& res) {
  size_t outliers = 0, inj_out = 0;
  for (const auto& m : r.matches) {
    if (m.outlier && !m.injected) ++outliers;
    if (m.outlier && m.injected) ++inj_out;
  }
  nlohmann::json S;
  S["reads"] = c.in.reads.size();
  S["reads_used"] = c.ch.reads_used;
  S["channels"] = c.ch.list.size();
  S["tags_read"] = c.ch.n_tags();
  S["tags_mapped"] = res.tags.size();
  S["tags_unmatched"] = no_match;
  S["epcs_not_in_model"] = c.ch.unknown_epcs.size();
  S["keyframes"] = c.od.kf.n;
  S["scale_segments"] = c.od.n_seg;
  S["windows"] = c.wins.size();
  S["matches_first_iteration"] = r.first_accepted;
  S["matches"] = r.matches.size() - injected.size();
  S["outliers"] = outliers;
  S["injected_false_matches"] = injected.size();
  S["injected_flagged_outlier"] = inj_out;
  S["iterations"] = r.iterations;
  S["gaps"] = gaps;
  S["travel_m"] = c.od.travel_m;
  S["odometry_scale_mean"] = std::accumulate(s.kscale.begin(), s.kscale.end(), 0.0) / double(s.kscale.size());
  S["tag_priors"] = c.in.tag_priors.size();
  S["signature_stretch"] = s.stretch;
  S["phase_rounds"] = c.ch.phase_rounds;
  S["ncc_s"] = r.ncc_s;
  S["solve_s"] = r.solve_s;
  S["covariance_s"] = cov_s;
  S["linear_solver"] = "SPARSE_NORMAL_CHOLESKY";
  return S;
}

}  // namespace

SlamResult run_slam(const SlamInput& in, const SignalModel& model, const SlamOptions& opt_in) {
  const auto t_start = Clock::now();
  SlamOptions opt = opt_in;
  opt.threads = core::worker_threads(opt.threads);
  check_input(in, opt);
  const int dir = in.meta.direction >= 0 ? 1 : -1;
  const CmdTrack cmd(in.cmd);
  const Channels ch = group_channels(in, model, opt);
  const Odometry od = keyframe_odometry(in, cmd, opt);
  const std::vector<Window> wins = make_windows(ch.list, cmd, opt, in.reads_path);
  const Context c{in, model, opt, ch, od, wins, dir};

  State s;
  init_state(s, in, ch, od, dir);
  const std::vector<SlamMatch> injected = injected_matches(ch, od, opt);
  Rounds r = run_rounds(c, injected, s);
  const std::vector<int> inliers = flag_outliers(c, s, r.matches);
  Uncertainty u;
  if (opt.no_std) {
    u.x_std.assign(od.kf.n, 0.0);
    u.tag_std.assign(size_t(ch.n_tags()), 0.0);
  } else {
    u = graph_uncertainty(r.graph, s, od.kf, opt, in.reads_path);
  }

  SlamResult res;
  res.all_epcs = ch.epcs;
  const std::vector<std::string> no_match = fill_map(c, s, u, inliers, res);
  res.matches = r.matches;
  const nlohmann::json gaps = match_gaps(c, cmd, r.matches);
  if (!ch.unknown_epcs.empty())
    log::warn(std::to_string(ch.unknown_epcs.size()) + " EPC(s) read but not in the lab model (stray tags or tags " +
              "missing from the lab run): their reads are not used");
  if (!no_match.empty())
    log::warn(std::to_string(no_match.size()) + " modelled tag(s) read but never matched: not in the map (first " +
              no_match.front() + ")");
  res.summary = make_summary(c, s, r, injected, no_match, gaps, u.seconds, res);
  res.summary["total_s"] = secs(t_start);
  return res;
}

}  // namespace pipescan::rfid
