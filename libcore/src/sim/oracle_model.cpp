// The simulator's noise-free signal as a SignalModel (sim/oracle_model.hpp): pflocalise's test
// double and upper bound beside gptrain's GP models.
#include "pipescan/sim/oracle_model.hpp"
#include "pipescan/core/math.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <thread>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/sim/rfid_sim.hpp"
#include "pipescan/sim/scene.hpp"
#include "pipescan/core/threads.hpp"

namespace pipescan::sim {

namespace {
// Support: where the tag is within this of being readable (RSSI over the reader's sensitivity
// and power at the chip over its threshold) at any of three probe carriers, plus a margin.
constexpr double kSupportMarginDb = 2;
constexpr double kSupportPadM = 0.2;
constexpr double kProbeStepM = 0.05;
constexpr double kVarTableLoDbm = -140, kVarTableHiDbm = 10, kVarTableStepDb = 0.1;

double wrap_2pi(double x) {
  const double w = x - kTwoPi * std::floor(x * (1 / kTwoPi));
  return w >= kTwoPi || w < 0 ? 0 : w;
}
}  // namespace

namespace {

// What the oracle needs of a pipesim deployment: the reader, the robot's facing, the known tags.
struct OracleInput {
  RfidConfig cfg;
  int facing = 1;
  std::vector<TagTruth> tags;
};

OracleInput read_oracle_input(const std::string& dir) {
  OracleInput in;
  namespace fs = std::filesystem;
  const std::string scene_path = dir + "/truth/scene.yml", tags_path = dir + "/truth/tags.csv";
  if (!fs::is_regular_file(scene_path))
    throw DataError(dir, "not a model: a model is a gptrain model file or a pipesim deployment with truth/scene.yml (oracle)");
  Scene scene = load_scene(scene_path);
  if (fs::is_regular_file(dir + "/deployment.yml")) scene.stage = deploy::read_deployment_yml(dir + "/deployment.yml").stage;
  if (!scene.rfid.enabled) throw DataError(scene_path, "the scene has no RFID: no oracle model");
  RfidConfig& cfg = in.cfg;
  cfg = scene.rfid.reader;
  cfg.pipe_radius_mm = scene.pipe.nominal_diameter_mm / 2 - (scene.lined() ? scene.liner.thickness_mm : 0);
  in.facing = scene.robot.facing >= 0 ? 1 : -1;

  std::vector<TagTruth>& tags = in.tags;
  {
    io::CsvReader r(tags_path, {"epc", "chainage_m", "clock_deg", "known"});
    while (r.next()) {
      TagTruth t;
      t.epc = std::string(r.str(0));
      std::transform(t.epc.begin(), t.epc.end(), t.epc.begin(), [](unsigned char ch) { return char(std::toupper(ch)); });
      t.chainage_m = r.number(1);
      t.clock_deg = r.number(2);
      t.known = r.integer(3) != 0;
      if (t.known) tags.push_back(t);  // stray tags are not in any model
    }
  }
  if (tags.empty()) throw DataError(tags_path, "no known tags");
  return in;
}

// One channel's support (where the tag is readable at any of three probe carriers) and its
// RSSI and phase tables on the chainage grid, per carrier.
void tabulate_channel(OracleModel::Channel& ch, const TagTruth& t, const RfidModel& rm, const OracleInput& in,
                      const std::vector<double>& car, const OracleOptions& opt) {
  const RfidConfig& cfg = in.cfg;
  const int facing = in.facing;
  const double floor_tag = cfg.tag_sensitivity_dbm - kSupportMarginDb, floor_rssi = cfg.sensitivity_dbm - kSupportMarginDb;
  const int ai = ch.antenna - 1;
  auto prepared = rm.prepare(t, 0);
  const double offset = facing * cfg.antennas[size_t(ai)].offset_m;  // antenna = robot + offset
  const double probe[3] = {car.front(), car[car.size() / 2], car.back()};
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (double d = -opt.range_m; d <= opt.range_m + 1e-9; d += kProbeStepM) {
    const double x = t.chainage_m + d;
    for (double f : probe) {
      SignalSample s = rm.sample(*prepared, ai, x + offset, facing, f);
      if (s.tag_power_dbm >= floor_tag && s.rssi_dbm >= floor_rssi) {
        lo = std::min(lo, x);
        hi = std::max(hi, x);
        break;
      }
    }
  }
  if (!(hi >= lo)) {  // never readable (e.g. under water): an empty support
    ch.lo = ch.hi = t.chainage_m;
    ch.rows = 0;
    return;
  }
  ch.lo = lo - kSupportPadM;
  ch.hi = hi + kSupportPadM;
  ch.x0 = ch.lo;
  ch.rows = int(std::ceil((ch.hi - ch.lo) / opt.step_m)) + 2;
  ch.rssi.resize(car.size() * size_t(ch.rows));
  ch.phase.resize(car.size() * size_t(ch.rows));
  for (size_t c = 0; c < car.size(); ++c) {
    double prev = 0;
    for (int i = 0; i < ch.rows; ++i) {
      SignalSample s = rm.sample(*prepared, ai, ch.x0 + i * opt.step_m + offset, facing, car[c]);
      double ph = s.phase_rad;
      if (i > 0) ph = prev + std::remainder(ph - prev, kTwoPi);  // unwrap along the grid
      prev = ph;
      ch.rssi[c * size_t(ch.rows) + size_t(i)] = float(s.rssi_dbm);
      ch.phase[c * size_t(ch.rows) + size_t(i)] = float(ph);
    }
  }
}

}  // namespace

std::unique_ptr<OracleModel> OracleModel::from_deployment(const std::string& dir, const OracleOptions& opt) {
  const OracleInput in = read_oracle_input(dir);
  const RfidConfig& cfg = in.cfg;
  const std::vector<TagTruth>& tags = in.tags;
  auto model = std::unique_ptr<OracleModel>(new OracleModel());
  model->opt_ = opt;
  RfidModel rm(cfg);
  model->carriers_khz_ = rm.channels_khz();
  const auto& car = model->carriers_khz_;
  const int n_ant = int(cfg.antennas.size());
  for (const auto& t : tags)
    for (int a = 0; a < n_ant; ++a) {
      Channel ch;
      ch.epc = t.epc;
      ch.antenna = a + 1;
      ch.tag_chainage_m = t.chainage_m;
      ch.antenna_offset_m = in.facing * cfg.antennas[size_t(a)].offset_m;
      model->channels_.push_back(ch);
    }
  // Tables, one job per channel; each job writes only its own channel, so the result is the
  // same whatever the thread count.
  const size_t n = model->channels_.size();
  const int threads = core::worker_threads(opt.threads);
  std::vector<std::thread> pool;
  for (int w = 0; w < threads; ++w)
    pool.emplace_back([&, w] {
      for (size_t k = size_t(w); k < n; k += size_t(threads))
        tabulate_channel(model->channels_[k], tags[k / size_t(n_ant)], rm, in, car, opt);
    });
  for (auto& th : pool) th.join();
  for (size_t k = 0; k < n; ++k) model->keys_.push_back({model->channels_[k].epc + "#" + std::to_string(model->channels_[k].antenna), int(k)});
  std::sort(model->keys_.begin(), model->keys_.end());
  // A uniform hop set (the default) lets predict() find the carrier by arithmetic.
  model->carrier_step_khz_ = car.size() > 1 ? (car.back() - car.front()) / double(car.size() - 1) : 0;
  for (size_t c = 0; c < car.size(); ++c)
    if (std::abs(car.front() + double(c) * model->carrier_step_khz_ - car[c]) > 0.5) model->carrier_step_khz_ = 0;
  // The reader's noise grows as the margin over its noise floor (sensitivity - 10 dB) shrinks
  // (docs/rfid-model.md#5); the oracle knows that, on top of the options' run-to-run share.
  // Tabulated against the predicted RSSI (predict() is called per particle per read).
  const double noise_floor = cfg.sensitivity_dbm - 10;
  for (int i = 0; kVarTableLoDbm + i * kVarTableStepDb <= kVarTableHiDbm + 1e-9; ++i) {
    const double r = kVarTableLoDbm + i * kVarTableStepDb;
    const double snr = std::max(std::pow(10.0, (r - noise_floor) / 10), 1e-3);
    model->var_rssi_.push_back(opt.rssi_std_db * opt.rssi_std_db + 4.343 * 4.343 / snr);
    model->var_phase_.push_back(opt.phase_std_rad * opt.phase_std_rad + 0.5 / snr);
  }
  return model;
}

int OracleModel::channel(const std::string& epc, int antenna) const {
  const std::string k = epc + "#" + std::to_string(antenna);
  auto it = std::lower_bound(keys_.begin(), keys_.end(), std::make_pair(k, -1));
  return it != keys_.end() && it->first == k ? it->second : -1;
}

rfid::SignalPrediction OracleModel::predict(int c, double x, double freq_khz) const {
  rfid::SignalPrediction p;
  const Channel& ch = channels_[size_t(c)];
  if (ch.rows == 0 || !(x >= ch.lo && x <= ch.hi)) return p;
  // The carrier: exact hop-set channel, else the nearest (and no phase without a carrier).
  bool carrier_known = std::isfinite(freq_khz) && freq_khz > 0;
  size_t ci = carriers_khz_.size() / 2;
  const double g = (freq_khz - carriers_khz_.front()) / carrier_step_khz_;
  if (carrier_known && carrier_step_khz_ > 0 && g > -0.5 && g < double(carriers_khz_.size()) - 0.5 &&
      std::abs(carriers_khz_[size_t(std::lround(g))] - freq_khz) < 1.0) {
    ci = size_t(std::lround(g));  // a uniform hop set: the index by arithmetic
  } else if (carrier_known) {
    auto it = std::lower_bound(carriers_khz_.begin(), carriers_khz_.end(), freq_khz);
    if (it == carriers_khz_.end()) --it;
    else if (it != carriers_khz_.begin() && freq_khz - *(it - 1) < *it - freq_khz) --it;
    ci = size_t(it - carriers_khz_.begin());
    carrier_known = std::abs(*it - freq_khz) < 1.0;
  }
  const double u = (x - ch.x0) / opt_.step_m;
  const int i = std::clamp(int(u), 0, ch.rows - 2);
  const double f = u - i;
  const float* rs = ch.rssi.data() + ci * size_t(ch.rows);
  const float* ph = ch.phase.data() + ci * size_t(ch.rows);
  p.in_support = true;
  p.rssi_mean_dbm = rs[i] + f * (rs[i + 1] - rs[i]);
  const double vu = std::clamp((p.rssi_mean_dbm - kVarTableLoDbm) / kVarTableStepDb, 0.0, double(var_rssi_.size() - 2));
  const int vi = int(vu);
  const double vf = vu - vi;
  p.rssi_var_db2 = var_rssi_[size_t(vi)] + vf * (var_rssi_[size_t(vi) + 1] - var_rssi_[size_t(vi)]);
  if (carrier_known) {
    p.has_phase = true;
    p.phase_mean_rad = wrap_2pi(ph[i] + f * (ph[i + 1] - ph[i]));
    // A run's environment (lining moisture, water film) shifts the guided modes' wavenumbers
    // by ~1e-3, so the phase pattern around a tag stretches by that share of the distance
    // from the tag (docs/rfid-localisation.md#oracle): far reads are less certain in phase.
    const double d = (x + ch.antenna_offset_m - ch.tag_chainage_m) * opt_.phase_per_m_rad;
    p.phase_var_rad2 = var_phase_[size_t(vi)] + vf * (var_phase_[size_t(vi) + 1] - var_phase_[size_t(vi)]) + d * d;
  }
  return p;
}

std::unique_ptr<rfid::SignalModel> load_oracle_model(const std::string& dir) {
  return OracleModel::from_deployment(dir);
}

}  // namespace pipescan::sim
