// Mono laser profiling: the mono calibration contract (mono: 1, laser_cone), the ray-surface
// intersection with its grazing bound, the red laser channel, and one synthetic frame.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <string>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/profile/mono.hpp"
#include "pipescan/sim/render.hpp"
#include "pipescan/sim/scene.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using deploy::LaserCone;
using deploy::StereoCalib;
using profile::LaserSurface;
using test::data_error;
using test::TempDir;

namespace {

StereoCalib mono_calib() {
  StereoCalib c = sim::default_rig(60, 100, 640, 360);
  c.mono = true;
  c.K2 = c.K1;
  c.R = cv::Matx33d::eye();
  c.T = cv::Vec3d(0, 0, 0);
  c.laser_plane = cv::Vec4d(0, 0, 1, -250);
  return c;
}

}  // namespace

TEST(MonoCalib, RoundTripWritesNoRightCamera) {
  TempDir t;
  const std::string p = t.file("stereo.yml");
  deploy::write_stereo_yml(p, mono_calib());
  const std::string text = test::read_file(p);
  EXPECT_NE(text.find("mono: 1"), std::string::npos) << text;
  for (const char* k : {"\nK2:", "\nD2:", "\nR:", "\nT:"}) EXPECT_EQ(text.find(k), std::string::npos) << k;
  const StereoCalib r = deploy::read_stereo_yml(p);
  EXPECT_TRUE(r.mono);
  EXPECT_EQ(r.K1, mono_calib().K1);
  ASSERT_TRUE(r.laser_plane);
  EXPECT_FALSE(r.laser_cone);
  EXPECT_EQ(r.K3, mono_calib().K3);  // a separate colour camera is kept
}

TEST(MonoCalib, ConeRoundTripAndOwnColourWithoutK3) {
  TempDir t;
  const std::string p = t.file("stereo.yml");
  StereoCalib c = mono_calib();
  c.laser_plane.reset();
  c.laser_cone = LaserCone{cv::Vec3d(0, 1, 200), cv::Vec3d(0, 0, 2), 75};
  deploy::write_stereo_yml(p, c);
  StereoCalib r = deploy::read_stereo_yml(p);
  ASSERT_TRUE(r.laser_cone);
  EXPECT_EQ(r.laser_cone->apex_mm, cv::Vec3d(0, 1, 200));
  EXPECT_EQ(r.laser_cone->axis, cv::Vec3d(0, 0, 1));  // unit after reading
  EXPECT_EQ(r.laser_cone->half_angle_deg, 75);
  // Hand-written: mono without any colour camera key: the mono camera's own colour.
  std::string text = test::read_file(p);
  for (const char* k : {"rgb_width", "rgb_height"}) {
    const size_t a = text.find(k);
    text.erase(a, text.find('\n', a) + 1 - a);
  }
  for (const char* k : {"K3: !!", "D3: !!", "R3: !!", "T3: !!"}) {
    const size_t a = text.find(k);
    const size_t b = text.find("]", a);
    text.erase(a, text.find('\n', b) + 1 - a);
  }
  test::write_file(p, text);
  r = deploy::read_stereo_yml(p);
  EXPECT_EQ(r.K3, r.K1);
  EXPECT_EQ(r.rgb_width, r.image_width);
  EXPECT_EQ(r.T3, cv::Vec3d(0, 0, 0));
}

TEST(MonoCalib, RefusesARightCameraBothSurfacesAndABadCone) {
  TempDir t;
  const std::string p = t.file("stereo.yml");
  StereoCalib c = mono_calib();
  c.mono = false;
  c.T = cv::Vec3d(-60, 0, 0);
  deploy::write_stereo_yml(p, c);
  std::string text = test::read_file(p);
  const size_t body = text.find("---\n") + 4;
  test::write_file(p, text.substr(0, body) + "mono: 1\n" + text.substr(body));
  EXPECT_EQ(data_error([&] { deploy::read_stereo_yml(p); }), p + ": key 'K2': mono: 1 has no right camera: remove K2");
  c = mono_calib();
  c.laser_cone = LaserCone{cv::Vec3d(0, 0, 200), cv::Vec3d(0, 0, 1), 75};
  EXPECT_NE(data_error([&] { deploy::write_stereo_yml(p, c); }).find("one laser surface"), std::string::npos);
  c.laser_plane.reset();
  c.laser_cone->half_angle_deg = 90;
  EXPECT_NE(data_error([&] { deploy::write_stereo_yml(p, c); }).find("strictly between 0 and 90"), std::string::npos);
}

TEST(MonoSurface, PlaneHitAndGrazingAngle) {
  const LaserSurface s = LaserSurface::plane(cv::Vec4d(0, 0, 2, -500));  // z = 250
  auto h = s.intersect(cv::Vec3d(0.5, 0, 1));
  ASSERT_TRUE(h);
  EXPECT_NEAR(h->X[2], 250, 1e-9);
  EXPECT_NEAR(h->X[0], 125, 1e-9);
  EXPECT_NEAR(h->grazing_deg, std::atan2(1, 0.5) * 180 / M_PI, 1e-9);
  EXPECT_FALSE(s.intersect(cv::Vec3d(0, 0, -1)));  // behind the camera
  EXPECT_FALSE(s.intersect(cv::Vec3d(1, 0, 0)));   // parallel
}

TEST(MonoSurface, ConeHitOnItsForwardNappe) {
  // Apex 200 mm ahead, axis +z, half-angle 80 deg: the ring of radius r sits at z = 200 + r / tan 80.
  const LaserSurface s = LaserSurface::cone(LaserCone{cv::Vec3d(0, 0, 200), cv::Vec3d(0, 0, 1), 80});
  for (double clock : {0.0, 1.0, 2.5}) {
    // A ray toward the point at radius 222.5 on the cone.
    const double r = 222.5, z = 200 + r / std::tan(80 * M_PI / 180);
    const cv::Vec3d target(r * std::cos(clock), r * std::sin(clock), z);
    auto h = s.intersect(target * 0.01);
    ASSERT_TRUE(h);
    EXPECT_NEAR(cv::norm(h->X - target), 0, 1e-6);
    EXPECT_GT(h->grazing_deg, 30);
  }
  // Along the axis the ray meets the cone nowhere ahead (only the apex, which has no normal).
  EXPECT_FALSE(s.intersect(cv::Vec3d(0, 0, 1)));
}

TEST(MonoSurface, PlaneBehindTheCameraMissesThePipe) {
  StereoCalib c = mono_calib();
  c.laser_plane = cv::Vec4d(0, 0, 1, 150);  // z = -150
  EXPECT_EQ(data_error([&] { LaserSurface::from_calib(c, "calib/stereo.yml"); }).rfind(
                "calib/stereo.yml: key 'laser_plane': the laser surface misses the pipe ahead of the camera", 0),
            0u);
  c.laser_plane.reset();
  EXPECT_NE(data_error([&] { LaserSurface::from_calib(c, "x.yml"); }).find("neither"), std::string::npos);
}

TEST(MonoRed, ChannelRemovesTheWallsGreyAndColour) {
  cv::Mat img(4, 4, CV_8UC3, cv::Scalar(60, 70, 90));  // BGR: a reddish-brown wall
  img.at<cv::Vec3b>(1, 2) = cv::Vec3b(62, 80, 250);      // the laser
  const cv::Mat ch = profile::red_laser_channel(img);
  ASSERT_EQ(ch.type(), CV_8UC1);
  EXPECT_EQ(ch.at<uint8_t>(0, 0), 20);
  EXPECT_EQ(ch.at<uint8_t>(1, 2), 170);
  cv::Mat grey(2, 2, CV_8UC1, cv::Scalar(9));
  EXPECT_EQ(profile::red_laser_channel(grey).at<uint8_t>(0, 0), 9);
}

// A synthetic ring: a circle of the plane z = 250 at radius 120 mm, drawn through a pinhole
// (no distortion): every triangulated point lies at that radius; with a tiny grazing bound
// all are kept, with one above the rays' angle all are refused.
TEST(MonoTriangulate, SyntheticRingOnThePlane) {
  StereoCalib c = mono_calib();
  c.D1 = cv::Mat::zeros(1, 5, CV_64F);
  c.D3 = c.D1.clone();
  const cv::Matx33d K = c.K1;
  cv::Mat img(c.image_height, c.image_width, CV_8UC1, cv::Scalar(5));
  for (int k = 0; k < 4000; ++k) {
    const double a = 2 * M_PI * k / 4000;
    const cv::Vec3d X(120 * std::cos(a), 120 * std::sin(a), 250);
    const double u = K(0, 0) * X[0] / X[2] + K(0, 2), v = K(1, 1) * X[1] / X[2] + K(1, 2);
    for (int dv = -4; dv <= 4; ++dv)
      for (int du = -4; du <= 4; ++du) {
        const int x = int(std::lround(u)) + du, y = int(std::lround(v)) + dv;
        if (x < 0 || y < 0 || x >= img.cols || y >= img.rows) continue;
        const double d2 = (x - u) * (x - u) + (y - v) * (y - v);
        img.at<uint8_t>(y, x) = uint8_t(std::max<double>(img.at<uint8_t>(y, x), 5 + 200 * std::exp(-d2 / 2.0)));
      }
  }
  profile::TriangulateOptions opt;
  opt.angles = 360;
  profile::MonoTriangulator mono(c, opt);
  const profile::FrameResult r = mono.process(0, img, cv::Mat());
  ASSERT_FALSE(r.skipped) << r.skip_reason;
  ASSERT_GT(r.points.size(), 300u);
  double worst = 0;
  for (const auto& p : r.points) {
    worst = std::max(worst, std::abs(std::hypot(p.X[0], p.X[1]) - 120));
    EXPECT_EQ(p.method, profile::Method::Plane);
  }
  EXPECT_LT(worst, 0.2);
  opt.min_grazing_deg = 70;  // the rays meet z = 250 at atan(250 / 120) = 64 deg
  const profile::FrameResult g = profile::MonoTriangulator(c, opt).process(0, img, cv::Mat());
  EXPECT_TRUE(g.points.empty());
  EXPECT_EQ(g.grazing, g.samples);
}

// pipesim's mono options: a red laser needs the mono rig, a cone a half-angle in [30, 89].
TEST(MonoScene, OptionsAreReadAndChecked) {
  const std::string text = test::read_file(test::source_dir() + "/tests/data/scenes/mono-600-cone.yml");
  const sim::Scene s = sim::parse_scene(text, "mono.yml");
  EXPECT_TRUE(s.cameras.mono);
  EXPECT_EQ(s.cameras.laser.cone_half_angle_deg, 80);
  EXPECT_FALSE(s.cameras.laser.red);
  auto with = [](std::string t, const std::string& from, const std::string& to) {
    const size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return at == std::string::npos ? t : t.replace(at, from.size(), to);
  };
  const std::string red_stereo = with(with(text, "mono: 1, ", ""), "cone_half_angle_deg: 80", "colour: red");
  EXPECT_NE(data_error([&] { sim::parse_scene(red_stereo, "x.yml"); }).find("a red laser needs a mono rig"),
            std::string::npos);
  const std::string wide = with(text, "cone_half_angle_deg: 80", "cone_half_angle_deg: 95");
  EXPECT_NE(data_error([&] { sim::parse_scene(wide, "x.yml"); }).find("cone_half_angle_deg"), std::string::npos);
  const std::string baseline = with(text, "fps: 15,", "fps: 15, baseline_mm: 60,");
  EXPECT_NE(data_error([&] { sim::parse_scene(baseline, "x.yml"); }).find("a mono rig has no baseline"),
            std::string::npos);
}

}}  // namespace PIPESCAN_TEST_UNIT
