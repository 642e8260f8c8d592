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

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

using Table = std::vector<std::vector<std::string>>;
Table read_csv(const std::string& path) {
  std::ifstream f(path);
  Table rows;
  std::string line;
  while (std::getline(f, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::vector<std::string> cells;
    std::stringstream s(line);
    std::string c;
    while (std::getline(s, c, ',')) cells.push_back(c);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    rows.push_back(cells);
  }
  return rows;
}
int col(const Table& t, const std::string& name) {
  for (size_t i = 0; i < t[0].size(); ++i) if (t[0][i] == name) return int(i);
  ADD_FAILURE() << "no column " << name;
  return 0;
}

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
    const std::string dep = prepared(scene_file(std::string("tests/data/scenes/") + c.scene + ".yml"), "--frames-max 20");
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
