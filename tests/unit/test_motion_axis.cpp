// profile/motion_axis: the travel direction from matched points of two views, and the window.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "pipescan/profile/motion_axis.hpp"

using namespace pipescan;

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;

// Wall points of a 222.5 mm pipe seen from a camera near its axis, tilted by (yaw, pitch),
// moving `travel_mm` along the axis: normalised image points in both views, with `noise`
// (normalised units) added. Points past ~50 deg off the optical axis are left out, as the
// tracker's selection does.
void pipe_views(double yaw_deg, double pitch_deg, double travel_mm, double noise, std::vector<cv::Point2d>& a,
                std::vector<cv::Point2d>& b, Eigen::Vector3d& axis_cam) {
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw_deg * kDeg, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(pitch_deg * kDeg, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();  // pipe_from_camera's rotation
  axis_cam = R.transpose() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d cam(1.2, -0.8, 0);  // camera centre in the pipe frame, mm
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> clock(0, 2 * 3.14159265358979323846), along(150, 1500);
  std::normal_distribution<double> n(0, noise);
  a.clear();
  b.clear();
  while (a.size() < 400) {
    const double th = clock(rng), z = along(rng);
    const Eigen::Vector3d X(222.5 * std::sin(th), -222.5 * std::cos(th), z);
    const Eigen::Vector3d pa = R.transpose() * (X - cam);
    const Eigen::Vector3d pb = R.transpose() * (X - cam - travel_mm * Eigen::Vector3d::UnitZ());
    if (pa.z() <= 0 || pb.z() <= 0) continue;
    const cv::Point2d qa(pa.x() / pa.z(), pa.y() / pa.z()), qb(pb.x() / pb.z(), pb.y() / pb.z());
    if (std::hypot(qa.x, qa.y) > 1.2 || std::hypot(qb.x, qb.y) > 1.2) continue;
    a.emplace_back(qa.x + n(rng), qa.y + n(rng));
    b.emplace_back(qb.x + n(rng), qb.y + n(rng));
  }
}

double angle_deg(const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
  return std::acos(std::clamp(u.normalized().dot(v.normalized()), -1.0, 1.0)) / kDeg;
}
}  // namespace

TEST(MotionAxisUnit, TravelDirectionOfATiltedCameraFromTwoViews) {
  profile::MotionAxisOptions opt;
  // Exact points: exact; 0.15 px of noise (at f 300) on 400 tracks: a pair is within ~0.2 deg
  // (the pipe's flow is radial and small near the focus of expansion).
  for (const double noise : {0.0, 0.0005})
    for (const auto& yp : {std::pair<double, double>{6, -4}, {0, 0}, {-8, 3}}) {
      std::vector<cv::Point2d> a, b;
      Eigen::Vector3d axis;
      pipe_views(yp.first, yp.second, 30, noise, a, b, axis);
      const profile::MotionPair p = profile::relative_motion(a, b, +1, opt);
      ASSERT_TRUE(p.ok) << p.why;
      std::printf("noise %.4f yaw %g pitch %g: %.4f deg\n", noise, yp.first, yp.second, angle_deg(p.dir_camera, axis));
      EXPECT_LT(angle_deg(p.dir_camera, axis), noise > 0 ? 0.3 : 0.001) << yp.first << "/" << yp.second;
      EXPECT_GT(p.dir_camera.z(), 0);
      EXPECT_GE(p.inliers, 350);
    }
}

TEST(MotionAxisUnit, BackwardTravelPointsBackAndTooFewTracksSayWhy) {
  profile::MotionAxisOptions opt;
  std::vector<cv::Point2d> a, b;
  Eigen::Vector3d axis;
  pipe_views(6, -4, 30, 0.0005, a, b, axis);
  const profile::MotionPair back = profile::relative_motion(b, a, -1, opt);  // the views swapped
  ASSERT_TRUE(back.ok) << back.why;
  EXPECT_LT(angle_deg(-back.dir_camera, axis), 0.1);
  a.resize(20);
  b.resize(20);
  const profile::MotionPair few = profile::relative_motion(a, b, +1, opt);
  EXPECT_FALSE(few.ok);
  EXPECT_EQ(few.why, "20 tracks (fewer than 60)");
}

TEST(MotionAxisUnit, WindowIsTheMeanOfOverlappingPairsWithItsSpread) {
  std::vector<profile::MotionPair> pairs;
  for (int k = 0; k < 10; ++k) {
    profile::MotionPair p;
    p.ok = k != 3;  // a failed pair does not count
    p.frame_a = k;
    p.frame_b = k + 5;
    const double dx = (k % 2 ? 1 : -1) * 0.001;
    p.dir_left = Eigen::Vector3d(dx, 0, 1).normalized();
    pairs.push_back(p);
  }
  const profile::WindowAxis w = profile::window_axis(pairs, 100, 2);
  EXPECT_FALSE(w.ok);  // nothing overlaps frames 98..102
  const profile::WindowAxis all = profile::window_axis(pairs, 7, 50);
  ASSERT_TRUE(all.ok);
  EXPECT_EQ(all.pairs, 9);
  EXPECT_NEAR(all.std_deg, 0.001 / kDeg, 0.01);  // each 0.057 deg off the mean
  EXPECT_NEAR(all.sem_deg, all.std_deg / 3, 1e-12);
}

// A robot reversing within the window: its pairs point back along the pipe, and the window's
// axis is the same line turned to the camera's +z, not a mean that cancels.
TEST(MotionAxisUnit, ReversingPairsGiveTheSameAxis) {
  const Eigen::Vector3d axis = Eigen::Vector3d(0.1, -0.07, 1).normalized();
  std::vector<profile::MotionPair> pairs;
  for (int k = 0; k < 6; ++k) {
    profile::MotionPair p;
    p.ok = true;
    p.frame_a = 10 * k;
    p.frame_b = 10 * k + 5;
    p.dir_left = k % 2 ? Eigen::Vector3d(-axis) : axis;
    pairs.push_back(p);
  }
  const profile::WindowAxis w = profile::window_axis(pairs, 25, 30);
  ASSERT_TRUE(w.ok);
  EXPECT_EQ(w.pairs, 6);
  EXPECT_NEAR(w.axis.dot(axis), 1.0, 1e-12);
  EXPECT_NEAR(w.std_deg, 0.0, 1e-5);
}
