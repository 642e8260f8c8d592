// The RFID particle filter over chainage (rfid/pf.hpp, docs/rfid-localisation.md).
#include "pipescan/rfid/pf.hpp"
#include "pipescan/core/math.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <functional>
#include <memory>
#include <mutex>
#include <limits>
#include <chrono>
#include <thread>
#include <tuple>

#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/deploy/plausibility.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/core/threads.hpp"

namespace pipescan::rfid {

namespace {
// cmd motion: each particle's deviation from the commanded speed relaxes to 0 with this time
// constant (an Ornstein-Uhlenbeck walk), so without reads the filter falls back on the command.
constexpr double kCmdDeviationTauS = 10;

// Counter-based randomness: every number is a hash of (seed, step, particle, purpose), so any
// split of the particle loop over threads gives the same bytes.
uint64_t hash3(uint64_t a, uint64_t b, uint64_t c) { return splitmix64(splitmix64(splitmix64(a) ^ b) ^ c); }
double uniform01(uint64_t h) { return (double(h >> 11) + 0.5) * 0x1.0p-53; }
// Two unit normals from one hash: Irwin-Hall sums of four 16-bit uniforms (variance 1/3 each
// sum, rescaled). Tails end at 3.46 sigma, which is harmless for process noise and ~10x
// cheaper than Box-Muller in a loop run 20 million times a second.
inline void two_normals(uint64_t h, double& n1, double& n2) {
  const uint64_t g = splitmix64(h);
  auto sum4 = [](uint64_t v) {
    return double(v & 0xFFFF) + double((v >> 16) & 0xFFFF) + double((v >> 32) & 0xFFFF) + double(v >> 48);
  };
  constexpr double kScale = 1.7320508075688772 / 65536.0;  // sqrt(3) / 2^16
  n1 = (sum4(h) + 2.0) * kScale - 2.0 * 1.7320508075688772;
  n2 = (sum4(g) + 2.0) * kScale - 2.0 * 1.7320508075688772;
}
// Box-Muller for the initial cloud (run once; exact tails).
double normal_bm(uint64_t h) {
  const double u1 = uniform01(h), u2 = uniform01(splitmix64(h));
  return std::sqrt(-2 * std::log(u1)) * std::cos(kTwoPi * u2);
}

// von Mises concentration whose mean resultant length equals the wrapped normal's,
// R = exp(-var/2) (Best and Fisher's approximation of A^-1(R)), and log(2 pi I0(kappa)).
double kappa_of_wrapped_var(double var) {
  const double r = std::exp(-0.5 * var);
  if (r < 0.53) return 2 * r + r * r * r + 5 * r * r * r * r * r / 6;
  if (r < 0.85) return -0.4 + 1.39 * r + 0.43 / (1 - r);
  return 1 / (r * r * r - 4 * r * r + 3 * r);
}
double log_2pi_i0(double k) {
  if (k < 3.75) {  // Abramowitz-Stegun 9.8.1
    const double t = (k / 3.75) * (k / 3.75);
    const double i0 = 1 + t * (3.5156229 + t * (3.0899424 + t * (1.2067492 + t * (0.2659732 + t * (0.0360768 + t * 0.0045813)))));
    return kLog2Pi + std::log(i0);
  }
  // 9.8.2: I0(k) = exp(k) / sqrt(k) * poly(3.75 / k)
  const double t = 3.75 / k;
  const double p = 0.39894228 + t * (0.01328592 + t * (0.00225319 + t * (-0.00157565 + t * (0.00916281 +
                   t * (-0.02057706 + t * (0.02635537 + t * (-0.01647633 + t * 0.00392377)))))));
  return kLog2Pi + k - 0.5 * std::log(k) + std::log(p);
}
// The phase log-likelihood's two variance-dependent terms, kappa(var) and log(2 pi I0(kappa)),
// tabulated on a uniform grid of the variance and interpolated (they are called per particle
// per read); below two grid steps and above the grid they are computed.
struct VonMisesTable {
  static constexpr double kStep = 1.0 / 4096, kMax = 8.0;
  std::vector<double> kappa, lnorm;
  VonMisesTable() {
    const int n = int(kMax / kStep) + 2;
    kappa.resize(size_t(n));
    lnorm.resize(size_t(n));
    for (int i = 0; i < n; ++i) {
      const double v = std::max(i, 1) * kStep;
      kappa[size_t(i)] = kappa_of_wrapped_var(v);
      lnorm[size_t(i)] = log_2pi_i0(kappa[size_t(i)]);
    }
  }
  void lookup(double var, double& k, double& ln) const {
    const double u = var / kStep;
    if (u < 2 || u >= kMax / kStep) {
      k = kappa_of_wrapped_var(std::max(var, 1e-12));
      ln = log_2pi_i0(k);
      return;
    }
    const int i = int(u);
    const double f = u - i;
    k = kappa[size_t(i)] + f * (kappa[size_t(i) + 1] - kappa[size_t(i)]);
    ln = lnorm[size_t(i)] + f * (lnorm[size_t(i) + 1] - lnorm[size_t(i)]);
  }
};
const VonMisesTable& von_mises_table() {
  static const VonMisesTable t;
  return t;
}
// log(x) for x > 0, normal range: exponent by bit manipulation and a degree-8 polynomial of
// log(1 + m) on [sqrt(1/2), sqrt(2)) (relative error < 1e-9); pure arithmetic, so identical on
// every IEEE platform, and ~4x cheaper than libm's in the particle loop.
inline double fast_log(double x) {
  uint64_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  int e = int((bits >> 52) & 0x7FF) - 1023;
  bits = (bits & 0x000FFFFFFFFFFFFFULL) | 0x3FF0000000000000ULL;
  double m;
  std::memcpy(&m, &bits, sizeof m);
  if (m > 1.4142135623730951) {
    m *= 0.5;
    ++e;
  }
  // log(m) = 2 atanh(s), s = (m - 1) / (m + 1), |s| < 0.1716
  const double s = (m - 1) / (m + 1), s2 = s * s;
  const double p = 2 * s * (1 + s2 * (1.0 / 3 + s2 * (1.0 / 5 + s2 * (1.0 / 7 + s2 * (1.0 / 9 + s2 * (1.0 / 11 + s2 * (1.0 / 13)))))));
  return p + e * 0.69314718055994530942;
}

// cos(d) for any finite d: reduced to [-pi, pi], folded to [0, pi/2], Taylor to degree 12
// (error < 1e-8); pure arithmetic like fast_log (a quarter of the particle loop with libm's).
inline double fast_cos(double d) {
  d -= kTwoPi * std::nearbyint(d * (1 / kTwoPi));
  d = std::abs(d);
  double sign = 1;
  if (d > 1.5707963267948966) {
    d = 3.141592653589793 - d;
    sign = -1;
  }
  const double x2 = d * d;
  const double c = 1 + x2 * (-1.0 / 2 + x2 * (1.0 / 24 + x2 * (-1.0 / 720 + x2 * (1.0 / 40320 + x2 * (-1.0 / 3628800 + x2 * (1.0 / 479001600))))));
  return sign * c;
}

// Split [0, n) into `threads` fixed contiguous ranges and run f(lo, hi) on each; the work of
// each index does not depend on the split. The helpers are persistent (one set per thread
// count, started on first use): the loops are ~100 us each, far too short to start threads in.
class Pool {
 public:
  explicit Pool(int helpers) {
    for (int w = 0; w < helpers; ++w) threads_.emplace_back([this, w] { loop(w); });
  }
  ~Pool() {
    {
      std::lock_guard<std::mutex> lk(mu_);
      stop_.store(true);
    }
    cv_.notify_all();
    for (auto& t : threads_) t.join();
  }
  // job(w) for w = 0..helpers-1 on the helpers while the caller runs its own share.
  void run(const std::function<void(int)>& job, const std::function<void()>& own) {
    const auto t0 = std::chrono::steady_clock::now();
    {
      std::lock_guard<std::mutex> lk(mu_);
      job_ = &job;
      pending_.store(int(threads_.size()));
      generation_.fetch_add(1);
    }
    cv_.notify_all();
    own();
    const auto t1 = std::chrono::steady_clock::now();
    if (!spin_until([&] { return pending_.load() == 0; })) {
      std::unique_lock<std::mutex> lk(mu_);
      done_cv_.wait(lk, [&] { return pending_.load() == 0; });
    }
    judge(t1 - t0, std::chrono::steady_clock::now() - t1);
  }

  // On a machine with more runnable threads than cores (make -j over many folders, a test
  // suite beside) every loop's join waits for the helpers' next time slice, and the split
  // costs more than it gains. Each loop's wait for the helpers is compared with the caller's
  // own share: when the wait exceeds it several times over in most of the last loops, the
  // loops run on the caller alone, and one in kProbe tries the helpers again. The split of a
  // loop never changes its result, so neither does this.
  bool serial_now() {
    if (!serial_) return false;
    return ++since_probe_ % kProbe != 0;
  }

 private:
  static constexpr int kWindow = 32, kProbe = 256;
  void judge(std::chrono::steady_clock::duration own, std::chrono::steady_clock::duration wait) {
    const bool slow = wait > 4 * own + std::chrono::microseconds(50);
    if (serial_) {  // a probe
      if (!slow) serial_ = false, slow_ = 0, loops_ = 0;
      return;
    }
    slow_ += slow ? 1 : 0;
    if (++loops_ < kWindow) return;
    if (slow_ > kWindow / 2) serial_ = true, since_probe_ = 0;
    slow_ = 0, loops_ = 0;
  }
  // The loops are ~50-200 us apart with a few us of serial work between them: a short spin
  // before sleeping on the condition variable saves the wake-up latency (~5-50 us a time,
  // three loops a read) on free cores; on a busy machine the spin ends and the thread sleeps.
  template <class P>
  static bool spin_until(P&& done) {
    for (int k = 0; k < 4000; ++k) {
      if (done()) return true;
      if (k > 100) std::this_thread::yield();
    }
    return done();
  }
  void loop(int w) {
    uint64_t seen = 0;
    for (;;) {
      const std::function<void(int)>* job;
      if (!spin_until([&] { return stop_.load() || generation_.load() != seen; })) {
        std::unique_lock<std::mutex> lk(mu_);
        cv_.wait(lk, [&] { return stop_.load() || generation_.load() != seen; });
      }
      {
        std::lock_guard<std::mutex> lk(mu_);  // job_ is written under the lock
        if (stop_.load()) return;
        seen = generation_.load();
        job = job_;
      }
      (*job)(w);
      {
        std::lock_guard<std::mutex> lk(mu_);
        if (pending_.fetch_sub(1) == 1) done_cv_.notify_one();
      }
    }
  }
  std::vector<std::thread> threads_;
  std::mutex mu_;
  std::condition_variable cv_, done_cv_;
  const std::function<void(int)>* job_ = nullptr;
  std::atomic<int> pending_{0};
  std::atomic<uint64_t> generation_{0};
  std::atomic<bool> stop_{false};
  bool serial_ = false;  // the caller's state (run, serial_now and judge run on its thread)
  int slow_ = 0, loops_ = 0, since_probe_ = 0;
};

template <class F>
void parallel_ranges(size_t n, int threads, F&& f, size_t min_n = 512) {
  if (threads <= 1 || n < min_n) {
    f(size_t(0), n);
    return;
  }
  thread_local std::unique_ptr<Pool> pool;
  thread_local int pool_threads = 0;
  if (!pool || pool_threads != threads) {
    pool.reset();
    pool = std::make_unique<Pool>(threads - 1);
    pool_threads = threads;
  }
  if (pool->serial_now()) {
    f(size_t(0), n);
    return;
  }
  const size_t per = (n + size_t(threads) - 1) / size_t(threads);
  const std::function<void(int)> job = [&](int w) {
    const size_t lo = std::min(n, per * size_t(w + 1)), hi = std::min(n, lo + per);
    f(lo, hi);
  };
  pool->run(job, [&] { f(size_t(0), std::min(n, per)); });
}

// Loops with reductions run over fixed blocks of kBlock particles, split over the threads by
// whole blocks: each block's partial sums are combined in block order, so the sums (and the
// bytes) do not depend on the thread count, and the exp() and sums of the weights run in
// parallel too. f(block, lo, hi).
constexpr size_t kBlock = 256;
size_t block_count(size_t n) { return (n + kBlock - 1) / kBlock; }
template <class F>
void parallel_blocks(size_t n, int threads, F&& f) {
  if (n < 512) threads = 1;  // as parallel_ranges: too little work to share
  parallel_ranges(
      block_count(n), threads,
      [&](size_t blo, size_t bhi) {
        for (size_t b = blo; b < bhi; ++b) f(b, b * kBlock, std::min(n, (b + 1) * kBlock));
      },
      2);
}
}  // namespace

void PfOptions::validate() const {
  if (motion != "auto" && motion != "cmd" && motion != "encoder" && motion != "cv")
    throw UsageError("--motion: expected auto, cmd, encoder or cv, got '" + motion + "'");
  smooth.validate();
}

// ---------------------------------------------------------------- the filter

ParticleFilter::ParticleFilter(const SignalModel& model, const PfOptions& opt, double start_chainage_m,
                               double speed0_mps, double t0_s, bool cmd_motion)
    : model_(model), opt_(opt), t_s_(t0_s) {
  opt_.validate();
  opt_.threads = core::worker_threads(opt_.threads);
  const size_t n = size_t(std::max(1, opt.particles));
  x_.resize(n);
  v_.resize(n);
  logw_.assign(n, 0.0);
  w_.assign(n, 1.0);
  for (size_t i = 0; i < n; ++i) {
    x_[i] = start_chainage_m + opt.initial_spread_m * normal_bm(hash3(opt.seed, 0x1417, i));
    v_[i] = cmd_motion ? opt.cmd_speed_std_mps * normal_bm(hash3(opt.seed, 0x5EED, i))
                       : speed0_mps + opt.initial_speed_spread_mps * normal_bm(hash3(opt.seed, 0x5EED, i));
  }
  // The training runs' coverage: the span of all channels' supports. A support edge within
  // kCoverageTolM of it is the coverage's, not the tag's reach (docs/rfid-localisation.md#coverage).
  constexpr double kCoverageTolM = 0.05;
  double cov_lo = std::numeric_limits<double>::infinity(), cov_hi = -cov_lo;
  for (int c = 0; c < model.channel_count(); ++c) {
    const auto [lo, hi] = model.support_m(c);
    cov_lo = std::min(cov_lo, lo);
    cov_hi = std::max(cov_hi, hi);
  }
  coverage_edge_.resize(size_t(std::max(0, model.channel_count())));
  for (int c = 0; c < model.channel_count(); ++c) {
    const auto [lo, hi] = model.support_m(c);
    coverage_edge_[size_t(c)] = {lo - cov_lo < kCoverageTolM, cov_hi - hi < kCoverageTolM};
  }
  beyond_.assign(n, 0);
  if (opt.stretch_std > 0) {
    s_.resize(n);
    for (size_t i = 0; i < n; ++i) s_[i] = opt.stretch_std * normal_bm(hash3(opt.seed, 0x57E7, i));
  }
}

// One motion step's constants (eq. 3.1), applied per particle by move(): predict() runs it alone,
// predict_and_update() in the same parallel pass as the read's likelihood (one pass, one
// synchronisation of the threads, not two; the same arithmetic, so the same bytes).
struct ParticleFilter::Motion {
  bool active = false, use_cmd = false, walk_s = false;
  double dt = 0, cmd = 0, sw = 0, sp = 0, relax = 1, sw_cmd = 0, ss = 0;
  uint64_t base = 0, base_s = 0;
  void move(size_t i, std::vector<double>& x, std::vector<double>& v, std::vector<double>& s) const {
    double n1, n2;
    two_normals(splitmix64(base + i), n1, n2);
    if (walk_s) {
      double n3, n4;
      two_normals(splitmix64(base_s + i), n3, n4);
      s[i] += ss * n3;
    }
    if (use_cmd) {
      v[i] = v[i] * relax + sw_cmd * n1;  // deviation from the command
      x[i] += (cmd + v[i]) * dt + sp * n2;
    } else {
      v[i] += sw * n1;
      x[i] += v[i] * dt + sp * n2;
    }
  }
};

ParticleFilter::Motion ParticleFilter::prepare_motion(double t_s, double cmd) {
  Motion m;
  const double dt = t_s - t_s_;
  if (!(dt > 0)) return m;
  t_s_ = t_s;
  ++step_;
  m.active = true;
  m.dt = dt;
  m.cmd = cmd;
  const double sw = opt_.speed_walk_mps * std::sqrt(dt), sp = opt_.position_noise_m * std::sqrt(dt);
  const bool use_cmd = std::isfinite(cmd);
  const double relax = use_cmd ? std::exp(-dt / kCmdDeviationTauS) : 1.0;
  // OU: the step noise keeps the deviation's std at cmd_speed_std_mps.
  const double sw_cmd = opt_.cmd_speed_std_mps * std::sqrt(1 - relax * relax);
  const uint64_t base = hash3(opt_.seed, 0x3077, step_);
  const bool walk_s = !s_.empty() && opt_.stretch_walk > 0;
  const double ss = opt_.stretch_walk * std::sqrt(dt);
  const uint64_t base_s = hash3(opt_.seed, 0x57A1, step_);
  m.use_cmd = use_cmd;
  m.walk_s = walk_s;
  m.sw = sw;
  m.sp = sp;
  m.relax = relax;
  m.sw_cmd = sw_cmd;
  m.ss = ss;
  m.base = base;
  m.base_s = base_s;
  return m;
}

void ParticleFilter::predict(double t_s, double cmd) {
  const Motion m = prepare_motion(t_s, cmd);
  if (!m.active) return;
  parallel_ranges(x_.size(), opt_.threads, [&](size_t lo, size_t hi) {
    for (size_t i = lo; i < hi; ++i) m.move(i, x_, v_, s_);
  });
}

int ParticleFilter::usable_channel(const deploy::RfidRead& read) {
  ++stats_.reads;
  if (opt_.antenna > 0 && read.antenna != opt_.antenna) {
    ++stats_.other_antenna;
    return -1;
  }
  const int ch = model_.channel(read.epc, read.antenna);
  if (ch < 0) {
    ++stats_.unknown_epc;
    return -1;
  }
  ++stats_.used;
  return ch;
}

bool ParticleFilter::update(const deploy::RfidRead& read) {
  const int ch = usable_channel(read);
  if (ch < 0) return false;
  weigh(ch, read, nullptr);
  return true;
}

bool ParticleFilter::predict_and_update(double t_s, double cmd_speed_mps, const deploy::RfidRead& read) {
  const int ch = usable_channel(read);
  if (ch < 0) {
    predict(t_s, cmd_speed_mps);
    return false;
  }
  const Motion m = prepare_motion(t_s, cmd_speed_mps);
  weigh(ch, read, m.active ? &m : nullptr);
  return true;
}

void ParticleFilter::weigh(int ch, const deploy::RfidRead& read, const Motion* motion) {
  const double c = opt_.c, g = opt_.gamma, z = read.rssi_dbm, ph = read.phase_rad, f = read.freq_khz;
  const double rx2 = opt_.rssi_extra_db * opt_.rssi_extra_db, px2 = opt_.phase_extra_rad * opt_.phase_extra_rad;
  const bool want_phase = !opt_.no_phase;
  const double out_ll = opt_.outside_loglik;
  const VonMisesTable& vm = von_mises_table();
  // A run's wavenumbers differ from the training run's by ~1e-3 (moisture, water film), which
  // stretches the phase pattern around each tag by that share of the distance from it: the
  // phase is trusted less far from the tag (docs/rfid-localisation.md#phase-stretch).
  const double tag_x = model_.tag_chainage_m(ch), ppm = opt_.phase_per_m_rad;
  const bool has_tag = std::isfinite(tag_x) && ppm > 0;
  // With the stretch as a state, each particle looks the model up at its own stretched distance
  // from the tag: this run's pattern at x is the training runs' at tag + (x - tag)(1 + s).
  const bool stretch = !s_.empty() && std::isfinite(tag_x);
  // Not a structured binding: the lambda below uses them (C++17 forbids capturing one; clang refuses).
  const std::pair<double, double> support = model_.support_m(ch);
  const double sup_lo = support.first, sup_hi = support.second;
  const bool edge_lo = coverage_edge_[size_t(ch)][0], edge_hi = coverage_edge_[size_t(ch)][1];
  blocks_.resize(block_count(x_.size()));
  parallel_blocks(x_.size(), opt_.threads, [&](size_t b, size_t lo, size_t hi) {
    // Per block: the largest log weight, the prior weight outside the support and in all, the
    // weight beyond the coverage, and the in-support sum of w * ll and of w.
    double bmax = -std::numeric_limits<double>::infinity(), out_w = 0, tot = 0, beyond_w = 0, sum_wll = 0, sum_win = 0;
    for (size_t i = lo; i < hi; ++i) {
      if (motion) motion->move(i, x_, v_, s_);
      const double xm = stretch ? tag_x + (x_[i] - tag_x) * (1 + s_[i]) : x_[i];
      const SignalPrediction p = model_.predict(ch, xm, f);
      double ll;
      beyond_[i] = 0;
      if (!p.in_support && ((edge_hi && xm > sup_hi) || (edge_lo && xm < sup_lo))) {
        // Where no training run went: the read says nothing; the particle gets the in-support
        // particles' weighted mean log-likelihood below (neither favoured nor penalised).
        beyond_[i] = 1;
        beyond_w += w_[i];
        out_w += w_[i];
        tot += w_[i];
        continue;
      }
      if (!p.in_support) {
        ll = out_ll;
        out_w += w_[i];
      } else {
        const double var = p.rssi_var_db2 + rx2, r = z - p.rssi_mean_dbm;
        const double l_rssi = -0.5 * (r * r / var + fast_log(var) + kLog2Pi);
        if (want_phase && p.has_phase) {
          double k, lnorm;
          const double dd = has_tag ? (x_[i] - tag_x) * ppm : 0.0;
          vm.lookup(p.phase_var_rad2 + px2 + dd * dd, k, lnorm);
          const double l_phase = k * fast_cos(ph - p.phase_mean_rad) - lnorm;
          ll = c * l_rssi + (1 - c) * l_phase;
        } else {
          ll = l_rssi;
        }
        sum_wll += w_[i] * ll;
        sum_win += w_[i];
      }
      logw_[i] += g * ll;
      bmax = std::max(bmax, logw_[i]);
      tot += w_[i];
    }
    blocks_[b] = {bmax, out_w, tot, beyond_w, sum_wll, sum_win};
  });
  // Block results combined in block order: the bytes do not depend on the thread count.
  double out_w = 0, tot = 0, beyond_w = 0, sum_wll = 0, sum_win = 0, m = -std::numeric_limits<double>::infinity();
  for (const auto& bl : blocks_) {
    m = std::max(m, bl[0]);
    out_w += bl[1];
    tot += bl[2];
    beyond_w += bl[3];
    sum_wll += bl[4];
    sum_win += bl[5];
  }
  if (beyond_w > 0) {
    const double neutral = g * (sum_win > 0 ? sum_wll / sum_win : 0.0);
    for (size_t i = 0; i < x_.size(); ++i)
      if (beyond_[i]) {
        logw_[i] += neutral;
        m = std::max(m, logw_[i]);
      }
  }
  if (beyond_w > 0.5 * tot) ++stats_.beyond_coverage;
  if (out_w > 0.5 * tot) ++stats_.outside_support;
  normalise_and_maybe_resample(m);
}

void ParticleFilter::normalise_and_maybe_resample(double max_logw) {
  const size_t n = x_.size();
  blocks_.resize(block_count(n));
  parallel_blocks(n, opt_.threads, [&](size_t b, size_t lo, size_t hi) {
    double bs = 0, bs2 = 0;
    for (size_t i = lo; i < hi; ++i) {
      logw_[i] -= max_logw;
      w_[i] = std::exp(logw_[i]);
      bs += w_[i];
      bs2 += w_[i] * w_[i];
    }
    blocks_[b] = {bs, bs2, 0};
  });
  double s = 0, s2 = 0;
  for (const auto& bl : blocks_) {
    s += bl[0];
    s2 += bl[1];
  }
  const double ess_frac = s * s / s2 / double(n);
  stats_.min_ess_frac = std::min(stats_.min_ess_frac, ess_frac);
  if (ess_frac >= opt_.resample_ess) return;
  // Systematic resampling: one uniform offset, N evenly spaced pointers into the cumulative weights.
  ++stats_.resamples;
  scratch_x_.resize(n);
  scratch_v_.resize(n);
  scratch_s_.resize(s_.size());
  const double step = s / double(n);
  double u = uniform01(hash3(opt_.seed, 0x8E5A, step_ * 1000003ULL + uint64_t(stats_.resamples))) * step;
  double acc = w_[0];
  size_t j = 0;
  for (size_t i = 0; i < n; ++i) {
    while (u > acc && j + 1 < n) acc += w_[++j];
    scratch_x_[i] = x_[j];
    scratch_v_[i] = v_[j];
    if (!s_.empty()) scratch_s_[i] = s_[j];
    u += step;
  }
  x_.swap(scratch_x_);
  v_.swap(scratch_v_);
  s_.swap(scratch_s_);
  std::fill(logw_.begin(), logw_.end(), 0.0);
  std::fill(w_.begin(), w_.end(), 1.0);
}

namespace {
// Weighted mean and std of v under the (unnormalised) weights w.
std::pair<double, double> weighted_mean_std(const std::vector<double>& w, const std::vector<double>& v) {
  double sw = 0, m = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    sw += w[i];
    m += w[i] * v[i];
  }
  m /= sw;
  double var = 0;
  for (size_t i = 0; i < v.size(); ++i) var += w[i] * (v[i] - m) * (v[i] - m);
  return {m, std::sqrt(std::max(0.0, var / sw))};
}
}  // namespace

deploy::PoseSample ParticleFilter::estimate() const {
  const auto [mx, sd] = weighted_mean_std(w_, x_);
  return {t_s_, mx, sd};
}

std::pair<double, double> ParticleFilter::stretch_estimate() const {
  if (s_.empty()) return {0.0, 0.0};
  return weighted_mean_std(w_, s_);
}

// ---------------------------------------------------------------- driving it over a run

namespace {
// Mean commanded speed over [a, b] of the step function cmd (each value holds until the next;
// standing before the first). k: the command in force at a, advanced as time goes on.
double mean_cmd(const std::vector<deploy::SpeedCmd>& cmd, size_t& k, double a, double b) {
  while (k + 1 < cmd.size() && cmd[k + 1].t_s <= a) ++k;
  if (!(b > a)) return cmd[k].t_s <= a ? cmd[k].speed_mps : 0.0;
  double integral = 0, t = a;
  size_t j = k;
  while (t < b) {
    double next, v;
    if (cmd[j].t_s > t) {  // before the first command
      next = std::min(b, cmd[j].t_s);
      v = 0;
    } else {
      next = j + 1 < cmd.size() ? std::min(b, cmd[j + 1].t_s) : b;
      v = cmd[j].speed_mps;
      if (j + 1 < cmd.size() && cmd[j + 1].t_s <= next) ++j;
    }
    integral += v * (next - t);
    t = next;
  }
  return integral / (b - a);
}
}  // namespace

namespace {
// One bad read time (1e308, a Unix epoch time among run times) would have the filter emit a row
// every --output-dt-s up to it: the reads lie within the encoder's span (else the command log's),
// and the rows they make are bounded.
void check_reads_span(const deploy::Deployment& d, const std::vector<deploy::RfidRead>& reads,
                      const std::vector<deploy::OdomSample>& encoder, double dt_s) {
  const std::string path = d.path(deploy::Part::Reads);
  std::vector<double> t;
  t.reserve(reads.size());
  for (const deploy::RfidRead& r : reads) t.push_back(r.t_s);
  if (!encoder.empty()) {
    deploy::check_times_within(path, t, d.path(deploy::Part::Encoder), encoder.front().t_s, encoder.back().t_s,
                               deploy::kLogSpanSlackS);
  } else if (d.has(deploy::Part::Cmd)) {
    const std::vector<deploy::SpeedCmd> cmd = d.cmd();
    if (!cmd.empty())
      deploy::check_times_within(path, t, d.path(deploy::Part::Cmd), cmd.front().t_s, cmd.back().t_s,
                                 deploy::kLogSpanSlackS);
  }
  deploy::check_generated_rows(path, t.front(), t.back(), dt_s, "--output-dt-s");
}
}  // namespace

std::vector<deploy::SpeedCmd> speeds_from_encoder(const std::vector<deploy::OdomSample>& encoder) {
  std::vector<deploy::SpeedCmd> out;
  for (size_t k = 0; k + 1 < encoder.size(); ++k) {
    const double dt = encoder[k + 1].t_s - encoder[k].t_s;
    if (!(dt > 0)) continue;  // repeated time stamps: no interval
    out.push_back({encoder[k].t_s, (encoder[k + 1].distance_m - encoder[k].distance_m) / dt});
  }
  if (!out.empty()) out.push_back({encoder.back().t_s, 0.0});  // stands after the log
  return out;
}

PfResult localise(const SignalModel& model, const std::vector<deploy::RfidRead>& reads,
                  const std::vector<deploy::SpeedCmd>& cmd_in, double start_chainage_m, int direction,
                  const PfOptions& opt) {
  opt.validate();
  if (reads.empty()) throw DataError("rfid reads: none: nothing to localise from");
  for (size_t k = 1; k < reads.size(); ++k)
    if (reads[k].t_s < reads[k - 1].t_s)
      throw DataError("rfid reads: time goes backwards at read " + std::to_string(k + 1) + " (" +
                      io::format_double(reads[k].t_s) + " s after " + io::format_double(reads[k - 1].t_s) + " s)");
  // encoder motion: cmd_in holds the encoder's speeds (speeds_from_encoder), used like commands.
  const bool use_cmd = opt.motion == "cmd" || opt.motion == "encoder" || (opt.motion == "auto" && !cmd_in.empty());
  if (opt.motion == "cmd" && cmd_in.empty()) throw DataError("--motion cmd: no commanded speeds (odometry/cmd.csv)");
  if (opt.motion == "encoder" && cmd_in.empty()) throw DataError("--motion encoder: no encoder speeds (odometry/encoder.csv)");
  const int dir = direction >= 0 ? 1 : -1;
  std::vector<deploy::SpeedCmd> cmd;
  if (use_cmd)
    for (const auto& c : cmd_in) cmd.push_back({c.t_s, dir * c.speed_mps});  // chainage speed

  const double dt = opt.output_dt_s;
  long k_out = long(std::floor(reads.front().t_s / dt));
  const double t0 = k_out * dt;
  size_t ck = 0;
  const double speed0 = use_cmd ? 0.0 : (cmd_in.empty() ? 0.0 : dir * cmd_in.front().speed_mps);
  // The stretch state needs the commanded speed's tight motion prior: with a random-walk speed
  // (cv) speed and stretch trade off, and a pattern stretched one 21 cm phase wrap away can be
  // locked in during the first seconds (1 of 20 test runs lost, docs/rfid-localisation.md), so
  // cv motion runs without it.
  PfOptions eff = opt;
  if (!use_cmd) eff.stretch_std = eff.stretch_walk = 0;
  ParticleFilter pf(model, eff, start_chainage_m, speed0, t0, use_cmd);
  PfResult res;
  auto advance = [&](double t) {
    const double c = use_cmd ? mean_cmd(cmd, ck, pf.time_s(), t) : std::numeric_limits<double>::quiet_NaN();
    pf.predict(t, c);
  };
  auto emit_until = [&](double t, bool inclusive) {
    for (;;) {
      const double tk = std::round(k_out * dt * 1e9) / 1e9;  // "0.3", not "0.30000000000000004"
      if (inclusive ? tk > t : tk >= t) break;
      advance(tk);
      deploy::PoseSample e = pf.estimate();
      e.t_s = tk;
      res.poses.push_back(e);
      ++k_out;
    }
  };
  log::Progress progress("pflocalise", reads.size(), "reads");
  for (size_t r = 0; r < reads.size(); ++r) {
    emit_until(reads[r].t_s, false);
    const double t = reads[r].t_s;
    pf.predict_and_update(t, use_cmd ? mean_cmd(cmd, ck, pf.time_s(), t) : std::numeric_limits<double>::quiet_NaN(),
                          reads[r]);
    if ((r + 1) % 1000 == 0) progress.tick(1000);
  }
  progress.tick(reads.size() % 1000);
  emit_until(reads.back().t_s, true);
  res.stats = pf.stats();
  std::tie(res.stats.stretch, res.stats.stretch_std) = pf.stretch_estimate();
  res.stats.motion = opt.motion == "encoder" ? "encoder" : use_cmd ? "cmd" : "cv";
  progress.finish();
  return res;
}

DeploymentResult localise_deployment(const SignalModel& model, const deploy::Deployment& d, const PfOptions& opt) {
  opt.validate();
  const deploy::DeploymentMeta meta = d.meta();
  d.require(deploy::Part::Reads, "pflocalise");
  const std::vector<deploy::RfidRead> reads = d.reads();
  if (reads.empty()) throw DataError(d.path(deploy::Part::Reads), "no reads: nothing to localise from");
  DeploymentResult out;
  std::vector<deploy::OdomSample> encoder;
  if (d.has(deploy::Part::Encoder)) {
    encoder = d.encoder();
    out.encoder = deploy::poses_from_encoder(encoder, meta.start_chainage_m, meta.direction);
    if (out.encoder.empty()) throw DataError(d.path(deploy::Part::Encoder), "no encoder rows");
  }
  // auto: the encoder's speed when there is an encoder (it shows the accelerations, which the
  // command log does not: docs/rfid-localisation.md#motion), else the command, else cv.
  PfOptions eff = opt;
  if (eff.motion == "auto" && !encoder.empty()) eff.motion = "encoder";
  std::vector<deploy::SpeedCmd> cmd;
  if (eff.motion == "encoder") {
    d.require(deploy::Part::Encoder, "pflocalise --motion encoder");
    cmd = speeds_from_encoder(encoder);
    if (cmd.empty()) throw DataError(d.path(deploy::Part::Encoder), "fewer than two encoder rows: no speed");
  } else if (eff.motion != "cv" && d.has(deploy::Part::Cmd)) {
    cmd = d.cmd();
  }
  if (eff.motion == "cmd" && cmd.empty()) d.require(deploy::Part::Cmd, "pflocalise --motion cmd");
  check_reads_span(d, reads, encoder, opt.output_dt_s);
  out.pf = localise(model, reads, cmd, meta.start_chainage_m, meta.direction, eff);
  if (out.pf.stats.used == 0)
    throw DataError(d.path(deploy::Part::Reads), "none of the " + std::to_string(reads.size()) +
                                                     " reads is of an (EPC, antenna) the model knows (" +
                                                     std::to_string(model.channel_count()) + " channels)");
  out.raw = out.pf.poses;
  if (opt.smooth.method == "off") {
    out.smooth.reason = "--smooth off";
  } else if (out.encoder.empty()) {
    out.smooth.reason = "no odometry/encoder.csv";
    log::info("no odometry/encoder.csv: the PF rows are not smoothed");
  } else {
    out.pf.poses = smooth_with_encoder(out.raw, out.encoder, opt.smooth, &out.smooth);
  }
  return out;
}

PoseError pose_error(const std::vector<deploy::PoseSample>& est, const std::string& truth_pose_csv, double skip_s) {
  PoseError e;
  if (est.empty()) return e;
  deploy::PoseTrack track;
  track.samples = est;
  io::CsvReader r(truth_pose_csv, {"t_s", "chainage_m"});
  const double t0 = est.front().t_s + skip_s, t1 = est.back().t_s;
  double sum = 0, sum2 = 0;
  while (r.next()) {
    const double t = r.number(0);
    if (t < t0 || t > t1) continue;
    const double err = track.chainage_at(t) - r.number(1);
    sum += std::abs(err);
    sum2 += err * err;
    e.max_m = std::max(e.max_m, std::abs(err));
    e.end_m = err;
    ++e.n;
  }
  if (e.n > 0) {
    e.mae_m = sum / double(e.n);
    e.rmse_m = std::sqrt(sum2 / double(e.n));
  }
  return e;
}

}  // namespace pipescan::rfid
