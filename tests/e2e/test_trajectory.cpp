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

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

std::string scene_text(const std::string& name) {
  return test::read_file(test::source_dir() + "/samples/scenes/" + name);
}

// The training run (RFID only, seed 101) with its model in derived/gp.json.
std::string training_run() {
  return test::cached_simulation("traj-train", scene_text("field-600-50m-rfid.yml"), "--seed 101 --no-truth-maps",
                                 {"pipesim", "gptrain"}, [](const std::string& dir) {
                                   fs::create_directories(dir + "/derived");
                                   auto r = test::run_tool("gptrain", "-q " + q(dir) + " " + q(dir + "/derived/gp.json"));
                                   if (r.exit_code != 0) ADD_FAILURE() << "gptrain: " << r.err;
                                   return r.exit_code == 0;
                                 });
}

// The test run (seed 1) with frames only while the left camera is at 39.58-39.72 m: the laser
// ring, 300 mm ahead, then sweeps 39.88-40.02 m, over the dimple (39.90-39.98 m). Triangulated once.
const double kFromM = 39.58, kToM = 39.72;
std::string test_run() {
  char args[160];
  std::snprintf(args, sizeof args, "--seed 1 --no-truth-maps --frames-from-m %.2f --frames-to-m %.2f", kFromM, kToM);
  return test::cached_simulation("traj-field-window", scene_text("field-600-50m.yml"), args, {"pipesim", "triangulate"},
                                 [](const std::string& dir) {
                                   fs::create_directories(dir + "/derived");
                                   auto r = test::run_tool("triangulate", "-q " + q(dir) + " " + q(dir + "/derived/points.ply"));
                                   if (r.exit_code != 0) ADD_FAILURE() << "triangulate: " << r.err;
                                   return r.exit_code == 0;
                                 });
}

}  // namespace

TEST(Trajectory, DimpleAt40mPlacedByPflocaliseWithinFiveMillimetres) {
  const std::string train = training_run();
  ASSERT_FALSE(train.empty());
  const std::string dep = test_run();
  ASSERT_FALSE(dep.empty());
  test::TempDir out;
  const std::string O = out.path();
  fs::create_directories(O + "/poses");
  auto run = [](const std::string& tool, const std::string& args) {
    auto r = test::run_tool(tool, "-q " + args);
    EXPECT_EQ(r.exit_code, 0) << tool << ": " << r.err;
    return r.exit_code == 0;
  };
  ASSERT_TRUE(run("pflocalise", q(dep) + " " + q(train + "/derived/gp.json") + " " + q(O + "/poses/pf.csv")));
  ASSERT_TRUE(run("fuseposes", "--pf " + q(O + "/poses/pf.csv") + " " + q(dep) + " " + q(O + "/poses/trajectory.csv")));
  ASSERT_TRUE(run("raycast", "--poses " + q(O + "/poses/trajectory.csv") + " " + q(dep) + " " +
                                 q(dep + "/derived/points.ply") + " " + q(O + "/rings")));
  ASSERT_TRUE(run("defects", q(dep) + " " + q(O + "/rings") + " " + q(O)));
  ASSERT_TRUE(run("report", q(dep) + " " + q(O) + " " + q(O + "/report.html")));

  // The true dimple and the nearest dimple found.
  const auto truth = test::read_csv(dep + "/truth/defects.csv");
  double true_m = NAN;
  for (size_t i = 1; i < truth.size(); ++i)
    if (truth[i][size_t(test::csv_col(truth, "type"))] == "dimple" &&
        std::fabs(std::stod(truth[i][size_t(test::csv_col(truth, "chainage_m"))]) - 39.94) < 0.01)
      true_m = std::stod(truth[i][size_t(test::csv_col(truth, "chainage_m"))]);
  ASSERT_TRUE(std::isfinite(true_m));
  const auto found = test::read_csv(O + "/defects.csv");
  const int cc = test::csv_col(found, "centre_chainage_m"), cp = test::csv_col(found, "peak_chainage_m"),
            cs = test::csv_col(found, "chainage_std_m"), ce = test::csv_col(found, "encoder_chainage_m"),
            ct = test::csv_col(found, "type"), ch = test::csv_col(found, "peak_mm");
  size_t best = 0;
  for (size_t i = 1; i < found.size(); ++i)
    if (found[i][size_t(ct)] == "dimple" &&
        (!best || std::fabs(std::stod(found[i][size_t(cc)]) - true_m) <
                      std::fabs(std::stod(found[best][size_t(cc)]) - true_m)))
      best = i;
  ASSERT_GT(best, 0u) << test::read_file(O + "/defects.csv");
  const auto& d = found[best];
  const double centre = std::stod(d[size_t(cc)]), peak = std::stod(d[size_t(cp)]);
  const double sigma = std::stod(d[size_t(cs)]), enc = std::stod(d[size_t(ce)]);
  std::printf("dimple at %.4f m (truth): found centre %.4f m (%+.1f mm), peak %.4f m (%+.1f mm), %s mm deep, "
              "1-sigma %.1f mm; encoder alone %.4f m (%+.3f m)\n",
              true_m, centre, 1e3 * (centre - true_m), peak, 1e3 * (peak - true_m), d[size_t(ch)].c_str(), 1e3 * sigma,
              enc, enc - true_m);
  EXPECT_NEAR(centre, true_m, 0.005);
  EXPECT_GT(std::fabs(enc - centre), 0.2);
  EXPECT_GT(sigma, 0.0);
  EXPECT_LT(sigma, 0.005);

  const std::string html = test::read_file(O + "/report.html");
  EXPECT_NE(html.find("pflocalise (pf"), std::string::npos);
  EXPECT_NE(html.find("encoder alone would have put it"), std::string::npos);
  EXPECT_NE(html.find("chainage 1-sigma"), std::string::npos);
}
