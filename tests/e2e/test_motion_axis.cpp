// The pipe axis from the camera's motion (profile/motion_axis.hpp) on pipesim renders of oval
// pipes with a tilted robot, against truth/pose.csv: per pair of frames and per window.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/profile/motion_axis.hpp"
#include "pipescan/sim/world.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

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
  if (const char* r = std::getenv("MA_LIGHT")) opt.light_sigma_px = std::atof(r);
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
    // A yawing robot biases the travel direction alone (~10x the turn over a pair; the
    // inclinometer gives the pitch and roll turns, not yaw's): the varying scene is held to what
    // it gives; raycast takes the bias out with the ring centres' drift (TiltOvality below,
    // docs/profiling.md#pipe-axis-from-motion).
    EXPECT_LT(worst(e.window_travel), g.varying ? 0.6 : 0.3) << g.name;
    EXPECT_LT(worst(e.window_axis), g.varying ? 0.6 : 0.3) << g.name;
  }
}

// ---------- raycast with the motion axis (docs/profiling.md#tilt-and-ovality) ----------

namespace {

// The grid's renders with triangulate's points (the same renders as the test above where the
// scene is the same).
std::string with_points(const std::string& scene) {
  return test::cached_simulation("tilt-ovality", scene, "--frames-from-m 0.35 --frames-to-m 0.50",
                                 {"pipesim", "triangulate"}, [](const std::string& dir) {
                                   auto t = test::run_tool("triangulate", "'" + dir + "' '" + dir + "/derived/points.ply'");
                                   if (t.exit_code != 0) ADD_FAILURE() << "triangulate failed: " << t.err;
                                   return t.exit_code == 0;
                                 });
}

nlohmann::json raycast_summary(const std::string& dep, const std::string& out, const std::string& args) {
  auto r = test::run_tool("raycast", "-q " + args + " '" + dep + "' '" + dep + "/derived/points.ply' '" + out + "'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  if (r.exit_code != 0) return nlohmann::json::object();
  return nlohmann::json::parse(test::read_file(out + "/rings.csv.meta.json"))["summary"];
}

// A ring's ovality (Dmax - Dmin) / Dmean, in %, from the centred ellipse fitted to its
// opposite-ray diameters: 1 / D^2 = p0 + p1 cos 2t + p2 sin 2t is exact for an ellipse (the
// raw extremes of 500 diameters carry the wall's roughness, docs/profiling.md#raycast).
std::map<long, double> ellipse_ovality_pct(const std::string& profiles_csv) {
  const Table prof = test::read_csv(profiles_csv);
  std::map<long, std::vector<double>> radius;
  for (size_t i = 1; i < prof.size(); ++i)
    radius[std::stol(prof[i][0])].push_back(prof[i][3].empty() ? NAN : std::stod(prof[i][3]));
  std::map<long, double> out;
  for (const auto& [frame, r] : radius) {
    const size_t n = r.size(), h = n / 2;
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (size_t j = 0; j < h; ++j) {
      const double D = r[j] + r[j + h];
      if (!std::isfinite(D)) continue;
      const double t = 2 * 3.14159265358979323846 * double(j) / double(n);
      const Eigen::Vector3d x(1, std::cos(2 * t), std::sin(2 * t));
      A += x * x.transpose();
      b += x / (D * D);
    }
    const Eigen::Vector3d p = A.ldlt().solve(b);
    const double amp = std::hypot(p[1], p[2]);
    const double dmax = 1 / std::sqrt(p[0] - amp), dmin = 1 / std::sqrt(p[0] + amp);
    out[frame] = 100 * (dmax - dmin) / (0.5 * (dmax + dmin));
  }
  return out;
}

struct RingErrors {
  double ovality_med = NAN, ovality_worst = 0, diameter_worst = 0, angle_worst = 0, angle_med = NAN;
  size_t rings = 0;
};

// Per ring against truth: the ellipse ovality against the scene's, d_mean_mm against twice the
// mean true radius at the ring's chainage (truth/radius_map.csv), and the combined pitch/yaw
// error hypot(pitch - true, yaw - true) against truth/pose.csv.
RingErrors ring_errors(const std::string& dep, const std::string& out, double oval_pct) {
  RingErrors e;
  const Table rings = test::read_csv(out + "/rings.csv"), pose = test::read_csv(dep + "/truth/pose.csv");
  const Table rmap = test::read_csv(dep + "/truth/radius_map.csv");
  const std::map<long, double> ov = ellipse_ovality_pct(out + "/profiles.csv");
  const int cf = test::csv_col(rings, "frame"), ct = test::csv_col(rings, "t_s"), cc = test::csv_col(rings, "chainage_m");
  const int cp = test::csv_col(rings, "pitch_deg"), cy = test::csv_col(rings, "yaw_deg"), cd = test::csv_col(rings, "d_mean_mm");
  std::vector<double> ovs, angles;
  for (size_t i = 1; i < rings.size(); ++i) {
    const double t = std::stod(rings[i][size_t(ct)]), ch = std::stod(rings[i][size_t(cc)]);
    const auto& p = pose[row_at(pose, t)];
    const double da = std::hypot(std::stod(rings[i][size_t(cp)]) - std::stod(p[5]), std::stod(rings[i][size_t(cy)]) - std::stod(p[4]));
    size_t m = 1;
    for (size_t k = 1; k < rmap.size(); ++k)
      if (std::abs(std::stod(rmap[k][0]) - ch) < std::abs(std::stod(rmap[m][0]) - ch)) m = k;
    double sum = 0;
    for (size_t k = 1; k < rmap[m].size(); ++k) sum += std::stod(rmap[m][k]);
    const double d_true = 2 * sum / double(rmap[m].size() - 1);
    const double o = ov.at(std::stol(rings[i][size_t(cf)]));
    e.ovality_worst = std::max(e.ovality_worst, std::abs(o - oval_pct));
    e.diameter_worst = std::max(e.diameter_worst, std::abs(std::stod(rings[i][size_t(cd)]) - d_true));
    e.angle_worst = std::max(e.angle_worst, da);
    ovs.push_back(o);
    angles.push_back(da);
  }
  e.rings = ovs.size();
  e.ovality_med = median(ovs);
  e.angle_med = median(angles);
  return e;
}

}  // namespace

// The grid: oval 1 and 3 %, major axis at 0, 45 and 90 deg, the robot straight, at
// yaw 6 / pitch -4 and swinging slowly about it; 22 frames each. raycast's default (the motion
// axis) against truth; --orientation cylinder beside it for the table and for the ovality range
// it states without a motion axis, which must hold the truth.
TEST(TiltOvality, MotionAxisSeparatesTiltFromOvality) {
  const GridScene grid[] = {
      {"oval 1 %, axis 0, yaw 6 pitch -4", 1.0, 0, 6, -4, false},
      {"oval 3 %, axis 90, yaw 6 pitch -4", 3.0, 90, 6, -4, false},
      {"oval 3 %, axis 0, straight", 3.0, 0, 0, 0, false},
      {"oval 1 %, axis 45, straight", 1.0, 45, 0, 0, false},
      {"oval 3 %, axis 45, yaw 6 pitch -4", 3.0, 45, 6, -4, false},
      {"oval 1 %, axis 90, varying about 6/-4", 1.0, 90, 6, -4, true},
  };
  const char* only = std::getenv("MA_ONLY");
  for (const GridScene& g : grid) {
    if (only && std::string(g.name).find(only) == std::string::npos) continue;
    const std::string dep = with_points(tilt_scene(g.oval_pct, g.axis_deg, g.yaw_deg, g.pitch_deg, g.varying));
    ASSERT_FALSE(dep.empty());
    test::TempDir tmp;
    const nlohmann::json sm = raycast_summary(dep, tmp.file("motion"), "");
    // The varying scene's tilt reaches 9.7 deg: the range is asked for tilts up to 10.
    const nlohmann::json sc = raycast_summary(dep, tmp.file("cylinder"), "--orientation cylinder --max-tilt-deg 10");
    ASSERT_EQ(sm.value("orientation", ""), "motion") << g.name << ": " << sm.dump();
    ASSERT_EQ(sc.value("orientation", ""), "cylinder") << g.name;
    EXPECT_EQ(sm["motion_axis"].value("rings_from_cylinder", -1), 0) << g.name;
    EXPECT_EQ(sm["motion_axis"].value("rings_with_centre_drift", -1), 23) << g.name;
    EXPECT_FALSE(sm.contains("tilt_ovality_ambiguity")) << g.name;
    const RingErrors m = ring_errors(dep, tmp.file("motion"), g.oval_pct);
    const RingErrors c = ring_errors(dep, tmp.file("cylinder"), g.oval_pct);
    const auto& amb = sc["tilt_ovality_ambiguity"];
    const double lo = amb["ovality_pct_range"][0].get<double>(), hi = amb["ovality_pct_range"][1].get<double>();
    std::printf("| %s | %zu | %.3f (%.3f) | %.3f | %.3f (%.3f) | %.3f (%.3f) | %.3f | %.3f (%.3f) | %.2f-%.2f |\n",
                g.name, m.rings, m.ovality_med, m.ovality_worst, m.diameter_worst, m.angle_med, m.angle_worst,
                c.ovality_med, c.ovality_worst, c.diameter_worst, c.angle_med, c.angle_worst, lo, hi);
    EXPECT_EQ(m.rings, 23u) << g.name;
    // The targets, the turning robot included: its yaw turns bias the travel direction,
    // and the ring centres' drift takes that out (an axis off by d stretches a cut at tilt t by
    // ~d tan t; docs/profiling.md#tilt-and-ovality).
    EXPECT_LT(m.ovality_worst, 0.15) << g.name;
    EXPECT_LT(m.diameter_worst, 0.5) << g.name;
    EXPECT_LT(m.angle_worst, 0.3) << g.name;
    // Without the motion axis the truth lies in the range stated.
    EXPECT_LE(lo, g.oval_pct) << g.name;
    EXPECT_GE(hi, g.oval_pct) << g.name;
    // No false defects: a clean oval pipe, the stretch's first and last 28 mm holding arcs of
    // its tilted end rings (docs/defects.md, "Baseline": 2-8 mm features there before).
    auto d = test::run_tool("defects", "-q '" + dep + "' '" + tmp.file("motion") + "' '" + tmp.file("maps") + "'");
    ASSERT_EQ(d.exit_code, 0) << g.name << ": " << d.err;
    const Table defects = test::read_csv(tmp.file("maps/defects.csv"));
    for (size_t k = 1; k < defects.size(); ++k)
      ADD_FAILURE() << g.name << ": false " << defects[k][1] << " " << defects[k][size_t(test::csv_col(defects, "peak_mm"))]
                    << " mm at " << defects[k][size_t(test::csv_col(defects, "centre_chainage_m"))] << " m";
  }
}

// Without colour frames raycast falls back to the cylinder fits and says so: the reason and
// the ovality range in the summary (the orientation test's render, no RGB).
TEST(TiltOvality, WithoutColourFramesTheOvalityIsARange) {
  const std::string dep = test::cached_simulation(
      "raycast", test::read_file(test::source_dir() + "/tests/data/scenes/orient-both.yml"), "--frames-max 20 --no-rgb",
      {"pipesim", "triangulate"}, [](const std::string& dir) {
        auto t = test::run_tool("triangulate", "'" + dir + "' '" + dir + "/derived/points.ply'");
        if (t.exit_code != 0) ADD_FAILURE() << "triangulate failed: " << t.err;
        return t.exit_code == 0;
      });
  ASSERT_FALSE(dep.empty());
  test::TempDir tmp;
  const nlohmann::json s = raycast_summary(dep, tmp.file("rings"), "");
  EXPECT_EQ(s.value("orientation", ""), "cylinder");
  EXPECT_EQ(s.value("orientation_requested", ""), "motion");
  EXPECT_NE(s.value("orientation_fallback", "").find("no colour frames"), std::string::npos) << s.dump();
  ASSERT_TRUE(s.contains("tilt_ovality_ambiguity"));
  const auto& a = s["tilt_ovality_ambiguity"];
  const double lo = a["ovality_pct_range"][0].get<double>(), hi = a["ovality_pct_range"][1].get<double>();
  std::printf("round pipe at yaw 8 / pitch -6 (10 deg), no colour frames: ellipse %.3f %%, range %.3f-%.3f %%, "
              "round-pipe tilt %.3f deg\n",
              a["ellipse_ovality_pct"].get<double>(), lo, hi, a["round_pipe_tilt_deg"].get<double>());
  // A 10 deg tilt is past the 8 deg the range assumes: the cut is more oval than a round pipe at
  // 8 deg gives, so the range's floor is above 0 and the round pipe's tilt says why.
  EXPECT_LE(lo, hi);
  EXPECT_GT(a["round_pipe_tilt_deg"].get<double>(), 9.5);
  const nlohmann::json wide = raycast_summary(dep, tmp.file("wide"), "--max-tilt-deg 12");
  EXPECT_DOUBLE_EQ(wide["tilt_ovality_ambiguity"]["ovality_pct_range"][0].get<double>(), 0.0);
}

}}  // namespace PIPESCAN_TEST_UNIT
