// rfidslam end to end on pipesim: the lab run of the field's 50 tags, then the 50 m field run
// with tags up to 10 cm off plan and the lab-to-field perturbation (another pipe). Asserts the
// accuracy of one run (the 20-seed numbers come from pipelines/rfid-slam-sweep.sh), the
// hand-over of the map (tags-out reads as rfid/tags.csv and serves as the prior of a re-run),
// and a clear error, not a wrong map, for a robot turned around against the lab run.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/poses.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {

std::string scene(const std::string& name) { return test::read_file(test::source_dir() + "/samples/scenes/" + name); }

std::string lab() { return test::cached_simulation("slam-lab", scene("lab-rfid-field-tags.yml"), "--no-frames --seed 1"); }
std::string field(const std::string& text, const std::string& tag) {
  return test::cached_simulation(tag, text, "--no-frames --seed 3");
}

struct Accuracy {
  double traj_mae = 0, tag_mae = 0, enc_mae = 0;
  size_t tags = 0;
};

Accuracy accuracy(const std::string& dep, const std::string& poses, const std::string& tags) {
  Accuracy a;
  const auto truth = test::read_csv(dep + "/truth/pose.csv");
  std::vector<deploy::PoseSample> tr;
  for (size_t i = 1; i < truth.size(); ++i)
    tr.push_back({std::stod(truth[i][size_t(test::csv_col(truth, "t_s"))]),
                  std::stod(truth[i][size_t(test::csv_col(truth, "chainage_m"))]), 0});
  deploy::PoseTrack T{tr, false};
  const auto est = deploy::read_poses_csv(poses);
  auto enc = deploy::poses_from_encoder(deploy::Deployment::open(dep).encoder(), 0.3, 1);
  deploy::PoseTrack E{enc, false};
  for (const auto& p : est.samples) {
    a.traj_mae += std::abs(p.chainage_m - T.chainage_at(p.t_s));
    a.enc_mae += std::abs(E.chainage_at(p.t_s) - T.chainage_at(p.t_s));
  }
  a.traj_mae /= double(est.samples.size());
  a.enc_mae /= double(est.samples.size());
  std::map<std::string, double> true_tag;
  for (const auto& t : deploy::read_tags_csv(dep + "/truth/tags.csv")) true_tag[t.epc] = t.chainage_m;
  for (const auto& t : deploy::read_tags_csv(tags)) {  // rfidslam's map reads as rfid/tags.csv
    a.tag_mae += std::abs(t.chainage_m - true_tag.at(t.epc));
    ++a.tags;
  }
  if (a.tags) a.tag_mae /= double(a.tags);
  return a;
}

}  // namespace

TEST(RfidSlamE2E, Field50mUnknownTerrain) {
  const std::string L = lab(), F = field(scene("field-600-50m-rfid-slam.yml"), "slam-field");
  ASSERT_FALSE(L.empty());
  ASSERT_FALSE(F.empty());
  test::TempDir d;
  auto r = test::run_tool("rfidslam", "'" + F + "' '" + L + "' " + d.file("poses.csv") + " " + d.file("tags.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Accuracy a = accuracy(F, d.file("poses.csv"), d.file("tags.csv"));
  std::printf("field-600-50m-rfid-slam seed 3: trajectory MAE %.1f mm, tags %.1f mm (%zu), encoder only %.0f mm\n",
              a.traj_mae * 1e3, a.tag_mae * 1e3, a.tags, a.enc_mae * 1e3);
  EXPECT_LT(a.traj_mae, 0.025);
  EXPECT_LT(a.tag_mae, 0.050);
  EXPECT_GE(a.tags, 48u);
  EXPECT_GT(a.enc_mae, 10 * a.traj_mae);
  EXPECT_TRUE(std::filesystem::exists(d.file("poses.matches.png")));
  EXPECT_TRUE(std::filesystem::exists(d.file("tags.csv.meta.json")));

  // Re-run with the map as the prior (the hand-over): at least as good.
  r = test::run_tool("rfidslam", "'" + F + "' '" + L + "' " + d.file("p2.csv") + " " + d.file("t2.csv") +
                                     " --plot none --tag-prior " + d.file("tags.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Accuracy b = accuracy(F, d.file("p2.csv"), d.file("t2.csv"));
  std::printf("re-run on its own map: trajectory MAE %.1f mm, tags %.1f mm\n", b.traj_mae * 1e3, b.tag_mae * 1e3);
  EXPECT_LT(b.traj_mae, 0.025);
}

// The accurate path: a gptrain lab model (RSSI + the carrier-aware phase) drives rfidslam's
// phase rounds; its hand-over model (the lab model moved onto the solved map) then lets
// pflocalise localise the same run in what is now known terrain. Bounds sit above the 20-seed
// sweep (rfidslam 7.0 +- 1.2 mm, tags 13.2 +- 2.6 mm; docs/rfid-slam.md) and far below the
// RSSI-only path's 13-14 mm / 35 mm, so losing the phase fails here.
TEST(RfidSlamE2E, PhaseWithGpLabModelAndHandOverToPflocalise) {
  const std::string F = field(scene("field-600-50m-rfid-slam.yml"), "slam-field");
  ASSERT_FALSE(F.empty());
  test::TempDir d;
  // The lab model at --max-points 120 (validation: 7.0 / 12.0 mm against 7.6 / 12.5 mm with the
  // default 400).
  const std::string LM = test::field_tags_lab_model();
  ASSERT_FALSE(LM.empty());
  auto r = test::run_tool("rfidslam", "'" + F + "' '" + LM + "/derived/lab-gp.json' " + d.file("poses.csv") + " " +
                                     d.file("tags.csv") + " --plot none --handover-model " + d.file("handover.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err.find("RSSI matching only"), std::string::npos) << r.err;
  const Accuracy a = accuracy(F, d.file("poses.csv"), d.file("tags.csv"));
  std::printf("field-600-50m-rfid-slam seed 3, GP lab model: trajectory MAE %.1f mm, tags %.1f mm (%zu)\n",
              a.traj_mae * 1e3, a.tag_mae * 1e3, a.tags);
  EXPECT_LT(a.traj_mae, 0.010);
  EXPECT_LT(a.tag_mae, 0.025);
  EXPECT_GE(a.tags, 48u);

  r = test::run_tool("pflocalise", "-q --seed 1 '" + F + "' " + d.file("handover.json") + " " + d.file("pf.csv"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Accuracy p = accuracy(F, d.file("pf.csv"), d.file("tags.csv"));
  std::printf("pflocalise on the hand-over model: trajectory MAE %.1f mm\n", p.traj_mae * 1e3);
  EXPECT_LT(p.traj_mae, 0.015);
}

TEST(RfidSlamE2E, TurnedAroundRobotIsAnErrorNotAWrongMap) {
  std::string text = scene("field-600-50m-rfid-slam.yml");
  const std::string from = "  start_chainage_m: 0.3\n";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), "  start_chainage_m: 49.5\n  facing: -1\n");
  const std::string L = lab(), F = field(text, "slam-facing");
  ASSERT_FALSE(F.empty());
  test::TempDir d;
  auto r = test::run_tool("rfidslam", "'" + F + "' '" + L + "' " + d.file("poses.csv") + " " + d.file("tags.csv"));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("the lab model does not fit this run"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(d.file("poses.csv")));
  EXPECT_FALSE(std::filesystem::exists(d.file("tags.csv")));
}

}}  // namespace PIPESCAN_TEST_UNIT
