// The pipe axis from the camera's motion (profile/motion_axis.hpp) on pipesim renders of oval
// pipes with a tilted robot, against truth/pose.csv: per pair of frames and per window.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/profile/motion_axis.hpp"
#include "pipescan/sim/world.hpp"
#include "test_support.hpp"

using namespace pipescan;

namespace {

using Table = test::CsvTable;
constexpr double kDeg = 3.14159265358979323846 / 180.0;

// A grid scene: a 445 mm pipe `oval_pct` oval (major axis at `axis_deg`), the robot at a
// constant yaw/pitch (or, with `varying`, swinging slowly about it), no roll.
std::string tilt_scene(double oval_pct, double axis_deg, double yaw_deg, double pitch_deg, bool varying) {
  const double D = 445, h = D * oval_pct / 200;
  char ov[160];
  std::snprintf(ov, sizeof ov, "  ovality: { major_mm: %.4f, minor_mm: %.4f, axis_deg: %g }\n", D + h, D - h, axis_deg);
  char tilt[240];
  if (varying)
    std::snprintf(tilt, sizeof tilt,
                  "  yaw_deg: { mean: %g, amp: 2.0, period_m: 8.0 }\n  pitch_deg: { mean: %g, amp: 1.5, period_m: 10.0 }\n",
                  yaw_deg, pitch_deg);
  else
    std::snprintf(tilt, sizeof tilt, "  yaw_deg: %g\n  pitch_deg: %g\n", yaw_deg, pitch_deg);
  return std::string("%YAML:1.0\n") +
         "deployment:\n  pipe_id: \"OVAL-TILT\"\n  stage: \"lab\"\n  date: \"2026-12-24\"\n"
         "pipe:\n  nominal_diameter_mm: 445\n  length_m: 1.5\n" +
         (oval_pct > 0 ? std::string(ov) : std::string()) +
         "  geometry_seed: 19\n  roughness_mm: 0.15\n"
         "robot:\n  start_chainage_m: 0.20\n  speed_mps: 0.2\n  travel_m: 0.6\n  accel_mps2: 1.0\n"
         "  idle_start_s: 0.05\n  idle_end_s: 0.05\n" +
         tilt + "  roll_deg: 0\n" +
         "cameras:\n  hfov_deg: 125\n  laser: { distance_mm: 300 }\nrfid:\n  enabled: 0\n";
}

sim::RobotPose pose_row(const Table& pose, size_t row) {
  const auto& p = pose[row];
  sim::RobotPose r;
  r.t_s = std::stod(p[0]);
  r.chainage_m = std::stod(p[1]);
  r.lateral_x_mm = std::stod(p[2]);
  r.lateral_y_mm = std::stod(p[3]);
  r.yaw_deg = std::stod(p[4]);
  r.pitch_deg = std::stod(p[5]);
  r.roll_deg = std::stod(p[6]);
  r.facing = std::stoi(p[7]);
  return r;
}
size_t row_at(const Table& pose, double t) {
  size_t best = 1;
  for (size_t j = 1; j < pose.size(); ++j)
    if (std::abs(std::stod(pose[j][0]) - t) < std::abs(std::stod(pose[best][0]) - t)) best = j;
  return best;
}
double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDeg;
}

struct AxisErrors {
  std::vector<double> pair_axis, pair_travel, window_axis, window_travel, window_sem;
  double rot_med = 0, true_rot_med = 0;
  int ok = 0;
};

// Per pair: the estimated direction against the true axis (at the pair's mid time) and
// against the camera's true travel between the two frames; per frame a: the window's, against
// the true axis there and against the mean true travel of the window's pairs.
AxisErrors axis_errors(const std::string& dep, const profile::MotionAxes& m, long half) {
  const Table pose = test::read_csv(dep + "/truth/pose.csv");
  AxisErrors e;
  std::vector<double> rot, true_rot;
  auto true_axis = [&](double t) {
    const sim::RobotPose p = pose_row(pose, row_at(pose, t));
    return Eigen::Vector3d(sim::pipe_from_camera(p).linear().transpose() * Eigen::Vector3d(0, 0, p.facing));
  };
  std::vector<Eigen::Vector3d> travel(m.pairs.size(), Eigen::Vector3d::Zero());
  for (size_t k = 0; k < m.pairs.size(); ++k) {
    const profile::MotionPair& p = m.pairs[k];
    if (!p.ok) continue;
    ++e.ok;
    const sim::RobotPose a = pose_row(pose, row_at(pose, p.t_a_s)), b = pose_row(pose, row_at(pose, p.t_b_s));
    const Eigen::Isometry3d Ta = sim::pipe_from_camera(a), Tb = sim::pipe_from_camera(b);
    travel[k] = (Ta.linear().transpose() * (Tb.translation() - Ta.translation())).normalized();
    e.pair_axis.push_back(angle_deg(p.dir_left, true_axis(0.5 * (p.t_a_s + p.t_b_s))));
    e.pair_travel.push_back(angle_deg(p.dir_left, travel[k]));
    rot.push_back(p.rotation_deg);
    true_rot.push_back(Eigen::AngleAxisd(Tb.linear().transpose() * Ta.linear()).angle() / kDeg);
  }
  for (const profile::MotionPair& p : m.pairs) {
    if (!p.ok) continue;
    const profile::WindowAxis w = profile::window_axis(m.pairs, p.frame_a, half);
    if (!w.ok) continue;
    Eigen::Vector3d tr = Eigen::Vector3d::Zero();
    for (size_t k = 0; k < m.pairs.size(); ++k)
      if (m.pairs[k].ok && m.pairs[k].frame_a <= p.frame_a + half && m.pairs[k].frame_b >= p.frame_a - half) tr += travel[k];
    e.window_axis.push_back(angle_deg(w.axis, true_axis(p.t_a_s)));
    e.window_travel.push_back(angle_deg(w.axis, tr));
    e.window_sem.push_back(w.sem_deg);
  }
  if (!rot.empty()) {
    std::nth_element(rot.begin(), rot.begin() + long(rot.size() / 2), rot.end());
    e.rot_med = rot[rot.size() / 2];
    std::nth_element(true_rot.begin(), true_rot.begin() + long(true_rot.size() / 2), true_rot.end());
    e.true_rot_med = true_rot[true_rot.size() / 2];
  }
  return e;
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}
double worst(const std::vector<double>& v) { return v.empty() ? NAN : *std::max_element(v.begin(), v.end()); }

struct GridScene {
  const char* name;
  double oval_pct, axis_deg, yaw_deg, pitch_deg;
  bool varying;
};

profile::MotionAxisOptions options_from_env() {
  profile::MotionAxisOptions opt;
  if (const char* r = std::getenv("MA_ROT")) opt.rotation = std::atoi(r) != 0;
  if (const char* r = std::getenv("MA_TRAVEL")) opt.pair_travel_mm = std::atof(r);
  if (const char* r = std::getenv("MA_RANSAC")) opt.ransac_deg = std::atof(r);
  if (const char* r = std::getenv("MA_TAN")) opt.min_tan = std::atof(r);
  if (const char* r = std::getenv("MA_MAXTAN")) opt.max_tan = std::atof(r);
  if (const char* r = std::getenv("MA_IMU")) opt.imu_turn = std::atoi(r) != 0;
  if (const char* r = std::getenv("MA_WIN")) opt.window_frames = std::atoi(r);
  if (const char* r = std::getenv("MA_FB")) opt.max_fb_px = std::atof(r);
  return opt;
}

}  // namespace

// The grid: oval 1 % and 3 % (major axis at 0 and 90 deg), robot straight, at yaw 6 / pitch -4,
// and swinging slowly about it (with roll). 22 frames (0.15 m) each.
TEST(MotionAxis, AxisFromColourFramesOnOvalPipesWithTiltedRobot) {
  const GridScene grid[] = {
      {"oval 1 %, axis 0, yaw 6 pitch -4", 1.0, 0, 6, -4, false},
      {"oval 3 %, axis 90, yaw 6 pitch -4", 3.0, 90, 6, -4, false},
      {"oval 3 %, axis 0, straight", 3.0, 0, 0, 0, false},
      {"oval 1 %, axis 90, varying about 6/-4", 1.0, 90, 6, -4, true},
  };
  const profile::MotionAxisOptions opt = options_from_env();
  const char* only = std::getenv("MA_ONLY");
  for (const GridScene& g : grid) {
    if (only && std::string(g.name).find(only) == std::string::npos) continue;
    const std::string scene = tilt_scene(g.oval_pct, g.axis_deg, g.yaw_deg, g.pitch_deg, g.varying);
    const std::string dep = test::cached_simulation("motion", scene, "--frames-from-m 0.35 --frames-to-m 0.50");
    ASSERT_FALSE(dep.empty());
    const profile::MotionAxes m = profile::estimate_motion_axes(deploy::Deployment::open(dep), opt);
    ASSERT_TRUE(m.why.empty()) << g.name << ": " << m.why;
    const AxisErrors e = axis_errors(dep, m, opt.window_frames);
    if (std::getenv("MA_VERBOSE"))
      for (const auto& p : m.pairs)
        std::printf("  pair %ld-%ld inliers %d/%d rms %.4f deg turn %.3f deg\n", p.frame_a, p.frame_b,
                    p.inliers, p.tracks, p.rms_deg, p.rotation_deg);
    std::printf("%s: gap %d frames, %d of %zu pairs; per pair vs axis median %.3f worst %.3f deg, vs travel median "
                "%.3f worst %.3f; turn median %.3f deg (true %.3f); window vs axis worst %.3f deg, vs travel worst %.3f "
                "(sem %.3f)\n",
                g.name, m.gap, e.ok, m.pairs.size(), median(e.pair_axis), worst(e.pair_axis), median(e.pair_travel),
                worst(e.pair_travel), e.rot_med, e.true_rot_med, worst(e.window_axis), worst(e.window_travel), median(e.window_sem));
    EXPECT_GE(e.ok, 12) << g.name;
    // A yawing robot biases the estimate (~10x the turn over a pair; the inclinometer gives the
    // pitch and roll turns, not yaw's): the varying scene is held to what it gives today
    // (docs/profiling.md#pipe-axis-from-motion).
    EXPECT_LT(worst(e.window_travel), g.varying ? 0.6 : 0.3) << g.name;
    EXPECT_LT(worst(e.window_axis), g.varying ? 0.6 : 0.3) << g.name;
  }
}
