// profile/motion_axis: the travel direction from matched points of two views, and the window.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "pipescan/profile/motion_axis.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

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

// A camera drifting sideways across a straight pipe while it turns: its travel is not the
// axis (off by the drift), but its travel plus the ring centre's drift across the image, with
// the turn held between the frames, is, to the line fit's curvature.
TEST(MotionAxisUnit, RingCentreDriftTakesTheLateralDriftAndTheTurnOut) {
  const double step_mm = 6, drift_per_mm = 0.005, yaw0_deg = 6, yaw_rate_deg_per_mm = 0.00157;
  auto world_from_camera = [&](double s) -> Eigen::Matrix3d {
    return (Eigen::AngleAxisd((yaw0_deg + yaw_rate_deg_per_mm * s) * kDeg, Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(-4 * kDeg, Eigen::Vector3d::UnitX()))
        .toRotationMatrix();
  };
  auto centre_of = [&](double s) { return Eigen::Vector3d(1.2 + drift_per_mm * s, -0.8 - 0.4 * drift_per_mm * s, s); };
  profile::MotionAxes m;
  m.rgb_from_left_R = Eigen::AngleAxisd(0.3 * kDeg, Eigen::Vector3d(1, 2, 0).normalized()).toRotationMatrix();
  m.rgb_from_left_T = Eigen::Vector3d(40, 10, 0);
  const Eigen::Matrix3d& R3 = m.rgb_from_left_R;
  const Eigen::Vector3d& T3 = m.rgb_from_left_T;
  // The axis (world z through the origin) where it crosses the left camera's z = 300 mm.
  std::vector<profile::AxisPoint> centres;
  auto axis_left = [&](double s) {
    return Eigen::Vector3d(R3.transpose() * world_from_camera(s).transpose() * Eigen::Vector3d::UnitZ());
  };
  for (int f = 0; f < 30; ++f) {
    const double s = step_mm * f;
    // X_left(z_w) = R3^T (Rwc^T ((0, 0, z_w) - C) - T3), linear in z_w.
    auto left_of = [&](double zw) {
      return Eigen::Vector3d(R3.transpose() * (world_from_camera(s).transpose() * (Eigen::Vector3d(0, 0, zw) - centre_of(s)) - T3));
    };
    const Eigen::Vector3d p0 = left_of(0), dz = left_of(1) - p0;
    centres.push_back({s, p0 + (300 - p0.z()) / dz.z() * dz});
    m.distance_mm[f] = s;
  }
  for (int f = 0; f + 5 < 30; ++f) {
    profile::MotionPair p;
    p.ok = true;
    p.frame_a = f;
    p.frame_b = f + 5;
    const double sa = step_mm * f, sb = step_mm * (f + 5);
    p.dir_camera = (world_from_camera(sa).transpose() * (centre_of(sb) - centre_of(sa))).normalized();
    p.dir_left = (R3.transpose() * p.dir_camera).normalized();
    p.turn_camera = world_from_camera(sb).transpose() * world_from_camera(sa);
    p.travel_mm = sb - sa;
    m.pairs.push_back(p);
  }
  const long frame = 12, half = 15;
  double mean_a = 0;
  int n = 0;
  for (const profile::MotionPair& p : m.pairs)
    if (p.frame_a <= frame + half && p.frame_b >= frame - half) mean_a += double(p.frame_a), ++n;
  const Eigen::Vector3d truth = axis_left(step_mm * mean_a / n);
  const profile::AxisDrift drift = profile::axis_drift(centres, m);
  ASSERT_TRUE(drift.ok);
  EXPECT_EQ(drift.points, 30);
  const profile::WindowAxis plain = profile::window_axis(m.pairs, frame, half);
  const profile::WindowAxis with = profile::window_axis(m, frame, half, drift);
  ASSERT_TRUE(plain.ok && with.ok);
  auto deg = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) / kDeg;
  };
  std::printf("travel alone %.4f deg off the axis, with the centres' drift %.5f deg\n", deg(plain.axis, truth),
              deg(with.axis, truth));
  EXPECT_GT(deg(plain.axis, truth), 0.25);  // the drift, 0.29 deg
  EXPECT_LT(deg(with.axis, truth), 0.005);
  // A ring centre 5 mm off (a disturbed ring) is left out of the line.
  std::vector<profile::AxisPoint> bad = centres;
  bad[17].centre_left.x() += 5;
  const profile::AxisDrift robust = profile::axis_drift(bad, m);
  ASSERT_TRUE(robust.ok);
  EXPECT_EQ(robust.points, 29);
  EXPECT_LT(deg(profile::window_axis(m, frame, half, robust).axis, truth), 0.005);
  // Too few centres, or too short a stretch: no drift, and the plain window.
  EXPECT_FALSE(profile::axis_drift({centres[0], centres[1]}, m).ok);
  EXPECT_FALSE(profile::axis_drift({centres[0], centres[0], centres[1]}, m).ok);
  EXPECT_NEAR(profile::window_axis(m, frame, half, profile::AxisDrift()).axis.dot(plain.axis), 1.0, 1e-15);
}

}}  // namespace PIPESCAN_TEST_UNIT
