// The deployment's CSV logs and the pose file (deploy/logs.cpp, deploy/poses.cpp over
// io::CsvReader), and what the tools do first with what they read (interpolation).
#include <cmath>
#include <vector>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/poses.hpp"
#include "support.hpp"

using namespace pipescan;

namespace {

// Times across and beyond a log, for the interpolations the tools run on what a reader let in
// (under the sanitizers; whether huge values should be refused is the readers' range checks).
std::vector<double> probe_times(double t0, double t1) {
  std::vector<double> out;
  for (double f : {-0.5, 0.0, 0.37, 1.0, 1.5})
    if (std::isfinite(t0 + f * (t1 - t0))) out.push_back(t0 + f * (t1 - t0));
  return out;
}
volatile double g_sink;

}  // namespace

PIPESCAN_FUZZ_TARGET(frames_csv, nullptr, nullptr) {
  const std::string path = fuzz::write_input("frames.csv", data, size);
  fuzz::expect_clean([&] { deploy::read_frames_csv(path); });
}

PIPESCAN_FUZZ_TARGET(odometry_csv, nullptr, nullptr) {
  const std::string path = fuzz::write_input("encoder.csv", data, size);
  fuzz::expect_clean([&] {
    const auto rows = deploy::read_odometry_csv(path);
    if (rows.empty()) return;
    for (double t : probe_times(rows.front().t_s, rows.back().t_s)) g_sink = deploy::distance_at(rows, t);
    deploy::poses_from_encoder(rows, 12.5, -1);
  });
}

PIPESCAN_FUZZ_TARGET(cmd_csv, nullptr, nullptr) {
  const std::string path = fuzz::write_input("cmd.csv", data, size);
  fuzz::expect_clean([&] { deploy::read_cmd_csv(path); });
}

PIPESCAN_FUZZ_TARGET(imu_csv, nullptr, nullptr) {
  const std::string path = fuzz::write_input("imu.csv", data, size);
  fuzz::expect_clean([&] { deploy::read_imu_csv(path); });
}

PIPESCAN_FUZZ_TARGET(reads_csv, nullptr, nullptr) {
  const std::string path = fuzz::write_input("reads.csv", data, size);
  fuzz::expect_clean([&] { deploy::read_reads_csv(path); });
}

PIPESCAN_FUZZ_TARGET(tags_csv, nullptr, nullptr) {
  const std::string path = fuzz::write_input("tags.csv", data, size);
  fuzz::expect_clean([&] { deploy::read_tags_csv(path); });
}

PIPESCAN_FUZZ_TARGET(poses_csv, nullptr, nullptr) {
  const std::string path = fuzz::write_input("poses.csv", data, size);
  fuzz::expect_clean([&] {
    const deploy::PoseTrack track = deploy::read_poses_csv(path);
    if (track.empty()) return;
    for (double t : probe_times(track.samples.front().t_s, track.samples.back().t_s))
      g_sink = track.chainage_at(t) + track.std_at(t);
  });
}
