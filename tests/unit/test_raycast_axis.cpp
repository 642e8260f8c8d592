// raycast's ovality range without a motion axis (profile/raycast_axis.hpp).
#include <gtest/gtest.h>

#include <cmath>

#include "pipescan/profile/raycast_axis.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {
constexpr double kDeg = 3.14159265358979323846 / 180.0;
double oval_pct(double a, double b) { return 100 * std::abs(a - b) / (0.5 * (a + b)); }
}  // namespace

// A round pipe cut at 6 deg and an oval pipe cut square give the same ellipse; the range over
// tilts up to 8 deg holds both readings and the oval pipe tilted about its major axis.
TEST(OvalityRange, HoldsTheRoundObliqueAndTheOvalSquareCuts) {
  const double R = 222.5, t = 6 * kDeg;
  const profile::OvalityRange r = profile::ovality_range(R / std::cos(t), R, 8);
  EXPECT_NEAR(r.round_tilt_deg, 6.0, 1e-9);
  EXPECT_NEAR(r.ellipse_ovality_pct, oval_pct(R / std::cos(t), R), 1e-12);
  EXPECT_DOUBLE_EQ(r.lo_pct, 0.0);  // a round pipe at 6 deg is within the 8 allowed
  // The most oval: a pipe of semi-axes (R / cos 6, R cos 8), tilted 8 deg about its major axis.
  EXPECT_NEAR(r.hi_pct, oval_pct(R / std::cos(t), R * std::cos(8 * kDeg)), 1e-12);
  EXPECT_GT(r.hi_pct, r.ellipse_ovality_pct);
}

TEST(OvalityRange, ATiltBeyondTheBoundLeavesSomeOvality) {
  const double R = 222.5;
  const profile::OvalityRange r = profile::ovality_range(R / std::cos(10 * kDeg), R, 8);
  EXPECT_NEAR(r.lo_pct, oval_pct(R / std::cos(10 * kDeg) * std::cos(8 * kDeg), R), 1e-12);
  EXPECT_GT(r.lo_pct, 0.5);
  const profile::OvalityRange none = profile::ovality_range(225, 220, 0);  // no tilt allowed: the cut is the section
  EXPECT_NEAR(none.lo_pct, none.ellipse_ovality_pct, 1e-12);
  EXPECT_NEAR(none.hi_pct, none.ellipse_ovality_pct, 1e-12);
  EXPECT_DOUBLE_EQ(profile::ovality_range(0, 0, 8).hi_pct, 0.0);  // no ellipse: nothing claimed
}

}}  // namespace PIPESCAN_TEST_UNIT
