// pipesim end to end: the binary writes a complete deployment that checkdeploy accepts,
// every contract and truth file is there, outputs do not depend on the thread count, and
// the command line refuses what it should.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "pipescan/deploy/deployment.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

// A few small frames of a lined pipe with every kind of content.
const char* kTinyScene = R"(%YAML:1.0
deployment:
  pipe_id: "E2E-1"
  stage: "post"
  date: "2026-11-03"
pipe:
  nominal_diameter_mm: 445
  length_m: 1.0
  ovality: { major_mm: 446, minor_mm: 444, axis_deg: 30 }
defects:
  - { type: plate, chainage_m: 0.35, clock_deg: 90, length_mm: 60, width_mm: 100, height_mm: 13 }
  - { type: dimple, chainage_m: 0.4, clock_deg: 270, length_mm: 60, width_mm: 60, height_mm: 4 }
  - { type: joint, chainage_m: 0.6, length_mm: 20, height_mm: 3 }
  - { type: wrinkle, chainage_m: 0.5, clock_deg: 0, length_mm: 60, width_mm: 80, height_mm: 2, on_liner: 1 }
liner:
  thickness_mm: 3
  thin_spots:
    - { chainage_m: 0.45, clock_deg: 180, length_mm: 80, width_mm: 80, thickness_mm: 0.5 }
colour:
  patches:
    - { chainage_m: 0.4, clock_deg: 330, length_mm: 200, width_mm: 40, rgb: [ 0.8, 0.1, 0.1 ], on_liner: 1 }
robot:
  start_chainage_m: 0.1
  speed_mps: 0.2
  travel_m: 0.2
  idle_start_s: 0.05
  idle_end_s: 0.05
cameras:
  width: 160
  height: 96
  fps: 4
rfid:
  enabled: 1
  tags: { first_chainage_m: 0.2, spacing_m: 0.3, stray_count: 1 }
)";

struct Sim {
  test::TempDir dir;
  std::string scene = dir.file("tiny.yml");
  Sim() { test::write_file(scene, kTinyScene); }
  test::RunResult run(const std::string& out, const std::string& args = "") {
    return test::run_tool("pipesim", args + " '" + scene + "' '" + dir.file(out) + "'");
  }
};

}  // namespace

TEST(Pipesim, WritesACompleteDeploymentThatChecksOut) {
  Sim s;
  auto r = s.run("d", "--seed 3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string d = s.dir.file("d");
  for (const char* f : {"deployment.yml", "calib/stereo.yml", "frames/frames.csv", "frames/left/000000.png",
                        "frames/right/000000.png", "frames/rgb/000000.png", "odometry/encoder.csv",
                        "odometry/laser.csv", "odometry/cmd.csv", "rfid/reads.csv", "rfid/tags.csv", "truth/pose.csv",
                        "truth/odometry.csv", "truth/defects.csv", "truth/patches.csv", "truth/tags.csv",
                        "truth/radius_map.csv", "truth/liner_thickness_map.csv", "truth/liner_thin_spots.csv",
                        "truth/scene.yml", "deployment.yml.meta.json"})
    EXPECT_TRUE(fs::is_regular_file(d + "/" + f)) << f;
  EXPECT_FALSE(fs::exists(d + ".partial"));
  auto c = test::run_tool("checkdeploy", "--all-images '" + d + "'");
  EXPECT_EQ(c.exit_code, 0) << c.out << c.err;

  // The folder reads back through the contract's own readers.
  auto dep = deploy::Deployment::open(d);
  const auto meta = dep.meta();
  EXPECT_EQ(meta.stage, "post");
  EXPECT_EQ(meta.direction, 1);
  EXPECT_DOUBLE_EQ(meta.start_chainage_m, 0.1);
  const auto calib = dep.calib();
  EXPECT_EQ(calib.image_width, 160);
  ASSERT_TRUE(calib.laser_plane.has_value());
  EXPECT_DOUBLE_EQ((*calib.laser_plane)[3], -200);  // the ring 200 mm ahead of the left camera
  const auto frames = dep.frames();
  EXPECT_EQ(frames.size(), 9u);  // 0.05 s idle, 2 s to 0.2 m and back to rest, 0.05 s idle: 2.1 s at 4 Hz
  EXPECT_EQ(dep.tags().size(), 3u);  // known tags only; the stray one is read but not listed
  const auto reads = dep.reads();
  EXPECT_GT(reads.size(), 20u);
  EXPECT_EQ(test::read_file(d + "/truth/scene.yml"), kTinyScene);
  // Four defects in the truth; the liner's wrinkle is present in this post run.
  const std::string defects = test::read_file(d + "/truth/defects.csv");
  EXPECT_EQ(defects.substr(0, defects.find('\n')),
            "id,type,profile,chainage_m,clock_deg,length_mm,width_mm,height_mm,radial_deviation_mm,waves,painted,"
            "ir_reflectance,on_liner,present");
  EXPECT_NE(defects.find("\n1,plate,flat,0.35,90,60,100.000,13,-13,1,0,,0,1\n"), std::string::npos) << defects;
  EXPECT_NE(defects.find("\n3,joint,flat,0.6,0,20,"), std::string::npos) << defects;
  auto meta_json = nlohmann::json::parse(test::read_file(d + "/deployment.yml.meta.json"));
  EXPECT_EQ(meta_json["tool"], "pipesim");
  EXPECT_EQ(meta_json["summary"]["frames"], 9);
  EXPECT_EQ(meta_json["options"]["seed"], 3);
  // Progress and a closing summary on stderr, nothing on stdout.
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find(": 9 frames in "), std::string::npos) << r.err;
}

TEST(Pipesim, OutputsDoNotDependOnThreads) {
  Sim s;
  ASSERT_EQ(s.run("one", "--threads 1").exit_code, 0);
  ASSERT_EQ(s.run("two", "--threads 2").exit_code, 0);
  for (const char* f : {"frames/left/000003.png", "frames/right/000005.png", "frames/rgb/000002.png",
                        "odometry/encoder.csv", "rfid/reads.csv", "truth/radius_map.csv", "calib/stereo.yml"})
    EXPECT_EQ(test::read_file(s.dir.file("one/") + f), test::read_file(s.dir.file("two/") + f)) << f;
  // Another seed: other noise in the images and logs, the same pipe.
  ASSERT_EQ(s.run("other", "--seed 2").exit_code, 0);
  EXPECT_NE(test::read_file(s.dir.file("one/frames/left/000003.png")),
            test::read_file(s.dir.file("other/frames/left/000003.png")));
  EXPECT_EQ(test::read_file(s.dir.file("one/truth/radius_map.csv")),
            test::read_file(s.dir.file("other/truth/radius_map.csv")));
}

TEST(Pipesim, RefusesToOverwriteUnlessForced) {
  Sim s;
  ASSERT_EQ(s.run("d").exit_code, 0);
  auto again = s.run("d");
  EXPECT_EQ(again.exit_code, 1);
  EXPECT_EQ(again.err, "pipesim: error: " + s.dir.file("d") +
                           ": is not empty; refusing to overwrite it (--force replaces it)\n");
  test::write_file(s.dir.file("d/stale.txt"), "old");
  auto forced = s.run("d", "--force --frames-max 2");
  EXPECT_EQ(forced.exit_code, 0) << forced.err;
  EXPECT_FALSE(fs::exists(s.dir.file("d/stale.txt")));
  EXPECT_EQ(deploy::Deployment::open(s.dir.file("d")).frames().size(), 2u);
  // An empty folder (e.g. made by make) is fine without --force.
  fs::create_directories(s.dir.file("empty"));
  EXPECT_EQ(s.run("empty", "--no-frames").exit_code, 0);
}

TEST(Pipesim, RfidOnlyRunAndStageOverride) {
  Sim s;
  auto r = s.run("rf", "--no-frames --stage pre");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string d = s.dir.file("rf");
  EXPECT_FALSE(fs::exists(d + "/frames"));
  EXPECT_FALSE(fs::exists(d + "/calib"));
  EXPECT_FALSE(fs::exists(d + "/truth/liner_thickness_map.csv"));  // pre: no liner yet
  EXPECT_TRUE(fs::exists(d + "/rfid/reads.csv"));
  EXPECT_EQ(deploy::Deployment::open(d).meta().stage, "pre");
  EXPECT_EQ(deploy::Deployment::open(d).meta().liner, "");
  EXPECT_EQ(test::run_tool("checkdeploy", "'" + d + "'").exit_code, 0);
  const std::string defects = test::read_file(d + "/truth/defects.csv");
  EXPECT_NE(defects.find("\n4,wrinkle,cosine,0.5,0,60,80.000,2,-2,3,0,,1,0\n"), std::string::npos) << defects;
}

TEST(Pipesim, BadScenesAndOptionsFailClearly) {
  Sim s;
  test::write_file(s.scene, std::string(kTinyScene) + "truth:\n  radius_map_stp_mm: 5\n");
  auto r = s.run("x");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err, "pipesim: error: " + s.scene +
                       ": unknown key 'truth.radius_map_stp_mm' (did you mean 'truth.radius_map_step_mm'?)\n");
  EXPECT_FALSE(fs::exists(s.dir.file("x")));
  auto u = test::run_tool("pipesim", "--fps 500 a.yml out");
  EXPECT_EQ(u.exit_code, 2);
  EXPECT_NE(u.err.find("--fps: expected a value in [0, 240] Hz, got 500"), std::string::npos) << u.err;
  auto m = test::run_tool("pipesim", "'" + s.scene + "'");
  EXPECT_EQ(m.exit_code, 2);
  auto h = test::run_tool("pipesim", "--help");
  EXPECT_EQ(h.exit_code, 0);
  for (const char* o : {"--seed", "--stage", "--frames-max", "--no-frames", "--threads", "--force", "--fps"})
    EXPECT_NE(h.out.find(o), std::string::npos) << o;
}

}}  // namespace PIPESCAN_TEST_UNIT
