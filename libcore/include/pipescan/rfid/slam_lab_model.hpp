#pragma once
// A lab-trained RFID measurement model without a GP: per (EPC, antenna), the kernel-smoothed
// mean RSSI of a lab run's reads against the laser-metered chainage (docs/rfid-slam.md#lab-model).
// It implements SignalModel with tag_chainage_m from the lab's rfid/tags.csv, so rfidslam can
// turn it into a signature against the robot's offset from the tag. It is rfidslam's default
// model (a lab deployment folder as <lab-model>) and the test double until gptrain's GP model.
#include <memory>
#include <string>
#include <vector>

#include "pipescan/rfid/signal_model.hpp"

namespace pipescan::rfid {

struct LabModelOptions {
  double grid_m = 0.01;        // tabulation step
  double bandwidth_m = 0.03;   // Gaussian kernel std along the chainage
  int min_reads = 20;          // channels with fewer reads are left out
};

class LabSignalModel : public SignalModel {
 public:
  struct Channel {
    std::string epc;
    int antenna = 0;
    double tag_chainage_m = 0;
    double lo_m = 0;                 // support: first .. last read
    std::vector<double> rssi_dbm;    // at lo_m + i * grid
    std::vector<double> var_db2;     // local residual variance (+ a floor)
  };
  LabSignalModel(std::vector<Channel> channels, double grid_m);

  int channel(const std::string& epc, int antenna) const override;
  int channel_count() const override { return int(ch_.size()); }
  std::string channel_epc(int c) const override { return ch_[size_t(c)].epc; }
  int channel_antenna(int c) const override { return ch_[size_t(c)].antenna; }
  std::pair<double, double> support_m(int c) const override;
  double tag_chainage_m(int c) const override { return ch_[size_t(c)].tag_chainage_m; }
  SignalPrediction predict(int c, double chainage_m, double freq_khz) const override;
  const std::vector<Channel>& channels() const { return ch_; }

 private:
  std::vector<Channel> ch_;
  double grid_m_;
};

// From a lab deployment: rfid/reads.csv, rfid/tags.csv (known tag positions),
// odometry/laser.csv (else encoder.csv) and deployment.yml. Throws DataError.
std::unique_ptr<LabSignalModel> train_lab_model(const std::string& lab_deployment, const LabModelOptions& opt = {});

}  // namespace pipescan::rfid
