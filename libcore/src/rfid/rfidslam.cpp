// rfidslam's file side (rfid/rfidslam.hpp): the tool's options, reading the deployment and the
// lab model, the solve (slam.cpp), and writing poses, tags, the matches chart and CSV.
#include "pipescan/rfid/rfidslam.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/plot/chart.hpp"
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
  set.add("threads", threads, "", "solver and search threads (0: one per core)", 0, 64);
  set.flag("no-std", no_std, "skip the covariance (std_m written as 0)");
  set.add("matches", matches_csv, "",
          "also write every signal match to this CSV (t_s,epc,antenna,offset_m,ncc,eta,confidence,std_m,reads,"
          "residual_m,outlier,injected,phase)");
  set.add("plot", plot, "",
          "diagnostic PNG of the matches along the pipe: auto (<poses-out without .csv>.matches.png), none, or a "
          "path");
}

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

std::unique_ptr<SignalModel> load_lab_model(const std::string& path) {
  namespace fs = std::filesystem;
  if (fs::is_directory(path)) return train_lab_model(path);
  if (!fs::exists(path)) throw DataError(path, "no such lab model (a lab deployment folder or a model file)");
  return std::make_unique<GpModel>(GpModel::load(path));  // gptrain's model file
}

namespace {

// Matches along the pipe: robot chainage of each match (x) against the robot's offset from the
// tag it matched (y); inliers, outliers and injected false matches apart. A match sits on the
// line y = x - tag (forward) of its tag, so each tag draws a short diagonal stroke.
void write_match_plot(const std::string& path, const SlamResult& res) {
  plot::Series in{"inlier matches", {}, {}, plot::SeriesStyle::Points, 2, 2};
  plot::Series out{"outliers (> 3 std)", {}, {}, plot::SeriesStyle::Points, 1, 3};
  plot::Series inj{"injected false matches", {}, {}, plot::SeriesStyle::Points, 4, 3};
  auto x_at = [&](double t) {
    auto it = std::lower_bound(res.poses.begin(), res.poses.end(), t,
                               [](const deploy::PoseSample& p, double v) { return p.t_s < v; });
    return it == res.poses.end() ? res.poses.back().chainage_m : it->chainage_m;
  };
  for (const auto& m : res.matches) {
    plot::Series& s = m.injected ? inj : m.outlier ? out : in;
    s.x.push_back(x_at(m.t_s));
    s.y.push_back(m.offset_m);
  }
  plot::ChartSpec spec;
  spec.title = "rfidslam: signal matches along the pipe (" + std::to_string(res.tags.size()) + " tags mapped)";
  spec.x_label = "robot chainage (m)";
  spec.y_label = "offset from the matched tag (m)";
  spec.width_px = 1400;
  spec.height_px = 500;
  std::vector<plot::Series> series;
  for (auto* s : {&in, &out, &inj})
    if (!s->x.empty()) series.push_back(*s);
  plot::write_line_chart(path, spec, series);
}

void write_tags_csv(const std::string& path, const std::vector<SlamTag>& tags) {
  io::CsvWriter w(path, {"epc", "chainage_m", "std_m"});
  for (const auto& t : tags) w.row({t.epc, io::format_fixed(t.chainage_m, 4), io::format_fixed(t.std_m, 4)});
  w.commit();
}

void write_matches_csv(const std::string& path, const SlamResult& res) {
  io::CsvWriter w(path, {"t_s", "epc", "antenna", "offset_m", "ncc", "eta", "confidence", "std_m", "reads",
                         "residual_m", "outlier", "injected", "phase"});
  for (const auto& m : res.matches)
    w.row({io::format_fixed(m.t_s, 3), res.all_epcs[size_t(m.tag)], std::to_string(m.antenna),
           io::format_fixed(m.offset_m, 4), io::format_fixed(m.ncc, 4), io::format_double(m.eta),
           io::format_double(m.confidence), io::format_fixed(m.std_m, 5), std::to_string(m.reads),
           io::format_fixed(m.residual_m, 4), m.outlier ? "1" : "0", m.injected ? "1" : "0", m.phase ? "1" : "0"});
  w.commit();
}

void check_options(const std::string& lab_model, const SlamOptions& opt) {
  if (opt.loss != "cauchy" && opt.loss != "huber" && opt.loss != "none")
    throw UsageError("--loss: expected cauchy, huber or none, got '" + opt.loss + "'");
  if (opt.window_step_m > opt.window_m) throw UsageError("--window-step-m must not exceed --window-m");
  if (!opt.handover_model.empty() && std::filesystem::is_directory(lab_model))
    throw UsageError("--handover-model needs a gptrain model file as the lab model (pflocalise reads only that), not "
                     "the lab deployment folder " + lab_model);
}

// The deployment's parts the solver takes, and the tag priors per --tag-prior (`prior_file`: the
// file read, "" for none).
SlamInput read_input(const std::string& dir, const SlamOptions& opt, std::string& prior_file) {
  auto dep = deploy::Deployment::open(dir);
  dep.require(deploy::Part::Meta, "rfidslam");
  dep.require(deploy::Part::Reads, "rfidslam");
  dep.require(deploy::Part::Cmd, "rfidslam (the commanded speed is its motion model)");
  SlamInput in;
  in.meta = dep.meta();
  in.reads = dep.reads();
  in.cmd = dep.cmd();
  in.reads_path = dep.path(deploy::Part::Reads);
  if (opt.encoder) in.encoder = dep.encoder();
  prior_file.clear();
  if (opt.tag_prior == "auto") {
    if (dep.has(deploy::Part::Tags)) prior_file = dep.path(deploy::Part::Tags);
  } else if (opt.tag_prior != "none") {
    prior_file = opt.tag_prior;
  }
  if (!prior_file.empty()) in.tag_priors = read_tag_priors(prior_file, opt.tag_prior_std_m);
  if (in.reads.empty()) throw DataError(in.reads_path, "no reads: nothing to localise with");
  return in;
}

// --plot: auto is <poses-out without .csv>.matches.png; none is no chart.
std::string plot_path(const std::string& plot, const std::string& poses_out) {
  if (plot == "none") return "";
  if (plot != "auto") return plot;
  std::string png = poses_out;
  if (png.size() > 4 && png.compare(png.size() - 4, 4, ".csv") == 0) png.resize(png.size() - 4);
  return png + ".matches.png";
}

}  // namespace

size_t write_handover_model(const std::string& lab_model_file, const std::vector<SlamTag>& map, const std::string& out,
                            const std::string& pipe_id) {
  if (std::filesystem::is_directory(lab_model_file))
    throw UsageError("--handover-model needs a gptrain model file as the lab model (pflocalise reads only that), not "
                     "the lab deployment folder " + lab_model_file);
  std::map<std::string, double> at;
  for (const auto& t : map) at[t.epc] = t.chainage_m;  // EPCs upper-case since reads.csv was read
  GpModel moved = GpModel::load(lab_model_file).moved_onto_tags(at, "an rfidslam tag map (hand-over)");
  moved.set_pipe_id(pipe_id);  // the solved map's pipe: pflocalise's model for later runs of it
  if (moved.channel_count() == 0)
    throw DataError(lab_model_file, "none of the model's channels is a tag of the solved map");
  moved.save(out);
  return static_cast<size_t>(moved.channel_count());
}

RfidSlamRun run_rfidslam(const std::string& dir, const std::string& lab_model, const std::string& poses_out,
                         const std::string& tags_out, const SlamOptions& opt) {
  check_options(lab_model, opt);
  std::string prior_file;
  const SlamInput in = read_input(dir, opt, prior_file);
  const auto model = load_lab_model(lab_model);
  const SlamResult res = run_slam(in, *model, opt);

  RfidSlamRun run;
  run.inputs = {dir, lab_model};
  if (!prior_file.empty()) run.inputs.push_back(prior_file);
  deploy::write_poses_csv(poses_out, res.poses);
  write_tags_csv(tags_out, res.tags);
  run.outputs = {poses_out, tags_out};
  const std::string png = plot_path(opt.plot, poses_out);
  if (!png.empty()) {
    write_match_plot(png, res);
    run.outputs.push_back(png);
  }
  size_t handover = 0;
  if (!opt.handover_model.empty()) {
    handover = write_handover_model(lab_model, res.tags, opt.handover_model, in.meta.pipe_id);
    run.outputs.push_back(opt.handover_model);
  }
  if (!opt.matches_csv.empty()) write_matches_csv(opt.matches_csv, res);
  run.summary = res.summary;
  run.summary["tag_prior_file"] = prior_file;
  run.summary["handover_channels"] = handover;
  log::info("rfidslam: " + std::to_string(res.poses.size()) + " poses, " + std::to_string(res.tags.size()) + " of " +
            std::to_string(res.all_epcs.size()) + " tags mapped from " + std::to_string(res.summary["matches"].get<size_t>()) +
            " signal matches (" + std::to_string(res.summary["outliers"].get<size_t>()) + " outliers), " +
            io::format_fixed(res.summary["total_s"].get<double>(), 2) + " s");
  return run;
}

}  // namespace pipescan::rfid
