// align-scans, step 3b: the windows along the pipe and the axial result (align/stages.hpp,
// docs/align.md#windows, docs/align.md#uncertainty).
#include <algorithm>
#include <cmath>
#include <vector>

#include "pipescan/align/stages.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/io/csv.hpp"

namespace pipescan::align {

namespace {

// The windows replace the one shift only where they see it vary by more than their sampling
// noise: each window's shift scatters by up to the sampling floor f = d / sqrt(12) (d the
// coarser ring spacing, at least the grid step) about a constant offset, so the windows are
// applied when their RMS about the one shift exceeds f (chi^2 per window above 1; at least 3
// windows), or one of them is off by more than 3 f (a local jump). For a constant offset the
// whole overlap at once is the better estimate (more features), and a window is noisier.
void decide_windows(const map::Grid& ga, const map::Grid& gb, double shift_mm, Refinement& r) {
  const double d_mm = std::max(ga.ring_spacing_mm, gb.ring_spacing_mm);
  r.sampling_floor_mm = std::max(d_mm, ga.step_mm) / std::sqrt(12.0);
  int n = 0;
  for (const WindowShift& w : r.field.windows) {
    if (!w.ok) continue;
    if (std::abs(w.shift_mm - shift_mm) > 3 * r.sampling_floor_mm) r.applied = true;
    r.rms_about_global_mm += std::pow(w.shift_mm - shift_mm, 2);
    ++n;
  }
  r.rms_about_global_mm = n ? std::sqrt(r.rms_about_global_mm / n) : 0;
  if (n >= 3 && r.rms_about_global_mm > r.sampling_floor_mm) r.applied = true;
}

// The axial result: the windows' shift at the pipe axis (mean over the accepted windows), its
// range along the pipe, and an uncertainty from the windows themselves.
void axial_result(const map::Grid& ga, const map::Grid& gb, const Correlation& cor, double shift_mm, Refinement& r) {
  r.axis_mean_mm = shift_mm, r.axis_min_mm = shift_mm, r.axis_max_mm = shift_mm, r.axis_sigma_mm = NAN;
  r.tilt_mean_mm = 0;
  std::vector<const WindowShift*> acc;
  for (const WindowShift& w : r.field.windows)
    if (w.ok) acc.push_back(&w);
  if (!acc.empty() && !r.applied) {
    // One shift applied: the windows' spread about it is its error.
    double s2 = 0;
    for (const WindowShift* w : acc) s2 += std::pow(w->shift_mm - shift_mm, 2) + w->sigma_mm * w->sigma_mm;
    r.axis_sigma_mm = std::sqrt(s2 / double(acc.size()));
    r.axis_min_mm = r.axis_max_mm = shift_mm;
    for (const WindowShift* w : acc) r.tilt_mean_mm += std::hypot(w->tilt_sin_mm, w->tilt_cos_mm) / double(acc.size());
  } else if (!acc.empty()) {
    double s = 0, s2 = 0, d2 = 0, t = 0;
    r.axis_min_mm = 1e300, r.axis_max_mm = -1e300;
    for (size_t k = 0; k < acc.size(); ++k) {
      s += acc[k]->shift_mm;
      s2 += acc[k]->sigma_mm * acc[k]->sigma_mm;
      t += std::hypot(acc[k]->tilt_sin_mm, acc[k]->tilt_cos_mm);
      r.axis_min_mm = std::min(r.axis_min_mm, acc[k]->shift_mm);
      r.axis_max_mm = std::max(r.axis_max_mm, acc[k]->shift_mm);
      if (k) d2 += std::pow(acc[k]->shift_mm - acc[k - 1]->shift_mm, 2);
    }
    r.axis_mean_mm = s / double(acc.size());
    r.tilt_mean_mm = t / double(acc.size());
    // Neighbouring windows share half their rows and the same systematic errors: the typical
    // single window's sigma, not divided by the count; the successive-difference spread (robust
    // to a real trend) when it is larger.
    r.axis_sigma_mm = std::sqrt(s2 / double(acc.size()));
    if (acc.size() > 1) r.axis_sigma_mm = std::max(r.axis_sigma_mm, std::sqrt(d2 / double(acc.size() - 1) / 2));
  }
  // Rings d apart sample the wall at a phase of their own in each scan: wall texture finer than
  // d is aliased and moves the peak by a fraction of d (measured 0.18 d on pipesim truth,
  // docs/align.md#sampling). Floor: the spread of a uniform phase, d / sqrt(12), of the coarser scan.
  const double d_mm = std::max(ga.ring_spacing_mm, gb.ring_spacing_mm);
  if (!cor.flat && d_mm > 0) {
    const double floor_mm = d_mm / std::sqrt(12.0);
    r.axis_sigma_mm = std::isfinite(r.axis_sigma_mm) ? std::hypot(r.axis_sigma_mm, floor_mm)
                                                     : std::hypot(cor.sigma_shift_mm, floor_mm);
  }
}

}  // namespace

Refinement refine_windows(const map::Grid& ga, const map::Grid& gb, const CoarseResult& coarse, const IcpCheck& icp,
                          const AlignOptions& o) {
  Refinement r;
  const double shift_mm = icp.shift_mm, roll_deg = icp.roll_deg;
  // The shift where it varies along the pipe (an encoder's stretch) and the two rings' relative
  // tilt around the clock.
  r.field.global_mm = shift_mm;
  if (!coarse.correlation.flat) {
    r.field = window_shifts(ga, gb, shift_mm, roll_deg, o, coarse.chunk_mid_m);
    log::info("windows: " + std::to_string(r.field.accepted()) + " of " + std::to_string(r.field.windows.size()) +
              " accepted (--window-m " + io::format_double(o.window_m) + ")");
  }
  decide_windows(ga, gb, shift_mm, r);
  axial_result(ga, gb, coarse.correlation, shift_mm, r);
  return r;
}

}  // namespace pipescan::align
