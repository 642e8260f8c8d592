// calibrate --laser-of: pipesim's laser views of a mono rig (calib/laser/{on,off}/) back to the
// laser plane pipesim wrote, within a fraction of a millimetre (docs/calibration.md#laser-surface).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/calib/laser_calib.hpp"
#include "pipescan/io/image_write.hpp"
#include "pipescan/io/png.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {
std::string q(const std::string& s) { return "'" + s + "'"; }
}  // namespace

TEST(LaserCalibrateCli, MonoRigLaserViewsGiveTheRenderedPlane) {
  const std::string text = test::read_file(test::source_dir() + "/tests/data/scenes/mono-300-ir.yml");
  const std::string dep = test::cached_simulation("laser-views", text, "--seed 1 --frames-max 1 --checkerboard 6 --no-truth-maps");
  ASSERT_FALSE(dep.empty());
  ASSERT_TRUE(fs::exists(dep + "/calib/laser/on/000.png"));
  ASSERT_TRUE(fs::exists(dep + "/calib/laser/off/005.png"));
  test::TempDir tmp;
  const std::string out = tmp.file("laser.yml");
  auto r = test::run_tool("calibrate", "--square-mm 30 --laser-of " + q(dep + "/calib/stereo.yml") + " " +
                                           q(dep + "/calib/laser") + " " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const deploy::StereoCalib given = deploy::read_stereo_yml(dep + "/calib/stereo.yml"), got = deploy::read_stereo_yml(out);
  ASSERT_TRUE(got.laser_plane && given.laser_plane);
  EXPECT_TRUE(got.mono);
  const cv::Vec4d p = *got.laser_plane;
  const double offset_mm = -p[3] / p[2] - 250, dd = calib::diameter_change_mm(*given.laser_plane, p, 300);
  const nlohmann::json side = nlohmann::json::parse(test::read_file(out + ".meta.json"));
  const nlohmann::json& s = side["summary"];
  std::printf("laser plane from pipesim's views: %d views, %d points, RMS %.3f mm, on-axis offset %+.3f mm, "
              "diameter effect %+.3f mm (std %.3f mm)\n",
              s["views_used"].get<int>(), s["points"].get<int>(), s["rms_mm"].get<double>(), offset_mm, dd,
              s["diameter_std_mm"].get<double>());
  EXPECT_EQ(s["views_used"].get<int>(), 6);
  EXPECT_LT(s["rms_mm"].get<double>(), 0.3);
  EXPECT_LT(std::abs(offset_mm), 0.3);
  EXPECT_LT(std::abs(dd), 0.1);
  EXPECT_NEAR(s["diameter_change_from_given_mm"].get<double>(), dd, 1e-9);
  // A folder without on/: exit 1 naming what is expected, nothing written.
  auto bad = test::run_tool("calibrate", "--laser-of " + q(dep + "/calib/stereo.yml") + " " + q(dep + "/calib") + " " +
                                             q(tmp.file("bad.yml")));
  EXPECT_EQ(bad.exit_code, 1) << bad.err;
  EXPECT_NE(bad.err.find("a folder on/ of laser-on chessboard views"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(tmp.file("bad.yml")));
}

namespace {

nlohmann::json summary_of(const std::string& out) {
  return nlohmann::json::parse(test::read_file(out + ".meta.json"))["summary"];
}

// `n` of a laser-view folder's views (on/ and off/), or with `line_off` the laser-off view as
// the laser-on one too (no line).
void copy_views(const std::string& from, const std::string& to, int n, bool line_off) {
  fs::create_directories(to + "/on");
  fs::create_directories(to + "/off");
  for (int v = 0; v < n; ++v) {
    char name[16];
    std::snprintf(name, sizeof name, "%03d.png", v);
    fs::copy_file(from + (line_off ? "/off/" : "/on/") + name, to + "/on/" + name);
    fs::copy_file(from + "/off/" + name, to + "/off/" + name);
  }
}

std::string mono_300_views() {
  const std::string text = test::read_file(test::source_dir() + "/tests/data/scenes/mono-300-ir.yml");
  return test::cached_simulation("laser-views", text, "--seed 1 --frames-max 1 --checkerboard 6 --no-truth-maps");
}

}  // namespace

// pipesim's laser views of the cone rig (mono-600-cone: apex 300 mm ahead, half-angle 80 deg)
// back to its cone, started from a nominal 5 mm and 2 deg off; its diameter effect in the
// 300 and 600 mm pipes against the rendered cone.
TEST(LaserCalibrateCone, ConeRigViewsGiveTheRenderedCone) {
  const std::string text = test::read_file(test::source_dir() + "/tests/data/scenes/mono-600-cone.yml");
  const std::string dep =
      test::cached_simulation("laser-views-cone", text, "--seed 1 --frames-max 1 --checkerboard 6 --no-truth-maps");
  ASSERT_FALSE(dep.empty());
  ASSERT_TRUE(fs::exists(dep + "/calib/laser/on/005.png"));
  const deploy::StereoCalib truth = deploy::read_stereo_yml(dep + "/calib/stereo.yml");
  ASSERT_TRUE(truth.laser_cone);
  test::TempDir tmp;
  deploy::StereoCalib nominal = truth;
  nominal.laser_cone->apex_mm += cv::Vec3d(1, -1, 5);
  nominal.laser_cone->half_angle_deg -= 2;
  deploy::write_stereo_yml(tmp.file("nominal.yml"), nominal);
  const std::string out = tmp.file("cone.yml");
  auto r = test::run_tool("calibrate", "--square-mm 30 --laser-of " + q(tmp.file("nominal.yml")) + " " +
                                           q(dep + "/calib/laser") + " " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const deploy::StereoCalib got = deploy::read_stereo_yml(out);
  ASSERT_TRUE(got.laser_cone) << r.err;
  EXPECT_FALSE(got.laser_plane);
  const deploy::LaserCone& c = *got.laser_cone;
  const nlohmann::json s = summary_of(out);
  const profile::LaserSurface t = profile::LaserSurface::cone(*truth.laser_cone), g = profile::LaserSurface::cone(c);
  const double dd300 = calib::diameter_change_mm(t, g, 300), dd600 = calib::diameter_change_mm(t, g, 600);
  const double apex_err = cv::norm(c.apex_mm - truth.laser_cone->apex_mm);
  const double axis_err_deg = std::acos(std::min(1.0, c.axis.dot(truth.laser_cone->axis))) * 180 / M_PI;
  std::printf("laser cone from pipesim's views: %d views, %d points, RMS %.3f mm (plane's %.3f), apex off %.3f mm, "
              "axis off %.3f deg, half-angle %+.3f deg; diameter effect %+.3f mm (300), %+.3f mm (600), std %.3f mm\n",
              s["views_used"].get<int>(), s["points"].get<int>(), s["rms_mm"].get<double>(),
              s["plane_rms_mm"].get<double>(), apex_err, axis_err_deg, c.half_angle_deg - 80, dd300, dd600,
              s["diameter_std_mm"].get<double>());
  EXPECT_EQ(s["surface"], "cone");
  EXPECT_EQ(s["views_used"].get<int>(), 6);
  EXPECT_LT(s["rms_mm"].get<double>(), 0.3);
  EXPECT_GT(s["plane_rms_mm"].get<double>(), 3 * s["rms_mm"].get<double>());
  EXPECT_LT(apex_err, 2.0);
  EXPECT_LT(axis_err_deg, 0.5);
  EXPECT_NEAR(c.half_angle_deg, 80, 0.2);
  EXPECT_LT(std::abs(dd300), 0.1);
  EXPECT_LT(std::abs(dd600), 0.1);
  EXPECT_NE(r.err.find("laser cone from 6 of 6 views"), std::string::npos) << r.err;
  // Asked for a plane, the cone's views give a plane with a residual that shows it is not one.
  auto p = test::run_tool("calibrate", "--square-mm 30 --laser-surface plane --laser-of " + q(tmp.file("nominal.yml")) +
                                           " " + q(dep + "/calib/laser") + " " + q(tmp.file("plane.yml")));
  ASSERT_EQ(p.exit_code, 0) << p.err;
  EXPECT_EQ(summary_of(tmp.file("plane.yml"))["surface"], "plane");
  EXPECT_GT(summary_of(tmp.file("plane.yml"))["rms_mm"].get<double>(), 1.0);
}

// A cone asked for on a plane's views: the plane, with a warning saying why; auto the same.
TEST(LaserCalibrateCone, ConeOnPlaneViewsFallsBackToThePlane) {
  const std::string dep = mono_300_views();
  ASSERT_FALSE(dep.empty());
  test::TempDir tmp;
  auto r = test::run_tool("calibrate", "--square-mm 30 --laser-surface cone --laser-of " + q(dep + "/calib/stereo.yml") +
                                           " " + q(dep + "/calib/laser") + " " + q(tmp.file("out.yml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const deploy::StereoCalib got = deploy::read_stereo_yml(tmp.file("out.yml"));
  EXPECT_TRUE(got.laser_plane);
  EXPECT_FALSE(got.laser_cone);
  const nlohmann::json s = summary_of(tmp.file("out.yml"));
  EXPECT_EQ(s["surface"], "plane");
  ASSERT_TRUE(s.contains("plane_reason"));
  EXPECT_NE(r.err.find("a laser plane, not a cone:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("warning"), std::string::npos) << r.err;
  auto bad = test::run_tool("calibrate", "--laser-surface sphere --laser-of " + q(dep + "/calib/stereo.yml") + " " +
                                             q(dep + "/calib/laser") + " " + q(tmp.file("bad.yml")));
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_NE(bad.err.find("expected auto, plane or cone"), std::string::npos) << bad.err;
}

// Too few views, and views without the laser line: exit 1 naming them, nothing written.
TEST(LaserCalibrateBadInput, TooFewViewsAndNoLaserLine) {
  const std::string dep = mono_300_views();
  ASSERT_FALSE(dep.empty());
  test::TempDir tmp;
  copy_views(dep + "/calib/laser", tmp.file("two"), 2, false);
  auto r = test::run_tool("calibrate", "--square-mm 30 --laser-of " + q(dep + "/calib/stereo.yml") + " " +
                                           q(tmp.file("two")) + " " + q(tmp.file("a.yml")));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("at least 3 views with the board and the laser line, got 2 of 2"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp.file("a.yml")));
  copy_views(dep + "/calib/laser", tmp.file("dark"), 4, true);
  auto d = test::run_tool("calibrate", "--square-mm 30 --laser-of " + q(dep + "/calib/stereo.yml") + " " +
                                           q(tmp.file("dark")) + " " + q(tmp.file("b.yml")));
  EXPECT_EQ(d.exit_code, 1) << d.err;
  EXPECT_NE(d.err.find("got 0 of 4 (000.png: no laser line on the board"), std::string::npos) << d.err;
  EXPECT_FALSE(fs::exists(tmp.file("b.yml")));
}

// The calibration tube (mono-300-tube: the mono-300-ir rig in a smooth 300 mm tube, camera
// 2.5 mm off its axis): the plane from a nominal 5 mm and 1 deg off; a wrong tube diameter and
// images without the ring refused.
TEST(LaserCalibrateTube, TubeImagesGiveTheRenderedPlane) {
  const std::string text = test::read_file(test::source_dir() + "/tests/data/scenes/mono-300-tube.yml");
  const std::string dep = test::cached_simulation("laser-tube", text, "--seed 1 --frames-max 3 --no-truth-maps");
  ASSERT_FALSE(dep.empty());
  const deploy::StereoCalib truth = deploy::read_stereo_yml(dep + "/calib/stereo.yml");
  ASSERT_TRUE(truth.laser_plane);
  test::TempDir tmp;
  deploy::StereoCalib nominal = truth;
  const double tilt = 1.0 * M_PI / 180;
  nominal.laser_plane = cv::Vec4d(std::sin(tilt), 0, std::cos(tilt), -255 * std::cos(tilt));
  deploy::write_stereo_yml(tmp.file("nominal.yml"), nominal);
  const std::string out = tmp.file("tube.yml");
  auto r = test::run_tool("calibrate", "--tube-diameter-mm 300 --laser-of " + q(tmp.file("nominal.yml")) + " " +
                                           q(dep + "/frames/left") + " " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const deploy::StereoCalib got = deploy::read_stereo_yml(out);
  ASSERT_TRUE(got.laser_plane);
  const cv::Vec4d p = *got.laser_plane;
  const nlohmann::json s = summary_of(out);
  const double dd300 = calib::diameter_change_mm(*truth.laser_plane, p, 300);
  const double dd600 = calib::diameter_change_mm(*truth.laser_plane, p, 600);
  const double offset_mm = -p[3] / p[2] - 250, tilt_deg = std::acos(std::min(1.0, std::abs(p[2]))) * 180 / M_PI;
  std::printf("laser plane from pipesim's tube: %d images, %d samples, radial RMS %.3f mm, on-axis offset %+.3f mm, "
              "tilt %.3f deg, tube axis (%.2f, %.2f) mm; diameter effect %+.3f mm (300), %+.3f mm (600), std %.3f mm\n",
              s["images_used"].get<int>(), s["points"].get<int>(), s["rms_mm"].get<double>(), offset_mm, tilt_deg,
              s["axis_offset_mm"][0].get<double>(), s["axis_offset_mm"][1].get<double>(), dd300, dd600,
              s["diameter_std_mm"].get<double>());
  EXPECT_EQ(s["method"], "tube");
  EXPECT_EQ(s["images_used"].get<int>(), 3);
  EXPECT_LT(s["rms_mm"].get<double>(), 0.3);
  EXPECT_LT(std::abs(offset_mm), 0.5);
  EXPECT_LT(std::abs(dd300), 0.1);
  EXPECT_LT(std::abs(dd600), 0.2);
  EXPECT_NEAR(std::hypot(s["axis_offset_mm"][0].get<double>(), s["axis_offset_mm"][1].get<double>()), 2.5, 1.0);
  // A tube diameter the images disagree with: refused, naming the diameter they show.
  auto w = test::run_tool("calibrate", "--tube-diameter-mm 360 --laser-of " + q(tmp.file("nominal.yml")) + " " +
                                           q(dep + "/frames/left") + " " + q(tmp.file("w.yml")));
  EXPECT_EQ(w.exit_code, 1) << w.err;
  EXPECT_NE(w.err.find("check --tube-diameter-mm"), std::string::npos) << w.err;
  EXPECT_FALSE(fs::exists(tmp.file("w.yml")));
  // Images without the ring: this rig's frames blacked out.
  fs::create_directories(tmp.file("dark"));
  for (const auto& e : fs::directory_iterator(dep + "/frames/left")) {
    cv::Mat img = io::read_image(e.path().string());
    img.setTo(0);
    io::write_png(tmp.file("dark/" + e.path().filename().string()), img, 1);
  }
  auto d = test::run_tool("calibrate", "--tube-diameter-mm 300 --laser-of " + q(tmp.file("nominal.yml")) + " " +
                                           q(tmp.file("dark")) + " " + q(tmp.file("d.yml")));
  EXPECT_EQ(d.exit_code, 1) << d.err;
  EXPECT_NE(d.err.find("images with the laser ring, got 0 of 3"), std::string::npos) << d.err;
  // A cone calibration cannot take a tube.
  auto c = test::run_tool("calibrate", "--tube-diameter-mm 300 --laser-of " + q(dep + "/calib/stereo.yml") +
                                           " --laser-surface cone " + q(dep + "/frames/left") + " " + q(tmp.file("c.yml")));
  EXPECT_EQ(c.exit_code, 2) << c.err;
}

}}  // namespace PIPESCAN_TEST_UNIT
