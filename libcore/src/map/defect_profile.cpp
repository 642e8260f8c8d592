// 1-D profile measures of a defect (docs/defects.md#measures-of-a-defect): its peak from the
// cells of its top, the support and ridges of a profile through it, and the edges of a step
// that the camera's line of sight hides.
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <set>

#include "defect_stages.hpp"

namespace pipescan::map::detail {

namespace {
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

// Ridges of a 1-D profile: two maxima are separate ridges when the profile between them dips
// below kRidgeDip x the lower one (see ridges_of).
constexpr double kRidgeDip = 0.8;

}  // namespace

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

// The defect's peak from its top: the defect's cells at or above `level`, 8-connected to the
// highest cell (another ridge of a wrinkle is not mixed in), plus that cell's 3x3 neighbours.
// The square root of the height is fitted by a quadric a + b x + c y + d x^2 + e y^2 + f xy
// (x mm along the axis, y mm of arc from the highest cell): a raised cosine's top becomes a cosine, whose quartic term
// (what a quadric cannot follow) is 4x smaller; a Gaussian stays one. When the fit has no
// maximum inside the top (a flat plate's plateau), the peak is the top's median and its
// location the top's centroid. Returns false only when the top is a single cell.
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
double support_of(const std::vector<double>& p, double pk, double& centre, double sharp_samples) {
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

}  // namespace pipescan::map::detail
