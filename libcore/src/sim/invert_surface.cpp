// Water and deposits in the invert as a PipeSurface around the scene's wall (see
// sim/invert_surface.hpp, docs/pipesim.md#invert).
#include "pipescan/sim/invert_surface.hpp"

#include <algorithm>
#include <cmath>

#include "pipescan/core/math.hpp"
#include "pipescan/sim/robot.hpp"

namespace pipescan::sim {

namespace {

// Slack on the wall's radius bounds where they decide that the floor or the wall is nearer.
constexpr double kBoundMarginMm = 1.0;

// The bore's radius at 6 o'clock from the cross-section shape (the ovality ellipse, less the
// liner's mean thickness when lined): where depths and heights are measured from.
double bore_invert_radius_mm(const Scene& scene) {
  const PipeSpec& p = scene.pipe;
  const double a = (p.major_mm > 0 ? p.major_mm : p.nominal_diameter_mm) / 2;
  const double b = (p.minor_mm > 0 ? p.minor_mm : p.nominal_diameter_mm) / 2;
  const double phi = (180.0 - p.ovality_axis_deg) * kDeg;
  const double c = std::cos(phi), s = std::sin(phi);
  const double r = a * b / std::sqrt(b * b * c * c + a * a * s * s);
  return scene.lined() ? r - scene.liner.thickness_mm : r;
}

// A deposit's nominal height at a chainage: the plateau with its cosine ramps.
double deposit_height_mm(const Sediment& d, double chainage_m) {
  const double half = d.length_mm / 2, u = std::abs(chainage_m - d.chainage_m) * 1000.0;
  if (u >= half) return 0;
  const double e = half - u;
  if (d.ramp_mm <= 0 || e >= d.ramp_mm) return d.height_mm;
  return d.height_mm * 0.5 * (1 - std::cos(kPi * e / d.ramp_mm));
}

// RMS of a noise field over a deterministic grid, to scale it to a roughness.
double noise_rms(const WallNoise& n) {
  double sum = 0;
  int k = 0;
  for (int i = 0; i < 200; ++i)
    for (int j = 0; j < 60; ++j) {
      const double v = n(i * 0.0071 + 0.0013, 150.0 + j * 1.0 + 0.37);
      sum += v * v;
      ++k;
    }
  return std::sqrt(sum / k);
}

// Whether clock angles [from, from + span] meet the lower half (90, 270) deg.
bool meets_lower_half(double from_deg, double span_deg) {
  if (span_deg >= 180) return true;
  double a = std::fmod(from_deg, 360.0);
  if (a < 0) a += 360;
  const double b = a + span_deg;
  return (b > 90 && a < 270) || (b > 450 && a < 630);
}

}  // namespace

InvertSurface::InvertSurface(const Scene& scene, const PipeSurface& wall)
    : wall_(wall), water_(scene.invert.water), sediment_(scene.invert.sediment) {
  invert_r_ = bore_invert_radius_mm(scene);
  lo_m_ = scene.pipe.chainage1_m();
  hi_m_ = scene.pipe.chainage0_m;
  if (water_.given) {
    max_level_mm_ = std::max(water_.depth_mm, water_.depth_end_mm);
    lo_m_ = water_.from_m;
    hi_m_ = water_.to_m;
  }
  for (size_t i = 0; i < sediment_.size(); ++i) {
    const Sediment& d = sediment_[i];
    WallNoise n(derive_seed(scene.pipe.geometry_seed, "sediment", i), d.roughness_length_mm, invert_r_);
    const double rms = noise_rms(n);
    sediment_noise_.push_back(n);
    // WallNoise is in [-1, 1]: the top's highest point is the height plus roughness / rms.
    max_level_mm_ = std::max(max_level_mm_, d.height_mm + (rms > 0 ? d.roughness_mm / rms : 0));
    lo_m_ = std::min(lo_m_, d.chainage_m - d.length_mm / 2000.0);
    hi_m_ = std::max(hi_m_, d.chainage_m + d.length_mm / 2000.0);
    noise_scale_.push_back(rms > 0 ? d.roughness_mm / rms : 0);
  }
  min_r_ = std::min(wall_.min_radius_mm(), invert_r_ - max_level_mm_);
  // The floor r = (invert_r - level) / -cos(theta) is beyond the wall's outer bound (with
  // kBoundMarginMm to spare) wherever -cos(theta) < (invert_r - max_level) / r_max.
  const double num = invert_r_ - max_level_mm_, den = wall_.max_radius_mm() + kBoundMarginMm;
  if (!(num > 0) || !(den > 0)) floor_half_deg_ = 90;
  else if (num >= den) floor_half_deg_ = -1;
  else floor_half_deg_ = std::acos(num / den) / kDeg + 0.01;
}

double InvertSurface::water_depth_mm(double chainage_m) const {
  if (!water_.given || chainage_m < water_.from_m || chainage_m > water_.to_m) return 0;
  const double span = water_.to_m - water_.from_m;
  const double f = span > 0 ? (chainage_m - water_.from_m) / span : 0;
  return water_.depth_mm + f * (water_.depth_end_mm - water_.depth_mm);
}

double InvertSurface::sediment_height_mm(double chainage_m) const {
  double h = 0;
  for (const Sediment& d : sediment_) h = std::max(h, deposit_height_mm(d, chainage_m));
  return h;
}

double InvertSurface::level_mm(double chainage_m, double clock_deg, Kind* kind) const {
  double deposit = 0;
  for (size_t i = 0; i < sediment_.size(); ++i) {
    const Sediment& d = sediment_[i];
    const double h = deposit_height_mm(d, chainage_m);
    if (h <= 0) continue;
    // The roughness tapers with the ramps, so a deposit meets the invert at its ends.
    const double top = h + (h / d.height_mm) * noise_scale_[i] * sediment_noise_[i](chainage_m, clock_deg);
    deposit = std::max(deposit, top);
  }
  const double water = water_depth_mm(chainage_m);
  if (kind) *kind = water >= deposit ? Kind::Water : Kind::Deposit;
  return std::max(water, deposit);
}

double InvertSurface::floor_radius_mm(double level_mm, double clock_deg) const {
  const double c = -std::cos(clock_deg * kDeg);  // the floor is only below the axis
  if (!(level_mm > 0) || !(c > 0)) return kInfMm;
  return (invert_r_ - level_mm) / c;
}

// The nearer of the wall and the floor; the floor below the wall's inner bound needs no wall.
double InvertSurface::radius_mm(double chainage_m, double clock_deg) const {
  if (!floor_may_show(chainage_m, clock_deg)) return wall_.radius_mm(chainage_m, clock_deg);
  const double rf = floor_radius_mm(level_mm(chainage_m, clock_deg, nullptr), clock_deg);
  if (rf < wall_.min_radius_mm() - kBoundMarginMm) return rf;
  return std::min(wall_.radius_mm(chainage_m, clock_deg), rf);
}

InvertSurface::Kind InvertSurface::kind(double chainage_m, double clock_deg) const {
  if (!floor_may_show(chainage_m, clock_deg)) return Kind::Wall;
  Kind k = Kind::Wall;
  const double rf = floor_radius_mm(level_mm(chainage_m, clock_deg, &k), clock_deg);
  if (rf < wall_.min_radius_mm() - kBoundMarginMm) return k;
  return rf < wall_.radius_mm(chainage_m, clock_deg) ? k : Kind::Wall;
}

SurfaceSample InvertSurface::floor_sample(Kind k, double chainage_m, double clock_deg) const {
  SurfaceSample s;
  if (k == Kind::Water) {
    for (int i = 0; i < 3; ++i) s.rgb[i] = water_.rgb[size_t(i)];
    s.ir_reflectance = float(water_.ir_reflectance);
    s.specular = float(water_.specular);
    return s;
  }
  // The deposit that is highest here gives the colour, with a little texture from its noise.
  size_t best = 0;
  double top = -1;
  for (size_t i = 0; i < sediment_.size(); ++i) {
    const double h = deposit_height_mm(sediment_[i], chainage_m);
    if (h > top) top = h, best = i;
  }
  const Sediment& d = sediment_[best];
  const double tex = 1 + 0.25 * sediment_noise_[best](chainage_m * 3.1, clock_deg * 3.1);
  for (int i = 0; i < 3; ++i) s.rgb[i] = float(std::clamp(d.rgb[size_t(i)] * tex, 0.0, 1.0));
  s.ir_reflectance = float(std::clamp(d.ir_reflectance * tex, 0.0, 1.0));
  return s;
}

SurfaceSample InvertSurface::sample(double chainage_m, double clock_deg) const {
  const Kind k = kind(chainage_m, clock_deg);
  if (k == Kind::Wall) return wall_.sample(chainage_m, clock_deg);
  SurfaceSample s = floor_sample(k, chainage_m, clock_deg);
  s.radius_mm = radius_mm(chainage_m, clock_deg);
  return s;
}

SurfaceSample InvertSurface::appearance(double chainage_m, double clock_deg) const {
  const Kind k = kind(chainage_m, clock_deg);
  if (k == Kind::Wall) return wall_.appearance(chainage_m, clock_deg);
  return floor_sample(k, chainage_m, clock_deg);
}

PipeSurface::RadiusBounds InvertSurface::radius_bounds(double chainage_lo_m, double chainage_hi_m,
                                                       double clock_from_deg, double clock_span_deg) const {
  RadiusBounds b = wall_.radius_bounds(chainage_lo_m, chainage_hi_m, clock_from_deg, clock_span_deg);
  const double lo = std::min(chainage_lo_m, chainage_hi_m), hi = std::max(chainage_lo_m, chainage_hi_m);
  // The floor's radius is at least invert - level (straight below the axis, where -cos = 1).
  if (hi >= lo_m_ && lo <= hi_m_ && meets_lower_half(clock_from_deg, clock_span_deg))
    b.min_mm = std::min(b.min_mm, invert_r_ - max_level_mm_);
  return b;
}

}  // namespace pipescan::sim
