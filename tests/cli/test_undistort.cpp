// undistort through the real executable on a small hand-made deployment (320x180 rig): the
// files it writes and their agreement with the library's rig, determinism, alpha, --points,
// and every bad-input rule (message, exit code 1, no output left behind).
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/profile/stereo.hpp"
#include "pipescan/profile/undistort.hpp"
#include "pipescan/sim/render.hpp"
#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

constexpr int kW = 320, kH = 180;

std::string q(const std::string& s) { return "'" + s + "'"; }

std::string last_line(const std::string& s) {
  std::string t = s;
  while (!t.empty() && t.back() == '\n') t.pop_back();
  auto p = t.rfind('\n');
  return p == std::string::npos ? t : t.substr(p + 1);
}

// Calibration written without the contract writer's checks, so tests can store what it refuses.
void write_raw_calib(const std::string& path, const deploy::StereoCalib& c) {
  fs::create_directories(fs::path(path).parent_path());
  cv::FileStorage out(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
  out << "image_width" << c.image_width << "image_height" << c.image_height;
  out << "rgb_width" << c.rgb_width << "rgb_height" << c.rgb_height;
  out << "K1" << cv::Mat(c.K1) << "D1" << c.D1 << "K2" << cv::Mat(c.K2) << "D2" << c.D2;
  out << "R" << cv::Mat(c.R) << "T" << cv::Mat(c.T);
  out << "K3" << cv::Mat(c.K3) << "D3" << c.D3 << "R3" << cv::Mat(c.R3) << "T3" << cv::Mat(c.T3);
}

// Textured frames (noise blobs and lines) so that a remap has something to move.
cv::Mat frame_image(int cam, long frame, int type) {
  std::mt19937 rng(unsigned(100 * frame + cam));
  std::uniform_int_distribution<int> X(0, kW - 1), Y(0, kH - 1), G(30, 250);
  cv::Mat img(kH, kW, type, cv::Scalar::all(40));
  for (int i = 0; i < 40; ++i) cv::circle(img, {X(rng), Y(rng)}, 3 + i % 7, cv::Scalar(G(rng), G(rng), G(rng)), -1);
  for (int i = 0; i < 10; ++i) cv::line(img, {X(rng), Y(rng)}, {X(rng), Y(rng)}, cv::Scalar::all(G(rng)), 2);
  return img;
}

deploy::StereoCalib small_rig() { return sim::default_rig(60, 100, kW, kH); }

// <dir>/calib/stereo.yml and frames/{left,right,rgb}/NNNNNN.png for frames 0..n-1.
void make_deployment(const std::string& dir, int n, bool rgb = true) {
  deploy::write_stereo_yml(dir + "/calib/stereo.yml", small_rig());
  std::vector<deploy::FrameStamp> fr;
  for (int k = 0; k < n; ++k) fr.push_back({k, k / 30.0});
  fs::create_directories(dir + "/frames");
  deploy::write_frames_csv(dir + "/frames/frames.csv", fr);
  for (const char* cam : {"left", "right", "rgb"}) {
    if (!rgb && std::string(cam) == "rgb") continue;
    fs::create_directories(dir + "/frames/" + cam);
    for (int k = 0; k < n; ++k) {
      const int c = std::string(cam) == "left" ? 1 : std::string(cam) == "right" ? 2 : 3;
      ASSERT_TRUE(test::imwrite(dir + "/frames/" + cam + "/" + deploy::frame_file_name(k),
                              frame_image(c, k, c == 3 ? CV_8UC3 : CV_8UC1)));
    }
  }
}

size_t files_under(const std::string& dir) {
  if (!fs::exists(dir)) return 0;
  size_t n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) ++n;
  return n;
}

test::RunResult undistort(const std::string& args) { return test::run_tool("undistort", args); }

cv::Mat read_yml_mat(const std::string& path, const std::string& key) {
  cv::FileStorage fsr(path, cv::FileStorage::READ);
  cv::Mat m;
  fsr[key] >> m;
  return m;
}

using test::read_csv;

}  // namespace

TEST(Undistort, WritesRectificationAndImagesAsTheLibraryRig) {
  test::TempDir d;
  make_deployment(d.file("dep"), 4);
  const std::string out = d.file("out");
  auto r = undistort("--images --rgb --threads 2 " + q(d.file("dep")) + " " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("rectified: 4 frames"), std::string::npos) << r.err;

  const deploy::StereoCalib calib = small_rig();
  const profile::StereoRig rig = profile::StereoRig::from_calib(calib);
  const std::string yml = out + "/rectification.yml";
  ASSERT_TRUE(fs::exists(yml));
  ASSERT_TRUE(fs::exists(yml + ".meta.json"));
  {
    cv::FileStorage fsr(yml, cv::FileStorage::READ);
    EXPECT_EQ(int(fsr["image_width"]), kW);
    EXPECT_EQ(int(fsr["image_height"]), kH);
    EXPECT_EQ(double(fsr["alpha"]), 0.0);
    EXPECT_NEAR(double(fsr["baseline_mm"]), 60.0, 1e-12);
    EXPECT_NEAR(double(fsr["focal_px"]), rig.f, 1e-9);
    EXPECT_EQ(std::string(fsr["source"]), d.file("dep") + "/calib/stereo.yml");
    std::vector<int> roi;
    fsr["valid_roi_left"] >> roi;
    ASSERT_EQ(roi.size(), 4u);
    EXPECT_EQ(roi[2], rig.roi1.width);
    EXPECT_EQ(int(fsr["rgb_width"]), kW);
  }
  EXPECT_LT(cv::norm(read_yml_mat(yml, "P1"), cv::Mat(rig.P1), cv::NORM_INF), 1e-9);
  EXPECT_LT(cv::norm(read_yml_mat(yml, "P2"), cv::Mat(rig.P2), cv::NORM_INF), 1e-9);
  EXPECT_LT(cv::norm(read_yml_mat(yml, "R1"), cv::Mat(rig.R1), cv::NORM_INF), 1e-12);
  EXPECT_LT(cv::norm(read_yml_mat(yml, "R2"), cv::Mat(rig.R2), cv::NORM_INF), 1e-12);
  EXPECT_LT(cv::norm(read_yml_mat(yml, "Q"), cv::Mat(rig.Q), cv::NORM_INF), 1e-9);
  const auto meta = nlohmann::json::parse(test::read_file(yml + ".meta.json"));
  EXPECT_EQ(meta["tool"], "undistort");
  EXPECT_EQ(int(meta["summary"]["frames_written"]), 4);

  // Each image is the library rig's remap of its source: exactly with the fixed-point tables
  // undistort uses; against float tables, only where a 1/32 px rounding of the table falls
  // differently (a few edge pixels, up to 1/32 of an edge's contrast).
  auto close = [](const cv::Mat& a, const cv::Mat& b) {
    cv::Mat diff;
    cv::absdiff(a, b, diff);
    diff = diff.reshape(1);
    double mx = 0;
    cv::minMaxLoc(diff, nullptr, &mx);
    const double off = double(cv::countNonZero(diff > 1)) / double(diff.total());
    EXPECT_LT(off, 0.005);
    EXPECT_LE(mx, 10.0);
  };
  for (int cam : {1, 2}) {
    cv::Mat mx, my, f1, f2, expect, fixed;
    rig.rectify_maps(cam, CV_32FC1, mx, my);
    rig.rectify_maps(cam, CV_16SC2, f1, f2);
    const std::string name = cam == 1 ? "left" : "right";
    for (int k = 0; k < 4; ++k) {
      const cv::Mat src = test::imread(d.file("dep/frames/" + name + "/" + deploy::frame_file_name(k)), cv::IMREAD_UNCHANGED);
      const cv::Mat got = test::imread(out + "/" + name + "/" + deploy::frame_file_name(k), cv::IMREAD_UNCHANGED);
      ASSERT_EQ(got.size(), cv::Size(kW, kH));
      ASSERT_EQ(got.type(), CV_8UC1);
      cv::remap(src, expect, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar());
      cv::remap(src, fixed, f1, f2, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar());
      EXPECT_EQ(cv::norm(got, fixed, cv::NORM_INF), 0.0) << name << " " << k;
      close(got, expect);
      EXPECT_GT(cv::norm(got, src, cv::NORM_L1), 0.0);  // it did move
    }
  }
  cv::Mat mx, my, expect;
  cv::initUndistortRectifyMap(cv::Mat(calib.K3), calib.D3, cv::noArray(), cv::Mat(calib.K3), {kW, kH}, CV_32FC1, mx, my);
  const cv::Mat src = test::imread(d.file("dep/frames/rgb/000003.png"), cv::IMREAD_UNCHANGED);
  const cv::Mat got = test::imread(out + "/rgb/000003.png", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(got.type(), CV_8UC3);
  cv::remap(src, expect, mx, my, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar());
  close(got, expect);
}

TEST(Undistort, OutputDoesNotDependOnThreads) {
  test::TempDir d;
  make_deployment(d.file("dep"), 5, false);
  ASSERT_EQ(undistort("--images --threads 1 " + q(d.file("dep")) + " " + q(d.file("a"))).exit_code, 0);
  ASSERT_EQ(undistort("--images --threads 2 " + q(d.file("dep")) + " " + q(d.file("b"))).exit_code, 0);
  for (const char* f : {"rectification.yml", "left/000000.png", "left/000004.png", "right/000002.png"})
    EXPECT_EQ(test::read_file(d.file(std::string("a/") + f)), test::read_file(d.file(std::string("b/") + f))) << f;
  EXPECT_FALSE(fs::exists(d.file("a/rgb")));
}

TEST(Undistort, RectificationAloneNeedsOnlyTheCalibration) {
  test::TempDir d;
  deploy::write_stereo_yml(d.file("dep/calib/stereo.yml"), small_rig());
  auto r = undistort(q(d.file("dep")) + " " + q(d.file("out")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(d.file("out/rectification.yml")));
  EXPECT_EQ(files_under(d.file("out")), 2u);  // and its sidecar
  // --images needs frames/.
  r = undistort("--images " + q(d.file("dep")) + " " + q(d.file("out2")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(last_line(r.err), "undistort: error: " + d.file("dep") +
                                  ": no camera frames (missing frames/frames.csv), which undistort --images needs");
  EXPECT_EQ(files_under(d.file("out2")), 0u);
}

TEST(Undistort, PointsFollowTheRigAndAlpha) {
  test::TempDir d;
  make_deployment(d.file("dep"), 2);
  test::write_file(d.file("p.csv"),
                   "camera,u,v\nleft,0,0\nleft,160.25,90.5\nright,319.5,179.5\nrgb,12,170\nright,-0.5,33.125\n");
  const deploy::StereoCalib calib = small_rig();
  for (double alpha : {0.0, 1.0}) {
    const std::string out = d.file("out" + std::to_string(int(alpha)));
    auto r = undistort("--alpha " + std::to_string(alpha) + " --points " + q(d.file("p.csv")) + " --images " +
                       q(d.file("dep")) + " " + q(out));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const profile::StereoRig rig = profile::StereoRig::from_calib(calib, alpha);
    EXPECT_LT(cv::norm(read_yml_mat(out + "/rectification.yml", "P1"), cv::Mat(rig.P1), cv::NORM_INF), 1e-9);
    EXPECT_TRUE(fs::exists(out + "/points_rectified.csv.meta.json"));
    const auto rows = read_csv(out + "/points_rectified.csv");
    ASSERT_EQ(rows.size(), 6u);
    EXPECT_EQ(rows[0], (std::vector<std::string>{"camera", "u", "v", "u_rect", "v_rect"}));
    EXPECT_EQ(rows[2][1], "160.25");
    for (size_t i = 1; i < rows.size(); ++i) {
      const cv::Point2d p(std::stod(rows[i][1]), std::stod(rows[i][2]));
      const std::string& cam = rows[i][0];
      const cv::Point2d e = cam == "rgb" ? profile::undistort_rgb(calib, {p})[0] : rig.rectify(cam == "left" ? 1 : 2, {p})[0];
      EXPECT_NEAR(std::stod(rows[i][3]), e.x, 1e-6) << i;
      EXPECT_NEAR(std::stod(rows[i][4]), e.y, 1e-6) << i;
    }
    // The image and point paths agree at the same alpha: the rectified images' table at the
    // mapped point names the original pixel again.
    cv::Mat mx, my;
    rig.rectify_maps(1, CV_32FC1, mx, my);
    const double ur = std::stod(rows[2][3]), vr = std::stod(rows[2][4]);
    cv::Mat sx, sy;
    cv::getRectSubPix(mx, {1, 1}, cv::Point2f(float(ur), float(vr)), sx);
    cv::getRectSubPix(my, {1, 1}, cv::Point2f(float(ur), float(vr)), sy);
    EXPECT_NEAR(sx.at<float>(0, 0), 160.25, 0.01);
    EXPECT_NEAR(sy.at<float>(0, 0), 90.5, 0.01);
  }
  EXPECT_NE(test::read_file(d.file("out0/points_rectified.csv")), test::read_file(d.file("out1/points_rectified.csv")));
  // alpha outside -1 or [0, 1]: usage errors.
  EXPECT_EQ(undistort("--alpha -0.5 " + q(d.file("dep")) + " " + q(d.file("o"))).exit_code, 2);
  EXPECT_EQ(undistort("--alpha 1.5 " + q(d.file("dep")) + " " + q(d.file("o"))).exit_code, 2);
  EXPECT_EQ(files_under(d.file("o")), 0u);
}

TEST(Undistort, BadPointsCsvNamesLineAndColumn) {
  test::TempDir d;
  make_deployment(d.file("dep"), 2);
  const std::string p = d.file("p.csv"), out = d.file("out");
  auto run = [&](const std::string& text) {
    test::write_file(p, text);
    auto r = undistort("--images --points " + q(p) + " " + q(d.file("dep")) + " " + q(out));
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_EQ(files_under(out), 0u) << text;
    return last_line(r.err);
  };
  const std::string e = "undistort: error: " + p;
  EXPECT_EQ(run("cam,u,v\nleft,1,2\n"), e + ":1: expected header starting with 'camera,u,v', got 'cam,u,v'");
  EXPECT_EQ(run("camera,u,v\nleft,1,2\nmiddle,3,4\n"), e + ":3:camera: expected left, right or rgb, got 'middle'");
  EXPECT_EQ(run("camera,u,v\nleft,abc,2\n"), e + ":2:u: expected a number, got 'abc'");
  EXPECT_EQ(run("camera,u,v\nright,10,500\n"),
            e + ":2:v: expected a pixel of the right image, -0.5 <= v <= 179.5, got 500");
  EXPECT_EQ(run("camera,u,v\nrgb,-3,5\n"), e + ":2:u: expected a pixel of the rgb image, -0.5 <= u <= 319.5, got -3");
  EXPECT_EQ(run("camera,u,v\nleft,1\n"), e + ":2: expected 3 fields, got 2");
  auto r = undistort("--points " + q(d.file("none.csv")) + " " + q(d.file("dep")) + " " + q(out));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(last_line(r.err), "undistort: error: " + d.file("none.csv") + ": cannot open: No such file or directory");
}

TEST(Undistort, ImageOfAnotherSizeStopsBeforeAnyOutput) {
  test::TempDir d;
  make_deployment(d.file("dep"), 4);
  test::imwrite(d.file("dep/frames/left/000002.png"), cv::Mat(90, 160, CV_8U, cv::Scalar(9)));
  auto r = undistort("--images " + q(d.file("dep")) + " " + q(d.file("out")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(last_line(r.err), "undistort: error: " + d.file("dep/frames/left/000002.png") +
                                  ": an image of 320x180 (the calibration's size), got 160x90");
  EXPECT_EQ(files_under(d.file("out")), 0u);
  // RGB sizes count with --rgb only.
  make_deployment(d.file("dep2"), 3);
  test::imwrite(d.file("dep2/frames/rgb/000001.png"), cv::Mat(100, 100, CV_8UC3, cv::Scalar::all(9)));
  EXPECT_EQ(undistort("--images " + q(d.file("dep2")) + " " + q(d.file("out2"))).exit_code, 0);
  r = undistort("--rgb " + q(d.file("dep2")) + " " + q(d.file("out3")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(last_line(r.err), "undistort: error: " + d.file("dep2/frames/rgb/000001.png") +
                                  ": an image of 320x180 (the calibration's size), got 100x100");
  EXPECT_EQ(files_under(d.file("out3")), 0u);
  fs::remove_all(d.file("dep2/frames/rgb"));
  r = undistort("--rgb " + q(d.file("dep2")) + " " + q(d.file("out3")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(last_line(r.err), "undistort: error: " + d.file("dep2/frames/rgb") +
                                  ": an image folder (--rgb undistorts the RGB frames)");
  EXPECT_EQ(files_under(d.file("out3")), 0u);
}

TEST(Undistort, MissingAndUnreadableFramesAreSkippedAndNamed) {
  test::TempDir d;
  make_deployment(d.file("dep"), 6);
  fs::remove(d.file("dep/frames/left/000001.png"));
  test::write_file(d.file("dep/frames/right/000003.png"), "not a png");
  const std::string out = d.file("out");
  auto r = undistort("--images " + q(d.file("dep")) + " " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("rectified: 6 frames, 2 skipped: missing image (1), unreadable image (1)"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("2 frame(s) skipped: 000001 (missing image), 000003 (unreadable image)"), std::string::npos)
      << r.err;
  for (int k : {0, 2, 4, 5}) {
    EXPECT_TRUE(fs::exists(out + "/left/" + deploy::frame_file_name(k))) << k;
    EXPECT_TRUE(fs::exists(out + "/right/" + deploy::frame_file_name(k))) << k;
  }
  for (int k : {1, 3}) {  // a skipped frame is written for neither camera
    EXPECT_FALSE(fs::exists(out + "/left/" + deploy::frame_file_name(k))) << k;
    EXPECT_FALSE(fs::exists(out + "/right/" + deploy::frame_file_name(k))) << k;
  }
  const auto meta = nlohmann::json::parse(test::read_file(out + "/rectification.yml.meta.json"));
  EXPECT_EQ(meta["summary"]["skipped"].size(), 2u);
  EXPECT_EQ(int(meta["summary"]["frames_written"]), 4);
  // --frames-max counts listed frames.
  r = undistort("--images --frames-max 3 " + q(d.file("dep")) + " " + q(d.file("out3")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(files_under(d.file("out3/left")), 2u);
}

TEST(Undistort, AllFramesUnreadableIsAnError) {
  test::TempDir d;
  make_deployment(d.file("dep"), 3);
  for (int k = 0; k < 3; ++k) test::write_file(d.file("dep/frames/left/" + deploy::frame_file_name(k)), "broken");
  auto r = undistort("--images --points /dev/null " + q(d.file("dep")) + " " + q(d.file("out")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(last_line(r.err), "undistort: error: /dev/null: empty file, expected header 'camera,u,v'");
  r = undistort("--images " + q(d.file("dep")) + " " + q(d.file("out")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(last_line(r.err), "undistort: error: " + d.file("dep/frames/frames.csv") +
                                  ": at least one frame whose images can be read, but all 3 were skipped: 000000 "
                                  "(unreadable image), 000001 (unreadable image), 000002 (unreadable image)");
  EXPECT_EQ(files_under(d.file("out")), 0u);
  EXPECT_FALSE(fs::exists(d.file("out/left")));
}

TEST(Undistort, FramesCsvAndFolderDisagree) {
  test::TempDir d;
  make_deployment(d.file("dep"), 4);
  fs::copy_file(d.file("dep/frames/right/000001.png"), d.file("dep/frames/right/000042.png"));
  auto r = undistort("--images " + q(d.file("dep")) + " " + q(d.file("out")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(last_line(r.err), "undistort: error: " + d.file("dep/frames/frames.csv") +
                                  ": frames.csv to list every image of " + d.file("dep/frames/right") +
                                  ", but 1 are not listed (e.g. 000042.png): frames.csv and the folder disagree");
  EXPECT_EQ(files_under(d.file("out")), 0u);

  make_deployment(d.file("dep2"), 4);
  std::vector<deploy::FrameStamp> fr;
  for (int k = 0; k < 10; ++k) fr.push_back({k, k / 30.0});
  deploy::write_frames_csv(d.file("dep2/frames/frames.csv"), fr);
  r = undistort("--images " + q(d.file("dep2")) + " " + q(d.file("out")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(last_line(r.err), "undistort: error: " + d.file("dep2/frames/frames.csv") +
                                  ": an image pair for most listed frames, but 6 of 10 have none: frames.csv and "
                                  "frames/ disagree");
  EXPECT_EQ(files_under(d.file("out")), 0u);
}

TEST(Undistort, SingularCalibrationIsRefused) {
  test::TempDir d;
  make_deployment(d.file("dep"), 2);
  const std::string calib_path = d.file("dep/calib/stereo.yml"), out = d.file("out");
  auto refused = [&](const deploy::StereoCalib& c, const std::string& args = "--images") {
    write_raw_calib(calib_path, c);
    auto r = undistort(args + " " + q(d.file("dep")) + " " + q(out));
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_EQ(files_under(out), 0u);
    return last_line(r.err);
  };
  const std::string e = "undistort: error: " + calib_path + ": ";
  deploy::StereoCalib c = small_rig();
  c.K1(0, 0) = 0;  // caught by the contract reader
  const std::string k1 = refused(c), k1_expected = e + "key 'K1': not a camera matrix: fx and fy must be positive, got fx=0, fy=134.36";
  EXPECT_EQ(k1.substr(0, k1_expected.size()), k1_expected);
  c = small_rig();
  c.R = cv::Matx33d(1, 0, 0, 0, 1, 0, 0, 0, 0);
  EXPECT_EQ(refused(c), e + "key 'R': expected a rotation matrix (orthonormal, det +1)");
  c = small_rig();
  c.T = cv::Vec3d(0, 0, 0);  // new in the reader: a zero baseline
  EXPECT_EQ(refused(c), e + "key 'T': the baseline between the IR cameras must not be zero, got T = 0");
  c = small_rig();
  // A lens model that folds over in the corners (wide-angle lenses do): a warning, not a
  // refusal, since the pixels inside the fold still undistort.
  c.D1 = (cv::Mat_<double>(1, 5) << -0.280, 0.080, 0.0004, -0.0003, -0.0100);
  write_raw_calib(calib_path, c);
  auto folded = undistort("--images " + q(d.file("dep")) + " " + q(d.file("folded")));
  EXPECT_EQ(folded.exit_code, 0) << folded.err;
  EXPECT_NE(folded.err.find("warning: " + calib_path + ": key 'D1': a lens model that can be inverted over the 320x180 "
                            "image, but pixel (0, 0) is reached by no ray"),
            std::string::npos)
      << folded.err;
}

TEST(Undistort, PipelineTargetRectifiedIsOptional) {
  if (!test::have_program("make")) GTEST_SKIP() << "no make";
  test::TempDir d;
  const std::string dep = d.file("dep"), out = d.file("derived");
  make_deployment(dep, 3);
  deploy::DeploymentMeta meta;
  meta.pipe_id = "UND-1";
  meta.stage = "lab";
  meta.date = "2026-11-03";
  meta.nominal_diameter_mm = 445;
  deploy::write_deployment_yml(dep + "/deployment.yml", meta);
  const std::string mk = "make -s -f " + q(test::source_dir() + "/pipelines/deployment.mk") + " DEPLOY=" + dep +
                         " BIN=" + test::bin_dir() + " OUT=" + out;
  auto plan = test::run_shell(mk + " -n");
  ASSERT_EQ(plan.exit_code, 0) << plan.err;
  EXPECT_EQ(plan.out.find("bin/undistort"), std::string::npos) << plan.out;  // not in `all`
  EXPECT_NE(plan.out.find("bin/triangulate"), std::string::npos) << plan.out;
  auto r = test::run_shell(mk + " rectified");
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  EXPECT_TRUE(fs::exists(out + "/rectified/rectification.yml"));
  EXPECT_TRUE(fs::exists(out + "/rectified/rectification.yml.meta.json"));
  EXPECT_TRUE(fs::exists(out + "/rectified/left/000002.png"));
  EXPECT_TRUE(fs::exists(out + "/rectified/right/000000.png"));
  EXPECT_FALSE(fs::exists(out + "/points.ply"));
  r = test::run_shell(mk + " rectified");  // done: nothing to redo
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out.find("pipeline: undistort"), std::string::npos) << r.out;
}

}}  // namespace PIPESCAN_TEST_UNIT
