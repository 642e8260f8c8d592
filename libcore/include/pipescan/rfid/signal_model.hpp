#pragma once
// The RFID measurement model as the filters see it: for one (EPC, antenna) channel, what RSSI
// and phase the reader should report when the robot (left IR camera) is at a chainage.
// gptrain's GP model implements it (rfid/gp_model.hpp); pflocalise and rfidslam consume it.
// predict() is called per particle per read (3000 x 7000/s in the benchmark), so
// implementations tabulate the GP on a fine chainage grid and interpolate: O(1), no kernel sums.
#include <string>
#include <utility>

namespace pipescan::rfid {

struct SignalPrediction {
  bool in_support = false;     // false: outside the chainage span the channel was trained on
  double rssi_mean_dbm = 0;    // GP predictive mean
  double rssi_var_db2 = 0;     // GP predictive variance incl. the noise term
  bool has_phase = false;      // a phase map exists for this channel (and this carrier)
  double phase_mean_rad = 0;   // circular mean, [0, 2 pi)
  double phase_var_rad2 = 0;   // circular spread (wrapped-normal variance)
};

class SignalModel {
 public:
  virtual ~SignalModel() = default;
  // Dense index of (epc, antenna), or -1 when the model does not know the pair (stray tag).
  virtual int channel(const std::string& epc, int antenna) const = 0;
  virtual int channel_count() const = 0;
  virtual std::string channel_epc(int channel) const = 0;
  virtual int channel_antenna(int channel) const = 0;
  // Chainage span [lo, hi] (m) of the training data for the channel.
  virtual std::pair<double, double> support_m(int channel) const = 0;
  // The tag's chainage in the training run (rfid/tags.csv there), NaN when it was not known.
  // rfidslam uses it to turn the model into a signature against the robot's offset from the tag.
  virtual double tag_chainage_m(int channel) const = 0;
  // freq_khz: the read's carrier (0 when the file had no freq_khz column).
  virtual SignalPrediction predict(int channel, double chainage_m, double freq_khz) const = 0;
};

}  // namespace pipescan::rfid
