#pragma once
// The robot's run: commanded speed profile -> true motion (acceleration-limited), pose
// perturbations, and what its odometry logs: the wheel encoder (wheel radius error, slip as
// a random walk, quantised to pulses), the laser distance meter (truth + noise), the
// commanded speed. Deterministic for a given run seed.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/sim/scene.hpp"
#include "pipescan/sim/world.hpp"

namespace pipescan::sim {

// Seeds: every random stream is seeded from (run or geometry seed, purpose, index) so that
// results never depend on call order or thread count.
uint64_t mix64(uint64_t x);
uint64_t derive_seed(uint64_t seed, const std::string& purpose, uint64_t index = 0);

// Signed travel extent [min, max] (m, robot-forward positive) of the commanded plan, which
// does not depend on any seed.
std::pair<double, double> travel_extent_m(const RobotSpec& spec);

class Trajectory {
 public:
  Trajectory(const RobotSpec& spec, uint64_t run_seed);

  double duration_s() const { return duration_s_; }
  int facing() const { return spec_.facing; }

  // Truth at time t (clamped to [0, duration]).
  RobotPose pose(double t_s) const;
  double travel_m(double t_s) const;       // true signed travel (robot-forward positive)
  double chainage_m(double t_s) const;     // of the left IR camera
  double speed_mps(double t_s) const;      // true signed speed
  double slip(double t_s) const;           // slip fraction in effect
  double path_m(double t_s) const;         // path length travelled (sum of |ds|)
  double commanded_mps(double t_s) const;  // what the robot was told
  // What the encoder reports: whole pulses * nominal wheel circumference / pulses_per_rev.
  double encoder_m(double t_s) const;
  double encoder_continuous_m(double t_s) const;  // before quantisation

  // The logs, sampled at the spec's rates over [0, duration].
  std::vector<deploy::OdomSample> encoder_log() const;
  std::vector<deploy::OdomSample> laser_log() const;  // truth + laser_noise_mm
  std::vector<deploy::SpeedCmd> cmd_log() const;
  std::vector<deploy::ImuSample> imu_log() const;  // truth roll/pitch + bias + noise

 private:
  struct Sample {
    double t, s, v, path, enc, slip, cmd;
  };
  Sample at(double t_s) const;
  double wobble(const Wobble& w, int k, double path_m) const;
  double burst_slip(double slip, double chainage_m) const;

  RobotSpec spec_;
  uint64_t seed_;
  double duration_s_ = 0, dt_ = 0.005;
  std::vector<Sample> samples_;
  double phase_[5][2] = {};
};

}  // namespace pipescan::sim
