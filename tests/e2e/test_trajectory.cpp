// One trajectory for every output (docs/trajectory.md), end to end on the thesis's 50 m run:
// frames only over the stretch with the 8 mm dimple at 39.94 m, a gptrain model of another run,
// then pflocalise -> fuseposes -> raycast --poses trajectory.csv -> defects -> report. The dimple
// must be placed within 5 mm of its true chainage, where the encoder alone is ~0.6 m off, and
// the report must name pflocalise as the pose source.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

std::string scene_text(const std::string& name) {
  return test::read_file(test::source_dir() + "/samples/scenes/" + name);
}

// A test run (seed 1) with frames only while the left camera is at 39.58-39.72 m: the laser
// ring, 300 mm ahead, then sweeps 39.88-40.02 m, over the dimple (39.90-39.98 m). IR frames only (the
// placement needs no colour), triangulated once.
const double kFromM = 39.58, kToM = 39.72;
std::string test_run(const std::string& tag, const std::string& text) {
  char args[160];
  std::snprintf(args, sizeof args, "--seed 1 --no-truth-maps --no-rgb --frames-from-m %.2f --frames-to-m %.2f", kFromM,
                kToM);
  return test::cached_simulation(tag, text, args, {"pipesim", "triangulate"},
                                 [](const std::string& dir) {
                                   fs::create_directories(dir + "/derived");
                                   auto r = test::run_tool("triangulate", "-q " + q(dir) + " " + q(dir + "/derived/points.ply"));
                                   if (r.exit_code != 0) ADD_FAILURE() << "triangulate: " << r.err;
                                   return r.exit_code == 0;
                                 });
}

// The dimple at 39.94 m as the chain places it: raycast on fuseposes' trajectory of
// `fuse_args`, then defects and report.
struct Placed {
  double true_m = NAN, centre_m = NAN, peak_m = NAN, sigma_m = NAN, encoder_m = NAN;
  std::string depth_mm, html;
};
Placed place_dimple(const std::string& dep, const std::string& O, const std::string& fuse_args) {
  Placed p;
  auto run = [](const std::string& tool, const std::string& args) {
    auto r = test::run_tool(tool, "-q " + args);
    EXPECT_EQ(r.exit_code, 0) << tool << ": " << r.err;
    return r.exit_code == 0;
  };
  if (!run("fuseposes", fuse_args + " " + q(dep) + " " + q(O + "/poses/trajectory.csv")) ||
      !run("raycast", "--poses " + q(O + "/poses/trajectory.csv") + " " + q(dep) + " " + q(dep + "/derived/points.ply") +
                          " " + q(O + "/rings")) ||
      !run("defects", q(dep) + " " + q(O + "/rings") + " " + q(O)) ||
      !run("report", q(dep) + " " + q(O) + " " + q(O + "/report.html")))
    return p;
  const auto truth = test::read_csv(dep + "/truth/defects.csv");
  for (size_t i = 1; i < truth.size(); ++i)
    if (truth[i][size_t(test::csv_col(truth, "type"))] == "dimple" &&
        std::fabs(std::stod(truth[i][size_t(test::csv_col(truth, "chainage_m"))]) - 39.94) < 0.01)
      p.true_m = std::stod(truth[i][size_t(test::csv_col(truth, "chainage_m"))]);
  if (!std::isfinite(p.true_m)) return p;
  const auto found = test::read_csv(O + "/defects.csv");
  const int cc = test::csv_col(found, "centre_chainage_m"), cp = test::csv_col(found, "peak_chainage_m"),
            cs = test::csv_col(found, "chainage_std_m"), ce = test::csv_col(found, "encoder_chainage_m"),
            ct = test::csv_col(found, "type"), ch = test::csv_col(found, "peak_mm");
  size_t best = 0;
  for (size_t i = 1; i < found.size(); ++i)
    if (found[i][size_t(ct)] == "dimple" &&
        (!best || std::fabs(std::stod(found[i][size_t(cc)]) - p.true_m) <
                      std::fabs(std::stod(found[best][size_t(cc)]) - p.true_m)))
      best = i;
  if (!best) return p;
  const auto& d = found[best];
  p.centre_m = std::stod(d[size_t(cc)]);
  p.peak_m = std::stod(d[size_t(cp)]);
  p.sigma_m = std::stod(d[size_t(cs)]);
  p.encoder_m = std::stod(d[size_t(ce)]);
  p.depth_mm = d[size_t(ch)];
  p.html = test::read_file(O + "/report.html");
  std::printf("dimple at %.4f m (truth): found centre %.4f m (%+.1f mm), peak %.4f m (%+.1f mm), %s mm deep, "
              "1-sigma %.1f mm; encoder alone %.4f m (%+.3f m)\n",
              p.true_m, p.centre_m, 1e3 * (p.centre_m - p.true_m), p.peak_m, 1e3 * (p.peak_m - p.true_m),
              p.depth_mm.c_str(), 1e3 * p.sigma_m, p.encoder_m, p.encoder_m - p.true_m);
  return p;
}

}  // namespace

TEST(Trajectory, DimpleAt40mPlacedByPflocaliseWithinFiveMillimetres) {
  const std::string train = test::field_training_run();  // the 50 m run with its model
  ASSERT_FALSE(train.empty());
  const std::string dep = test_run("traj-field-window", scene_text("field-600-50m.yml"));
  ASSERT_FALSE(dep.empty());
  test::TempDir out;
  const std::string O = out.path();
  fs::create_directories(O + "/poses");
  auto r = test::run_tool("pflocalise", "-q " + q(dep) + " " + q(train + "/derived/gp.json") + " " + q(O + "/poses/pf.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Placed p = place_dimple(dep, O, "--pf " + q(O + "/poses/pf.csv"));
  ASSERT_TRUE(std::isfinite(p.centre_m)) << test::read_file(O + "/defects.csv");
  EXPECT_NEAR(p.centre_m, p.true_m, 0.005);
  EXPECT_GT(std::fabs(p.encoder_m - p.centre_m), 0.2);
  EXPECT_GT(p.sigma_m, 0.0);
  EXPECT_LT(p.sigma_m, 0.005);
  EXPECT_NE(p.html.find("pflocalise (pf"), std::string::npos);
  EXPECT_NE(p.html.find("encoder alone would have put it"), std::string::npos);
  EXPECT_NE(p.html.find("chainage 1-sigma"), std::string::npos);
}

// The same with rfidslam in unknown terrain (tags only planned, field-600-50m-rfid-slam.yml with
// frames) and a gptrain lab model of the field's tags (lab-rfid-field-tags.yml): within 15 mm.
TEST(Trajectory, DimpleAt40mPlacedByRfidslamWithinFifteenMillimetres) {
  const std::string lab = test::field_tags_lab_model();
  ASSERT_FALSE(lab.empty());
  std::string text = scene_text("field-600-50m-rfid-slam.yml");
  const auto at = text.find("\n  frames: 0\n");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 12, "\n  frames: 1\n");
  const std::string dep = test_run("traj-slam-window", text);
  ASSERT_FALSE(dep.empty());
  test::TempDir out;
  const std::string O = out.path();
  fs::create_directories(O + "/poses");
  auto r = test::run_tool("rfidslam", "-q " + q(dep) + " " + q(lab + "/derived/lab-gp.json") + " " +
                                          q(O + "/poses/slam.csv") + " " + q(O + "/poses/slam_tags.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Placed p = place_dimple(dep, O, "--slam " + q(O + "/poses/slam.csv"));
  ASSERT_TRUE(std::isfinite(p.centre_m)) << test::read_file(O + "/defects.csv");
  EXPECT_NEAR(p.centre_m, p.true_m, 0.015);
  EXPECT_GT(std::fabs(p.encoder_m - p.centre_m), 0.2);
  EXPECT_NE(p.html.find("rfidslam (slam"), std::string::npos);
}

// The field workflow: one `make` with the pipe's model (deployment.mk MODEL=) runs pflocalise,
// fuseposes and raycast on the trajectory, so the defect table and the report carry RFID-true
// chainage; a second make does nothing; a missing model is a clear error, not an encoder fallback.
TEST(Trajectory, DeploymentPipelineWithModelPlacesTheDimpleByRfid) {
  const std::string train = test::field_training_run();  // the 50 m run with its model
  ASSERT_FALSE(train.empty());
  const std::string dep = test_run("traj-field-window", scene_text("field-600-50m.yml"));
  ASSERT_FALSE(dep.empty());
  test::TempDir out;
  const std::string O = out.path() + "/derived";
  const std::string make = "make -s -f " + q(test::source_dir() + "/pipelines/deployment.mk") + " DEPLOY=" + q(dep) +
                           " OUT=" + q(O) + " BIN=" + q(test::bin_dir()) + " MODEL=" + q(train + "/derived/gp.json");
  auto r = test::run_shell(make);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("pipeline: fuseposes"), std::string::npos) << r.out;
  const auto found = test::read_csv(O + "/defects.csv");
  const auto truth = test::read_csv(dep + "/truth/defects.csv");
  double true_m = NAN;
  for (size_t i = 1; i < truth.size(); ++i)
    if (truth[i][size_t(test::csv_col(truth, "type"))] == "dimple" &&
        std::fabs(std::stod(truth[i][size_t(test::csv_col(truth, "chainage_m"))]) - 39.94) < 0.01)
      true_m = std::stod(truth[i][size_t(test::csv_col(truth, "chainage_m"))]);
  ASSERT_TRUE(std::isfinite(true_m));
  double best = NAN;
  const int cc = test::csv_col(found, "centre_chainage_m"), ct = test::csv_col(found, "type");
  for (size_t i = 1; i < found.size(); ++i)
    if (found[i][size_t(ct)] == "dimple") {
      const double c = std::stod(found[i][size_t(cc)]);
      if (!std::isfinite(best) || std::fabs(c - true_m) < std::fabs(best - true_m)) best = c;
    }
  ASSERT_TRUE(std::isfinite(best)) << test::read_file(O + "/defects.csv");
  std::printf("pipeline with MODEL=: dimple at %.4f m (truth %.4f m, %+.1f mm)\n", best, true_m, 1e3 * (best - true_m));
  EXPECT_NEAR(best, true_m, 0.005);
  EXPECT_NE(test::read_file(O + "/report.html").find("pflocalise (pf"), std::string::npos);
  EXPECT_EQ(test::run_shell(make + " -q").exit_code, 0);
  r = test::run_shell("make -s -f " + q(test::source_dir() + "/pipelines/deployment.mk") + " DEPLOY=" + q(dep) +
                      " OUT=" + q(O) + " BIN=" + q(test::bin_dir()) + " MODEL=" + q(out.path() + "/missing.json"));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("no such file (the RFID measurement model"), std::string::npos) << r.err;
}

}}  // namespace PIPESCAN_TEST_UNIT
