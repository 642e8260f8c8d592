// traj::fuse_trajectory on synthetic tracks with known truth: the encoder's drift removed where
// an absolute source covers the run, followed where none does, its uncertainty growing there;
// an excursion of a source ignored; rows labelled by source; bad input refused.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pipescan/core/error.hpp"
#include "pipescan/traj/fuse.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {

// 0.2 m/s for 60 s from 1.5 m; the encoder reads 2 % short (a wheel-radius error).
double truth_at(double t) { return 1.5 + 0.2 * t; }

std::vector<deploy::PoseSample> encoder_track() {
  std::vector<deploy::PoseSample> enc;
  for (int k = 0; k <= 1200; ++k) {
    const double t = 0.05 * k;
    enc.push_back({t, 1.5 + 0.98 * 0.2 * t, 0});
  }
  return enc;
}

// An absolute source: truth + white noise of `noise_m`, reported std `std_m`, a row every 0.1 s
// over [from_s, to_s] except [gap_from_s, gap_to_s).
traj::AbsoluteSource absolute(const std::string& name, double from_s, double to_s, double noise_m, double std_m,
                              double gap_from_s = -1, double gap_to_s = -1, unsigned seed = 3) {
  traj::AbsoluteSource s;
  s.name = name;
  s.path = name + ".csv";
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd;
  for (int k = 0; k <= 600; ++k) {
    const double t = 0.1 * k;
    if (t < from_s - 1e-9 || t > to_s + 1e-9 || (t >= gap_from_s && t < gap_to_s)) continue;
    s.rows.push_back({t, truth_at(t) + noise_m * nd(rng), std_m});
  }
  return s;
}

struct Errors {
  double rms = 0, max = 0;
};
Errors errors(const traj::FuseResult& r, double from_s, double to_s) {
  Errors e;
  double s = 0;
  long n = 0;
  for (const traj::FusedRow& row : r.rows) {
    if (row.t_s < from_s || row.t_s > to_s) continue;
    const double d = row.chainage_m - truth_at(row.t_s);
    s += d * d;
    ++n;
    e.max = std::max(e.max, std::abs(d));
  }
  e.rms = std::sqrt(s / double(std::max(1L, n)));
  return e;
}

// The synthetic sources below have independent (white) errors: said so to the filter.
traj::FuseOptions white() {
  traj::FuseOptions o;
  o.source_tau_s = 0;
  return o;
}

const traj::FusedRow& row_at(const traj::FuseResult& r, double t) {
  for (const traj::FusedRow& row : r.rows)
    if (row.t_s >= t - 1e-9) return row;
  return r.rows.back();
}

}  // namespace

TEST(Fuse, EncoderAloneIsTheEncoderWithItsDriftAsUncertainty) {
  const traj::FuseResult r = traj::fuse_trajectory(encoder_track(), "encoder", "encoder.csv", {}, {});
  ASSERT_EQ(r.rows.size(), 601u);
  for (const traj::FusedRow& row : r.rows) {
    EXPECT_NEAR(row.chainage_m, row.motion_chainage_m, 1e-9);
    EXPECT_EQ(row.source, "encoder");
  }
  // 11.76 m travelled: the scale prior's 1.7 % gives ~0.2 m at the end, the start's 5 cm at the start.
  EXPECT_NEAR(r.rows.front().std_m, 0.05, 1e-6);
  EXPECT_GT(r.rows.back().std_m, 0.19);
  EXPECT_LT(r.rows.back().std_m, 0.22);
  EXPECT_LT(r.max_motion_offset_m, 1e-9);
}

TEST(Fuse, AbsoluteSourceRemovesTheEncoderDriftAndTheScaleCarriesBeyondIt) {
  // pf covers 10-50 s with 2 mm noise: inside, within ~1 mm; before and after, the encoder's
  // scale error (estimated where covered) carries the track on: within a few mm over 2 m.
  const traj::FuseResult r =
      traj::fuse_trajectory(encoder_track(), "encoder", "encoder.csv", {absolute("pf", 10, 50, 0.002, 0.002)}, white());
  const Errors in = errors(r, 10, 50), before = errors(r, 0, 10), after = errors(r, 50, 60);
  EXPECT_LT(in.rms, 0.001) << in.rms;
  EXPECT_LT(before.max, 0.01) << before.max;
  EXPECT_LT(after.max, 0.01) << after.max;
  EXPECT_NEAR(r.scale_end, 0.02 / 0.98, 0.002);  // truth = (1 + s) x encoder
  // The encoder alone is 0.24 m short at the end.
  EXPECT_NEAR(r.max_motion_offset_m, 0.24, 0.01);
  EXPECT_EQ(row_at(r, 30).source, "pf");
  EXPECT_EQ(row_at(r, 5).source, "encoder");
  EXPECT_EQ(row_at(r, 9).source, "pf");  // within --coverage-s (2 s) of the first pf row
  EXPECT_EQ(row_at(r, 55).source, "encoder");
  // Uncertainty: small where covered, larger away from the coverage.
  EXPECT_LT(row_at(r, 30).std_m, 0.001);
  EXPECT_GT(row_at(r, 60).std_m, 2 * row_at(r, 30).std_m);
  ASSERT_EQ(r.sources.size(), 1u);
  EXPECT_EQ(r.sources[0].used, 401);
  EXPECT_NEAR(r.sources[0].covered_fraction, 441.0 / 601.0, 1e-9);
}

TEST(Fuse, GapIsBridgedByTheEncoderWithAWiderSigma) {
  const traj::FuseResult r = traj::fuse_trajectory(encoder_track(), "encoder", "encoder.csv",
                                                   {absolute("pf", 0, 60, 0.002, 0.002, 20, 35)}, white());
  const Errors gap = errors(r, 20, 35);
  EXPECT_LT(gap.max, 0.005) << gap.max;
  EXPECT_GT(row_at(r, 27.5).std_m, 1.5 * row_at(r, 10).std_m);
  EXPECT_EQ(row_at(r, 27.5).source, "encoder");
}

TEST(Fuse, AnExcursionOfASourceIsDownWeighted) {
  traj::AbsoluteSource pf = absolute("pf", 0, 60, 0.001, 0.002);
  for (deploy::PoseSample& p : pf.rows)
    if (p.t_s >= 40 && p.t_s < 41) p.chainage_m += 0.05;
  const traj::FuseResult r = traj::fuse_trajectory(encoder_track(), "encoder", "encoder.csv", {pf}, white());
  EXPECT_LT(errors(r, 39, 42).max, 0.006);
  EXPECT_GE(r.sources[0].outliers, 8);
  traj::FuseOptions plain = white();
  plain.huber_k = 0;
  const traj::FuseResult u = traj::fuse_trajectory(encoder_track(), "encoder", "encoder.csv", {pf}, plain);
  EXPECT_GT(errors(u, 39, 42).max, 0.01);  // without the reweighting the excursion goes through
}

TEST(Fuse, TwoSourcesAreLabelledAndWeighedByTheirSigma) {
  // slam 10 mm noisy with an honest 10 mm std, pf 1 mm: the fused track follows pf.
  const traj::FuseResult r = traj::fuse_trajectory(
      encoder_track(), "encoder", "encoder.csv",
      {absolute("pf", 30, 60, 0.001, 0.001, -1, -1, 5), absolute("slam", 0, 60, 0.01, 0.01, -1, -1, 6)}, white());
  EXPECT_EQ(row_at(r, 10).source, "slam");
  EXPECT_EQ(row_at(r, 45).source, "pf+slam");
  EXPECT_LT(errors(r, 32, 60).rms, 0.001);
  EXPECT_LT(errors(r, 0, 28).rms, 0.004);  // slam alone, 10 mm rows, smoothed along the encoder
}

TEST(Fuse, ACorrelatedSourceGetsAnHonestSigma) {
  // A filter's error wanders slowly: AR(1) with a 5 s correlation time, 2 mm std, reported 2 mm.
  traj::AbsoluteSource pf;
  pf.name = "pf";
  pf.path = "pf.csv";
  std::mt19937 rng(11);
  std::normal_distribution<double> nd;
  const double a = std::exp(-0.1 / 5.0);
  double e = 0;
  for (int k = 0; k <= 600; ++k) {
    e = a * e + std::sqrt(1 - a * a) * 0.002 * nd(rng);
    pf.rows.push_back({0.1 * k, truth_at(0.1 * k) + e, 0.002});
  }
  traj::FuseOptions o;
  o.huber_k = 0;
  o.start_std_m = 1;  // the start prior would pin the first seconds
  const traj::FuseResult r = traj::fuse_trajectory(encoder_track(), "encoder", "e", {pf}, o);
  const double err = errors(r, 5, 55).rms;
  EXPECT_LT(err, 2 * r.std_median_m) << err << " " << r.std_median_m;
  EXPECT_GT(r.std_median_m, 0.0006);
  // Taken as independent rows, the same source gives a sigma several times below its error.
  traj::FuseOptions ind = o;
  ind.source_tau_s = 0;
  const traj::FuseResult u = traj::fuse_trajectory(encoder_track(), "encoder", "e", {pf}, ind);
  EXPECT_LT(u.std_median_m, 0.5 * errors(u, 5, 55).rms) << u.std_median_m;
}

TEST(Fuse, SameInputSameOutput) {
  const auto a = traj::fuse_trajectory(encoder_track(), "encoder", "e", {absolute("pf", 5, 55, 0.002, 0.002)}, {});
  const auto b = traj::fuse_trajectory(encoder_track(), "encoder", "e", {absolute("pf", 5, 55, 0.002, 0.002)}, {});
  ASSERT_EQ(a.rows.size(), b.rows.size());
  for (size_t k = 0; k < a.rows.size(); ++k) {
    EXPECT_EQ(a.rows[k].chainage_m, b.rows[k].chainage_m);
    EXPECT_EQ(a.rows[k].std_m, b.rows[k].std_m);
  }
}

TEST(Fuse, BadInputIsRefusedWithTheFileNamed) {
  auto msg = [](const std::vector<deploy::PoseSample>& motion, const std::vector<traj::AbsoluteSource>& s) {
    try {
      traj::fuse_trajectory(motion, "encoder", "odometry/encoder.csv", s, {});
    } catch (const DataError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  // One bad time value stretches the span beyond any run: refused before allocating.
  std::vector<deploy::PoseSample> enc = encoder_track();
  enc.push_back({1e308, 20, 0});
  EXPECT_NE(msg(enc, {}).find("odometry/encoder.csv: time span"), std::string::npos) << msg(enc, {});
  // Poses of another run (times that never overlap the encoder's).
  traj::AbsoluteSource other = absolute("pf", 0, 60, 0.002, 0.002);
  for (deploy::PoseSample& p : other.rows) p.t_s += 1e6;
  EXPECT_NE(msg(encoder_track(), {other}).find("pf.csv: its times"), std::string::npos);
  EXPECT_NE(msg(encoder_track(), {other}).find("poses of another run"), std::string::npos);
  // Non-finite, backwards, empty, too short.
  traj::AbsoluteSource nan = absolute("pf", 0, 60, 0.002, 0.002);
  nan.rows[3].chainage_m = std::nan("");
  EXPECT_NE(msg(encoder_track(), {nan}).find("pf.csv:5:"), std::string::npos) << msg(encoder_track(), {nan});
  std::vector<deploy::PoseSample> back = encoder_track();
  back[10].t_s = 0;
  EXPECT_NE(msg(back, {}).find("odometry/encoder.csv:12:"), std::string::npos) << msg(back, {});
  traj::AbsoluteSource empty;
  empty.name = "slam";
  empty.path = "slam.csv";
  EXPECT_NE(msg(encoder_track(), {empty}).find("slam.csv"), std::string::npos);
  EXPECT_NE(msg({{0, 1, 0}}, {}).find("at least two rows"), std::string::npos);
}

}}  // namespace PIPESCAN_TEST_UNIT
