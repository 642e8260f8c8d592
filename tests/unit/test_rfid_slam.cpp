// rfidslam's solver on synthetic signals: an analytic signature per (tag, antenna) that the
// field run reproduces up to noise, so the numbers test the graph and the NCC front end.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pipescan/core/error.hpp"
#include "pipescan/rfid/slam.hpp"
#include "pipescan/rfid/rfidslam.hpp"
#include "pipescan/rfid/slam_lab_model.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using namespace pipescan::rfid;

namespace {

std::string epc_of(int i) {
  char b[32];
  std::snprintf(b, sizeof b, "E2000000000000000000%04d", i);
  return b;
}

// Ripple that differs per channel; read out to +-4 m of the tag.
double signature_dbm(int tag, int antenna, double o) {
  const double p = 1.7 * tag + 2.9 * antenna;
  return -52 + 6 * std::sin(2 * M_PI * o / 0.83 + p) + 4 * std::sin(2 * M_PI * o / 0.37 + 2.3 * p) - 4 * std::abs(o);
}
constexpr double kReach = 4.0;

// A carrier-aware phase like the simulator's: it advances 2 kappa k(f) per metre of distance from
// the tag (turning at the tag) plus a per-channel constant; wraps every ~16 cm.
double phase_rad(int tag, int antenna, double o, double freq_khz) {
  const double k = 2 * M_PI * freq_khz * 1e3 / 299792458.0;
  const double v = 2 * 1.0 * k * std::abs(o) + 0.9 * tag + 2.1 * antenna;
  return v - 2 * M_PI * std::floor(v / (2 * M_PI));
}

class SynthModel : public SignalModel {
 public:
  SynthModel(int tags, int first = 0, bool phase = false) : n_(tags), first_(first), phase_(phase) {}
  int channel(const std::string& epc, int antenna) const override {
    const int i = std::stoi(epc.substr(20));
    if (i < first_ || i >= first_ + n_ || antenna < 1 || antenna > 2) return -1;
    return 2 * (i - first_) + antenna - 1;
  }
  int channel_count() const override { return 2 * n_; }
  std::string channel_epc(int c) const override { return epc_of(first_ + c / 2); }
  int channel_antenna(int c) const override { return c % 2 + 1; }
  double lab_tag(int c) const { return 100.0 + 10.0 * (c / 2); }  // the lab's own layout
  std::pair<double, double> support_m(int c) const override { return {lab_tag(c) - kReach, lab_tag(c) + kReach}; }
  double tag_chainage_m(int c) const override { return lab_tag(c); }
  SignalPrediction predict(int c, double x, double f) const override {
    SignalPrediction p;
    if (x < lab_tag(c) - kReach || x > lab_tag(c) + kReach) return p;
    p.in_support = true;
    p.rssi_mean_dbm = signature_dbm(first_ + c / 2, c % 2 + 1, x - lab_tag(c));
    p.rssi_var_db2 = 1;
    if (phase_ && f > 0) {
      p.has_phase = true;
      p.phase_mean_rad = phase_rad(first_ + c / 2, c % 2 + 1, x - lab_tag(c), f);
      p.phase_var_rad2 = 0.02;
    }
    return p;
  }

 private:
  int n_, first_;
  bool phase_;
};

struct Field {
  SlamInput in;
  std::vector<double> tag_true;
  std::vector<double> t_truth, x_truth;
  double truth_at(double t) const {
    size_t i = size_t(std::clamp(t / 0.05, 0.0, double(t_truth.size() - 1)));
    return x_truth[i];
  }
};

// A robot at `speed` (signed, m/s) from `start` for `seconds`, its ground speed 2 % off the
// command; `tags` tags 1 m apart from `first_tag_m` placed up to 8 cm off plan; reads at 10 Hz
// per channel in reach; no reads between `gap_lo` and `gap_hi` (chainage).
// rssi_bias_m: each tag's RSSI pattern is shifted by up to this much against the model (the
// lab-to-field change of a tag's mounting); phase_stretch: the field's phase pattern is the
// model's at offset o * stretch, with 0.15 rad noise and a carrier hopping over 50 channels.
Field make_field(double start, double speed, double seconds, int tags, double first_tag_m, int direction = 1,
                 double gap_lo = 1e9, double gap_hi = -1e9, double rssi_bias_m = 0, double phase_stretch = 1) {
  Field f;
  f.in.meta.start_chainage_m = start;
  f.in.meta.direction = direction;
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-0.08, 0.08);
  std::normal_distribution<double> n(0, 0.7);
  std::vector<double> bias;
  for (int i = 0; i < tags; ++i) {
    f.tag_true.push_back(first_tag_m + i + u(rng));
    f.in.tag_priors.push_back({epc_of(i), first_tag_m + i, 0.05});
  }
  std::mt19937_64 rng2(7);  // its own stream: the other tests' fields stay as they were
  for (int i = 0; i < tags; ++i) bias.push_back(rssi_bias_m * u(rng2) / 0.08);
  std::normal_distribution<double> pn(0, 0.15);
  std::uniform_int_distribution<int> hop(0, 49);
  const double idle = 1.0;
  for (double t = 0; t <= seconds + 2 * idle + 1e-9; t += 0.1)
    f.in.cmd.push_back({t, (t >= idle && t < idle + seconds) ? speed : 0.0});
  double travel = 0;
  for (double t = 0; t <= seconds + 2 * idle + 1e-9; t += 0.05) {
    f.t_truth.push_back(t);
    f.x_truth.push_back(start + direction * travel);
    if (t >= idle && t < idle + seconds) travel += 1.02 * speed * 0.05;
  }
  for (double t = 0; t <= seconds + 2 * idle; t += 0.05) {
    const double x = f.truth_at(t);
    if (x > gap_lo && x < gap_hi) continue;
    for (int i = 0; i < tags; ++i)
      for (int a = 1; a <= 2; ++a) {
        if ((int(std::lround(t / 0.05)) + a) % 2) continue;  // antennas alternate: 10 Hz each
        const double o = direction * (x - f.tag_true[size_t(i)]);
        if (std::abs(o) > kReach - 0.05) continue;
        const double r = std::round((signature_dbm(i, a, o + bias[size_t(i)]) + n(rng)) * 2) / 2;
        const double fk = 902750.0 + 500.0 * hop(rng2);
        double ph = phase_rad(i, a, o * phase_stretch, fk) + pn(rng2);
        ph -= 2 * M_PI * std::floor(ph / (2 * M_PI));
        f.in.reads.push_back({t, epc_of(i), a, r, ph, fk});
      }
  }
  return f;
}

struct Err {
  double traj_mae = 0, tag_mae = 0;
  size_t tags = 0;
};
Err errors(const Field& f, const SlamResult& r) {
  Err e;
  for (const auto& p : r.poses) e.traj_mae += std::abs(p.chainage_m - f.truth_at(p.t_s));
  e.traj_mae /= double(r.poses.size());
  for (const auto& t : r.tags) e.tag_mae += std::abs(t.chainage_m - f.tag_true[size_t(std::stoi(t.epc.substr(20)))]);
  e.tags = r.tags.size();
  if (e.tags) e.tag_mae /= double(e.tags);
  return e;
}

SlamOptions fast() {
  SlamOptions o;
  o.threads = 1;
  return o;
}

}  // namespace

TEST(RfidSlam, RecoversTrajectoryAndTagsForward) {
  const Field f = make_field(0.2, 0.1, 150, 16, 1.0);
  const SlamResult r = run_slam(f.in, SynthModel(16), fast());
  const Err e = errors(f, r);
  std::printf("forward: trajectory MAE %.2f mm, tags %.2f mm (%zu), %zu matches\n", e.traj_mae * 1e3, e.tag_mae * 1e3,
              e.tags, size_t(r.summary["matches"]));
  EXPECT_EQ(e.tags, 16u);
  EXPECT_LT(e.traj_mae, 0.012);
  EXPECT_LT(e.tag_mae, 0.008);
  double bias = 0;
  for (const auto& p : r.poses) bias += (p.chainage_m - f.truth_at(p.t_s)) / double(r.poses.size());
  std::printf("forward: mean error %.2f mm\n", bias * 1e3);
  // Encoder-like dead reckoning from cmd is 2 % off: ~15 cm at the end.
  EXPECT_GT(std::abs(f.in.meta.start_chainage_m + 0.1 * 150 - f.x_truth.back()), 0.2);
  for (const auto& p : r.poses) EXPECT_GT(p.std_m, 0);
}

// Each tag's RSSI pattern moved by up to 6 cm (as a tag's mounting does between lab and field):
// RSSI matching takes the shift into the tag; the phase rounds (per-tag wrap alignment, then
// per-window phase matches) put every tag on the trajectory to millimetres, through a 0.2 %
// pattern stretch. The map's absolute scale then rests on the tag priors (16 tags over 15 m,
// 5 cm each: +-0.3 %), so the test measures each tag against the trajectory where the robot
// passes it.
TEST(RfidSlam, PhaseRoundsRemoveRssiPatternShifts) {
  const Field f = make_field(0.2, 0.1, 150, 16, 1.0, 1, 1e9, -1e9, 0.06, 1.002);
  auto relative = [&](const SlamResult& r) {  // mean |tag error - trajectory error where the robot passes it|
    double s = 0;
    for (const auto& t : r.tags) {
      const double tt = f.tag_true[size_t(std::stoi(t.epc.substr(20)))];
      double best = 1e9, traj_err = 0;
      for (const auto& p : r.poses)
        if (std::abs(f.truth_at(p.t_s) - tt) < best) best = std::abs(f.truth_at(p.t_s) - tt), traj_err = p.chainage_m - f.truth_at(p.t_s);
      s += std::abs(t.chainage_m - tt - traj_err);
    }
    return s / double(r.tags.size());
  };
  SlamOptions rssi = fast();
  rssi.phase_iterations = 0;
  const SlamResult r0 = run_slam(f.in, SynthModel(16, 0, true), rssi);
  const SlamResult r = run_slam(f.in, SynthModel(16, 0, true), fast());
  const Err er = errors(f, r0), ep = errors(f, r);
  std::printf("RSSI only: tags %.2f mm, against the trajectory %.2f mm; with phase: %.2f mm, %.2f mm (%zu tags), "
              "trajectory %.2f mm, stretch %.5f\n",
              er.tag_mae * 1e3, relative(r0) * 1e3, ep.tag_mae * 1e3, relative(r) * 1e3, ep.tags, ep.traj_mae * 1e3,
              r.summary["signature_stretch"].get<double>());
  EXPECT_EQ(r.summary["phase_rounds"].get<int>(), 2);
  EXPECT_EQ(r0.summary["phase_rounds"].get<int>(), 0);
  EXPECT_GT(relative(r0), 0.015);
  EXPECT_EQ(ep.tags, 16u);
  EXPECT_LT(relative(r), 0.006);
  EXPECT_LT(ep.tag_mae, 0.6 * er.tag_mae);
  EXPECT_NEAR(r.summary["signature_stretch"].get<double>() / r.summary["odometry_scale_mean"].get<double>(),
              1 / 1.002 / 1.02, 0.003);
  for (const auto& t : r.tags)  // no tag on a neighbouring wrap (~16 cm)
    EXPECT_LT(std::abs(t.chainage_m - f.tag_true[size_t(std::stoi(t.epc.substr(20)))]), 0.03) << t.epc;
}

// The phase rounds when reversing and with direction -1 (robot-frame offsets throughout).
TEST(RfidSlam, PhaseRoundsReversingAndDirectionMinus1) {
  for (const auto& [speed, direction] : {std::pair{-0.1, 1}, std::pair{0.1, -1}}) {
    const Field f = make_field(17.0, speed, 150, 16, 1.0, direction, 1e9, -1e9, 0.06, 1.0);
    const SlamResult r = run_slam(f.in, SynthModel(16, 0, true), fast());
    const Err e = errors(f, r);
    std::printf("phase, speed %+.1f direction %+d: trajectory %.2f mm, tags %.2f mm (%zu)\n", speed, direction,
                e.traj_mae * 1e3, e.tag_mae * 1e3, e.tags);
    EXPECT_EQ(r.summary["phase_rounds"].get<int>(), 2);
    EXPECT_EQ(e.tags, 16u);
    EXPECT_LT(e.tag_mae, 0.006);
    EXPECT_LT(e.traj_mae, 0.006);
  }
}

TEST(RfidSlam, DrivesBackwardAndFacesEitherWay) {
  {  // reversing (negative speed) from the far end
    const Field f = make_field(17.0, -0.1, 150, 16, 1.0);
    const Err e = errors(f, run_slam(f.in, SynthModel(16), fast()));
    std::printf("reversing: trajectory MAE %.2f mm, tags %.2f mm\n", e.traj_mae * 1e3, e.tag_mae * 1e3);
    EXPECT_LT(e.traj_mae, 0.006);
    EXPECT_LT(e.tag_mae, 0.006);
  }
  {  // deployment direction -1 (chainage decreasing with distance)
    const Field f = make_field(17.0, 0.1, 150, 16, 1.0, -1);
    const Err e = errors(f, run_slam(f.in, SynthModel(16), fast()));
    std::printf("direction -1: trajectory MAE %.2f mm, tags %.2f mm\n", e.traj_mae * 1e3, e.tag_mae * 1e3);
    EXPECT_LT(e.traj_mae, 0.006);
    EXPECT_LT(e.tag_mae, 0.006);
  }
}

TEST(RfidSlam, RobustLossAgainstFalseMatches) {
  const Field f = make_field(0.2, 0.1, 150, 16, 1.0);
  SlamOptions o = fast();
  o.false_matches = 150;
  o.max_outlier_frac = 1;
  const Err robust = errors(f, run_slam(f.in, SynthModel(16), o));
  o.loss = "none";
  const Err plain = errors(f, run_slam(f.in, SynthModel(16), o));
  std::printf("150 false matches: cauchy %.2f mm, no robust loss %.2f mm\n", robust.traj_mae * 1e3, plain.traj_mae * 1e3);
  EXPECT_LT(robust.traj_mae, 0.012);
  EXPECT_GT(plain.traj_mae, 3 * robust.traj_mae);
}

TEST(RfidSlam, ModelMissingSomeTagsAndNone) {
  const Field f = make_field(0.2, 0.1, 150, 16, 1.0);
  const SlamResult r = run_slam(f.in, SynthModel(8), fast());  // the lab saw tags 0..7 only
  const Err e = errors(f, r);
  EXPECT_EQ(e.tags, 8u);
  EXPECT_EQ(r.summary["epcs_not_in_model"].get<size_t>(), 8u);
  EXPECT_LT(e.tag_mae, 0.01);
  EXPECT_FALSE(r.summary["gaps"].empty());  // the second half has no model: odometry only, reported
  try {
    run_slam(f.in, SynthModel(8, 100), fast());
    FAIL() << "a lab model of other tags must be an error";
  } catch (const DataError& ex) {
    EXPECT_NE(std::string(ex.what()).find("none of the 16 EPCs"), std::string::npos) << ex.what();
  }
}

TEST(RfidSlam, NoReadsForSeveralMetres) {
  Field f = make_field(0.2, 0.1, 150, 16, 1.0, 1, 6.0, 12.0);
  // A surveyed map (5 mm) so that the std shows the gap rather than the map's absolute place.
  for (size_t i = 0; i < f.tag_true.size(); ++i) f.in.tag_priors[i] = {epc_of(int(i)), f.tag_true[i], 0.005};
  const SlamResult r = run_slam(f.in, SynthModel(16), fast());
  const Err e = errors(f, r);
  std::printf("6 m without reads: trajectory MAE %.2f mm, %zu gaps\n", e.traj_mae * 1e3, r.summary["gaps"].size());
  ASSERT_FALSE(r.summary["gaps"].empty());
  double std_gap = 0, std_else = 1e9;
  for (const auto& p : r.poses) {
    const double x = f.truth_at(p.t_s);
    if (std::abs(x - 9.0) < 0.2) std_gap = std::max(std_gap, p.std_m);
    if (std::abs(x - 3.0) < 0.2) std_else = std::min(std_else, p.std_m);
  }
  std::printf("std in the gap %.1f mm, elsewhere %.1f mm\n", std_gap * 1e3, std_else * 1e3);
  EXPECT_GT(std_gap, 1.5 * std_else);  // the gap is bridged by odometry and says so
  EXPECT_LT(e.traj_mae, 0.03);
}

TEST(RfidSlam, SingleTag) {
  const Field f = make_field(0.2, 0.1, 60, 1, 3.0);
  const SlamResult r = run_slam(f.in, SynthModel(1), fast());
  const Err e = errors(f, r);
  ASSERT_EQ(e.tags, 1u);
  // One tag fixes the trajectory relative to itself; its absolute place is its prior's (5 cm), and
  // the std says so.
  const double tag = r.tags[0].chainage_m, tag_true = f.tag_true[0];
  EXPECT_LT(std::abs(tag - tag_true), 3 * 0.05);
  EXPECT_GT(r.tags[0].std_m, 0.02);
  for (const auto& p : r.poses)
    if (std::abs(f.truth_at(p.t_s) - 3.0) < 2.0) {
      EXPECT_NEAR(p.chainage_m - tag, f.truth_at(p.t_s) - tag_true, 0.01);
      EXPECT_GT(p.std_m, 0.02);
    }
}

TEST(RfidSlam, TagPriorFileErrors) {
  test::TempDir d;
  test::write_file(d.file("a.csv"), "epc,chainage_m,std_m\nE1,1.0,0.01\nE2,2.0,0\n");
  const auto p = read_tag_priors(d.file("a.csv"), 0.07);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_DOUBLE_EQ(p[0].std_m, 0.01);
  EXPECT_DOUBLE_EQ(p[1].std_m, 0.07);
  test::write_file(d.file("b.csv"), "epc,chainage_m\nE1,1.0\nE1,2.0\n");
  EXPECT_THROW(read_tag_priors(d.file("b.csv"), 0.07), DataError);
  test::write_file(d.file("c.csv"), "epc,chainage_m,std_m\nE1,1.0,-1\n");
  EXPECT_THROW(read_tag_priors(d.file("c.csv"), 0.07), DataError);
}

}}  // namespace PIPESCAN_TEST_UNIT
