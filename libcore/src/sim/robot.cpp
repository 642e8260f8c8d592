// The robot's run (see sim/robot.hpp). The motion is integrated at 1 ms and stored every
// 5 ms; queries interpolate linearly between stored samples.
#include "pipescan/sim/robot.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include "pipescan/core/math.hpp"

namespace pipescan::sim {

uint64_t mix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

uint64_t derive_seed(uint64_t seed, const std::string& purpose, uint64_t index) {
  uint64_t h = 0xcbf29ce484222325ull;  // FNV-1a of the purpose
  for (unsigned char c : purpose) h = (h ^ c) * 0x100000001b3ull;
  return mix64(mix64(seed ^ h) + index * 0x9E3779B97F4A7C15ull);
}

namespace {

constexpr double kStepS = 0.001;

// Steps the commanded plan: idle, the segments (braking ahead of each segment end so the
// robot arrives at the segment's distance at the next segment's speed), idle while stopping.
class Plan {
 public:
  explicit Plan(const RobotSpec& spec) : spec_(spec) {}
  bool done() const { return phase_ == Phase::Done; }

  // Advances by dt; returns the signed displacement, sets the commanded speed.
  double step(double dt, double& cmd) {
    const double a = spec_.accel_mps2;
    double target = 0;
    cmd = 0;
    bool finish_seg = false;
    double limit = -1;  // |displacement| allowed in this step (distance segments)
    switch (phase_) {
      case Phase::IdleStart:
        clock_ += dt;
        if (clock_ >= spec_.idle_start_s - 1e-12) {
          phase_ = spec_.segments.empty() ? Phase::IdleEnd : Phase::Move;
          clock_ = 0;
        }
        return 0;
      case Phase::Move: {
        const SpeedSegment& s = spec_.segments[seg_];
        cmd = s.speed_mps;
        const double sign = s.speed_mps > 0 ? 1 : s.speed_mps < 0 ? -1 : 0;
        if (s.distance_m > 0) {
          double v_next = 0;
          if (seg_ + 1 < spec_.segments.size() && spec_.segments[seg_ + 1].speed_mps * s.speed_mps > 0)
            v_next = std::abs(spec_.segments[seg_ + 1].speed_mps);
          const double r = s.distance_m - progress_;
          target = sign * std::min(std::abs(s.speed_mps), std::sqrt(v_next * v_next + 2 * a * r));
          limit = r;
        } else {
          target = s.speed_mps;
          progress_ += dt;
          if (progress_ >= s.duration_s - 1e-12) finish_seg = true;
        }
        break;
      }
      case Phase::IdleEnd:
        break;
      case Phase::Done:
        return 0;
    }
    const double dv = std::clamp(target - v_, -a * dt, a * dt);
    const double v1 = v_ + dv;
    double ds = 0.5 * (v_ + v1) * dt;
    v_ = v1;
    if (phase_ == Phase::Move) {
      if (limit >= 0) {
        if (std::abs(ds) >= limit) {
          ds = ds < 0 ? -limit : limit;
          finish_seg = true;
        } else {
          progress_ += std::abs(ds);
        }
      }
      if (finish_seg) {
        // Arrive at the next segment's speed: the braking curve ends there, and the step's
        // residual (at most a * dt) must not carry the robot past a stop.
        if (limit >= 0) {
          double v_next = 0;
          const SpeedSegment& s = spec_.segments[seg_];
          if (seg_ + 1 < spec_.segments.size() && spec_.segments[seg_ + 1].speed_mps * s.speed_mps > 0)
            v_next = std::abs(spec_.segments[seg_ + 1].speed_mps);
          v_ = std::copysign(std::min(std::abs(v_), v_next), v_);
        }
        progress_ = 0;
        if (++seg_ >= spec_.segments.size()) {
          phase_ = Phase::IdleEnd;
          clock_ = 0;
        }
      }
    } else if (phase_ == Phase::IdleEnd) {
      clock_ += dt;
      if (std::abs(v_) < 1e-12 && clock_ >= spec_.idle_end_s - 1e-12) phase_ = Phase::Done;
    }
    return ds;
  }
  double speed() const { return v_; }

 private:
  enum class Phase { IdleStart, Move, IdleEnd, Done };
  const RobotSpec& spec_;
  Phase phase_ = Phase::IdleStart;
  size_t seg_ = 0;
  double progress_ = 0, clock_ = 0, v_ = 0;
};

constexpr long kMaxSteps = 200L * 1000 * 3600;  // 200 h of robot time: a plan that never ends

}  // namespace

std::pair<double, double> travel_extent_m(const RobotSpec& spec) {
  Plan plan(spec);
  double s = 0, lo = 0, hi = 0, cmd;
  for (long i = 0; !plan.done() && i < kMaxSteps; ++i) {
    s += plan.step(kStepS, cmd);
    lo = std::min(lo, s);
    hi = std::max(hi, s);
  }
  return {lo, hi};
}

// The slip at a chainage: the walk's, or a burst's where one covers it (the larger).
double Trajectory::burst_slip(double slip, double chainage_m) const {
  for (const SlipBurst& b : spec_.slip_bursts)
    if (std::abs(chainage_m - b.chainage_m) <= b.length_m / 2) slip = std::max(slip, b.slip);
  return slip;
}

Trajectory::Trajectory(const RobotSpec& spec, uint64_t run_seed) : spec_(spec), seed_(run_seed) {
  std::mt19937_64 rng(derive_seed(run_seed, "slip"));
  std::normal_distribution<double> normal(0, 1);
  std::uniform_real_distribution<double> uni(0, 2 * kPi);
  std::mt19937_64 prng(derive_seed(run_seed, "wobble"));
  for (auto& p : phase_) {
    p[0] = uni(prng);
    p[1] = uni(prng);
  }

  const double r_factor = 1.0 + spec_.wheel_radius_error;
  const double L = spec_.slip_length_m;
  double slip = std::clamp(spec_.slip_mean + spec_.slip_sigma * normal(rng), 0.0, 0.9);
  Plan plan(spec_);
  double s = 0, path = 0, enc = 0, cmd = 0;
  const int store_every = int(std::lround(dt_ / kStepS));
  samples_.push_back({0, 0, 0, 0, 0, slip, 0});
  double stored_slip = slip;
  long i = 0;
  // Step until the plan is done and then on to the next stored sample (the robot stands still).
  while ((!plan.done() || i % store_every != 0) && i < kMaxSteps) {
    const double ds = plan.step(kStepS, cmd);
    ++i;
    if (ds != 0) {
      const double ads = std::abs(ds);
      // Ornstein-Uhlenbeck random walk in path length: stationary std slip_sigma, correlation length L.
      slip += -(slip - spec_.slip_mean) * ads / L + spec_.slip_sigma * std::sqrt(2 * ads / L) * normal(rng);
      slip = std::clamp(slip, 0.0, 0.9);
      // Bursts raise the slip where the camera is (the walk goes on beneath them).
      const double slip_here = burst_slip(slip, spec_.start_chainage_m + spec_.facing * s);
      if (spec_.wheel_speed_control) {
        // The plan runs at the wheel: the ground gets the wheel's travel times r_true (1 - slip).
        const double g = ds * r_factor * (1.0 - slip_here);
        s += g;
        path += std::abs(g);
        enc += ds;
      } else {
        s += ds;
        path += ads;
        // The wheel turns ds / (r_true (1 - slip)); the encoder converts turns with the nominal radius.
        enc += ds / (r_factor * (1.0 - slip_here));
      }
      stored_slip = slip_here;
    }
    if (i % store_every == 0)
      samples_.push_back({double(samples_.size()) * dt_, s, plan.speed(), path, enc, stored_slip, cmd});
  }
  duration_s_ = double(samples_.size() - 1) * dt_;
  Sample pad = samples_.back();  // so that at() can always interpolate
  pad.t += dt_;
  samples_.push_back(pad);
}

Trajectory::Sample Trajectory::at(double t_s) const {
  t_s = std::clamp(t_s, 0.0, duration_s_);
  const double x = t_s / dt_;
  size_t k = size_t(std::floor(x));
  if (k + 1 >= samples_.size()) k = samples_.size() - 2;
  const double f = x - double(k);
  const Sample& a = samples_[k];
  const Sample& b = samples_[k + 1];
  auto lerp = [f](double p, double q) { return p + (q - p) * f; };
  return {t_s, lerp(a.s, b.s), lerp(a.v, b.v), lerp(a.path, b.path), lerp(a.enc, b.enc), lerp(a.slip, b.slip),
          f < 1 ? a.cmd : b.cmd};
}

double Trajectory::wobble(const Wobble& w, int k, double path_m) const {
  if (w.amp == 0) return w.mean;
  const double p = 2 * kPi * path_m / w.period_m;
  return w.mean + w.amp * (std::sin(p + phase_[k][0]) + 0.35 * std::sin(p / 0.29 + phase_[k][1]));
}

RobotPose Trajectory::pose(double t_s) const {
  const Sample s = at(t_s);
  RobotPose p;
  p.t_s = t_s;
  p.chainage_m = spec_.start_chainage_m + spec_.facing * s.s;
  p.lateral_x_mm = wobble(spec_.lateral_x_mm, 0, s.path);
  p.lateral_y_mm = wobble(spec_.lateral_y_mm, 1, s.path);
  p.yaw_deg = wobble(spec_.yaw_deg, 2, s.path);
  p.pitch_deg = wobble(spec_.pitch_deg, 3, s.path);
  p.roll_deg = wobble(spec_.roll_deg, 4, s.path);
  p.facing = spec_.facing;
  return p;
}

double Trajectory::travel_m(double t_s) const { return at(t_s).s; }
double Trajectory::chainage_m(double t_s) const { return spec_.start_chainage_m + spec_.facing * at(t_s).s; }
double Trajectory::speed_mps(double t_s) const { return at(t_s).v; }
double Trajectory::slip(double t_s) const { return at(t_s).slip; }
double Trajectory::path_m(double t_s) const { return at(t_s).path; }
double Trajectory::commanded_mps(double t_s) const { return at(t_s).cmd; }
double Trajectory::encoder_continuous_m(double t_s) const { return at(t_s).enc; }

double Trajectory::encoder_m(double t_s) const {
  const double per_pulse = kPi * spec_.wheel_diameter_mm * 1e-3 / spec_.pulses_per_rev;
  return std::floor(at(t_s).enc / per_pulse) * per_pulse;
}

namespace {
template <class F>
void sample_at_rate(double duration_s, double rate_hz, F&& f) {
  const long n = long(std::floor(duration_s * rate_hz + 1e-9)) + 1;
  for (long k = 0; k < n; ++k) f(std::round(double(k) / rate_hz * 1e6) / 1e6);
}
}  // namespace

std::vector<deploy::OdomSample> Trajectory::encoder_log() const {
  std::vector<deploy::OdomSample> out;
  sample_at_rate(duration_s_, spec_.encoder_rate_hz, [&](double t) { out.push_back({t, encoder_m(t)}); });
  return out;
}

std::vector<deploy::OdomSample> Trajectory::laser_log() const {
  std::vector<deploy::OdomSample> out;
  std::mt19937_64 rng(derive_seed(seed_, "laser-meter"));
  std::normal_distribution<double> noise(0, spec_.laser_noise_mm * 1e-3);
  sample_at_rate(duration_s_, spec_.laser_rate_hz, [&](double t) {
    const double d = travel_m(t) + noise(rng);
    out.push_back({t, std::round(d * 1e4) / 1e4});  // the meter reports 0.1 mm
  });
  return out;
}

std::vector<deploy::ImuSample> Trajectory::imu_log() const {
  std::vector<deploy::ImuSample> out;
  std::mt19937_64 rng(derive_seed(seed_, "imu"));
  std::normal_distribution<double> bias(0, spec_.imu_bias_deg), noise(0, spec_.imu_noise_deg);
  const double b_roll = spec_.imu_bias_deg > 0 ? bias(rng) : 0, b_pitch = spec_.imu_bias_deg > 0 ? bias(rng) : 0;
  sample_at_rate(duration_s_, spec_.imu_rate_hz, [&](double t) {
    const RobotPose p = pose(t);
    const double nr = spec_.imu_noise_deg > 0 ? noise(rng) : 0, np = spec_.imu_noise_deg > 0 ? noise(rng) : 0;
    out.push_back({t, std::round((p.roll_deg + b_roll + nr) * 1e3) / 1e3, std::round((p.pitch_deg + b_pitch + np) * 1e3) / 1e3});
  });
  return out;
}

std::vector<deploy::SpeedCmd> Trajectory::cmd_log() const {
  std::vector<deploy::SpeedCmd> out;
  sample_at_rate(duration_s_, spec_.cmd_rate_hz, [&](double t) { out.push_back({t, commanded_mps(t)}); });
  return out;
}

}  // namespace pipescan::sim
