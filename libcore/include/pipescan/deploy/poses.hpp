#pragma once
// The common pose file (docs/layout.md#pose-files): what pflocalise, rfidslam and the encoder
// export write, and what raycast (--poses) and align-scans read.
//   t_s,chainage_m,std_m[,extra columns]
// chainage_m is the chainage of the left IR camera's optical centre (the contract's robot
// reference point), in the pipe's fixed frame (start_chainage_m and direction already applied).
// std_m is the 1-sigma uncertainty of chainage_m (0 for exact truth). Readers also accept a file
// without the std_m column (std_m then reads 0 and has_std is false).
#include <string>
#include <vector>

namespace pipescan::deploy {

struct PoseSample {
  double t_s = 0;
  double chainage_m = 0;
  double std_m = 0;
};

struct PoseTrack {
  std::vector<PoseSample> samples;  // t_s non-decreasing
  bool has_std = false;             // the file had a std_m column

  bool empty() const { return samples.empty(); }
  // Chainage at time t by linear interpolation; clamped to the first/last sample outside.
  double chainage_at(double t_s) const;
  double std_at(double t_s) const;
};

// Reads a pose file: header t_s,chainage_m[,std_m,...]; t_s non-decreasing, finite values,
// std_m >= 0. Throws DataError naming file, line and column; an empty file is an error.
PoseTrack read_poses_csv(const std::string& path);

// Writes atomically. `source` is not written into the CSV (the sidecar says it); rows are checked
// like the reader checks them, so a written file always reads back.
void write_poses_csv(const std::string& path, const std::vector<PoseSample>& rows);

// Encoder distance -> pose track in chainage: chainage = start_chainage_m + direction * distance_m,
// std_m = `drift_frac` * |distance travelled so far| (a wheel encoder's error grows with travel;
// the default 1.7 % matches the thesis's 0.82 m after 50 m).
struct OdomSample;
std::vector<PoseSample> poses_from_encoder(const std::vector<OdomSample>& encoder, double start_chainage_m,
                                           int direction, double drift_frac = 0.017);

// distance_m of an odometry log (encoder.csv, laser.csv; t_s non-decreasing, not empty) at t by
// linear interpolation, clamped to the first/last sample outside the log's time range.
double distance_at(const std::vector<OdomSample>& odometry, double t_s);

}  // namespace pipescan::deploy
