// Water and deposits in the invert on synthetic rings (profile/invert.hpp): a straight chord
// and a rough level floor are found, taken out of the ring and their level measured; a dry
// ring, a plate and a bump at 6 o'clock are left alone.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "pipescan/profile/invert.hpp"
#include "pipescan/profile/raycast.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using Eigen::Vector3d;

namespace {

constexpr double kDeg = M_PI / 180;
constexpr double kR = 222.5;

// A square cut (laser plane z = 300) of a pipe of radius kR, axis 3 mm right and 2 mm up of
// the camera; `radius(clock)` is the seen surface's distance from the axis along the clock
// direction (the wall: kR). 1440 points evenly in clock angle, 0.1 mm noise.
profile::RingPoints ring(const std::function<double(double)>& radius) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0, 0.1);
  profile::RingPoints r;
  r.frame = 5;
  for (int i = 0; i < 1440; ++i) {
    const double clock = 360.0 * (i + 0.37) / 1440;
    const Vector3d radial(std::sin(clock * kDeg), -std::cos(clock * kDeg), 0);
    r.X.push_back(Vector3d(3, -2, 300) + (radius(clock) + g(rng)) * radial);
    r.confidence.push_back(0.9f);
  }
  return r;
}

// Water `depth` deep: the level plane y = kR - depth below the axis, in polar form.
double with_water(double clock, double depth) {
  const double c = -std::cos(clock * kDeg);
  return c > 0 ? std::min(kR, (kR - depth) / c) : kR;
}

profile::InvertLevel found_level(profile::RingPoints r, profile::InvertRing& inv) {
  inv = profile::split_invert(r);
  profile::RaycastOptions opt;
  const profile::RingAxis ax = profile::fit_ring_axis(r, opt);
  EXPECT_TRUE(ax.ok);
  const profile::RingProfile p = profile::cast_rays(r, ax, ax.axis, +1, opt);
  EXPECT_TRUE(p.ok);
  EXPECT_NEAR(p.d_mean_mm, 2 * kR, 0.1);
  EXPECT_LT(p.ovality_pct, 0.2) << "the invert's points still in the ring's diameters";
  return profile::measure_invert(inv, p, +1);
}

}  // namespace

TEST(Invert, WaterChordFoundRemovedAndItsDepthMeasured) {
  for (double depth : {5.0, 20.0, 60.0, 110.0}) {
    profile::InvertRing inv;
    const profile::InvertLevel lv = found_level(ring([&](double c) { return with_water(c, depth); }), inv);
    ASSERT_EQ(inv.kind, profile::InvertRing::Kind::Water) << depth;
    ASSERT_TRUE(lv.found);
    EXPECT_NEAR(lv.level_mm, depth, 0.2) << depth;
    // The chord's clock extent: where the level meets the wall, +-acos(1 - depth / R).
    const double half = std::acos(1 - depth / kR) / kDeg;
    EXPECT_NEAR(lv.clock_from_deg, 180 - half, 3.5) << depth;
    EXPECT_NEAR(lv.clock_to_deg, 180 + half, 3.5) << depth;
  }
}

TEST(Invert, RoughDepositFoundAsADeposit) {
  std::mt19937 rng(3);
  std::vector<double> bumps(64);
  std::normal_distribution<double> g(0, 1.5);
  for (double& b : bumps) b = g(rng);
  // A 20 mm floor with a 1.5 mm irregular top (smooth between 64 nodes around the ring).
  auto deposit = [&](double clock) {
    const double u = clock / 360 * 64, f = u - std::floor(u);
    const double top = 20 + bumps[size_t(u) % 64] * (1 - f) + bumps[(size_t(u) + 1) % 64] * f;
    return with_water(clock, top);
  };
  profile::InvertRing inv;
  const profile::InvertLevel lv = found_level(ring(deposit), inv);
  ASSERT_EQ(inv.kind, profile::InvertRing::Kind::Deposit);
  EXPECT_NEAR(lv.level_mm, 20, 2.0);
}

TEST(Invert, DryRingPlateAndBumpAtSixOClockLeftAlone) {
  // Plate: 13 mm proud over 60 mm of arc; bump: cosine, 15 mm high, 100 mm wide; both at 6.
  auto plate = [](double c) { return std::abs(c - 180) * kDeg * kR < 30 ? kR - 13 : kR; };
  auto bump = [](double c) {
    const double x = (c - 180) * kDeg * kR / 50;
    return std::abs(x) < 1 ? kR - 15 * 0.5 * (1 + std::cos(M_PI * x)) : kR;
  };
  int k = 0;
  for (const std::function<double(double)>& f : {std::function<double(double)>([](double) { return kR; }),
                                                  std::function<double(double)>(plate), std::function<double(double)>(bump)}) {
    profile::RingPoints r = ring(f);
    const size_t n = r.X.size();
    const profile::InvertRing inv = profile::split_invert(r);
    EXPECT_EQ(inv.kind, profile::InvertRing::Kind::None) << "case " << k;
    EXPECT_EQ(r.X.size(), n) << "case " << k;
    ++k;
  }
}

TEST(Invert, WaterInAnOvalPipeFoundWithItsDepth) {
  // 2 % oval, major axis at 45 deg: against a circle its lower half reads up to 4 mm inside.
  const double a = 224.75, b = 220.25;
  auto wall = [&](double clock) {
    const double p = (clock - 45) * kDeg;
    return a * b / std::hypot(b * std::cos(p), a * std::sin(p));
  };
  const double invert = wall(180);
  for (double depth : {8.0, 30.0}) {
    auto seen = [&](double clock) {
      const double c = -std::cos(clock * kDeg);
      return c > 0 ? std::min(wall(clock), (invert - depth) / c) : wall(clock);
    };
    profile::RingPoints r = ring(seen);
    const profile::InvertRing inv = profile::split_invert(r);
    ASSERT_EQ(inv.kind, profile::InvertRing::Kind::Water) << depth;
    EXPECT_NEAR(inv.level_mm, depth, 0.5) << depth;
  }
  profile::RingPoints dry = ring(wall);
  EXPECT_EQ(profile::split_invert(dry).kind, profile::InvertRing::Kind::None) << "a dry oval pipe flagged";
}

TEST(Invert, OvalityFitOverTheMeasuredPairsAsOverAllOfThem) {
  // 1.5 % oval (Dmax - Dmin over Dmean), major axis at 30 deg, 0.1 mm noise per ray; the wet
  // ring misses the 70 deg sector about 6 o'clock.
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0, 0.1);
  const int n = 720;
  const double r0 = 222.5, e = 0.0075 * r0;  // radius r0 + e cos 2(t - 30): D varies by 4 e
  std::vector<float> all(n), wet(n);
  for (int j = 0; j < n; ++j) {
    const double t = 360.0 * j / n;
    all[size_t(j)] = float(r0 + e * std::cos(2 * (t - 30) * kDeg) + g(rng));
    wet[size_t(j)] = std::abs(t - 180) < 35 ? NAN : all[size_t(j)];
  }
  const profile::OvalityFit fa = profile::fit_ovality(all), fw = profile::fit_ovality(wet);
  EXPECT_EQ(fa.pairs, 360);
  EXPECT_EQ(fa.pairs_measured, 360);
  EXPECT_NEAR(fw.pairs_measured, 360 - 140, 1);  // 70 deg of pair directions, 0.5 deg apart
  EXPECT_NEAR(fa.ovality_pct, 1.5, 0.01);
  EXPECT_NEAR(fw.ovality_pct, fa.ovality_pct, 0.01);
  // Too little of the half turn measured: no value rather than a guess.
  std::vector<float> arc(n, NAN);
  for (int j = 0; j < 60; ++j) arc[size_t(j)] = arc[size_t(j + n / 2)] = all[size_t(j)];
  EXPECT_TRUE(std::isnan(profile::fit_ovality(arc).ovality_pct));
}

TEST(Invert, TheRingsMirrorImageBeneathTheWaterTakenOut) {
  // 40 mm of water and the ring's mirror image in it: the lit wall above the surface reflected
  // about it, beneath the surface and outside the wall. The cameras read it instead of the
  // chord over the 6 deg next to each of the chord's ends (where it is the brighter line).
  const double depth = 40, half = std::acos(1 - depth / kR) / kDeg;
  auto seen = [&](double c) {
    const double w = with_water(c, depth);
    const double from_end = half - std::abs(c - 180);
    // (The mirror image of the circle about the chord lies outside it near the chord's ends.)
    return from_end < 0 || from_end > 6 ? w : kR + 5;
  };
  profile::InvertRing inv;
  const profile::InvertLevel lv = found_level(ring(seen), inv);
  ASSERT_EQ(inv.kind, profile::InvertRing::Kind::Water);
  EXPECT_NEAR(lv.level_mm, depth, 0.3);
  EXPECT_GT(inv.mirrored, 20);
  EXPECT_EQ(lv.mirrored, inv.mirrored);
  // No point beneath the surface is left in the ring (the axis is 2 mm up, 3 mm right).
  profile::RingPoints r = ring(seen);
  profile::split_invert(r);
  for (const auto& x : r.X) EXPECT_LT(x.y() + 2, kR - depth + 1) << "a point beneath the water left in the ring";
}

}}  // namespace PIPESCAN_TEST_UNIT
