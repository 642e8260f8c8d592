#pragma once
// rfidslam: RFID graph-SLAM in unknown terrain (thesis chapter 4; docs/rfid-slam.md).
// A 1-D pose graph solved with Ceres: robot chainage at keyframes, tag chainages and odometry
// scale segments; factors: start prior, motion from the commanded speed (cmd.csv), optional
// encoder increments, optional tag priors (planned positions or a previous map), and
// signal-matching factors from windowed normalised cross-correlation of the received RSSI
// against the lab-trained signature of each (EPC, antenna) (eq. 4.8-4.12), confidence
// epsilon = ((1 + gamma) eta)^2, variance inversely proportional to (1 + gamma) eta, robust loss.
// The tool around it (files in and out): rfid/rfidslam.hpp.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/poses.hpp"
#include "pipescan/rfid/signal_model.hpp"

namespace pipescan::cli {
class OptionSet;
}

namespace pipescan::rfid {

struct SlamOptions {
  double keyframe_s = 0.25;          // pose variables every this many seconds
  double window_m = 1.5;             // NCC window: this much travel of one (EPC, antenna)'s reads
  double window_step_m = 0.5;        // windows start this far apart (overlap = window - step)
  int min_window_reads = 12;         // windows with fewer reads are not matched
  double ncc_step_m = 0.01;          // offset grid of the NCC search (refined by a parabola)
  double min_ncc = 0.6;              // gamma threshold
  double min_confidence = 0.05;      // epsilon = ((1 + gamma) eta)^2 threshold, eta in 1/dB^2
  double min_ncc_margin = 0.03;      // global search: best gamma must beat the best other peak (>0.2 m away) by this
  int detrend = 0;                   // remove each window's linear trend before the NCC (0: mean only)
  double stretch_std = 0.0;          // prior std of the run's signature stretch against the lab (0: fixed 1)
  double match_std_m = 0.03;         // std of a match with gamma 0.9 and 1.5 dB rms misfit
  double floor_dbm = -77;            // signals are clipped here (reads are censored below the readable floor)
  double max_offset_m = 2.0;         // matches farther than this from their tag are dropped (weak, biased)
  double search_m = 0.3;             // after the first solve, NCC searches +- this around the current estimate
  int iterations = 3;                // match, solve; re-match around the solution, solve; ...
  int phase_iterations = 2;          // then this many rounds matching the carrier-aware phase (needs a model with phase)
  double phase_stretch_std = 0.01;   // phase rounds: prior std of the run's pattern stretch (--stretch-std in the RSSI rounds)
  double phase_max_offset_m = 4.0;   // phase matches farther than this from their tag are dropped
  double phase_search_m = 0.05;      // phase rounds search +- this around the current estimate (< half the ~21 cm wrap)
  double phase_tag_search_m = 0.45;  // first, each tag's whole phase record is aligned within +- this (picks the wrap)
  double phase_step_m = 0.004;       // offset grid of the phase search (refined by a parabola)
  double min_phase_coherence = 0.5;  // mean cos of the phase misfit at the peak
  double phase_match_std_m = 0.01;   // std of a phase match with coherence 0.8
  double start_std_m = 0.01;         // prior on the start chainage (deployment.yml)
  double motion_std_m = 0.003;       // commanded-speed motion noise, m per sqrt(m) of travel
  double accel_mps2 = 0.2;           // speed steps are followed at about this rate (adds noise there)
  double scale_prior_std = 0.05;     // odometry scale (wheel radius, slip) prior around 1
  double scale_walk_std = 0.002;     // change of the scale between segments
  double scale_segment_m = 5.0;      // travel per scale variable
  bool encoder = false;              // add odometry/encoder.csv increments
  double encoder_std_m = 0.002;      // encoder increment noise, m per sqrt(m) (own scale segments)
  std::string tag_prior = "auto";    // auto: rfid/tags.csv when present; none; or a file epc,chainage_m[,std_m]
  double tag_prior_std_m = 0.06;     // std of a prior tag position without a std_m column
  std::string loss = "cauchy";       // cauchy | huber | none, on the matching factors
  double loss_scale = 2.0;           // in match sigmas
  int false_matches = 0;             // robustness tests: inject this many random high-confidence matches
  long false_match_seed = 1;
  double max_gap_m = 3.0;            // warn when no match covers this much travel
  double min_match_rate = 0.15;      // fewer accepted windows than this fraction: the lab model does not fit -> error
  double max_outlier_frac = 0.12;    // more matches than this fraction off the solution (> 3 std): the model does not fit -> error
  int threads = 0;                   // solver and search threads, 0: one per core
  bool no_std = false;               // skip the covariance (std_m columns = 0)
  std::string matches_csv;           // tool: also write every match (diagnostics)
  std::string handover_model;        // tool: also write the lab model file moved onto the solved tag map (pflocalise)
  std::string plot = "auto";         // tool: the matches PNG: auto (<poses-out without .csv>.matches.png), none, or a path

  void register_options(cli::OptionSet& set);  // the tool's flags (rfid/rfidslam.cpp)
};

struct SlamTagPrior {
  std::string epc;
  double chainage_m = 0;
  double std_m = 0;
};

struct SlamInput {
  deploy::DeploymentMeta meta;
  std::vector<deploy::RfidRead> reads;
  std::vector<deploy::SpeedCmd> cmd;
  std::vector<deploy::OdomSample> encoder;  // used when options.encoder
  std::vector<SlamTagPrior> tag_priors;     // empty: none
  std::string reads_path = "rfid/reads.csv";  // for messages
};

struct SlamMatch {
  double t_s = 0;            // window centre time
  int tag = -1;              // index into SlamResult::tags
  int antenna = 0;
  double offset_m = 0;       // measured robot offset from the tag in the robot frame (direction * (x - tag))
  double ncc = 0, eta = 0, confidence = 0, std_m = 0;
  int reads = 0;
  bool injected = false;     // a false match put in by --false-matches
  bool phase = false;        // from the phase (ncc then holds the phase coherence)
  double residual_m = 0;     // after the solve
  bool outlier = false;      // |residual| > 3 std after the solve
};

struct SlamTag {
  std::string epc;
  double chainage_m = 0, std_m = 0;
  int matches = 0;           // inlier matches
};

struct SlamResult {
  std::vector<deploy::PoseSample> poses;  // at the keyframes
  std::vector<SlamTag> tags;              // tags with at least one inlier match, by chainage
  std::vector<SlamMatch> matches;         // of the last iteration
  std::vector<std::string> all_epcs;      // tag index -> EPC (matches refer to these)
  nlohmann::json summary;
};

SlamResult run_slam(const SlamInput& in, const SignalModel& model, const SlamOptions& opt);

}  // namespace pipescan::rfid
