// rfid::ParticleFilter / rfid::localise on a small synthetic model: motion, convergence,
// determinism across thread counts, unknown EPCs, bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "pipescan/core/error.hpp"
#include "pipescan/rfid/pf.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {

constexpr double kTwoPi = 6.283185307179586;

// Tags every metre from 0.5 m; RSSI a ripple around each tag, phase 2 k d (k = 19.2 rad/m).
class ToyModel : public rfid::SignalModel {
 public:
  static constexpr int kTags = 12;
  int channel(const std::string& epc, int antenna) const override {
    if (epc.size() != 3 || epc[0] != 'T' || antenna < 1 || antenna > 2) return -1;
    const int t = std::stoi(epc.substr(1));
    return t >= 0 && t < kTags ? t * 2 + antenna - 1 : -1;
  }
  int channel_count() const override { return kTags * 2; }
  std::string channel_epc(int c) const override { return "T" + std::string(c / 2 < 10 ? "0" : "") + std::to_string(c / 2); }
  int channel_antenna(int c) const override { return c % 2 + 1; }
  std::pair<double, double> support_m(int c) const override { return {tag(c) - 3, tag(c) + 3}; }
  double tag_chainage_m(int c) const override { return tag(c); }
  rfid::SignalPrediction predict(int c, double x, double) const override {
    rfid::SignalPrediction p;
    const double d = x - tag(c);
    if (std::abs(d) > 3) return p;
    p.in_support = true;
    p.rssi_mean_dbm = -45 - 5 * std::abs(d) + 3 * std::sin(5.3 * d + c);
    p.rssi_var_db2 = 1.0;
    p.has_phase = true;
    const double ph = 2 * 19.2 * d + 0.3 * c;
    p.phase_mean_rad = ph - kTwoPi * std::floor(ph / kTwoPi);
    p.phase_var_rad2 = 0.01;
    return p;
  }
  static double tag(int c) { return 0.5 + c / 2; }
};

// The robot at 0.05 m/s from 1 m for 60 s (3 m), 50 reads/s of the tags within 3 m (or, with
// ahead_only, of the 3 tags ahead, as the forward-tilted antennas mostly read). stretch: the
// run's pattern is the model's stretched around each tag by 1 + stretch (another run's wavenumbers).
std::vector<deploy::RfidRead> toy_reads(double& end_x, double stretch = 0, bool ahead_only = false) {
  ToyModel m;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 1);
  std::vector<deploy::RfidRead> out;
  for (int k = 0; k < 3000; ++k) {
    const double t = 0.5 + k * 0.02, x = 1 + 0.05 * t;
    const int ant = k % 2 + 1;
    const int near = ahead_only ? int(std::floor(x)) + int(k % 3) : int(std::floor(x)) + int(k % 5) - 2;
    const int tag = std::clamp(near, 0, ToyModel::kTags - 1);
    const int c = tag * 2 + ant - 1;
    const double tx = ToyModel::tag(c);
    const auto p = m.predict(c, tx + (x - tx) * (1 + stretch), 915000);
    if (!p.in_support) continue;
    double ph = p.phase_mean_rad + 0.1 * n(rng);
    ph -= kTwoPi * std::floor(ph / kTwoPi);
    out.push_back({t, m.channel_epc(c), ant, p.rssi_mean_dbm + n(rng), ph, 915000});
    end_x = x;
  }
  return out;
}

}  // namespace

TEST(Pf, WithoutReadsTheCmdMotionIntegratesTheCommand) {
  ToyModel m;
  rfid::PfOptions opt;
  opt.initial_spread_m = 0;
  opt.position_noise_m = 0;
  opt.cmd_speed_std_mps = 0;
  rfid::ParticleFilter pf(m, opt, 2.0, 0.0, 0.0, /*cmd_motion=*/true);
  pf.predict(10.0, 0.1);
  pf.predict(20.0, -0.05);
  const auto e = pf.estimate();
  EXPECT_NEAR(e.chainage_m, 2.0 + 1.0 - 0.5, 1e-12);
  EXPECT_NEAR(e.std_m, 0.0, 1e-12);
  EXPECT_EQ(e.t_s, 20.0);
}

TEST(Pf, ConvergesToTheTruthAndReportsAPlausibleStd) {
  ToyModel m;
  double end_x = 0;
  const auto reads = toy_reads(end_x);
  rfid::PfOptions opt;
  opt.initial_spread_m = 0.1;
  const auto res = rfid::localise(m, reads, {{0.0, 0.0}, {0.5, 0.05}}, 1.0, 1, opt);
  ASSERT_FALSE(res.poses.empty());
  // Rows every 0.1 s from 0.5 s (the first read's time on the grid) to the last read.
  EXPECT_NEAR(res.poses.front().t_s, 0.5, 1e-9);
  EXPECT_NEAR(res.poses[1].t_s - res.poses[0].t_s, 0.1, 1e-9);
  double mae = 0;
  long n = 0;
  for (const auto& p : res.poses) {
    if (p.t_s < 2) continue;  // converging
    mae += std::abs(p.chainage_m - (1 + 0.05 * p.t_s));
    ++n;
  }
  mae /= double(n);
  EXPECT_LT(mae, 0.003);
  EXPECT_GT(res.poses.back().std_m, 1e-5);
  EXPECT_LT(res.poses.back().std_m, 0.01);
  EXPECT_EQ(res.stats.used, long(reads.size()));
  EXPECT_EQ(res.stats.motion, "cmd");
  EXPECT_GT(res.stats.resamples, 0);
  // The RSSI alone is worse but still on the right tag.
  opt.no_phase = true;
  const auto rssi = rfid::localise(m, reads, {{0.0, 0.0}, {0.5, 0.05}}, 1.0, 1, opt);
  EXPECT_LT(std::abs(rssi.poses.back().chainage_m - end_x), 0.2);
}

TEST(Pf, BytesDoNotDependOnThreadsAndDependOnTheSeed) {
  ToyModel m;
  double end_x = 0;
  const auto reads = toy_reads(end_x);
  rfid::PfOptions opt;
  opt.particles = 2000;  // above the parallel threshold
  opt.stretch_std = 0;   // first without the stretch state
  opt.stretch_walk = 0;
  const auto a = rfid::localise(m, reads, {}, 1.0, 1, opt);
  opt.threads = 2;
  const auto b = rfid::localise(m, reads, {}, 1.0, 1, opt);
  opt.threads = 3;
  const auto c = rfid::localise(m, reads, {}, 1.0, 1, opt);
  ASSERT_EQ(a.poses.size(), b.poses.size());
  for (size_t i = 0; i < a.poses.size(); ++i) {
    EXPECT_EQ(a.poses[i].chainage_m, b.poses[i].chainage_m) << i;
    EXPECT_EQ(a.poses[i].std_m, c.poses[i].std_m) << i;
  }
  EXPECT_EQ(a.stats.motion, "cv");
  // The same with the stretch state and its walk (their own random streams); the state needs
  // cmd motion (cv runs without it, so there it changes nothing).
  const std::vector<deploy::SpeedCmd> cmd = {{0.0, 0.0}, {0.5, 0.05}};
  opt.threads = 1;
  const auto c0 = rfid::localise(m, reads, cmd, 1.0, 1, opt);
  opt.stretch_std = 0.003;
  opt.stretch_walk = 1e-4;
  const auto cv = rfid::localise(m, reads, {}, 1.0, 1, opt);
  EXPECT_EQ(cv.poses.back().chainage_m, a.poses.back().chainage_m);
  EXPECT_EQ(cv.stats.stretch, 0.0);
  const auto s1 = rfid::localise(m, reads, cmd, 1.0, 1, opt);
  opt.threads = 2;
  const auto s2 = rfid::localise(m, reads, cmd, 1.0, 1, opt);
  ASSERT_EQ(s1.poses.size(), s2.poses.size());
  for (size_t i = 0; i < s1.poses.size(); ++i) EXPECT_EQ(s1.poses[i].chainage_m, s2.poses[i].chainage_m) << i;
  EXPECT_EQ(s1.stats.stretch, s2.stats.stretch);
  EXPECT_NE(s1.stats.stretch, 0.0);
  EXPECT_NE(s1.poses.back().chainage_m, c0.poses.back().chainage_m);
  opt.threads = 1;
  opt.seed = 2;
  const auto d = rfid::localise(m, reads, {}, 1.0, 1, opt);
  EXPECT_NE(a.poses.back().chainage_m, d.poses.back().chainage_m);
}

TEST(Pf, UnknownEpcsAndOtherAntennasAreCountedNotUsed) {
  ToyModel m;
  double end_x = 0;
  auto reads = toy_reads(end_x);
  for (size_t i = 1; i < reads.size(); i += 4) reads[i].epc = "STRAY";  // antenna 2 reads
  rfid::PfOptions opt;
  opt.antenna = 2;
  const auto res = rfid::localise(m, reads, {}, 1.0, 1, opt);
  EXPECT_EQ(res.stats.reads, long(reads.size()));
  EXPECT_EQ(res.stats.used + res.stats.unknown_epc + res.stats.other_antenna, res.stats.reads);
  EXPECT_GT(res.stats.unknown_epc, 0);
  EXPECT_GT(res.stats.other_antenna, long(reads.size()) / 3);
}

TEST(Pf, BadInputThrows) {
  ToyModel m;
  rfid::PfOptions opt;
  EXPECT_THROW(rfid::localise(m, {}, {}, 0, 1, opt), DataError);
  std::vector<deploy::RfidRead> back = {{1.0, "T01", 1, -50, 1, 915000}, {0.5, "T01", 1, -50, 1, 915000}};
  try {
    rfid::localise(m, back, {}, 0, 1, opt);
    FAIL() << "time going backwards accepted";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("backwards"), std::string::npos) << e.what();
  }
  opt.motion = "cmd";
  EXPECT_THROW(rfid::localise(m, {{1.0, "T01", 1, -50, 1, 915000}}, {}, 0, 1, opt), DataError);
  opt.motion = "warp";
  EXPECT_THROW(rfid::localise(m, {{1.0, "T01", 1, -50, 1, 915000}}, {}, 0, 1, opt), UsageError);
}

// A run whose pattern is stretched by 0.5 % against the model, read mostly ahead: unmodelled,
// the stretch biases the track by the share of the distance to the tags read (~1 m: ~5 mm);
// as a particle state it is estimated and the bias goes.
TEST(Pf, TheStretchStateRemovesTheBiasOfAStretchedRun) {
  ToyModel m;
  double end_x = 0;
  const auto reads = toy_reads(end_x, 0.005, /*ahead_only=*/true);
  auto mae_of = [&](const rfid::PfResult& r) {
    double sum = 0;
    long n = 0;
    for (const auto& p : r.poses) {
      if (p.t_s < 10) continue;  // converging
      sum += std::abs(p.chainage_m - (1 + 0.05 * p.t_s));
      ++n;
    }
    return sum / double(n);
  };
  rfid::PfOptions opt;
  opt.particles = 1000;
  opt.phase_per_m_rad = 0;
  opt.stretch_std = 0;
  opt.stretch_walk = 0;  // a constant stretch
  const std::vector<deploy::SpeedCmd> cmd = {{0.0, 0.0}, {0.5, 0.05}};
  const auto plain = rfid::localise(m, reads, cmd, 1.0, 1, opt);
  EXPECT_EQ(plain.stats.stretch, 0.0);
  opt.stretch_std = 0.005;
  const auto est = rfid::localise(m, reads, cmd, 1.0, 1, opt);
  std::printf("toy run stretched 0.5 %%: MAE %.2f mm without the state, %.2f mm with it (stretch %.4f +- %.4f)\n",
              mae_of(plain) * 1e3, mae_of(est) * 1e3, est.stats.stretch, est.stats.stretch_std);
  EXPECT_GT(mae_of(plain), 0.003);
  EXPECT_LT(mae_of(est), 0.5 * mae_of(plain));
  EXPECT_NEAR(est.stats.stretch, 0.005, 0.002);
  EXPECT_GT(est.stats.stretch_std, 0.0);
  // An unstretched run: the state stays near 0 and costs little accuracy.
  const auto reads0 = toy_reads(end_x, 0, true);
  const auto est0 = rfid::localise(m, reads0, cmd, 1.0, 1, opt);
  opt.stretch_std = 0;
  const auto plain0 = rfid::localise(m, reads0, cmd, 1.0, 1, opt);
  EXPECT_NEAR(est0.stats.stretch, 0.0, 0.002);
  EXPECT_LT(mae_of(est0), mae_of(plain0) + 0.001);
}

// The training runs covered the robot only up to 3.5 m (every channel's support ends there); the
// run goes on to 4 m. Beyond the coverage the reads say nothing (neither "the tag is not heard
// here", the outside-support penalty, which would pin the filter at 3.5 m): the motion carries on.
TEST(Pf, BeyondTheTrainingCoverageTheMotionCarriesOn) {
  class Covered : public ToyModel {
   public:
    std::pair<double, double> support_m(int c) const override { return {tag(c) - 3, std::min(tag(c) + 3, 3.5)}; }
    rfid::SignalPrediction predict(int c, double x, double f) const override {
      if (x > 3.5) return {};
      return ToyModel::predict(c, x, f);
    }
  } m;
  double end_x = 0;
  const auto reads = toy_reads(end_x);
  ASSERT_GT(end_x, 3.9);
  const auto res = rfid::localise(m, reads, {{0.0, 0.0}, {0.5, 0.05}}, 1.0, 1, rfid::PfOptions{});
  EXPECT_LT(std::abs(res.poses.back().chainage_m - end_x), 0.02) << res.poses.back().chainage_m;
  EXPECT_GT(res.stats.beyond_coverage, 100);
  // Before 3.5 m the filter is as accurate as with the full model.
  for (const auto& p : res.poses)
    if (p.t_s > 2 && 1 + 0.05 * p.t_s < 3.4) EXPECT_LT(std::abs(p.chainage_m - (1 + 0.05 * p.t_s)), 0.01) << p.t_s;
}

}}  // namespace PIPESCAN_TEST_UNIT
