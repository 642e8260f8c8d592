// raycast's streamed reader of triangulate's points.ply (profile/raycast.cpp) through
// run_raycast on a small fixture deployment.
#include <filesystem>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/ply.hpp"
#include "pipescan/profile/raycast.hpp"
#include "support.hpp"

using namespace pipescan;

namespace {

std::string g_dep;

// A deployment with frames 0..19 at 10 Hz and an encoder at 0.1 m/s: what raycast needs besides
// the points.
void make_deployment() {
  g_dep = fuzz::scratch_dir() + "/dep";
  for (const char* d : {"/frames/left", "/frames/right"}) std::filesystem::create_directories(g_dep + d);
  std::filesystem::create_directories(g_dep + "/odometry");
  deploy::DeploymentMeta meta;
  meta.pipe_id = "FUZZ-445";
  meta.stage = "lab";
  meta.date = "2026-01-01";
  meta.nominal_diameter_mm = 445;
  deploy::write_deployment_yml(g_dep + "/deployment.yml", meta);
  std::vector<deploy::FrameStamp> frames;
  std::vector<deploy::OdomSample> enc;
  for (long i = 0; i < 20; ++i) {
    frames.push_back({i, 0.1 * double(i)});
    enc.push_back({0.1 * double(i), 0.01 * double(i)});
  }
  deploy::write_frames_csv(g_dep + "/frames/frames.csv", frames);
  deploy::write_odometry_csv(g_dep + "/odometry/encoder.csv", enc);
}

}  // namespace

PIPESCAN_FUZZ_TARGET(points_ply, nullptr, make_deployment) {
  const std::string path = fuzz::write_input("points.ply", data, size);
  profile::RaycastOptions opt;
  // Small rings and windows, so that fuzzed points reach the fits and the casts.
  opt.min_points = 8;
  opt.rays = 72;
  opt.window = 2;
  opt.max_gap_deg = 30;  // the seeds keep about 30 points of each ring
  fuzz::expect_clean([&] { profile::run_raycast(g_dep, path, fuzz::scratch_dir() + "/rings", opt); });
}
