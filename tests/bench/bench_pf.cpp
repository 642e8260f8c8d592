// pflocalise's particle filter: reads processed per second (docs/benchmarks.md#pflocalise).
// The model is a synthetic tabulated SignalModel of the field-600-50m shape (51 tags 1 m apart,
// two antennas, 50 carriers, 1 cm tables, support -3..+7 m): the same O(1) lookup cost class as
// the oracle and gptrain's tabulated GP, without the seconds of building either. Reads: 70/s at
// 0.1 m/s over 10 s, from the model plus noise. Target: >= 100 x 70 reads/s with 3000 particles.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include "pipescan/rfid/pf.hpp"

using namespace pipescan;

namespace {

constexpr double kTwoPi = 6.283185307179586;

class SyntheticModel : public rfid::SignalModel {
 public:
  static constexpr int kTags = 51, kAnt = 2, kCarriers = 50;
  static constexpr double kStep = 0.01, kLo = -3, kHi = 7;
  SyntheticModel() {
    rows_ = int((kHi - kLo) / kStep) + 2;
    for (int t = 0; t < kTags; ++t)
      for (int a = 0; a < kAnt; ++a) {
        Ch c;
        c.tag = 0.5 + t;
        c.rssi.resize(size_t(kCarriers * rows_));
        c.phase.resize(size_t(kCarriers * rows_));
        for (int f = 0; f < kCarriers; ++f)
          for (int i = 0; i < rows_; ++i) {
            const double d = kLo + i * kStep;
            c.rssi[size_t(f * rows_ + i)] = float(-50 - 3 * std::abs(d) + 4 * std::sin(7.1 * d + t + a) + 2 * std::sin(2.3 * d * (1 + 0.01 * f)));
            c.phase[size_t(f * rows_ + i)] = float(2 * (19.2 + 0.01 * f) * d + t * 0.7 + a);
          }
        ch_.push_back(std::move(c));
      }
  }
  int channel(const std::string& epc, int antenna) const override {
    const int t = std::stoi(epc);
    return t >= 0 && t < kTags && antenna >= 1 && antenna <= kAnt ? t * kAnt + antenna - 1 : -1;
  }
  int channel_count() const override { return int(ch_.size()); }
  std::string channel_epc(int c) const override { return std::to_string(c / kAnt); }
  int channel_antenna(int c) const override { return c % kAnt + 1; }
  std::pair<double, double> support_m(int c) const override { return {ch_[size_t(c)].tag + kLo, ch_[size_t(c)].tag + kHi}; }
  double tag_chainage_m(int c) const override { return ch_[size_t(c)].tag; }
  rfid::SignalPrediction predict(int c, double x, double freq_khz) const override {
    rfid::SignalPrediction p;
    const Ch& ch = ch_[size_t(c)];
    const double u = (x - ch.tag - kLo) / kStep;
    if (!(u >= 0 && u < rows_ - 1)) return p;
    const int i = int(u);
    const double fr = u - i;
    const int f = std::clamp(int(std::lround((freq_khz - 902750) / 500)), 0, kCarriers - 1);
    const float* r = ch.rssi.data() + size_t(f * rows_);
    const float* ph = ch.phase.data() + size_t(f * rows_);
    p.in_support = true;
    p.rssi_mean_dbm = r[i] + fr * (r[i + 1] - r[i]);
    p.rssi_var_db2 = 2.5;
    p.has_phase = true;
    const double v = ph[i] + fr * (ph[i + 1] - ph[i]);
    p.phase_mean_rad = v - kTwoPi * std::floor(v / kTwoPi);
    p.phase_var_rad2 = 0.05;
    return p;
  }

 private:
  struct Ch {
    double tag = 0;
    std::vector<float> rssi, phase;
  };
  int rows_ = 0;
  std::vector<Ch> ch_;
};

const SyntheticModel& model() {
  static const SyntheticModel m;
  return m;
}

// 10 s at 0.1 m/s from chainage 20 m, 70 reads/s alternating antennas every 0.1 s.
const std::vector<deploy::RfidRead>& reads() {
  static const std::vector<deploy::RfidRead> r = [] {
    std::vector<deploy::RfidRead> out;
    std::mt19937_64 rng(7);
    std::normal_distribution<double> n(0, 1);
    std::uniform_int_distribution<int> pick(-2, 5);
    const SyntheticModel& m = model();
    for (int k = 0; k < 700; ++k) {
      const double t = k / 70.0, x = 20 + 0.1 * t;
      const int ant = (int(t / 0.1) % 2) + 1;
      const int tag = std::clamp(int(x - 0.5) + pick(rng), 0, SyntheticModel::kTags - 1);
      const double f = 902750 + 500 * ((k / 28) % 50);
      const auto p = m.predict(tag * 2 + ant - 1, x, f);
      if (!p.in_support) continue;
      double ph = p.phase_mean_rad + 0.2 * n(rng);
      ph -= kTwoPi * std::floor(ph / kTwoPi);
      out.push_back({t, std::to_string(tag), ant, p.rssi_mean_dbm + 1.5 * n(rng), ph, f});
    }
    return out;
  }();
  return r;
}

void BM_PfReads(benchmark::State& state) {
  rfid::PfOptions opt;
  opt.particles = int(state.range(0));
  opt.threads = int(state.range(1));
  opt.initial_spread_m = 0.05;
  const auto& rd = reads();
  const std::vector<deploy::SpeedCmd> cmd = {{0, 0.1}};
  // CPU time of this (the calling) thread and of the whole process: with 2 threads the rest is
  // the helper's. On a loaded machine the wall time says little; the busier thread's CPU time is
  // what the wall time would be on two free cores (less the time the threads wait for each other).
  auto cpu_s = [](clockid_t id) {
    timespec ts{};
    clock_gettime(id, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
  };
  double main_cpu = 0, proc_cpu = 0;
  for (auto _ : state) {
    const double m0 = cpu_s(CLOCK_THREAD_CPUTIME_ID), p0 = cpu_s(CLOCK_PROCESS_CPUTIME_ID);
    rfid::ParticleFilter pf(model(), opt, 20.0, 0.0, 0.0, /*cmd_motion=*/true);
    for (const auto& r : rd) pf.predict_and_update(r.t_s, 0.1, r);
    benchmark::DoNotOptimize(pf.estimate());
    main_cpu += cpu_s(CLOCK_THREAD_CPUTIME_ID) - m0;
    proc_cpu += cpu_s(CLOCK_PROCESS_CPUTIME_ID) - p0;
  }
  const double reads_total = double(state.iterations()) * double(rd.size());
  state.counters["main_thread_cpu_ms"] = 1e3 * main_cpu / double(state.iterations());
  state.counters["helper_cpu_ms"] = 1e3 * (proc_cpu - main_cpu) / double(state.iterations());
  state.counters["reads_per_busiest_thread_cpu_s"] = reads_total / std::max(main_cpu, proc_cpu - main_cpu);
  state.SetItemsProcessed(int64_t(state.iterations()) * int64_t(rd.size()));
  state.counters["x_robot_rate"] = benchmark::Counter(double(state.iterations()) * double(rd.size()) / 70.0,
                                                      benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PfReads)->Args({300, 1})->Args({3000, 1})->Args({3000, 2})->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

}  // namespace
