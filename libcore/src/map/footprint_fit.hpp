#pragma once
// Internal to defects.cpp: a defect's size by a least-squares fit of a separable tapered-cosine
// (Tukey) surface (docs/defects.md#measures-of-a-defect). Ceres lives in footprint_fit.cpp only.
#include <vector>

namespace pipescan::map::detail {

// h(x, y) = amplitude T(x - x0; length, alpha_x) T(y - y0; width, alpha_y) + offset, where
// T(u; L, a) is 1 for |u| <= (1 - a) L / 2, 0 for |u| >= L / 2 and a raised-cosine taper between:
// a = 1 is a raised cosine (pipesim's bumps), a -> 0 a flat plate with sharp edges. The taper
// itself is the raised cosine blended with a straight line by linear in [0, 1]: a = 1 with
// linear = 1 is a triangle (pipesim's prism), so all three of pipesim's profiles are in the family.
struct TukeySurface {
  bool ok = false;
  double amplitude = 0, x0_mm = 0, y0_mm = 0, length_mm = 0, width_mm = 0, alpha_x = 1, alpha_y = 1, offset = 0;
  double linear = 0;  // the taper's form: 0 raised cosine, 1 straight (a triangle when alpha is 1)
  double rms = 0;  // robust residual
  double cost = 0;  // the robust cost (Ceres's final cost)
};

struct SurfaceSample {
  double x_mm, y_mm, z;  // z: the deviation with the defect's sign (its top positive)
};

// Fits from three starts (cosine, flat, triangle) and keeps the better; `scale_mm` is the robust loss's
// scale (the noise). length0/width0: starting sizes (> 0).
TukeySurface fit_tukey_surface(const std::vector<SurfaceSample>& samples, double amplitude0, double length0_mm,
                               double width0_mm, double scale_mm);

// One taper form (`linear`: 1 straight, 0 cosine) refitted from `start` (a fit_tukey_surface
// result): the peak model of a ridge, on the rings' own cells (the rows between them are chords,
// low at an apex).
TukeySurface refit_surface(const std::vector<SurfaceSample>& samples, const TukeySurface& start, double linear,
                           double scale_mm);

// A straight taper replaces the cosine only when it lowers the robust cost by more than this many
// noise variances (the noise sigma taken as half the loss scale).
constexpr double kLinearMarginVariances = 10;
// That margin as a cost, for the robust loss scale `scale_mm` (noise sigma = half of it).
inline double linear_margin(double scale_mm) { return kLinearMarginVariances * 0.25 * scale_mm * scale_mm; }

// The 1-D form: h(t) = amplitude T(t - t0; length, alpha) + offset over (t, z) samples (a
// profile averaged across the other direction).
struct TukeyProfile {
  bool ok = false;
  double amplitude = 0, t0_mm = 0, length_mm = 0, alpha = 1, offset = 0, linear = 0;
};
TukeyProfile fit_tukey_profile(const std::vector<double>& t_mm, const std::vector<double>& z, double amplitude0,
                               double length0_mm, double scale_mm);

}  // namespace pipescan::map::detail
