// Image formation for pipesim (docs/rendering.md): per-pixel ray casting against the exact
// wall r = radius_mm(z, theta), the laser sheet integrated over each pixel's footprint, and a
// counter-based RNG so that images depend on the seed only, never on the thread split.
#include "pipescan/sim/render.hpp"
#include "pipescan/core/math.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <exception>
#include <thread>
#include <cmath>
#include <limits>
#include <sstream>

#include "pipescan/core/error.hpp"

namespace pipescan::sim {

namespace {

using V3 = Eigen::Vector3d;
constexpr double kInf = std::numeric_limits<double>::infinity();

// Rendering constants (documented in docs/rendering.md).
constexpr double kSheetHalfWidthSigmas = 6.0;  // exp(-18): the sheet's tail is below 1e-7 of its peak
constexpr int kIrSuper = 3;                    // 3x3 sub-rays per laser pixel: the pixel integral
constexpr int kRgbSuper = 2;                   // 2x2 sub-rays on colour edges only: 1/4 px
constexpr double kRgbEdgeLinear = 0.02;        // neighbour difference that may mark an edge pixel,
constexpr double kRgbEdgeChroma = 0.02;        //   when their chromaticities differ by this much
constexpr double kRgbEdgeRatio = 1.3;          //   or their brightness by this factor (colour_edge)
constexpr double kRgbPlaneFit = 0.05;          // neighbours off the tangent plane, in pixel footprints
constexpr double kSpeckleCellMm = 0.5;         // speckle grain on the wall, ~ one pixel footprint
constexpr double kMaxRangeMm = 20000;          // beyond 20 m the robot's light is < 0.1 grey level
// Root tolerances (radial mm, and along the ray). Laser: 1e-4 mm is ~2e-4 of a pixel
// footprint (>= 0.5 mm on the wall at the laser's range) and ~1e-4 of the sheet's sigma, so
// the ring's centroid moves by < 1e-3 px (the truth tests measure 0.005-0.04 px, set by the
// pixel integral); a tighter one only buys Illinois iterations.
constexpr double kIrRootTolMm = 1e-4;
// Colour: 1 um. The hits also give the RGB normals (neighbours' hits ~1 mm apart), where
// 1e-3 mm is a 0.1 % shading error.
constexpr double kRgbRootTolMm = 1e-3;
constexpr double kBoundsSnapMm = 5;            // radius_bounds() windows, snapped outward (Wall::bounds)
constexpr double kBoundsSnapDeg = 1;
constexpr int kMaxMarchSteps = 64;
constexpr int kRgbMaxMarchSteps = 24;
constexpr int kRgbOcclusionProbes = 3;         // checks in front of a hit found from the neighbour's
constexpr int kRgbDirectMarchSteps = 3;        // brackets up to this many steps are marched outright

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

// Counter-based randomness: a value depends only on (seed, stream, index).
inline uint64_t hash3(uint64_t seed, uint64_t a, uint64_t b) {
  return splitmix64(splitmix64(splitmix64(seed) ^ a) ^ (b * 0xD1B54A32D192ED03ull));
}
// Per image: key = stream_key(seed, stream) once, then one mix per pixel.
inline uint64_t stream_key(uint64_t seed, uint64_t stream) { return splitmix64(splitmix64(seed) ^ stream); }
inline uint64_t pixel_hash(uint64_t key, uint64_t idx) { return splitmix64(key ^ (idx * 0xD1B54A32D192ED03ull)); }
enum Stream : uint64_t { kStreamLeft = 1, kStreamRight = 2, kStreamRgb = 3, kStreamSpeckle = 0x5bec };

// Standard normal quantiles at 2^16 equiprobable midpoints: one table lookup per Gaussian
// variate (tails reach 4.3 sigma), far cheaper than Box-Muller for ~3M pixels a frame.
double normal_quantile(double p) {
  // Acklam's rational approximation, polished by Halley steps on erfc.
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02, -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00, 2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  double x;
  if (p < 0.02425) {
    const double q = std::sqrt(-2 * std::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  } else if (p <= 1 - 0.02425) {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  } else {
    const double q = std::sqrt(-2 * std::log(1 - p));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  for (int i = 0; i < 2; ++i) {
    const double e = 0.5 * std::erfc(-x / std::sqrt(2.0)) - p;
    const double u = e * std::sqrt(2 * kPi) * std::exp(x * x / 2);
    x = x - u / (1 + x * u / 2);
  }
  return x;
}
const std::vector<float>& normal_table() {
  static const std::vector<float> table = [] {
    std::vector<float> t(1u << 16);
    for (size_t i = 0; i < t.size(); ++i) t[i] = float(normal_quantile((double(i) + 0.5) / double(t.size())));
    return t;
  }();
  return table;
}

Eigen::Matrix3d to_eigen(const cv::Matx33d& m) {
  Eigen::Matrix3d e;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) e(r, c) = m(r, c);
  return e;
}

// A camera placed in the pipe frame: centre and pipe_from_camera rotation.
struct CamPlacement {
  V3 o;
  Eigen::Matrix3d R;
};
CamPlacement place(const Eigen::Isometry3d& pipe_from_left, const cv::Matx33d& R_cam_left, const cv::Vec3d& T_cam_left) {
  // X_cam = R X_left + T  =>  X_left = R^T (X_cam - T).
  const Eigen::Matrix3d R = to_eigen(R_cam_left);
  const V3 T(T_cam_left[0], T_cam_left[1], T_cam_left[2]);
  CamPlacement c;
  c.R = pipe_from_left.linear() * R.transpose();
  c.o = pipe_from_left * (-(R.transpose() * T));
  return c;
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

// The laser sheet in the pipe frame: unit normal (the robot axis) and its centre point,
// which is also where the conical mirror's apex sits.
struct Sheet {
  V3 n, centre;
  double sigma, half_width;
  double dist(const V3& p) const { return (p - centre).dot(n); }
};

// The speckle multiplier of a wall cell: mean 1, relative std `rel_std`, a gamma variate by
// the Wilson-Hilferty cube of a normal. Keyed by the wall cell, so both IR cameras see the
// same grains (one objective speckle field per frame).
class Speckle {
 public:
  Speckle(uint64_t seed, double rel_std, double rmin)
      : key_(splitmix64(seed ^ kStreamSpeckle)), on_(rel_std > 0),
        cells_around_(std::max<int64_t>(1, int64_t(std::llround(2 * kPi * rmin / kSpeckleCellMm)))),
        table_(normal_table()) {
    const double k = on_ ? 1.0 / (rel_std * rel_std) : 1.0;  // gamma shape
    a_ = 1 - 1 / (9 * k);
    b_ = 1 / (3 * std::sqrt(k));
  }
  // Multiplier at wall position z (mm) and clock angle theta (rad, any turn).
  double at(double z_mm, double theta_rad) const {
    if (!on_) return 1;
    const int64_t iz = int64_t(std::floor(z_mm / kSpeckleCellMm));
    int64_t it = int64_t(std::floor(theta_rad / (2 * kPi) * double(cells_around_)));
    it = ((it % cells_around_) + cells_around_) % cells_around_;
    const double z = table_[hash3(key_, uint64_t(iz), uint64_t(it)) >> 48];
    const double c = std::max(0.0, a_ + b_ * z);
    return c * c * c;
  }

 private:
  uint64_t key_;
  bool on_;
  int64_t cells_around_;
  const std::vector<float>& table_;
  double a_ = 1, b_ = 0;
};

int resolve_threads(int n) {
  if (n > 0) return n;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw == 0 ? 1 : int(hw);
}

// Rows are cut into fixed stripes that workers take in turn; every pixel is a pure function
// of its inputs, so which thread takes which stripe cannot change a byte.
template <class F>
void for_stripes(int threads, int rows, int stripe, const F& body) {
  const int n = (rows + stripe - 1) / stripe;
  std::atomic<int> next{0};
  std::vector<std::exception_ptr> errors(size_t(std::max(1, threads)));
  auto work = [&](size_t w) {
    try {
      for (int s = next++; s < n; s = next++) body(s * stripe, std::min(rows, (s + 1) * stripe));
    } catch (...) {
      errors[w] = std::current_exception();
      next = n;  // the others stop at their next stripe
    }
  };
  const int k = std::clamp(threads, 1, std::max(1, n));
  std::vector<std::thread> pool;
  for (int w = 1; w < k; ++w) pool.emplace_back(work, size_t(w));
  work(0);
  for (auto& t : pool) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}
constexpr int kStripeRows = 8;
template <class F>
void for_rows(int threads, int rows, const F& body) {
  for_stripes(threads, rows, kStripeRows, [&](int v0, int v1) {
    for (int v = v0; v < v1; ++v) body(v);
  });
}

void check_camera_inside(const Wall& wall, const V3& o, const char* name) {
  const double rho = std::hypot(o.x(), o.y());
  if (rho >= wall.rmax() || std::hypot(o.x(), o.y()) - wall.radius_at(o) >= 0) {
    std::ostringstream m;
    m << "render: the " << name << " camera centre (" << rho << " mm off the axis) is not inside the pipe wall";
    throw Error(m.str());
  }
}

}  // namespace

// ---------------------------------------------------------------- RayTable

RayTable::RayTable(const cv::Matx33d& K, const cv::Mat& D, int width, int height) : width_(width), height_(height) {
  if (width < 2 || height < 2) throw Error("RayTable: image size must be at least 2x2");
  rays_.resize(size_t(width) * size_t(height));
  const int stripe = 48;
  std::vector<double> worst_of((height + stripe - 1) / stripe, 0.0);
  const cv::Vec3d zero(0, 0, 0);
  const cv::Mat Km(K);
  for_stripes(resolve_threads(0), height, stripe, [&](int v0, int v1) {
    const size_t n = size_t(v1 - v0) * size_t(width);
    std::vector<cv::Point2d> px(n), und;
    for (int v = v0; v < v1; ++v)
      for (int u = 0; u < width; ++u) px[size_t(v - v0) * width + u] = cv::Point2d(u, v);
    // OpenCV's fixed-point inversion with a re-projection stop: its default 5 iterations leave
    // the corners of this wide lens ~15 px off; ~50 reach 1e-6 px.
    cv::undistortPoints(px, und, Km, D, cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 300, 1e-6));
    std::vector<cv::Point3d> obj(n);
    for (size_t i = 0; i < n; ++i) obj[i] = cv::Point3d(und[i].x, und[i].y, 1.0);
    std::vector<cv::Point2d> back;
    cv::projectPoints(obj, zero, zero, Km, D, back);

    // Newton polish where the fixed point has not converged, with the projection's own
    // Jacobian (d pixel / d translation == d pixel / d point at z = 1), so any OpenCV model
    // works; all unconverged pixels go through projectPoints together.
    constexpr double kTolPx = 1e-4;
    auto err_of = [&](size_t i, const cv::Point2d& p) { return std::hypot(p.x - px[i].x, p.y - px[i].y); };
    std::vector<size_t> todo;
    for (size_t i = 0; i < n; ++i)
      if (!(err_of(i, back[i]) < kTolPx)) todo.push_back(i);
    for (int it = 0; it < 20 && !todo.empty(); ++it) {
      std::vector<cv::Point3d> sub(todo.size());
      for (size_t k = 0; k < todo.size(); ++k) sub[k] = obj[todo[k]];
      std::vector<cv::Point2d> p1;
      cv::Mat J;
      cv::projectPoints(sub, zero, zero, Km, D, p1, J);
      for (size_t k = 0; k < todo.size(); ++k) {
        const double a = J.at<double>(int(2 * k), 3), b = J.at<double>(int(2 * k), 4);
        const double c = J.at<double>(int(2 * k + 1), 3), d = J.at<double>(int(2 * k + 1), 4);
        const double det = a * d - b * c;
        if (!(std::abs(det) > 1e-12)) continue;  // a fold: left for the check below to report
        const double eu = px[todo[k]].x - p1[k].x, ev = px[todo[k]].y - p1[k].y;
        obj[todo[k]].x += (d * eu - b * ev) / det;
        obj[todo[k]].y += (-c * eu + a * ev) / det;
        sub[k] = obj[todo[k]];
      }
      cv::projectPoints(sub, zero, zero, Km, D, p1);
      std::vector<size_t> next;
      for (size_t k = 0; k < todo.size(); ++k) {
        back[todo[k]] = p1[k];
        if (!(err_of(todo[k], p1[k]) < kTolPx)) next.push_back(todo[k]);
      }
      todo.swap(next);
    }
    double worst = 0;
    for (size_t i = 0; i < n; ++i) {
      const double e = err_of(i, back[i]);
      worst = std::max(worst, std::isnan(e) ? kInf : e);
      const cv::Vec3d r(obj[i].x, obj[i].y, 1.0);
      rays_[size_t(v0) * width + i] = cv::Vec3f(r / cv::norm(r));
    }
    worst_of[size_t(v0 / stripe)] = worst;
  });
  const double worst = *std::max_element(worst_of.begin(), worst_of.end());
  if (!(worst < 0.01)) {
    std::ostringstream m;
    m << "RayTable: the lens model cannot be inverted over the whole " << width << "x" << height
      << " image (worst re-projection " << worst << " px): the distortion folds over inside the sensor";
    throw Error(m.str());
  }
}

// ---------------------------------------------------------------- Renderer

Renderer::Renderer(const deploy::StereoCalib& calib, const LaserConfig& laser, const RgbConfig& rgb, bool with_rgb)
    : calib_(calib),
      laser_(laser),
      rgb_(rgb),
      left_(calib.K1, calib.D1, calib.image_width, calib.image_height),
      right_(calib.K2, calib.D2, calib.image_width, calib.image_height) {
  if (with_rgb) colour_ = std::make_unique<RayTable>(calib.K3, calib.D3, calib.rgb_width, calib.rgb_height);
  if (!(laser.distance_mm > 0)) throw Error("render: laser distance_mm must be > 0");
  if (!(laser.sigma_mm > 0)) throw Error("render: laser sigma_mm must be > 0");
  if (!(laser.reference_range_mm > 0) || !(rgb.reference_range_mm > 0))
    throw Error("render: reference_range_mm must be > 0");
  if (!(laser.speckle >= 0) || !(laser.read_noise >= 0) || !(rgb.noise >= 0))
    throw Error("render: noise levels must be >= 0");
  if (laser.bit_depth != 8 && laser.bit_depth != 16) throw Error("render: bit_depth must be 8 or 16");
  normal_table();  // built once here rather than by the first worker thread
}

cv::Vec4d Renderer::laser_plane_left() const { return cv::Vec4d(0, 0, 1, -laser_.distance_mm); }

namespace {

// Angular size of one pixel near the image centre (rad): sets march steps and margins.
double pixel_angle(const RayTable& T) {
  const int u = T.width() / 2, v = T.height() / 2;
  const cv::Vec3f a = T.ray(u, v), b = T.ray(u + 1, v);
  return std::acos(std::clamp(double(a.dot(b)), -1.0, 1.0));
}

// sRGB encoding by table: pow() per channel would cost more than the ray cast.
class SrgbLut {
 public:
  SrgbLut() : t_(kN + 2) {
    for (int i = 0; i <= kN + 1; ++i) {
      const double v = std::min(1.0, double(i) / kN);
      t_[size_t(i)] = float(v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055);
    }
  }
  double operator()(double v) const {
    if (!(v > 0)) return 0;
    if (v >= 1) return 1;
    const double x = v * kN;
    const int i = int(x);
    return t_[size_t(i)] + (x - i) * (t_[size_t(i) + 1] - t_[size_t(i)]);
  }

 private:
  static constexpr int kN = 8192;
  std::vector<float> t_;
};
const SrgbLut& srgb_lut() {
  static const SrgbLut lut;
  return lut;
}

struct IrJob {
  const RayTable* table;
  CamPlacement cam;
  uint64_t stream;
};

// One IR image: ambient + noise everywhere, the laser model only in the band of pixels whose
// ray can reach the sheet (found analytically on the bounding cylinders).
cv::Mat render_ir(const IrJob& job, const Wall& wall, const Sheet& sheet, const Speckle& speckle,
                  const LaserConfig& cfg, uint64_t seed, int threads) {
  const RayTable& T = *job.table;
  const int W = T.width(), H = T.height();
  const Eigen::Matrix3d& R = job.cam.R;
  const V3& o = job.cam.o;
  const double dist0 = sheet.dist(o);

  // Pass 1: which pixel-centre rays cross the sheet's slab inside the wall shell. Dilated by
  // one pixel, since a pixel's corner may reach the sheet while its centre does not.
  // Scratch images are kept per thread: fresh 1-10 MB buffers every frame cost more in page
  // faults than the work done in them.
  // (Named through references: a lambda naming a thread_local would see the worker's own.)
  thread_local cv::Mat band_tls, near_tls;
  cv::Mat& band = band_tls;
  cv::Mat& near = near_tls;
  band.create(H, W, CV_8U);
  const double pix = pixel_angle(T);
  // The slab a centre ray must cross to be traced, widened by a few pixel footprints at the
  // ray's range so that a pixel is traced whenever a corner of it may touch the sheet.
  auto widened = [&](double s_lo) { return sheet.half_width + std::max(0.5, 3 * s_lo * pix); };
  auto crosses = [&](const V3& d, double s_lo, double s_hi, double widen) {
    const double dn = d.dot(sheet.n);
    const double a = dist0 + s_lo * dn, b = dist0 + std::min(s_hi, kMaxRangeMm) * dn;
    return std::max(a, b) >= -widen && std::min(a, b) <= widen;
  };
  for_rows(threads, H, [&](int v) {
    uint8_t* row = band.ptr<uint8_t>(v);
    for (int u = 0; u < W; ++u) {
      const V3 d = R * to_v3(T.ray(u, v));
      // The global shell in closed form first (most rays miss the sheet by far), then the
      // ray's own bracket.
      const double s_lo = cylinder_exit(o, d, wall.rmin());
      const double s_hi = wall.cylinder() ? s_lo : cylinder_exit(o, d, wall.rmax());
      bool in = s_lo < kMaxRangeMm && crosses(d, s_lo, s_hi, widened(s_lo));
      if (in && !wall.cylinder()) {
        const Span sp = wall.span(o, d);
        in = sp.hit() && crosses(d, sp.lo, sp.hi, widened(sp.lo));
      }
      row[u] = in ? 1 : 0;
    }
  });
  cv::dilate(band, near, cv::Mat::ones(3, 3, CV_8U));

  const double scale = cfg.bit_depth == 16 ? 65535.0 / 255.0 : 1.0;  // grey levels are 8-bit units
  const double maxv = cfg.bit_depth == 16 ? 65535.0 : 255.0;
  const std::vector<float>& gauss = normal_table();
  // Off the band a pixel is ambient + read noise: one table entry per noise quantile.
  std::vector<uint16_t> background(gauss.size());
  for (size_t i = 0; i < gauss.size(); ++i)
    background[i] = uint16_t(std::clamp(std::round((cfg.ambient + cfg.read_noise * gauss[i]) * scale), 0.0, maxv));
  const double inv_2s2 = 1.0 / (2 * sheet.sigma * sheet.sigma);
  const uint64_t key = stream_key(seed, job.stream);
  const int depth = cfg.bit_depth == 16 ? CV_16U : CV_8U;
  cv::Mat img(H, W, depth);

  // The wall at a pixel corner: its ray and (once a pixel there is lit) its exact hit. A
  // corner is shared by four pixels, so each stripe of rows keeps two lines of them (corner
  // row cv, at pixel row cv - 1/2, in lines[cv & 1]) and computes each corner once. Lines
  // are reset at every stripe: a corner's hit depends (within the root tolerance) on the
  // guess it started from, so it must come from the same pixel whatever the thread split.
  struct Corner {
    int ray_row = -1, hit_row = -1;  // the corner row the entries hold, -1: none
    V3 ray;
    double dist = 0, z = 0, th = 0;  // sheet distance, chainage (mm), clock angle (rad, atan2's range)
  };
  auto corner_ray = [&](Corner& c, int cu, int cv) -> const V3& {
    if (c.ray_row != cv) {
      c.ray = R * interp_ray(T, cu - 0.5, cv - 0.5);
      c.ray_row = cv;
      c.hit_row = -1;
    }
    return c.ray;
  };

  // The laser's grey level in pixel (u, v), before ambient and noise; `top`, `bottom`: the
  // corner lines above and below the pixel.
  auto laser_signal = [&](int u, int v, Corner* top, Corner* bottom) -> double {
    const V3 d = R * to_v3(T.ray(u, v));
    const Span sp = wall.span(o, d);
    if (!sp.hit()) return 0;
    const double widen = widened(sp.lo);
    const double dn = d.dot(sheet.n);
    double s_near = sp.lo, s_far = sp.hi;
    if (std::abs(dn) > 1e-12) {
      const double sa = (-widen - dist0) / dn, sb = (widen - dist0) / dn;
      s_near = std::max(s_near, std::min(sa, sb));
      s_far = std::min(s_far, std::max(sa, sb));
    } else if (std::abs(dist0) > widen) {
      return 0;
    }
    if (s_near > s_far) return 0;
    // March steps: about a pixel footprint (>= 1 mm) in the slab, 4x that in front of it;
    // each found crossing is then refined to the root tolerance.
    const double fine = std::max(1.0, sp.lo * pix);
    const double sc = wall.hit_in(o, d, sp, s_near, s_far, 4 * fine, fine);
    if (std::isnan(sc)) return 0;
    const V3 pc = o + sc * d;
    const V3 nc = wall.normal(pc);
    // The pixel's corners on the tangent plane: skip pixels the sheet cannot touch.
    Corner* corner[4] = {&top[u], &top[u + 1], &bottom[u], &bottom[u + 1]};
    double dmin = kInf, dmax = -kInf;
    for (int k = 0; k < 4; ++k) {
      const V3& dk = corner_ray(*corner[k], u + (k & 1), v + (k >> 1));
      const double den = dk.dot(nc);
      const double sk = std::abs(den) > 1e-9 ? (pc - o).dot(nc) / den : sc;
      const double dist = sheet.dist(o + sk * dk);
      dmin = std::min(dmin, dist);
      dmax = std::max(dmax, dist);
    }
    if (dmax < -sheet.half_width || dmin > sheet.half_width) return 0;
    const SurfaceSample smp = wall.surface().appearance(pc.z() * 1e-3, clock_deg(pc));
    // Lambertian wall: what the camera sees does not depend on its own range or angle; the
    // pixel integral below carries the footprint.
    const double cos_inc = std::max(0.0, (pc - sheet.centre).normalized().dot(nc));
    if (!(cos_inc > 0) || !(smp.ir_reflectance > 0)) return 0;
    // Exact wall hits at the pixel's four corners; inside the pixel the sheet distance and
    // wall position are bilinear between them (the wall's curvature over half a millimetre
    // moves them by ~1e-4 mm, against a sheet sigma of ~1 mm).
    double cd[4], cz[4], cth[4];
    for (int k = 0; k < 4; ++k) {
      Corner& c = *corner[k];
      const int row = v + (k >> 1);
      if (c.hit_row != row) {
        const V3 pk = o + wall.near_hit(o, c.ray, sc, fine) * c.ray;
        c.dist = sheet.dist(pk);
        c.z = pk.z();
        c.th = fast_atan2(pk.x(), -pk.y());
        c.hit_row = row;
      }
      cd[k] = c.dist;
      cz[k] = c.z;
      cth[k] = k == 0 ? c.th : cth[0] + std::remainder(c.th - cth[0], 2 * kPi);  // unwrapped near corner 0
    }
    // The fan spreads in one dimension: irradiance ~ 1 / range from the apex.
    const double fall = cfg.reference_range_mm / (pc - sheet.centre).norm();
    double acc = 0;
    for (int j = 0; j < kIrSuper; ++j) {
      const double b = (j + 0.5) / kIrSuper;
      for (int i = 0; i < kIrSuper; ++i) {
        const double a = (i + 0.5) / kIrSuper;
        const double w0 = (1 - a) * (1 - b), w1 = a * (1 - b), w2 = (1 - a) * b, w3 = a * b;
        const double dist = w0 * cd[0] + w1 * cd[1] + w2 * cd[2] + w3 * cd[3];
        if (std::abs(dist) > sheet.half_width) continue;
        const double z = w0 * cz[0] + w1 * cz[1] + w2 * cz[2] + w3 * cz[3];
        const double th = w0 * cth[0] + w1 * cth[1] + w2 * cth[2] + w3 * cth[3];
        acc += std::exp(-dist * dist * inv_2s2) * speckle.at(z, th);
      }
    }
    acc *= fall;
    return cfg.peak * double(smp.ir_reflectance) * cos_inc * acc / (kIrSuper * kIrSuper);
  };

  // Pass 2: every pixel.
  for_stripes(threads, H, kStripeRows, [&](int v0, int v1) {
    thread_local std::vector<Corner> lines_tls[2];  // this worker's, reused across frames
    std::vector<Corner>* lines = lines_tls;
    for (auto& l : lines_tls) l.assign(size_t(W) + 1, Corner{});
    for (int v = v0; v < v1; ++v) {
      Corner* top = lines[v & 1].data();
      Corner* bottom = lines[(v + 1) & 1].data();
      const uint8_t* nrow = near.ptr<uint8_t>(v);
      uint8_t* out8 = depth == CV_8U ? img.ptr<uint8_t>(v) : nullptr;
      uint16_t* out16 = depth == CV_16U ? img.ptr<uint16_t>(v) : nullptr;
      for (int u = 0; u < W; ++u) {
        const uint64_t q = pixel_hash(key, size_t(v) * W + u) >> 48;
        double val = background[q];
        if (nrow[u]) {
          const double signal = laser_signal(u, v, top, bottom);
          if (signal > 0)
            val = std::floor(std::clamp((cfg.ambient + signal + cfg.read_noise * gauss[q]) * scale, 0.0, maxv) + 0.5);
        }
        if (out8) out8[u] = uint8_t(val);
        else out16[u] = uint16_t(val);
      }
    }
  });
  return img;
}

// Whether two neighbouring pixels' linear colours differ by a colour edge (a stripe, patch
// or painted defect boundary) that the pixel integral must place: more than kRgbEdgeLinear
// apart in some channel, and not one colour scaled. The wall's texture and the shading are
// gains common to the three channels, so on one paint neighbours differ by a factor only;
// between paints the chromaticity changes (by > kRgbEdgeChroma) or the brightness by more
// than any texture does (kRgbEdgeRatio). Texture differences alone (the far wall, where a
// pixel spans the texture's cells) are not integrated: a single sample there is as truthful
// as the texture field itself is at that scale.
inline bool colour_edge(const cv::Vec3f& c, const cv::Vec3f& q) {
  bool apart = false;
  for (int ch = 0; ch < 3; ++ch) apart = apart || std::abs(q[ch] - c[ch]) > kRgbEdgeLinear;
  if (!apart) return false;
  const double sc = double(c[0]) + c[1] + c[2], sq = double(q[0]) + q[1] + q[2];
  if (std::max(sc, sq) > kRgbEdgeRatio * std::min(sc, sq)) return true;  // black against lit included
  for (int ch = 0; ch < 3; ++ch)
    if (std::abs(double(c[ch]) * sq - double(q[ch]) * sc) > kRgbEdgeChroma * sc * sq) return true;
  return false;
}

// The RGB image: the wall's colour under the robot's light, a point source at the RGB camera
// (inverse-square falloff, cosine incidence), gamma-encoded to 8-bit BGR. No laser: the
// camera has an IR-block filter.
cv::Mat render_rgb(const RayTable& T, const CamPlacement& cam, const Wall& wall, const RgbConfig& cfg,
                   uint64_t seed, int threads) {
  const int W = T.width(), H = T.height();
  const double pix = pixel_angle(T);
  const PipeSurface& surface = wall.surface();
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  thread_local cv::Mat albedo_tls, hit_tls;  // scratch, as in render_ir
  cv::Mat& albedo = albedo_tls;
  cv::Mat& hit = hit_tls;
  albedo.create(H, W, CV_32FC3);
  hit.create(H, W, CV_64F);

  // The first hit of a ray; `guess` (the neighbour's hit, or NaN) lets a general wall be
  // solved locally, checked by a few probes in front for occluders.
  auto trace = [&](const V3& d, double guess) -> double {
    const Span sp = wall.span(cam.o, d);
    if (!sp.hit()) return kNaN;
    if (sp.exact) return sp.lo;
    const double step = std::max(1.0, 2 * sp.lo * pix);
    // A short bracket (most rays, on a plain stretch of wall) is simply marched: that costs
    // no more than the local solve and its probes, and sees every occluder a step can.
    if (!std::isnan(guess) && sp.hi - sp.lo > kRgbDirectMarchSteps * step) {
      const double s = wall.near_hit(cam.o, d, sp, guess, step);
      bool clear = true;
      for (int k = 0; k < kRgbOcclusionProbes && clear; ++k)
        clear = wall.f(cam.o, d, sp.lo + (s - sp.lo) * (k + 0.5) / kRgbOcclusionProbes) < 0;
      if (clear) return s;
    }
    const double s = wall.first_hit(cam.o, d, sp, sp.hi, step, kRgbMaxMarchSteps);
    return std::isnan(s) ? sp.hi : s;
  };
  auto colour_at = [&](const V3& p) {
    const SurfaceSample smp = surface.appearance(p.z() * 1e-3, clock_deg(p));
    return cv::Vec3f(smp.rgb[0], smp.rgb[1], smp.rgb[2]);
  };
  auto irradiance = [&](const V3& d, double s, const V3& n) {
    const double cos_inc = std::max(0.0, d.dot(n));
    return cfg.light * cos_inc * (cfg.reference_range_mm / s) * (cfg.reference_range_mm / s);
  };

  // Pass 1: hit distance and wall colour at every pixel centre.
  for_rows(threads, H, [&](int v) {
    double prev = kNaN;
    for (int u = 0; u < W; ++u) {
      const V3 d = cam.R * to_v3(T.ray(u, v));
      const double s = trace(d, prev);
      prev = s;
      hit.at<double>(v, u) = s;
      cv::Vec3f c(0, 0, 0);
      if (s < kMaxRangeMm) {
        const V3 p = cam.o + s * d;
        c = colour_at(p);
        // A cylinder's normal is known here: store the shaded colour (see pass 2).
        if (wall.cylinder()) c *= float(irradiance(d, s, V3(p.x(), p.y(), 0).normalized()));
      }
      albedo.at<cv::Vec3f>(v, u) = c;
    }
  });

  // Pass 2: normals from the neighbours' hits (a general wall; a cylinder was shaded in
  // pass 1, and its edge test then sees shaded colours, whose gradient is far below the
  // threshold), shading, pixel integration on colour and depth edges, then noise and encoding.
  cv::Mat out(H, W, CV_8UC3);
  const std::vector<float>& gauss = normal_table();
  const SrgbLut& lut = srgb_lut();
  const uint64_t key = stream_key(seed, kStreamRgb);
  for_rows(threads, H, [&](int v) {
    for (int u = 0; u < W; ++u) {
      const double sc = hit.at<double>(v, u);
      cv::Vec3d lin(0, 0, 0);
      if (sc < kMaxRangeMm) {
        const cv::Vec3f c = albedo.at<cv::Vec3f>(v, u);
        bool edge = false;
        const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
        for (const auto& k : nb) {
          const int uu = u + k[0], vv = v + k[1];
          if (uu < 0 || vv < 0 || uu >= W || vv >= H) continue;
          edge = edge || colour_edge(c, albedo.at<cv::Vec3f>(vv, uu));
        }
        if (wall.cylinder() && !edge) {
          lin = cv::Vec3d(c[0], c[1], c[2]);  // shaded in pass 1
        } else {
          const V3 d = cam.R * to_v3(T.ray(u, v));
          const V3 p = cam.o + sc * d;
          auto point = [&](int uu, int vv, V3* q) {
            if (uu < 0 || vv < 0 || uu >= W || vv >= H) return false;
            const double s = hit.at<double>(vv, uu);
            if (!(std::abs(s - sc) < 0.05 * sc)) return false;  // a depth edge: not the same surface
            *q = cam.o + s * (cam.R * to_v3(T.ray(uu, vv)));
            return true;
          };
          V3 n(p.x(), p.y(), 0);
          // Sub-rays may meet the tangent plane at p instead of the wall (below) when the
          // four neighbours' hits lie within kRgbPlaneFit pixel footprints (sc * pix, across
          // the ray) of that plane. Where a sub-ray meets the plane a distance delta off the
          // wall, its true hit is delta / tan(a) away along the wall (a: the grazing angle),
          // while the pixel spans sc * pix / sin(a) there: the colour is sampled at most
          // delta / (sc * pix) of a pixel off, i.e. within kRgbPlaneFit of a pixel.
          bool planar = false;  // a cylinder's exact hit is as cheap
          if (wall.cylinder()) {
            n.normalize();
          } else {
            V3 q[4];  // left, right, top, bottom
            const bool l = point(u - 1, v, &q[0]), r = point(u + 1, v, &q[1]);
            const V3 du = (l && r) ? V3(q[1] - q[0]) : r ? V3(q[1] - p) : l ? V3(p - q[0]) : V3::Zero();
            const bool t = point(u, v - 1, &q[2]), w = point(u, v + 1, &q[3]);
            const V3 dv = (t && w) ? V3(q[3] - q[2]) : w ? V3(q[3] - p) : t ? V3(p - q[2]) : V3::Zero();
            const bool depth_edge = !(l && r && t && w);
            edge = edge || depth_edge;
            n = du.cross(dv);
            if (n.squaredNorm() > 1e-20) {
              n.normalize();
              if (n.dot(V3(p.x(), p.y(), 0)) < 0) n = -n;  // outward, away from the axis
              planar = !depth_edge;
              for (int k = 0; k < 4 && planar; ++k)
                planar = std::abs((q[k] - p).dot(n)) <= kRgbPlaneFit * sc * pix;
            } else {
              n = wall.normal(p);
            }
          }
          if (!edge) {
            const double e = irradiance(d, sc, n);
            lin = cv::Vec3d(c[0] * e, c[1] * e, c[2] * e);
          } else {
            // Stripe and defect edges: the pixel's integral, so edges land to a fraction of a pixel.
            for (int j = 0; j < kRgbSuper; ++j)
              for (int i = 0; i < kRgbSuper; ++i) {
                const double x = u + (i + 0.5) / kRgbSuper - 0.5, y = v + (j + 0.5) / kRgbSuper - 0.5;
                const V3 dk = cam.R * interp_ray(T, x, y);
                // Sub-rays stay within the pixel: the tangent plane on a smooth wall (a colour
                // edge: only where the colour is sampled matters), else the local solve, no
                // occluder probes.
                const double den = dk.dot(n);
                const double sk = planar && std::abs(den) > 1e-3
                                      ? (p - cam.o).dot(n) / den
                                      : wall.near_hit(cam.o, dk, sc, std::max(1.0, 2 * sc * pix));
                if (!(sk < kMaxRangeMm)) continue;
                const V3 pk = cam.o + sk * dk;
                const cv::Vec3f ck = colour_at(pk);
                const double e = irradiance(dk, sk, n);
                lin += cv::Vec3d(ck[0] * e, ck[1] * e, ck[2] * e);
              }
            lin *= 1.0 / (kRgbSuper * kRgbSuper);
          }
        }
      }
      // Noise in output units (after the camera's gamma), one 16-bit quantile per channel.
      const uint64_t h = pixel_hash(key, size_t(v) * W + u);
      cv::Vec3b& px = out.at<cv::Vec3b>(v, u);
      for (int ch = 0; ch < 3; ++ch) {
        const double enc = lut(lin[ch]) + cfg.noise * gauss[(h >> (16 * ch)) & 0xFFFF];
        px[2 - ch] = uint8_t(std::clamp(enc * 255.0, 0.0, 255.0) + 0.5);  // BGR, rounded
      }
    }
  });
  return out;
}

}  // namespace

FrameImages Renderer::render(const PipeSurface& surface, const RobotPose& pose, uint64_t noise_seed) const {
  const Wall wall(surface, kIrRootTolMm), wall_rgb(surface, kRgbRootTolMm);
  if (!(wall.rmin() > 0) || !(wall.rmax() >= wall.rmin())) throw Error("render: bad surface radius bounds");
  const Eigen::Isometry3d pipe_left = pipe_from_camera(pose);
  const CamPlacement camL{pipe_left.translation(), pipe_left.linear()};
  const CamPlacement camR = place(pipe_left, calib_.R, calib_.T);
  const CamPlacement camC = place(pipe_left, calib_.R3, calib_.T3);
  check_camera_inside(wall, camL.o, "left");
  check_camera_inside(wall, camR.o, "right");
  check_camera_inside(wall, camC.o, "RGB");

  Sheet sheet;
  sheet.n = camL.R * V3::UnitZ();
  sheet.centre = camL.o + laser_.distance_mm * sheet.n;
  sheet.sigma = laser_.sigma_mm;
  sheet.half_width = kSheetHalfWidthSigmas * laser_.sigma_mm;
  const Speckle speckle(noise_seed, laser_.speckle, wall.rmin());
  const int threads = resolve_threads(threads_);

  FrameImages out;
  out.left = render_ir({&left_, camL, kStreamLeft}, wall, sheet, speckle, laser_, noise_seed, threads);
  out.right = render_ir({&right_, camR, kStreamRight}, wall, sheet, speckle, laser_, noise_seed, threads);
  if (colour_) out.rgb = render_rgb(*colour_, camC, wall_rgb, rgb_, noise_seed, threads);
  return out;
}

// ---------------------------------------------------------------- default rig

deploy::StereoCalib default_rig(double baseline_mm, double hfov_deg, int width, int height) {
  if (!(baseline_mm > 0) || !(hfov_deg > 10 && hfov_deg < 170) || width < 16 || height < 16)
    throw Error("default_rig: baseline must be > 0, hfov in (10, 170) deg, image at least 16x16");
  deploy::StereoCalib c;
  c.image_width = c.rgb_width = width;
  c.image_height = c.rgb_height = height;
  // Pinhole focal length from the horizontal field of view; the barrel distortion below makes
  // the real field somewhat wider, as with real wide lenses.
  const double f = 0.5 * width / std::tan(0.5 * hfov_deg * kPi / 180.0);
  const double cx = 0.5 * (width - 1), cy = 0.5 * (height - 1);
  c.K1 = cv::Matx33d(f, 0, cx + 3.1, 0, f * 1.0008, cy - 2.3, 0, 0, 1);
  c.K2 = cv::Matx33d(f * 0.9985, 0, cx - 2.2, 0, f * 0.9992, cy + 1.7, 0, 0, 1);
  // The colour camera sits 15 mm below the pair: a slightly wider lens (0.88 f) keeps the ring's
  // crown in its image too (at 1.04 f, 11 % of lab-445's ring points fell outside it, grey).
  c.K3 = cv::Matx33d(f * 0.88, 0, cx + 1.4, 0, f * 0.881, cy + 2.9, 0, 0, 1);
  // k3 is kept at about -0.005: with k1 = -0.28, k2 = 0.08 a k3 of -0.01 folds the radial
  // mapping over (its maximum is at r = 1.85, below the sensor's corner at 100 deg), which no
  // real calibrated lens does and no undistortion can invert.
  c.D1 = (cv::Mat_<double>(1, 5) << -0.280, 0.080, 0.0004, -0.0003, -0.0050);
  c.D2 = (cv::Mat_<double>(1, 5) << -0.276, 0.078, -0.0002, 0.0005, -0.0047);
  c.D3 = (cv::Mat_<double>(1, 5) << -0.250, 0.065, -0.0003, 0.0002, -0.0040);
  auto rot = [](double rx_deg, double ry_deg, double rz_deg) {
    cv::Matx33d R;
    cv::Rodrigues(cv::Vec3d(rx_deg, ry_deg, rz_deg) * (kPi / 180.0), R);
    return R;
  };
  c.R = rot(0.12, -0.25, 0.10);  // ~0.3 deg: assembly tolerance of the pair
  c.T = cv::Vec3d(-baseline_mm, 0, 0);
  c.R3 = rot(-0.15, 0.20, -0.08);
  c.T3 = cv::Vec3d(-0.5 * baseline_mm, -15.0, 0);
  return c;
}

}  // namespace pipescan::sim
