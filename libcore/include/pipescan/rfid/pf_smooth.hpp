#pragma once
// Fixed-interval smoothing of a PF track with the wheel encoder (docs/rfid-localisation.md#smoother).
// The PF is globally anchored but its error wanders by millimetres to centimetres within a metre;
// the encoder is locally accurate (a slowly varying scale error: wheel radius, slip) but drifts
// without bound. A linear Kalman filter with a Rauch-Tung-Striebel backward pass fuses them:
//   state       x = (chainage_m, encoder scale error s)
//   motion      chainage_k = chainage_k-1 + (1 + s_k-1) de_k + w,  w ~ N(0, slip_m^2 |de_k|)
//               s_k = s_k-1 + N(0, scale_walk^2 |de_k|)        (de_k: the encoder's chainage increment)
//   measurement z_k = the PF's weighted mean, var = (inflate * PF std)^2 + floor^2
// The PF's rows are not independent (it is itself a filter: consecutive rows share most of their
// reads), so their variance is inflated. Robust to PF excursions by iteratively reweighted
// smoothing (Huber weights on the measurement residuals). Slips: pipesim's (and a crawler's) slip
// is a slowly varying share of the wheel travel, i.e. a scale change, which the scale state
// follows; a sudden step (a wheel spin) is spread over ~1-2 m. Deterministic (no random numbers).
#include <string>
#include <vector>

#include "pipescan/deploy/poses.hpp"

namespace pipescan::cli {
class OptionSet;
}

namespace pipescan::rfid {

struct SmoothOptions {
  std::string method = "rts";      // rts (encoder + RTS smoother) or off (the PF's rows as they are)
  double scale_walk = 3e-3;        // random walk of the encoder's scale error, per sqrt(m) travelled
  double slip_m = 1e-3;            // position noise of the encoder's increments, m per sqrt(m) travelled
  double scale_prior = 0.05;       // prior std of the encoder's scale error
  double inflate = 1.5;            // PF std multiplier (its consecutive rows are correlated)
  double floor_m = 0.0005;         // added in quadrature to the PF std
  double huber_k = 3;              // residuals beyond this many sigmas are down-weighted (0: no reweighting)
  int iterations = 5;              // reweighting passes

  void register_options(cli::OptionSet& set);  // pflocalise's flags (rfid/pflocalise.cpp)
  void validate() const;  // throws UsageError
};

struct SmoothStats {
  bool applied = false;
  std::string reason;           // why not applied (empty when applied)
  long rows = 0;
  long outlier_rows = 0;        // PF rows down-weighted in the last pass
  double scale_end = 0;         // the encoder scale error at the end (smoothed), and its std
  double scale_end_std = 0;
  double max_change_m = 0;      // largest |smoothed - PF|
};

// pf: the PF's rows (t_s non-decreasing); encoder: the encoder-only track in chainage
// (deploy::poses_from_encoder; direction applied), interpolated at the rows' times (clamped
// outside its span). Returns rows at the same times with the smoothed chainage and its std.
// Throws DataError on empty input or non-finite values.
std::vector<deploy::PoseSample> smooth_with_encoder(const std::vector<deploy::PoseSample>& pf,
                                                    const std::vector<deploy::PoseSample>& encoder,
                                                    const SmoothOptions& opt, SmoothStats* stats = nullptr);

}  // namespace pipescan::rfid
