// defects end to end: pipesim -> triangulate -> raycast -> defects on small scenes with ground
// truth (tests/data/scenes/defects-445.yml, clean-oval-445.yml): every defect of at least 2 mm
// and 20 mm found, none invented, peak (a ridge's from the size fit), footprint (a triangle's too; the joint's length with the
// shadow past its near edge), chainage (within the encoder's error), clock
// and type; dark areas unmeasured; per-ring ovality of an elliptical pipe against the ellipse.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {

using Table = test::CsvTable;
using test::read_csv;
const auto col = test::csv_col;
double num(const Table& t, size_t row, const std::string& name) { return std::stod(t[row][size_t(col(t, name))]); }

// pipesim + triangulate + raycast, cached across test processes. No RGB: defects work on the
// rings' radii (the IR images are the same bytes with or without it).
std::string prepared(const std::string& scene) {
  const std::string text = test::read_file(test::source_dir() + "/tests/data/scenes/" + scene + ".yml");
  return test::cached_simulation("defects-" + scene, text, "--seed 1 --no-rgb", {"pipesim", "triangulate", "raycast"},
                                 [](const std::string& dir) {
                                   auto t = test::run_tool("triangulate", "-q '" + dir + "' '" + dir + "/derived/points.ply'");
                                   if (t.exit_code != 0) ADD_FAILURE() << "triangulate failed: " << t.err;
                                   if (t.exit_code != 0) return false;
                                   auto r = test::run_tool("raycast", "-q '" + dir + "' '" + dir + "/derived/points.ply' '" +
                                                                          dir + "/derived/rings'");
                                   if (r.exit_code != 0) ADD_FAILURE() << "raycast failed: " << r.err;
                                   return r.exit_code == 0;
                                 });
}

std::string run_defects(const std::string& dep, const std::string& out) {
  auto r = test::run_tool("defects", "'" + dep + "' '" + dep + "/derived/rings' '" + out + "'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::printf("%s", r.err.c_str());
  return out;
}

double wrap180(double d) { return std::remainder(d, 360.0); }

// Worst |ring chainage - true chainage| of the pose source (here the encoder): raycast's
// chainage against truth/pose.csv at the ring's time plus the ring's distance ahead.
double pose_error_m(const std::string& dep) {
  Table rings = read_csv(dep + "/derived/rings/rings.csv"), pose = read_csv(dep + "/truth/pose.csv");
  double worst = 0;
  size_t j = 1;
  for (size_t i = 1; i < rings.size(); ++i) {
    const double t = num(rings, i, "t_s");
    while (j + 1 < pose.size() && std::abs(std::stod(pose[j + 1][0]) - t) <= std::abs(std::stod(pose[j][0]) - t)) ++j;
    const double truth = std::stod(pose[j][1]) + num(rings, i, "ahead_mm") / 1000;
    worst = std::max(worst, std::abs(num(rings, i, "chainage_m") - truth));
  }
  return worst;
}

}  // namespace

TEST(DefectsE2E, SceneDefectsFoundAndMeasured) {
  const std::string dep = prepared("defects-445");
  ASSERT_FALSE(dep.empty());
  test::TempDir tmp;
  const std::string out = run_defects(dep, tmp.file("out"));
  Table found = read_csv(out + "/defects.csv"), truth = read_csv(dep + "/truth/defects.csv");
  const std::string json = test::read_file(out + "/defects.json");
  for (const char* f : {"defects.csv", "defects.json", "ovality.csv", "ovality_per_m.csv"})
    EXPECT_TRUE(std::ifstream(out + "/" + f + ".meta.json").good()) << f;
  const double pose_err = pose_error_m(dep);
  Table rings = read_csv(dep + "/derived/rings/rings.csv");
  const double ahead_mm = num(rings, rings.size() / 2, "ahead_mm");
  const double ch_tol = pose_err + 0.0025;  // the encoder's error plus one grid row (2.5 mm)
  std::printf("pose source (encoder) chainage error: worst %.1f mm; chainage tolerance %.1f mm\n", 1000 * pose_err,
              1000 * ch_tol);
  ASSERT_GT(found.size(), 1u);
  std::vector<bool> used(found.size(), false);
  size_t checked = 0, triangles = 0;
  for (size_t i = 1; i < truth.size(); ++i) {
    const std::string type = truth[i][1];
    const double ch = num(truth, i, "chainage_m"), clock = num(truth, i, "clock_deg"), len = num(truth, i, "length_mm"),
                 wid = num(truth, i, "width_mm"), dev = num(truth, i, "radial_deviation_mm");
    const std::string ir_text = truth[i][size_t(col(truth, "ir_reflectance"))];
    const bool dark = !ir_text.empty() && std::stod(ir_text) < 0.3;
    const bool joint = type == "joint";
    // The match: same sign, peak inside the footprint (the encoder's error added along the pipe).
    long best = -1;
    for (size_t k = 1; k < found.size(); ++k) {
      if ((num(found, k, "peak_mm") < 0) != (dev < 0)) continue;
      const double dz = std::abs(num(found, k, "centre_chainage_m") - ch);
      const double arc = std::abs(wrap180(num(found, k, "centre_clock_deg") - clock)) * M_PI / 180 * 222.5;
      if (dz > len / 2000 + ch_tol || (!joint && arc > wid / 2)) continue;
      if (best < 0 || std::abs(num(found, k, "peak_mm")) > std::abs(num(found, size_t(best), "peak_mm"))) best = long(k);
    }
    if (dark) {
      // Unmeasured, not a defect (its radii are wrong where the laser is absorbed).
      EXPECT_LT(best, 0) << "dark defect " << i << " reported as a defect";
      std::printf("truth %zu %s %+.0f mm at %.3f m %.0f deg (dark): %s\n", i, type.c_str(), dev, ch, clock,
                  best < 0 ? "not a defect" : "FOUND");
      continue;
    }
    if (std::abs(dev) < 2 || (!joint && wid < 20)) continue;
    ASSERT_GE(best, 0) << "truth defect " << i << " (" << type << " " << dev << " mm at " << ch << " m, " << clock
                       << " deg) not found";
    used[size_t(best)] = true;
    const size_t k = size_t(best);
    // Location: the middle of the half-peak span (the truth's centre; a plateau's peak is anywhere).
    const double peak = num(found, k, "peak_mm"), fp = num(found, k, "footprint_mm2"),
                 fl = num(found, k, "footprint_length_mm"), pch = num(found, k, "centre_chainage_m"),
                 pclock = num(found, k, "centre_clock_deg");
    const std::string ftype = found[k][1];
    std::printf("truth %zu %-7s %-8s %+5.1f mm %3.0f x %4.0f mm at %.3f m %5.1f deg | %-7s %+7.3f mm, footprint %5.1f x %6.1f "
                "= %7.0f mm2 (%+5.1f %%), area %7.0f, at %.4f m (%+5.1f mm) %6.2f deg (%+5.2f)\n",
                i, type.c_str(), truth[i][size_t(col(truth, "profile"))].c_str(), dev, len, wid, ch, clock, ftype.c_str(), peak, fl, num(found, k, "footprint_width_mm"), fp,
                100 * (fp / (len * wid) - 1), num(found, k, "area_mm2"), pch, 1000 * (pch - ch), pclock,
                wrap180(pclock - clock));
    EXPECT_NEAR(peak, dev, 0.5) << "defect " << i;
    EXPECT_NEAR(pch, ch, ch_tol) << "defect " << i;
    if (joint) {
      EXPECT_EQ(ftype, "ring");
      // The camera, 300 mm behind the laser sheet, cannot see the groove's bottom just past its
      // near edge (depth x ahead / radius, 4.0 mm here): the near edge comes from the rings that
      // saw the lip and the floor (docs/defects.md#the-joints-length), the length is the truth's
      // (before: the visible 16.0 mm).
      const double shadow = std::abs(dev) * ahead_mm / 222.5;
      const nlohmann::json jd = nlohmann::json::parse(json)["defects"][k - 1];
      std::printf("joint: length %.1f mm (truth %.0f; %.1f mm hidden past the near edge, %.1f mm added)\n", fl, len,
                  shadow, jd["shadow_mm"].get<double>());
      EXPECT_NEAR(fl, len, 1.5) << "joint length";
      EXPECT_GT(jd["shadow_mm"].get<double>(), 0.5 * shadow);
    } else {
      // The must-show: area within 10 % for every defect of at least 2 mm and 20 mm.
      EXPECT_NEAR(fp, len * wid, 0.10 * len * wid) << "defect " << i;
      if (type == "plate") {
        // A plate's far edge comes from the rings that saw its top and the wall behind it (the
        // camera's shadow, docs/defects.md): half the must-show's tolerance, and applied.
        const nlohmann::json jd = nlohmann::json::parse(json)["defects"][k - 1];
        std::printf("plate: shadow correction %+.1f mm of length\n", jd["shadow_mm"].get<double>());
        EXPECT_NEAR(fp, len * wid, 0.05 * len * wid) << "plate " << i;
        EXPECT_NE(jd["shadow_mm"].get<double>(), 0) << "plate " << i << ": far edge not from the rings";
      }
      // The peak of a sharp ridge between rings is the size fit's flanks' crossing (peak_source
      // "model"; measured 4.05 mm of 4, the grid's top 3.67); every rounded or flat top keeps its
      // measured peak.
      const nlohmann::json jp = nlohmann::json::parse(json)["defects"][k - 1];
      const bool ridge = truth[i][size_t(col(truth, "profile"))] == "triangle";
      EXPECT_EQ(jp["peak_source"].get<std::string>(), ridge ? "model" : "measured") << "defect " << i;
      EXPECT_EQ(jp["peak_mm"].get<double>(), peak) << "defect " << i << ": the CSV's peak is the chosen one";
      if (ridge) {
        std::printf("ridge: peak %+.2f mm (model), measured %+.2f mm\n", peak, jp["measured_peak_mm"].get<double>());
        EXPECT_NEAR(peak, dev, 0.2) << "ridge " << i;
        EXPECT_LT(std::abs(peak - dev), std::abs(jp["measured_peak_mm"].get<double>() - dev)) << "ridge " << i;
      }
      EXPECT_NEAR(wrap180(pclock - clock), 0, 2) << "defect " << i;
      // A wrinkle: several ridges, or a fold (long along the axis, peaked across); a plate is a bulge.
      const bool wrinkle = type == "wrinkle" || (type != "plate" && len >= 3 * wid);
      EXPECT_EQ(ftype, wrinkle ? "wrinkle" : dev < 0 ? "bulge" : "dimple") << "defect " << i;
    }
    ++checked;
    if (truth[i][size_t(col(truth, "profile"))] == "triangle") ++triangles;
  }
  EXPECT_GE(checked, 10u);
  EXPECT_EQ(triangles, 1u) << "the scene's triangular profile (the size fit's linear tapers)";
  // Nothing invented.
  for (size_t k = 1; k < found.size(); ++k)
    EXPECT_TRUE(used[k]) << "defect " << found[k][0] << " at " << found[k][size_t(col(found, "peak_chainage_m"))] << " m "
                         << found[k][size_t(col(found, "peak_clock_deg"))] << " deg matches no truth defect";
  // The dark patch on the bare wall (truth/patches.csv) lies in an unmeasured area.
  Table patches = read_csv(dep + "/truth/patches.csv");
  ASSERT_GE(patches.size(), 2u);
  const double pch = num(patches, 1, "chainage_m"), pclock = num(patches, 1, "clock_deg");
  const nlohmann::json j = nlohmann::json::parse(json);
  bool covered = false;
  for (const auto& a : j["unmeasured"]) {
    const auto& e = a["extent"];
    const double c0 = e["chainage_start_m"], c1 = e["chainage_end_m"], k0 = e["clock_start_deg"], k1 = e["clock_end_deg"];
    const bool in_clock = k0 <= k1 ? (pclock >= k0 && pclock <= k1) : (pclock >= k0 || pclock <= k1);
    if (pch >= c0 && pch <= c1 && in_clock) covered = true;
  }
  EXPECT_TRUE(covered) << "the dark patch at " << pch << " m " << pclock << " deg is in no unmeasured area";
  EXPECT_GT(j["noise_sigma_mm"].get<double>(), 0.05);
  EXPECT_GE(j["threshold_mm"].get<double>(), 5 * j["noise_sigma_mm"].get<double>() - 1e-3);
}

TEST(DefectsE2E, CleanOvalPipeNoDefectsAndOvality) {
  const std::string dep = prepared("clean-oval-445");
  ASSERT_FALSE(dep.empty());
  test::TempDir tmp;
  const std::string out = run_defects(dep, tmp.file("out"));
  Table found = read_csv(out + "/defects.csv");
  EXPECT_EQ(found.size(), 1u) << "defects on a clean wall";
  for (size_t k = 1; k < found.size(); ++k)
    std::printf("false defect: %s %s mm at %s m %s deg\n", found[k][1].c_str(), found[k][size_t(col(found, "peak_mm"))].c_str(),
                found[k][size_t(col(found, "peak_chainage_m"))].c_str(), found[k][size_t(col(found, "peak_clock_deg"))].c_str());
  // The scene's ellipse: diameters 453 / 437 mm; its mean opposite-ray diameter numerically.
  const double major = 453, minor = 437, dn = 445, a = major / 2, b = minor / 2;
  double sum = 0;
  for (int k = 0; k < 36000; ++k) {
    const double p = 2 * M_PI * k / 36000;
    sum += 2 * a * b / std::sqrt(b * b * std::cos(p) * std::cos(p) + a * a * std::sin(p) * std::sin(p));
  }
  const double dmean = sum / 36000;
  const double astm = 100 * (dmean - minor) / dmean, dnpct = 100 * (major - minor) / dn,
               area = 100 * (a * b / (dn * dn / 4) - 1);
  Table ov = read_csv(out + "/ovality.csv");
  ASSERT_GT(ov.size(), 10u);
  double w_astm = 0, w_dn = 0, w_ell = 0, w_area = 0, w_axis = 0;
  for (size_t i = 1; i < ov.size(); ++i) {
    w_astm = std::max(w_astm, std::abs(num(ov, i, "ovality_astm_f1216_pct") - astm));
    w_dn = std::max(w_dn, std::abs(num(ov, i, "ovality_dmax_dmin_dn_pct") - dnpct));
    w_ell = std::max(w_ell, std::abs(num(ov, i, "ellipse_ovality_astm_pct") - astm));
    w_area = std::max(w_area, std::abs(num(ov, i, "area_change_pct") - area));
    w_axis = std::max(w_axis, std::abs(std::remainder(num(ov, i, "ellipse_major_clock_deg") - 120, 180.0)));
  }
  std::printf("ovality over %zu rings, worst error: ASTM %.3f pp (truth %.3f %%), (Dmax-Dmin)/Dn %.3f pp (truth %.3f %%), "
              "ellipse ASTM %.3f pp, area change %.3f pp (truth %.3f %%), major axis %.2f deg\n",
              ov.size() - 1, w_astm, astm, w_dn, dnpct, w_ell, w_area, area, w_axis);
  EXPECT_LT(w_astm, 0.1);
  EXPECT_LT(w_dn, 0.1);
  EXPECT_LT(w_ell, 0.1);
  EXPECT_LT(w_area, 0.1);
  // raycast cannot see the robot's roll: the axis is known to the roll (truth/pose.csv) and 0.5 deg.
  Table pose = read_csv(dep + "/truth/pose.csv");
  double roll = 0;
  for (size_t i = 1; i < pose.size(); ++i) roll = std::max(roll, std::abs(num(pose, i, "roll_deg")));
  EXPECT_LT(w_axis, roll + 0.5) << "roll up to " << roll << " deg";
  Table pm = read_csv(out + "/ovality_per_m.csv");
  ASSERT_EQ(pm.size(), 2u);  // one metre bin
  EXPECT_EQ(std::stoi(pm[1][2]), int(ov.size() - 1));
  EXPECT_NEAR(num(pm, 1, "ovality_astm_f1216_pct_mean"), astm, 0.1);
}

}}  // namespace PIPESCAN_TEST_UNIT
