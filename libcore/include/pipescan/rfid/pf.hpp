#pragma once
// RFID localisation in known terrain: a 1-D particle filter over chainage (thesis ch. 3,
// eq. 3.1-3.7; docs/rfid-localisation.md). The state of each particle is the robot's chainage
// (left IR camera) and its chainage speed; the motion model integrates the encoder's or the
// commanded speed (odometry/encoder.csv, cmd.csv) or, without them, a constant-velocity random
// walk; each read weights the particles by the SignalModel's RSSI likelihood (Gaussian, GP mean
// and variance) and phase likelihood (von Mises from the circular mean and wrapped-normal
// variance), combined with exponents c and 1 - c and tempered by gamma; systematic resampling
// when the effective sample size falls below a fraction of the particle count. The tool then
// smooths the rows with the encoder (rfid/pf_smooth.hpp; the tool: rfid/pflocalise.hpp). Deterministic: every random number is a
// hash of (seed, step, particle), so the output bytes do not depend on the thread count.
#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/poses.hpp"
#include "pipescan/rfid/pf_smooth.hpp"
#include "pipescan/rfid/signal_model.hpp"

namespace pipescan::cli {
class OptionSet;
}

namespace pipescan::rfid {

struct PfOptions {
  int particles = 300;
  double initial_spread_m = 0.1;      // std of the initial particle cloud around start_chainage_m
  double initial_speed_spread_mps = 0.05;  // cv: std of the initial speed (mean: the first cmd, else 0)
  std::string motion = "auto";        // auto, cmd, encoder, cv: localise() takes auto as cmd when given speeds, else cv;
                                      // localise_deployment() / the tool as encoder when there is one
  double speed_walk_mps = 0.01;       // cv: random walk of each particle's speed, per sqrt(s)
  double cmd_speed_std_mps = 0.006;   // cmd: std of each particle's deviation from the command (OU, 10 s)
  double position_noise_m = 0.005;    // position diffusion per sqrt(s)
  double c = 0.5;                     // exponent of the RSSI likelihood; the phase gets 1 - c (eq. 3.6)
  double gamma = 0.2;                 // likelihood tempering (eq. 3.7), 0 < gamma <= 1
  double resample_ess = 0.5;          // systematic resampling when ESS < this * particles
  double outside_loglik = -10;        // log-likelihood of a read for a particle outside the channel's support
  double rssi_extra_db = 0;           // std added in quadrature to the model's RSSI std
  double phase_extra_rad = 0.2;       // std added in quadrature to the model's phase std
  double phase_per_m_rad = 0.05;      // phase std added per metre of robot-to-tag distance (run-to-run stretch)
  double stretch_std = 0.002;         // prior std of the run's pattern stretch around each tag (a particle state; 0: off)
  double stretch_walk = 3e-4;         // random walk of each particle's stretch, per sqrt(s)
  bool no_phase = false;              // RSSI only (ablation)
  int antenna = 0;                    // use the reads of this antenna port only (0: all)
  double output_dt_s = 0.1;           // one pose row per this interval
  int threads = 0;                    // particle loop threads, 0: one per core (bytes do not depend on it)
  uint64_t seed = 1;
  std::string tag_map;                // CSV epc, chainage_m: the model's channels moved onto these tags
  SmoothOptions smooth;               // run_pflocalise: the encoder smoother over the rows (localise() does not use it)
  std::string encoder_out;            // run_pflocalise: the encoder-only track ("": encoder.csv beside the poses, "-": none)

  void register_options(cli::OptionSet& set);  // the tool's flags (rfid/pflocalise.cpp)
  void validate() const;  // throws UsageError on inconsistent values (e.g. motion name)
};

struct PfStats {
  long reads = 0;            // reads in the input
  long used = 0;             // reads that updated the filter
  long unknown_epc = 0;      // reads of (EPC, antenna) pairs the model does not know (ignored)
  long other_antenna = 0;    // reads of antennas left out by PfOptions::antenna
  long outside_support = 0;  // used reads for which the weighted majority of particles was outside the channel's support
  long beyond_coverage = 0;  // used reads for which the weighted majority was beyond the training runs' coverage
  long resamples = 0;
  double min_ess_frac = 1;   // smallest ESS / N seen
  double stretch = 0;        // the weighted mean stretch at the end (0 when not estimated)
  double stretch_std = 0;    // its weighted std
  std::string motion;        // the motion model used: cmd or cv
};

// The filter itself, for streaming use (pflocalise drives it through localise()).
class ParticleFilter {
 public:
  // speed0_mps: the initial chainage speed (direction applied; cv motion); all particles start at
  // t0_s. cmd_motion: predict() will get commanded speeds, the particles' speeds are then their
  // deviations from the command (starting with std cmd_speed_std_mps).
  ParticleFilter(const SignalModel& model, const PfOptions& opt, double start_chainage_m, double speed0_mps,
                 double t0_s, bool cmd_motion = false);
  // Moves the particles to t_s (>= the current time). cmd_speed_mps: the commanded chainage
  // speed (direction applied) over the interval, NaN for the constant-velocity walk.
  void predict(double t_s, double cmd_speed_mps);
  // Weights by one read taken at the current time (call predict(read.t_s) first). Returns false
  // (and leaves the particles alone) when the model does not know the read's (EPC, antenna).
  bool update(const deploy::RfidRead& read);
  // predict(t_s, cmd_speed_mps) then update(read), with the motion and the likelihood in one
  // parallel pass over the particles (the same bytes as the two calls).
  bool predict_and_update(double t_s, double cmd_speed_mps, const deploy::RfidRead& read);
  // Weighted mean and std of the chainage.
  deploy::PoseSample estimate() const;
  // Weighted mean and std of the stretch state (both 0 when PfOptions::stretch_std is 0).
  std::pair<double, double> stretch_estimate() const;
  const PfStats& stats() const { return stats_; }
  double time_s() const { return t_s_; }

 private:
  struct Motion;
  Motion prepare_motion(double t_s, double cmd_speed_mps);  // advances the time and the step
  int usable_channel(const deploy::RfidRead& read);         // counts the read; -1: not used
  void weigh(int channel, const deploy::RfidRead& read, const Motion* motion);
  void normalise_and_maybe_resample(double max_logw);

  const SignalModel& model_;
  PfOptions opt_;
  std::vector<double> x_, v_, s_, logw_, w_;  // s_: the pattern stretch (empty when not estimated)
  std::vector<double> scratch_x_, scratch_v_, scratch_s_;
  std::vector<std::array<double, 6>> blocks_;  // per-block partial results of the parallel loops
  // Per channel: its support's low / high edge is where the training runs' coverage ended (not
  // where the tag stopped being heard): a particle beyond it learns nothing from the read.
  std::vector<std::array<bool, 2>> coverage_edge_;
  std::vector<char> beyond_;  // per particle, this read: beyond a coverage edge
  double t_s_ = 0;
  uint64_t step_ = 0;
  PfStats stats_;
};

// The encoder's distance log as a step function of speeds (each interval's mean speed from its
// start; 0 after the last row): localise()'s `cmd` for PfOptions::motion "encoder". Its mean over
// any interval is the encoder's (linearly interpolated) distance change over it, so the motion
// follows the robot's real accelerations, which a command log does not show.
std::vector<deploy::SpeedCmd> speeds_from_encoder(const std::vector<deploy::OdomSample>& encoder);

// Runs the filter over reads (time order, checked), with an optional commanded-speed log.
// direction and start_chainage_m as deployment.yml's. Pose rows every opt.output_dt_s from the
// first read's time (rounded down to the grid) to the last read's.
struct PfResult {
  std::vector<deploy::PoseSample> poses;
  PfStats stats;
};
PfResult localise(const SignalModel& model, const std::vector<deploy::RfidRead>& reads,
                  const std::vector<deploy::SpeedCmd>& cmd, double start_chainage_m, int direction,
                  const PfOptions& opt);

// What pflocalise does with a deployment: motion per opt.motion ("auto": the encoder's speed
// when odometry/encoder.csv exists, else cmd.csv, else cv), the filter, then the smoother per
// opt.smooth (needs the encoder; without it the rows stay as they are, smooth.reason says why).
struct DeploymentResult {
  PfResult pf;                               // pf.poses: the final rows (smoothed when smooth.applied)
  std::vector<deploy::PoseSample> raw;       // the filter's rows before smoothing
  std::vector<deploy::PoseSample> encoder;   // the encoder-only track (empty without encoder.csv)
  SmoothStats smooth;
};
DeploymentResult localise_deployment(const SignalModel& model, const deploy::Deployment& d, const PfOptions& opt);

// Mean absolute error and others of a pose track against truth/pose.csv (t_s,chainage_m,...)
// over the truth rows inside the track's time span; for tests and the ablation table.
struct PoseError {
  long n = 0;
  double mae_m = 0, rmse_m = 0, max_m = 0, end_m = 0;  // end_m: signed error at the last compared row
};
PoseError pose_error(const std::vector<deploy::PoseSample>& est, const std::string& truth_pose_csv,
                     double skip_s = 0);

}  // namespace pipescan::rfid
