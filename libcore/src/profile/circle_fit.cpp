#include "pipescan/profile/circle_fit.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdint>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include <functional>
#include <limits>
#include <numeric>

#include "pipescan/core/math.hpp"

namespace pipescan::profile {

namespace {

cv::Mat to_grey8(const cv::Mat& image) {
  cv::Mat grey = image;
  if (grey.channels() == 3) cv::cvtColor(grey, grey, cv::COLOR_BGR2GRAY);
  if (grey.depth() == CV_16U) grey.convertTo(grey, CV_8U, 1.0 / 257.0);
  else if (grey.depth() != CV_8U) grey.convertTo(grey, CV_8U);
  return grey;
}

double bilinear(const cv::Mat& f, double x, double y, double outside) {
  if (x < 0 || y < 0 || x > f.cols - 1.001 || y > f.rows - 1.001) return outside;
  int x0 = int(x), y0 = int(y);
  double fx = x - x0, fy = y - y0;
  const float* r0 = f.ptr<float>(y0);
  const float* r1 = f.ptr<float>(y0 + 1);
  return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) + fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
}

// Trimmed mean of DT values along the circle: the thesis's sum T (eq. 2.14), made robust to
// the gaps and defects that would otherwise dominate a plain sum. `dt` may be a crop of the
// image's DT at offset (ox, oy) (see fit_circle_dt_ridge); samples off it count as `outside`.
// `stride` > 1 uses every stride-th sample only: the grid levels locate the basin as well on
// 45-90 of the 720 samples, at a tenth of the cost (the simplex then uses all of them).
struct DtObjective {
  const cv::Mat& dt;
  int samples;
  double trim;
  double outside;
  double ox, oy;
  std::vector<double> buf, lb;
  std::vector<double> cs, sn;
  DtObjective(const cv::Mat& d, int n, double t, double out, double ox_, double oy_)
      : dt(d), samples(n), trim(t), outside(out), ox(ox_), oy(oy_) {
    cs.resize(n);
    sn.resize(n);
    for (int i = 0; i < n; ++i) {
      double a = 2 * kPi * i / n;
      cs[i] = std::cos(a);
      sn[i] = std::sin(a);
    }
    buf.resize(n);
  }
  // With a finite `bound` (the grid level's best so far), a candidate is given up after half
  // of its samples when those alone prove its value > bound: at most `drop` = m - keep samples
  // are trimmed, so the kept sum is at least the sum of the smallest (half - drop) of the half.
  // The value returned then is that lower bound (> bound, so never taken); an evaluated
  // candidate's value is exactly as without the bound (same samples, same order).
  double operator()(double xc, double yc, double r, int stride = 1, double bound = HUGE_VAL) {
    if (r <= 1) return outside;
    const double x0 = xc - ox, y0 = yc - oy;
    const int m = (samples + stride - 1) / stride;
    const size_t keep = std::max<size_t>(1, size_t(m * (1.0 - trim)));
    const size_t drop = size_t(m) - keep;
    int first = 0;
    if (bound < HUGE_VAL && m >= 16) {
      // The even samples first, into their own slots.
      lb.clear();
      for (int k = 0; k < m; k += 2) {
        const int i = k * stride;
        buf[size_t(k)] = bilinear(dt, x0 + r * cs[i], y0 + r * sn[i], outside);
        lb.push_back(buf[size_t(k)]);
      }
      if (lb.size() > drop) {
        const size_t need = lb.size() - drop;
        std::nth_element(lb.begin(), lb.begin() + long(need) - 1, lb.end());
        double low = 0;
        for (size_t i = 0; i < need; ++i) low += lb[i];
        low /= double(keep);
        if (low > bound * (1 + 1e-9)) return low;
      }
      first = 1;
    }
    for (int k = first; k < m; k += first ? 2 : 1) {
      const int i = k * stride;
      buf[size_t(k)] = bilinear(dt, x0 + r * cs[i], y0 + r * sn[i], outside);
    }
    std::nth_element(buf.begin(), buf.begin() + long(keep) - 1, buf.begin() + m);
    double total = 0;
    for (size_t i = 0; i < keep; ++i) total += buf[i];
    return total / double(keep);
  }
};

// Nelder-Mead on (xc, yc, r): derivative-free, fine for a 3-parameter bilinear objective.
cv::Vec3d nelder_mead(DtObjective& f, cv::Vec3d x0, double step, double tol, int max_iter) {
  std::array<cv::Vec3d, 4> p;
  std::array<double, 4> v;
  p[0] = x0;
  for (int i = 0; i < 3; ++i) {
    p[i + 1] = x0;
    p[i + 1][i] += step;
  }
  for (int i = 0; i < 4; ++i) v[i] = f(p[i][0], p[i][1], p[i][2]);
  for (int it = 0; it < max_iter; ++it) {
    std::array<int, 4> idx = {0, 1, 2, 3};
    std::sort(idx.begin(), idx.end(), [&](int a, int b) { return v[a] < v[b]; });
    auto P = p;
    auto V = v;
    for (int i = 0; i < 4; ++i) {
      p[i] = P[idx[i]];
      v[i] = V[idx[i]];
    }
    double size = 0;
    for (int i = 1; i < 4; ++i) size = std::max(size, cv::norm(p[i] - p[0]));
    if (size < tol) break;
    cv::Vec3d c = (p[0] + p[1] + p[2]) / 3.0;
    cv::Vec3d xr = c + (c - p[3]);
    double fr = f(xr[0], xr[1], xr[2]);
    if (fr < v[0]) {
      cv::Vec3d xe = c + 2.0 * (c - p[3]);
      double fe = f(xe[0], xe[1], xe[2]);
      if (fe < fr) { p[3] = xe; v[3] = fe; } else { p[3] = xr; v[3] = fr; }
    } else if (fr < v[2]) {
      p[3] = xr;
      v[3] = fr;
    } else {
      cv::Vec3d xc = c + 0.5 * (p[3] - c);
      double fc = f(xc[0], xc[1], xc[2]);
      if (fc < v[3]) {
        p[3] = xc;
        v[3] = fc;
      } else {
        for (int i = 1; i < 4; ++i) {
          p[i] = p[0] + 0.5 * (p[i] - p[0]);
          v[i] = f(p[i][0], p[i][1], p[i][2]);
        }
      }
    }
  }
  int best = int(std::min_element(v.begin(), v.end()) - v.begin());
  return p[best];
}

// A rows x cols image over `store`, grown when too small and otherwise reused: no new pages.
template <class T>
cv::Mat scratch(std::vector<T>& store, int rows, int cols, int type) {
  const size_t need = size_t(rows) * size_t(cols) * CV_ELEM_SIZE(type);
  if (store.size() * sizeof(T) < need) store.resize((need + sizeof(T) - 1) / sizeof(T));
  return cv::Mat(rows, cols, type, store.data());
}

}  // namespace

cv::Mat distance_transform_l2(const cv::Mat& src) {
  cv::Mat dt;
  distance_transform_l2(src, dt);
  return dt;
}

namespace {

// g(x, y): vertical distance to the nearest zero of column x, at most `far` (= none near enough),
// a pass down and a pass up, row by row (contiguous, vectorised over x). The full DT takes ints
// with far = W + H + 1 (more than any distance in the image); the band DT bytes with far =
// cap + 1: a column whose nearest zero is more than `cap` rows away is more than `cap` from
// every pixel, so leaving its parabola out changes no distance up to `cap` and min(DT, cap) is
// the same bits, for a quarter of the memory traffic. Per-thread scratch, kept from frame to
// frame: a fresh 2 MB buffer a frame cost more in page faults than the transform itself.
template <class T>
cv::Mat column_distances(const cv::Mat& src, int far) {
  CV_Assert(src.type() == CV_8UC1 && far >= 1 && far <= int(std::numeric_limits<T>::max()));
  const int W = src.cols, H = src.rows;
  thread_local std::vector<T> g_store;
  cv::Mat g = scratch(g_store, H, W, cv::traits::Type<T>::value);
  for (int y = 0; y < H; ++y) {
    const uchar* sy = src.ptr(y);
    T* gy = g.ptr<T>(y);
    const T* up = y > 0 ? g.ptr<T>(y - 1) : nullptr;
    if (up)
      for (int x = 0; x < W; ++x) gy[x] = sy[x] == 0 ? T(0) : T(std::min(int(up[x]) + 1, far));
    else
      for (int x = 0; x < W; ++x) gy[x] = sy[x] == 0 ? T(0) : T(far);
  }
  for (int y = H - 2; y >= 0; --y) {
    T* gy = g.ptr<T>(y);
    const T* dn = g.ptr<T>(y + 1);
    for (int x = 0; x < W; ++x) gy[x] = std::min(gy[x], T(std::min(int(dn[x]) + 1, far)));
  }
  return g;
}

// One row: d[x] for x in [x0, x1] = sqrt of min over the columns q in [q0, q1] of
// (x - q)^2 + g(q)^2 (inf + ... when no column of the range has a zero: `none`). The lower
// envelope of the parabolas (Felzenszwalb and Huttenlocher 2012) in exact integers: with
// F(q) = g(q)^2 + q^2, parabolas p < q cross at s = (F(q) - F(p)) / (2 (q - p)), and every
// comparison of crossings is made by cross-multiplying (no division, no rounding).
template <class G>
void envelope_row(const G* gy, int inf, int q0, int q1, int x0, int x1, float none, float* d, std::vector<int>& v,
                  std::vector<long long>& F) {
  if (v.size() < size_t(q1 + 1)) {
    v.resize(size_t(q1 + 1));
    F.resize(size_t(q1 + 1));
  }
  int k = -1;
  // s(p, q) <= s(r, p) for r < p < q
  auto crosses_before = [&](int r, int p, int q) {
    return (F[size_t(q)] - F[size_t(p)]) * (p - r) <= (F[size_t(p)] - F[size_t(r)]) * (q - p);
  };
  for (int q = q0; q <= q1; ++q) {
    if (int(gy[q]) >= inf) continue;  // a column without zeros (or none near enough): no parabola
    F[size_t(q)] = (long long)gy[q] * gy[q] + (long long)q * q;
    while (k >= 1 && crosses_before(v[size_t(k) - 1], v[size_t(k)], q)) --k;
    v[size_t(++k)] = q;
  }
  if (k < 0) {  // no zero anywhere
    for (int x = x0; x <= x1; ++x) d[x] = none;
    return;
  }
  int j = 0;
  for (int x = x0; x <= x1; ++x) {
    // Next parabola once x is past its crossing with this one: s < x.
    while (j < k && F[size_t(v[size_t(j) + 1])] - F[size_t(v[size_t(j)])] < 2LL * x * (v[size_t(j) + 1] - v[size_t(j)]))
      ++j;
    const long long dx = x - v[size_t(j)];
    // As OpenCV: the root of the exact integer square (< 2^24, so exact in float).
    d[x] = std::sqrt(float(dx * dx + F[size_t(v[size_t(j)])] - (long long)v[size_t(j)] * v[size_t(j)]));
  }
}

}  // namespace

void distance_transform_l2(const cv::Mat& src, cv::Mat& dt) {
  const int W = src.cols, H = src.rows;
  const int inf = W + H + 1;
  const cv::Mat g = column_distances<int>(src, inf);
  dt.create(H, W, CV_32F);
  std::vector<int> v;
  std::vector<long long> F;
  for (int y = 0; y < H; ++y) envelope_row(g.ptr<int>(y), inf, 0, W - 1, 0, W - 1, float(inf), dt.ptr<float>(y), v, F);
}

void distance_transform_l2_band(const cv::Mat& src, cv::Mat& dt, double cx, double cy, double r_in, double r_out,
                                int cap) {
  const int W = src.cols, H = src.rows;
  const int inf = W + H + 1;
  cap = std::max(cap, 1);
  // Byte-capped column distances (cap + 1: none near enough); a cap past a byte: the ints.
  const bool bytes = cap <= 254;
  const cv::Mat g = bytes ? column_distances<uchar>(src, cap + 1) : column_distances<int>(src, inf);
  const int far = bytes ? cap + 1 : inf;
  dt.create(H, W, CV_32F);
  dt.setTo(float(cap));
  const double ri = std::max(0.0, r_in), ro = std::max(ri, r_out);
  std::vector<int> v;
  std::vector<long long> F;
  const int y_lo = std::max(0, int(std::floor(cy - ro))), y_hi = std::min(H - 1, int(std::ceil(cy + ro)));
  for (int y = y_lo; y <= y_hi; ++y) {
    const double dy = y - cy;
    if (dy * dy > ro * ro) continue;
    const double a = std::sqrt(ro * ro - dy * dy);
    // The row's band: [cx - a, cx + a] without the inside (cx - b, cx + b) where the inner
    // circle crosses it.
    int seg[2][2];
    int nseg = 0;
    auto add = [&](double lo, double hi) {
      const int s0 = std::max(0, int(std::ceil(lo))), s1 = std::min(W - 1, int(std::floor(hi)));
      if (s0 <= s1) { seg[nseg][0] = s0; seg[nseg][1] = s1; ++nseg; }
    };
    if (dy * dy < ri * ri) {
      const double b = std::sqrt(ri * ri - dy * dy);
      add(cx - a, cx - b);
      add(cx + b, cx + a);
      // Envelopes that would overlap: one over both (the pixels between get exact values too).
      if (nseg == 2 && seg[1][0] - seg[0][1] <= 2 * cap) { seg[0][1] = seg[1][1]; nseg = 1; }
    } else {
      add(cx - a, cx + a);
    }
    float* d = dt.ptr<float>(y);
    for (int k = 0; k < nseg; ++k) {
      const int x0 = seg[k][0], x1 = seg[k][1];
      // A zero more than `cap` columns away is more than `cap` away: the columns within `cap`
      // of the segment give every distance up to `cap` exactly.
      const int q0 = std::max(0, x0 - cap), q1 = std::min(W - 1, x1 + cap);
      if (bytes) envelope_row(g.ptr<uchar>(y), far, q0, q1, x0, x1, float(cap), d, v, F);
      else envelope_row(g.ptr<int>(y), far, q0, q1, x0, x1, float(cap), d, v, F);
      for (int x = x0; x <= x1; ++x) d[x] = std::min(d[x], float(cap));
    }
  }
}

Circle fit_circle_dt(const cv::Mat& image, const DtFitOptions& o) {
  cv::Mat grey = to_grey8(image);
  double thr = o.threshold;
  if (thr <= 0) thr = otsu_level(grey);
  return fit_circle_dt_ridge(laser_pixels(grey, thr), grey.size(), o);
}

Circle fit_circle_dt_ridge(const std::vector<cv::Point2d>& ridge, cv::Size size, const DtFitOptions& o,
                           const Circle* seed_in) {
  Circle out;
  // distanceTransform measures distance to the nearest zero pixel. The thesis takes every
  // laser pixel as zero, which leaves a flat-bottomed objective as wide as the ring is thick;
  // we zero only the ring's ridge (intensity-weighted centres across rows and columns), so the
  // minimum is sharp and the search reaches sub-pixel precision.
  int laser = int(ridge.size());
  if (laser < 10) return out;
  // The DT of the ridge's bounding box plus a margin, not of the whole image: every zero lies
  // inside it, so the DT there is the whole image's, exactly (DIST_MASK_PRECISE is the exact
  // Euclidean DT). Samples beyond it count as `outside`; they belong to candidates more than
  // a coarse step off the ring, never the best of a grid level. Saves ~40 % of the DT.
  int bx0 = size.width, by0 = size.height, bx1 = -1, by1 = -1;
  std::vector<cv::Point> zeros;
  zeros.reserve(ridge.size());
  for (auto& q : ridge) {
    int x = int(std::lround(q.x)), y = int(std::lround(q.y));
    if (x >= 0 && y >= 0 && x < size.width && y < size.height) {
      zeros.emplace_back(x, y);
      bx0 = std::min(bx0, x); by0 = std::min(by0, y); bx1 = std::max(bx1, x); by1 = std::max(by1, y);
    }
  }
  if (zeros.empty()) return out;

  // Rough circle (the thesis's "dummy circle"): centroid and median radius of laser pixels.
  const std::vector<cv::Point2d>& pix = ridge;
  double mx = 0, my = 0;
  for (auto& q : pix) { mx += q.x; my += q.y; }
  mx /= pix.size();
  my /= pix.size();
  std::vector<double> rad(pix.size());
  for (size_t i = 0; i < pix.size(); ++i) rad[i] = std::hypot(pix[i].x - mx, pix[i].y - my);
  std::nth_element(rad.begin(), rad.begin() + long(rad.size() / 2), rad.end());
  double r0 = rad[rad.size() / 2];
  double r_max = o.r_max_px > 0 ? o.r_max_px : 0.5 * std::hypot(size.width, size.height);
  double outside = std::hypot(size.width, size.height);
  double span = std::max(8.0, 0.15 * r0);

  const int margin = int(std::ceil(span / 2)) + 8;
  const cv::Rect roi = cv::Rect(cv::Point(bx0 - margin, by0 - margin), cv::Point(bx1 + margin + 1, by1 + margin + 1)) &
                       cv::Rect(0, 0, size.width, size.height);
  // Reused frame after frame (see distance_transform_l2), whatever the crop's size.
  thread_local std::vector<uchar> src_store;
  thread_local std::vector<float> dt_store;
  cv::Mat src = scratch(src_store, roi.height, roi.width, CV_8U), dt = scratch(dt_store, roi.height, roi.width, CV_32F);
  src.setTo(255);
  for (auto& z : zeros) src.at<uchar>(z.y - roi.y, z.x - roi.x) = 0;
  // Seeded by the points fit (sub-pixel already, and robust to the defects): only the simplex
  // refines it (no coarse grid), so the samples stay within a pixel or two of the seed circle,
  // and the DT is needed only in a band around it, and only up to `cap`
  // (distance_transform_l2_band): min(DT, cap) there, cap elsewhere.
  Circle seed;
  if (o.seeded && !o.chebyshev) seed = seed_in ? *seed_in : fit_circle_points(ridge);
  const bool seeded = seed.ok && seed.r > o.r_min_px && seed.r < r_max;
  if (seeded) {
    span = 0.09 * std::max(8.0, 0.15 * seed.r);  // the third level's span of the full search
    distance_transform_l2_band(src, dt, seed.xc - roi.x, seed.yc - roi.y, seed.r - o.band_px, seed.r + o.band_px,
                               o.cap_px);
  } else if (o.chebyshev) {
    cv::distanceTransform(src, dt, cv::DIST_C, 3, CV_32F);
  } else {
    distance_transform_l2(src, dt);
  }

  DtObjective f(dt, o.samples, o.trim, outside, roi.x, roi.y);
  // Coarse grid around the rough circle (on 1/16, 1/8, 1/8 of the samples: 45, 90, 90 of 720;
  // circles within 0.012 px of a grid on all 720 on lab-445), then simplex refinement on all
  // of them to a hundredth of a pixel.
  // Seeded: the simplex alone from the seed (a grid of the finest level around it first found
  // the same circles on lab-445, byte for byte, at 0.8 ms a frame more).
  cv::Vec3d best(mx, my, r0);
  if (seeded) {
    best = cv::Vec3d(seed.xc, seed.yc, seed.r);
    span = span / 5 * 1.5;  // as after the finest level
  }
  const int strides[3] = {16, 8, 8};
  for (int level = seeded ? 3 : 0; level < 3; ++level) {
    const int st = o.samples >= 32 * strides[level] ? strides[level] : 1;  // few samples: all
    double best_v = f(best[0], best[1], best[2], st);
    double step = span / 5;
    cv::Vec3d centre = best;
    for (int i = -5; i <= 5; ++i)
      for (int j = -5; j <= 5; ++j)
        for (int k = -5; k <= 5; ++k) {
          cv::Vec3d c(centre[0] + i * step, centre[1] + j * step, centre[2] + k * step);
          if (c[2] < o.r_min_px || c[2] > r_max) continue;
          double v = f(c[0], c[1], c[2], st, best_v);
          if (v < best_v) { best_v = v; best = c; }
        }
    span = step * 1.5;
  }
  best = nelder_mead(f, best, span / 2, 1e-3, 400);
  out.xc = best[0];
  out.yc = best[1];
  out.r = best[2];
  out.rms_px = f(best[0], best[1], best[2]);
  out.inliers = laser;
  out.ok = out.rms_px < 5.0;
  return out;
}

Circle fit_circle_points(const std::vector<cv::Point2d>& pts, const PointFitOptions& o) {
  Circle out;
  const size_t n = pts.size();
  if (n < 3) return out;
  // Taubin's algebraic fit (centred), numerically stable and nearly unbiased.
  double mx = 0, my = 0;
  for (auto& p : pts) { mx += p.x; my += p.y; }
  mx /= n;
  my /= n;
  double Mxx = 0, Myy = 0, Mxy = 0, Mxz = 0, Myz = 0, Mzz = 0;
  for (auto& p : pts) {
    double x = p.x - mx, y = p.y - my, z = x * x + y * y;
    Mxx += x * x; Myy += y * y; Mxy += x * y; Mxz += x * z; Myz += y * z; Mzz += z * z;
  }
  Mxx /= n; Myy /= n; Mxy /= n; Mxz /= n; Myz /= n; Mzz /= n;
  double Mz = Mxx + Myy, Cov_xy = Mxx * Myy - Mxy * Mxy, Var_z = Mzz - Mz * Mz;
  double A3 = 4 * Mz, A2 = -3 * Mz * Mz - Mzz;
  double A1 = Var_z * Mz + 4 * Cov_xy * Mz - Mxz * Mxz - Myz * Myz;
  double A0 = Mxz * (Mxz * Myy - Myz * Mxy) + Myz * (Myz * Mxx - Mxz * Mxy) - Var_z * Cov_xy;
  double x = 0, y = A0;
  for (int it = 0; it < 100; ++it) {  // Newton from x = 0 on the characteristic polynomial
    double Dy = A1 + x * (2 * A2 + x * 3 * A3);
    if (Dy == 0) break;
    double xnew = x - y / Dy;
    if (!std::isfinite(xnew) || std::abs(xnew - x) < 1e-12 * (1 + std::abs(x))) { x = std::isfinite(xnew) ? xnew : x; break; }
    double ynew = A0 + xnew * (A1 + xnew * (A2 + xnew * A3));
    if (std::abs(ynew) >= std::abs(y)) break;
    x = xnew;
    y = ynew;
  }
  double DET = x * x - x * Mz + Cov_xy;
  if (std::abs(DET) < 1e-12) return out;
  double cx = (Mxz * (Myy - x) - Myz * Mxy) / DET / 2;
  double cy = (Myz * (Mxx - x) - Mxz * Mxy) / DET / 2;
  double xc = cx + mx, yc = cy + my, r = std::sqrt(cx * cx + cy * cy + Mz);

  // Geometric refinement, robust IRLS Gauss-Newton on d_i = |p_i - c| - r (the weights are
  // used where computed: no per-point weight vector).
  for (int it = 0; it < o.iterations; ++it) {
    // Scalar sums of the symmetric J^T J and sqrt, not std::hypot (glibc's is ~5x slower; the
    // coordinates are pixels, far from overflow): this loop runs ~3 times a frame on ~3000 points.
    double s00 = 0, s01 = 0, s02 = 0, s11 = 0, s12 = 0, s22 = 0, g0 = 0, g1 = 0, g2 = 0;
    const double c = o.huber_px;
    // One point's terms, added to the sums.
    auto add_point = [&](size_t i) {
      double dx = pts[i].x - xc, dy = pts[i].y - yc, d = std::sqrt(dx * dx + dy * dy);
      if (d < 1e-9) return;
      double res = d - r;
      double a = std::abs(res);
      // Huber first (convex, safe from a rough start), then Cauchy, whose weights vanish for
      // gross outliers: a one-sided defect then biases the radius by ~0.01 px instead of ~0.1.
      const double wi = it < 5 ? (a <= c ? 1.0 : c / a) : 1.0 / (1.0 + (res / c) * (res / c));
      const double j0 = -dx / d, j1 = -dy / d;
      s00 += wi * j0 * j0; s01 += wi * j0 * j1; s02 -= wi * j0;
      s11 += wi * j1 * j1; s12 -= wi * j1; s22 += wi;
      g0 += wi * res * j0; g1 += wi * res * j1; g2 -= wi * res;
    };
    size_t i = 0;
#if defined(__SSE2__)
    // Two points at a time: the same IEEE operations on each (sqrt, divisions and products
    // in SSE2 lanes, the Huber/Cauchy choice by masks), then added to the sums in point
    // order, so every sum is bit for bit the scalar loop's. Halves the divider work (three
    // divisions and a square root per point).
    {
      const __m128d vxc = _mm_set1_pd(xc), vyc = _mm_set1_pd(yc), vr = _mm_set1_pd(r), vc = _mm_set1_pd(c);
      const __m128d one = _mm_set1_pd(1.0), tiny = _mm_set1_pd(1e-9), sign = _mm_set1_pd(-0.0);
      const bool huber = it < 5;
      // (s00, s01), (s11, s22), (g0, g1), (s02, s12), (g2, g2)
      __m128d P1 = _mm_setzero_pd(), P2 = P1, P3 = P1, P4 = P1, P5 = P1;
      auto to_scalars = [&] {
        alignas(16) double v[10];
        _mm_store_pd(v, P1);
        _mm_store_pd(v + 2, P2);
        _mm_store_pd(v + 4, P3);
        _mm_store_pd(v + 6, P4);
        _mm_store_pd(v + 8, P5);
        s00 = v[0]; s01 = v[1]; s11 = v[2]; s22 = v[3]; g0 = v[4]; g1 = v[5]; s02 = v[6]; s12 = v[7]; g2 = v[8];
      };
      auto from_scalars = [&] {
        P1 = _mm_set_pd(s01, s00);
        P2 = _mm_set_pd(s22, s11);
        P3 = _mm_set_pd(g1, g0);
        P4 = _mm_set_pd(s12, s02);
        P5 = _mm_set_pd(g2, g2);
      };
      for (; i + 2 <= n; i += 2) {
        const __m128d p0 = _mm_loadu_pd(&pts[i].x), p1 = _mm_loadu_pd(&pts[i + 1].x);
        const __m128d dx = _mm_sub_pd(_mm_unpacklo_pd(p0, p1), vxc), dy = _mm_sub_pd(_mm_unpackhi_pd(p0, p1), vyc);
        const __m128d d = _mm_sqrt_pd(_mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dy, dy)));
        if (_mm_movemask_pd(_mm_cmplt_pd(d, tiny))) {  // a point on the centre: scalar, in order
          to_scalars();
          add_point(i);
          add_point(i + 1);
          from_scalars();
          continue;
        }
        const __m128d res = _mm_sub_pd(d, vr);
        __m128d w;
        if (huber) {
          const __m128d a = _mm_andnot_pd(sign, res);
          const __m128d le = _mm_cmple_pd(a, vc);
          // Both within the Huber scale (most points): weight 1, no division.
          w = _mm_movemask_pd(le) == 3 ? one : _mm_or_pd(_mm_and_pd(le, one), _mm_andnot_pd(le, _mm_div_pd(vc, a)));
        } else {
          const __m128d q = _mm_div_pd(res, vc);
          w = _mm_div_pd(one, _mm_add_pd(one, _mm_mul_pd(q, q)));
        }
        const __m128d j0 = _mm_div_pd(_mm_xor_pd(dx, sign), d), j1 = _mm_div_pd(_mm_xor_pd(dy, sign), d);
        const __m128d wj0 = _mm_mul_pd(w, j0), wj1 = _mm_mul_pd(w, j1), wr = _mm_mul_pd(w, res);
        const __m128d t00 = _mm_mul_pd(wj0, j0), t01 = _mm_mul_pd(wj0, j1), t11 = _mm_mul_pd(wj1, j1);
        const __m128d tg0 = _mm_mul_pd(wr, j0), tg1 = _mm_mul_pd(wr, j1);
        // Into the sums pairwise, lane 0 (point i) first, then lane 1 (point i + 1): each sum in
        // point order, as the scalar loop (a - b is a + (-b) exactly, so the subtracted sums
        // pair up too).
        P1 = _mm_add_pd(_mm_add_pd(P1, _mm_unpacklo_pd(t00, t01)), _mm_unpackhi_pd(t00, t01));
        P2 = _mm_add_pd(_mm_add_pd(P2, _mm_unpacklo_pd(t11, w)), _mm_unpackhi_pd(t11, w));
        P3 = _mm_add_pd(_mm_add_pd(P3, _mm_unpacklo_pd(tg0, tg1)), _mm_unpackhi_pd(tg0, tg1));
        P4 = _mm_sub_pd(_mm_sub_pd(P4, _mm_unpacklo_pd(wj0, wj1)), _mm_unpackhi_pd(wj0, wj1));
        P5 = _mm_sub_pd(_mm_sub_pd(P5, _mm_unpacklo_pd(wr, wr)), _mm_unpackhi_pd(wr, wr));
      }
      to_scalars();
    }
#endif
    for (; i < n; ++i) add_point(i);
    const cv::Matx33d JtJ(s00, s01, s02, s01, s11, s12, s02, s12, s22);
    const cv::Vec3d Jtr(g0, g1, g2);
    cv::Vec3d delta = JtJ.solve(-Jtr, cv::DECOMP_CHOLESKY);
    if (!std::isfinite(delta[0] + delta[1] + delta[2])) break;
    xc += delta[0];
    yc += delta[1];
    r += delta[2];
    if (cv::norm(delta) < 1e-9) break;
  }
  double ss = 0;
  int inl = 0;
  for (size_t i = 0; i < n; ++i) {
    const double dx = pts[i].x - xc, dy = pts[i].y - yc, res = std::sqrt(dx * dx + dy * dy) - r;
    if (std::abs(res) <= 3 * o.huber_px) { ss += res * res; ++inl; }
  }
  out.xc = xc;
  out.yc = yc;
  out.r = r;
  out.inliers = inl;
  out.rms_px = inl ? std::sqrt(ss / inl) : 0;
  out.ok = std::isfinite(r) && r > 0 && inl >= 3;
  return out;
}

Ellipse fit_ellipse_points(const std::vector<cv::Point2d>& pts, const PointFitOptions& o) {
  Ellipse out;
  if (pts.size() < 6) return out;
  std::vector<cv::Point2f> use(pts.begin(), pts.end());
  cv::RotatedRect box;
  // Reweighting by rejection: refit on points within a Huber-scaled band of the last ellipse.
  for (int round = 0; round < 4; ++round) {
    if (use.size() < 6) break;
    box = cv::fitEllipseDirect(use);
    double a = box.size.width / 2, b = box.size.height / 2, th = box.angle * kPi / 180;
    if (!(a > 0 && b > 0)) return out;
    std::vector<cv::Point2f> keep;
    double ss = 0;
    for (auto& p : pts) {
      double dx = p.x - box.center.x, dy = p.y - box.center.y;
      double u = dx * std::cos(th) + dy * std::sin(th), v = -dx * std::sin(th) + dy * std::cos(th);
      double res = (std::sqrt((u / a) * (u / a) + (v / b) * (v / b)) - 1.0) * std::sqrt(a * b);
      if (std::abs(res) <= 3 * o.huber_px) {
        keep.push_back(cv::Point2f(float(p.x), float(p.y)));
        ss += res * res;
      }
    }
    out.rms_px = keep.empty() ? 0 : std::sqrt(ss / keep.size());
    if (keep.size() == use.size()) break;
    use.swap(keep);
  }
  out.box = box;
  out.ok = true;
  return out;
}

void grey_histogram(const cv::Mat& grey8, int row_step, uint32_t hist[256]) {
  CV_Assert(grey8.type() == CV_8UC1 && row_step >= 1);
  // Eight integer histograms, summed: one would chain every pixel of the (mostly dark, so
  // mostly one-bin) wall through the same counter.
  uint32_t h8[8][256] = {};
#if defined(__SSE2__) && defined(__x86_64__)
  // The wall is ~99 % grey levels 0..15: a run of 16 such pixels is counted by pairs, one
  // increment of the pair (a | b << 4) per two pixels, split back into levels below (exact
  // integer counts, so the same histogram).
  uint32_t hp[4][256] = {};
  const __m128i k15 = _mm_set1_epi8(15), lo8 = _mm_set1_epi16(0x00ff);
#endif
  for (int y = 0; y < grey8.rows; y += row_step) {
    const uchar* r = grey8.ptr(y);
    int x = 0;
#if defined(__SSE2__) && defined(__x86_64__)
    for (; x + 16 <= grey8.cols; x += 16) {
      const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(r + x));
      if (_mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(v, k15), k15)) == 0xffff) {
        // 16-bit lane b0 | b1 << 8 with b0, b1 < 16: (lane | lane >> 4) & 0xff = b0 | b1 << 4.
        const __m128i idx = _mm_and_si128(_mm_or_si128(v, _mm_srli_epi16(v, 4)), lo8);
        const uint64_t pr = uint64_t(_mm_cvtsi128_si64(_mm_packus_epi16(idx, idx)));
        ++hp[0][pr & 0xff];
        ++hp[1][(pr >> 8) & 0xff];
        ++hp[2][(pr >> 16) & 0xff];
        ++hp[3][(pr >> 24) & 0xff];
        ++hp[0][(pr >> 32) & 0xff];
        ++hp[1][(pr >> 40) & 0xff];
        ++hp[2][(pr >> 48) & 0xff];
        ++hp[3][pr >> 56];
      } else {
        for (int j = 0; j < 16; ++j) ++h8[j & 7][r[x + j]];
      }
    }
#endif
    for (; x + 8 <= grey8.cols; x += 8) {
      ++h8[0][r[x]];
      ++h8[1][r[x + 1]];
      ++h8[2][r[x + 2]];
      ++h8[3][r[x + 3]];
      ++h8[4][r[x + 4]];
      ++h8[5][r[x + 5]];
      ++h8[6][r[x + 6]];
      ++h8[7][r[x + 7]];
    }
    for (; x < grey8.cols; ++x) ++h8[0][r[x]];
  }
  uint32_t* hi = hist;
  for (int i = 0; i < 256; ++i) {
    uint32_t t = 0;
    for (int j = 0; j < 8; ++j) t += h8[j][i];
    hi[i] = t;
  }
#if defined(__SSE2__) && defined(__x86_64__)
  for (int p = 0; p < 256; ++p) {
    const uint32_t c = hp[0][p] + hp[1][p] + hp[2][p] + hp[3][p];
    hi[p & 15] += c;
    hi[p >> 4] += c;
  }
#endif
}

double otsu_level(const cv::Mat& grey8) {
  CV_Assert(grey8.type() == CV_8UC1);
  // OpenCV 4.6's getThreshVal_Otsu_8u (thresh.cpp, the non-IPP path), step for step, so the
  // level is the same double: integer histogram, then the same floating-point sequence.
  uint32_t hu[256];
  grey_histogram(grey8, 1, hu);
  int h[256];
  for (int i = 0; i < 256; ++i) h[i] = int(hu[i]);
  double mu = 0, scale = 1. / (double(grey8.cols) * grey8.rows);
  for (int i = 0; i < 256; ++i) mu += i * double(h[i]);
  mu *= scale;
  double mu1 = 0, q1 = 0, max_sigma = 0, max_val = 0;
  for (int i = 0; i < 256; ++i) {
    const double p_i = h[i] * scale;
    mu1 *= q1;
    q1 += p_i;
    const double q2 = 1. - q1;
    if (std::min(q1, q2) < FLT_EPSILON || std::max(q1, q2) > 1. - FLT_EPSILON) continue;
    mu1 = (mu1 + i * p_i) / q1;
    const double mu2 = (mu - q1 * mu1) / q2;
    const double sigma = q1 * q2 * (mu1 - mu2) * (mu1 - mu2);
    if (sigma > max_sigma) {
      max_sigma = sigma;
      max_val = i;
    }
  }
  return max_val;
}

std::vector<cv::Point2d> laser_pixels(const cv::Mat& image, double threshold, int stride) {
  stride = std::max(1, stride);
  cv::Mat grey = to_grey8(image);
  std::vector<cv::Point2d> out;
  // Most of a frame is dark wall: 16-pixel blocks with no pixel above the threshold are
  // skipped whole (a block's maximum, compared once), which leaves every run, and so every
  // point and its order, exactly as the pixel-by-pixel scan finds them.
  // row[x] > threshold <=> row[x] > floor(threshold) for whole grey levels.
  const int tb = !(threshold >= 0) ? -1 : threshold >= 255 ? 255 : int(std::floor(threshold));
  constexpr int kB = 16;
  const int nblocks = (grey.cols + kB - 1) / kB;
  // Per block, one bit each: any pixel > tb (all set when tb < 0); every row's bits are
  // marked once, for both the row and the column scan (each read every row again).
  const size_t nwords = size_t(nblocks + 63) / 64;
  std::vector<uint64_t> bright_rows(tb >= 0 ? nwords * size_t(grey.rows) : nwords, 0);
  auto mark_blocks = [&](const uchar* row, uint64_t* bits) {
    int b = 0;
#if defined(__SSE2__)
    const __m128i t = _mm_set1_epi8(char(tb));
    // A word's bits gathered in a register (the row is uchar, which may alias bits[]: a
    // read-modify-write per block otherwise).
    const int full = grey.cols / kB;
    while (b < full) {
      const int b_end = std::min(full, (b / 64 + 1) * 64);
      uint64_t word = bits[size_t(b) >> 6];
      for (; b < b_end; ++b) {
        // Some byte > tb <=> max(v, tb) differs from tb somewhere (unsigned bytes).
        const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + b * kB));
        word |= uint64_t(_mm_movemask_epi8(_mm_cmpeq_epi8(_mm_max_epu8(v, t), t)) != 0xffff) << (b & 63);
      }
      bits[size_t(b - 1) >> 6] = word;
    }
#endif
    for (; b < nblocks; ++b) {
      uchar m = 0;
      for (int x = b * kB; x < std::min(grey.cols, (b + 1) * kB); ++x) m = std::max(m, row[x]);
      bits[size_t(b) >> 6] |= uint64_t(m > tb) << (b & 63);
    }
  };
  if (tb >= 0) {
    for (int y = 0; y < grey.rows; ++y) mark_blocks(grey.ptr(y), bright_rows.data() + size_t(y) * nwords);
  } else {
    for (int b = 0; b < nblocks; ++b) bright_rows[size_t(b) >> 6] |= uint64_t(1) << (b & 63);
  }
  auto row_bits = [&](int y) { return bright_rows.data() + (tb >= 0 ? size_t(y) * nwords : 0); };
  // Scan rows and columns: a ring crossing a row at a shallow angle makes a long run there
  // but a short one across the columns, so together they cover every clock angle.
  const int max_run = 25;
  for (int y = 0; y < grey.rows; y += stride) {
    const uchar* row = grey.ptr(y);
    const uint64_t* bright = row_bits(y);
    int x = 0;
    while (x < grey.cols) {
      if (x % kB == 0 && !((bright[size_t(x / kB) >> 6] >> ((x / kB) & 63)) & 1)) { x += kB; continue; }
      if (row[x] <= threshold) { ++x; continue; }
      double sw = 0, sx = 0;
      int start = x;
      for (; x < grey.cols && row[x] > threshold; ++x) {
        double w = row[x] - threshold;
        sw += w;
        sx += w * x;
      }
      if (x - start <= max_run && sw > 0) out.emplace_back(sx / sw, y);
    }
  }
  // Column runs, scanned row by row (cache-friendly) with one open run per column; emitted in
  // column order (x, then y) as a column-by-column scan would.
  std::vector<int> start(size_t(grey.cols), -1);
  std::vector<double> csw(size_t(grey.cols), 0), csy(size_t(grey.cols), 0);
  std::vector<int> open_in_block(size_t(nblocks), 0);
  std::vector<uint64_t> open_bits(nwords, 0);  // blocks with open_in_block > 0
  std::vector<std::pair<int, double>> col;  // (x, y centroid)
  auto close = [&](int x, int y_end) {
    if (y_end - start[size_t(x)] <= max_run && csw[size_t(x)] > 0) col.emplace_back(x, csy[size_t(x)] / csw[size_t(x)]);
    start[size_t(x)] = -1;
    --open_in_block[size_t(x / kB)];
  };
  for (int y = 0; y < grey.rows; ++y) {
    const uchar* row = grey.ptr(y);
    const uint64_t* bright = row_bits(y);
    // A dark block changes nothing but closing the runs open in it: only the blocks that are
    // bright or hold an open run are visited, in block order (set bits, lowest first).
    for (size_t w = 0; w < nwords; ++w) {
      uint64_t todo = bright[w] | open_bits[w];
      while (todo) {
        const int bit = __builtin_ctzll(todo);
        todo &= todo - 1;
        const int b = int(w * 64) + bit;
        const int x_end = std::min(grey.cols, (b + 1) * kB);
        for (int x = (b * kB + stride - 1) / stride * stride; x < x_end; x += stride) {
          if (row[x] > threshold) {
            if (start[size_t(x)] < 0) {
              start[size_t(x)] = y;
              csw[size_t(x)] = 0;
              csy[size_t(x)] = 0;
              ++open_in_block[size_t(b)];
            }
            double w8 = row[x] - threshold;
            csw[size_t(x)] += w8;
            csy[size_t(x)] += w8 * y;
          } else if (start[size_t(x)] >= 0) {
            close(x, y);
          }
        }
        const uint64_t m = uint64_t(1) << bit;
        open_bits[w] = open_in_block[size_t(b)] > 0 ? open_bits[w] | m : open_bits[w] & ~m;
      }
    }
  }
  for (int x = 0; x < grey.cols; x += stride)
    if (start[size_t(x)] >= 0) close(x, grey.rows);
  std::stable_sort(col.begin(), col.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& [x, y] : col) out.emplace_back(x, y);
  return out;
}

}  // namespace pipescan::profile
