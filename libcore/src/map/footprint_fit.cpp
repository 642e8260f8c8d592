// A defect's size by a robust least-squares fit of a separable tapered-cosine surface (Ceres).
#include "footprint_fit.hpp"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <utility>

namespace pipescan::map::detail {

namespace {

// kLinearMarginVariances (footprint_fit.hpp): on defects-445 and lab-445 the cosine bumps' linear
// fits cost 0.02 more to 50 less (in those units); triangles 33 and 1500 less.

// The taper from 1 to 0 over t in [0, 1]: a raised cosine blended with a line by `b` (b = 1
// with a = 1 is a triangle, pipesim's prism profile; b = 0 pipesim's cosine).
template <typename T>
T tukey(const T& u_in, const T& L, const T& a, const T& b) {
  using std::abs;
  using std::cos;
  const T u = abs(u_in), flat = (T(1) - a) * L * T(0.5), taper = a * L * T(0.5);
  if (u >= L * T(0.5)) return T(0);
  if (u <= flat) return T(1);
  const T t = (u - flat) / taper;
  return (T(1) - b) * T(0.5) * (T(1) + cos(T(M_PI) * t)) + b * (T(1) - t);
}

// Parameters: [amplitude, x0, y0, length, width, alpha_x, alpha_y, offset]; the taper's form
// (`linear`) is fixed per fit: a free blend let the rings' linear interpolation and the wall's
// roughness pull cosine bumps toward lines (defects-445: -11 % on a dimple).
struct Residual {
  double x, y, z, linear;
  template <typename T>
  bool operator()(const T* p, T* r) const {
    r[0] = p[0] * tukey(T(x) - p[1], p[3], p[5], T(linear)) * tukey(T(y) - p[2], p[4], p[6], T(linear)) + p[7] - T(z);
    return true;
  }
};

struct Residual1 {
  double t, z, linear;
  template <typename T>
  bool operator()(const T* p, T* r) const {
    r[0] = p[0] * tukey(T(t) - p[1], p[2], p[3], T(linear)) + p[4] - T(z);
    return true;
  }
};

// Both fits: parameters boxed in [lo, hi], a small dense problem, one thread, silent.
ceres::Solver::Summary solve_bounded(ceres::Problem& problem, double* p, const double* lo, const double* hi, int n) {
  for (int k = 0; k < n; ++k) {
    problem.SetParameterLowerBound(p, k, lo[k]);
    problem.SetParameterUpperBound(p, k, hi[k]);
  }
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = 100;
  o.num_threads = 1;
  o.logging_type = ceres::SILENT;
  ceres::Solver::Summary sum;
  ceres::Solve(o, &problem, &sum);
  return sum;
}

// One start `p` of the surface fit within [lo, hi]; `out` filled when Ceres's solution is usable.
bool solve_surface(const std::vector<SurfaceSample>& s, double p[8], const double lo[8], const double hi[8], double lin,
                   double scale, TukeySurface& out) {
  ceres::Problem problem;
  for (const SurfaceSample& q : s)
    problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Residual, 1, 8>(new Residual{q.x_mm, q.y_mm, q.z, lin}),
                             new ceres::SoftLOneLoss(scale), p);
  const ceres::Solver::Summary sum = solve_bounded(problem, p, lo, hi, 8);
  if (!sum.IsSolutionUsable()) return false;
  out.ok = true;
  out.amplitude = p[0], out.x0_mm = p[1], out.y0_mm = p[2], out.length_mm = p[3], out.width_mm = p[4];
  out.alpha_x = p[5], out.alpha_y = p[6], out.offset = p[7], out.linear = lin;
  out.rms = std::sqrt(2 * sum.final_cost / double(s.size()));
  out.cost = sum.final_cost;
  return true;
}

}  // namespace

TukeySurface fit_tukey_surface(const std::vector<SurfaceSample>& s, double a0, double l0, double w0, double scale) {
  TukeySurface best;
  if (s.size() < 16 || !(a0 > 0) || !(l0 > 0) || !(w0 > 0)) return best;
  double best_cost = std::numeric_limits<double>::infinity();
  const double margin = linear_margin(scale);
  // Starts: cosine tapers from a cosine and from a plate; linear tapers (a triangle, or a plate
  // with ramps) only when clearly better (kLinearGain).
  for (const auto& [alpha0, lin] : {std::pair{1.0, 0.0}, {0.3, 0.0}, {1.0, 1.0}}) {
    double p[8] = {a0, 0, 0, l0, w0, alpha0, alpha0, 0};
    const double lo[8] = {0.2 * a0, -0.5 * l0, -0.5 * w0, 0.25 * l0, 0.25 * w0, 0.02, 0.02, -0.5 * a0};
    const double hi[8] = {3 * a0, 0.5 * l0, 0.5 * w0, 4 * l0, 4 * w0, 1.0, 1.0, 0.5 * a0};
    TukeySurface t;
    if (!solve_surface(s, p, lo, hi, lin, scale, t)) continue;
    if (t.cost + (lin > 0 ? margin : 0.0) < best_cost) {
      best_cost = t.cost;
      best = t;
    }
  }
  return best;
}

TukeySurface refit_surface(const std::vector<SurfaceSample>& s, const TukeySurface& start, double linear, double scale) {
  TukeySurface out;
  if (s.size() < 16 || !start.ok || !(start.amplitude > 0)) return out;
  double p[8] = {start.amplitude, start.x0_mm, start.y0_mm, start.length_mm, start.width_mm,
                 start.alpha_x, start.alpha_y, start.offset};
  const double a = start.amplitude, L = start.length_mm, W = start.width_mm;
  const double lo[8] = {0.5 * a, start.x0_mm - 0.25 * L, start.y0_mm - 0.25 * W, 0.5 * L, 0.5 * W, 0.02, 0.02, -0.5 * a};
  const double hi[8] = {2 * a, start.x0_mm + 0.25 * L, start.y0_mm + 0.25 * W, 2 * L, 2 * W, 1.0, 1.0, 0.5 * a};
  for (int k = 0; k < 8; ++k) p[k] = std::clamp(p[k], lo[k], hi[k]);
  solve_surface(s, p, lo, hi, linear, scale, out);
  return out;
}

TukeyProfile fit_tukey_profile(const std::vector<double>& t, const std::vector<double>& z, double a0, double l0,
                               double scale) {
  TukeyProfile best;
  if (t.size() < 8 || t.size() != z.size() || !(a0 > 0) || !(l0 > 0)) return best;
  double best_cost = std::numeric_limits<double>::infinity();
  const double margin = linear_margin(scale);
  for (const auto& [alpha0, lin] : {std::pair{1.0, 0.0}, {0.3, 0.0}, {1.0, 1.0}}) {
    double p[5] = {a0, 0, l0, alpha0, 0};
    ceres::Problem problem;
    for (size_t i = 0; i < t.size(); ++i)
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Residual1, 1, 5>(new Residual1{t[i], z[i], lin}),
                               new ceres::SoftLOneLoss(scale), p);
    const double lo[5] = {0.2 * a0, -0.5 * l0, 0.25 * l0, 0.02, -0.5 * a0};
    const double hi[5] = {3 * a0, 0.5 * l0, 4 * l0, 1.0, 0.5 * a0};
    const ceres::Solver::Summary sum = solve_bounded(problem, p, lo, hi, 5);
    if (!sum.IsSolutionUsable() || !(sum.final_cost + (lin > 0 ? margin : 0.0) < best_cost)) continue;
    best_cost = sum.final_cost;
    best.ok = true;
    best.amplitude = p[0], best.t0_mm = p[1], best.length_mm = p[2], best.alpha = p[3], best.offset = p[4], best.linear = lin;
  }
  return best;
}

}  // namespace pipescan::map::detail
