// Water and deposits in the invert, end to end (tests/data/scenes/water-445.yml): a 445 mm pipe
// with water shallowing from 34 to 10 mm and a 25 mm deposit standing out of it, and its dry
// twin (the same scene without the invert section, so the same wall, robot and noise). pipesim
// (the frames whose ring sweeps 0.60-0.92 m, 4 fps, no RGB) -> triangulate -> raycast, then
// heatmap and defects: the level in rings/invert.csv against truth/invert.csv, the rings'
// diameters and ovality against the dry twin's, and no defect in the water.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>

#include "pipescan/profile/invert.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

// The ring, 300 mm ahead of the camera at 0.30-0.62 m, sweeps 0.60-0.92 m: water alone to
// 0.65 m, the deposit's ramp, plateau (0.71-0.89 m) and ramp down.
std::string prepared(const std::string& tag, const std::string& scene) {
  return test::cached_simulation(tag, scene, "--fps 4 --frames-from-m 0.30 --frames-to-m 0.62 --no-rgb",
                                 {"pipesim", "triangulate", "raycast"}, [](const std::string& dir) {
                                   auto t = test::run_tool("triangulate", "-q " + q(dir) + " " + q(dir + "/derived/points.ply"));
                                   if (t.exit_code != 0) ADD_FAILURE() << "triangulate failed: " << t.err;
                                   if (t.exit_code != 0) return false;
                                   auto r = test::run_tool("raycast", "-q " + q(dir) + " " + q(dir + "/derived/points.ply") +
                                                                          " " + q(dir + "/derived/rings"));
                                   if (r.exit_code != 0) ADD_FAILURE() << "raycast failed: " << r.err;
                                   return r.exit_code == 0;
                                 });
}

std::string wet_scene() { return test::read_file(test::source_dir() + "/tests/data/scenes/water-445.yml"); }
std::string dry_scene() {
  const std::string s = wet_scene();
  const size_t k = s.find("\ninvert:");
  return k == std::string::npos ? s : s.substr(0, k + 1);
}

double num(const test::CsvTable& t, size_t row, const std::string& col) {
  return std::stod(t[row][size_t(test::csv_col(t, col))]);
}

// A column by frame.
std::map<long, double> by_frame(const test::CsvTable& t, const std::string& col) {
  std::map<long, double> m;
  for (size_t i = 1; i < t.size(); ++i) m[long(num(t, i, "frame"))] = num(t, i, col);
  return m;
}

// truth/invert.csv's column at a chainage (linear between its rows).
double truth_at(const test::CsvTable& t, const std::string& col, double chainage_m) {
  for (size_t i = 2; i < t.size(); ++i) {
    const double c0 = num(t, i - 1, "chainage_m"), c1 = num(t, i, "chainage_m");
    if (chainage_m >= c0 && chainage_m <= c1) {
      const double f = (chainage_m - c0) / (c1 - c0);
      return num(t, i - 1, col) + f * (num(t, i, col) - num(t, i - 1, col));
    }
  }
  return NAN;
}

}  // namespace

TEST(InvertE2E, WaterAndDepositLevelsWithinTwoMillimetresAndTheWallUnaffected) {
  const std::string wet = prepared("invert-wet", wet_scene());
  const std::string dry = prepared("invert-dry", dry_scene());
  ASSERT_FALSE(wet.empty());
  ASSERT_FALSE(dry.empty());

  // Each ring's true chainage: the camera's (truth/pose.csv at the frame's time) + ahead_mm.
  const test::CsvTable rings = test::read_csv(wet + "/derived/rings/rings.csv");
  const test::CsvTable frames = test::read_csv(wet + "/frames/frames.csv");
  const test::CsvTable pose = test::read_csv(wet + "/truth/pose.csv");
  const test::CsvTable truth = test::read_csv(wet + "/truth/invert.csv");
  const test::CsvTable found = test::read_csv(wet + "/derived/rings/invert.csv");
  ASSERT_GT(rings.size(), 8u);
  std::map<long, double> t_of = by_frame(frames, "t_s");
  std::map<double, double> chainage_at_t;
  for (size_t i = 1; i < pose.size(); ++i) chainage_at_t[num(pose, i, "t_s")] = num(pose, i, "chainage_m");
  const std::map<long, double> ahead = by_frame(rings, "ahead_mm");
  std::map<long, size_t> found_row;
  for (size_t i = 1; i < found.size(); ++i) found_row[long(num(found, i, "frame"))] = i;

  int checked = 0, water = 0, deposit = 0;
  double worst = 0;
  for (const auto& [frame, ahead_mm] : ahead) {
    auto p = chainage_at_t.lower_bound(t_of[frame] - 1e-6);
    ASSERT_NE(p, chainage_at_t.end());
    const double c = p->second + ahead_mm / 1000.0;
    const double level = truth_at(truth, "level_mm", c);
    ASSERT_TRUE(std::isfinite(level)) << "frame " << frame << " at " << c << " m";
    // Every ring with water or a deposit in it is flagged.
    if (level < 5) continue;
    auto f = found_row.find(frame);
    ASSERT_NE(f, found_row.end()) << "frame " << frame << " at " << c << " m: " << level << " mm not found";
    const std::string kind = found[f->second][size_t(test::csv_col(found, "kind"))];
    // The level where the truth is level over the ring's chainage uncertainty (+-20 mm: the
    // deposit's ramps rise 25 mm in 60 mm).
    if (std::abs(truth_at(truth, "level_mm", c + 0.02) - truth_at(truth, "level_mm", c - 0.02)) > 2) continue;
    const double err = num(found, f->second, "level_mm") - level;
    std::printf("frame %ld at %.3f m: %s %.2f mm, truth %.2f mm (error %+.2f)\n", frame, c, kind.c_str(),
                num(found, f->second, "level_mm"), level, err);
    EXPECT_LT(std::abs(err), 2.0) << "frame " << frame << " at " << c << " m";
    worst = std::max(worst, std::abs(err));
    const bool is_deposit = truth_at(truth, "sediment_height_mm", c) > truth_at(truth, "water_depth_mm", c) + 3;
    EXPECT_EQ(kind, is_deposit ? "deposit" : "water") << "frame " << frame << " at " << c << " m";
    ++(is_deposit ? deposit : water);
    ++checked;
  }
  std::printf("levels of %d rings (%d water, %d deposit): worst error %.2f mm\n", checked, water, deposit, worst);
  EXPECT_GE(water, 2);
  EXPECT_GE(deposit, 3);

  // The wall as in the dry twin, ring by ring: the mean diameter, and the opposite-ray
  // diameters' spread (dmax - dmin) / dmean over the pairs the wet ring still measures (over
  // all of the dry ring's it differs by up to 0.18 pp: the extremes of 500 noisy pairs are not
  // those of 420).
  const test::CsvTable dry_rings = test::read_csv(dry + "/derived/rings/rings.csv");
  const std::map<long, double> d_wet = by_frame(rings, "d_mean_mm"), d_dry = by_frame(dry_rings, "d_mean_mm");
  ASSERT_EQ(d_wet.size(), d_dry.size());
  double worst_d = 0;
  for (const auto& [frame, d] : d_wet) {
    ASSERT_TRUE(d_dry.count(frame)) << frame;
    worst_d = std::max(worst_d, std::abs(d - d_dry.at(frame)));
  }
  auto radii = [](const std::string& path) {
    std::map<long, std::vector<double>> r;
    const test::CsvTable t = test::read_csv(path);
    const int rc = test::csv_col(t, "radius_mm");
    for (size_t i = 1; i < t.size(); ++i) {
      std::vector<double>& v = r[long(num(t, i, "frame"))];
      v.push_back(t[i][size_t(rc)].empty() ? NAN : std::stod(t[i][size_t(rc)]));
    }
    return r;
  };
  const auto r_wet = radii(wet + "/derived/rings/profiles.csv"), r_dry = radii(dry + "/derived/rings/profiles.csv");
  double worst_o = 0;
  size_t pairs_wet = 0, pairs_all = 0;
  for (const auto& [frame, rw] : r_wet) {
    const std::vector<double>& rd = r_dry.at(frame);
    const size_t n = rw.size(), h = n / 2;
    double lo[2] = {1e9, 1e9}, hi[2] = {0, 0}, sum[2] = {0, 0};
    int k = 0;
    for (size_t j = 0; j < h; ++j) {
      ++pairs_all;
      if (!std::isfinite(rw[j]) || !std::isfinite(rw[j + h])) continue;
      const double D[2] = {rw[j] + rw[j + h], rd[j] + rd[j + h]};
      for (int s = 0; s < 2; ++s) lo[s] = std::min(lo[s], D[s]), hi[s] = std::max(hi[s], D[s]), sum[s] += D[s];
      ++k;
    }
    ASSERT_GT(k, 0) << frame;
    pairs_wet += size_t(k);
    worst_o = std::max(worst_o, std::abs(100 * (hi[0] - lo[0]) / (sum[0] / k) - 100 * (hi[1] - lo[1]) / (sum[1] / k)));
  }
  std::printf("against the dry pipe over %zu rings: mean diameter within %.3f mm, ovality within %.3f pp "
              "(%.1f %% of the pairs measured)\n",
              d_wet.size(), worst_d, worst_o, 100.0 * double(pairs_wet) / double(pairs_all));
  EXPECT_LT(worst_d, 0.5);
  EXPECT_LT(worst_o, 0.15);

  // invert.csv's ovality of the wet rings against the dry ring over all its pairs: the raw
  // (Dmax - Dmin) / Dmean of the measured pairs as stated there, and the measured pairs'
  // fitted ellipse (fit_ovality), which reads as the whole ring would.
  const int oc = test::csv_col(found, "ovality_fit_pct");
  ASSERT_GE(oc, 0);
  double worst_raw = 0, worst_fit = 0;
  int fitted = 0;
  for (size_t i = 1; i < found.size(); ++i) {
    const long frame = long(num(found, i, "frame"));
    const profile::OvalityFit all = profile::fit_ovality(std::vector<float>(r_dry.at(frame).begin(), r_dry.at(frame).end()));
    const double dry_raw = num(dry_rings, size_t(std::distance(d_dry.begin(), d_dry.find(frame))) + 1, "ovality_pct");
    ASSERT_EQ(long(num(dry_rings, size_t(std::distance(d_dry.begin(), d_dry.find(frame))) + 1, "frame")), frame);
    EXPECT_EQ(num(found, i, "pairs"), double(all.pairs)) << frame;
    EXPECT_LT(num(found, i, "pairs_measured"), num(found, i, "pairs")) << frame;
    worst_raw = std::max(worst_raw, std::abs(num(found, i, "ovality_pct") - dry_raw));
    if (found[i][size_t(oc)].empty()) continue;
    worst_fit = std::max(worst_fit, std::abs(num(found, i, "ovality_fit_pct") - all.ovality_pct));
    ++fitted;
  }
  std::printf("wet rings' ovality against the dry ring over all its pairs: measured pairs within %.3f pp, their "
              "fitted ellipse within %.3f pp (%d of %zu rings fitted)\n",
              worst_raw, worst_fit, fitted, found.size() - 1);
  EXPECT_EQ(fitted, int(found.size()) - 1);
  EXPECT_LT(worst_fit, 0.05);
}

TEST(InvertE2E, NoDefectInTheWaterOvalityAsDryAndADefectWithoutTheDetection) {
  const std::string wet = prepared("invert-wet", wet_scene());
  const std::string dry = prepared("invert-dry", dry_scene());
  ASSERT_FALSE(wet.empty());
  ASSERT_FALSE(dry.empty());
  test::TempDir tmp;
  auto defects_of = [&](const std::string& rings, const std::string& out, const std::string& dep = "") {
    const std::string d = dep.empty() ? wet : dep;
    auto r = test::run_tool("heatmap", "-q --no-ply --no-vtk --no-exr " + q(d) + " " + q(rings) + " " + q(out));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    r = test::run_tool("defects", "-q " + q(d) + " " + q(rings) + " " + q(out));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return test::read_csv(out + "/defects.csv");
  };
  const test::CsvTable with = defects_of(wet + "/derived/rings", tmp.file("with"));
  EXPECT_EQ(with.size(), 1u) << "a defect reported in the invert";
  for (size_t k = 1; k < with.size(); ++k)
    std::printf("false defect: %s %s mm\n", with[k][1].c_str(), with[k][size_t(test::csv_col(with, "peak_mm"))].c_str());

  // defects' ovality (ovality.csv: smoothed opposite-ray diameters) ring by ring as the dry pipe's.
  defects_of(dry + "/derived/rings", tmp.file("dry"), dry);
  const test::CsvTable ow = test::read_csv(tmp.file("with/ovality.csv")), od = test::read_csv(tmp.file("dry/ovality.csv"));
  ASSERT_EQ(ow.size(), od.size());
  ASSERT_GT(ow.size(), 5u);
  double worst_astm = 0, worst_dn = 0, worst_d = 0;
  for (size_t i = 1; i < ow.size(); ++i) {
    worst_astm = std::max(worst_astm, std::abs(num(ow, i, "ovality_astm_f1216_pct") - num(od, i, "ovality_astm_f1216_pct")));
    worst_dn = std::max(worst_dn, std::abs(num(ow, i, "ovality_dmax_dmin_dn_pct") - num(od, i, "ovality_dmax_dmin_dn_pct")));
    worst_d = std::max(worst_d, std::abs(num(ow, i, "d_mean_mm") - num(od, i, "d_mean_mm")));
  }
  std::printf("defects' ovality.csv against the dry pipe: ASTM within %.3f pp, (Dmax-Dmin)/Dn within %.3f pp, "
              "mean diameter within %.3f mm\n", worst_astm, worst_dn, worst_d);
  EXPECT_LT(worst_astm, 0.15);
  EXPECT_LT(worst_dn, 0.15);
  EXPECT_LT(worst_d, 0.5);

  // The same rings with the water's points kept: the classic false deflection, so the test
  // above can fail.
  auto r = test::run_tool("raycast", "-q --no-invert --no-cloud " + q(wet) + " " + q(wet + "/derived/points.ply") + " " +
                                         q(tmp.file("kept/rings")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const test::CsvTable kept = defects_of(tmp.file("kept/rings"), tmp.file("kept"));
  EXPECT_GT(kept.size(), 1u) << "the water read as no deformation even without the detection";
  const test::CsvTable kr = test::read_csv(tmp.file("kept/rings/rings.csv"));
  EXPECT_GT(num(kr, 1, "ovality_pct"), 2.0) << "the water's chord did not show in the ovality";
}

}}  // namespace PIPESCAN_TEST_UNIT
