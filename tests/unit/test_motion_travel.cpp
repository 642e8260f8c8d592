// The travel's scale from the measured wall (profile/motion_travel.hpp) on exact synthetic
// bearings: a camera off the axis of a tilted 445 mm pipe, moving along it.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "pipescan/profile/motion_travel.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

TEST(MotionTravel, WallScalesThePairsTravelAndTheChainBridgesAGap) {
  const double R = 222.5, travel = 33.3;
  const Eigen::Vector3d u = Eigen::Vector3d(-0.1, 0.07, 1).normalized();         // pipe axis, camera frame
  const Eigen::Vector3d c = Eigen::Vector3d(12, -9, 0) - Eigen::Vector3d(12, -9, 0).dot(u) * u;  // axis point
  // The colour camera 15 mm below the reference camera, not turned: X_rgb = X_left + T3.
  const Eigen::Matrix3d R3 = Eigen::Matrix3d::Identity();
  const Eigen::Vector3d T3(0, -15, 0);
  const Eigen::Vector3d e1 = u.unitOrthogonal(), e2 = u.cross(e1);
  profile::MotionAxes m;
  std::map<long, profile::WallAtFrame> walls;
  for (long f = 0; f <= 15; f += 5) walls[f] = profile::WallAtFrame{u, c, R};
  for (long f : {0L, 10L}) {  // pairs 0-5 and 10-15: 5-10 is missing
    profile::MotionPair p;
    p.ok = true;
    p.frame_a = f;
    p.frame_b = f + 5;
    p.t_a_s = f / 30.0;
    p.t_b_s = (f + 5) / 30.0;
    m.pairs.push_back(p);
    profile::MotionTracks t;
    for (int k = 0; k < 200; ++k) {
      const double ang = 0.0314 * k, along = 150 + 7.0 * (k % 60);
      const Eigen::Vector3d W = c + R * (std::cos(ang) * e1 + std::sin(ang) * e2) + along * u;  // left frame at a
      const Eigen::Vector3d a = W + T3, b = W - travel * u + T3;                               // colour camera at a, b
      if (a.z() <= 0 || b.z() <= 0) continue;
      t.a.emplace_back(a.x() / a.z(), a.y() / a.z());
      t.b.emplace_back(b.x() / b.z(), b.y() / b.z());
    }
    m.tracks.push_back(t);
  }
  const std::vector<profile::TravelStep> steps = profile::pair_travels(m, walls, R3, T3);
  ASSERT_EQ(steps.size(), 2u);
  for (const auto& s : steps) {
    ASSERT_TRUE(s.ok);
    EXPECT_NEAR(s.travel_mm, travel, 1e-6);
    EXPECT_GE(s.tracks, 100);
  }
  const profile::VoChain chain = profile::chain_travels(steps, [](const profile::TravelStep&) { return 30.0; });
  ASSERT_EQ(chain.rows.size(), 4u);
  EXPECT_EQ(chain.links, 2);
  EXPECT_EQ(chain.bridged, 1);
  EXPECT_NEAR(chain.rows.back().travel_mm, 2 * travel + 30.0, 1e-6);
  EXPECT_EQ(chain.rows.back().frame, 15);
}

// A bridged link (a texture-poor stretch: nothing tracked) shows in the sigma, not only in the
// count: bridge_std of the fallback's travel, and the scale error grows with the travel.
TEST(MotionTravel, BridgesAndTravelWidenTheChainsSigma) {
  std::vector<profile::TravelStep> steps(3);
  for (long k = 0; k < 3; ++k) {
    steps[size_t(k)].frame_a = 5 * k;
    steps[size_t(k)].frame_b = 5 * k + 5;
    steps[size_t(k)].t_a_s = k;
    steps[size_t(k)].t_b_s = k + 1;
    steps[size_t(k)].ok = k != 1;
    steps[size_t(k)].travel_mm = 30;
    steps[size_t(k)].std_mm = 0.3;
  }
  profile::VoChainOptions opt;
  opt.scale_std = 0.01;
  opt.bridge_std = 0.25;
  const profile::VoChain c = profile::chain_travels(steps, [](const profile::TravelStep&) { return 40.0; }, opt);
  ASSERT_EQ(c.rows.size(), 4u);
  EXPECT_EQ(c.bridged, 1);
  EXPECT_DOUBLE_EQ(c.bridged_mm, 40.0);
  EXPECT_FALSE(c.rows[1].bridged);
  EXPECT_TRUE(c.rows[2].bridged);
  EXPECT_NEAR(c.rows[1].std_mm, std::hypot(0.3, 0.3), 1e-9);
  const double end_var = 2 * 0.09 + 10.0 * 10.0 + 1.0 * 1.0;  // two pairs, the bridge, 1 % of 100 mm
  EXPECT_NEAR(c.rows[3].std_mm, std::sqrt(end_var), 1e-9);
  EXPECT_GT(c.rows[2].std_mm, 10 * c.rows[1].std_mm);
}

}}  // namespace PIPESCAN_TEST_UNIT
