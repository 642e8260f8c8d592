// raycast on synthetic rings: a cylinder cut by the laser plane at known pitch/yaw, lateral
// offset and radius, with noise and a bump; the pipe-frame clock convention and the mirror.
#include <gtest/gtest.h>

#include <cmath>
#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>
#include <random>

#include "pipescan/core/cv_threads.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/io/ply.hpp"
#include "pipescan/profile/raycast.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using Eigen::Vector3d;

namespace {
constexpr double kDeg = M_PI / 180;

// Axis direction in the camera frame for a camera at yaw/pitch to the pipe (sim convention).
Vector3d axis_of(double yaw_deg, double pitch_deg) {
  double y = yaw_deg * kDeg, p = pitch_deg * kDeg;
  return {-std::sin(y), std::sin(p) * std::cos(y), std::cos(p) * std::cos(y)};
}

// Ring points: the cylinder (axis through `lat` along `a`, radius R(clock)) cut by z = 300.
profile::RingPoints ring(double yaw, double pitch, Vector3d lat, double R, double noise, int n = 1440,
                         double bump_clock = -1, double bump_mm = 0) {
  Vector3d a = axis_of(yaw, pitch);
  Vector3d f2 = (Vector3d::UnitY() - a.y() * a).normalized(), f1 = f2.cross(a);
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, noise);
  profile::RingPoints r;
  r.frame = 3;
  for (int i = 0; i < n; ++i) {
    double clock = 360.0 * (i + 0.37) / n;
    double rr = R;
    if (bump_clock >= 0 && std::abs(std::remainder(clock - bump_clock, 360.0)) < 6) rr -= bump_mm;
    // clock 0 = crown (-y), clockwise looking forward: x = r sin, y = -r cos.
    Vector3d radial = std::sin(clock * kDeg) * f1 - std::cos(clock * kDeg) * f2;
    Vector3d base = lat + rr * radial;
    double s = (300 - base.z()) / a.z();
    Vector3d X = base + s * a;
    X += g(rng) * radial;
    r.X.push_back(X);
    r.confidence.push_back(0.9f);
    r.rgb.push_back({100, 110, 120});
  }
  return r;
}
}  // namespace

TEST(Raycast, RecoversYawPitchRadiusAndLateralOffset) {
  profile::RaycastOptions opt;
  for (auto [yaw, pitch] : std::vector<std::pair<double, double>>{{10, 0}, {0, 10}, {8, -6}, {0, 0}, {-3, 2}}) {
    auto r = ring(yaw, pitch, Vector3d(3, -2, 0), 222.5, 0.1);
    auto ax = profile::fit_ring_axis(r, opt);
    ASSERT_TRUE(ax.ok);
    double p = 0, y = 0;
    profile::pitch_yaw_of_axis(ax.axis, p, y);
    EXPECT_NEAR(y, yaw, 0.05) << yaw << " " << pitch;
    EXPECT_NEAR(p, pitch, 0.05) << yaw << " " << pitch;
    auto prof = profile::cast_rays(r, ax, ax.axis, +1, opt);
    ASSERT_TRUE(prof.ok);
    EXPECT_EQ(prof.valid_rays, 1000);
    EXPECT_NEAR(prof.mean_radius_mm, 222.5, 0.02);
    EXPECT_NEAR(prof.d_mean_mm, 445, 0.04);
    // (Dmax - Dmin) over 500 raw diameters includes the extremes of the 0.1 mm noise (~6 sigma).
    EXPECT_LT(prof.ovality_pct, 0.25);
    // The axis passes through (3, -2, 0) in the camera frame: the centre is the axis as seen
    // from the camera (the robot's lateral offset is its negative).
    EXPECT_NEAR(prof.centre_x_mm, 3, 0.2);
    EXPECT_NEAR(prof.centre_y_mm, -2, 0.2);
    EXPECT_NEAR(prof.ahead_mm, 300 / std::cos(std::acos(axis_of(yaw, pitch).z())), 3);
  }
}

TEST(Raycast, OrientationNoneUsesThePlaneNormal) {
  profile::RaycastOptions opt;
  opt.orientation = "none";
  auto r = ring(10, 0, Vector3d::Zero(), 222.5, 0.05);
  auto ax = profile::fit_ring_axis(r, opt);
  ASSERT_TRUE(ax.ok);
  EXPECT_NEAR(ax.axis.z(), 1, 1e-6);
  auto prof = profile::cast_rays(r, ax, ax.normal, +1, opt);
  // Uncorrected, the tilted cut is an ellipse: the diameters differ by D (1/cos 10 - 1).
  EXPECT_NEAR(prof.d_max_mm - prof.d_min_mm, 445 * (1 / std::cos(10 * kDeg) - 1), 0.3);
}

TEST(Raycast, BumpHeightAtItsRayAndClockConvention) {
  profile::RaycastOptions opt;
  auto r = ring(0, 0, Vector3d::Zero(), 222.5, 0.02, 1440, 90, 5.0);  // at 3 o'clock = camera +x
  auto ax = profile::fit_ring_axis(r, opt);
  auto prof = profile::cast_rays(r, ax, ax.axis, +1, opt);
  ASSERT_TRUE(prof.ok);
  EXPECT_NEAR(prof.deviation[250], -5.0, 0.05);  // ray 250 of 1000 = 90 deg
  EXPECT_NEAR(prof.deviation[750], 0.0, 0.05);
  // Facing -1: the camera's right is 9 o'clock.
  auto mirrored = profile::cast_rays(r, ax, ax.axis, -1, opt);
  EXPECT_NEAR(mirrored.deviation[750], -5.0, 0.05);
  EXPECT_NEAR(mirrored.deviation[250], 0.0, 0.05);
}

TEST(Raycast, GapsMakeInvalidRaysWithZeroConfidence) {
  profile::RaycastOptions opt;
  auto r = ring(0, 0, Vector3d::Zero(), 222.5, 0.02);
  profile::RingPoints cut = r;
  cut.X.clear(); cut.confidence.clear(); cut.rgb.clear();
  for (size_t i = 0; i < r.X.size(); ++i) {
    double clock = 360.0 * (double(i) + 0.37) / 1440;
    if (clock > 100 && clock < 110) continue;  // a 10 deg hole
    cut.X.push_back(r.X[i]); cut.confidence.push_back(r.confidence[i]); cut.rgb.push_back(r.rgb[i]);
  }
  auto ax = profile::fit_ring_axis(cut, opt);
  auto prof = profile::cast_rays(cut, ax, ax.axis, +1, opt);
  ASSERT_TRUE(prof.ok);
  EXPECT_NEAR(prof.valid_rays, 1000 - 28, 2);
  EXPECT_EQ(prof.confidence[292], 0.f);  // 105 deg
  EXPECT_TRUE(std::isnan(prof.radius[292]));
}

// ---------- run_raycast on a small deployment: thread-count independence and bad points ----------

namespace {
// deployment.yml, frames.csv (frames `listed`), an encoder, and points.ply with rings for
// `frames` (3 s, pitch/yaw drifting, so the window's axes differ ring to ring).
std::string make_run(const test::TempDir& t, const std::vector<long>& listed, const std::vector<long>& frames) {
  test::write_file(t.file("d/deployment.yml"),
                   "%YAML:1.0\npipe_id: \"T-1\"\nstage: \"pre\"\ndate: \"2026-12-23\"\nnominal_diameter_mm: 445.\n"
                   "start_chainage_m: 2.0\ndirection: 1\nliner: \"\"\n");
  std::string fc = "frame,t_s\n", enc = "t_s,distance_m\n";
  for (long f : listed) fc += std::to_string(f) + "," + std::to_string(0.1 * double(f)) + "\n";
  for (int k = 0; k <= 100; ++k) enc += std::to_string(0.05 * k) + "," + std::to_string(0.01 * k) + "\n";
  test::write_file(t.file("d/frames/frames.csv"), fc);
  test::write_file(t.file("d/odometry/encoder.csv"), enc);
  for (const char* cam : {"left", "right"}) std::filesystem::create_directories(t.file(std::string("d/frames/") + cam));
  const std::string ply = t.file("points.ply");
  io::PlyStreamWriter w(ply, true, {"frame", "confidence"});
  for (long f : frames) {
    auto r = ring(2 + 0.1 * double(f), -1 + 0.05 * double(f), Vector3d(1, -1, 0), 222.5, 0.2, 720);
    for (size_t i = 0; i < r.X.size(); ++i) {
      float s[2] = {float(f), r.confidence[i]};
      w.add(float(r.X[i].x()), float(r.X[i].y()), float(r.X[i].z()), r.rgb[i].data(), s);
    }
  }
  w.finish();
  return ply;
}

std::vector<long> range(long n, long step = 1) {
  std::vector<long> v;
  for (long f = 0; f < n; f += step) v.push_back(f);
  return v;
}
}  // namespace

TEST(RaycastRun, SameBytesWhateverTheThreadCountAndWindow) {
  test::TempDir t;
  const std::string ply = make_run(t, range(40), range(40));
  profile::RaycastOptions opt;
  opt.window = 5;
  std::string first;
  for (int threads : {1, 2, 3, 8}) {
    core::CvThreadScope th(threads);
    const std::string out = t.file("out" + std::to_string(threads));
    auto s = profile::run_raycast(t.file("d"), ply, out, opt);
    EXPECT_EQ(s["rings"], 40) << threads;
    const std::string bytes = test::read_file(out + "/rings.csv") + test::read_file(out + "/profiles.csv") +
                              test::read_file(out + "/cloud.ply");
    if (first.empty()) first = bytes;
    EXPECT_TRUE(bytes == first) << threads << " threads: other bytes than with 1";
  }
  // Rings listed in frames.csv but not in the points (skipped frames) and --frames-max.
  const std::string sparse = make_run(t, range(40), range(40, 3));
  EXPECT_EQ(profile::run_raycast(t.file("d"), sparse, t.file("sparse"), opt)["rings"], 14);
  opt.frames_max = 6;
  EXPECT_EQ(profile::run_raycast(t.file("d"), ply, t.file("max"), opt)["rings"], 6);
  EXPECT_EQ(test::read_csv(t.file("max/rings.csv")).size(), 7u);
}

TEST(RaycastRun, BadPointsAreRefusedWithNoOutputs) {
  test::TempDir t;
  profile::RaycastOptions opt;
  opt.window = 4;
  // A ring whose frame frames.csv does not list: in the middle, and past the listed frames.
  std::vector<long> listed = range(30);
  listed.erase(listed.begin() + 12);
  std::string ply = make_run(t, listed, range(30));
  const std::string frames_csv = t.file("d") + "/frames/frames.csv";
  for (int threads : {1, 2}) {
    core::CvThreadScope th(threads);
    EXPECT_EQ(test::data_error([&] { profile::run_raycast(t.file("d"), ply, t.file("o1"), opt); }),
              ply + ": frames that frames.csv lists, but frame 12 is not in " + frames_csv);
  }
  ply = make_run(t, range(20), range(22));
  EXPECT_EQ(test::data_error([&] { profile::run_raycast(t.file("d"), ply, t.file("o1"), opt); }),
            ply + ": frames that frames.csv lists, but frame 20 is not in " + frames_csv);
  // A truncated body: the vertex named, whatever the thread count.
  ply = make_run(t, range(20), range(20));
  const auto size = std::filesystem::file_size(ply);
  std::filesystem::resize_file(ply, size - 1000);
  for (int threads : {1, 2}) {
    core::CvThreadScope th(threads);
    const std::string msg = test::data_error([&] { profile::run_raycast(t.file("d"), ply, t.file("o1"), opt); });
    EXPECT_NE(msg.find(ply + ": vertex "), std::string::npos) << msg;
    EXPECT_NE(msg.find(" of 14400: file truncated"), std::string::npos) << msg;
  }
  EXPECT_FALSE(std::filesystem::exists(t.file("o1/rings.csv")));
  EXPECT_FALSE(std::filesystem::exists(t.file("o1/profiles.csv")));
  EXPECT_FALSE(std::filesystem::exists(t.file("o1/cloud.ply")));
}

}}  // namespace PIPESCAN_TEST_UNIT
