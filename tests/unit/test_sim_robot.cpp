// pipesim's robot: the commanded plan is followed exactly in distance, the encoder log
// integrates to the true path plus the configured wheel radius error and slip, reverse runs,
// determinism per seed (down to the bytes of odometry/encoder.csv).
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <string>

#include "pipescan/core/log.hpp"
#include "pipescan/sim/pipesim.hpp"
#include "pipescan/sim/robot.hpp"
#include "pipescan/sim/scene.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using namespace pipescan::sim;

namespace {

RobotSpec straight(double speed_mps, double travel_m) {
  RobotSpec r;
  r.segments = {{speed_mps, travel_m, 0}};
  return r;
}

double per_pulse_m(const RobotSpec& r) { return M_PI * r.wheel_diameter_mm * 1e-3 / r.pulses_per_rev; }

}  // namespace

TEST(SimRobot, FollowsThePlanInDistance) {
  RobotSpec r = straight(0.2, 2.0);
  r.start_chainage_m = 0.5;
  Trajectory t(r, 1);
  // Idle 0.5 s, 1 s up to speed (0.1 m), 9 s cruise, 1 s down, idle 0.5 s.
  EXPECT_NEAR(t.duration_s(), 12.0, 0.06);
  EXPECT_NEAR(t.travel_m(t.duration_s()), 2.0, 1e-9);
  EXPECT_NEAR(t.chainage_m(t.duration_s()), 2.5, 1e-9);
  EXPECT_DOUBLE_EQ(t.travel_m(0.3), 0);
  EXPECT_NEAR(t.speed_mps(6.0), 0.2, 1e-9);
  EXPECT_DOUBLE_EQ(t.commanded_mps(0.2), 0);
  EXPECT_DOUBLE_EQ(t.commanded_mps(6.0), 0.2);
  EXPECT_NEAR(t.speed_mps(t.duration_s()), 0, 1e-9);
  auto [lo, hi] = travel_extent_m(r);
  EXPECT_NEAR(lo, 0, 1e-12);
  EXPECT_NEAR(hi, 2.0, 1e-9);
}

TEST(SimRobot, EncoderIsTruthScaledByRadiusErrorAndSlip) {
  RobotSpec r = straight(0.2, 10.0);
  r.wheel_radius_error = 0.02;
  r.slip_mean = 0.01;
  r.slip_sigma = 0;  // constant slip: the encoder is exactly predictable
  Trajectory t(r, 3);
  const double T = t.duration_s();
  const double expected = 10.0 / ((1 + 0.02) * (1 - 0.01));
  EXPECT_NEAR(t.encoder_continuous_m(T), expected, 1e-9);
  EXPECT_NEAR(t.encoder_m(T), expected, per_pulse_m(r));
  // At every sample, the encoder is the integral of the true motion / ((1 + e)(1 - slip)), quantised down to a pulse.
  for (const auto& e : t.encoder_log()) {
    const double cont = t.travel_m(e.t_s) / ((1 + 0.02) * (1 - 0.01));
    EXPECT_LE(e.distance_m, cont + 1e-9);
    EXPECT_GT(e.distance_m, cont - per_pulse_m(r) - 1e-9);
    const double pulses = e.distance_m / per_pulse_m(r);
    EXPECT_NEAR(pulses, std::round(pulses), 1e-6);
  }
}

TEST(SimRobot, DefaultsGiveTheThesisEncoderErrorAfter50m) {
  // Thesis 3.4 (Fig. 3.33): after a 50 m run the encoder-placed profile was 0.817 m behind the
  // laser-meter ground truth. The defaults (rolling radius 2.7 % over nominal, 1 % mean slip with
  // a random walk of 0.5 % over 5 m) give 50 (1 - 1 / (1.027 * 0.99)) = 0.82 m short on average.
  double sum = 0;
  const int runs = 4;
  for (int seed = 1; seed <= runs; ++seed) {
    RobotSpec r = straight(0.2, 50.0);
    Trajectory t(r, uint64_t(seed));
    const double err = t.encoder_m(t.duration_s()) - t.travel_m(t.duration_s());
    EXPECT_NEAR(err, -0.825, 0.4) << "seed " << seed;
    sum += err;
    // The slip wanders but stays near its mean.
    double s_sum = 0;
    int n = 0;
    for (double x = 1; x < t.duration_s(); x += 1) s_sum += t.slip(x), ++n;
    EXPECT_NEAR(s_sum / n, 0.01, 0.006);
  }
  EXPECT_NEAR(sum / runs, -0.825, 0.2);
}

TEST(SimRobot, ReverseRunsAndFacingBackwards) {
  // Facing -1: forward travel decreases the chainage; the encoder still counts forward.
  RobotSpec back = straight(0.2, 1.0);
  back.facing = -1;
  back.start_chainage_m = 5;
  Trajectory tb(back, 1);
  EXPECT_NEAR(tb.chainage_m(tb.duration_s()), 4.0, 1e-9);
  EXPECT_GT(tb.encoder_m(tb.duration_s()), 0.9);
  EXPECT_EQ(tb.pose(1).facing, -1);

  // Reversing: forward 1 m, pause, back 0.6 m. Encoder and cmd are signed.
  RobotSpec r;
  r.start_chainage_m = 2;
  r.segments = {{0.2, 1.0, 0}, {0, 0, 2.0}, {-0.1, 0.6, 0}};
  Trajectory t(r, 2);
  auto [lo, hi] = travel_extent_m(r);
  EXPECT_NEAR(hi, 1.0, 1e-9);
  EXPECT_NEAR(t.travel_m(t.duration_s()), 0.4, 1e-9);
  EXPECT_NEAR(t.chainage_m(t.duration_s()), 2.4, 1e-9);
  const auto enc = t.encoder_log();
  double max_enc = 0;
  for (const auto& e : enc) max_enc = std::max(max_enc, e.distance_m);
  EXPECT_GT(max_enc, 0.95);
  EXPECT_LT(enc.back().distance_m, max_enc - 0.55);
  bool saw_reverse_cmd = false, saw_pause = false;
  for (const auto& c : t.cmd_log()) {
    saw_reverse_cmd |= c.speed_mps == -0.1;
    saw_pause |= c.speed_mps == 0 && c.t_s > 6.7 && c.t_s < 8.3;  // 0.5 s idle + 6 s forward, then 2 s
  }
  EXPECT_TRUE(saw_reverse_cmd);
  EXPECT_TRUE(saw_pause);
  // Time is monotonic in every log.
  for (size_t i = 1; i < enc.size(); ++i) EXPECT_GT(enc[i].t_s, enc[i - 1].t_s);
}

TEST(SimRobot, LaserMeterIsTruthPlusMillimetreNoise) {
  RobotSpec r = straight(0.2, 5.0);
  Trajectory t(r, 5);
  const auto laser = t.laser_log();
  double s = 0, s2 = 0;
  for (const auto& l : laser) {
    const double d = (l.distance_m - t.travel_m(l.t_s)) * 1000;
    s += d;
    s2 += d * d;
  }
  const double n = double(laser.size());
  EXPECT_GT(n, 500);
  EXPECT_NEAR(s / n, 0, 0.15);
  EXPECT_NEAR(std::sqrt(s2 / n), 1.0, 0.1);
}

TEST(SimRobot, PoseWobbleIsBoundedAndSeeded) {
  RobotSpec r = straight(0.2, 5.0);
  Trajectory a(r, 7), b(r, 7), c(r, 8);
  double max_roll = 0, max_yaw = 0;
  bool differs = false;
  for (double x = 0; x < a.duration_s(); x += 0.1) {
    const RobotPose p = a.pose(x), q = b.pose(x), o = c.pose(x);
    EXPECT_EQ(p.roll_deg, q.roll_deg);
    EXPECT_EQ(p.lateral_x_mm, q.lateral_x_mm);
    differs |= p.roll_deg != o.roll_deg;
    max_roll = std::max(max_roll, std::abs(p.roll_deg));
    max_yaw = std::max(max_yaw, std::abs(p.yaw_deg));
  }
  EXPECT_TRUE(differs);
  EXPECT_LE(max_roll, 1.35 * r.roll_deg.amp + 1e-9);
  EXPECT_LE(max_yaw, 1.35 * r.yaw_deg.amp + 1e-9);
  EXPECT_GT(max_roll, 0.3 * r.roll_deg.amp);
}

TEST(SimRobot, SameSeedSameEncoderBytes) {
  test::TempDir dir;
  const std::string scene = dir.file("s.yml");
  test::write_file(scene,
                   "%YAML:1.0\n"
                   "deployment:\n  pipe_id: \"D-1\"\n  stage: \"lab\"\n"
                   "pipe:\n  nominal_diameter_mm: 445\n  length_m: 3\n"
                   "robot:\n  speed_mps: 0.3\n  travel_m: 2.5\n"
                   "cameras:\n  frames: 0\n"
                   "rfid:\n  tags: { spacing_m: 1, stray_count: 1 }\n");
  PipesimOptions opt;
  opt.seed = 11;
  log::set_level(log::Level::Quiet);
  run_pipesim(scene, dir.file("a"), opt);
  run_pipesim(scene, dir.file("b"), opt);
  opt.seed = 12;
  run_pipesim(scene, dir.file("c"), opt);
  log::set_level(log::Level::Normal);
  for (const char* f : {"odometry/encoder.csv", "odometry/laser.csv", "odometry/cmd.csv", "rfid/reads.csv",
                        "rfid/tags.csv", "truth/pose.csv"})
    EXPECT_EQ(test::read_file(dir.file("a/") + f), test::read_file(dir.file("b/") + f)) << f;
  EXPECT_NE(test::read_file(dir.file("a/odometry/encoder.csv")), test::read_file(dir.file("c/odometry/encoder.csv")));
  // The tags belong to the pipe, not to the run: same positions whatever the seed.
  EXPECT_EQ(test::read_file(dir.file("a/rfid/tags.csv")), test::read_file(dir.file("c/rfid/tags.csv")));
}

TEST(SimRobot, SlipBurstMakesTheEncoderOverReadOverItsStretchOnly) {
  RobotSpec r = straight(0.2, 4.0);
  r.start_chainage_m = 1.0;
  r.wheel_radius_error = 0;
  r.slip_mean = 0.01;
  r.slip_sigma = 0;
  RobotSpec b = r;
  b.slip_bursts = {{3.0, 0.4, 0.5}};  // 2.8-3.2 m: the wheels turn twice as far as the ground
  const Trajectory plain(r, 4), burst(b, 4);
  const double T = plain.duration_s();
  ASSERT_NEAR(burst.duration_s(), T, 1e-9);  // the ground follows the plan either way
  // The extra the encoder reads: 0.4 m / (1 - 0.5) - 0.4 m / (1 - 0.01).
  const double extra = 0.4 / 0.5 - 0.4 / 0.99;
  EXPECT_NEAR(burst.encoder_continuous_m(T) - plain.encoder_continuous_m(T), extra, 1e-3);
  double in_burst = 0, before = 1;
  for (double t = 0; t < T; t += 0.05) {
    const double c = burst.chainage_m(t);
    if (std::abs(c - 3.0) < 0.19) in_burst = std::max(in_burst, burst.slip(t));
    if (c < 2.7) {
      before = std::min(before, 1 - std::abs(burst.encoder_continuous_m(t) - plain.encoder_continuous_m(t)));
      EXPECT_NEAR(burst.slip(t), 0.01, 1e-9) << t;
    }
  }
  EXPECT_NEAR(in_burst, 0.5, 1e-9);
  EXPECT_NEAR(before, 1, 1e-12) << "the burst changed the encoder before its stretch";
}

}}  // namespace PIPESCAN_TEST_UNIT
