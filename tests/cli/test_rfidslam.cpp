// rfidslam's command line: usage errors exit 2, missing or bad inputs exit 1 with a message
// naming the file, and nothing is written then. A tiny synthetic lab + field pair runs end to end.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "pipescan/deploy/deployment.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

double sig(int tag, int ant, double o) {
  return -52 + 6 * std::sin(2 * M_PI * o / 0.83 + 1.7 * tag + 2.9 * ant) + 4 * std::sin(2 * M_PI * o / 0.37 + tag) -
         4 * std::abs(o);
}

// A deployment: robot from 0.2 m at `speed` for 60 s, 5 tags 1 m apart (`tag_at`(i)), reads
// of the analytic signature; `lab`: laser meter and true tags; else cmd.csv and planned tags.
void make_deployment(const std::string& dir, bool lab, bool with_cmd = true) {
  deploy::DeploymentMeta m;
  m.pipe_id = "T";
  m.stage = lab ? "lab" : "survey";
  m.date = "2026-01-01";
  m.nominal_diameter_mm = 600;
  m.start_chainage_m = 0.2;
  fs::create_directories(dir + "/odometry");
  fs::create_directories(dir + "/rfid");
  deploy::write_deployment_yml(dir + "/deployment.yml", m);
  const double scale = lab ? 1.0 : 1.02;
  std::vector<deploy::OdomSample> od;
  std::vector<deploy::SpeedCmd> cmd;
  std::vector<deploy::RfidRead> reads;
  std::vector<deploy::TagPosition> tags;
  auto tag_at = [&](int i) { return 1.0 + i + (lab ? 0.0 : 0.03 * ((i % 3) - 1)); };
  for (int i = 0; i < 5; ++i) {
    char e[32];
    std::snprintf(e, sizeof e, "E2000000000000000000%04d", i);
    tags.push_back({e, lab ? tag_at(i) : 1.0 + i});
  }
  for (int k = 0; k <= 700; ++k) {
    const double t = k * 0.1, travel = std::clamp(t - 0.5, 0.0, 60.0) * 0.1 * scale;
    od.push_back({t, travel});
    cmd.push_back({t, (t >= 0.5 && t < 60.5) ? 0.1 : 0.0});
    for (int i = 0; i < 5; ++i) {
      const int a = 1 + k % 2;
      const double o = 0.2 + travel - tag_at(i);
      if (std::abs(o) > 3.5) continue;
      reads.push_back({t, tags[size_t(i)].epc, a, std::round(2 * sig(i, a, o)) / 2, 0.0, 915250.0});
    }
  }
  if (lab) deploy::write_odometry_csv(dir + "/odometry/laser.csv", od);
  deploy::write_odometry_csv(dir + "/odometry/encoder.csv", od);
  if (with_cmd) deploy::write_cmd_csv(dir + "/odometry/cmd.csv", cmd);
  deploy::write_reads_csv(dir + "/rfid/reads.csv", reads, true);
  deploy::write_tags_csv(dir + "/rfid/tags.csv", tags);
}

}  // namespace

TEST(RfidSlamCli, RunsAndWritesEverything) {
  test::TempDir d;
  make_deployment(d.file("lab"), true);
  make_deployment(d.file("field"), false);
  auto r = test::run_tool("rfidslam", d.file("field") + " " + d.file("lab") + " " + d.file("p.csv") + " " +
                                          d.file("t.csv") + " --min-match-rate 0");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"p.csv", "t.csv", "p.matches.png", "p.csv.meta.json", "t.csv.meta.json"})
    EXPECT_TRUE(fs::exists(d.file(f))) << f;
  const auto tags = deploy::read_tags_csv(d.file("t.csv"));  // the map reads as rfid/tags.csv
  ASSERT_EQ(tags.size(), 5u);
  for (size_t i = 0; i < tags.size(); ++i)
    EXPECT_NEAR(tags[i].chainage_m, 1.0 + double(i) + 0.03 * ((int(i) % 3) - 1), 0.02) << tags[i].epc;
}

TEST(RfidSlamCli, UsageAndDataErrors) {
  test::TempDir d;
  make_deployment(d.file("lab"), true);
  make_deployment(d.file("nocmd"), false, false);
  const std::string out = " " + d.file("p.csv") + " " + d.file("t.csv");
  auto r = test::run_tool("rfidslam", d.file("lab") + " " + d.file("lab") + out + " --loss square");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("--loss"), std::string::npos) << r.err;
  r = test::run_tool("rfidslam", d.file("lab") + " " + d.file("lab") + out + " --min-ncc 3");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  r = test::run_tool("rfidslam", d.file("missing") + " " + d.file("lab") + out);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("missing"), std::string::npos) << r.err;
  r = test::run_tool("rfidslam", d.file("nocmd") + " " + d.file("lab") + out);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("cmd.csv"), std::string::npos) << r.err;
  r = test::run_tool("rfidslam", d.file("lab") + " " + d.file("nomodel") + out);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("nomodel"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d.file("p.csv")));
  EXPECT_FALSE(fs::exists(d.file("t.csv")));
}

// The hand-over: the lab's gptrain model moved onto the solved map, which pflocalise reads; with
// the lab deployment folder as the model it is a usage error and nothing is written.
TEST(RfidSlamCli, HandoverModel) {
  test::TempDir d;
  make_deployment(d.file("lab"), true);
  make_deployment(d.file("field"), false);
  auto r = test::run_tool("gptrain", "--no-phase " + d.file("lab") + " " + d.file("lab.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string out = " " + d.file("p.csv") + " " + d.file("t.csv");
  r = test::run_tool("rfidslam", d.file("field") + " " + d.file("lab") + out + " --min-match-rate 0 --handover-model " +
                                     d.file("h.json"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("gptrain model file"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d.file("p.csv")));
  EXPECT_FALSE(fs::exists(d.file("h.json")));
  r = test::run_tool("rfidslam", d.file("field") + " " + d.file("lab.json") + out +
                                     " --min-match-rate 0 --handover-model " + d.file("h.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(fs::exists(d.file("h.json.meta.json")));
  const auto tags = deploy::read_tags_csv(d.file("t.csv"));
  std::ifstream in(d.file("h.json"));
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j["channels"].size(), 2 * tags.size());
  for (const auto& c : j["channels"]) {
    bool found = false;
    for (const auto& t : tags)
      if (t.epc == c["epc"].get<std::string>()) {
        found = true;
        EXPECT_NEAR(c["tag_chainage_m"].get<double>(), t.chainage_m, 1e-4);
        EXPECT_LT(c["support_m"][0].get<double>(), t.chainage_m);
      }
    EXPECT_TRUE(found) << c["epc"];
  }
  r = test::run_tool("pflocalise", d.file("field") + " " + d.file("h.json") + " " + d.file("pf.csv"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

}}  // namespace PIPESCAN_TEST_UNIT
