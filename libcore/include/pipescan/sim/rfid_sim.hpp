#pragma once
// UHF-RFID in a pipe: tags on the wall, two antennas on the robot, reads at the reader's
// rate shared among tags in range, RSSI and phase from a sum of circular-waveguide modes.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "pipescan/deploy/deployment.hpp"

namespace pipescan::sim {

struct TagTruth {
  std::string epc;        // hex
  double chainage_m = 0;  // true (jittered) position
  double clock_deg = 90;  // side wall by default
  bool known = true;      // false: a stray tag that rfid/tags.csv does not list
};

struct AntennaConfig {
  double offset_m = 0;       // along the robot axis from the left IR camera (+ forward)
  double clock_deg = 0;      // where on the robot it points
  double gain_db = 0;
};

struct RfidConfig {
  double pipe_radius_mm = 300;
  double reads_per_s = 70;          // the reader's total rate, shared by antennas and tags
  double sensitivity_dbm = -80;     // reads below this fail
  double tx_power_dbm = 30;
  std::vector<AntennaConfig> antennas = {{0.15, 0, 0}, {-0.15, 0, 0}};
  double antenna_dwell_s = 0.1;     // the reader switches antenna port at this period
  std::vector<double> channels_khz; // hop set; empty = 50 channels 902.75..927.25 MHz
  double channel_dwell_s = 0.4;
  bool write_freq = true;           // write the freq_khz column
  double rssi_step_db = 0.5;        // reported RSSI resolution
  double rssi_noise_db = 0.8;       // read-to-read noise
  double run_to_run_db = 2.0;       // spread between runs of the same pipe (from environment changes)
  double phase_noise_rad = 0.1;
  uint64_t world_seed = 1;          // the pipe + tags (same for every run of one pipe)
};

// Trajectory: chainage (m) of the left IR camera at time t, and the run's time span.
struct RfidRun {
  double t0_s = 0, t1_s = 0;
  std::function<double(double t_s)> chainage_m;
  int facing = +1;                  // which way the robot (and its antennas) face
  uint64_t run_seed = 1;            // noise of this run
};

// Simulated reads, in time order.
std::vector<deploy::RfidRead> simulate_reads(const RfidConfig& cfg, const std::vector<TagTruth>& tags,
                                             const RfidRun& run);

// The noise-free signal model (for tests and for the lab-model issue): RSSI in dBm and
// round-trip phase in rad of `tag` seen by antenna `antenna_index` at `antenna_chainage_m`.
struct SignalSample {
  double rssi_dbm;
  double phase_rad;
};
SignalSample signal_model(const RfidConfig& cfg, const TagTruth& tag, int antenna_index, double antenna_chainage_m,
                          int facing, double freq_khz, uint64_t run_perturbation_seed);

}  // namespace pipescan::sim
