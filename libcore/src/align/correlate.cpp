// align-scans, steps 2-3: the masked NCC of two deviation grids by FFT (align/correlate.hpp,
// docs/align.md#uncertainty).
#include "pipescan/align/correlate.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "pipescan/core/error.hpp"
#include "pipescan/io/csv.hpp"

namespace pipescan::align {

void correlation_signal(const map::Grid& g, const AlignOptions& o, cv::Mat1d& f, cv::Mat1d& m, const cv::Mat1b& exclude) {
  f = cv::Mat1d(g.rows(), g.rays, 0.0);
  m = cv::Mat1d(g.rows(), g.rays, 0.0);
  for (int i = 0; i < g.rows(); ++i)
    for (int j = 0; j < g.rays; ++j)
      if (usable(g, i, j, o.min_confidence) && std::isfinite(g.deviation_mm(i, j)) &&
          (exclude.empty() || !exclude(i, j))) {
        f(i, j) = g.deviation_mm(i, j);
        m(i, j) = 1;
      }
  const int w = std::max(3, int(std::lround(o.highpass_mm / g.step_mm)) | 1);
  cv::Mat1d sf, sm;
  cv::boxFilter(f, sf, CV_64F, cv::Size(1, w), cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
  cv::boxFilter(m, sm, CV_64F, cv::Size(1, w), cv::Point(-1, -1), false, cv::BORDER_CONSTANT);
  for (int i = 0; i < g.rows(); ++i)
    for (int j = 0; j < g.rays; ++j)
      if (m(i, j) > 0) f(i, j) -= sf(i, j) / sm(i, j);
  // Low-pass along the pipe: wall structure finer than the ring spacing is aliased, each scan
  // sampling it at its own phase, and would pull the peak (docs/align.md#sampling).
  const double sigma_rows = o.lowpass_mm > 0 ? o.lowpass_mm / g.step_mm
                                               : (o.lowpass_mm < 0 ? -o.lowpass_mm * g.ring_spacing_mm / g.step_mm : 0);
  if (sigma_rows > 0.3) {
    cv::Mat1d lf, lm, fm = f.mul(m);
    cv::GaussianBlur(fm, lf, cv::Size(1, 0), 1e-3, sigma_rows, cv::BORDER_CONSTANT);
    cv::GaussianBlur(m, lm, cv::Size(1, 0), 1e-3, sigma_rows, cv::BORDER_CONSTANT);
    for (int i = 0; i < g.rows(); ++i)
      for (int j = 0; j < g.rays; ++j)
        if (m(i, j) > 0 && lm(i, j) > 1e-6) f(i, j) = lf(i, j) / lm(i, j);
  }
}

namespace {

// Circular cross-correlation corr(X, Y)(k) = sum_m X(m) Y(m - k) of two equally sized spectra.
cv::Mat1d xcorr(const cv::Mat& FX, const cv::Mat& FY) {
  cv::Mat prod;
  cv::mulSpectrums(FX, FY, prod, 0, true);
  cv::Mat1d out;
  cv::idft(prod, out, cv::DFT_SCALE | cv::DFT_REAL_OUTPUT);
  return out;
}

cv::Mat spectrum(const cv::Mat1d& x, int P) {
  cv::Mat1d pad(P, x.cols, 0.0);
  x.copyTo(pad.rowRange(0, x.rows));
  cv::Mat F;
  cv::dft(pad, F);
  return F;
}

// The NCC of b against a at every shift (P rows, circular) and roll (C columns) at once.
struct NccSurface {
  cv::Mat1d ncc;  // NaN outside the search window or where the overlap is too short
  cv::Mat1d n;    // common cells per shift and roll
  int P = 0, C = 0;
  long ga0 = 0, gb0 = 0;  // each grid's first row in whole steps
  double best = -2;
  int bk = -1, bc = -1;  // the peak's row and column
  bool flat_signal = false;
  long shift_rows(int k) const { return ga0 - gb0 + (k <= P / 2 ? k : k - P); }
  double at(int k, int q) const {
    k = (k % P + P) % P;
    q = (q % C + C) % C;
    return ncc(k, q);
  }
};

NccSurface ncc_surface(const map::Grid& a, const map::Grid& b, const AlignOptions& o, const cv::Mat1b& exclude_a,
                       const cv::Mat1b& exclude_b) {
  NccSurface r;
  const double step = a.step_mm;
  const int C = a.rays;
  cv::Mat1d fa, ma, fb, mb;
  correlation_signal(a, o, fa, ma, exclude_a);
  correlation_signal(b, o, fb, mb, exclude_b);
  const int P = cv::getOptimalDFTSize(a.rows() + b.rows() + 1);
  const cv::Mat FA = spectrum(fa, P), FA2 = spectrum(fa.mul(fa), P), MA = spectrum(ma, P);
  const cv::Mat FB = spectrum(fb, P), FB2 = spectrum(fb.mul(fb), P), MB = spectrum(mb, P);
  const cv::Mat1d n = xcorr(MA, MB), sa = xcorr(FA, MB), sb = xcorr(MA, FB), saa = xcorr(FA2, MB), sbb = xcorr(MA, FB2),
                  sab = xcorr(FA, FB);
  r.n = n;
  r.P = P;
  r.C = C;
  r.ga0 = std::lround(a.chainage0_m * 1000 / step), r.gb0 = std::lround(b.chainage0_m * 1000 / step);
  const long ga0 = r.ga0, gb0 = r.gb0;
  const double col_deg = 360.0 / C;
  r.ncc = cv::Mat1d(P, C, std::numeric_limits<double>::quiet_NaN());
  const long min_rows = long(std::ceil(o.min_overlap_m * 1000 / step));
  for (int k = 0; k < P; ++k) {
    const long s = r.shift_rows(k);
    if (std::abs(double(s) * step) > o.max_shift_m * 1000 + 1e-9) continue;
    // Common rows of a [ga0, ga0 + ra) and shifted b [gb0 + s, gb0 + s + rb).
    const long lo = std::max(ga0, gb0 + s), hi = std::min(ga0 + a.rows(), gb0 + s + b.rows());
    if (hi - lo < std::max(1L, min_rows)) continue;
    for (int q = 0; q < C; ++q) {
      const int cc = q <= C / 2 ? q : q - C;
      if (std::abs(cc * col_deg) > o.max_roll_deg + 1e-9) continue;
      const double N = n(k, q);
      if (N < 50) continue;
      const double va = saa(k, q) - sa(k, q) * sa(k, q) / N, vb = sbb(k, q) - sb(k, q) * sb(k, q) / N;
      if (!(va > 1e-9 * N && vb > 1e-9 * N)) {
        r.flat_signal = true;
        continue;
      }
      const double v = (sab(k, q) - sa(k, q) * sb(k, q) / N) / std::sqrt(va * vb);
      r.ncc(k, q) = v;
      if (v > r.best) {
        r.best = v;
        r.bk = k;
        r.bc = q;
      }
    }
  }
  return r;
}

// Sub-cell peak by parabolas through the neighbours, the overlap there, and the uncertainty from
// the curvature (docs/align.md#uncertainty).
void refine_peak(const NccSurface& r, const map::Grid& a, const map::Grid& b, const AlignOptions& o, Correlation& c) {
  const double step = a.step_mm;
  const int C = r.C, bk = r.bk, bc = r.bc;
  const double best = r.best, col_deg = 360.0 / C;
  auto parabola = [](double m, double z, double p, double& off, double& curv) {
    curv = m - 2 * z + p;  // < 0 at a maximum
    off = (std::isfinite(m) && std::isfinite(p) && curv < 0) ? 0.5 * (m - p) / curv : 0;
    off = std::clamp(off, -0.5, 0.5);
  };
  double ds, curv_s, dr, curv_r;
  parabola(r.at(bk - 1, bc), best, r.at(bk + 1, bc), ds, curv_s);
  parabola(r.at(bk, bc - 1), best, r.at(bk, bc + 1), dr, curv_r);
  const long s0 = r.shift_rows(bk);
  const int cc0 = bc <= C / 2 ? bc : bc - C;
  c.shift_mm = (double(s0) + ds) * step;
  c.roll_deg = (cc0 + dr) * col_deg;
  c.overlap_cells = long(std::lround(r.n(bk, bc)));
  {
    const long lo = std::max(r.ga0, r.gb0 + s0), hi = std::min(r.ga0 + a.rows(), r.gb0 + s0 + b.rows());
    c.overlap_m = double(hi - lo) * step / 1000;
  }
  // sigma^2 = (1 - rho) / (rho N_eff kappa), kappa the peak's relative curvature, N_eff the
  // overlap in independent patches of the peak's size.
  const double ks = std::isfinite(curv_s) && curv_s < 0 ? -curv_s / best / (step * step) : 0;           // 1/mm^2
  const double kr = std::isfinite(curv_r) && curv_r < 0 ? -curv_r / best / (col_deg * col_deg) : 0;     // 1/deg^2
  const double ws = ks > 0 ? std::max(1.0, 1 / std::sqrt(ks) / step) : 1, wr = kr > 0 ? std::max(1.0, 1 / std::sqrt(kr) / col_deg) : 1;
  const double neff = std::max(1.0, double(c.overlap_cells) / (ws * wr));
  const double rho = std::clamp(best, 1e-6, 1 - 1e-9);
  c.sigma_shift_mm = ks > 0 ? std::sqrt((1 - rho) / (rho * neff * ks)) : o.max_shift_m * 1000;
  c.sigma_roll_deg = kr > 0 ? std::sqrt((1 - rho) / (rho * neff * kr)) : o.max_roll_deg;
}

// The axial profile at the peak's roll, and its best local maximum beyond the exclusion.
void second_peak(const NccSurface& r, double step, const AlignOptions& o, Correlation& c) {
  std::vector<std::pair<double, double>> prof;
  for (int k = 0; k < r.P; ++k)
    if (std::isfinite(r.ncc(k, r.bc))) prof.emplace_back(double(r.shift_rows(k)) * step, r.ncc(k, r.bc));
  std::sort(prof.begin(), prof.end());
  c.second = 0;
  for (size_t i = 0; i < prof.size(); ++i) {
    if (std::abs(prof[i].first - c.shift_mm) < o.exclusion_mm) continue;
    const bool left = i == 0 || prof[i - 1].second <= prof[i].second;
    const bool right = i + 1 == prof.size() || prof[i + 1].second <= prof[i].second;
    if (left && right && prof[i].second > c.second) {
      c.second = prof[i].second;
      c.second_shift_mm = prof[i].first;
    }
  }
  c.profile = prof;
}

// Refused when the peak is low or a second peak nearly as high (docs/align.md, step 3).
void judge(const AlignOptions& o, Correlation& c) {
  const double best = c.peak;
  if (best < o.min_peak) {
    c.flat = true;
    c.verdict = "flat: correlation peak " + io::format_fixed(best, 3) + " below --min-peak " + io::format_double(o.min_peak);
  } else if (c.second >= o.max_second_ratio * best) {
    c.flat = true;
    c.verdict = "ambiguous: a second peak of " + io::format_fixed(c.second, 3) + " at " +
                io::format_fixed(c.second_shift_mm, 1) + " mm against " + io::format_fixed(best, 3) + " at " +
                io::format_fixed(c.shift_mm, 1) + " mm (--max-second-ratio " + io::format_double(o.max_second_ratio) + ")";
  } else {
    c.verdict = "sharp";
  }
}

}  // namespace

Correlation correlate(const map::Grid& a, const map::Grid& b, const AlignOptions& o, const cv::Mat1b& exclude_a,
                      const cv::Mat1b& exclude_b) {
  if (a.rays != b.rays) throw DataError("align-scans: both scans need the same ray count, got " +
                                        std::to_string(a.rays) + " and " + std::to_string(b.rays));
  if (std::abs(a.step_mm - b.step_mm) > 1e-9) throw UsageError("align-scans: both grids need one step");
  Correlation c;
  const NccSurface r = ncc_surface(a, b, o, exclude_a, exclude_b);
  if (r.bk < 0) {
    c.verdict = r.flat_signal ? "flat: no wall features to correlate (no variation left after the high-pass)"
                              : "no shift inside the search window leaves " + io::format_double(o.min_overlap_m) +
                                    " m of common chainage";
    c.flat = true;
    return c;
  }
  c.ok = true;
  c.peak = r.best;
  refine_peak(r, a, b, o, c);
  second_peak(r, a.step_mm, o, c);
  judge(o, c);
  return c;
}

}  // namespace pipescan::align
