#pragma once
// The per-channel phase map (docs/rfid-gp.md#phase): demodulation parameters (kappa, x0, a, b of
// PhaseFit::demod) from pairs of close reads, then cos/sin of the demodulated phase smoothed by GPs.
#include <vector>

#include "pipescan/rfid/gp_model.hpp"

namespace pipescan::rfid {

struct PhaseFitOptions {
  double pair_max_dx_m = 0.015;   // reads closer than this form pairs
  int max_pairs = 4000;           // spread evenly over the channel
  double x0_half_range_m = 0.6;   // x0 searched within +-this of the centre guess
  int min_reads = 30;             // with a carrier
};

// x: chainage (m), phase (rad), freq (kHz, 0 when unknown); keep: reads that survived the RSSI
// outlier test; centre_guess_m: the tag chainage or the RSSI peak. Returns ok = false when the
// reads carry no usable phase (no carrier, too few).
PhaseFit fit_phase(const std::vector<double>& x, const std::vector<double>& phase, const std::vector<double>& freq,
                   const std::vector<char>& keep, double centre_guess_m, int max_points, const GpFitOptions& fo,
                   const PhaseFitOptions& po = {});

}  // namespace pipescan::rfid
