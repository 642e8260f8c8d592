#pragma once
// align-scans' registration core, on grids (docs/align.md, steps 2-3b and 5): the masked
// normalised cross-correlation of two scans' deviation grids, the windowed refinement along the
// pipe, and scan b resampled onto scan a's cells.
#include <cmath>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "pipescan/align/options.hpp"
#include "pipescan/map/grid.hpp"

namespace pipescan::align {

// The correlation of scan b against scan a (docs/align.md, steps 2-3).
struct Correlation {
  bool ok = false;            // a peak was found inside the search window
  double shift_mm = 0;        // b moves by +shift along chainage
  double roll_deg = 0;        // b's clock angles increase by +roll
  double peak = 0;            // NCC at the peak
  double second = 0;          // best NCC beyond exclusion_mm of the peak (same roll)
  double second_shift_mm = 0;
  double sigma_shift_mm = 0, sigma_roll_deg = 0;  // 1-sigma estimates (docs/align.md#uncertainty)
  double overlap_m = 0;       // common chainage at the peak
  long overlap_cells = 0;
  bool flat = false;          // peak < min_peak or second >= max_second_ratio x peak: refused
  std::string verdict;        // why refused, or "sharp"
  std::vector<std::pair<double, double>> profile;  // (shift_mm, NCC) at the peak's roll, for the report
};
// Cells of `grid` usable for comparison: a radius, and confidence at least min_confidence.
inline bool usable(const map::Grid& grid, int i, int j, double min_confidence) {
  return std::isfinite(grid.radius_mm(i, j)) && grid.confidence(i, j) >= min_confidence;
}
// The correlation's signal: the deviation of usable cells (and not `exclude`d) high-passed along
// chainage (minus its running mean over --highpass-mm, valid cells only), low-passed by
// --lowpass-mm, as doubles for the FFT; `mask` 1 where the signal is valid.
void correlation_signal(const map::Grid& grid, const AlignOptions& options, cv::Mat1d& signal, cv::Mat1d& mask,
                        const cv::Mat1b& exclude);

// Scan b against scan a: deviation grids, masked (confidence >= min_confidence), high-passed.
// `exclude_a`/`exclude_b` (optional, each grid's size, non-zero = left out): cells that differ
// between the scans (a thin spot, a liner-only defect) and would bias the peak.
Correlation correlate(const map::Grid& a, const map::Grid& b, const AlignOptions& options,
                      const cv::Mat1b& exclude_a = cv::Mat1b(), const cv::Mat1b& exclude_b = cv::Mat1b());

// Windowed refinement (docs/align.md#windows): b's axial shift along the pipe and around the
// clock, shift(z, clock) = s0(z) + A(z) sin(clock) + B(z) cos(clock), piecewise linear in z
// between window centres. s0 is the shift at the pipe axis (pose correction, e.g. an encoder's
// stretch); A and B are the relative tilt of the two scans' laser rings (the robots' yaw and
// pitch in the pipe, r x angle: ~1.5 mm per 0.3 deg at 300 mm), which no pose source sees.
struct WindowShift {
  double chainage_m = 0;       // window centre, a's chainage
  double shift_mm = 0;         // s0 (total: the global shift included)
  double tilt_sin_mm = 0, tilt_cos_mm = 0;  // A, B
  double all_mm = 0;           // the window's shift from all columns at once (feature-weighted)
  double peak = 0;             // its NCC
  double sigma_mm = 0;         // 1-sigma of s0: sector-fit residuals and the peak's curvature
  int sectors_used = 0;
  bool ok = false;             // accepted (peak >= min_peak, not at the search edge)
  std::vector<double> sector_mm;  // per sector (NaN: refused)
};
struct ShiftField {
  double global_mm = 0;        // the shift b was loaded with
  std::vector<WindowShift> windows;  // every window, by chainage
  // Total shift (mm) of b at a's chainage z and clock (deg): interpolated over accepted windows,
  // constant beyond the first/last; global_mm when none was accepted.
  double at(double chainage_m, double clock_deg) const;
  double axis_at(double chainage_m) const;  // s0 only
  int accepted() const;
};
// b_at_global: scan b loaded with `global_mm` applied; roll_deg: the correlation's roll; start_m:
// where global_mm was measured (the tracking starts there; NaN: the overlap's middle).
ShiftField window_shifts(const map::Grid& a, const map::Grid& b_at_global, double global_mm, double roll_deg,
                         const AlignOptions& options, double start_m = NAN);

// b's cells resampled onto a's rows and columns after rolling b by roll_deg (linear in clock,
// wrapping; b was loaded with the shift applied). NaN where b has no data. With `field`, b is
// moved further by field.at(z, clock) - field.global_mm (linear between b's rows).
struct Resampled {
  cv::Mat1f radius_mm, deviation_mm, confidence;
};
Resampled resample_onto(const map::Grid& a, const map::Grid& b, double roll_deg, const ShiftField* field = nullptr);

}  // namespace pipescan::align
