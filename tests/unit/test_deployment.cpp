// The Deployment object: which parts a (partial) folder holds, where they live, and the exact
// message a tool gives for the part it needs and does not find.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;

namespace pipescan::deploy {
namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using test::TempDir;
using test::data_error;
using test::write_file;

const char* kMeta =
    "%YAML:1.0\npipe_id: \"SW-000123\"\nstage: \"pre\"\ndate: \"2026-11-03\"\nnominal_diameter_mm: 445.\n"
    "start_chainage_m: 12.5\ndirection: -1\nliner: \"\"\n";

// deployment.yml, encoder log and frames with only the left camera folder: an incomplete run.
void make_partial(const TempDir& t) {
  write_file(t.file("deployment.yml"), kMeta);
  write_file(t.file("odometry/encoder.csv"), "t_s,distance_m\n0,0\n0.1,0.02\n");
  write_file(t.file("frames/frames.csv"), "frame,t_s\n");
  fs::create_directories(t.file("frames/left"));
  fs::create_directories(t.file("calib/checkerboard/left"));
  fs::create_directories(t.file("truth"));
  // A folder where a file is expected does not count as the part.
  fs::create_directories(t.file("rfid/tags.csv"));
}

TEST(DeploymentFolder, OpenMissingFolder) {
  TempDir t;
  const std::string dir = t.file("nope");
  EXPECT_THROW(Deployment::open(dir), DataError);
  EXPECT_EQ(data_error([&] { Deployment::open(dir); }),
            dir + ": cannot open deployment folder: No such file or directory");
}

TEST(DeploymentFolder, OpenRegularFile) {
  TempDir t;
  const std::string file = t.file("deployment.yml");
  write_file(file, kMeta);
  EXPECT_THROW(Deployment::open(file), DataError);
  EXPECT_EQ(data_error([&] { Deployment::open(file); }), file + ": not a directory (expected a deployment folder)");
}

TEST(DeploymentFolder, OpenStripsTrailingSlashes) {
  TempDir t;
  EXPECT_EQ(Deployment::open(t.path() + "//").dir(), t.path());
}

TEST(DeploymentFolder, HasOnPartialFolder) {
  TempDir t;
  make_partial(t);
  Deployment d = Deployment::open(t.path());
  EXPECT_TRUE(d.has(Part::Meta));
  EXPECT_TRUE(d.has(Part::Encoder));
  EXPECT_TRUE(d.has(Part::Truth));
  EXPECT_FALSE(d.has(Part::Calib));
  EXPECT_FALSE(d.has(Part::Checkerboard));  // right/ missing
  EXPECT_FALSE(d.has(Part::Frames));        // right/ missing
  EXPECT_FALSE(d.has(Part::Laser));
  EXPECT_FALSE(d.has(Part::Cmd));
  EXPECT_FALSE(d.has(Part::Reads));
  EXPECT_FALSE(d.has(Part::Tags));          // a directory, not a file

  fs::create_directories(t.file("frames/right"));
  fs::create_directories(t.file("calib/checkerboard/right"));
  EXPECT_TRUE(d.has(Part::Frames));  // rgb/ is optional
  EXPECT_TRUE(d.has(Part::Checkerboard));
}

TEST(DeploymentFolder, RequireNamesThePartTheFileAndTheTool) {
  TempDir t;
  make_partial(t);
  Deployment d = Deployment::open(t.path());
  EXPECT_NO_THROW(d.require(Part::Encoder, "pflocalise"));
  EXPECT_THROW(d.require(Part::Laser, "pflocalise"), DataError);
  EXPECT_EQ(data_error([&] { d.require(Part::Laser, "pflocalise"); }),
            t.path() + ": no laser distance log (missing odometry/laser.csv), which pflocalise needs");
  EXPECT_EQ(data_error([&] { d.require(Part::Frames, "profile"); }),
            t.path() + ": no camera frames (missing frames/right/), which profile needs");
  EXPECT_EQ(data_error([&] { d.require(Part::Checkerboard, "calibrate"); }),
            t.path() + ": no checkerboard images (missing calib/checkerboard/right/), which calibrate needs");
  EXPECT_EQ(data_error([&] { d.require(Part::Calib, "profile"); }),
            t.path() + ": no stereo calibration (missing calib/stereo.yml), which profile needs");
  EXPECT_EQ(data_error([&] { d.require(Part::Tags, "rfidlocalise"); }),
            t.path() + ": no RFID tag positions (missing rfid/tags.csv), which rfidlocalise needs");

  TempDir empty;
  Deployment e = Deployment::open(empty.path());
  EXPECT_EQ(data_error([&] { e.require(Part::Encoder, "pflocalise"); }),
            empty.path() + ": no wheel encoder log (missing odometry/encoder.csv), which pflocalise needs");
  EXPECT_EQ(data_error([&] { e.require(Part::Frames, "profile"); }),
            empty.path() + ": no camera frames (missing frames/frames.csv), which profile needs");
  EXPECT_EQ(data_error([&] { e.require(Part::Truth, "evaluate"); }),
            empty.path() + ": no ground truth (missing truth/), which evaluate needs");
}

TEST(DeploymentFolder, Paths) {
  TempDir t;
  Deployment d = Deployment::open(t.path());
  const std::string& dir = t.path();
  EXPECT_EQ(d.path(Part::Meta), dir + "/deployment.yml");
  EXPECT_EQ(d.path(Part::Calib), dir + "/calib/stereo.yml");
  EXPECT_EQ(d.path(Part::Checkerboard), dir + "/calib/checkerboard");
  EXPECT_EQ(d.path(Part::Frames), dir + "/frames/frames.csv");
  EXPECT_EQ(d.path(Part::Encoder), dir + "/odometry/encoder.csv");
  EXPECT_EQ(d.path(Part::Laser), dir + "/odometry/laser.csv");
  EXPECT_EQ(d.path(Part::Cmd), dir + "/odometry/cmd.csv");
  EXPECT_EQ(d.path(Part::Reads), dir + "/rfid/reads.csv");
  EXPECT_EQ(d.path(Part::Tags), dir + "/rfid/tags.csv");
  EXPECT_EQ(d.path(Part::Truth), dir + "/truth");
  EXPECT_EQ(d.camera_dir(Camera::Right), dir + "/frames/right");
  EXPECT_EQ(d.frame_path(Camera::Left, 12), dir + "/frames/left/000012.png");
  EXPECT_EQ(d.frame_path(Camera::Rgb, 999999), dir + "/frames/rgb/999999.png");
}

TEST(DeploymentFolder, FrameFileName) {
  EXPECT_EQ(frame_file_name(0), "000000.png");
  EXPECT_EQ(frame_file_name(123), "000123.png");
  EXPECT_THROW(frame_file_name(-1), std::out_of_range);
  EXPECT_THROW(frame_file_name(1000000), std::out_of_range);
}

TEST(DeploymentFolder, PartNames) {
  EXPECT_STREQ(part_name(Part::Meta), "deployment.yml");
  EXPECT_STREQ(part_name(Part::Frames), "frames");
  EXPECT_STREQ(part_name(Part::Reads), "rfid reads");
  EXPECT_STREQ(part_name(Part::Tags), "rfid tags");
}

TEST(DeploymentFolder, Describe) {
  TempDir t;
  make_partial(t);
  fs::create_directories(t.file("frames/right"));
  fs::create_directories(t.file("frames/rgb"));
  const std::vector<std::string> expected = {
      "  [x] deployment.yml   deployment.yml",
      "  [ ] calibration      calib/stereo.yml",
      "  [ ] checkerboard     calib/checkerboard/ (left/ right/), missing calib/checkerboard/right/",
      "  [x] frames           frames/frames.csv (+ left/ right/ rgb/)",
      "  [x] encoder          odometry/encoder.csv",
      "  [ ] laser            odometry/laser.csv",
      "  [ ] cmd              odometry/cmd.csv",
      "  [ ] imu              odometry/imu.csv",
      "  [ ] rfid reads       rfid/reads.csv",
      "  [ ] rfid tags        rfid/tags.csv",
      "  [x] truth            truth/",
  };
  EXPECT_EQ(Deployment::open(t.path()).describe(), expected);

  TempDir empty;
  write_file(empty.file("frames/frames.csv"), "frame,t_s\n");
  const auto lines = Deployment::open(empty.path()).describe();
  ASSERT_EQ(lines.size(), 11u);
  EXPECT_EQ(lines[3], "  [ ] frames           frames/frames.csv (+ left/ right/), missing frames/left/");
}

TEST(DeploymentFolder, LoadersRequireTheirPart) {
  TempDir t;
  make_partial(t);
  Deployment d = Deployment::open(t.path());
  DeploymentMeta m = d.meta();
  EXPECT_EQ(m.pipe_id, "SW-000123");
  EXPECT_EQ(m.start_chainage_m, 12.5);
  EXPECT_EQ(m.direction, -1);
  EXPECT_EQ(data_error([&] { d.calib(); }),
            t.path() + ": no stereo calibration (missing calib/stereo.yml), which this tool needs");
  EXPECT_EQ(data_error([&] { d.laser(); }),
            t.path() + ": no laser distance log (missing odometry/laser.csv), which this tool needs");
  EXPECT_EQ(data_error([&] { d.reads(); }),
            t.path() + ": no RFID read log (missing rfid/reads.csv), which this tool needs");
  EXPECT_EQ(data_error([&] { d.frames(); }),
            t.path() + ": no camera frames (missing frames/right/), which this tool needs");
}

TEST(DeploymentFolder, LoadersReadThroughTheValidatingReaders) {
  TempDir t;
  Deployment d = Deployment::open(t.path());
  write_odometry_csv(d.path(Part::Encoder), {{0.0, 0.0}, {0.1, 0.02}, {0.2, 0.041}});
  const auto enc = d.encoder();
  ASSERT_EQ(enc.size(), 3u);
  EXPECT_EQ(enc[2].distance_m, 0.041);
  // A broken deployment.yml surfaces the reader's message, naming the file.
  write_file(d.path(Part::Meta), "%YAML:1.0\npipe_id: \"SW-1\"\n");
  EXPECT_EQ(data_error([&] { d.meta(); }), d.path(Part::Meta) + ": missing key 'stage'");
}

}}  // namespace PIPESCAN_TEST_UNIT
}  // namespace pipescan::deploy
