#pragma once
// Ray casting against the pipe wall, for the renderer (render.cpp, render_ir.cpp,
// render_rgb.cpp): the wall as r = radius_mm(z, theta), the bounding cylinders, and the
// root finding of a ray's first hit (docs/rendering.md). Private to libcore/src/sim.
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>

#include "pipescan/core/math.hpp"
#include "pipescan/sim/render.hpp"
#include "pipescan/sim/world.hpp"

namespace pipescan::sim::detail {

using V3 = Eigen::Vector3d;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Ray-casting constants (documented in docs/rendering.md).
constexpr double kMaxRangeMm = 20000;          // beyond 20 m the robot's light is < 0.1 grey level
constexpr double kBoundsSnapMm = 5;            // radius_bounds() windows, snapped outward (Wall::bounds)
constexpr double kBoundsSnapDeg = 1;
constexpr int kMaxMarchSteps = 64;

// atan2(a, b) without the libm call, which was a sixth of a frame: octant reduction to
// t = min/max in [0, 1], then t' = (t - c) / (1 + t c) about the nearest c = tan(k pi/16),
// |t'| <= tan(pi/32), and atan's odd series to t'^15 (remainder < 1e-18). Agrees with
// std::atan2 to a few 1e-16 rad (2e-14 mm on the wall). Zeros and NaN go to std::atan2.
inline double fast_atan2(double a, double b) {
  const double aa = std::abs(a), ab = std::abs(b);
  const double mx = std::max(aa, ab), mn = std::min(aa, ab);
  if (!(mn > 0) || !(mx < kInf)) return std::atan2(a, b);
  static constexpr double kTan[5] = {0.0, 0.19891236737965800691, 0.41421356237309504880,
                                     0.66817863791929891999, 1.0};
  // Nearest node to t = mn / mx (the boundaries are tan((k + 1/2) pi/16)), then
  // u = (t - c) / (1 + t c) with the one division.
  const int k = int(mn > 0.098491403357164253 * mx) + int(mn > 0.30334668360734239 * mx) +
                int(mn > 0.53451113595079150 * mx) + int(mn > 0.82067879082866033 * mx);
  const double c = kTan[k];
  const double u = (mn - c * mx) / (mx + c * mn);
  const double z = u * u, z2 = z * z, z4 = z2 * z2;
  // 1 - z/3 + z^2/5 - ... - z^7/15, by Estrin's scheme (short dependency chains).
  const double p = (1 - z * (1.0 / 3)) + z2 * (1.0 / 5 - z * (1.0 / 7)) +
                   z4 * ((1.0 / 9 - z * (1.0 / 11)) + z2 * (1.0 / 13 - z * (1.0 / 15)));
  double r = k * (kPi / 16) + u * p;  // atan(mn / mx), [0, pi/4]
  if (aa > ab) r = 0.5 * kPi - r;
  if (b < 0) r = kPi - r;
  return a < 0 ? -r : r;
}

// clock_deg_of(p) (world.cpp), inline and on fast_atan2: the clock angle of every wall
// probe the ray caster makes.
inline double clock_deg(const Eigen::Vector3d& p) {
  double deg = fast_atan2(p.x(), -p.y()) * (180.0 / kPi);
  if (deg < 0) deg += 360.0;
  if (deg >= 360.0) deg -= 360.0;
  return deg;
}

// Distance along a ray from inside a z-axis cylinder of radius r to where it leaves it.
// Returns 0 when the origin is already at or outside r, +inf for rays along the axis.
inline double cylinder_exit(const V3& o, const V3& d, double r) {
  const double a = d.x() * d.x() + d.y() * d.y();
  const double c = o.x() * o.x() + o.y() * o.y() - r * r;
  if (c >= 0) return 0;
  if (a < 1e-14) return kInf;
  const double b = o.x() * d.x() + o.y() * d.y();  // half of the linear coefficient
  const double sq = std::sqrt(b * b - a * c);
  return b <= 0 ? (-b + sq) / a : -c / (b + sq);  // the cancellation-free form of the + root
}

// Bilinear interpolation of the per-pixel-centre ray table at a continuous pixel position
// (sub-pixel rays); the table is smooth at the 1/3-pixel scale, so the error is ~1e-5 px.
inline V3 interp_ray(const RayTable& t, double x, double y) {
  const int x0 = std::clamp(int(std::floor(x)), 0, t.width() - 2);
  const int y0 = std::clamp(int(std::floor(y)), 0, t.height() - 2);
  const double ax = x - x0, ay = y - y0;
  const cv::Vec3f& r00 = t.ray(x0, y0);
  const cv::Vec3f& r10 = t.ray(x0 + 1, y0);
  const cv::Vec3f& r01 = t.ray(x0, y0 + 1);
  const cv::Vec3f& r11 = t.ray(x0 + 1, y0 + 1);
  V3 v;
  for (int k = 0; k < 3; ++k)
    v[k] = (1 - ay) * ((1 - ax) * r00[k] + ax * r10[k]) + ay * ((1 - ax) * r01[k] + ax * r11[k]);
  return v.normalized();
}

inline V3 to_v3(const cv::Vec3f& r) { return V3(r[0], r[1], r[2]); }

// Where a ray reaches radius r going outward, from s on: s itself when it is there already,
// else the larger root of rho(s) = r (rho is convex along the ray, so from any s with rho < r
// it stays below r until that root); +inf for a ray along the axis.
inline double reach(const V3& o, const V3& d, double s, double r) {
  const double px = o.x() + s * d.x(), py = o.y() + s * d.y();
  if (px * px + py * py >= r * r) return s;
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a < 1e-14) return kInf;
  const double b = o.x() * d.x() + o.y() * d.y();
  const double c = o.x() * o.x() + o.y() * o.y() - r * r;
  const double sq = std::sqrt(std::max(0.0, b * b - a * c));
  return std::max(s, b <= 0 ? (-b + sq) / a : -c / (b + sq));  // the cancellation-free larger root
}


// The part of a ray that holds its first wall hit, if it has one before kMaxRangeMm:
// f < 0 (air) before `lo`, and f >= 0 at `hi` unless hi == kMaxRangeMm. lo = +inf: no hit
// in range. `exact`: the wall is a cylinder there, so the hit is `lo` itself.
struct Span {
  double lo = kInf, hi = kInf;
  bool exact = false;
  bool hit() const { return lo < kMaxRangeMm; }
};

// Ray casting against the wall. For a cylinder (min == max radius) the hit is analytic; for a
// general wall the ray is marched through the shell between the bounding cylinders and the
// first sign change of f(s) = |p_perp(s)| - r(z(s), theta(s)) is refined by Illinois regula
// falsi, so defect shapes are those of radius_mm() itself. The shell is that of the
// surface's radius_bounds() over the chainages the ray crosses it at (span()), so a ray
// through a plain stretch of wall marches ~1 mm of relief, not the deepest defect's depth.
class Wall {
 public:
  Wall(const PipeSurface& s, double tol_mm)
      : s_(s), rmin_(s.min_radius_mm()), rmax_(s.max_radius_mm()), cylinder_(rmax_ - rmin_ < 1e-9), tol_(tol_mm),
        id_(next_id()) {}
  double rmin() const { return rmin_; }
  double rmax() const { return rmax_; }
  bool cylinder() const { return cylinder_; }
  const PipeSurface& surface() const { return s_; }

  double f(const V3& o, const V3& d, double s) const {
    const V3 p = o + s * d;
    return std::sqrt(p.x() * p.x() + p.y() * p.y()) - s_.radius_mm(p.z() * 1e-3, clock_deg(p));
  }
  double radius_at(const V3& p) const { return s_.radius_mm(p.z() * 1e-3, clock_deg(p)); }

  // The global shell first, then twice the local bounds over the window of wall (chainages
  // and clock angles) that what is left of it spans; each pass can only shrink the window.
  // Along [lo, hi] the ray moves away from the axis, so its clock angle turns one way (the
  // sign of (p x d).z) by at most (pi/2) chord / rho(lo) (the angle a chord subtends from a
  // point at least rho(lo) from it): one atan2 for the window, which stays valid for the
  // second pass.
  Span span(const V3& o, const V3& d) const {
    Span sp;
    const double lo = cylinder_exit(o, d, rmin_);
    if (!(lo < kMaxRangeMm)) return sp;
    sp.lo = lo;
    if (cylinder_) {
      sp.hi = lo;
      sp.exact = true;
      return sp;
    }
    sp.hi = std::min(reach(o, d, lo, rmax_), kMaxRangeMm);
    const V3 p = o + lo * d;
    const double rho = std::sqrt(p.x() * p.x() + p.y() * p.y());
    const double turn_deg = std::min(360.0, (0.5 * kPi) * (sp.hi - sp.lo) / rho * (180.0 / kPi) * (1 + 1e-9) + 1e-9);
    const double th = clock_deg(p);
    const double from = (p.x() * d.y() - p.y() * d.x()) >= 0 ? th : th - turn_deg;
    for (int pass = 0; pass < 2 && !sp.exact; ++pass) {
      const PipeSurface::RadiusBounds b =
          bounds(pass, o.z() + sp.lo * d.z(), o.z() + sp.hi * d.z(), from, turn_deg);
      const double l = reach(o, d, sp.lo, std::max(b.min_mm, rmin_));
      if (!(l <= sp.hi)) return Span{};  // still in the air at kMaxRangeMm
      const double h = std::min(sp.hi, reach(o, d, l, std::min(b.max_mm, rmax_)));
      sp.lo = l;
      sp.hi = h;
      sp.exact = b.max_mm - b.min_mm < 1e-9;
    }
    return sp;
  }

  // First sign change of f after sa (where f(sa) = fa < 0) up to sb, in steps of about
  // `step` (at most max_steps); NaN when the ray is still in the air at sb. Features
  // narrower than a step along the ray may be stepped over.
  double march(const V3& o, const V3& d, double sa, double fa, double sb, double step, int max_steps) const {
    const double s0 = sa;
    const int n = std::clamp(int(std::ceil((sb - s0) / step)), 1, max_steps);
    for (int i = 1; i <= n; ++i) {
      const double s1 = s0 + (sb - s0) * double(i) / n;
      const double f1 = f(o, d, s1);
      if (f1 >= 0) return refine(o, d, sa, fa, s1, f1);
      // A wall sitting exactly on the outer bound gives f = -1e-13 there: still a hit.
      if (f1 > -tol_) return s1;
      sa = s1;
      fa = f1;
    }
    return std::numeric_limits<double>::quiet_NaN();
  }

  // First hit in [sp.lo, s_end] (s_end <= sp.hi); NaN when there is none.
  double first_hit(const V3& o, const V3& d, const Span& sp, double s_end, double step, int max_steps) const {
    if (!(sp.lo <= s_end)) return std::numeric_limits<double>::quiet_NaN();
    if (sp.exact) return sp.lo;
    const double fa = f(o, d, sp.lo);
    if (fa >= 0) return sp.lo;
    return march(o, d, sp.lo, fa, s_end, step, max_steps);
  }

  // First hit when only hits inside [s_near, s_far] matter (the laser slab): one probe at
  // s_near rejects rays that meet the wall before it, a coarse march looks for occluders
  // in front, a fine one for the hit inside. NaN when the hit is not in [s_near, s_far].
  double hit_in(const V3& o, const V3& d, const Span& sp, double s_near, double s_far, double coarse,
                double fine) const {
    constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
    if (sp.exact) return (sp.lo >= s_near && sp.lo <= s_far) ? sp.lo : kNaN;
    if (s_far < sp.lo) return kNaN;
    if (s_near <= sp.lo) return first_hit(o, d, sp, s_far, fine, kMaxMarchSteps);
    const double fn = f(o, d, s_near);
    if (fn >= 0) return kNaN;  // f(lo) <= 0 <= f(s_near): a root before the slab
    const double flo = f(o, d, sp.lo);
    if (flo >= 0 || !std::isnan(march(o, d, sp.lo, flo, s_near, coarse, kMaxMarchSteps))) return kNaN;
    return march(o, d, s_near, fn, s_far, fine, kMaxMarchSteps);
  }

  // Root near a guess (sub-rays of a pixel whose centre ray hit at `s_guess`, or the
  // neighbouring pixel's hit): bracket by stepping `step` either way, then refine. Falls
  // back to the full march when there is no bracket close by. +inf: no hit in range.
  double near_hit(const V3& o, const V3& d, double s_guess, double step) const {
    return near_hit(o, d, span(o, d), s_guess, step);
  }
  double near_hit(const V3& o, const V3& d, const Span& sp, double s_guess, double step) const {
    if (!sp.hit()) return kInf;
    if (sp.exact) return sp.lo;
    const double s_lo = sp.lo, s_hi = sp.hi;
    double s0 = std::clamp(s_guess, s_lo, s_hi);
    double f0 = f(o, d, s0);
    const int kTries = 4;
    if (f0 < 0) {
      for (int i = 0; i < kTries; ++i) {
        const double s1 = std::min(s0 + step, s_hi);
        const double f1 = f(o, d, s1);
        if (f1 >= 0) return refine(o, d, s0, f0, s1, f1);
        if (f1 > -tol_ || s1 >= s_hi) return s1;  // on the outer bound: see march
        s0 = s1;
        f0 = f1;
      }
    } else {
      for (int i = 0; i < kTries; ++i) {
        const double s1 = std::max(s0 - step, s_lo);
        const double f1 = f(o, d, s1);
        if (f1 < 0) return refine(o, d, s1, f1, s0, f0);
        if (s1 <= s_lo) return s_lo;
        s0 = s1;
        f0 = f1;
      }
    }
    const double s = first_hit(o, d, sp, s_hi, step, kMaxMarchSteps);
    return std::isnan(s) ? s_hi : s;
  }

  // Outward unit normal (away from the axis) of F = rho - r(z, theta) at a wall point.
  V3 normal(const V3& p) const {
    const double rho = std::sqrt(p.x() * p.x() + p.y() * p.y());
    const V3 rhat(p.x() / rho, p.y() / rho, 0);
    if (cylinder_) return rhat;
    const double th = clock_deg(p), z_m = p.z() * 1e-3;
    constexpr double h = 0.25;  // mm: small against defect sizes, large against rounding
    const double dth_deg = h / rho * 180.0 / kPi;
    const double dr_dz = (s_.radius_mm(z_m + h * 1e-3, th) - s_.radius_mm(z_m - h * 1e-3, th)) / (2 * h);
    const double dr_ds = (s_.radius_mm(z_m, th + dth_deg) - s_.radius_mm(z_m, th - dth_deg)) / (2 * h);
    const double t = th * kPi / 180.0;
    const V3 that(std::cos(t), std::sin(t), 0);  // direction of increasing clock angle
    return (rhat - dr_dz * V3::UnitZ() - dr_ds * that).normalized();
  }

 private:
  double refine(const V3& o, const V3& d, double sa, double fa, double sb, double fb) const {
    int side = 0;
    for (int it = 0; it < 60; ++it) {
      const double s = (fb - fa) != 0 ? sb - fb * (sb - sa) / (fb - fa) : 0.5 * (sa + sb);
      const double fs = f(o, d, s);
      if (std::abs(fs) < tol_ || sb - sa < tol_) return s;
      if (fs < 0) {
        sa = s;
        fa = fs;
        if (side == -1) fb *= 0.5;  // Illinois: keeps the stale end from stalling convergence
        side = -1;
      } else {
        sb = s;
        fb = fs;
        if (side == +1) fa *= 0.5;
        side = +1;
      }
    }
    return 0.5 * (sa + sb);
  }

  // radius_bounds() over the window snapped outward to kBoundsSnapMm x kBoundsSnapDeg, and
  // kept per thread for the next ray: neighbouring pixels' windows mostly snap alike, and
  // a surface's bounds change only from cell to cell (the ScenePipeSurface's are 50 mm x
  // 10 deg). A result is a pure function of (wall, snapped window), so which pixel filled
  // the cache, and on which thread, cannot change a byte. `slot`: one entry per span pass.
  PipeSurface::RadiusBounds bounds(int slot, double z0_mm, double z1_mm, double from_deg, double span_deg) const {
    struct Entry {
      uint64_t wall = 0;
      int64_t z0 = 0, z1 = -1, c0 = 0, c1 = -1;
      PipeSurface::RadiusBounds b{0, 0};
    };
    thread_local Entry cache[2];
    if (!(std::abs(z0_mm) < 1e12 && std::abs(z1_mm) < 1e12 && std::abs(from_deg) < 1e6 && span_deg >= 0))
      return s_.radius_bounds(z0_mm * 1e-3, z1_mm * 1e-3, from_deg, span_deg);  // NaN or absurd: no cache
    const int64_t z0 = int64_t(std::floor(std::min(z0_mm, z1_mm) / kBoundsSnapMm));
    const int64_t z1 = int64_t(std::ceil(std::max(z0_mm, z1_mm) / kBoundsSnapMm));
    int64_t c0 = int64_t(std::floor(from_deg / kBoundsSnapDeg));
    int64_t c1 = int64_t(std::ceil((from_deg + span_deg) / kBoundsSnapDeg));
    if (double(c1 - c0) * kBoundsSnapDeg >= 360) c0 = 0, c1 = int64_t(std::ceil(360 / kBoundsSnapDeg));
    Entry& e = cache[slot];
    if (e.wall != id_ || e.z0 != z0 || e.z1 != z1 || e.c0 != c0 || e.c1 != c1) {
      e.wall = id_;
      e.z0 = z0, e.z1 = z1, e.c0 = c0, e.c1 = c1;
      e.b = s_.radius_bounds(double(z0) * kBoundsSnapMm * 1e-3, double(z1) * kBoundsSnapMm * 1e-3,
                             double(c0) * kBoundsSnapDeg, double(c1 - c0) * kBoundsSnapDeg);
    }
    return e.b;
  }
  static uint64_t next_id() {
    static std::atomic<uint64_t> n{0};
    return ++n;
  }

  const PipeSurface& s_;
  double rmin_, rmax_;
  bool cylinder_;
  double tol_;  // root tolerance, mm
  uint64_t id_;  // unique per Wall (the bounds cache's key)
};

}  // namespace pipescan::sim::detail
