// Defect detection on the unrolled wall grid (docs/defects.md).
#include "pipescan/map/defects.hpp"
#include "pipescan/core/math.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <opencv2/imgproc.hpp>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/io/csv.hpp"
#include "footprint_fit.hpp"

namespace pipescan::map {

namespace {

constexpr double kFlatRatio = 1.5;       // 25 % band / 75 % band up to which a profile is flat: plate ~1, cosine 2, triangle 3
constexpr double kFlatRatioSharp = 1.8;  // ... when its edges rise within one sample (or one ring spacing)
constexpr double kPeakedAlpha = 0.5;  // fitted taper fraction from which a flank is cosine-like (1), below flat (plate)
constexpr long kMaxFitSamples = 20000;  // the size fit subsamples larger windows
constexpr double kTopFraction = 0.8;  // the peak is fitted over the cells above this fraction of the top (median of 5)
constexpr double kShadowSlackMm = 2;  // occluded_far_edge_mm: the visibility bounds' tolerance
const float kNaN = std::numeric_limits<float>::quiet_NaN();

double median_of(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + long(h), v.end());
  double m = v[h];
  if (v.size() % 2 == 0) m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + long(h)));
  return m;
}

double mad_sigma(const std::vector<double>& v, double centre) {
  std::vector<double> a(v.size());
  for (size_t i = 0; i < v.size(); ++i) a[i] = std::abs(v[i] - centre);
  return 1.4826 * median_of(std::move(a));
}

double wrap360(double d) {
  d = std::fmod(d, 360.0);
  if (d < 0) d += 360.0;
  if (d >= 360.0) d -= 360.0;
  return d;
}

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

// Cells that stand out of their clock neighbours' median (5 columns) by more than
// max(k sigma, fraction x |median|) become unmeasured: single-ray spikes where the laser grazes
// a step's face, which the grid's per-ray confidence does not always flag. A smooth defect's
// top differs from that median by its curvature over 1-2 columns only. Returns the count.
size_t despike(cv::Mat1f& dev, double k, double fraction) {
  const int R = dev.rows, N = dev.cols;
  std::vector<double> all;
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < N; ++c)
      if (std::isfinite(dev(r, c))) all.push_back(dev(r, c));
  if (all.size() < 10 || N < 5) return 0;
  const double sigma = mad_sigma(all, median_of(all));
  std::vector<std::pair<int, int>> out;
  float w[5];
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < N; ++c) {
      const float v = dev(r, c);
      if (!std::isfinite(v)) continue;
      int n = 0;
      for (int d = -2; d <= 2; ++d) {
        const float x = dev(r, (c + d + N) % N);
        if (std::isfinite(x)) w[n++] = x;
      }
      if (n < 3) continue;
      std::sort(w, w + n);
      const double med = n % 2 ? w[n / 2] : 0.5 * (w[n / 2 - 1] + w[n / 2]);
      if (std::abs(v - med) > std::max(k * sigma, fraction * std::abs(med))) out.push_back({r, c});
    }
  for (auto [r, c] : out) dev(r, c) = std::numeric_limits<float>::quiet_NaN();
  return out.size();
}

struct Cell {
  int r, c;
};

// Dilation by a (2 kr + 1) x (2 kc + 1) rectangle, wrapping round the clock seam.
cv::Mat1b dilate_wrapped(const cv::Mat1b& mask, int kr, int kc) {
  const int N = mask.cols;
  kc = std::min(kc, N);
  cv::Mat padded, dil;
  cv::copyMakeBorder(mask, padded, 0, 0, kc, kc, cv::BORDER_WRAP);
  cv::dilate(padded, dil, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * kc + 1, 2 * kr + 1)), cv::Point(-1, -1), 1,
             cv::BORDER_CONSTANT, cv::Scalar(0));
  return dil(cv::Rect(kc, 0, N, mask.rows)).clone();
}

bool measured_cell(const Grid& g, int r, int c, double min_conf) {
  return std::isfinite(g.radius_mm(r, c)) && g.confidence(r, c) >= min_conf;
}

CellExtent extent_of(const Grid& g, const std::vector<Cell>& cells) {
  CellExtent e;
  if (cells.empty()) return e;
  const int N = g.rays;
  int rmin = cells[0].r, rmax = cells[0].r;
  std::vector<char> used(size_t(N), 0);
  for (const Cell& k : cells) {
    rmin = std::min(rmin, k.r);
    rmax = std::max(rmax, k.r);
    used[size_t(k.c)] = 1;
  }
  const double half_row_m = g.step_mm / 2000.0;
  e.chainage_start_m = g.chainage_m(rmin) - half_row_m;
  e.chainage_end_m = g.chainage_m(rmax) + half_row_m;
  e.rows = rmax - rmin + 1;
  e.length_mm = e.rows * g.step_mm;
  const int n_used = int(std::count(used.begin(), used.end(), 1));
  e.coverage = double(n_used) / N;
  // The clock span is the complement of the longest run of empty columns (circularly).
  int best_len = 0, best_end = -1;  // the empty run ends just before column best_end
  if (n_used < N) {
    int first_used = 0;
    while (!used[size_t(first_used)]) ++first_used;
    int run = 0;
    for (int k = 1; k <= N; ++k) {
      const int c = (first_used + k) % N;
      if (!used[size_t(c)]) {
        ++run;
      } else {
        if (run > best_len) best_len = run, best_end = c;
        run = 0;
      }
    }
  }
  const double half_col = g.clock_step_deg() / 2;
  if (best_end < 0) {
    e.clock_start_deg = 0;
    e.clock_end_deg = 360;
    e.cols = N;
  } else {
    e.cols = N - best_len;
    const int start = best_end, last = (best_end + e.cols - 1) % N;
    e.clock_start_deg = wrap360(g.clock_deg(start) - half_col);
    e.clock_end_deg = wrap360(g.clock_deg(last) + half_col);
  }
  e.arc_mm = e.cols * g.arc_step_mm();
  return e;
}

// Sub-cell peak of a parabola through (-1, fm), (0, f0), (1, fp): offset (clamped to
// +-0.5 cell) and value. Without both neighbours, the cell itself.
void parabola_peak(double fm, double f0, double fp, double& offset, double& value) {
  offset = 0;
  value = f0;
  if (!std::isfinite(fm) || !std::isfinite(fp)) return;
  const double a = 0.5 * (fm + fp - 2 * f0), b = 0.5 * (fp - fm);
  if (!(a < 0)) return;
  offset = std::clamp(-b / (2 * a), -0.5, 0.5);
  value = f0 + b * offset + a * offset * offset;
}

// Positions (in samples) where the 1-D profile p falls below `level`, walking out from i0.
void band_at(const std::vector<double>& p, long i0, double level, double& left, double& right) {
  const long n = long(p.size());
  long j = i0;
  while (j > 0 && p[size_t(j - 1)] >= level) --j;
  left = j > 0 ? (j - 1) + (level - p[size_t(j - 1)]) / (p[size_t(j)] - p[size_t(j - 1)]) : j - 0.5;
  j = i0;
  while (j < n - 1 && p[size_t(j + 1)] >= level) ++j;
  right = j < n - 1 ? j + (p[size_t(j)] - level) / (p[size_t(j)] - p[size_t(j + 1)]) : j + 0.5;
}

// Outermost crossings of `level` over the whole profile (several ridges: their whole span).
void extent_at(const std::vector<double>& p, double level, double& left, double& right) {
  const long n = long(p.size());
  long jl = 0, jr = n - 1;
  while (jl < n && p[size_t(jl)] < level) ++jl;
  while (jr >= 0 && p[size_t(jr)] < level) --jr;
  if (jl > jr) { left = right = 0; return; }
  left = jl > 0 ? (jl - 1) + (level - p[size_t(jl - 1)]) / (p[size_t(jl)] - p[size_t(jl - 1)]) : jl - 0.5;
  right = jr < n - 1 ? jr + (p[size_t(jr)] - level) / (p[size_t(jr)] - p[size_t(jr + 1)]) : jr + 0.5;
}

// The defect's peak from its top: the defect's cells at or above `level`, 8-connected to the
// highest cell (another ridge of a wrinkle is not mixed in), plus that cell's 3x3 neighbours.
// The square root of the height is fitted by a quadric a + b x + c y + d x^2 + e y^2 + f xy
// (x mm along the axis, y mm of arc from the highest cell): a raised cosine's top becomes a cosine, whose quartic term
// (what a quadric cannot follow) is 4x smaller; a Gaussian stays one. When the fit has no
// maximum inside the top (a flat plate's plateau), the peak is the top's median and its
// location the top's centroid. Returns false only when the top is a single cell.
struct Peak {
  double value = 0, x_mm = 0, y_mm = 0;
  bool fitted = false;
};
bool peak_of(const Grid& g, const cv::Mat1f& dev, const cv::Mat1b& member, Cell pk, int sign, double level, Peak& out) {
  const int R = dev.rows, N = dev.cols;
  auto val = [&](int r, int oc) { return sign * double(dev(r, ((pk.c + oc) % N + N) % N)); };
  std::set<std::pair<int, int>> seen{{pk.r, 0}};
  std::vector<std::array<int, 2>> stack{{pk.r, 0}}, top;  // (row, column offset from the highest cell)
  while (!stack.empty()) {
    auto [r, dc] = stack.back();
    stack.pop_back();
    top.push_back({r, dc});
    for (int a = -1; a <= 1; ++a)
      for (int b = -1; b <= 1; ++b) {
        const int rr = r + a, oc = dc + b;
        if (rr < 0 || rr >= R || std::abs(oc) > N / 2 || seen.count({rr, oc})) continue;
        if (!member(rr, ((pk.c + oc) % N + N) % N)) continue;
        const bool near = std::abs(rr - pk.r) <= 1 && std::abs(oc) <= 1;  // always: a parabola's 3 points
        const double v = val(rr, oc);
        if (!(v >= level) && !(near && v > 0)) continue;
        seen.insert({rr, oc});
        stack.push_back({rr, oc});
      }
  }
  if (top.size() < 2) return false;
  std::set<int> rows, cols;
  int rmin = R, rmax = -1, cmin = N, cmax = -N;
  std::vector<double> vals;
  double sw = 0, sx = 0, sy = 0;
  for (auto& t : top) {
    rows.insert(t[0]), cols.insert(t[1]);
    rmin = std::min(rmin, t[0]), rmax = std::max(rmax, t[0]);
    cmin = std::min(cmin, t[1]), cmax = std::max(cmax, t[1]);
    const double v = val(t[0], t[1]);
    if (v >= level) {
      vals.push_back(v);
      sw += v, sx += v * (t[0] - pk.r) * g.step_mm, sy += v * t[1] * g.arc_step_mm();
    }
  }
  // The plateau answer, also the fallback.
  out.value = vals.empty() ? val(pk.r, 0) : median_of(vals);
  out.x_mm = sw > 0 ? sx / sw : 0;
  out.y_mm = sw > 0 ? sy / sw : 0;
  out.fitted = false;
  const bool ax = rows.size() >= 3, ar = cols.size() >= 3;
  const int np = 1 + (ax ? 2 : 0) + (ar ? 2 : 0) + (ax && ar ? 1 : 0);
  if ((!ax && !ar) || int(top.size()) < np + 2) return true;
  Eigen::MatrixXd A(top.size(), np);
  Eigen::VectorXd v(top.size());
  for (size_t i = 0; i < top.size(); ++i) {
    const double x = (top[i][0] - pk.r) * g.step_mm, y = top[i][1] * g.arc_step_mm();
    int k = 0;
    A(long(i), k++) = 1;
    if (ax) A(long(i), k++) = x, A(long(i), k++) = x * x;
    if (ar) A(long(i), k++) = y, A(long(i), k++) = y * y;
    if (ax && ar) A(long(i), k++) = x * y;
    v[long(i)] = std::sqrt(std::max(val(top[i][0], top[i][1]), 0.0));
  }
  const Eigen::VectorXd q = A.colPivHouseholderQr().solve(v);
  if (!q.allFinite()) return true;
  double bx = 0, dxx = 0, cy = 0, eyy = 0, fxy = 0;
  int k = 1;
  if (ax) bx = q[k++], dxx = q[k++];
  if (ar) cy = q[k++], eyy = q[k++];
  if (ax && ar) fxy = q[k++];
  // Vertex: gradient zero, a negative definite Hessian, inside the top (half a cell of slack).
  double x = 0, y = 0;
  if (ax && ar) {
    const double h11 = 2 * dxx, h22 = 2 * eyy, h12 = fxy, det = h11 * h22 - h12 * h12;
    if (!(h11 < 0 && det > 0)) return true;
    x = (-bx * h22 + cy * h12) / det;
    y = (-cy * h11 + bx * h12) / det;
  } else if (ax) {
    if (!(dxx < 0)) return true;
    x = -bx / (2 * dxx);
  } else {
    if (!(eyy < 0)) return true;
    y = -cy / (2 * eyy);
  }
  if (x < (rmin - pk.r - 0.5) * g.step_mm || x > (rmax - pk.r + 0.5) * g.step_mm || y < (cmin - 0.5) * g.arc_step_mm() ||
      y > (cmax + 0.5) * g.arc_step_mm())
    return true;
  const double root = q[0] + bx * x + dxx * x * x + cy * y + eyy * y * y + fxy * x * y;
  if (!(root > 0) || !std::isfinite(root)) return true;
  out.value = root * root;
  out.x_mm = x;
  out.y_mm = y;
  out.fitted = true;
  return true;
}

// Support of a 1-D defect profile (samples) of peak height pk (the fitted one, not the highest
// sample, which noise or an edge's overshoot raise): the half-peak span, plus one half-peak band for
// peaked shapes (exact for raised cosines and triangles, whose half-peak band is half their
// support), nothing more for flat-topped ones (plates), told apart by the ratio of the bands
// at 25 % and 75 % of the peak (plate ~1; raised cosine 2, Gaussian 2.2, triangle 3; a narrow
// ridge measured with its top blurred flat reaches ~1.6, a 20 mm joint sampled every 5 mm ~1.5
// but with edges one sample wide). `centre`: the middle of the half-peak span (a better
// location than the peak for a plateau).
double support_of(const std::vector<double>& p, double pk, double& centre, double sharp_samples = 1.0) {
  centre = 0;
  if (p.empty()) return 0;
  const long i0 = long(std::max_element(p.begin(), p.end()) - p.begin());
  // A mean of lines across a short defect peaks lower than the defect: its own maximum then.
  pk = std::min(pk, p[size_t(i0)]);
  if (!(pk > 0)) return 0;
  double l50, r50, el, er, l25, r25, l75 = 0, r75 = 0;
  band_at(p, i0, 0.5 * pk, l50, r50);
  band_at(p, i0, 0.25 * pk, l25, r25);
  if (p[size_t(i0)] >= 0.75 * pk) band_at(p, i0, 0.75 * pk, l75, r75);
  extent_at(p, 0.5 * pk, el, er);
  // Flat: the 25 % band hardly wider than the 75 % band, or (coarsely sampled sharp edges) each
  // edge rising from 25 % to 75 % within one sample.
  const double w25 = r25 - l25, w75 = r75 - l75;
  const bool flat = w25 <= kFlatRatio * w75 || (w25 <= kFlatRatioSharp * w75 && (w25 - w75) / 2 <= sharp_samples);
  centre = 0.5 * (el + er);
  return (er - el) + (flat ? 0.0 : r50 - l50);
}

// Ridges of a 1-D profile: maxima of at least half the top, two of them separate ridges when the
// profile between them dips below kRidgeDip x the lower one and by at least min_drop (a
// wrinkle's waves; the roughness and noise on one smooth crest modulate it by a few per cent,
// on a defect near the threshold by the noise itself).
constexpr double kRidgeDip = 0.8;
constexpr double kRidgeDropSigma = 3;
int ridges_of(const std::vector<double>& p, double min_drop) {
  if (p.size() < 3) return p.empty() ? 0 : 1;
  const double top = *std::max_element(p.begin(), p.end());
  if (!(top > 0)) return 0;
  int n = 0;
  double cur = 0, dip = 0;  // the current ridge's maximum; the lowest value since it
  for (size_t i = 0; i < p.size(); ++i) {
    const double v = p[i];
    if (n == 0) {
      if (v >= 0.5 * top) n = 1, cur = v, dip = v;
      continue;
    }
    if (v > cur && dip >= kRidgeDip * cur) { cur = v, dip = v; continue; }  // still climbing the same ridge
    dip = std::min(dip, v);
    auto apart = [&](double next) { return dip < kRidgeDip * std::min(cur, next) && std::min(cur, next) - dip >= min_drop; };
    if (v >= 0.5 * top && apart(v)) {
      // A lower point between: a new ridge once this one peaks (climb it first).
      size_t j = i;
      while (j + 1 < p.size() && p[j + 1] >= p[j]) ++j;
      if (apart(p[j])) ++n, cur = p[j], dip = p[j], i = j;
    } else if (v > cur) {
      cur = v, dip = v;
    }
  }
  return n;
}

// Median of the finite values of one row of profile samples (a ring's axial profile).
double finite_median(std::vector<double>& v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  return v.empty() ? 0.0 : median_of(v);
}

// The near edge of a recessed step (a joint, a circumferential groove) as the camera saw it.
// The camera, `ahead_mm` behind the laser sheet on the axis, sees the wall at radius R + h only
// over a lip at R that ends at least s(h) = ahead h / (R + h) before it: past a sharp near edge
// the first s(D) of a floor of depth D is hidden, and a ring there reads something of the lip
// (defects-445's joint: a ring 0.2 mm past the edge reads a fifth of the depth, with its usual
// confidence), never the floor. So the ring readings bound the edge e without trusting the
// hidden ones: the first ring f that sees the floor (>= 75 % of D, depth h_f) needs
// e <= z_f - s(h_f); the last ring l before it that reads the lip (< 25 % of D) is either on the
// lip or in the shadow, so e > z_l - s(D). Rings between (partial readings) say nothing
// reliable. The edge is the middle of that interval: the half-depth crossing of the visible
// profile moved toward the camera by the shadow. `p` is the axial profile (depth positive) on
// rows row0_mm + i step_mm, `near` -1 when the camera is at the low-chainage end (travelling
// toward increasing chainage), +1 otherwise. Returns the edge in mm of chainage, NaN when the
// profile has no lip ring and floor ring on the near side.
double occluded_near_edge_mm(const std::vector<double>& p, double row0_mm, double step_mm,
                             const std::vector<double>& rings_mm, int near, double depth, double radius_mm,
                             double ahead_mm) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!(depth > 0) || !(ahead_mm > 0) || !(radius_mm > 0) || p.empty()) return nan;
  auto shadow = [&](double h) { return ahead_mm * h / (radius_mm + h); };
  // Ring samples as u, increasing away from the camera.
  std::vector<std::pair<double, double>> q;
  for (double z : rings_mm) {
    const long i = std::lround((z - row0_mm) / step_mm);
    if (i < 0 || i >= long(p.size()) || !std::isfinite(p[size_t(i)])) continue;
    q.push_back({near < 0 ? z : -z, p[size_t(i)]});
  }
  std::sort(q.begin(), q.end());
  size_t f = 0;
  while (f < q.size() && q[f].second < 0.75 * depth) ++f;
  if (f == 0 || f == q.size()) return nan;
  long l = long(f) - 1;
  while (l >= 0 && q[size_t(l)].second >= 0.25 * depth) --l;
  if (l < 0) return nan;
  const double lo = q[size_t(l)].first - shadow(depth), hi = std::min(q[f].first, q[f].first - shadow(q[f].second));
  if (!(hi > lo)) return nan;
  const double u = 0.5 * (lo + hi);
  return near < 0 ? u : -u;
}

// The far edge of a protrusion (a plate, a step into the bore) as the camera saw it: the mirror
// of occluded_near_edge_mm. The camera looks over the plate's top, at R - H, toward the laser
// sheet; the wall at R just past the far edge e is behind the top: the line of sight to the
// laser on the wall at u passes radius R - H at u - s with s = ahead H / R (camera on the axis),
// so the wall is hidden while u - s < e (13 mm at 300 mm: 17.5 mm of wall; on lab-445 the ring
// 15 mm past the edge has most of its rays low-confidence or none, the rest read the wall). So: the last ring t that
// reads the top (>= 75 % of H) has the laser on the plate, e > u_t; the first ring w after it
// that reads the wall (< 25 %) saw past the top, e <= u_w - s; rings between (hidden, partial,
// unmeasured) are censored. The edge is the middle of that interval. `p`: the axial profile
// (height positive, NaN where too little of the ring was measured) on rows row0_mm + i step_mm;
// `far` +1 when the far edge is at the high-chainage end; `shadow` s for the camera that sees
// most (the one farther from the wall: R + its offset in the denominator); `hidden`: a ring
// between t and w saw nothing. NaN without both rings, or when they contradict a step (a ring
// reads the wall well within s of the top: a flank the camera sees).
double occluded_far_edge_mm(const std::vector<double>& p, double row0_mm, double step_mm,
                            const std::vector<double>& rings_mm, int far, double height, double shadow,
                            bool* hidden) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  *hidden = false;
  if (!(height > 0) || !(shadow > 0) || p.empty()) return nan;
  std::vector<std::pair<double, double>> q;  // (u, reading: NaN not seen), u increasing away from the camera
  for (double z : rings_mm) {
    const long i = std::lround((z - row0_mm) / step_mm);
    if (i >= 0 && i < long(p.size())) q.push_back({far > 0 ? z : -z, p[size_t(i)]});
  }
  std::sort(q.begin(), q.end());
  long t = -1;
  for (long k = 0; k < long(q.size()); ++k)
    if (q[size_t(k)].second >= 0.75 * height) t = k;
  if (t < 0) return nan;
  size_t w = size_t(t) + 1;
  while (w < q.size() && !(q[w].second < 0.25 * height)) *hidden |= !std::isfinite(q[w++].second);
  if (w == q.size()) return nan;
  const double lo = q[size_t(t)].first, hi = q[w].first - shadow;
  // Both bounds hold to the rings' relative positions (encoder steps) and the edge's own ramp:
  // an interval up to kShadowSlackMm inverted still pins the edge between them.
  if (!(hi > lo - kShadowSlackMm)) return nan;
  const double u = 0.5 * (lo + hi);
  return far > 0 ? u : -u;
}

std::string fixed(double v, int d) { return io::format_fixed(v, d); }
double rounded(double v, int d) {
  const double s = std::pow(10.0, d);
  return std::round(v * s) / s;
}

}  // namespace

void DefectOptions::register_options(cli::OptionSet& set) {
  set.add("min-confidence", min_confidence, "", "cells below this confidence are unmeasured (never defects)", 0.0, 1.0);
  set.add("k-sigma", k_sigma, "", "seed threshold = max(k-sigma x noise sigma, floor-mm)", 0.5, 100.0);
  set.add("floor-mm", floor_mm, "mm", "lowest seed threshold", 0.0, 100.0);
  set.add("noise-model", noise_model, "",
          "clock: a defect needs a part of at least --min-area-mm2 reaching k-sigma x the sigma of its clock "
          "angle (per column, over --noise-window-deg, at least the grid's); global: the grid's sigma alone");
  set.add("noise-window-deg", noise_window_deg, "deg", "clock noise model: smoothing window of the per-column sigma", 0.5,
          360.0);
  set.add("grow-fraction", grow_fraction, "", "hysteresis: regions grow over cells >= this x the seed threshold", 0.05,
          1.0);
  set.add("min-area-mm2", min_area_mm2, "mm^2", "smaller defects are dropped", 0.0, 1e9);
  set.add("min-width-mm", min_width_mm, "mm", "regions narrower than this around the pipe are dropped (streaks)", 0.0,
          1e6);
  set.add("spike-k", spike_k, "", "cells off their 5 clock neighbours' median by > max(spike-k x sigma, "
          "spike-fraction x |median|) are unmeasured (0: off)", 0.0, 1000.0);
  set.add("spike-fraction", spike_fraction, "", "see --spike-k", 0.0, 10.0);
  set.add("edge-guard-mm", edge_guard_mm, "mm", "no defect may start (seed) this close to a listed unmeasured area", 0.0,
          1000.0);
  set.add("merge-gap-mm", merge_gap_mm, "mm", "same-sign regions closer than this are one defect (0: off)", 0.0, 1000.0);
  set.add("baseline", baseline, "",
          "local: deviation from a running-median radius and each ring's ovality; grid: the grid's deviation");
  set.add("baseline-window-m", baseline_window_m, "m", "local baseline's running-median window (0: whole grid)", 0.0,
          1e6);
  set.add("moderate-pct", moderate_pct, "%", "severity: height >= this % of the nominal diameter is moderate", 0.0,
          100.0);
  set.add("severe-pct", severe_pct, "%", "severity: height >= this % of the nominal diameter is severe", 0.0, 100.0);
  set.add("wrinkle-aspect", wrinkle_aspect, "", "footprint length >= this x width: a wrinkle (fold along the axis)", 1.0,
          1000.0);
  set.add("ring-coverage", ring_coverage, "", "covering >= this fraction of the circumference: a circumferential ring",
          0.1, 1.0);
  set.add("min-unmeasured-area-mm2", min_unmeasured_area_mm2, "mm^2", "smaller unmeasured areas are counted, not listed",
          0.0, 1e12);
}

int label_wrapped(const cv::Mat1b& mask, cv::Mat1i& labels) {
  const int R = mask.rows, N = mask.cols;
  labels = cv::Mat1i::zeros(R, N);
  if (R == 0 || N == 0) return 0;
  cv::Mat1i raw;
  const int n = cv::connectedComponents(mask, raw, 8, CV_32S);
  std::vector<int> parent(static_cast<size_t>(n));
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> find = [&](int x) { return parent[size_t(x)] == x ? x : parent[size_t(x)] = find(parent[size_t(x)]); };
  if (N > 2)
    for (int r = 0; r < R; ++r) {
      const int a = raw(r, 0);
      if (!a) continue;
      for (int dr = -1; dr <= 1; ++dr) {
        const int rr = r + dr;
        if (rr < 0 || rr >= R) continue;
        const int b = raw(rr, N - 1);
        if (b) parent[size_t(find(a))] = find(b);
      }
    }
  std::vector<int> compact(size_t(n), 0);
  int next = 0;
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < N; ++c) {
      const int a = raw(r, c);
      if (!a) continue;
      const int root = find(a);
      if (!compact[size_t(root)]) compact[size_t(root)] = ++next;
      labels(r, c) = compact[size_t(root)];
    }
  return next;
}

std::string oclock(double clock_deg) {
  long minutes = std::lround(wrap360(clock_deg) * 2.0) % 720;  // 12 h = 360 deg: 0.5 deg a minute
  long h = minutes / 60, m = minutes % 60;
  if (h == 0) h = 12;
  char buf[16];
  std::snprintf(buf, sizeof buf, "%ld:%02ld", h, m);
  return buf;
}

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
    double p[5];
    if (!fit_ring_harmonics(basis, rv, p)) continue;
    a0[size_t(r)] = p[0];
    a1[size_t(r)] = p[1];
    b1[size_t(r)] = p[2];
    a2[size_t(r)] = p[3];
    b2[size_t(r)] = p[4];
  }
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

DefectResult detect_defects(const Grid& g, const DefectOptions& o) {
  const int R = g.rows(), N = g.rays;
  if (N < 3 || R < 1) throw DataError("grid of at least 1 row and 3 rays, got " + std::to_string(R) + " x " + std::to_string(N));
  if (!(g.step_mm > 0) || !(g.reference_radius_mm > 0 || g.nominal_radius_mm > 0))
    throw DataError("grid with a positive row step and a reference or nominal radius");
  DefectResult res;
  res.deviation_mm = local_deviation(g, o);
  cv::Mat1f& dev = res.deviation_mm;
  const double cell_mm2 = g.step_mm * g.arc_step_mm();
  if (o.spike_k > 0) res.rejected_cells = despike(dev, o.spike_k, o.spike_fraction);

  cv::Mat1b measured(R, N, uchar(0));
  std::vector<double> vals;
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < N; ++c)
      if (std::isfinite(dev(r, c))) {
        measured(r, c) = 1;
        vals.push_back(dev(r, c));
      }
  res.measured_cells = vals.size();
  res.unmeasured_cells = size_t(R) * size_t(N) - vals.size();
  if (!vals.empty()) {
    const double med = median_of(vals);
    res.noise_sigma_mm = mad_sigma(vals, med);
  }
  res.threshold_mm = std::max(o.k_sigma * res.noise_sigma_mm, o.floor_mm);
  res.low_threshold_mm = o.grow_fraction * res.threshold_mm;
  if (!(res.threshold_mm > 0)) res.threshold_mm = res.low_threshold_mm = std::numeric_limits<double>::min();
  res.labels = cv::Mat1i::zeros(R, N);
  // Per clock angle (column): where the stereo depth is ill-conditioned (the ring at a shallow
  // angle to the image rows: lab-445's 15-45 deg sectors read a sigma of 0.23 mm where the
  // whole reads 0.17) the wall's noise is higher, and 5 global sigmas let sub-millimetre streaks
  // through. Each column's sigma is the MAD of its cells below the global threshold (the
  // defects left out), smoothed over the window, never below the global one. It decides only
  // which groups are defects (below); their cells, and so their sizes, are the global threshold's.
  res.clock_sigma_mm.assign(size_t(N), res.noise_sigma_mm);
  if (o.noise_model == "clock" && res.noise_sigma_mm > 0) {
    std::vector<double> raw(size_t(N), std::numeric_limits<double>::quiet_NaN()), col;
    for (int c = 0; c < N; ++c) {
      col.clear();
      for (int r = 0; r < R; ++r)
        if (measured(r, c) && std::abs(dev(r, c)) < res.threshold_mm) col.push_back(dev(r, c));
      if (col.size() >= 20) raw[size_t(c)] = mad_sigma(col, median_of(col));
    }
    const int hw = std::max(0, int(std::lround(o.noise_window_deg / 2 / g.clock_step_deg())));
    for (int c = 0; c < N; ++c) {
      double sum = 0;
      int n = 0;
      for (int k = -hw; k <= hw; ++k) {
        const double v = raw[size_t(((c + k) % N + N) % N)];
        if (std::isfinite(v)) sum += v, ++n;
      }
      if (n) res.clock_sigma_mm[size_t(c)] = std::max(res.noise_sigma_mm, sum / n);
    }
  } else if (o.noise_model != "global" && o.noise_model != "clock") {
    throw UsageError("--noise-model: expected clock or global, got '" + o.noise_model + "'");
  }
  const bool clock_model = o.noise_model == "clock";
  std::vector<double> seed_th(static_cast<size_t>(N));
  res.max_threshold_mm = res.threshold_mm;
  for (int c = 0; c < N; ++c) {
    seed_th[size_t(c)] = std::max(res.threshold_mm, o.k_sigma * res.clock_sigma_mm[size_t(c)]);
    res.max_threshold_mm = std::max(res.max_threshold_mm, seed_th[size_t(c)]);
  }

  // Unmeasured areas; the guard band around them, where a ring half on a dark spot reads
  // biased radii with a confidence that looks fine: no defect may start there.
  cv::Mat1b listed(R, N, uchar(0)), guard;
  {
    cv::Mat1b um = 1 - measured;
    cv::Mat1i lab;
    const int n = label_wrapped(um, lab);
    std::vector<std::vector<Cell>> cells(static_cast<size_t>(n));
    for (int r = 0; r < R; ++r)
      for (int c = 0; c < N; ++c)
        if (lab(r, c)) cells[size_t(lab(r, c) - 1)].push_back({r, c});
    for (auto& cs : cells) {
      UnmeasuredArea a;
      a.cells = int(cs.size());
      a.area_mm2 = a.cells * cell_mm2;
      res.unmeasured_total_mm2 += a.area_mm2;
      if (a.area_mm2 < o.min_unmeasured_area_mm2) continue;
      for (const Cell& k : cs) listed(k.r, k.c) = 1;
      a.extent = extent_of(g, cs);
      res.unmeasured_listed_mm2 += a.area_mm2;
      res.unmeasured.push_back(a);
    }
    std::sort(res.unmeasured.begin(), res.unmeasured.end(), [](const UnmeasuredArea& a, const UnmeasuredArea& b) {
      if (a.extent.chainage_start_m != b.extent.chainage_start_m) return a.extent.chainage_start_m < b.extent.chainage_start_m;
      return a.extent.clock_start_deg < b.extent.clock_start_deg;
    });
    for (size_t i = 0; i < res.unmeasured.size(); ++i) res.unmeasured[i].id = int(i + 1);
  }

  guard = o.edge_guard_mm > 0 ? dilate_wrapped(listed, int(std::floor(o.edge_guard_mm / g.step_mm + 1e-9)),
                                               int(std::floor(o.edge_guard_mm / g.arc_step_mm() + 1e-9)))
                               : cv::Mat1b(R, N, uchar(0));
  struct Found {
    Defect d;
    std::vector<Cell> cells;
  };
  std::vector<Found> found;
  const int kr = int(std::floor(o.merge_gap_mm / (2 * g.step_mm) + 1e-9));
  const int kc = std::min(N, int(std::floor(o.merge_gap_mm / (2 * g.arc_step_mm()) + 1e-9)));
  for (int sign : {-1, +1}) {
    cv::Mat1b grow(R, N, uchar(0));
    for (int r = 0; r < R; ++r)
      for (int c = 0; c < N; ++c)
        if (measured(r, c) && sign * dev(r, c) >= res.low_threshold_mm) grow(r, c) = 1;
    cv::Mat1i parts;
    const int np = label_wrapped(grow, parts);
    // Seeded by the global threshold: a part of a defect. Clock model: a group of parts is a
    // defect of its own only with a part of at least min_area_mm2 seeded by its clock's
    // threshold (a noisier sector's thresholds drop lone streaks, and groups of fragments none
    // of which would be a defect alone; not a wrinkle's lower ridges or a joint's ends).
    std::vector<char> seeded(size_t(np) + 1, 0), strong(size_t(np) + 1, 0);
    std::vector<int> part_cells(size_t(np) + 1, 0);
    for (int r = 0; r < R; ++r)
      for (int c = 0; c < N; ++c)
        if (parts(r, c)) {
          ++part_cells[size_t(parts(r, c))];
          if (guard(r, c)) continue;
          const double v = sign * dev(r, c);
          if (v >= res.threshold_mm) seeded[size_t(parts(r, c))] = 1;
          if (v >= seed_th[size_t(c)]) strong[size_t(parts(r, c))] = 1;
        }
    cv::Mat1b kept(R, N, uchar(0));
    for (int r = 0; r < R; ++r)
      for (int c = 0; c < N; ++c)
        if (parts(r, c) && seeded[size_t(parts(r, c))]) kept(r, c) = 1;
    // Groups: the kept regions dilated by half the merge gap, the dilation wrapping round the seam.
    cv::Mat1i groups;
    if (kr > 0 || kc > 0) {
      label_wrapped(dilate_wrapped(kept, kr, kc), groups);
    } else {
      label_wrapped(kept, groups);
    }
    std::map<int, Found> by_group;
    std::map<int, std::set<int>> group_parts;
    std::set<int> strong_groups;
    for (int r = 0; r < R; ++r)
      for (int c = 0; c < N; ++c)
        if (kept(r, c) && strong[size_t(parts(r, c))] && part_cells[size_t(parts(r, c))] * cell_mm2 >= o.min_area_mm2)
          strong_groups.insert(groups(r, c));
    for (int r = 0; r < R; ++r)
      for (int c = 0; c < N; ++c)
        if (kept(r, c) && (!clock_model || strong_groups.count(groups(r, c)))) {
          by_group[groups(r, c)].cells.push_back({r, c});
          if (part_cells[size_t(parts(r, c))] * cell_mm2 >= o.min_area_mm2) group_parts[groups(r, c)].insert(parts(r, c));
        }
    for (auto& [gid, f] : by_group) {
      f.d.cells = int(f.cells.size());
      f.d.area_mm2 = f.d.cells * cell_mm2;
      if (f.d.area_mm2 < o.min_area_mm2 || f.d.area_mm2 <= 0) continue;
      f.d.parts = std::max(1, int(group_parts[gid].size()));
      f.d.direction = sign < 0 ? "inward" : "outward";
      f.d.peak_mm = sign;  // sign carrier until measured below
      found.push_back(std::move(f));
    }
  }

  // Which found region owns each cell: a size fit leaves out its neighbours' cells.
  cv::Mat1i owner(R, N, 0);
  for (size_t i = 0; i < found.size(); ++i)
    for (const Cell& k : found[i].cells) owner(k.r, k.c) = int(i + 1);
  // An edge "rises within one sample" of the profile, or within one ring spacing: rows between
  // rings are interpolated, so a sharp edge is one ring spacing wide whatever the row step.
  const double sharp_samples = std::max(1.0, g.ring_spacing_mm / g.step_mm);
  for (size_t fi = 0; fi < found.size(); ++fi) {
    Found& f = found[fi];
    Defect& d = f.d;
    const int s = d.peak_mm < 0 ? -1 : 1;
    d.extent = extent_of(g, f.cells);
    // Highest cell, then the peak by a least-squares quadric over the defect's top (the highest
    // cell alone is biased high by the noise); a parabola through its neighbours as the fallback.
    cv::Mat1b member(R, N, uchar(0));
    for (const Cell& k : f.cells) member(k.r, k.c) = 1;
    // The top: the cell whose 5 clock neighbours (of the defect's cells, in its row: rows may be
    // 5 mm apart and a defect only 3 rows long) have the highest median, and that median, which
    // the noise does not raise the way it raises the highest cell.
    Cell pk = f.cells[0];
    double best = -1, vol = 0;
    for (const Cell& k : f.cells) {
      vol += std::abs(dev(k.r, k.c));
      float w[5];
      int n = 0;
      for (int b = -2; b <= 2; ++b) {
        const int c = ((k.c + b) % N + N) % N;
        if (member(k.r, c)) w[n++] = float(s * dev(k.r, c));
      }
      std::nth_element(w, w + n / 2, w + n);
      const double v = n >= 3 ? w[n / 2] : 0.0;
      if (v > best) best = v, pk = k;
    }
    if (!(best > 0)) {  // a thin region: its highest cell
      for (const Cell& k : f.cells)
        if (s * dev(k.r, k.c) > best) best = s * dev(k.r, k.c), pk = k;
    }
    d.volume_mm3 = vol * cell_mm2;
    Peak P;
    double peak, dr_mm, dc_mm;
    if (peak_of(g, dev, member, pk, s, kTopFraction * best, P)) {
      peak = P.value, dr_mm = P.x_mm, dc_mm = P.y_mm;
    } else {
      auto at = [&](int r, int c) -> double {
        if (r < 0 || r >= R) return std::numeric_limits<double>::quiet_NaN();
        const float v = dev(r, (c % N + N) % N);
        return std::isfinite(v) ? s * double(v) : std::numeric_limits<double>::quiet_NaN();
      };
      double dr, vr, dc, vc;
      parabola_peak(at(pk.r - 1, pk.c), best, at(pk.r + 1, pk.c), dr, vr);
      parabola_peak(at(pk.r, pk.c - 1), best, at(pk.r, pk.c + 1), dc, vc);
      peak = best > 0 ? vr * vc / best : best;  // multiplicative: exact for a separable h a(x) b(y)
      dr_mm = dr * g.step_mm;
      dc_mm = dc * g.arc_step_mm();
    }
    d.peak_mm = s * peak;
    d.measured_peak_mm = d.peak_mm;
    d.height_mm = peak;
    d.peak_chainage_m = g.chainage_m(pk.r) + dr_mm / 1000.0;
    d.peak_clock_deg = wrap360(g.clock_deg(pk.c) + dc_mm / g.arc_step_mm() * g.clock_step_deg());

    // Footprint: 1-D profiles through the peak (each the mean of 3 neighbouring lines), the
    // defect's own cells as measured, others clamped below the growth threshold (another
    // defect nearby must not extend this one).
    auto v_of = [&](int r, int c) -> double {
      c = (c % N + N) % N;
      const float x = dev(r, c);
      if (!std::isfinite(x)) return std::numeric_limits<double>::quiet_NaN();
      const double v = s * double(x);
      return member(r, c) ? v : std::clamp(v, 0.0, res.low_threshold_mm);
    };
    auto line_mean = [&](int r0, int c0, bool along_rows, int k) {
      double sum = 0;
      int n = 0;
      for (int o2 = -1; o2 <= 1; ++o2) {
        const int r = along_rows ? r0 + k : r0 + o2, c = along_rows ? c0 + o2 : c0 + k;
        if (r < 0 || r >= R) continue;
        const double v = v_of(r, c);
        if (std::isfinite(v)) sum += v, ++n;
      }
      return n ? sum / n : 0.0;
    };
    // Axial: rows of the defect's span +-1.
    int rmin = R, rmax = -1;
    for (const Cell& k : f.cells) rmin = std::min(rmin, k.r), rmax = std::max(rmax, k.r);
    const int a0 = std::max(0, rmin - 1), a1 = std::min(R - 1, rmax + 1);
    // Through the peak's cell.
    const int pr = std::clamp(pk.r + int(std::lround(dr_mm / g.step_mm)), 0, R - 1);
    const int pcol = ((pk.c + int(std::lround(dc_mm / g.arc_step_mm()))) % N + N) % N;
    const bool ring = d.extent.coverage >= o.ring_coverage;
    std::vector<double> pax;
    if (ring) {
      // Round the whole pipe: the median over every column, not 3 lines through a peak that may
      // sit anywhere on it (a column crossing a neighbouring defect or noise decided the length:
      // a 20 mm joint read 14.5 or 29.8 mm by the column).
      std::vector<double> row;
      for (int r = a0; r <= a1; ++r) {
        row.clear();
        for (int c = 0; c < N; ++c) row.push_back(v_of(r, c));
        pax.push_back(finite_median(row));
      }
    } else {
      for (int r = a0; r <= a1; ++r) pax.push_back(line_mean(pr, pcol, true, r - pr));
    }
    double centre_ax, centre_c;
    double sup_ax = support_of(pax, peak, centre_ax, sharp_samples) * g.step_mm;
    d.centre_chainage_m = g.chainage_m(a0) + centre_ax * g.step_mm / 1000.0;
    d.shadow_mm = 0;
    if (ring && s > 0 && g.ahead_mm > 0 && !g.ring_chainage_mm.empty()) {
      // A groove round the pipe: its near edge from the rings that saw the lip and the floor
      // (occluded_near_edge_mm); the far edge, facing the camera, is the profile's crossing.
      const int m = int(std::ceil((g.ring_spacing_mm + g.ahead_mm * peak / g.reference_radius_mm) / g.step_mm)) + 1;
      const int b0 = std::max(0, a0 - m), b1 = std::min(R - 1, a1 + m);
      std::vector<double> wide, row;
      for (int r = b0; r <= b1; ++r) {
        row.clear();
        for (int c = 0; c < N; ++c) row.push_back(v_of(r, c));
        wide.push_back(row.empty() ? 0.0 : finite_median(row));
      }
      double el, er;
      const long i0 = long(std::max_element(wide.begin(), wide.end()) - wide.begin());
      const double top = std::min(peak, wide[size_t(i0)]);
      band_at(wide, i0, 0.5 * top, el, er);
      double lw, rw;  // step test: the 25 % band hardly wider than the 75 % band (support_of's)
      double l75 = 0, r75 = 0;
      band_at(wide, i0, 0.25 * top, lw, rw);
      if (wide[size_t(i0)] >= 0.75 * top) band_at(wide, i0, 0.75 * top, l75, r75);
      const double w25 = rw - lw, w75 = r75 - l75;
      const bool step = w25 <= kFlatRatio * w75 || (w25 <= kFlatRatioSharp * w75 && (w25 - w75) / 2 <= sharp_samples);
      const int near = g.direction < 0 ? +1 : -1;
      const double row0_mm = g.chainage_m(b0) * 1000;
      const double e = step ? occluded_near_edge_mm(wide, row0_mm, g.step_mm, g.ring_chainage_mm, near, top,
                                                    g.reference_radius_mm, g.ahead_mm)
                            : std::numeric_limits<double>::quiet_NaN();
      if (std::isfinite(e)) {
        const double lo_mm = row0_mm + el * g.step_mm, hi_mm = row0_mm + er * g.step_mm;
        const double a_mm = near < 0 ? e : lo_mm, b_mm = near < 0 ? hi_mm : e;
        if (b_mm > a_mm) {
          d.shadow_mm = (b_mm - a_mm) - (hi_mm - lo_mm);
          sup_ax = b_mm - a_mm;
          d.centre_chainage_m = 0.5 * (a_mm + b_mm) / 1000.0;
        }
      }
    }
    // Around: columns unrolled about the peak, over the span +-1 (at most the whole ring).
    const int half = std::min(N / 2, d.extent.cols + 1);
    std::vector<double> pc;
    for (int k = -half; k < half; ++k) pc.push_back(line_mean(pr, pcol, false, k));
    double sup_c = std::min(double(N), support_of(pc, peak, centre_c, 1.0)) * g.arc_step_mm();
    d.centre_clock_deg = wrap360(g.clock_deg(pcol) + (centre_c - half) * g.clock_step_deg());
    if (ring) sup_c = N * g.arc_step_mm();

    // Ridges along and across, each on the mean of the lines within the defect's half-peak band
    // across it (the band's noise averaged): 2 or more is a wrinkle's waves.
    auto band_profile = [&](bool along) {
      const double w = along ? sup_c / g.arc_step_mm() : sup_ax / g.step_mm;
      const int k = std::max(1, int(std::lround(w / 4)));
      std::vector<double> out;
      const int lo = along ? a0 - pr : -half, hi = along ? a1 - pr : half - 1;
      for (int q = lo; q <= hi; ++q) {
        double sum = 0;
        int n = 0;
        for (int o2 = -k; o2 <= k; ++o2) {
          const int r = along ? pr + q : pr + o2, c = along ? pcol + o2 : pcol + q;
          if (r < 0 || r >= R) continue;
          const double v = v_of(r, c);
          if (std::isfinite(v)) sum += v, ++n;
        }
        out.push_back(n ? sum / n : 0.0);
      }
      return out;
    };
    const int ridges_along = ring ? 1 : ridges_of(band_profile(true), kRidgeDropSigma * res.noise_sigma_mm);
    const int ridges_across = ring ? 1 : ridges_of(band_profile(false), kRidgeDropSigma * res.noise_sigma_mm);
    const int ridges = std::max(ridges_along, ridges_across);
    d.ridges = ridges;
    auto size_of = [](double L, double alpha) { return alpha >= kPeakedAlpha ? L : L * (1 - alpha / 2); };

    // Size: a robust fit of a separable tapered cosine over the defect and its surroundings
    // (other defects' cells left out) uses every cell, where the half-peak crossings use four
    // points that the wall's roughness moves (a 2 mm x 40 x 20 mm bump read -29 % by them).
    // Per direction: tapered (alpha >= kPeakedAlpha, a cosine-like flank) the fitted support;
    // flat-topped (a plate, a joint's sharp edges blurred between rings) the span between the
    // tapers' middles. Not for rings (one axial profile) or several ridges (no single shape).
    d.flat_top = false;
    bool fit_flat_x = false;  // the fit's profile along the axis is flat-topped (a plate)
    double fit_y0_mm = 0;     // the fit's centre across, from the peak's column
    if (!ring && ridges == 1 && sup_ax > 0 && sup_c > 0) {
      std::vector<detail::SurfaceSample> samples;
      const int mr = std::max(3, (a1 - a0 + 1) / 2);
      const int r0 = std::max(0, a0 - mr), r1 = std::min(R - 1, a1 + mr);
      const long total = long(r1 - r0 + 1) * long(2 * half);
      const int stride = int(std::max(1L, total / kMaxFitSamples + 1));
      long idx = 0;
      for (int r = r0; r <= r1; ++r)
        for (int k = -half; k < half; ++k, ++idx) {
          if (idx % stride) continue;
          const int c = ((pcol + k) % N + N) % N;
          const float x = dev(r, c);
          if (!std::isfinite(x) || (owner(r, c) && owner(r, c) != int(fi) + 1)) continue;
          samples.push_back({(r - pr) * g.step_mm, k * g.arc_step_mm(), s * double(x)});
        }
      const detail::TukeySurface fit =
          detail::fit_tukey_surface(samples, peak, sup_ax, sup_c, std::max(2 * res.noise_sigma_mm, 0.05));
      if (fit.ok) {
        const double fl = size_of(fit.length_mm, fit.alpha_x), fw = size_of(fit.width_mm, fit.alpha_y);
        if (fl > 0.5 * sup_ax && fl < 2 * sup_ax && fw > 0.5 * sup_c && fw < 2 * sup_c) {
          sup_ax = fl, sup_c = fw;
          d.flat_top = fit.alpha_x < kPeakedAlpha && fit.alpha_y < kPeakedAlpha;
          d.flat_across = fit.alpha_y < kPeakedAlpha;
          fit_flat_x = fit.alpha_x < kPeakedAlpha;
          fit_y0_mm = fit.y0_mm;
          // A sharp ridge across the axis has its apex between two rings: the grid's top is the
          // chord between them, up to height x ring spacing / length low (lab-445's 15 mm triangle:
          // -1.9 mm). The straight taper is refitted on the cells rays fell in, each at its ring's
          // chainage (the rows between rings are the chords the model must see past; a ring binned
          // to its nearest row is up to half a row off, slope x 1.25 mm on a flank). When the fit
          // kept the cosine, the cosine is refitted there too and the straight taper must beat it
          // by the fit's margin (to the grid's chords a ridge can look rounded: one ring phase in
          // six of a 70 mm triangle at 6.7 mm rings). The model's apex replaces the measured peak
          // only when it passes the gates below (docs/defects.md#measures-of-a-defect).
          detail::TukeySurface ridge;
          if (fit.alpha_x >= kPeakedAlpha && g.ring_chainage_mm.size() >= 2) {
            const std::vector<double>& rc = g.ring_chainage_mm;
            std::vector<detail::SurfaceSample> on_rings;
            const double pr_mm = g.chainage_m(pr) * 1000;
            for (const detail::SurfaceSample& q : samples) {
              const int r = pr + int(std::lround(q.x_mm / g.step_mm));
              const int c = ((pcol + int(std::lround(q.y_mm / g.arc_step_mm()))) % N + N) % N;
              if (!g.binned.empty() && !g.binned(r, c)) continue;
              const double z = pr_mm + q.x_mm;
              const auto it = std::lower_bound(rc.begin(), rc.end(), z - 0.5 * g.step_mm);
              const double x = it != rc.end() && *it <= z + 0.5 * g.step_mm ? *it - pr_mm : q.x_mm;
              on_rings.push_back({x, q.y_mm, q.z});
            }
            const double scale = std::max(2 * res.noise_sigma_mm, 0.05);
            ridge = detail::refit_surface(on_rings, fit, 1.0, scale);
            if (fit.linear == 0) {
              const detail::TukeySurface cosine = detail::refit_surface(on_rings, fit, 0.0, scale);
              if (!cosine.ok || !(ridge.cost + detail::linear_margin(scale) < cosine.cost))
                ridge.ok = false;
            }
          }
          if (ridge.ok && ridge.alpha_x >= kPeakedAlpha) {
            const detail::TukeySurface& fit = ridge;
            const double apex_mm = g.chainage_m(pr) * 1000 + fit.x0_mm;
            const std::vector<double>& rc = g.ring_chainage_mm;
            const auto it = std::upper_bound(rc.begin(), rc.end(), apex_mm);
            const bool between = it != rc.begin() && it != rc.end();
            const double za = between ? *(it - 1) : 0, zb = between ? *it : 0;
            // A flat top narrower than the ring interval is not resolved (the chord and a ring near
            // the apex reading a little low make one; lab-445's triangle fits 4 mm of top between
            // rings 16 mm apart): the model is then the flanks' crossing, amplitude / alpha above
            // the offset (the wall around); a wider top was sampled and is the model's top.
            const bool unresolved = (1 - fit.alpha_x) * fit.length_mm < zb - za;
            const double apex = fit.amplitude / (unresolved ? fit.alpha_x : 1.0) + fit.offset;
            d.model_peak_mm = s * apex;
            if (between && unresolved) {
              // What the interval can hide: the highest ring at most half of it from the apex reads
              // height x (zb - za) / length low; the bound is twice that (the brief's "height x
              // spacing / half-length"), the rings' own noise and placement on top of the phase.
              const double hide = apex * (zb - za) / (0.5 * fit.length_mm);
              auto ring_value = [&](double z_mm) {
                const int r = int(std::lround((z_mm - g.chainage0_m * 1000) / g.step_mm));
                return r >= 0 && r < R ? line_mean(pr, pcol, true, r - pr) : std::numeric_limits<double>::quiet_NaN();
              };
              // The highest ring over the ridge must be one of the two around the apex (a rounded or
              // flat top fitted as a ridge has its highest ring anywhere on the top).
              const double va = ring_value(za), vb = ring_value(zb);
              bool highest = std::isfinite(va) && std::isfinite(vb);
              for (auto zi = std::lower_bound(rc.begin(), rc.end(), apex_mm - 0.5 * fit.length_mm); zi != rc.end(); ++zi) {
                const double z = *zi;
                if (!highest || z >= apex_mm + 0.5 * fit.length_mm) break;
                if (z <= apex_mm - 0.5 * fit.length_mm || z == za || z == zb) continue;
                const double v = ring_value(z);
                if (std::isfinite(v) && v > std::max(va, vb)) highest = false;
              }
              const double excess = apex - peak;
              if (highest && excess > 0 && excess <= hide + 3 * res.noise_sigma_mm) {
                d.peak_source = "model";
                d.peak_mm = s * apex;
                d.height_mm = apex;
                d.peak_chainage_m = apex_mm / 1000;
              }
            }
          }
        }
      }
    }
    if (!ring && ridges == 1 && s < 0 && sup_ax > 0 && sup_c > 0 && g.ahead_mm > 0 && !g.ring_chainage_mm.empty()) {
      // A protrusion: its far edge from the rings that saw the top and the wall behind it
      // (occluded_far_edge_mm), when it is a step (a flat top, or a ring hidden behind it);
      // the near edge, facing the camera, is the visible profile's half-height crossing.
      const double H = peak;
      // The camera farther from this wall (half the baseline off the axis) sees most of it.
      const double shadow = g.ahead_mm * H / (g.reference_radius_mm + g.camera_offset_mm);
      const int m = int(std::ceil((2 * g.ring_spacing_mm + shadow) / g.step_mm)) + 1;
      const int b0 = std::max(0, a0 - m), b1 = std::min(R - 1, a1 + m);
      // Over the central half of the width, per row: the median of every cell (the visible
      // profile) and of the cells rays fell in (what a ring read: across a hidden ring the fill
      // reaches from the top to the wall behind); fewer than a quarter of them: not seen.
      std::vector<int> ks;
      for (int k = -half; k < half; ++k)
        if (std::abs(k * g.arc_step_mm() - fit_y0_mm) <= sup_c / 4) ks.push_back(k);
      std::vector<double> seen, all, row_seen, row_all;
      for (int r = b0; r <= b1; ++r) {
        row_seen.clear(), row_all.clear();
        for (int k : ks) {
          const int c = ((pcol + k) % N + N) % N;
          const double v = v_of(r, c);
          if (!std::isfinite(v)) continue;
          row_all.push_back(v);
          if (g.binned.empty() || g.binned(r, c)) row_seen.push_back(v);
        }
        const size_t need = std::max<size_t>(3, ks.size() / 4);
        seen.push_back(row_seen.size() >= need ? median_of(row_seen) : std::numeric_limits<double>::quiet_NaN());
        all.push_back(row_all.size() >= need ? median_of(row_all) : std::numeric_limits<double>::quiet_NaN());
      }
      const int far = g.direction < 0 ? -1 : +1;
      const double row0_mm = g.chainage_m(b0) * 1000;
      bool hidden = false;
      const double e_far =
          occluded_far_edge_mm(seen, row0_mm, g.step_mm, g.ring_chainage_mm, far, H, shadow, &hidden);
      // The near crossing: from the peak's row toward the camera, the first row below H / 2.
      double near_mm = std::numeric_limits<double>::quiet_NaN();
      for (long i = long(pr - b0), j; i >= 0 && i < long(all.size()); i = j) {
        j = i - far;
        if (j < 0 || j >= long(all.size()) || !std::isfinite(all[size_t(i)]) || !std::isfinite(all[size_t(j)])) break;
        if (all[size_t(j)] < 0.5 * H && all[size_t(i)] >= 0.5 * H) {
          const double f = (all[size_t(i)] - 0.5 * H) / (all[size_t(i)] - all[size_t(j)]);
          near_mm = row0_mm + (double(i) - far * f) * g.step_mm;
          break;
        }
      }
      const double len = far * (e_far - near_mm);
      // A ring hidden behind a top that is not flat (the fit's tapers stretched by the fill across
      // it) is the shadow's only when the shadow exceeds the bounds' tolerance.
      if ((fit_flat_x || (hidden && shadow > kShadowSlackMm)) && std::isfinite(len) && len > 0.5 * sup_ax && len < 1.5 * sup_ax) {
        d.shadow_mm = len - sup_ax;
        sup_ax = len;
        d.centre_chainage_m = 0.5 * (e_far + near_mm) / 1000.0;
      }
    }
    if (!ring && ridges >= 2) {
      // Several ridges one way: that way's size is their whole span (above); the other way's is
      // a 1-D fit of the mean over the defect's span (each ridge the same shape across).
      const bool across = ridges_along >= 2 && ridges_across < 2;  // ridges side by side along the axis
      if (across || (ridges_across >= 2 && ridges_along < 2)) {
        std::vector<double> t, z;
        if (across) {
          for (int k = -half; k < half; ++k) {
            double sum = 0;
            int n = 0;
            for (int r = a0; r <= a1; ++r) {
              const double v = v_of(r, pcol + k);
              if (std::isfinite(v)) sum += v, ++n;
            }
            if (n) t.push_back(k * g.arc_step_mm()), z.push_back(sum / n);
          }
        } else {
          for (int r = std::max(0, a0 - 3); r <= std::min(R - 1, a1 + 3); ++r) {
            double sum = 0;
            int n = 0;
            for (int k = -half; k < half; ++k) {
              const double v = v_of(r, pcol + k);
              if (std::isfinite(v)) sum += v, ++n;
            }
            if (n) t.push_back((r - pr) * g.step_mm), z.push_back(sum / n);
          }
        }
        const double size0 = across ? sup_c : sup_ax;
        const double zmax = z.empty() ? 0.0 : *std::max_element(z.begin(), z.end());
        const detail::TukeyProfile fit =
            detail::fit_tukey_profile(t, z, zmax, size0, std::max(res.noise_sigma_mm, 0.02));
        if (fit.ok) {
          const double sz = size_of(fit.length_mm, fit.alpha);
          if (sz > 0.5 * size0 && sz < 2 * size0) (across ? sup_c : sup_ax) = sz;
        }
      }
    }
    const double nominal_d = 2 * (g.nominal_radius_mm > 0 ? g.nominal_radius_mm : g.reference_radius_mm);
    d.height_pct = 100.0 * d.height_mm / nominal_d;  // of the chosen peak
    d.severity = d.height_pct >= o.severe_pct ? "severe" : d.height_pct >= o.moderate_pct ? "moderate" : "minor";
    d.footprint_length_mm = std::max(sup_ax, 0.0);
    d.footprint_width_mm = std::max(sup_c, 0.0);
    d.footprint_mm2 = d.footprint_length_mm * d.footprint_width_mm;

    // Types: a wrinkle is several ridges, or a fold: long along the axis and peaked across (a
    // flat-topped long plate is a bulge).
    const bool fold = d.footprint_length_mm >= o.wrinkle_aspect * d.footprint_width_mm && !d.flat_across;
    if (std::min(d.extent.arc_mm, d.footprint_width_mm) < o.min_width_mm) d.type = "";  // dropped below: a streak
    else if (ring) d.type = "ring";
    else if (d.parts >= 3 || ridges >= 2 || fold) d.type = "wrinkle";
    else d.type = s < 0 ? "bulge" : "dimple";

    for (const Cell& k : f.cells) {
      for (int dr2 = -1; dr2 <= 1 && !d.touches_unmeasured; ++dr2)
        for (int dc2 = -1; dc2 <= 1; ++dc2) {
          const int r = k.r + dr2;
          if (r < 0 || r >= R) continue;
          if (!measured(r, ((k.c + dc2) % N + N) % N)) { d.touches_unmeasured = true; break; }
        }
      if (d.touches_unmeasured) break;
    }
  }
  found.erase(std::remove_if(found.begin(), found.end(), [](const Found& f) { return f.d.type.empty(); }), found.end());
  std::sort(found.begin(), found.end(), [](const Found& a, const Found& b) {
    if (a.d.extent.chainage_start_m != b.d.extent.chainage_start_m) return a.d.extent.chainage_start_m < b.d.extent.chainage_start_m;
    if (a.d.extent.clock_start_deg != b.d.extent.clock_start_deg) return a.d.extent.clock_start_deg < b.d.extent.clock_start_deg;
    return a.d.peak_mm < b.d.peak_mm;
  });
  for (size_t i = 0; i < found.size(); ++i) {
    found[i].d.id = int(i + 1);
    for (const Cell& k : found[i].cells) res.labels(k.r, k.c) = int(i + 1);
    res.defects.push_back(std::move(found[i].d));
  }
  return res;
}

void write_defects_csv(const std::string& path, const DefectResult& res) {
  io::CsvWriter w(path, {"id", "type", "direction", "severity", "chainage_start_m", "chainage_end_m", "clock_start_deg",
                         "clock_end_deg", "clock_start", "clock_end", "length_mm", "arc_mm", "area_mm2",
                         "footprint_length_mm", "footprint_width_mm", "footprint_mm2", "peak_mm", "height_mm",
                         "height_pct_dn", "peak_chainage_m", "peak_clock_deg", "peak_clock", "centre_chainage_m",
                         "centre_clock_deg", "volume_mm3", "cells", "parts",
                         "coverage_pct", "touches_unmeasured"});
  for (const Defect& d : res.defects) {
    const CellExtent& e = d.extent;
    w.row({std::to_string(d.id), d.type, d.direction, d.severity, fixed(e.chainage_start_m, 4), fixed(e.chainage_end_m, 4),
           fixed(e.clock_start_deg, 2), fixed(e.clock_end_deg, 2), oclock(e.clock_start_deg), oclock(e.clock_end_deg),
           fixed(e.length_mm, 1), fixed(e.arc_mm, 1), fixed(d.area_mm2, 1), fixed(d.footprint_length_mm, 1),
           fixed(d.footprint_width_mm, 1), fixed(d.footprint_mm2, 1), fixed(d.peak_mm, 3), fixed(d.height_mm, 3),
           fixed(d.height_pct, 3), fixed(d.peak_chainage_m, 4), fixed(d.peak_clock_deg, 2), oclock(d.peak_clock_deg),
           fixed(d.centre_chainage_m, 4), fixed(d.centre_clock_deg, 2), fixed(d.volume_mm3, 0), std::to_string(d.cells), std::to_string(d.parts), fixed(100 * e.coverage, 1),
           d.touches_unmeasured ? "1" : "0"});
  }
  w.commit();
}

namespace {
nlohmann::json extent_json(const CellExtent& e) {
  return {{"chainage_start_m", rounded(e.chainage_start_m, 4)},
          {"chainage_end_m", rounded(e.chainage_end_m, 4)},
          {"clock_start_deg", rounded(e.clock_start_deg, 2)},
          {"clock_end_deg", rounded(e.clock_end_deg, 2)},
          {"clock_start", oclock(e.clock_start_deg)},
          {"clock_end", oclock(e.clock_end_deg)},
          {"length_mm", rounded(e.length_mm, 1)},
          {"arc_mm", rounded(e.arc_mm, 1)},
          {"coverage_pct", rounded(100 * e.coverage, 1)}};
}
}  // namespace

nlohmann::json defects_json(const Grid& g, const DefectOptions& o, const DefectResult& res) {
  nlohmann::json defects = nlohmann::json::array(), unmeasured = nlohmann::json::array();
  size_t severe = 0;
  for (const Defect& d : res.defects) {
    if (d.severity == "severe") ++severe;
    defects.push_back({{"id", d.id},
                       {"type", d.type},
                       {"direction", d.direction},
                       {"severity", d.severity},
                       {"extent", extent_json(d.extent)},
                       {"area_mm2", rounded(d.area_mm2, 1)},
                       {"footprint_length_mm", rounded(d.footprint_length_mm, 1)},
                       {"footprint_width_mm", rounded(d.footprint_width_mm, 1)},
                       {"footprint_mm2", rounded(d.footprint_mm2, 1)},
                       {"peak_mm", rounded(d.peak_mm, 3)},
                       {"measured_peak_mm", rounded(d.measured_peak_mm, 3)},
                       {"model_peak_mm", std::isfinite(d.model_peak_mm) ? nlohmann::json(rounded(d.model_peak_mm, 3)) : nlohmann::json()},
                       {"peak_source", d.peak_source},
                       {"height_mm", rounded(d.height_mm, 3)},
                       {"height_pct_dn", rounded(d.height_pct, 3)},
                       {"peak_chainage_m", rounded(d.peak_chainage_m, 4)},
                       {"peak_clock_deg", rounded(d.peak_clock_deg, 2)},
                       {"peak_clock", oclock(d.peak_clock_deg)},
                       {"centre_chainage_m", rounded(d.centre_chainage_m, 4)},
                       {"centre_clock_deg", rounded(d.centre_clock_deg, 2)},
                       {"volume_mm3", rounded(d.volume_mm3, 0)},
                       {"cells", d.cells},
                       {"parts", d.parts},
                       {"ridges", d.ridges},
                       {"shadow_mm", rounded(d.shadow_mm, 1)},
                       {"touches_unmeasured", d.touches_unmeasured}});
  }
  for (const UnmeasuredArea& a : res.unmeasured)
    unmeasured.push_back({{"id", a.id}, {"extent", extent_json(a.extent)}, {"area_mm2", rounded(a.area_mm2, 1)}, {"cells", a.cells}});
  const size_t cells = res.measured_cells + res.unmeasured_cells;
  return {{"pipe_id", g.pipe_id},
          {"date", g.date},
          {"stage", g.stage},
          {"nominal_diameter_mm", rounded(2 * g.nominal_radius_mm, 3)},
          {"reference_radius_mm", rounded(g.reference_radius_mm, 3)},
          {"grid",
           {{"chainage0_m", rounded(g.chainage0_m, 6)},
            {"step_mm", g.step_mm},
            {"rows", g.rows()},
            {"rays", g.rays},
            {"arc_step_mm", rounded(g.arc_step_mm(), 4)}}},
          {"sign_convention", "deviation = radius - baseline: negative = inward (into the bore), positive = outward"},
          {"baseline", o.baseline},
          {"noise_sigma_mm", rounded(res.noise_sigma_mm, 4)},
          {"threshold_mm", rounded(res.threshold_mm, 4)},
          {"low_threshold_mm", rounded(res.low_threshold_mm, 4)},
          {"noise_model", o.noise_model},
          {"max_threshold_mm", rounded(res.max_threshold_mm, 4)},
          {"min_area_mm2", o.min_area_mm2},
          {"severity_limits_pct_dn", {{"moderate", o.moderate_pct}, {"severe", o.severe_pct}}},
          {"rejected_spike_cells", res.rejected_cells},
          {"measured_fraction", rounded(cells ? double(res.measured_cells) / double(cells) : 0.0, 5)},
          {"unmeasured_total_mm2", rounded(res.unmeasured_total_mm2, 1)},
          {"summary", {{"defects", res.defects.size()}, {"severe", severe}, {"unmeasured_areas", res.unmeasured.size()}}},
          {"defects", defects},
          {"unmeasured", unmeasured}};
}

}  // namespace pipescan::map
