// pipesim --frames-from-m/--frames-to-m: frames only over a stretch of the run, with the frame
// numbers and times of the whole run; logs, RFID and truth as without the window.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <string>

#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

const char* kScene = R"(%YAML:1.0
deployment:
  pipe_id: "WIN-1"
  stage: "pre"
  date: "2026-11-03"
pipe:
  nominal_diameter_mm: 445
  length_m: 1.0
defects:
  - { type: dimple, chainage_m: 0.4, clock_deg: 270, length_mm: 60, width_mm: 60, height_mm: 4 }
robot:
  start_chainage_m: 0.1
  speed_mps: 0.2
  travel_m: 0.4
  idle_start_s: 0.05
  idle_end_s: 0.05
cameras:
  width: 96
  height: 64
  fps: 5
  rgb: 0
rfid:
  enabled: 1
  tags: { first_chainage_m: 0.2, spacing_m: 0.3 }
)";

std::string q(const std::string& s) { return "'" + s + "'"; }

}  // namespace

TEST(PipesimWindow, FramesOnlyInsideTheChainageWindow) {
  test::TempDir d;
  const std::string scene = d.file("s.yml");
  test::write_file(scene, kScene);
  auto all = test::run_tool("pipesim", "-q --threads 1 " + q(scene) + " " + q(d.file("all")));
  ASSERT_EQ(all.exit_code, 0) << all.err;
  auto win = test::run_tool("pipesim", "-q --threads 1 --frames-from-m 0.213 --frames-to-m 0.337 " + q(scene) + " " +
                                           q(d.file("win")));
  ASSERT_EQ(win.exit_code, 0) << win.err;

  // truth/pose.csv: the chainage at every camera time of the whole run.
  const auto pose = test::read_csv(d.file("win/truth/pose.csv"));
  const int pt = test::csv_col(pose, "t_s"), pc = test::csv_col(pose, "chainage_m");
  std::map<long long, double> chainage_by_us;
  for (size_t i = 1; i < pose.size(); ++i)
    chainage_by_us[std::llround(1e6 * std::stod(pose[i][size_t(pt)]))] = std::stod(pose[i][size_t(pc)]);
  auto chainage_at = [&](const std::string& t) { return chainage_by_us.at(std::llround(1e6 * std::stod(t))); };
  const auto frames = test::read_csv(d.file("win/frames/frames.csv"));
  const auto frames_all = test::read_csv(d.file("all/frames/frames.csv"));
  ASSERT_GT(frames.size(), 2u);
  EXPECT_LT(frames.size(), frames_all.size());
  size_t inside_all = 0;
  for (size_t i = 1; i < frames_all.size(); ++i) {
    const double c = chainage_at(frames_all[i][1]);
    if (c >= 0.213 && c <= 0.337) ++inside_all;
  }
  EXPECT_EQ(frames.size() - 1, inside_all);
  for (size_t i = 1; i < frames.size(); ++i) {
    // Each listed frame is the whole run's frame of that number and time, inside [A, B].
    const long k = std::stol(frames[i][0]);
    ASSERT_LT(size_t(k) + 1, frames_all.size());
    EXPECT_EQ(frames[i], frames_all[size_t(k) + 1]);
    const double c = chainage_at(frames[i][1]);
    EXPECT_GE(c, 0.213) << frames[i][1];
    EXPECT_LE(c, 0.337) << frames[i][1];
    const std::string name = std::string(6 - frames[i][0].size(), '0') + frames[i][0] + ".png";
    EXPECT_EQ(test::read_file(d.file("win/frames/left/" + name)), test::read_file(d.file("all/frames/left/" + name)));
  }
  EXPECT_EQ(frames[1][0] == "0", false);  // the window starts after the run did
  size_t pngs = 0;
  for (auto& e : fs::directory_iterator(d.file("win/frames/left"))) pngs += e.path().extension() == ".png";
  EXPECT_EQ(pngs, frames.size() - 1);
  // The logs, RFID and truth cover the whole run, as without the window.
  for (const char* f : {"odometry/encoder.csv", "odometry/cmd.csv", "rfid/reads.csv", "truth/pose.csv",
                        "truth/odometry.csv", "calib/stereo.yml", "deployment.yml"})
    EXPECT_EQ(test::read_file(d.file("win/") + f), test::read_file(d.file("all/") + f)) << f;

  auto bad = test::run_tool("pipesim", "-q --frames-from-m 0.3 --frames-to-m 0.2 " + q(scene) + " " +
                                           q(d.file("bad")));
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
}

}}  // namespace PIPESCAN_TEST_UNIT
