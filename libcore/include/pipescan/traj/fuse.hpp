#pragma once
// One trajectory from every pose source a deployment has (docs/trajectory.md).
// A linear Kalman filter with a Rauch-Tung-Striebel backward pass on a regular time grid:
//   state       x = (chainage_m, s): the robot's chainage and the motion source's scale error
//   motion      chainage_k = chainage_k-1 + (1 + s) dm_k + w,   w ~ N(0, slip_m^2 |dm_k|)
//               s_k = s_k-1 + N(0, scale_walk^2 |dm_k|)         (dm_k: the motion source's increment)
//   start       chainage_0 ~ N(motion chainage at t0, start_std_m^2), s_0 ~ N(0, scale_prior^2)
//   measurements each absolute source's rows (pflocalise, rfidslam, a surveyed pose file), one per
//               row at its nearest grid time, value interpolated there: z = chainage + b_j + white
//               noise (floor_m); b_j, the source's error, is a Gauss-Markov state with correlation
//               time source_tau_s and sigma inflate x its std_m; Huber-reweighted passes against
//               outliers.
// The motion source is the wheel encoder (or any relative track, e.g. visual odometry): locally
// accurate, drifting without bound. The absolute sources anchor it; where none covers the run
// the result is the motion source with the uncertainty its drift model gives. Deterministic.
#include <string>
#include <vector>

#include "pipescan/deploy/poses.hpp"

namespace pipescan::cli {
class OptionSet;
}

namespace pipescan::traj {

struct FuseOptions {
  double dt_s = 0.1;             // grid spacing of the output rows
  double start_std_m = 0.05;     // the start's chainage: the robot is placed at a known point
  double scale_prior = 0.017;    // prior std of the motion source's scale error (wheel radius, slip)
  double scale_walk = 3e-3;      // random walk of that scale error, per sqrt(m) travelled
  double slip_m = 1e-3;          // position noise of the motion increments, m per sqrt(m) travelled
  double floor_m = 0.0005;       // added in quadrature to every absolute source's std
  double huber_k = 3;            // measurement residuals beyond this many sigmas are down-weighted (0: off)
  int iterations = 5;            // reweighting passes
  double source_tau_s = 5;       // correlation time of an absolute source's error (Gauss-Markov state)
  double coverage_s = 2;         // a row is "covered" by a source with a measurement within this time
  long max_rows = 2000000;       // refuse a time span that would need more rows (a bad time value)

  void register_options(cli::OptionSet& set);
  void validate() const;  // throws UsageError
};

// An absolute pose source: its rows (t_s non-decreasing, std_m >= 0) and its variance multiplier
// (a filter's consecutive rows are correlated: pflocalise's rows are inflated by 1.5).
struct AbsoluteSource {
  std::string name;   // "pf", "slam", "file"
  std::string path;   // for messages
  std::vector<deploy::PoseSample> rows;
  double inflate = 1.5;
};

struct FusedRow {
  double t_s = 0;
  double chainage_m = 0;
  double std_m = 0;
  double motion_chainage_m = 0;  // the motion source alone (encoder-only chainage)
  std::string source;            // the absolute sources covering this row ("pf", "pf+slam"), or the motion source's name
};

struct SourceStats {
  std::string name;
  long rows = 0;           // rows in the file
  long used = 0;           // measurements applied (one per row inside the motion span)
  long outside = 0;        // rows outside the motion source's time span (ignored)
  long outliers = 0;       // measurements down-weighted in the last pass
  double covered_fraction = 0;  // of the output rows
  double rms_residual_m = 0;    // measurement minus fused, RMS over the used rows
};

struct FuseResult {
  std::vector<FusedRow> rows;
  std::vector<SourceStats> sources;
  double std_median_m = 0, std_p95_m = 0, std_max_m = 0;
  double max_motion_offset_m = 0;  // largest |fused - motion-only|: what the motion source alone would have been off by
  double scale_end = 0, scale_end_std = 0;
};

// motion: the motion source as a chainage track (deploy::poses_from_encoder: start_chainage_m
// and direction applied), at least two rows. `motion_name` labels the uncovered rows. Throws
// DataError naming the source (path) for non-finite values, time going backwards, a time span
// beyond max_rows, or an absolute source that does not overlap the motion source in time.
FuseResult fuse_trajectory(const std::vector<deploy::PoseSample>& motion, const std::string& motion_name,
                           const std::string& motion_path, const std::vector<AbsoluteSource>& sources,
                           const FuseOptions& opt);

}  // namespace pipescan::traj
