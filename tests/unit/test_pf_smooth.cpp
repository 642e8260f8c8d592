// rfid::smooth_with_encoder on synthetic tracks with known truth: the PF's correlated jitter is
// removed, its offset (the anchor) kept, the encoder's scale error and a slip step followed,
// a PF excursion ignored; bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "pipescan/core/error.hpp"
#include "pipescan/rfid/pf_smooth.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {

struct Synthetic {
  std::vector<double> truth;                 // at the rows' times
  std::vector<deploy::PoseSample> pf, enc;  // PF rows every 0.1 s, encoder rows every 0.05 s
};

// 0.2 m/s for 60 s from 1.5 m. The encoder reads (1 - 0.02) of the travel plus `slip_m` at
// t = 30 s (a wheel spin: counted, not travelled). The PF: truth + offset + AR(1) jitter
// (std jitter_m, correlation time 1 s), reported std 2 mm; optionally a 40 mm excursion for 1 s.
Synthetic make(double offset_m, double jitter_m, double slip_m, bool excursion, unsigned seed = 7) {
  Synthetic s;
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd;
  const double a = std::exp(-0.1 / 1.0);
  double ar = 0;
  for (int k = 0; k <= 600; ++k) {
    const double t = 0.1 * k, x = 1.5 + 0.2 * t;
    ar = a * ar + std::sqrt(1 - a * a) * jitter_m * nd(rng);
    double z = x + offset_m + ar;
    if (excursion && t >= 40 && t < 41) z += 0.04;
    s.truth.push_back(x);
    s.pf.push_back({t, z, 0.002});
  }
  for (int k = 0; k <= 1200; ++k) {
    const double t = 0.05 * k;
    double d = 0.98 * 0.2 * t;
    if (t >= 30) d += slip_m * std::min(1.0, (t - 30) / 0.5);  // over half a second
    s.enc.push_back({t, 1.5 + d, 0});
  }
  return s;
}

double rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / double(v.size()));
}
std::vector<double> errors(const std::vector<deploy::PoseSample>& rows, const std::vector<double>& truth) {
  std::vector<double> e;
  for (size_t k = 0; k < rows.size(); ++k) e.push_back(rows[k].chainage_m - truth[k]);
  return e;
}
// RMS of the error's change over `lag` rows: the local wander align-scans cannot follow.
double wander(const std::vector<double>& e, size_t lag) {
  std::vector<double> d;
  for (size_t k = lag; k < e.size(); ++k) d.push_back(e[k] - e[k - lag]);
  return rms(d);
}
double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return s / double(v.size());
}

}  // namespace

TEST(PfSmooth, RemovesJitterKeepsOffset) {
  const Synthetic s = make(0.003, 0.004, 0, false);
  rfid::SmoothStats st;
  const auto out = rfid::smooth_with_encoder(s.pf, s.enc, rfid::SmoothOptions{}, &st);
  ASSERT_EQ(out.size(), s.pf.size());
  EXPECT_TRUE(st.applied);
  const auto before = errors(s.pf, s.truth), after = errors(out, s.truth);
  // Wander over 0.25 m (12 rows at 0.2 m/s) and 1 m: the jitter is the PF's, the smoother's
  // must be a fraction of it.
  EXPECT_LT(wander(after, 12), 0.3 * wander(before, 12)) << wander(before, 12);
  EXPECT_LT(wander(after, 50), 0.6 * wander(before, 50)) << wander(before, 50);
  // The offset is the PF's anchor: kept (within what the jitter's mean over 12 m allows).
  EXPECT_NEAR(mean(after), mean(before), 0.0015);
  EXPECT_NEAR(mean(after), 0.003, 0.002);
  // The encoder's 2 % scale error is estimated, and the std is of the right size.
  EXPECT_NEAR(st.scale_end, 1 / 0.98 - 1, 0.004);
  for (size_t k = 0; k < out.size(); k += 50) {
    EXPECT_GT(out[k].std_m, 0.0002);
    EXPECT_LT(out[k].std_m, 0.004);
  }
  EXPECT_EQ(out[10].t_s, s.pf[10].t_s);
}

TEST(PfSmooth, FollowsSlips) {
  // A slowly varying slip (pipesim's and a crawler's: a share of the wheel travel): the encoder
  // over-reads by 1 % more between t = 20 and 30 s (0.2 m/s: 20 mm over 2 m), then as before.
  Synthetic s = make(0, 0.002, 0, false);
  for (auto& p : s.enc) {
    const double t = p.t_s;
    p.chainage_m += 0.01 * 0.2 * std::clamp(t - 20, 0.0, 10.0);
  }
  const auto out = rfid::smooth_with_encoder(s.pf, s.enc, rfid::SmoothOptions{});
  double worst = 0;
  for (double e : errors(out, s.truth)) worst = std::max(worst, std::abs(e));
  std::printf("slow slip: worst %.2f mm\n", worst * 1e3);
  EXPECT_LT(worst, 0.005);  // the encoder alone ends 20 mm + 2 % off
  // A sudden 10 mm step (a wheel spin at 30 s, over half a second) is spread over metres: at
  // the step the error is under the step, 2 m away the track is unaffected.
  const Synthetic j = make(0, 0.002, 0.01, false);
  const auto e = errors(rfid::smooth_with_encoder(j.pf, j.enc, rfid::SmoothOptions{}), j.truth);
  double at = 0, far = 0;
  for (size_t k = 0; k < e.size(); ++k) {
    const double t = j.pf[k].t_s;
    if (t > 29 && t < 31.5) at = std::max(at, std::abs(e[k]));
    if (t < 20 || t > 41) far = std::max(far, std::abs(e[k]));
  }
  EXPECT_LT(at, 0.007);
  EXPECT_LT(far, 0.003);
}

TEST(PfSmooth, IgnoresAnExcursion) {
  const Synthetic s = make(0, 0.002, 0, true);
  rfid::SmoothStats st;
  const auto after = errors(rfid::smooth_with_encoder(s.pf, s.enc, rfid::SmoothOptions{}, &st), s.truth);
  double worst = 0;
  for (double e : after) worst = std::max(worst, std::abs(e));
  EXPECT_LT(worst, 0.01);  // the PF was 40 mm off for a second
  EXPECT_GT(st.outlier_rows, 0);
  // Without the reweighting the excursion pulls the track further.
  rfid::SmoothOptions plain;
  plain.huber_k = 0;
  double worst_plain = 0;
  for (double e : errors(rfid::smooth_with_encoder(s.pf, s.enc, plain), s.truth)) worst_plain = std::max(worst_plain, std::abs(e));
  std::printf("excursion: worst %.2f mm, without reweighting %.2f mm\n", worst * 1e3, worst_plain * 1e3);
  EXPECT_LT(worst, 0.7 * worst_plain);
}

TEST(PfSmooth, Deterministic) {
  const Synthetic s = make(0.001, 0.003, 0.01, false);
  const auto a = rfid::smooth_with_encoder(s.pf, s.enc, rfid::SmoothOptions{});
  const auto b = rfid::smooth_with_encoder(s.pf, s.enc, rfid::SmoothOptions{});
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].chainage_m, b[k].chainage_m);
    EXPECT_EQ(a[k].std_m, b[k].std_m);
  }
}

TEST(PfSmooth, OppositeDirection) {
  // Driven towards smaller chainage: the encoder track (direction applied) decreases too.
  Synthetic s = make(0.002, 0.004, 0, false);
  for (auto& p : s.pf) p.chainage_m = 20 - p.chainage_m;
  for (auto& p : s.enc) p.chainage_m = 20 - p.chainage_m;
  for (auto& x : s.truth) x = 20 - x;
  const auto before = errors(s.pf, s.truth), after = errors(rfid::smooth_with_encoder(s.pf, s.enc, {}), s.truth);
  EXPECT_LT(wander(after, 12), 0.3 * wander(before, 12));
  EXPECT_NEAR(mean(after), -0.002, 0.002);
}

TEST(PfSmooth, BadInput) {
  const Synthetic s = make(0, 0.002, 0, false);
  EXPECT_THROW(rfid::smooth_with_encoder({}, s.enc, {}), DataError);
  EXPECT_THROW(rfid::smooth_with_encoder(s.pf, {}, {}), DataError);
  auto nan = s.pf;
  nan[5].chainage_m = std::nan("");
  EXPECT_THROW(rfid::smooth_with_encoder(nan, s.enc, {}), DataError);
  rfid::SmoothOptions bad;
  bad.method = "spline";
  EXPECT_THROW(bad.validate(), UsageError);
}

}}  // namespace PIPESCAN_TEST_UNIT
