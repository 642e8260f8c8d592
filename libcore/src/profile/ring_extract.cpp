#include "pipescan/profile/ring_extract.hpp"
#include "pipescan/core/math.hpp"

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace pipescan::profile {

namespace {

// A second line on a profile: at least this fraction of the chosen peak (a pipe's diffuse
// inter-reflections of its own ring are weaker), and at least --min-snr over the noise.
constexpr double kSecondLineFraction = 0.1;

}

Peak peak_log_parabola(const float* p, int n, int imax) {
  Peak out;
  if (imax < 1 || imax > n - 2) return out;
  double a = p[imax - 1], b = p[imax], c = p[imax + 1];
  if (!(b >= a && b >= c) || a <= 0 || b <= 0 || c <= 0) return out;
  double la = std::log(a), lb = std::log(b), lc = std::log(c);
  double den = la - 2 * lb + lc;
  if (!(den < 0)) return out;
  double off = 0.5 * (la - lc) / den;
  if (std::abs(off) > 1) return out;
  out.pos = imax + off;
  out.sigma = std::sqrt(-1.0 / den);
  out.height = std::exp(lb - 0.25 * (la - lc) * off);
  out.background = 0;
  out.pos_std = out.sigma;  // unknown: a conservative unit-noise figure
  out.ok = true;
  return out;
}

namespace {
// Solves A x = b for a symmetric positive definite 4x4 A by an inline L D L^T factorisation
// without pivoting (no square roots, one division per column); false when A is not positive
// definite. (Eigen's pivoting LDLT, or its LLT, of a fixed 4x4 is an out-of-line general loop
// and took as long as the Gaussian fit's own arithmetic: ~18 000 solves a frame.)
inline __attribute__((always_inline)) bool solve_spd4(const Eigen::Matrix4d& A, const Eigen::Vector4d& b,
                                                      Eigen::Vector4d& x) {
  // Column j: D_j = A_jj - sum_k L_jk^2 D_k, L_ij = (A_ij - sum_k L_ik L_jk D_k) / D_j.
  const double d0 = A(0, 0);
  if (!(d0 > 0)) return false;
  const double i0 = 1 / d0;
  const double l10 = A(1, 0) * i0, l20 = A(2, 0) * i0, l30 = A(3, 0) * i0;
  const double d1 = A(1, 1) - l10 * l10 * d0;
  if (!(d1 > 0)) return false;
  const double i1 = 1 / d1;
  const double l21 = (A(2, 1) - l20 * l10 * d0) * i1, l31 = (A(3, 1) - l30 * l10 * d0) * i1;
  const double d2 = A(2, 2) - l20 * l20 * d0 - l21 * l21 * d1;
  if (!(d2 > 0)) return false;
  const double i2 = 1 / d2;
  const double l32 = (A(3, 2) - l30 * l20 * d0 - l31 * l21 * d1) * i2;
  const double d3 = A(3, 3) - l30 * l30 * d0 - l31 * l31 * d1 - l32 * l32 * d2;
  if (!(d3 > 0)) return false;
  const double i3 = 1 / d3;
  // L y = b, then D L^T x = y.
  const double y0 = b[0], y1 = b[1] - l10 * y0, y2 = b[2] - l20 * y0 - l21 * y1,
               y3 = b[3] - l30 * y0 - l31 * y1 - l32 * y2;
  x[3] = y3 * i3;
  x[2] = y2 * i2 - l32 * x[3];
  x[1] = y1 * i1 - l21 * x[2] - l31 * x[3];
  x[0] = y0 * i0 - l10 * x[1] - l20 * x[2] - l30 * x[3];
  return true;
}
}  // namespace

namespace {

// One Levenberg-Marquardt Gaussian fit as a state machine (begin, steps, end), so that two
// independent fits can be advanced in turn: each fit is a chain of dependent latencies (the
// 4x4 solve's divisions, the in-order sums, the exponentials), and interleaving two lets the
// CPU overlap them. The arithmetic of each fit is exactly the single fit's.
struct FitScratch {
  std::vector<double> xs, ys, es, es_try;
};

struct GaussFit {
  FitScratch* w = nullptr;
  int lo = 0, hi = 0, half_window = 0, nsat = 0;
  double bg0 = 0, mu = 0;
  Peak init, out;
  Eigen::Vector4d th;
  Eigen::Matrix4d JtJ;
  Eigen::Vector4d Jtr;
  Eigen::Vector4d step, nt;  // the try of fit_propose, for fit_settle
  bool have_trial = false;
  double c0 = 0, lambda = 1e-3;
  int it = 0, tries = 0;
  bool need_j = true, converged = false, done = false;
};

// The cost at t, its exponentials into e. (A running product of the exponentials along the
// window, 4 exp a cost instead of 9, was tried: it moved the doubles by up to 1.4e-14 relative,
// enough to change an LM acceptance now and then, for ~1 % of triangulate: not kept.)
inline double fit_cost(const GaussFit& F, const Eigen::Vector4d& t, std::vector<double>& e) {
  const std::vector<double>& xs = F.w->xs;
  e.resize(xs.size());
  // Locals: the stores to e[] would otherwise make the compiler reload t each sample.
  const double t0 = t[0], t1 = t[1], t2 = t[2], two_s2 = 2 * t[3] * t[3];
  const double* X = xs.data();
  const double* Y = F.w->ys.data();
  double* E = e.data();
  const size_t m = xs.size();
  for (size_t k = 0; k < m; ++k) {
    const double d = X[k] - t2;
    E[k] = std::exp(-d * d / two_s2);
  }
  double cs = 0;
  for (size_t k = 0; k < m; ++k) {
    const double r = Y[k] - (t0 + t1 * E[k]);
    cs += r * r;
  }
  return cs;
}

// Setup and the initial cost; false: finished already (F.out is the result).
bool fit_begin(GaussFit& F, const float* p, int n, int imax, int half_window, float saturation) {
  F.out = Peak{};
  F.done = true;
  if (imax < 1 || imax > n - 2) return false;
  int lo = std::max(0, imax - half_window), hi = std::min(n - 1, imax + half_window);
  F.lo = lo;
  F.hi = hi;
  F.half_window = half_window;
  // Initial guess: background = the smaller end of the window, log-parabola above it.
  double bg0 = std::min(p[lo], p[hi]);
  int nsat = 0;
  for (int i = lo; i <= hi; ++i)
    if (p[i] >= saturation) ++nsat;
  std::vector<double>& xs = F.w->xs;
  std::vector<double>& ys = F.w->ys;
  xs.clear();
  ys.clear();
  for (int i = lo; i <= hi; ++i)
    if (p[i] < saturation) { xs.push_back(i); ys.push_back(p[i]); }
  float q[3] = {float(p[imax - 1] - bg0 + 1e-3), float(p[imax] - bg0 + 1e-3), float(p[imax + 1] - bg0 + 1e-3)};
  Peak init = nsat ? Peak{} : peak_log_parabola(q, 3, 1);
  double mu = init.ok ? imax - 1 + init.pos : imax;
  double s = init.ok ? std::clamp(init.sigma, 0.4, double(half_window)) : 1.5;
  double A = std::max(1e-3, double(p[imax]) - bg0);
  if (nsat) {
    // Clipped top: centre of the saturated run, amplitude above the clip.
    int first = -1, last = -1;
    for (int i = lo; i <= hi; ++i)
      if (p[i] >= saturation) { if (first < 0) first = i; last = i; }
    mu = 0.5 * (first + last);
    s = std::max(1.0, 0.5 * (last - first + 1));
    A = 1.5 * (saturation - bg0);
  }
  F.bg0 = bg0;
  F.nsat = nsat;
  F.init = init;
  F.mu = mu;
  if (xs.size() < 5) {
    if (init.ok && !nsat) {
      F.out = init;
      F.out.pos = mu;
      F.out.background = bg0;
      F.out.saturated = nsat;
    }
    return false;
  }
  F.th = Eigen::Vector4d(bg0, A, mu, s);
  F.c0 = fit_cost(F, F.th, F.w->es);
  F.lambda = 1e-3;
  F.it = 0;
  F.tries = 0;
  F.need_j = true;
  F.converged = false;
  F.done = false;
  return true;
}

// J^T J and J^T r at th, from the exponentials of its cost (`es`).
inline void fit_jacobian(GaussFit& F) {
  // J J^T is symmetric: the upper triangle is summed (the same products in the same order as
  // the full outer product) and mirrored.
  // Scalars, so the sums stay in registers.
  double s00 = 0, s01 = 0, s02 = 0, s03 = 0, s11 = 0, s12 = 0, s13 = 0, s22 = 0, s23 = 0, s33 = 0;
  double g0 = 0, g1 = 0, g2 = 0, g3 = 0;
  const double t0 = F.th[0], t1 = F.th[1], t2 = F.th[2], t3 = F.th[3];
  const double* X = F.w->xs.data();
  const double* Y = F.w->ys.data();
  const double* E = F.w->es.data();
  const size_t m = F.w->xs.size();
#if defined(__SSE2__)
  // Two of the sums per SSE2 lane pair (each sum still adds its own terms in sample order, so
  // the same bits): half the additions, one division for j2 and j3. j0 = 1 exactly, so the
  // j0 products are the other factor (as the compiler folds them in the scalar loop).
  {
    const __m128d one = _mm_set1_pd(1.0), den = _mm_set_pd(t3 * t3 * t3, t3 * t3);
    __m128d a01_11 = _mm_setzero_pd(), a02_03 = a01_11, a12_13 = a01_11, a22_23 = a01_11, a00_33 = a01_11,
            ag01 = a01_11, ag23 = a01_11;
    for (size_t k = 0; k < m; ++k) {
      const double d = X[k] - t2;
      const double e = E[k];
      const double f = t0 + t1 * e;
      const double ted = t1 * e * d;
      const __m128d j23 = _mm_div_pd(_mm_set_pd(ted * d, ted), den);  // (j2, j3)
      const __m128d ee = _mm_set1_pd(e);
      const double r = Y[k] - f;
      const __m128d rr = _mm_set1_pd(r);
      const __m128d j22 = _mm_unpacklo_pd(j23, j23), j33 = _mm_unpackhi_pd(j23, j23);
      a01_11 = _mm_add_pd(a01_11, _mm_mul_pd(ee, _mm_unpacklo_pd(one, ee)));   // (e, e e)
      a02_03 = _mm_add_pd(a02_03, j23);                                       // (j2, j3)
      a12_13 = _mm_add_pd(a12_13, _mm_mul_pd(ee, j23));                       // (e j2, e j3)
      a22_23 = _mm_add_pd(a22_23, _mm_mul_pd(j22, j23));                      // (j2 j2, j2 j3)
      a00_33 = _mm_add_pd(a00_33, _mm_mul_pd(_mm_unpacklo_pd(one, j33), _mm_unpacklo_pd(one, j33)));  // (1, j3 j3)
      ag01 = _mm_add_pd(ag01, _mm_mul_pd(_mm_unpacklo_pd(one, ee), rr));      // (r, e r)
      ag23 = _mm_add_pd(ag23, _mm_mul_pd(j23, rr));                           // (j2 r, j3 r)
    }
    alignas(16) double v[14];
    _mm_store_pd(v, a01_11);
    _mm_store_pd(v + 2, a02_03);
    _mm_store_pd(v + 4, a12_13);
    _mm_store_pd(v + 6, a22_23);
    _mm_store_pd(v + 8, a00_33);
    _mm_store_pd(v + 10, ag01);
    _mm_store_pd(v + 12, ag23);
    s01 = v[0]; s11 = v[1]; s02 = v[2]; s03 = v[3]; s12 = v[4]; s13 = v[5]; s22 = v[6]; s23 = v[7];
    s00 = v[8]; s33 = v[9]; g0 = v[10]; g1 = v[11]; g2 = v[12]; g3 = v[13];
  }
#else
  for (size_t k = 0; k < m; ++k) {
    const double d = X[k] - t2;
    const double e = E[k];
    const double f = t0 + t1 * e;
    const double j0 = 1.0, j1 = e, j2 = t1 * e * d / (t3 * t3), j3 = t1 * e * d * d / (t3 * t3 * t3);
    s00 += j0 * j0; s01 += j0 * j1; s02 += j0 * j2; s03 += j0 * j3;
    s11 += j1 * j1; s12 += j1 * j2; s13 += j1 * j3;
    s22 += j2 * j2; s23 += j2 * j3;
    s33 += j3 * j3;
    const double r = Y[k] - f;
    g0 += j0 * r; g1 += j1 * r; g2 += j2 * r; g3 += j3 * r;
  }
#endif
  F.JtJ << s00, s01, s02, s03, s01, s11, s12, s13, s02, s12, s22, s23, s03, s13, s23, s33;
  F.Jtr = Eigen::Vector4d(g0, g1, g2, g3);
}

// One step in two halves: fit_propose (the Jacobian when a new iteration starts, at most 50,
// then the damped solve of one try, at most 10 an iteration) and fit_settle (the trial's cost,
// accepted or not): the single fit's `for it { J; for tries { ... } }`, unrolled, split so that
// two fits' solves, then their costs, run side by side.
inline void fit_propose(GaussFit& F) {
  if (F.need_j) {
    if (F.it == 50) { F.done = true; return; }  // not converged
    fit_jacobian(F);
    ++F.it;
    F.tries = 0;
    F.need_j = false;
  }
  ++F.tries;
  F.have_trial = false;
  Eigen::Matrix4d M = F.JtJ;
  for (int i = 0; i < 4; ++i) M(i, i) *= 1 + F.lambda;
  // J^T J + lambda diag is positive definite: Cholesky, no pivoting (was Eigen's LDLT, the
  // largest cost of the fit after the exponentials).
  if (!solve_spd4(M, F.Jtr, F.step)) {
    F.lambda *= 10;
    return;
  }
  F.nt = F.th + F.step;
  if (!(F.nt[3] > 0.2) || !std::isfinite(F.nt[2])) {
    F.lambda *= 10;
    return;
  }
  F.have_trial = true;
}

inline void fit_settle(GaussFit& F) {
  bool stepped = false;
  if (F.have_trial) {
    double c1 = fit_cost(F, F.nt, F.w->es_try);
    if (c1 <= F.c0) {
      double rel = std::abs(F.step[2]);
      F.th = F.nt;
      F.w->es.swap(F.w->es_try);
      F.c0 = c1;
      F.lambda = std::max(1e-7, F.lambda * 0.3);
      stepped = true;
      // A looser stop (1e-4 px) saved no measurable CPU and moved a few peaks by up to 0.09 px
      // (slowly converging fits stopped early), which flipped some stereo/plane decisions.
      if (rel < 1e-6) F.converged = true;
    } else {
      F.lambda *= 10;
    }
  }
  if (stepped) {
    if (F.converged) F.done = true;
    else F.need_j = true;
  } else if (F.tries == 10) {  // no step in ten tries: stop, as converged
    F.converged = true;
    F.done = true;
  }
}

Peak fit_end(const GaussFit& F) {
  Peak out;
  const Eigen::Vector4d& th = F.th;
  if (!F.converged || th[2] < F.lo || th[2] > F.hi || th[1] <= 0 || th[3] > 3 * F.half_window) {
    if (!F.init.ok || F.nsat) return out;
    out = F.init;
    out.pos = F.mu;
    out.background = F.bg0;
    return out;
  }
  out.background = th[0];
  out.height = th[1];
  out.pos = th[2];
  out.sigma = th[3];
  // (J^T J)^-1 (2, 2) only: one Cholesky solve, not the whole inverse.
  Eigen::Vector4d c2;
  out.pos_std = solve_spd4(F.JtJ, Eigen::Vector4d::UnitZ(), c2) ? std::sqrt(std::max(0.0, c2[2])) : NAN;  // unit noise
  out.saturated = F.nsat;
  out.ok = std::isfinite(out.pos_std);
  return out;
}

// Independent fits advanced in turn (see GaussFit), up to kFits at a time: the same results as
// one fit each.
constexpr int kFits = 2;  // 3, 4 or 6 at a time measured no faster

// Reused per thread: this runs ~3000 times a frame.
FitScratch& fit_scratch(int k) {
  thread_local FitScratch w[kFits];
  return w[k];
}

// nk <= kFits fits of profiles p[k] (n[k] samples, maximum at imax[k]) into out[k].
void peak_gaussian_fits(int nk, const float* const* p, const int* n, const int* imax, int half_window, float saturation,
                        Peak* out) {
  GaussFit F[kFits];
  bool run[kFits];
  int live = 0;
  for (int k = 0; k < nk; ++k) {
    F[k].w = &fit_scratch(k);
    run[k] = fit_begin(F[k], p[k], n[k], imax[k], half_window, saturation);
    if (!run[k]) out[k] = F[k].out;
    live += !F[k].done;
  }
  while (live > 0) {
    for (int k = 0; k < nk; ++k)
      if (!F[k].done) fit_propose(F[k]);
    live = 0;
    for (int k = 0; k < nk; ++k)
      if (!F[k].done) {
        fit_settle(F[k]);
        live += !F[k].done;
      }
  }
  for (int k = 0; k < nk; ++k)
    if (run[k]) out[k] = fit_end(F[k]);
}

}  // namespace

Peak peak_gaussian_fit(const float* p, int n, int imax, int half_window, float saturation) {
  Peak out;
  peak_gaussian_fits(1, &p, &n, &imax, half_window, saturation, &out);
  return out;
}

namespace {

struct Profile {
  const float* val = nullptr;  // n samples in extract_ring's per-thread buffer
  int n = 0;
  double start = 0;  // coordinate of val[0] along the profile axis
  double across = 0; // fixed fractional coordinate of the other axis
  bool horizontal = true;
};

// A second line on the profile (light off the ring): a local maximum more than 3 sigma + 3 px
// from the fitted peak `pk` that stands above the profile's median by at least `min_height`.
// The median (the costly part) only when the highest such maximum clears the profile's minimum.
bool second_line_on(const Profile& pr, const Peak& pk, double min_height) {
  const double sep = 3 * pk.sigma + 3;
  float best = -std::numeric_limits<float>::infinity(), lowest = std::numeric_limits<float>::infinity();
  for (int k = 0; k < pr.n; ++k) {
    lowest = std::min(lowest, pr.val[k]);
    if (k > 0 && k + 1 < pr.n && std::abs(k - pk.pos) > sep && pr.val[k] > best && pr.val[k] >= pr.val[k - 1] &&
        pr.val[k] >= pr.val[k + 1])
      best = pr.val[k];
  }
  if (!(double(best) - lowest >= min_height)) return false;
  thread_local std::vector<float> v;
  v.assign(pr.val, pr.val + pr.n);
  std::nth_element(v.begin(), v.begin() + pr.n / 2, v.end());
  return double(best) - v[size_t(pr.n / 2)] >= min_height;
}

// Profile along x at fractional row y (horizontal) or along y at fractional column x, read
// straight from the 8- or 16-bit image (scale: 16-bit to 8-bit units) so no full-frame float
// copy is made: only the ~2 x 91 pixels of each profile are touched.
template <class T>
void fill_profile(const cv::Mat& img, bool horizontal, int a0, double fa, int s, int e, float scale, float* out) {
  const float w0 = float(1 - fa) * scale, w1 = float(fa) * scale;
  if (horizontal) {
    const T* r0 = img.ptr<T>(a0);
    const T* r1 = img.ptr<T>(a0 + 1);
    for (int x = s; x <= e; ++x) out[x - s] = w0 * float(r0[x]) + w1 * float(r1[x]);
  } else {
    // Down a column by the row step (no Mat::ptr per row).
    const size_t step = img.step1();
    const T* r = img.ptr<T>(s) + a0;
    for (int y = s; y <= e; ++y, r += step) out[y - s] = w0 * float(r[0]) + w1 * float(r[1]);
  }
}

// `buf`: room for `cap` floats (>= the longest profile, 2 * half + 2).
bool take_profile(const cv::Mat& img, bool horizontal, double along0, double across, double half, float* buf,
                  int cap, Profile& pr) {
  const int n_along = horizontal ? img.cols : img.rows;
  const int n_across = horizontal ? img.rows : img.cols;
  if (across < 0 || across > n_across - 1) return false;
  int a0 = std::min(int(std::floor(across)), n_across - 2);
  double fa = across - a0;
  int s = std::max(0, int(std::lround(along0 - half)));
  int e = std::min(n_along - 1, int(std::lround(along0 + half)));
  if (e - s < 8) return false;
  if (e - s + 1 > cap) e = s + cap - 1;  // never: lround(a + h) - lround(a - h) <= 2 h + 1
  pr.val = buf;
  pr.n = e - s + 1;
  pr.start = s;
  pr.across = across;
  pr.horizontal = horizontal;
  if (img.depth() == CV_16U) fill_profile<uint16_t>(img, horizontal, a0, fa, s, e, 1.f / 257.f, buf);
  else fill_profile<uint8_t>(img, horizontal, a0, fa, s, e, 1.f, buf);
  return true;
}

// Otsu's threshold from the histogram of every other row (the laser ring and the dark wall are
// two classes of thousands of pixels each; half the rows give the same split).
double otsu_threshold(const cv::Mat& grey8) {
  uint32_t hi[256];
  grey_histogram(grey8, 2, hi);
  double n = 0;
  for (int y = 0; y < grey8.rows; y += 2) n += grey8.cols;
  double hist[256];
  for (int i = 0; i < 256; ++i) hist[i] = double(hi[i]);
  double sum = 0;
  for (int i = 0; i < 256; ++i) sum += i * hist[i];
  double w0 = 0, sum0 = 0, best = -1, thr = 0;
  for (int t = 0; t < 256; ++t) {
    w0 += hist[t];
    if (w0 == 0) continue;
    const double w1 = n - w0;
    if (w1 == 0) break;
    sum0 += t * hist[t];
    const double m0 = sum0 / w0, m1 = (sum - sum0) / w1;
    const double between = w0 * w1 * (m0 - m1) * (m0 - m1);
    if (between > best) { best = between; thr = t; }
  }
  return thr;
}

// Histogram of (u >> sh) & m over n bit patterns into `h` (m + 1 bins), through four
// interleaved counters: the background is mostly a handful of grey levels, so one histogram
// would chain most increments through the same counter (a store-to-load dependency each).
inline void histogram4(const uint32_t* u, size_t n, int sh, uint32_t m, uint32_t* h) {
  uint32_t h4[4][2048];
  for (auto& hk : h4) std::memset(hk, 0, (m + 1) * sizeof(uint32_t));  // only the bins used
  size_t i = 0;
  for (; i + 4 <= n; i += 4) {
    ++h4[0][(u[i] >> sh) & m];
    ++h4[1][(u[i + 1] >> sh) & m];
    ++h4[2][(u[i + 2] >> sh) & m];
    ++h4[3][(u[i + 3] >> sh) & m];
  }
  for (; i < n; ++i) ++h4[0][(u[i] >> sh) & m];
  for (uint32_t b = 0; b <= m; ++b) h[b] = h4[0][b] + h4[1][b] + h4[2][b] + h4[3][b];
}

// The candidates of `bin`, in order, into out (sized n; out == u is fine: out[j] is written
// after u[j..i] are read): branch-free, as the bin holds most samples or few, unpredictably.
inline size_t keep_bin(const uint32_t* u, size_t n, int sh, uint32_t m, uint32_t bin, uint32_t* out) {
  size_t j = 0;
  for (size_t i = 0; i < n; ++i) {
    out[j] = u[i];
    j += ((u[i] >> sh) & m) == bin;
  }
  return j;
}

// The k-th smallest value (k < v.size()), the value std::nth_element would put at k, by radix
// selection on the bit patterns (ordered like the values for non-negative floats): three
// histogram passes of 11, 11 and 9 bits over a shrinking candidate set, ~4x faster than
// nth_element on the ~50 000 background samples of a frame. Anything negative or NaN: nth_element.
float kth_smallest(std::vector<float>& v, size_t k) {
  static_assert(sizeof(float) == sizeof(uint32_t));
  const size_t n = v.size();
  thread_local std::vector<uint32_t> bits;
  if (bits.size() < n) bits.resize(n);
  uint32_t bad = 0;  // u > 0x7f800000: a sign bit or a NaN
  for (size_t i = 0; i < n; ++i) {  // the bit patterns, checked as they are copied
    uint32_t u;
    std::memcpy(&u, &v[i], sizeof u);
    bits[i] = u;
    bad |= uint32_t(u > 0x7f800000u);
  }
  if (bad) {
    std::nth_element(v.begin(), v.begin() + long(k), v.end());
    return v[k];
  }
  // Digits of 11, 11 and 9 bits below the sign bit (0 for every candidate here): the first
  // then splits the exponent and three mantissa bits, twice as finely as sign + exponent + two.
  const int shifts[3] = {20, 9, 0};
  const uint32_t masks[3] = {0x7ff, 0x7ff, 0x1ff};
  uint32_t* cand = bits.data();  // the candidates, narrowed in place
  size_t m_cur = n;
  for (int pass = 0; pass < 3; ++pass) {
    uint32_t hist[2048];
    const int sh = shifts[pass];
    const uint32_t m = masks[pass];
    histogram4(cand, m_cur, sh, m, hist);
    uint32_t bin = 0;
    for (; bin <= m; ++bin) {
      if (k < hist[bin]) break;
      k -= hist[bin];
    }
    m_cur = keep_bin(cand, m_cur, sh, m, bin, cand);
  }
  float out;  // every candidate left has the same 32 bits
  std::memcpy(&out, &cand[0], sizeof out);
  return out;
}

}  // namespace

Ring extract_ring(const cv::Mat& image, const RingExtractOptions& o) {
  Ring ring;
  if (image.empty() || image.channels() != 1) return ring;
  if (image.depth() != CV_8U && image.depth() != CV_16U) return ring;
  const bool is16 = image.depth() == CV_16U;
  ring.saturation_level = is16 ? 65535 : 255;
  const float sat = 255.f - 0.5f / (is16 ? 257.f : 1.f);

  // Rough circle: robust point fit on the coarse laser pixels.
  cv::Mat g8;
  if (is16) image.convertTo(g8, CV_8U, 1.0 / 257.0);
  else g8 = image;
  double thr = o.threshold > 0 ? o.threshold : otsu_threshold(g8);
  std::vector<cv::Point2d> px = laser_pixels(g8, thr, 4);
  if (px.size() < 10) return ring;
  ring.rough = fit_circle_points(px);
  if (!ring.rough.ok || ring.rough.r < 10) { ring.rough.ok = false; return ring; }

  const int N = std::max(8, o.angles);
  const size_t NN = static_cast<size_t>(N);
  ring.samples.resize(NN);
  // Per-thread scratch, reused frame after frame and by the left and right images: the
  // profiles in one flat buffer (was a vector per angle: ~1440 allocations per image), no
  // zero-fill once grown.
  thread_local std::vector<Peak> peaks;
  thread_local std::vector<char> have;
  thread_local std::vector<Profile> profiles;
  thread_local std::vector<int> imaxs;
  thread_local std::vector<float> prof_buf, bg;
  // cos/sin of the N angles: the same for every image with the same N (computed as before).
  thread_local std::vector<double> cos_t, sin_t;
  if (cos_t.size() != NN) {
    cos_t.resize(NN);
    sin_t.resize(NN);
    for (int i = 0; i < N; ++i) {
      double th = 2 * kPi * i / N;
      cos_t[size_t(i)] = std::cos(th);
      sin_t[size_t(i)] = std::sin(th);
    }
  }
  if (peaks.size() < NN) peaks.resize(NN);
  if (profiles.size() < NN) profiles.resize(NN);
  have.assign(NN, 0);
  imaxs.assign(NN, -1);
  const int cap = int(std::ceil(2 * std::max(0.0, o.search_px))) + 2;
  if (prof_buf.size() < NN * size_t(cap)) prof_buf.resize(NN * size_t(cap));
  const Circle& c = ring.rough;
  for (int i = 0; i < N; ++i) {
    const double ct = cos_t[size_t(i)], st = sin_t[size_t(i)];
    double px0 = c.xc + c.r * ct, py0 = c.yc + c.r * st;
    bool horizontal = std::abs(ct) >= std::abs(st);
    Profile& pr = profiles[size_t(i)];
    if (!take_profile(image, horizontal, horizontal ? px0 : py0, horizontal ? py0 : px0, o.search_px,
                      prof_buf.data() + size_t(i) * size_t(cap), cap, pr))
      continue;
    int n = pr.n;
    int imax = int(std::max_element(pr.val, pr.val + n) - pr.val);
    if (imax < 2 || imax > n - 3) continue;
    imaxs[size_t(i)] = imax;
  }
  // The Gaussian fits, kFits angles at a time (peak_gaussian_fits: the same peaks).
  auto keep = [&](int i, const Peak& pk) {
    if (!pk.ok || pk.sigma < 0.3 || pk.sigma > 8) return;
    peaks[size_t(i)] = pk;
    have[size_t(i)] = 1;
  };
  {
    int idx[kFits], nk = 0;
    const float* pv[kFits];
    int pn[kFits], pi[kFits];
    Peak pk[kFits];
    auto flush = [&] {
      for (int k = 0; k < nk; ++k) {
        const Profile& pr = profiles[size_t(idx[k])];
        pv[k] = pr.val;
        pn[k] = pr.n;
        pi[k] = imaxs[size_t(idx[k])];
      }
      peak_gaussian_fits(nk, pv, pn, pi, o.fit_half_window, sat, pk);
      for (int k = 0; k < nk; ++k) keep(idx[k], pk[k]);
      nk = 0;
    };
    for (int i = 0; i < N; ++i) {
      if (imaxs[size_t(i)] < 0) continue;
      idx[nk++] = i;
      if (nk == kFits) flush();
    }
    flush();
  }
  // Frame noise: robust spread of the profile samples well away from each peak.
  bg.clear();
  bg.reserve(size_t(N) * 40);
  for (int i = 0; i < N; i += 2) {
    const Profile& pr = profiles[size_t(i)];
    const int im = imaxs[size_t(i)];
    if (im < 0) continue;
    // The samples with |k - im| > 12: [0, im - 13] and [im + 13, n), in order.
    const int e0 = std::min(pr.n, std::max(0, im - 12));
    bg.insert(bg.end(), pr.val, pr.val + e0);
    const int s1 = std::max(e0, im + 13);
    if (s1 < pr.n) bg.insert(bg.end(), pr.val + s1, pr.val + pr.n);
  }
  double noise = 1.0;
  if (bg.size() > 50) {
    const float med = kth_smallest(bg, bg.size() / 2);
    for (auto& v : bg) v = std::abs(v - med);
    noise = 1.4826 * kth_smallest(bg, bg.size() / 2);
  }
  noise = std::max(noise, 0.5);  // quantisation floor (8-bit levels)
  ring.noise = noise;

  for (int i = 0; i < N; ++i) {
    RingSample& s = ring.samples[size_t(i)];
    s.angle_deg = 360.0 * i / N;
    if (!have[size_t(i)]) continue;
    const Peak& pk = peaks[size_t(i)];
    const Profile& pr = profiles[size_t(i)];
    double along = pr.start + pk.pos;
    s.u = pr.horizontal ? along : pr.across;
    s.v = pr.horizontal ? pr.across : along;
    double a = std::atan2(s.v - c.yc, s.u - c.xc) * 180 / kPi;
    s.angle_deg = a < 0 ? a + 360 : a;
    s.height = pk.height;
    s.snr = pk.height / noise;
    s.pos_std_px = pk.pos_std * noise;
    s.saturated = pk.saturated > 0;
    double conf = std::clamp((s.snr - o.min_snr) / (o.good_snr - o.min_snr), 0.0, 1.0);
    if (s.saturated) conf *= 0.5;
    s.confidence = conf;
    s.valid = s.snr >= o.min_snr;
    s.second_line = s.valid && second_line_on(pr, pk, std::max(o.min_snr * noise, kSecondLineFraction * pk.height));
  }
  return ring;
}

}  // namespace pipescan::profile
