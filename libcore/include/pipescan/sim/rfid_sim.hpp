#pragma once
// UHF-RFID in a pipe: tags on the wall, two antennas on the robot, reads at the reader's
// rate shared among tags in range, RSSI and phase from a sum of circular-waveguide modes.
// The model, its equations and its measured statistics: docs/rfid-model.md.
#include <cstdint>
#include <functional>
#include <memory>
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
  double gain_db = 0;        // this port's extra gain (cable, connector, unit spread) on top of antenna_gain_dbi
  double tilt_deg = 5;        // boresight elevation from radial toward the robot's front (+90 = straight ahead)
  double radial_frac = 0.5;  // distance of the antenna from the pipe axis, as a fraction of the pipe radius
  bool circular = true;      // circularly polarised panel (usual for RFID); false: linear
  double polarisation_deg = 0;  // linear only: 0 = E-field in the robot's axial plane, 90 = circumferential
};

struct RfidConfig {
  double pipe_radius_mm = 300;      // inner (lined) surface, where the tags sit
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
  double run_to_run_db = 2.0;       // spread between runs of the same pipe (from environment changes):
                                    // the majority (~80%) of per-point differences between two runs
                                    // within +-this; their std ~0.6 of it
  double phase_noise_rad = 0.1;
  uint64_t world_seed = 1;          // the pipe + tags (same for every run of one pipe)

  // ---- additions (docs/rfid-model.md); a new field that changes the signal must also go
  // into the fingerprint signal_model() caches its model by (rfid_sim.cpp) ----
  uint64_t robot_seed = 1;          // the robot's antennas (their individual patterns, cable lengths)
  // Link budget.
  double antenna_gain_dbi = 5.5;    // reader panel antenna at boresight
  double tag_gain_dbi = 2.0;        // label dipole (its coupling to the wall is in the mode model)
  double backscatter_loss_db = 6.0; // modulation efficiency of the tag's reflection
  double cable_loss_db = 1.0;       // one way, reader to antenna
  double tag_chip_spread_db = 1.0;  // per-tag spread of chip/antenna efficiency (std)
  double tag_detuning_db = 2.0;     // one way: a label tag on a damp lining over metal is detuned
  double tag_sensitivity_dbm = -20; // chip power-up threshold (forward link; what usually limits range)
  // Wall: metal pipe with a lossy lining; the lining is also the tag's stand-off from the metal.
  double lining_thickness_mm = 12;  // cement-mortar lining; 0 = bare metal (paper tags barely couple)
  double lining_eps_r = 6.0;
  double lining_loss_tangent = 0.15;
  double label_mm = 1.0;            // tag inlay above the lining surface
  double wall_conductivity_s_per_m = 1.0e6;  // cast iron / steel
  double wall_mu_r = 60;
  double wall_roughness_mm = 0.3;   // rust/corrosion RMS (raises conductor loss up to 2x)
  double wall_deposit_rms_mm = 5;   // tubercles, deposits: RMS height scattering each wall bounce of a mode's rays
  double evanescent_kc_factor = 2.5;         // evanescent modes kept up to kc = this * k (near field)
  // Residual water in the invert: the strongest absorber of the guided modes (what makes the
  // read range a few metres rather than tens). A tag under water does not answer.
  double water_depth_frac = 0.058;  // depth over the inner diameter (35 mm in a 600 mm pipe); 0 = dry
  double water_eps_r = 78;          // fresh water near 915 MHz
  double water_loss_eps = 5;        // imaginary part of its permittivity (dipolar + ~0.05 S/m)
  // Tags.
  double tag_orientation_deg = 90;  // label dipole on the wall: 0 = along the pipe, 90 = around it
  double tag_orientation_jitter_deg = 10;
  double tag_individuality = 0.3;   // std of each tag's random complex modal coupling (same-type tags differ)
  double site_variation = 0.25;     // share of that individuality due to the mounting spot (world_seed):
                                    // moving tags to another pipe keeps 1-site_variation of it
  // Antennas on the robot.
  double antenna_individuality = 0.5;   // std of each antenna's own random modal coupling (unit spread, mounting)
  double robot_body_scatter = 0.3;      // shared by all antennas: scattering by the robot's metal body
  double antenna_cable_m = 1.5;         // nominal cable length (phase slope vs carrier); each +-0.3 m
  // Run-to-run (run_seed): environment (moisture, water level), robot roll, clutter; all
  // scaled by run_to_run_db / 2.
  double roll_std_deg = 0.8;        // slow roll wander of the robot about its axis
};

// Trajectory: chainage (m) of the left IR camera at time t, and the run's time span.
struct RfidRun {
  double t0_s = 0, t1_s = 0;
  std::function<double(double t_s)> chainage_m;
  int facing = +1;                  // which way the robot (and its antennas) face
  uint64_t run_seed = 1;            // noise and environment of this run (0: the unperturbed pipe, plus read noise)
};

// Simulated reads, in time order.
std::vector<deploy::RfidRead> simulate_reads(const RfidConfig& cfg, const std::vector<TagTruth>& tags,
                                             const RfidRun& run);

// The noise-free signal model (for tests and for the lab-model issue): RSSI in dBm and
// round-trip phase in rad of `tag` seen by antenna `antenna_index` at `antenna_chainage_m`.
// run_perturbation_seed 0 = the unperturbed pipe; any other value = that run's environment.
struct SignalSample {
  double rssi_dbm;
  double phase_rad;
  double tag_power_dbm = 0;  // power reaching the tag's chip (it answers only above tag_sensitivity_dbm)
};
SignalSample signal_model(const RfidConfig& cfg, const TagTruth& tag, int antenna_index, double antenna_chainage_m,
                          int facing, double freq_khz, uint64_t run_perturbation_seed);

// The lowest RSSI a read can have: the reader's sensitivity, or the RSSI at which the tag's
// chip stops powering up, whichever is higher (spread by tag_chip_spread_db per tag).
double readable_floor_dbm(const RfidConfig& cfg);

// The default hop set: 50 channels 902.75..927.25 MHz, 500 kHz apart (FCC part 15.247).
std::vector<double> default_channels_khz();

// The same model with its set-up (mode set, per-tag couplings) done once, for sweeps and
// for the simulator. signal_model() is a convenience wrapper that builds one per call
// (cached for the last configuration).
class RfidModel {
 public:
  explicit RfidModel(const RfidConfig& cfg);  // throws DataError on an impossible configuration
  const RfidConfig& config() const;
  const std::vector<double>& channels_khz() const;
  int propagating_modes(double freq_khz) const;  // count (each polarisation counted)

  struct Tag;  // couplings of one tag for one run (opaque)
  std::shared_ptr<const Tag> prepare(const TagTruth& tag, uint64_t run_perturbation_seed) const;
  SignalSample sample(const Tag& tag, int antenna_index, double antenna_chainage_m, int facing,
                      double freq_khz) const;

  struct Impl;

 private:
  std::shared_ptr<const Impl> impl_;
};

}  // namespace pipescan::sim
