// calibrate through the real executable: OpenCV's own stereo chessboard sample (a real,
// non-rendered set, from Debian's opencv-doc), and the bad-input messages.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "pipescan/deploy/deployment.hpp"
#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

const std::string kSample = "/usr/share/doc/opencv-doc/examples/data";
// left10/right10 are not in the sample.
const int kSampleViews[] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14};

std::string two(int i) {
  char b[8];
  std::snprintf(b, sizeof b, "%02d", i);
  return b;
}

bool have_sample() {
  for (int i : kSampleViews)
    if (!fs::exists(kSample + "/left" + two(i) + ".jpg") || !fs::exists(kSample + "/right" + two(i) + ".jpg"))
      return false;
  return true;
}

// <dir>/left/leftNN.jpg and <dir>/right/rightNN.jpg, as OpenCV names them.
void copy_sample(const std::string& dir, const std::vector<int>& views) {
  fs::create_directories(dir + "/left");
  fs::create_directories(dir + "/right");
  for (int i : views) {
    fs::copy_file(kSample + "/left" + two(i) + ".jpg", dir + "/left/left" + two(i) + ".jpg");
    fs::copy_file(kSample + "/right" + two(i) + ".jpg", dir + "/right/right" + two(i) + ".jpg");
  }
}

std::string q(const std::string& s) { return "'" + s + "'"; }

std::string last_line(const std::string& s) {
  std::string t = s;
  while (!t.empty() && t.back() == '\n') t.pop_back();
  auto p = t.rfind('\n');
  return p == std::string::npos ? t : t.substr(p + 1);
}

nlohmann::json read_json(const std::string& path) { return nlohmann::json::parse(test::read_file(path)); }

// A grey image with no chessboard in it.
void write_blank(const std::string& path, int w, int h) {
  fs::create_directories(fs::path(path).parent_path());
  cv::Mat img(h, w, CV_8UC1, cv::Scalar(128));
  cv::circle(img, {w / 2, h / 2}, h / 4, cv::Scalar(30), -1);
  ASSERT_TRUE(test::imwrite(path, img));
}

}  // namespace

#define REQUIRE_SAMPLE()                                                                                  \
  if (!have_sample())                                                                                     \
  GTEST_SKIP() << "OpenCV's stereo chessboard sample is absent (" << kSample                              \
               << "/left01.jpg ...): install the Debian package opencv-doc (make deps-check)"

TEST(Calibrate, RealOpenCVStereoSampleUnderHalfPixel) {
  REQUIRE_SAMPLE();
  test::TempDir d;
  copy_sample(d.file("cb"), std::vector<int>(std::begin(kSampleViews), std::end(kSampleViews)));
  const std::string out = d.file("out/stereo.yml");
  auto r = test::run_tool("calibrate", "--no-rgb --board-cols 9 --board-rows 6 --square-mm 25 " + q(d.file("cb")) +
                                           " " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::printf("%s", r.err.c_str());
  const auto meta = read_json(out + ".meta.json");
  const auto& s = meta["summary"];
  const double left = s["left_rms_px"], right = s["right_rms_px"], stereo = s["stereo_rms_px"];
  std::printf("OpenCV sample (13 pairs, 640x480): left RMS %.4f px, right RMS %.4f px, stereo RMS %.4f px, "
              "baseline %.2f mm\n",
              left, right, stereo, double(s["baseline_mm"]));
  EXPECT_LT(left, 0.5);
  EXPECT_LT(right, 0.5);
  EXPECT_LT(stereo, 0.5);
  EXPECT_EQ(int(s["used_views"]), 13);

  // The calibration reads back through the contract reader; --no-rgb copies the left camera.
  const deploy::StereoCalib c = deploy::read_stereo_yml(out);
  EXPECT_EQ(c.image_width, 640);
  EXPECT_EQ(c.image_height, 480);
  EXPECT_EQ(c.rgb_width, 640);
  EXPECT_FALSE(c.laser_plane.has_value());
  EXPECT_EQ(cv::norm(cv::Matx33d(c.K3 - c.K1)), 0.0);
  EXPECT_EQ(cv::norm(c.T3), 0.0);
  EXPECT_EQ(cv::norm(cv::Matx33d(c.R3 - cv::Matx33d::eye())), 0.0);
  // The sample's rig: cameras side by side (|Tx| dominates), a few cm apart (squares of "25 mm").
  EXPECT_GT(std::abs(c.T[0]), 5 * std::abs(c.T[1]));

  // The per-view CSV beside the output, one row per view, every view used.
  const std::string csv = test::read_file(d.file("out/stereo.views.csv"));
  EXPECT_EQ(csv.rfind("view,left_rms_px,right_rms_px,rgb_rms_px,used,note\n", 0), 0u) << csv;
  EXPECT_NE(csv.find("\n01,"), std::string::npos) << csv;
  EXPECT_NE(csv.find("\n14,"), std::string::npos) << csv;
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 14);
  EXPECT_TRUE(fs::exists(d.file("out/stereo.views.csv.meta.json")));
}

TEST(Calibrate, OutlierViewIsDroppedAndResolved) {
  REQUIRE_SAMPLE();
  test::TempDir d;
  copy_sample(d.file("cb"), std::vector<int>(std::begin(kSampleViews), std::end(kSampleViews)));
  auto r = test::run_tool("calibrate", "--no-rgb --max-view-rms 0.25 " + q(d.file("cb")) + " " + q(d.file("s.yml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string csv = test::read_file(d.file("s.views.csv"));
  EXPECT_NE(csv.find("outlier:"), std::string::npos) << csv;
  EXPECT_NE(r.err.find("dropping "), std::string::npos) << r.err;
  const auto s = read_json(d.file("s.yml.meta.json"))["summary"];
  EXPECT_LT(int(s["used_views"]), 13);
  EXPECT_LT(double(s["stereo_rms_px"]), 0.5);
}

TEST(Calibrate, RefusesWithoutRgbUnlessNoRgb) {
  REQUIRE_SAMPLE();
  test::TempDir d;
  copy_sample(d.file("cb"), {1, 2, 3, 4, 5, 6});
  auto r = test::run_tool("calibrate", q(d.file("cb")) + " " + q(d.file("s.yml")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(last_line(r.err), "calibrate: error: " + d.file("cb/rgb") +
                                  ": missing folder: expected the RGB camera's chessboard images (--no-rgb calibrates "
                                  "without them and copies the left camera into K3 D3, with R3 = I and T3 = 0)");
  EXPECT_FALSE(fs::exists(d.file("s.yml")));
}

TEST(Calibrate, TooFewViewsNamesTheRejectedImages) {
  REQUIRE_SAMPLE();
  test::TempDir d;
  copy_sample(d.file("cb"), {1, 2, 4, 5, 6});
  // Board not found: a blank image in place of left03 (view 03), and a left without right.
  write_blank(d.file("cb/left/left03.jpg"), 640, 480);
  fs::copy_file(kSample + "/right03.jpg", d.file("cb/right/right03.jpg"));
  fs::copy_file(kSample + "/left07.jpg", d.file("cb/left/left07.jpg"));
  test::write_file(d.file("cb/right/right08.png"), "not a png");
  fs::copy_file(kSample + "/left08.jpg", d.file("cb/left/left08.jpg"));
  auto r = test::run_tool("calibrate", "--no-rgb " + q(d.file("cb")) + " " + q(d.file("out/s.yml")));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(last_line(r.err), "calibrate: error: " + d.file("cb") +
                                  ": only 5 usable views (need 6): board not found in left03.jpg; no right image for "
                                  "left07.jpg; unreadable right08.png")
      << r.err;
  EXPECT_NE(r.err.find("cannot read " + d.file("cb/right/right08.png") + " (skipped)"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d.file("out/s.yml")));
  EXPECT_FALSE(fs::exists(d.file("out/s.views.csv")));
}

TEST(Calibrate, UnreadableImageIsSkippedAndNamed) {
  REQUIRE_SAMPLE();
  test::TempDir d;
  copy_sample(d.file("cb"), {1, 2, 3, 4, 5, 6, 7, 8});
  test::write_file(d.file("cb/left/left09.jpg"), "garbage");
  fs::copy_file(kSample + "/right09.jpg", d.file("cb/right/right09.jpg"));
  auto r = test::run_tool("calibrate", "--no-rgb " + q(d.file("cb")) + " " + q(d.file("s.yml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("cannot read " + d.file("cb/left/left09.jpg") + " (skipped)"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("1 unreadable image(s)"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("view 09 (rejected): unreadable left09.jpg"), std::string::npos) << r.err;
  const std::string csv = test::read_file(d.file("s.views.csv"));
  EXPECT_NE(csv.find("\n09,,,,0,unreadable left09.jpg\n"), std::string::npos) << csv;
  const auto s = read_json(d.file("s.yml.meta.json"))["summary"];
  EXPECT_EQ(int(s["used_views"]), 8);
}

TEST(Calibrate, ImagesOfDifferentSizesInOneCamera) {
  REQUIRE_SAMPLE();
  test::TempDir d;
  copy_sample(d.file("cb"), {1, 2, 3, 4, 5, 6});
  cv::Mat small;
  cv::resize(test::imread(kSample + "/left07.jpg"), small, {320, 240});
  test::imwrite(d.file("cb/left/left07.png"), small);
  fs::copy_file(kSample + "/right07.jpg", d.file("cb/right/right07.jpg"));
  auto r = test::run_tool("calibrate", "--no-rgb " + q(d.file("cb")) + " " + q(d.file("s.yml")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(last_line(r.err), "calibrate: error: " + d.file("cb/left/left07.png") +
                                  ": image is 320x240, expected 640x480 like left01.jpg (one size per camera)");
  EXPECT_FALSE(fs::exists(d.file("s.yml")));
}

TEST(Calibrate, MissingOrEmptyFolders) {
  test::TempDir d;
  auto run = [&](const std::string& dir) {
    return last_line(test::run_tool("calibrate", "--no-rgb " + q(dir) + " " + q(d.file("s.yml"))).err);
  };
  EXPECT_EQ(run(d.file("nope")), "calibrate: error: " + d.file("nope") +
                                     ": no such folder: expected a checkerboard folder with left/ and right/ (and "
                                     "rgb/) images");
  fs::create_directories(d.file("empty"));
  EXPECT_EQ(run(d.file("empty")),
            "calibrate: error: " + d.file("empty/left") + ": missing folder: expected the left IR camera's chessboard images");
  fs::create_directories(d.file("l/left"));
  EXPECT_EQ(run(d.file("l")),
            "calibrate: error: " + d.file("l/right") + ": missing folder: expected the right IR camera's chessboard images");
  fs::create_directories(d.file("l/right"));
  EXPECT_EQ(run(d.file("l")),
            "calibrate: error: " + d.file("l/left") + ": no chessboard images (expected .png or .jpg files)");
  EXPECT_FALSE(fs::exists(d.file("s.yml")));
  auto r = test::run_tool("calibrate", "--no-rgb " + q(d.file("l")) + " " + q(d.file("s.yml")));
  EXPECT_EQ(r.exit_code, 1);
}

TEST(Calibrate, UsageErrors) {
  EXPECT_EQ(test::run_tool("calibrate", "").exit_code, 2);
  EXPECT_EQ(test::run_tool("calibrate", "a").exit_code, 2);
  EXPECT_EQ(test::run_tool("calibrate", "--board-cols 1 a b").exit_code, 2);
  EXPECT_EQ(test::run_tool("calibrate", "--square-mm -3 a b").exit_code, 2);
  auto h = test::run_tool("calibrate", "--help");
  EXPECT_EQ(h.exit_code, 0);
  EXPECT_NE(h.out.find("--square-mm"), std::string::npos) << h.out;
  EXPECT_NE(h.out.find("mm"), std::string::npos);
}

TEST(Calibrate, PipesimCheckerboardRoundTrip) {
  test::TempDir d;
  auto sim = test::run_tool("pipesim", "-q --frames-max 1 --no-truth-maps --checkerboard 8 " +
                                           q(test::source_dir() + "/samples/scenes/lab-445.yml") + " " + q(d.file("dep")));
  ASSERT_EQ(sim.exit_code, 0) << sim.err;
  ASSERT_TRUE(fs::exists(d.file("dep/calib/checkerboard/rgb/007.png")));
  auto r = test::run_tool("calibrate", "--board-cols 9 --board-rows 6 --square-mm 30 " +
                                           q(d.file("dep/calib/checkerboard")) + " " + q(d.file("out/stereo.yml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto truth = deploy::read_stereo_yml(d.file("dep/calib/stereo.yml"));
  const auto c = deploy::read_stereo_yml(d.file("out/stereo.yml"));
  const auto s = read_json(d.file("out/stereo.yml.meta.json"))["summary"];
  std::printf("pipesim lab-445, 8 views: stereo RMS %.4f px, fx %.3f (%.3f), |T| %.3f (%.3f) mm\n",
              double(s["stereo_rms_px"]), c.K1(0, 0), truth.K1(0, 0), cv::norm(c.T), cv::norm(truth.T));
  EXPECT_EQ(int(s["used_views"]), 8);
  EXPECT_LT(double(s["stereo_rms_px"]), 0.3);
  EXPECT_NEAR(c.K1(0, 0), truth.K1(0, 0), 0.005 * truth.K1(0, 0));
  EXPECT_NEAR(cv::norm(c.T), cv::norm(truth.T), 0.5);
  EXPECT_EQ(c.rgb_width, truth.rgb_width);
}

}}  // namespace PIPESCAN_TEST_UNIT
