// The wall baseline of the defect detector (docs/defects.md#method): per ring a robust fit of
// the mean radius, the centre offset and the ovality; the deviation from it.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "defect_stages.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/core/math.hpp"

namespace pipescan::map {

namespace {

using detail::mad_sigma;
using detail::median_of;

const float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr double kMaxMeanRadiusInflation = 4;  // a row's own fit: see mean_radius_inflation

// Robust per-ring fit r(theta) = a0 + a1 cos + b1 sin + a2 cos 2 + b2 sin 2 (Tukey biweight IRLS):
// defects covering less than about half the ring do not pull it. `basis` holds the five
// functions at each sample. Returns false with too few samples.
bool fit_ring_harmonics(const std::vector<Eigen::Matrix<double, 5, 1>>& basis, const std::vector<double>& r, double p[5]) {
  const size_t n = r.size();
  if (n < 16) return false;
  Eigen::Matrix<double, 5, 1> q = Eigen::Matrix<double, 5, 1>::Zero();
  q[0] = median_of(r);
  std::vector<double> e(n);
  for (int it = 0; it < 20; ++it) {
    for (size_t i = 0; i < n; ++i) e[i] = r[i] - basis[i].dot(q);
    const double c = 4.685 * std::max(1e-3, mad_sigma(e, 0.0));
    Eigen::Matrix<double, 5, 5> A = Eigen::Matrix<double, 5, 5>::Zero();
    Eigen::Matrix<double, 5, 1> b = Eigen::Matrix<double, 5, 1>::Zero();
    for (size_t i = 0; i < n; ++i) {
      const double u = e[i] / c;
      if (std::abs(u) >= 1) continue;
      const double wi = (1 - u * u) * (1 - u * u);
      A.selfadjointView<Eigen::Lower>().rankUpdate(basis[i], wi);
      b += wi * r[i] * basis[i];
    }
    const Eigen::Matrix<double, 5, 1> next = A.selfadjointView<Eigen::Lower>().ldlt().solve(b);
    if (!next.allFinite()) return false;
    const double change = (next - q).cwiseAbs().maxCoeff();
    q = next;
    if (change < 1e-5) break;
  }
  for (int k = 0; k < 5; ++k) p[k] = q[k];
  return true;
}

// Running median of the finite values of v within +-half (indices); half < 0: whole vector.
std::vector<double> running_median(const std::vector<double>& v, long half, double fallback) {
  const long n = long(v.size());
  std::vector<double> out(v.size(), fallback);
  if (half < 0) {
    std::vector<double> f;
    for (double x : v) if (std::isfinite(x)) f.push_back(x);
    const double m = f.empty() ? fallback : median_of(f);
    std::fill(out.begin(), out.end(), m);
    return out;
  }
  std::vector<double> win;
  for (long i = 0; i < n; ++i) {
    win.clear();
    for (long k = std::max(0L, i - half); k <= std::min(n - 1, i + half); ++k)
      if (std::isfinite(v[size_t(k)])) win.push_back(v[size_t(k)]);
    out[size_t(i)] = win.empty() ? fallback : median_of(win);
  }
  return out;
}

bool measured_cell(const Grid& g, int r, int c, double min_conf) {
  return std::isfinite(g.radius_mm(r, c)) && g.confidence(r, c) >= min_conf;
}

// How much less well the cells' positions on the ring pin its mean radius than a whole ring of
// as many cells does: the variance of the least-squares a0 over the five functions at `basis`,
// times the cell count (1 on a whole ring). On an arc the mean radius and the centre offset
// trade off (a shift of the centre along the arc's bisector reads as a change of radius over
// it): 1.3 on a 300 deg arc, 4.2 on 250, 88 on 180.
double mean_radius_inflation(const std::vector<Eigen::Matrix<double, 5, 1>>& basis) {
  Eigen::Matrix<double, 5, 5> A = Eigen::Matrix<double, 5, 5>::Zero();
  for (const auto& b : basis) A.selfadjointView<Eigen::Lower>().rankUpdate(b);
  const Eigen::LDLT<Eigen::Matrix<double, 5, 5>> ldlt = A.selfadjointView<Eigen::Lower>().ldlt();
  const Eigen::Matrix<double, 5, 1> e0 = Eigen::Matrix<double, 5, 1>::Unit(0);
  const double v = ldlt.solve(e0)[0] * double(basis.size());
  return std::isfinite(v) && v > 0 ? v : std::numeric_limits<double>::infinity();
}

// Rows without a fit of their own take the centre offset of the nearest row with one (the same
// ring's: a ring spans several rows when tilted); none at all: 0.
void borrow_centre_offsets(const std::vector<double>& a0, std::vector<double>& a1, std::vector<double>& b1) {
  const long R = long(a0.size());
  long prev = -1;
  std::vector<long> next(size_t(R), -1);
  for (long r = R - 1, nx = -1; r >= 0; --r) {
    if (std::isfinite(a0[size_t(r)])) nx = r;
    next[size_t(r)] = nx;
  }
  for (long r = 0; r < R; ++r) {
    if (std::isfinite(a0[size_t(r)])) {
      prev = r;
      continue;
    }
    const long nx = next[size_t(r)];
    const long from = prev < 0 ? nx : nx < 0 ? prev : (r - prev <= nx - r ? prev : nx);
    if (from < 0) continue;
    a1[size_t(r)] = a1[size_t(from)];
    b1[size_t(r)] = b1[size_t(from)];
  }
}

}  // namespace

cv::Mat1f local_deviation(const Grid& g, const DefectOptions& o) {
  const int R = g.rows(), N = g.rays;
  cv::Mat1f dev(R, N, kNaN);
  if (o.baseline == "grid") {
    for (int r = 0; r < R; ++r)
      for (int c = 0; c < N; ++c)
        if (measured_cell(g, r, c, o.min_confidence) && std::isfinite(g.deviation_mm(r, c))) dev(r, c) = g.deviation_mm(r, c);
    return dev;
  }
  if (o.baseline != "local") throw UsageError("--baseline: expected local or grid, got '" + o.baseline + "'");
  // Per ring (grid row), a robust fit of the mean radius, the centre offset (1st harmonic) and
  // the ovality (2nd). The centre offset is removed row by row: raycast's circle centre can sit
  // a millimetre or two off (seen in an oval pipe with a gap in the ring). The mean radius and the
  // ovality are running medians along the pipe, so that a defect, even one round the whole
  // circumference, does not become the baseline.
  const double NaN = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> a0(size_t(R), NaN), a1(size_t(R), 0.0), b1(size_t(R), 0.0), a2(size_t(R), NaN), b2(size_t(R), NaN);
  std::vector<Eigen::Matrix<double, 5, 1>> col_basis(static_cast<size_t>(N)), basis;
  for (int c = 0; c < N; ++c) {
    const double t = g.clock_deg(c) * kPi / 180;
    col_basis[size_t(c)] << 1, std::cos(t), std::sin(t), std::cos(2 * t), std::sin(2 * t);
  }
  std::vector<double> rv;
  for (int r = 0; r < R; ++r) {
    basis.clear();
    rv.clear();
    for (int c = 0; c < N; ++c)
      if (measured_cell(g, r, c, o.min_confidence)) {
        basis.push_back(col_basis[size_t(c)]);
        rv.push_back(g.radius_mm(r, c));
      }
    if (int(rv.size()) < std::max(16, N / 4)) continue;  // too little of the ring to fit its shape
    // An arc (the rows at a run's ends hold one of the first or last ring, tilted across them):
    // the fit's mean radius would be off by its trade with the centre offset, and the running
    // median's radius beside this row's offset would draw a false feature there. At most 4x the
    // whole ring's variance (2x its error): arcs of about 250 deg and more.
    if (mean_radius_inflation(basis) > kMaxMeanRadiusInflation) continue;
    double p[5];
    if (!fit_ring_harmonics(basis, rv, p)) continue;
    a0[size_t(r)] = p[0];
    a1[size_t(r)] = p[1];
    b1[size_t(r)] = p[2];
    a2[size_t(r)] = p[3];
    b2[size_t(r)] = p[4];
  }
  borrow_centre_offsets(a0, a1, b1);
  const long half = o.baseline_window_m > 0 ? long(std::lround(o.baseline_window_m * 500.0 / g.step_mm)) : -1;
  const double ref = g.reference_radius_mm > 0 ? g.reference_radius_mm : g.nominal_radius_mm;
  std::vector<double> m0 = running_median(a0, half, ref), m2 = running_median(a2, half, 0.0),
                      n2 = running_median(b2, half, 0.0);
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < N; ++c)
      if (measured_cell(g, r, c, o.min_confidence)) {
        const auto& b = col_basis[size_t(c)];
        dev(r, c) = float(g.radius_mm(r, c) - (m0[size_t(r)] + a1[size_t(r)] * b[1] + b1[size_t(r)] * b[2] +
                                               m2[size_t(r)] * b[3] + n2[size_t(r)] * b[4]));
      }
  return dev;
}

}  // namespace pipescan::map
