// deploy/ring_frame: raycast's pipe frame undone. Synthetic rings on a tilted, rolled cylinder
// cut by the laser plane go through profile::cast_rays; every point's pipe-frame clock, radius
// and axial offset go back to the camera point it came from (both directions, with roll), and
// the projection into the colour camera drops points behind it.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "pipescan/core/math.hpp"
#include "pipescan/deploy/ring_frame.hpp"
#include "pipescan/profile/raycast.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using Eigen::Vector3d;

namespace {

// Ring points: the cylinder of radius 222.5 mm (axis through `lat` along the axis of yaw and
// pitch, sim convention) cut by the plane z = 300 mm, with a little noise.
profile::RingPoints tilted_ring(double yaw_deg, double pitch_deg, const Vector3d& lat) {
  const double y = yaw_deg * kDeg, p = pitch_deg * kDeg;
  const Vector3d a(-std::sin(y), std::sin(p) * std::cos(y), std::cos(p) * std::cos(y));
  const Vector3d f2 = (Vector3d::UnitY() - a.y() * a).normalized(), f1 = f2.cross(a);
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0, 0.05);
  profile::RingPoints r;
  for (int i = 0; i < 720; ++i) {
    const double clock = 360.0 * (i + 0.3) / 720;
    const Vector3d radial = std::sin(clock * kDeg) * f1 - std::cos(clock * kDeg) * f2;
    const Vector3d base = lat + (222.5 + g(rng)) * radial;
    r.X.push_back(base + (300 - base.z()) / a.z() * a);
    r.confidence.push_back(0.9f);
  }
  return r;
}

// The largest distance (mm) between each ring point and camera_point of its pipe-frame coordinates.
double worst_round_trip_mm(const profile::RingPoints& r, const profile::RingProfile& prof, const deploy::RingFrame& g) {
  double worst = 0;
  for (size_t i = 0; i < r.X.size(); ++i) {
    const auto& q = prof.pipe_xyz[i];
    const double clock = std::atan2(double(q[0]), -double(q[1])) / kDeg, radius = std::hypot(double(q[0]), double(q[1]));
    const cv::Point3d c = deploy::camera_point(g, clock, radius, q[2]);
    worst = std::max(worst, (Vector3d(c.x, c.y, c.z) - r.X[i]).norm());
  }
  return worst;
}

}  // namespace

TEST(RingFrame, UndoesRaycastsPipeFrameTiltedRolledBothDirections) {
  profile::RaycastOptions opt;
  for (auto [yaw, pitch] : std::vector<std::pair<double, double>>{{0, 0}, {6, 0}, {0, -8}, {5, 7}}) {
    const profile::RingPoints r = tilted_ring(yaw, pitch, Vector3d(4, -3, 0));
    const profile::RingAxis ax = profile::fit_ring_axis(r, opt);
    ASSERT_TRUE(ax.ok);
    for (int direction : {1, -1})
      for (double roll : {0.0, 12.5}) {
        const profile::RingProfile prof = profile::cast_rays(r, ax, ax.axis, direction, opt, roll);
        ASSERT_TRUE(prof.ok);
        deploy::RingFrame g{0, prof.centre_x_mm, prof.centre_y_mm, prof.ahead_mm, prof.pitch_deg, prof.yaw_deg, roll, direction};
        EXPECT_LT(worst_round_trip_mm(r, prof, g), 1e-3) << yaw << " " << pitch << " " << direction << " " << roll;
        // Without the tilt (the axis taken along the optical axis) the wall lands far off.
        if (std::abs(yaw) + std::abs(pitch) > 0) {
          deploy::RingFrame flat = g;
          flat.pitch_deg = flat.yaw_deg = 0;
          EXPECT_GT(worst_round_trip_mm(r, prof, flat), 15) << yaw << " " << pitch;
        }
      }
  }
}

TEST(RingFrame, AxialOffsetFollowsTheDirection) {
  deploy::RingFrame g;
  g.chainage_m = 2.0;
  EXPECT_NEAR(deploy::axial_mm_of(g, 2.05), 50, 1e-9);
  g.direction = -1;
  EXPECT_NEAR(deploy::axial_mm_of(g, 2.05), -50, 1e-9);
  // On the untilted ring the crown (clock 0) is up (-y), 3 o'clock right (+x); mirrored left.
  g.direction = 1;
  g.ahead_mm = 300;
  const cv::Point3d up = deploy::camera_point(g, 0, 200, 0), right = deploy::camera_point(g, 90, 200, 10);
  EXPECT_NEAR(up.y, -200, 1e-9);
  EXPECT_NEAR(right.x, 200, 1e-9);
  EXPECT_NEAR(right.z, 310, 1e-9);
  g.direction = -1;
  EXPECT_NEAR(deploy::camera_point(g, 90, 200, 0).x, -200, 1e-9);
}

TEST(RingFrame, ProjectsIntoTheColourCameraAndDropsPointsBehindIt) {
  deploy::StereoCalib cal;
  cal.K1 = cal.K3 = cv::Matx33d(200, 0, 320, 0, 200, 240, 0, 0, 1);
  cal.D1 = cal.D3 = cv::Mat::zeros(1, 5, CV_64F);
  cal.R3 = cv::Matx33d::eye();
  cal.T3 = {-50, 0, 0};  // the colour camera 50 mm right of the left one
  const std::vector<cv::Point3d> pts = {{100, 0, 200}, {0, 0, -100}};
  const auto left = deploy::project_to_camera(cal, deploy::Camera::Left, pts);
  const auto rgb = deploy::project_to_camera(cal, deploy::Camera::Rgb, pts);
  EXPECT_NEAR(left[0].x, 320 + 200 * 100.0 / 200, 1e-9);
  EXPECT_NEAR(rgb[0].x, 320 + 200 * 50.0 / 200, 1e-9);
  EXPECT_NEAR(rgb[0].y, 240, 1e-9);
  EXPECT_TRUE(std::isnan(left[1].x));
  EXPECT_TRUE(std::isnan(rgb[1].y));
}

}}  // namespace PIPESCAN_TEST_UNIT
