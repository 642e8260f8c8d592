#pragma once
// A SignalModel from the simulator's own noise-free signal (sim::RfidModel of the unperturbed
// pipe, run_perturbation_seed 0) for a pipesim deployment: truth/scene.yml gives the reader and
// pipe, truth/tags.csv the true tags. It knows the pipe better than any trained model can
// (the shape of every pattern, the carrier dependence of the phase), but not the test run's
// own perturbation (run-to-run, roll wander, clutter) nor its read noise: an upper bound on
// what a GP model can give the particle filter, and pflocalise's test double
// (docs/rfid-localisation.md#oracle). The signal is tabulated once per (tag, antenna, carrier)
// on a grid of robot chainage and interpolated (RSSI linear, phase unwrapped along the grid).
#include <memory>
#include <string>
#include <vector>

#include "pipescan/rfid/signal_model.hpp"

namespace pipescan::sim {

struct OracleOptions {
  double step_m = 0.01;         // table grid of robot chainage
  double range_m = 8;           // tabulated span either side of the tag
  double rssi_std_db = 1.5;     // predictive std of RSSI (read noise and run-to-run)
  double phase_std_rad = 0.1;   // predictive std of phase (read noise and run-to-run)
  double phase_per_m_rad = 0;  // phase std growing with the antenna's distance from the tag (run-to-run wavenumber)
  int threads = 0;              // for building the tables, 0: one per core (the result does not depend on it)
};

class OracleModel : public rfid::SignalModel {
 public:
  // Throws DataError when dir has no truth/scene.yml or truth/tags.csv, or RFID is off there.
  static std::unique_ptr<OracleModel> from_deployment(const std::string& dir, const OracleOptions& opt = {});

  int channel(const std::string& epc, int antenna) const override;
  int channel_count() const override { return int(channels_.size()); }
  std::string channel_epc(int c) const override { return channels_[size_t(c)].epc; }
  int channel_antenna(int c) const override { return channels_[size_t(c)].antenna; }
  std::pair<double, double> support_m(int c) const override { return {channels_[size_t(c)].lo, channels_[size_t(c)].hi}; }
  double tag_chainage_m(int c) const override { return channels_[size_t(c)].tag_chainage_m; }
  rfid::SignalPrediction predict(int channel, double chainage_m, double freq_khz) const override;

  struct Channel {
    std::string epc;
    int antenna = 1;
    double tag_chainage_m = 0;
    double antenna_offset_m = 0;  // antenna chainage - robot chainage
    double x0 = 0;      // chainage of table row 0
    double lo = 0, hi = 0;
    int rows = 0;
    std::vector<float> rssi, phase;  // [carrier][row]; phase unwrapped along the rows
  };

 private:
  OracleOptions opt_;
  std::vector<double> carriers_khz_;
  double carrier_step_khz_ = 0;                 // > 0: the hop set is uniform
  std::vector<double> var_rssi_, var_phase_;    // predictive variances against predicted RSSI
  std::vector<Channel> channels_;
  std::vector<std::pair<std::string, int>> keys_;  // sorted (epc+antenna) -> channel index
  std::vector<int> key_index_;
};

// The oracle of the pipesim deployment `dir` with the default options: what pflocalise takes
// for a model argument that is a folder (rfid::load_signal_model's folder_model).
std::unique_ptr<rfid::SignalModel> load_oracle_model(const std::string& dir);

}  // namespace pipescan::sim
