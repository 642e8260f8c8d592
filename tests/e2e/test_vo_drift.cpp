// Visual odometry's chainage drift (profile/motion_travel.hpp, raycast --vo-only) on pipesim's
// realistic 10 m run (samples/scenes/conditions-445-10m.yml: wheel-slip bursts at 3 and 7 m, a
// texture-poor stretch 4.5-5.5 m), against truth/pose.csv and against the encoder. The run is
// 1500 frames; the test renders 0.15 m stretches spread along it (each a cached render of 23
// frames) and extrapolates the stretches' errors to 10 m; the encoder's drift is measured over
// the whole run (the odometry logs cover it without frames). docs/profiling.md#visual-odometry-drift.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipescan/profile/motion_travel.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {

using Table = test::CsvTable;
std::string q(const std::string& s) { return "'" + s + "'"; }

// A stretch of the run; `smooth`: the same scene with a smooth wall (roughness 0), whose plain
// stretch then has nothing to track (the scene's keeps the roughness's shading).
std::string stretch(double from_m, double to_m, bool smooth = false) {
  char args[128];
  std::snprintf(args, sizeof args, "--no-truth-maps --frames-from-m %.2f --frames-to-m %.2f", from_m, to_m);
  std::string scene = test::read_file(test::source_dir() + "/samples/scenes/conditions-445-10m.yml");
  const std::string rough = "roughness_mm: 0.2";
  if (smooth && scene.find(rough) != std::string::npos) scene.replace(scene.find(rough), rough.size(), "roughness_mm: 0");
  return test::cached_simulation("vo-drift", scene, args, {"pipesim", "triangulate"}, [](const std::string& dir) {
    auto t = test::run_tool("triangulate", q(dir) + " " + q(dir + "/derived/points.ply"));
    if (t.exit_code != 0) ADD_FAILURE() << "triangulate failed: " << t.err;
    return t.exit_code == 0;
  });
}

// truth/pose.csv's column `col` at time t (linear between its rows: one per frame time).
double truth_at(const Table& pose, int col, double t) {
  size_t j = 2;
  while (j + 1 < pose.size() && std::stod(pose[j][0]) < t) ++j;
  const double t0 = std::stod(pose[j - 1][0]), t1 = std::stod(pose[j][0]);
  const double v0 = std::stod(pose[j - 1][size_t(col)]), v1 = std::stod(pose[j][size_t(col)]);
  return t1 > t0 ? v0 + (v1 - v0) * std::clamp((t - t0) / (t1 - t0), 0.0, 1.0) : v1;
}

struct StretchResult {
  size_t rows = 0;
  double true_m = 0, vo_m = 0, encoder_m = 0, std_end_m = 0, bridged_m = 0;
  int bridged = 0;
  std::string skipped;
};

// raycast --vo-only on the stretch; its travel from the first to the last row against truth's
// and the encoder's over the same times.
StretchResult vo_stretch(const std::string& dep, const std::string& out_csv) {
  StretchResult s;
  auto r = test::run_tool("raycast", "-q --vo-only --vo-poses " + q(out_csv) + " " + q(dep) + " " +
                                         q(dep + "/derived/points.ply") + " " + q(dep + "/derived"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  if (r.exit_code != 0) return s;
  const nlohmann::json vo = nlohmann::json::parse(test::read_file(out_csv + ".meta.json"))["summary"]["vo"];
  s.skipped = vo.value("skipped", "");
  s.bridged = vo.value("bridged", 0);
  s.bridged_m = vo.value("bridged_m", 0.0);
  const Table rows = test::read_csv(out_csv), pose = test::read_csv(dep + "/truth/pose.csv");
  s.rows = rows.size() - 1;
  if (s.rows < 2) return s;
  const int ch = test::csv_col(pose, "chainage_m"), enc = test::csv_col(pose, "encoder_m");
  const double ta = std::stod(rows[1][0]), tb = std::stod(rows.back()[0]);
  s.true_m = truth_at(pose, ch, tb) - truth_at(pose, ch, ta);
  s.encoder_m = truth_at(pose, enc, tb) - truth_at(pose, enc, ta);
  s.vo_m = std::stod(rows.back()[1]) - std::stod(rows[1][1]);
  s.std_end_m = vo.value("std_end_m", 0.0);  // the chain's own, without the start's offset
  return s;
}

}  // namespace

TEST(VoDrift, ChainageDriftPer10mOnASlipRunBeatsTheEncoder) {
  struct Stretch {
    const char* what;
    double from_m, to_m;
  };
  // Textured wall, inside the two slip bursts (3.0-3.3 m, 7.0-7.5 m) and inside the plain
  // stretch (4.5-5.5 m, no colour texture: the roughness's shading is tracked).
  const Stretch tracked[] = {{"1.0 m", 1.00, 1.15}, {"slip 3.0 m", 3.00, 3.15}, {"plain 4.9 m", 4.90, 5.05},
                             {"slip 7.1 m", 7.10, 7.25}, {"9.0 m", 9.00, 9.15}};
  test::TempDir tmp;
  std::vector<double> err_m, len_m;
  for (const Stretch& st : tracked) {
    const std::string dep = stretch(st.from_m, st.to_m);
    ASSERT_FALSE(dep.empty()) << st.what;
    const StretchResult s = vo_stretch(dep, tmp.file(std::string("vo_") + std::to_string(err_m.size()) + ".csv"));
    ASSERT_GE(s.rows, 4u) << st.what << ": " << s.skipped;
    std::printf("| %s | %.4f | %.4f (%+.2f %%) | %.4f (%+.1f %%) | %.2f mm | %d |\n", st.what, s.true_m, s.vo_m,
                100 * (s.vo_m - s.true_m) / s.true_m, s.encoder_m, 100 * (s.encoder_m - s.true_m) / s.true_m,
                1e3 * s.std_end_m, s.bridged);
    EXPECT_EQ(s.bridged, 0) << st.what;
    // In a slip burst the encoder over-reads by tens of percent; the camera does not slip.
    if (st.from_m == 3.00 || st.from_m == 7.10)
      EXPECT_LT(std::abs(s.vo_m - s.true_m), 0.1 * std::abs(s.encoder_m - s.true_m)) << st.what;
    err_m.push_back(s.vo_m - s.true_m);
    len_m.push_back(s.true_m);
  }
  // 10 m of chain is n stretches' worth of pairs: the mean error (the scale's bias) adds up n
  // times, the spread between stretches sqrt(n) times (independent pairs); the bound is the
  // bias plus two sigmas of the spread.
  double mean_e = 0, mean_l = 0;
  for (size_t k = 0; k < err_m.size(); ++k) mean_e += err_m[k] / double(err_m.size()), mean_l += len_m[k] / double(len_m.size());
  double var = 0;
  for (double e : err_m) var += (e - mean_e) * (e - mean_e) / double(err_m.size() - 1);
  const double n = 10.0 / mean_l, vo_drift_m = std::abs(n * mean_e) + 2 * std::sqrt(n * var);
  // The encoder over the whole run (truth/pose.csv covers every frame time), per 10 m.
  const Table pose = test::read_csv(stretch(1.00, 1.15) + "/truth/pose.csv");
  const int ch = test::csv_col(pose, "chainage_m"), enc = test::csv_col(pose, "encoder_m");
  const double run_true = std::stod(pose.back()[size_t(ch)]) - std::stod(pose[1][size_t(ch)]);
  const double run_enc = std::stod(pose.back()[size_t(enc)]) - std::stod(pose[1][size_t(enc)]);
  const double enc_drift_m = std::abs(run_enc - run_true) * 10.0 / run_true;
  std::printf("VO drift per 10 m: %.4f m (bias %+.4f, spread %.4f; %.1f stretches); encoder %.4f m (%.3f over %.3f m)\n",
              vo_drift_m, n * mean_e, std::sqrt(n * var), n, enc_drift_m, run_enc - run_true, run_true);
  // Measured 0.013 m against the encoder's 0.59 m (docs/profiling.md#visual-odometry-drift):
  // the bound is the chain's own sigma for its scale (VoChainOptions::scale_std, 1 %: 0.1 m per
  // 10 m), so fuseposes never trusts VO more than it has shown; and a quarter of the encoder's.
  EXPECT_LT(vo_drift_m, 10.0 * profile::VoChainOptions().scale_std);
  EXPECT_LT(vo_drift_m, 0.25 * enc_drift_m);
}

// The texture-poor stretch (4.5-5.5 m) on a smooth wall: where nothing near is tracked the chain
// has a gap, never a travel made up (the textured wall past 5.5 m is seen far ahead: tracks there
// read -4 % and are left out). Inside it raycast --vo-only writes a pose file without rows and
// the reason, and fuseposes --vo leaves the source out, saying so, and goes on.
TEST(VoDrift, TexturePoorStretchIsAGapNotAWrongTravel) {
  test::TempDir tmp;
  const std::string inside = stretch(4.90, 5.05, true);
  ASSERT_FALSE(inside.empty());
  const StretchResult in = vo_stretch(inside, tmp.file("inside.csv"));
  std::printf("smooth wall inside the plain stretch: %zu rows, skipped '%s'\n", in.rows, in.skipped.c_str());
  EXPECT_EQ(in.rows, 0u) << "travel " << in.vo_m << " m for " << in.true_m << " m";
  EXPECT_FALSE(in.skipped.empty());
  auto f = test::run_tool("fuseposes", "--vo " + q(tmp.file("inside.csv")) + " " + q(inside) + " " + q(tmp.file("traj.csv")));
  ASSERT_EQ(f.exit_code, 0) << f.err;
  EXPECT_NE(f.err.find("visual odometry left out"), std::string::npos) << f.err;
  const nlohmann::json fs = nlohmann::json::parse(test::read_file(tmp.file("traj.csv") + ".meta.json"))["summary"];
  EXPECT_TRUE(fs.contains("vo_skipped")) << fs.dump();
  EXPECT_TRUE(fs["sources"].empty()) << fs.dump();
}

}}  // namespace PIPESCAN_TEST_UNIT
