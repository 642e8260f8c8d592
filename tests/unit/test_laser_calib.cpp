// Laser surface calibration (calib/laser_calib.hpp): plane and cone fits of 3-D points, the
// laser line on rendered chessboard views (sim/laser_board.hpp) to a plane, the plane from a
// calibration tube's ring, and what a surface error does to the diameter.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <random>

#include "pipescan/calib/laser_calib.hpp"
#include "pipescan/calib/laser_calibrate.hpp"
#include "pipescan/sim/checkerboard.hpp"
#include "pipescan/sim/laser_board.hpp"
#include "pipescan/sim/render.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {

cv::Matx33d rot(double ax_deg, double ay_deg) {
  const double a = ax_deg * M_PI / 180, b = ay_deg * M_PI / 180;
  const cv::Matx33d Rx(1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a));
  const cv::Matx33d Ry(std::cos(b), 0, std::sin(b), 0, 1, 0, -std::sin(b), 0, std::cos(b));
  return Ry * Rx;
}

// A mono profiler's camera: the default rig's left camera, 640x360 (a small image: a cheap test), 100 deg.
deploy::StereoCalib mono_camera() { return sim::default_rig(60, 100, 640, 360); }

}  // namespace

TEST(LaserCalib, PlaneFitRecoversAPlaneAndItsResidual) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.05);
  const cv::Vec3d n = cv::normalize(cv::Vec3d(0.05, -0.03, 1));
  std::vector<cv::Vec3d> pts;
  for (int i = 0; i < 400; ++i) {
    const double x = -100 + (i % 20) * 10, y = -100 + (i / 20) * 10;
    const double z = (250 - n[0] * x - n[1] * y) / n[2];
    pts.push_back(cv::Vec3d(x, y, z) + n * noise(rng));
  }
  const calib::PlaneFit f = calib::fit_plane(pts);
  ASSERT_EQ(f.points, 400u);
  EXPECT_NEAR(f.plane[3], -250, 0.05);
  EXPECT_NEAR(f.plane[0], n[0], 1e-3);
  EXPECT_NEAR(f.rms_mm, 0.05, 0.01);
  // Collinear points (one view's line) do not make a plane.
  EXPECT_EQ(calib::fit_plane({{0, 0, 1}, {1, 0, 1}, {2, 0, 1}, {3, 0, 1}}).points, 0u);
}

TEST(LaserCalib, ConeFitFromLinesOnSeveralBoardPlanes) {
  deploy::LaserCone truth{{2, -1, 300}, cv::normalize(cv::Vec3d(0.01, 0.02, 1)), 80};
  std::vector<cv::Vec3d> pts;
  // The cone's trace on boards at several distances and tilts: points on the cone's surface.
  for (int view = 0; view < 6; ++view) {
    for (int k = 0; k < 60; ++k) {
      const double th = 2 * M_PI * (k + view * 0.3) / 60, h = 20 + 12 * view;  // along the axis from the apex
      const cv::Vec3d a = truth.axis, u = cv::normalize(a.cross(cv::Vec3d(1, 0, 0))), w = a.cross(u);
      const double rho = h * std::tan(truth.half_angle_deg * M_PI / 180);
      pts.push_back(truth.apex_mm + h * a + rho * (std::cos(th) * u + std::sin(th) * w));
    }
  }
  deploy::LaserCone start{{0, 0, 295}, {0, 0, 1}, 78};
  const calib::ConeFit f = calib::fit_cone(pts, start);
  EXPECT_LT(f.rms_mm, 1e-3);
  EXPECT_NEAR(f.cone.half_angle_deg, 80, 0.01);
  EXPECT_NEAR(cv::norm(f.cone.apex_mm - truth.apex_mm), 0, 0.05);
  EXPECT_GT(f.cone.axis.dot(truth.axis), std::cos(0.01 * M_PI / 180));
}

// Rendered chessboards crossing the laser plane 250 mm ahead, the line on them: the plane
// back within a fraction of a millimetre, and its diameter effect in a 300 mm pipe.
TEST(LaserCalib, PlaneFromLaserLinesOnRenderedChessboards) {
  const deploy::StereoCalib calib = mono_camera();
  const sim::ChessboardSpec spec;
  const sim::ChessboardRenderer renderer(calib, spec, {}, /*with_rgb=*/false);
  const cv::Vec4d truth(0, 0, 1, -250);
  const calib::BoardSpec bs{spec.inner_cols, spec.inner_rows, spec.square_mm};
  std::vector<cv::Vec3d> pts;
  int views = 0;
  const double tilts[][2] = {{30, 0}, {-30, 10}, {10, 35}, {-15, -35}, {35, 25}, {-25, -20}};
  for (int v = 0; v < 6; ++v) {
    sim::BoardPose pose;
    pose.R = rot(tilts[v][0], tilts[v][1]);
    const cv::Vec3d centre(-20 + 8 * v, 15 - 6 * v, 262 + 3 * v);
    pose.t = centre - pose.R * cv::Vec3d(spec.inner_cols * spec.square_mm / 2 - 15, spec.inner_rows * spec.square_mm / 2 - 15, 0);
    const cv::Mat off = renderer.render(deploy::Camera::Left, pose, uint64_t(v + 1));
    // The laser-on view: the same pose, its own sensor noise.
    cv::Mat img = renderer.render(deploy::Camera::Left, pose, uint64_t(v + 101));
    sim::add_laser_line(img, calib, pose, spec, truth);
    const calib::BoardLaserView lv = calib::laser_on_board(img, off, calib.K1, calib.D1, bs);
    ASSERT_TRUE(lv.board_found) << "view " << v << ": " << lv.note;
    ASSERT_GT(lv.points_mm.size(), 50u) << "view " << v << ": " << lv.note;
    pts.insert(pts.end(), lv.points_mm.begin(), lv.points_mm.end());
    ++views;
  }
  const calib::PlaneFit f = calib::fit_plane(pts);
  ASSERT_GT(f.points, 300u);
  const double offset_mm = -f.plane[3] / f.plane[2] - 250;  // where the axis meets the plane
  const double tilt_deg = std::acos(std::min(1.0, f.plane[2])) * 180 / M_PI;
  const double dd = calib::diameter_change_mm(truth, f.plane, 300);
  std::printf("laser plane from %d chessboard views: %zu points, RMS %.3f mm (max %.3f), on-axis offset %+.3f mm, "
              "tilt %.3f deg; diameter effect in a 300 mm pipe %+.3f mm\n",
              views, f.points, f.rms_mm, f.max_mm, offset_mm, tilt_deg, dd);
  EXPECT_LT(f.rms_mm, 0.3);
  EXPECT_LT(std::abs(offset_mm), 0.3);
  EXPECT_LT(std::abs(dd), 0.4);
}

// The ring in a 300 mm calibration tube seen through the lens (0.1 px of noise), the plane
// started 3 mm and 2 deg off: its distance back to the truth, the diameter within 0.1 mm.
TEST(LaserCalib, PlaneFromACalibrationTube) {
  const deploy::StereoCalib calib = mono_camera();
  const cv::Vec3d n = cv::normalize(cv::Vec3d(0.02, -0.015, 1));
  const cv::Vec4d truth(n[0], n[1], n[2], -n[2] * 250);
  const cv::Vec2d axis(1.5, -2.0);
  std::vector<cv::Point3d> ring;
  for (int k = 0; k < 720; ++k) {
    const double th = 2 * M_PI * k / 720, x = axis[0] + 150 * std::cos(th), y = axis[1] + 150 * std::sin(th);
    ring.emplace_back(x, y, -(truth[3] + truth[0] * x + truth[1] * y) / truth[2]);
  }
  std::vector<cv::Point2d> px;
  cv::projectPoints(ring, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), calib.K1, calib.D1, px);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.1);
  for (auto& p : px) p += cv::Point2d(noise(rng), noise(rng));
  const cv::Vec3d n0 = cv::normalize(cv::Vec3d(std::tan(2 * M_PI / 180), 0, 1));
  const calib::TubeFit t = calib::fit_plane_in_tube(px, calib.K1, calib.D1, 300, {n0[0], n0[1], n0[2], -n0[2] * 253});
  const double dd = calib::diameter_change_mm(truth, t.plane.plane, 300);
  std::printf("laser plane from a 300 mm tube: radial RMS %.3f mm, on-axis offset %+.3f mm, axis (%.2f, %.2f) mm, "
              "%d iterations; diameter effect %+.3f mm\n",
              t.plane.rms_mm, -t.plane.plane[3] / t.plane.plane[2] - 250, t.axis_offset_mm[0], t.axis_offset_mm[1],
              t.iterations, dd);
  EXPECT_LT(t.plane.rms_mm, 0.2);
  EXPECT_NEAR(-t.plane.plane[3] / t.plane.plane[2], 250, 0.2);
  // The axis offset trades off against the plane's tilt (both shift the ring sideways); the
  // diameter does not care.
  EXPECT_NEAR(t.axis_offset_mm[0], axis[0], 1.5);
  EXPECT_NEAR(t.axis_offset_mm[1], axis[1], 1.5);
  EXPECT_LT(std::abs(dd), 0.1);
}

TEST(LaserCalib, DiameterChangeOfAPlaneOffset) {
  // 1 mm of plane offset at z = 250 in a 300 mm pipe: about 2 r / z = 1.2 mm of diameter.
  const double dd = calib::diameter_change_mm({0, 0, 1, -250}, {0, 0, 1, -251}, 300);
  EXPECT_NEAR(dd, 1.2, 0.01);
  EXPECT_NEAR(calib::diameter_change_mm({0, 0, 1, -250}, {0, 0, 1, -250}, 300), 0, 1e-9);
}

TEST(LaserCalib, SurfaceDiameterChangeAgreesWithThePlanesAndSeesACone) {
  using profile::LaserSurface;
  const cv::Vec4d p0(0, 0, 1, -250), p1 = cv::Vec4d(0.01, 0, 1, -251) / cv::norm(cv::Vec3d(0.01, 0, 1));
  EXPECT_NEAR(calib::diameter_change_mm(LaserSurface::plane(p0), LaserSurface::plane(p1), 300),
              calib::diameter_change_mm(p0, p1, 300), 1e-3);
  // A coaxial cone 1 mm further along its axis: on the ray of slope s = R / z to the true ring,
  // z grows by 1 / (1 - s cot 80) mm, the radius by s times that: 2.0 mm of diameter at R = 300.
  const deploy::LaserCone c{{0, 0, 300}, {0, 0, 1}, 80}, c1{{0, 0, 301}, {0, 0, 1}, 80};
  EXPECT_NEAR(calib::diameter_change_mm(LaserSurface::cone(c), LaserSurface::cone(c), 600), 0, 1e-6);
  const double dd = calib::diameter_change_mm(LaserSurface::cone(c), LaserSurface::cone(c1), 600);
  EXPECT_NEAR(dd, 2.0, 0.05);
}

TEST(LaserCalib, ConeStartAndChoiceBetweenPlaneAndCone) {
  // Points on a cone's traces on tilted planes (not rings about the axis: board traces).
  const deploy::LaserCone truth{{3, -2, 300}, cv::normalize(cv::Vec3d(0.02, -0.01, 1)), 80};
  const profile::LaserSurface cone = profile::LaserSurface::cone(truth);
  std::vector<cv::Vec3d> on_cone, on_plane;
  for (int view = 0; view < 6; ++view) {
    const cv::Matx33d R = rot(25 - 10 * view, 30 - 12 * view);
    for (int k = -60; k <= 60; ++k) {
      // Rays across the image: where they meet the cone; the plane z = 250 for the plane data.
      const cv::Vec3d ray = R * cv::Vec3d(k * 0.008, 0.1 * (view - 3) * 0.3, 1);
      if (auto h = cone.intersect(ray)) on_cone.push_back(h->X);
      on_plane.push_back(ray * (250 / ray[2]));
    }
  }
  ASSERT_GT(on_cone.size(), 500u);
  const auto start = calib::cone_start(on_cone, calib::fit_plane(on_cone));
  ASSERT_TRUE(start.has_value());
  EXPECT_NEAR(start->half_angle_deg, 80, 2);
  const calib::SurfaceChoice s = calib::choose_surface(on_cone, calib::LaserSurfaceChoice::Auto, std::nullopt);
  ASSERT_TRUE(s.cone) << s.reason;
  EXPECT_LT(s.cone_fit->rms_mm, 1e-3);
  EXPECT_NEAR(s.cone_fit->cone.half_angle_deg, 80, 0.01);
  EXPECT_LT(cv::norm(s.cone_fit->cone.apex_mm - truth.apex_mm), 0.05);
  // Plane points: no cone start, and a cone asked for falls back to the plane, saying why.
  EXPECT_FALSE(calib::cone_start(on_plane, calib::fit_plane(on_plane)).has_value());
  const calib::SurfaceChoice p = calib::choose_surface(on_plane, calib::LaserSurfaceChoice::Cone, std::nullopt);
  EXPECT_FALSE(p.cone);
  EXPECT_FALSE(p.reason.empty());
  EXPECT_NEAR(p.plane.plane[3], -250, 1e-6);
  EXPECT_FALSE(calib::choose_surface(on_cone, calib::LaserSurfaceChoice::Plane, std::nullopt).cone);
}

}}  // namespace PIPESCAN_TEST_UNIT
