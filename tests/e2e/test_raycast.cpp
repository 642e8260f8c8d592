// raycast end to end: pipesim -> triangulate -> raycast on small simulated deployments, against
// truth/: mean diameter, valid rays, defect heights at their centre ray, pitch/yaw, cloud.ply.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <unistd.h>
#include <vector>

#include "pipescan/io/ply.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

using Table = test::CsvTable;
using test::read_csv;
const auto col = test::csv_col;

// pipesim + triangulate, cached across test processes by scene text, args and binaries.
std::string prepared(const std::string& scene_text, const std::string& args) {
  return test::cached_simulation("raycast", scene_text, args, {"pipesim", "triangulate"}, [](const std::string& dir) {
    auto t = test::run_tool("triangulate", "'" + dir + "' '" + dir + "/derived/points.ply'");
    if (t.exit_code != 0) ADD_FAILURE() << "triangulate failed: " << t.err;
    return t.exit_code == 0;
  });
}

std::string raycast(const std::string& dep, const std::string& out, const std::string& args = "") {
  auto r = test::run_tool("raycast", args + " '" + dep + "' '" + dep + "/derived/points.ply' '" + out + "'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::printf("%s", r.err.c_str());
  return out;
}

// truth/pose.csv row nearest to t.
std::vector<std::string> pose_at(const Table& pose, double t) {
  size_t best = 1;
  for (size_t j = 1; j < pose.size(); ++j)
    if (std::abs(std::stod(pose[j][0]) - t) < std::abs(std::stod(pose[best][0]) - t)) best = j;
  return pose[best];
}

struct RadiusMap {
  Table m;
  explicit RadiusMap(const std::string& dep) : m(read_csv(dep + "/truth/radius_map.csv")) {}
  size_t row(double ch) const {
    size_t best = 1;
    for (size_t i = 1; i < m.size(); ++i)
      if (std::abs(std::stod(m[i][0]) - ch) < std::abs(std::stod(m[best][0]) - ch)) best = i;
    return best;
  }
  double r(double ch, double clock) const { return std::stod(m[row(ch)][1 + (long(std::lround(clock)) % 360)]); }
  double mean(double ch) const {
    double s = 0;
    size_t i = row(ch);
    for (size_t k = 1; k < m[i].size(); ++k) s += std::stod(m[i][k]);
    return s / double(m[i].size() - 1);
  }
};

std::string scene_file(const std::string& rel) { return test::read_file(test::source_dir() + "/" + rel); }

}  // namespace

TEST(Raycast, LabPipeDiameterValidRaysDefectHeightsAndCloud) {
  const std::string dep = prepared(scene_file("samples/scenes/lab-445.yml"), "--frames-max 30");
  ASSERT_FALSE(dep.empty());
  test::TempDir tmp;
  const std::string out = raycast(dep, tmp.file("rings"));
  Table rings = read_csv(out + "/rings.csv");
  Table prof = read_csv(out + "/profiles.csv");
  Table pose = read_csv(dep + "/truth/pose.csv");
  Table defects = read_csv(dep + "/truth/defects.csv");
  RadiusMap map(dep);
  ASSERT_EQ(rings.size(), 31u);
  ASSERT_EQ(prof.size(), 1 + 30 * 1000u);
  const int cf = col(rings, "frame"), ct = col(rings, "t_s"), cr = col(rings, "mean_radius_mm"),
            cv = col(rings, "valid_rays"), ca = col(rings, "ahead_mm"), cc = col(rings, "chainage_m");
  auto near_defect = [&](double ch) {
    for (size_t i = 1; i < defects.size(); ++i)
      if (std::abs(ch - std::stod(defects[i][3])) * 1000 < std::stod(defects[i][5]) / 2 + 20) return true;
    return false;
  };
  double worst_d = 0, worst_valid = 1, worst_ch = 0;
  size_t clean = 0;
  std::map<long, double> true_ch;  // ring chainage from the true pose
  for (size_t i = 1; i < rings.size(); ++i) {
    auto p = pose_at(pose, std::stod(rings[i][ct]));
    double ch = std::stod(p[1]) + std::stod(rings[i][ca]) / 1000;
    true_ch[std::stol(rings[i][cf])] = ch;
    worst_ch = std::max(worst_ch, std::abs(ch - std::stod(rings[i][cc])));
    if (near_defect(ch)) continue;
    ++clean;
    worst_d = std::max(worst_d, std::abs(2 * std::stod(rings[i][cr]) - 2 * map.mean(ch)));
    worst_valid = std::min(worst_valid, std::stod(rings[i][cv]) / 1000);
  }
  std::printf("lab-445: %zu clean rings: worst mean-diameter error %.3f mm, worst valid rays %.1f %%; "
              "encoder chainage vs truth worst %.1f mm\n", clean, worst_d, 100 * worst_valid, 1000 * worst_ch);
  EXPECT_GE(clean, 5u);
  EXPECT_LT(worst_d, 0.5);
  EXPECT_GE(worst_valid, 0.99);
  // Defect heights at the centre ray of the ring nearest each defect's centre.
  std::map<long, std::vector<double>> radius;  // frame -> radius per ray (NaN invalid)
  for (size_t i = 1; i < prof.size(); ++i)
    radius[std::stol(prof[i][0])].push_back(prof[i][3].empty() ? NAN : std::stod(prof[i][3]));
  size_t checked = 0;
  for (size_t i = 1; i < defects.size(); ++i) {
    const double dch = std::stod(defects[i][3]), clock = std::stod(defects[i][4]), len = std::stod(defects[i][5]),
                 wid = std::stod(defects[i][6]), h = std::stod(defects[i][7]);
    const double ir = defects[i].size() > 11 && !defects[i][11].empty() ? std::stod(defects[i][11]) : 1.0;
    long best = -1;
    double bd = 1e9;
    for (auto& [f, ch] : true_ch) if (std::abs(ch - dch) < bd) { bd = std::abs(ch - dch); best = f; }
    if (best < 0 || bd * 1000 > len / 2 - 10) continue;  // no ring on it
    const auto& r = radius[best];
    auto ray_of = [&](double c) { long j = std::lround(std::fmod(c + 720, 360.0) / 360 * 1000); return size_t(j % 1000); };
    const double half = (wid / 2 + 15) / 222.5 / M_PI * 180;
    std::vector<double> base;
    for (double off : {-half - 4, -half - 2, -half, half, half + 2, half + 4}) {
      double v = r[ray_of(clock + off)];
      if (std::isfinite(v)) base.push_back(v);
    }
    std::sort(base.begin(), base.end());
    const double rc = r[ray_of(clock)];
    const double meas = base.empty() ? NAN : base[base.size() / 2] - rc;
    std::printf("defect %s %.0f mm at %.2f m %.0f deg (ring %.0f mm off centre, IR %.2f): measured %.3f mm\n",
                defects[i][1].c_str(), h, dch, clock, bd * 1000, ir, meas);
    if (ir < 0.3) continue;  // the dark plate: low confidence, not a height (profiling.md)
    EXPECT_NEAR(meas, h, 0.5) << "defect " << i;
    ++checked;
  }
  EXPECT_GE(checked, 2u);
  // cloud.ply: every point of every ring, pipe-frame radii about the nominal.
  io::PlyData cloud = io::read_ply(out + "/cloud.ply");
  io::PlyData pts = io::read_ply(dep + "/derived/points.ply");
  const auto* fr = pts.scalar("frame");
  size_t expect = 0;
  for (float f : fr->values) expect += f < 30;
  EXPECT_EQ(cloud.xyz.size(), expect);
  ASSERT_TRUE(cloud.scalar("confidence"));
  EXPECT_EQ(cloud.rgb.size(), cloud.xyz.size());
  std::vector<double> rr;
  double zmin = 1e18, zmax = -1e18;
  for (auto& p : cloud.xyz) {
    rr.push_back(std::hypot(p[0], p[1]));
    zmin = std::min<double>(zmin, p[2]);
    zmax = std::max<double>(zmax, p[2]);
  }
  std::sort(rr.begin(), rr.end());
  std::printf("cloud.ply: %zu points, median radius %.3f mm, z %.0f..%.0f mm\n", rr.size(), rr[rr.size() / 2], zmin, zmax);
  EXPECT_NEAR(rr[rr.size() / 2], 222.5, 0.5);
  EXPECT_GT(zmin, 350);
  EXPECT_LT(zmax, 900);
}

TEST(Raycast, PitchAndYawRecovered) {
  struct Case { const char* scene; double tol; };
  for (Case c : {Case{"orient-yaw10", 0.2}, Case{"orient-pitch10", 0.2}, Case{"orient-both", 0.5}}) {
    // No RGB: the test is about the rings' geometry (the IR images are the same bytes).
    const std::string dep =
        prepared(scene_file(std::string("tests/data/scenes/") + c.scene + ".yml"), "--frames-max 20 --no-rgb");
    ASSERT_FALSE(dep.empty());
    test::TempDir tmp;
    const std::string out = raycast(dep, tmp.file("rings"));
    Table rings = read_csv(out + "/rings.csv");
    Table pose = read_csv(dep + "/truth/pose.csv");
    ASSERT_EQ(rings.size(), 21u);
    const int ct = col(rings, "t_s"), cp = col(rings, "pitch_deg"), cy = col(rings, "yaw_deg"), cr = col(rings, "mean_radius_mm");
    double wp = 0, wy = 0, wr = 0;
    for (size_t i = 1; i < rings.size(); ++i) {
      auto p = pose_at(pose, std::stod(rings[i][ct]));
      wy = std::max(wy, std::abs(std::stod(rings[i][cy]) - std::stod(p[4])));
      wp = std::max(wp, std::abs(std::stod(rings[i][cp]) - std::stod(p[5])));
      wr = std::max(wr, std::abs(std::stod(rings[i][cr]) - 222.5));
    }
    std::printf("%s: worst |yaw error| %.3f deg, |pitch error| %.3f deg, |mean radius - 222.5| %.3f mm\n", c.scene, wy,
                wp, wr);
    EXPECT_LT(wy, c.tol);
    EXPECT_LT(wp, c.tol);
    EXPECT_LT(wr, 0.25);
  }
}

// The other pipe sizes: 300, 600 and 700 mm, clean walls, 10 frames each. The camera
// geometry follows the robot's rule (docs/rendering.md): the ring fits in the 720 rows when the
// laser is > ~1.3 R ahead, with the 125 deg lens for the larger pipes.
TEST(Raycast, DiameterOf300_600_700mmPipes) {
  struct Size { int d; int hfov; int laser; };
  for (Size s : {Size{300, 100, 250}, Size{600, 125, 300}, Size{700, 125, 350}}) {
    const std::string scene = "%YAML:1.0\n"
                              "deployment: { pipe_id: \"SIZE-" + std::to_string(s.d) + "\", stage: \"lab\", date: \"2026-12-16\" }\n"
                              "pipe: { nominal_diameter_mm: " + std::to_string(s.d) + ", length_m: 1.2, geometry_seed: 5, roughness_mm: 0.15 }\n"
                              "robot: { start_chainage_m: 0.2, speed_mps: 0.2, travel_m: 0.3, idle_start_s: 0.05, idle_end_s: 0.05 }\n"
                              "cameras: { hfov_deg: " + std::to_string(s.hfov) + ", laser: { distance_mm: " + std::to_string(s.laser) + " } }\n"
                              "rfid: { enabled: 0 }\n";
    const std::string dep = prepared(scene, "--frames-max 10 --no-rgb");  // the rings' geometry only
    ASSERT_FALSE(dep.empty()) << s.d;
    test::TempDir tmp;
    const std::string out = raycast(dep, tmp.file("rings"));
    Table rings = read_csv(out + "/rings.csv");
    Table pose = read_csv(dep + "/truth/pose.csv");
    RadiusMap map(dep);
    ASSERT_EQ(rings.size(), 11u) << s.d;
    const int ct = col(rings, "t_s"), cr = col(rings, "mean_radius_mm"), cv = col(rings, "valid_rays"),
              ca = col(rings, "ahead_mm");
    double worst_d = 0, worst_valid = 1, sum_d = 0;
    for (size_t i = 1; i < rings.size(); ++i) {
      auto p = pose_at(pose, std::stod(rings[i][ct]));
      const double ch = std::stod(p[1]) + std::stod(rings[i][ca]) / 1000;
      const double err = 2 * std::stod(rings[i][cr]) - 2 * map.mean(ch);
      worst_d = std::max(worst_d, std::abs(err));
      sum_d += err;
      worst_valid = std::min(worst_valid, std::stod(rings[i][cv]) / 1000);
    }
    std::printf("pipe %d mm (lens %d deg, laser %d mm ahead): worst mean-diameter error %.3f mm (mean %+.3f), "
                "worst valid rays %.1f %%\n", s.d, s.hfov, s.laser, worst_d, sum_d / double(rings.size() - 1),
                100 * worst_valid);
    EXPECT_LT(worst_d, 0.5) << s.d;
    EXPECT_GE(worst_valid, 0.99) << s.d;
  }
}

namespace {
// The angles (deg) where a ray's value crosses `level`, linearly interpolated between rays,
// scanning the rays of `r` (N rays, 360 j / N deg) within +-span_deg of centre_deg.
std::vector<double> crossings(const std::vector<double>& r, double centre_deg, double span_deg, double level) {
  const int N = int(r.size());
  std::vector<double> out;
  const int j0 = int(std::floor((centre_deg - span_deg) / 360 * N)), j1 = int(std::ceil((centre_deg + span_deg) / 360 * N));
  for (int j = j0; j < j1; ++j) {
    const double a = r[size_t(((j % N) + N) % N)], b = r[size_t((((j + 1) % N) + N) % N)];
    if (!std::isfinite(a) || !std::isfinite(b)) continue;
    if ((a - level) * (b - level) < 0) out.push_back((j + (level - a) / (b - a)) * 360.0 / N);
  }
  return out;
}
}  // namespace

// Arc lengths along the circumference (Table 2.1's width measurements): the angular extent of
// each flat plate at half its height, on the ring nearest the plate's centre, times the nominal
// radius (pipesim's footprints are arcs at the nominal radius), against width - edge ramp.
TEST(Raycast, DefectArcLengthsWithinOneMillimetre) {
  const std::string dep = prepared(scene_file("samples/scenes/lab-445.yml"), "--frames-max 30");
  ASSERT_FALSE(dep.empty());
  test::TempDir tmp;
  const std::string out = raycast(dep, tmp.file("rings"));
  Table rings = read_csv(out + "/rings.csv"), prof = read_csv(out + "/profiles.csv"), pose = read_csv(dep + "/truth/pose.csv");
  Table defects = read_csv(dep + "/truth/defects.csv");
  const int ct = col(rings, "t_s"), ca = col(rings, "ahead_mm"), cf = col(rings, "frame");
  std::map<long, double> true_ch;
  for (size_t i = 1; i < rings.size(); ++i)
    true_ch[std::stol(rings[i][cf])] = std::stod(pose_at(pose, std::stod(rings[i][ct]))[1]) + std::stod(rings[i][ca]) / 1000;
  std::map<long, std::vector<double>> radius;
  for (size_t i = 1; i < prof.size(); ++i)
    radius[std::stol(prof[i][0])].push_back(prof[i][3].empty() ? NAN : std::stod(prof[i][3]));
  const double R = 222.5, edge = 1.0;
  size_t checked = 0;
  double worst = 0;
  for (size_t i = 1; i < defects.size(); ++i) {
    if (defects[i][1] != "plate") continue;
    const double dch = std::stod(defects[i][3]), clock = std::stod(defects[i][4]), len = std::stod(defects[i][5]),
                 wid = std::stod(defects[i][6]), h = std::stod(defects[i][7]);
    const double ir = defects[i].size() > 11 && !defects[i][11].empty() ? std::stod(defects[i][11]) : 1.0;
    if (ir < 0.3 || h < 2) continue;  // the dark plate has no height to measure; a 1 mm plate's half level sits in the noise
    long best = -1;
    double bd = 1e9;
    for (auto& [f, ch] : true_ch) if (std::abs(ch - dch) < bd) { bd = std::abs(ch - dch); best = f; }
    if (best < 0 || bd * 1000 > len / 2 - 10) continue;
    const auto& r = radius[best];
    const double half_deg = wid / 2 / R / M_PI * 180;
    // Wall level: median of the rays just outside the footprint; plate level: median inside.
    auto median_over = [&](double a0, double a1) {
      std::vector<double> v;
      for (double a = a0; a <= a1; a += 0.36) {
        double x = r[size_t(std::lround(std::fmod(a + 720, 360.0) / 0.36)) % r.size()];
        if (std::isfinite(x)) v.push_back(x);
      }
      std::sort(v.begin(), v.end());
      return v.empty() ? NAN : v[v.size() / 2];
    };
    const double wall = 0.5 * (median_over(clock - half_deg - 6, clock - half_deg - 2) + median_over(clock + half_deg + 2, clock + half_deg + 6));
    const double top = median_over(clock - half_deg * 0.6, clock + half_deg * 0.6);
    const double level = 0.5 * (wall + top);
    std::vector<double> xs = crossings(r, clock, half_deg + 3, level);
    ASSERT_EQ(xs.size(), 2u) << "plate " << i << ": crossings of the half level";
    const double arc = (xs[1] - xs[0]) / 180 * M_PI * R, expect = wid - edge;
    std::printf("plate %zu (%.0f mm, %.0f mm wide at %.0f deg): measured arc %.2f mm (truth %.1f): error %+.2f mm\n", i, h,
                wid, clock, arc, expect, arc - expect);
    worst = std::max(worst, std::abs(arc - expect));
    ++checked;
  }
  EXPECT_GE(checked, 2u);
  EXPECT_LT(worst, 1.0);
}

// Colour alignment: the red, green and blue stripes of lab-445 in cloud.ply (pipe frame): each
// ring's points sorted by clock angle, classified by colour, and every stripe edge (where the
// class changes) compared with truth/patches.csv's edges (arcs at the nominal radius).
namespace {
std::vector<double> stripe_edge_errors_mm(const std::string& dep, const std::string& raycast_args) {
  test::TempDir tmp;
  const std::string out = raycast(dep, tmp.file("rings"), raycast_args);
  Table patches = read_csv(dep + "/truth/patches.csv");
  // Clock angles to gravity come from the inclinometer (odometry/imu.csv, raycast --roll auto):
  // truth edges are compared as they are. Without it (--roll none) the robot's roll turns every
  // edge (lab-445: 0.87 deg = 3.4 mm), which the second run shows.
  const int pc = col(patches, "chainage_m"), pk = col(patches, "clock_deg"), pl = col(patches, "length_mm"),
            pw = col(patches, "width_mm"), pr = col(patches, "red"), pg = col(patches, "green"), pb = col(patches, "blue");
  const double R = 222.5;
  struct Stripe { double c_mm, half_len_mm, clock, half_deg; int cls; };
  std::vector<Stripe> stripes;
  for (size_t i = 1; i < patches.size(); ++i) {
    const double r = std::stod(patches[i][size_t(pr)]), g = std::stod(patches[i][size_t(pg)]),
                 b = std::stod(patches[i][size_t(pb)]);
    const int cls = r > 0.5 ? 1 : g > 0.5 ? 2 : b > 0.5 ? 3 : 0;
    if (!cls) continue;
    stripes.push_back({1000 * std::stod(patches[i][size_t(pc)]), std::stod(patches[i][size_t(pl)]) / 2,
                       std::stod(patches[i][size_t(pk)]), std::stod(patches[i][size_t(pw)]) / 2 / R / M_PI * 180, cls});
  }
  EXPECT_EQ(stripes.size(), 3u);
  // Colour class of an 8-bit point: the stripe whose channel clearly dominates, else wall (0).
  auto classify = [](const std::array<uint8_t, 3>& c) {
    const int r = c[0], g = c[1], b = c[2];
    if (r > g + 50 && r > b + 50) return 1;
    if (g > r + 40 && g > b + 40) return 2;
    if (b > r + 40 && b > g + 30) return 3;
    return 0;
  };
  io::PlyData cloud = io::read_ply(out + "/cloud.ply");
  const auto* frame = cloud.scalar("frame");
  if (!frame || cloud.rgb.size() != cloud.xyz.size()) {
    ADD_FAILURE() << "cloud.ply without frame or rgb";
    return {};
  }
  struct Pt { double clock; int cls; };
  std::map<long, std::vector<Pt>> by_ring;
  std::map<long, double> ring_z;
  for (size_t i = 0; i < cloud.xyz.size(); ++i) {
    const auto& p = cloud.xyz[i];
    double clock = std::atan2(double(p[0]), -double(p[1])) / M_PI * 180;
    if (clock < 0) clock += 360;
    by_ring[long(frame->values[i])].push_back({clock, classify(cloud.rgb[i])});
    ring_z[long(frame->values[i])] = p[2];
  }
  std::vector<double> errs;
  for (auto& [f, pts] : by_ring) {
    std::sort(pts.begin(), pts.end(), [](const Pt& a, const Pt& b) { return a.clock < b.clock; });
    for (const Stripe& s : stripes) {
      // Rings well inside the stripe's length only (the ring is tilted a little, the axial edge is not this check).
      if (std::abs(ring_z[f] - s.c_mm) > s.half_len_mm - 20) continue;
      for (int side : {-1, 1}) {
        const double edge = s.clock + side * s.half_deg;
        // The class change nearest the true edge: midpoint of the two points either side.
        double best = 1e9;
        for (size_t k = 0; k + 1 < pts.size(); ++k) {
          const Pt &a = pts[k], &b = pts[k + 1];
          const bool in_a = a.cls == s.cls, in_b = b.cls == s.cls;
          if (in_a == in_b || b.clock - a.clock > 1) continue;
          double mid = 0.5 * (a.clock + b.clock);
          double d = std::remainder(mid - edge, 360.0);
          if (std::abs(d) < std::abs(best)) best = d;
        }
        if (std::abs(best) < 5) errs.push_back(best / 180 * M_PI * R);
        else ADD_FAILURE() << "ring " << f << ": no edge of stripe " << s.cls << " near " << edge << " deg";
      }
    }
  }
  return errs;
}
}  // namespace

TEST(Raycast, ColourStripeEdgesWithinTwoMillimetres) {
  const std::string dep = prepared(scene_file("samples/scenes/lab-445.yml"), "--frames-max 30");
  ASSERT_FALSE(dep.empty());
  for (const char* args : {"", "--roll none"}) {
    std::vector<double> errs = stripe_edge_errors_mm(dep, args);
    ASSERT_GE(errs.size(), 12u);
    std::vector<double> a;
    double mean = 0;
    for (double e : errs) { a.push_back(std::abs(e)); mean += e / double(errs.size()); }
    std::sort(a.begin(), a.end());
    std::printf("colour stripe edges (raycast %s): %zu edges, |error| median %.2f mm, p95 %.2f mm, max %.2f mm, "
                "mean %+.2f mm\n", *args ? args : "default: roll from imu.csv", a.size(), a[a.size() / 2],
                a[size_t(0.95 * double(a.size() - 1))], a.back(), mean);
    if (*args) EXPECT_GT(std::abs(mean), 2.0) << "without the inclinometer the robot's roll should show";
    else EXPECT_LT(a.back(), 2.0);
  }
}

}}  // namespace PIPESCAN_TEST_UNIT
