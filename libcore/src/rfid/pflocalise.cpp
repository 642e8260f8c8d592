// pflocalise's tool side (rfid/pflocalise.hpp): its flags, the model argument, the filter over
// the deployment (pf.cpp, pf_smooth.cpp) and the pose files.
#include "pipescan/rfid/pflocalise.hpp"

#include <filesystem>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/poses.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/rfid/gp_model.hpp"

namespace pipescan::rfid {

void PfOptions::register_options(cli::OptionSet& set) {
  set.add("particles", particles, "", "particle count", 10, 1000000);
  set.add("initial-spread-m", initial_spread_m, "m", "std of the initial particle cloud around start_chainage_m",
          0.0, 1000.0);
  set.add("initial-speed-spread-mps", initial_speed_spread_mps, "m/s",
          "cv motion: std of the particles' initial speed (around the first command, else 0)", 0.0, 10.0);
  set.add("motion", motion, "",
          "auto (encoder when odometry/encoder.csv exists, else cmd when odometry/cmd.csv exists, else cv), encoder "
          "(the encoder's speed, with a deviation walk), cmd (commanded speed, with a deviation walk), cv "
          "(constant-velocity random walk)");
  set.add("speed-walk-mps", speed_walk_mps, "m/s per sqrt(s)", "cv motion: random walk of each particle's speed", 0.0, 10.0);
  set.add("cmd-speed-std-mps", cmd_speed_std_mps, "m/s",
          "encoder/cmd motion: std of each particle's speed deviation from the encoder's or commanded speed (a walk relaxing over 10 s)", 0.0, 10.0);
  set.add("position-noise-m", position_noise_m, "m per sqrt(s)", "position diffusion of each particle", 0.0, 10.0);
  set.add("c", c, "", "exponent of the RSSI likelihood; the phase likelihood gets 1 - c (eq. 3.6)", 0.0, 1.0);
  set.add("gamma", gamma, "", "likelihood tempering: each read's likelihood is raised to gamma (eq. 3.7)", 1e-6, 1.0);
  set.add("resample-ess", resample_ess, "", "systematic resampling when the effective sample size < this x particles",
          0.0, 1.0);
  set.add("outside-loglik", outside_loglik, "",
          "log-likelihood of a read for a particle outside the channel's support (the tag should not be heard there)",
          -1000.0, 0.0);
  set.add("rssi-extra-db", rssi_extra_db, "dB", "std added in quadrature to the model's RSSI std", 0.0, 100.0);
  set.add("phase-extra-rad", phase_extra_rad, "rad", "std added in quadrature to the model's phase std", 0.0, 10.0);
  set.add("phase-per-m-rad", phase_per_m_rad, "rad/m",
          "phase std added in quadrature per metre between the robot and the tag (run-to-run stretch of the pattern)", 0.0, 10.0);
  set.add("stretch-std", stretch_std, "",
          "prior std of the run's stretch of the signal pattern around each tag, estimated per particle (0: off; encoder/cmd motion only)", 0.0, 0.1);
  set.add("stretch-walk", stretch_walk, "per sqrt(s)", "random walk of each particle's stretch", 0.0, 0.1);
  set.flag("no-phase", no_phase, "RSSI only: ignore the phase (ablation)");
  set.add("antenna", antenna, "", "use the reads of this antenna port only (0: all)", 0, 64);
  set.add("output-dt-s", output_dt_s, "s", "one pose row per this interval", 0.001, 3600.0);
  set.add("threads", threads, "", "threads for the particle loop (0: one per core); output bytes do not depend on it", 0, 64);
  set.add("seed", seed, "", "random seed (initial cloud, motion noise, resampling)");
  set.add("tag-map", tag_map, "",
          "CSV with epc, chainage_m: move the model's channels onto these tag positions (a lab model in a pipe "
          "whose tags were surveyed or mapped by rfidslam); unlisted EPCs are dropped");
  smooth.register_options(set);
  set.add("encoder-out", encoder_out, "",
          "encoder-only pose file (default: encoder.csv beside poses-out; '-': none)");
}

void SmoothOptions::register_options(cli::OptionSet& set) {
  set.add("smooth", method, "",
          "rts: fuse the PF track with odometry/encoder.csv by a Kalman smoother (state: chainage and the encoder's "
          "scale error; no encoder: the PF rows as they are); off: the PF rows as they are");
  set.add("smooth-scale-walk", scale_walk, "per sqrt(m)", "smoother: random walk of the encoder's scale error", 0.0, 1.0);
  set.add("smooth-slip-m", slip_m, "m per sqrt(m)", "smoother: position noise of the encoder's increments", 0.0, 1.0);
  set.add("smooth-inflate", inflate, "", "smoother: PF std multiplier (its consecutive rows are correlated)", 0.01, 1000.0);
  set.add("smooth-floor-m", floor_m, "m", "smoother: added in quadrature to the PF std", 0.0, 10.0);
  set.add("smooth-huber-k", huber_k, "sigma",
          "smoother: residuals beyond this many sigmas are down-weighted (PF excursions; 0: off)", 0.0, 100.0);
}

std::map<std::string, double> read_tag_map(const std::string& csv_path) {
  std::map<std::string, double> at;
  for (const deploy::TagPosition& t : deploy::read_tags_csv(csv_path)) at.emplace(t.epc, t.chainage_m);
  if (at.empty()) throw DataError(csv_path, "at least one tag (epc, chainage_m)");
  return at;
}

std::unique_ptr<SignalModel> load_signal_model(const std::string& path, const std::string& tag_map_csv,
                                               const FolderModelLoader& folder_model) {
  namespace fs = std::filesystem;
  if (fs::is_directory(path)) {
    if (!tag_map_csv.empty())
      throw UsageError("--tag-map moves a gptrain model file's channels; " + path + " is a deployment folder (the "
                       "simulator's oracle knows its own tags)");
    if (!folder_model) throw DataError(path, "not a model: a model is a gptrain model file");
    return folder_model(path);
  }
  if (!fs::exists(path)) throw DataError(path, "no such model file");
  GpModel m = GpModel::load(path);  // throws DataError naming the file
  if (!tag_map_csv.empty()) {
    m = m.moved_onto_tags(read_tag_map(tag_map_csv), tag_map_csv);
    if (m.channel_count() == 0)
      throw DataError(tag_map_csv, "at least one EPC of the model " + path + " (none of its tags is listed)");
  }
  return std::make_unique<GpModel>(std::move(m));
}


namespace {

// A gptrain model belongs to the pipe whose runs trained it: its signal patterns are those of that
// pipe's tags, so on another pipe it would give confident, wrong poses. Refused; a model moved onto
// this run's tag positions (--tag-map) is this pipe's; a file without a pipe id (written before
// gptrain recorded it) is used with a warning. Returns the check's outcome for the sidecar.
std::string check_model_pipe(const SignalModel& model, const std::string& model_path, const deploy::Deployment& d,
                             const PfOptions& opt) {
  const auto* gp = dynamic_cast<const GpModel*>(&model);
  if (!gp) return "not a gptrain model";
  const std::string& pipe = d.meta().pipe_id;
  if (!opt.tag_map.empty()) return "moved onto --tag-map " + opt.tag_map;
  if (gp->pipe_id().empty()) {
    log::warn(model_path + ": the model names no pipe_id (trained before gptrain recorded it): not checked against " +
              d.path(deploy::Part::Meta) + "'s pipe_id '" + pipe + "'; retrain it to have it checked");
    return "unchecked: the model names no pipe_id";
  }
  if (gp->pipe_id() != pipe)
    throw DataError(model_path, "a model of pipe_id '" + pipe + "' (" + d.path(deploy::Part::Meta) +
                                    "), got one trained on pipe_id '" + gp->pipe_id() +
                                    "': its tags are another pipe's; train one on this pipe's runs (gptrain), or move "
                                    "a lab model onto this pipe's tags with --tag-map");
  return "match";
}

// The pose file's sidecar summary: the filter's counts, the smoother's, the track's range.
nlohmann::json pf_summary(const DeploymentResult& run, int model_channels, const PfOptions& opt) {
  const PfResult& res = run.pf;
  const SmoothStats& smooth = run.smooth;
  nlohmann::json summary;
  summary["source"] = "pf";
  summary["reads"] = res.stats.reads;
  summary["reads_used"] = res.stats.used;
  summary["reads_unknown_epc"] = res.stats.unknown_epc;
  summary["reads_other_antenna"] = res.stats.other_antenna;
  summary["reads_outside_support"] = res.stats.outside_support;
  summary["reads_beyond_coverage"] = res.stats.beyond_coverage;
  summary["resamples"] = res.stats.resamples;
  summary["min_ess_frac"] = res.stats.min_ess_frac;
  summary["motion"] = res.stats.motion;
  summary["stretch"] = res.stats.stretch;
  summary["stretch_std"] = res.stats.stretch_std;
  summary["smooth"] = smooth.applied ? opt.smooth.method : "off";
  if (!smooth.applied) summary["smooth_reason"] = smooth.reason;
  if (smooth.applied) {
    summary["smooth_outlier_rows"] = smooth.outlier_rows;
    summary["smooth_encoder_scale_end"] = smooth.scale_end;
    summary["smooth_encoder_scale_end_std"] = smooth.scale_end_std;
    summary["smooth_max_change_m"] = smooth.max_change_m;
  }
  summary["model_channels"] = model_channels;
  summary["poses"] = res.poses.size();
  double mean_std = 0;
  for (const auto& p : res.poses) mean_std += p.std_m;
  summary["mean_std_m"] = res.poses.empty() ? 0.0 : mean_std / double(res.poses.size());
  summary["chainage_start_m"] = res.poses.front().chainage_m;
  summary["chainage_end_m"] = res.poses.back().chainage_m;
  return summary;
}

void log_summary(const DeploymentResult& run, const nlohmann::json& summary) {
  const PfResult& res = run.pf;
  const SmoothStats& smooth = run.smooth;
  log::info(std::to_string(res.stats.used) + " of " + std::to_string(res.stats.reads) + " reads used (" +
            std::to_string(res.stats.unknown_epc) + " of unknown EPCs ignored, " +
            std::to_string(res.stats.other_antenna) + " of other antennas), " + std::to_string(res.stats.resamples) +
            " resamples, motion " + res.stats.motion + "; " + std::to_string(res.poses.size()) + " poses, chainage " +
            io::format_fixed(res.poses.front().chainage_m, 3) + " .. " + io::format_fixed(res.poses.back().chainage_m, 3) +
            " m, mean std " + io::format_fixed(summary["mean_std_m"].get<double>() * 1000, 2) + " mm" +
            (smooth.applied ? ", smoothed with the encoder (largest change " +
                                  io::format_fixed(smooth.max_change_m * 1000, 1) + " mm)"
                            : ""));
}

}  // namespace

PflocaliseRun run_pflocalise(const std::string& deployment_dir, const std::string& model_path,
                             const std::string& poses_out, const PfOptions& opt, const FolderModelLoader& folder_model) {
  namespace fs = std::filesystem;
  opt.validate();
  const auto d = deploy::Deployment::open(deployment_dir);
  d.require(deploy::Part::Reads, "pflocalise");
  const std::unique_ptr<SignalModel> model = load_signal_model(model_path, opt.tag_map, folder_model);
  const std::string pipe_check = check_model_pipe(*model, model_path, d, opt);
  const DeploymentResult run = localise_deployment(*model, d, opt);
  deploy::write_poses_csv(poses_out, run.pf.poses);

  PflocaliseRun out;
  out.summary = pf_summary(run, model->channel_count(), opt);
  const auto* gp = dynamic_cast<const GpModel*>(model.get());
  out.summary["model_pipe_id"] = gp && !gp->pipe_id().empty() ? nlohmann::json(gp->pipe_id()) : nlohmann::json(nullptr);
  out.summary["model_pipe_check"] = pipe_check;
  std::string enc = opt.encoder_out;
  if (enc.empty()) enc = (fs::path(poses_out).parent_path() / "encoder.csv").string();
  if (enc != "-" && !run.encoder.empty()) {
    deploy::write_poses_csv(enc, run.encoder);
    out.summary["encoder_poses"] = enc;
    out.encoder_poses = enc;
    out.encoder_summary = {{"source", "encoder"}, {"drift_frac", 0.017}};
  } else {
    out.summary["encoder_poses"] = nullptr;
    if (enc != "-") log::info("no odometry/encoder.csv: no encoder-only pose file");
  }
  log_summary(run, out.summary);
  return out;
}

}  // namespace pipescan::rfid
