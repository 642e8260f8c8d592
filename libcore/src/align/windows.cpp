// align-scans, steps 3b and 5: the windowed refinement along the pipe and b resampled onto a's
// cells (align/correlate.hpp, docs/align.md#windows).
#include "pipescan/align/correlate.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "align_util.hpp"
#include "pipescan/core/math.hpp"

namespace pipescan::align {

Resampled resample_onto(const map::Grid& a, const map::Grid& b, double roll_deg, const ShiftField* field) {
  Resampled r;
  r.radius_mm = cv::Mat1f(a.rows(), a.rays, kNaN);
  r.deviation_mm = cv::Mat1f(a.rows(), a.rays, kNaN);
  r.confidence = cv::Mat1f(a.rows(), a.rays, 0.f);
  const int C = b.rays;
  // One b cell, rolled (linear in clock): false when b has nothing there.
  auto cell = [&](int ii, int j, float& rad, float& dev, float& conf) {
    const double x = (a.clock_deg(j) - roll_deg) / (360.0 / C);  // a's column j at clock theta holds b's theta - roll
    const double fl = std::floor(x);
    const double f = x - fl;
    const int j0 = ((int(fl) % C) + C) % C, j1 = (j0 + 1) % C;
    const bool ok0 = std::isfinite(b.radius_mm(ii, j0)), ok1 = std::isfinite(b.radius_mm(ii, j1));
    if (ok0 && ok1) {
      rad = float((1 - f) * b.radius_mm(ii, j0) + f * b.radius_mm(ii, j1));
      dev = float((1 - f) * b.deviation_mm(ii, j0) + f * b.deviation_mm(ii, j1));
      conf = std::min(b.confidence(ii, j0), b.confidence(ii, j1));
    } else if (ok0 && f < 0.5) {
      rad = b.radius_mm(ii, j0), dev = b.deviation_mm(ii, j0), conf = b.confidence(ii, j0);
    } else if (ok1 && f >= 0.5) {
      rad = b.radius_mm(ii, j1), dev = b.deviation_mm(ii, j1), conf = b.confidence(ii, j1);
    } else {
      return false;
    }
    return true;
  };
  for (int i = 0; i < a.rows(); ++i) {
    for (int j = 0; j < a.rays; ++j) {
      const double extra_mm = field ? field->at(a.chainage_m(i), a.clock_deg(j)) - field->global_mm : 0.0;
      // b moved by +extra: a's chainage z shows what b had at z - extra.
      const double x = ((a.chainage_m(i) - b.chainage0_m) * 1000 - extra_mm) / b.step_mm;
      const double fl = std::floor(x + 1e-9);
      const double f = std::max(0.0, x - fl);
      const long i0 = long(fl);
      float r0 = 0, d0 = 0, c0 = 0, r1 = 0, d1 = 0, c1 = 0;
      const bool ok0 = i0 >= 0 && i0 < b.rows() && cell(int(i0), j, r0, d0, c0);
      const bool ok1 = f > 1e-6 && i0 + 1 >= 0 && i0 + 1 < b.rows() && cell(int(i0 + 1), j, r1, d1, c1);
      if (ok0 && ok1) {
        r.radius_mm(i, j) = float((1 - f) * r0 + f * r1);
        r.deviation_mm(i, j) = float((1 - f) * d0 + f * d1);
        r.confidence(i, j) = std::min(c0, c1);
      } else if (ok0 && f < 0.5) {
        r.radius_mm(i, j) = r0, r.deviation_mm(i, j) = d0, r.confidence(i, j) = c0;
      } else if (ok1 && f >= 0.5) {
        r.radius_mm(i, j) = r1, r.deviation_mm(i, j) = d1, r.confidence(i, j) = c1;
      }
    }
  }
  return r;
}

double ShiftField::axis_at(double z) const {
  const WindowShift* prev = nullptr;
  for (const WindowShift& w : windows) {
    if (!w.ok) continue;
    if (w.chainage_m >= z) {
      if (!prev) return w.shift_mm;
      const double f = (z - prev->chainage_m) / (w.chainage_m - prev->chainage_m);
      return (1 - f) * prev->shift_mm + f * w.shift_mm;
    }
    prev = &w;
  }
  return prev ? prev->shift_mm : global_mm;
}

double ShiftField::at(double z, double clock_deg) const {
  const WindowShift* prev = nullptr;
  const double t = clock_deg * kPi / 180, sn = std::sin(t), cs = std::cos(t);
  auto v = [&](const WindowShift& w) { return w.shift_mm + w.tilt_sin_mm * sn + w.tilt_cos_mm * cs; };
  for (const WindowShift& w : windows) {
    if (!w.ok) continue;
    if (w.chainage_m >= z) {
      if (!prev) return v(w);
      const double f = (z - prev->chainage_m) / (w.chainage_m - prev->chainage_m);
      return (1 - f) * v(*prev) + f * v(w);
    }
    prev = &w;
  }
  return prev ? v(*prev) : global_mm;
}

int ShiftField::accepted() const {
  int n = 0;
  for (const WindowShift& w : windows) n += w.ok;
  return n;
}

namespace {

// The peak of one window's NCC curve (2K + 1 values around kc, NaN where the overlap is too small).
struct LocalPeak {
  bool ok = false;
  double shift_rows = 0, peak = 0, curv = 0;
  long cells = 0;
};
LocalPeak peak_of(const std::vector<double>& ncc, const std::vector<long>& cells, int kc, int K, double min_peak) {
  LocalPeak p;
  int best = -1;
  for (int q = 0; q <= 2 * K; ++q)
    if (std::isfinite(ncc[size_t(q)]) && (best < 0 || ncc[size_t(q)] > ncc[size_t(best)])) best = q;
  if (best < 0) return p;
  p.peak = ncc[size_t(best)];
  p.cells = cells[size_t(best)];
  if (best == 0 || best == 2 * K) return p;  // at the search edge: not a peak
  const double m = ncc[size_t(best - 1)], z = ncc[size_t(best)], pl = ncc[size_t(best + 1)];
  if (!std::isfinite(m) || !std::isfinite(pl)) return p;
  p.curv = m - 2 * z + pl;
  const double off = p.curv < 0 ? std::clamp(0.5 * (m - pl) / p.curv, -0.5, 0.5) : 0.0;
  p.shift_rows = double(kc - K + best) + off;
  p.ok = p.peak >= min_peak && p.curv < 0;
  return p;
}


// What every window's search shares: both signals, the windows and the clock sectors.
struct WindowSearch {
  cv::Mat1d fa, ma, fb, mb;  // correlation signals and masks of a and b
  double step = 0;
  int C = 0, b_rows = 0;
  long d0 = 0;        // b row of a's row i with b moved by k rows: i + d0 - k (rows at multiples of step)
  int roll_cols = 0;  // the correlation's roll in columns
  int S = 1, K = 2;   // clock sectors (1: none), search half-width in rows
  int wrows = 0;      // window length in rows
  std::vector<int> starts;  // first row of a of each window
  std::vector<int> sector_of;
  std::vector<double> sec_sin, sec_cos;  // at each sector's centre
};

// The windows over a's rows that b covers (at the global shift); none when b covers less than
// half a window.
WindowSearch window_search(const map::Grid& a, const map::Grid& b, double roll_deg, const AlignOptions& o) {
  WindowSearch r;
  r.step = a.step_mm;
  r.C = a.rays;
  r.b_rows = b.rows();
  const double step = r.step;
  const int C = r.C;
  correlation_signal(a, o, r.fa, r.ma, cv::Mat1b());
  correlation_signal(b, o, r.fb, r.mb, cv::Mat1b());
  r.d0 = std::lround((a.chainage0_m - b.chainage0_m) * 1000 / step);
  r.roll_cols = int(std::lround(roll_deg / (360.0 / C)));
  r.S = o.sectors >= 4 ? o.sectors : 1;
  r.K = std::max(2, int(std::ceil(o.window_search_mm / step)));
  r.wrows = std::max(8, int(std::lround(o.window_m * 1000 / step)));
  const int S = r.S, wrows = r.wrows;
  const long d0 = r.d0;
  const int hop = std::max(1, wrows / 2);
  const long lo = std::max(0L, -d0), hi = std::min(long(a.rows()), long(b.rows()) - d0);
  if (hi - lo < wrows / 2) return r;
  for (long s0 = lo; s0 + wrows <= hi; s0 += hop) r.starts.push_back(int(s0));
  if (r.starts.empty() || r.starts.back() + wrows < hi) r.starts.push_back(int(std::max(lo, hi - wrows)));
  r.sector_of.resize(static_cast<size_t>(C));
  for (int j = 0; j < C; ++j) r.sector_of[size_t(j)] = std::min(S - 1, j * S / C);
  r.sec_sin.resize(static_cast<size_t>(S));
  r.sec_cos.resize(static_cast<size_t>(S));
  for (int s = 0; s < S; ++s) {
    const double c = (360.0 * (s + 0.5) / S) * kPi / 180;  // sector centre
    r.sec_sin[size_t(s)] = std::sin(c);
    r.sec_cos[size_t(s)] = std::cos(c);
  }
  return r;
}

// Masked NCC sums of a's rows [i0, i1) against b moved by k rows, k in [kc - K, kc + K], for
// every clock sector at once: sums[(sector + 1) * (2K + 1) + q] = {n, x, y, xx, yy, xy}
// (accumulated directly: windows are short, and the search range small, so this is cheaper and
// far smaller than an FFT of the whole pipe).
using WindowSums = std::vector<std::array<double, 6>>;
WindowSums window_sums(const WindowSearch& r, int i0, int i1, int kc) {
  const int K = r.K, C = r.C;
  const size_t Q = size_t(2 * K + 1);
  WindowSums sums(size_t(r.S + 1) * Q, std::array<double, 6>{0, 0, 0, 0, 0, 0});
  for (int q = 0; q <= 2 * K; ++q) {
    const int k = kc - K + q;
    for (int i = i0; i < i1; ++i) {
      const long ib = i + r.d0 - k;
      if (ib < 0 || ib >= r.b_rows) continue;
      const double* pa = r.fa[i];
      const double* qa = r.ma[i];
      const double* pb = r.fb[int(ib)];
      const double* qb = r.mb[int(ib)];
      for (int j = 0; j < C; ++j) {
        if (qa[j] == 0) continue;
        const int jb = ((j - r.roll_cols) % C + C) % C;
        if (qb[jb] == 0) continue;
        const double x = pa[j], y = pb[jb];
        auto& t = sums[size_t(r.sector_of[size_t(j)] + 1) * Q + size_t(q)];
        t[0] += 1, t[1] += x, t[2] += y, t[3] += x * x, t[4] += y * y, t[5] += x * y;
      }
    }
  }
  return sums;
}

// The NCC curve of one sector (-1: all columns) from the sums.
void ncc_curve(const WindowSums& sums, int S, size_t Q, int sec, std::vector<double>& ncc, std::vector<long>& cells) {
  const long min_cells = 50;
  ncc.assign(Q, std::numeric_limits<double>::quiet_NaN());
  cells.assign(Q, 0);
  for (size_t q = 0; q < Q; ++q) {
    std::array<double, 6> t{0, 0, 0, 0, 0, 0};
    if (sec >= 0) {
      t = sums[size_t(sec + 1) * Q + q];
    } else {
      for (int s = 0; s < S; ++s)
        for (int m = 0; m < 6; ++m) t[size_t(m)] += sums[size_t(s + 1) * Q + q][size_t(m)];
    }
    const double N = t[0];
    cells[q] = long(N);
    if (N < double(min_cells)) continue;
    const double va = t[3] - t[1] * t[1] / N, vb = t[4] - t[2] * t[2] / N;
    if (!(va > 1e-9 * N && vb > 1e-9 * N)) continue;
    ncc[q] = (t[5] - t[1] * t[2] / N) / std::sqrt(va * vb);
  }
}

// s0 + A sin + B cos through the sectors `u` by least squares.
void fit_sectors(const WindowSearch& r, const WindowShift& ws, const std::vector<int>& u, double& s0, double& A,
                 double& B, double& rss) {
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  for (int s : u) {
    const Eigen::Vector3d x(1, r.sec_sin[size_t(s)], r.sec_cos[size_t(s)]);
    M += x * x.transpose();
    v += x * ws.sector_mm[size_t(s)];
  }
  const Eigen::Vector3d c = M.ldlt().solve(v);
  s0 = c[0], A = c[1], B = c[2];
  rss = 0;
  for (int s : u) {
    const double e = ws.sector_mm[size_t(s)] - (s0 + A * r.sec_sin[size_t(s)] + B * r.sec_cos[size_t(s)]);
    rss += e * e;
  }
}

// The window's tilt from its sectors' shifts: s0 + A sin + B cos, one pass dropping the worst
// sector beyond 3x the RMS; too few sectors leave the all-column shift and no tilt.
void fit_tilt(const WindowSearch& r, const WindowSums& sums, int kc, double global_mm, double crb, const AlignOptions& o,
              WindowShift& ws) {
  const int S = r.S, K = r.K;
  const size_t Q = size_t(2 * K + 1);
  std::vector<double> ncc;
  std::vector<long> cells;
  std::vector<int> use;
  for (int s = 0; s < S; ++s) {
    ncc_curve(sums, S, Q, s, ncc, cells);
    const LocalPeak p = peak_of(ncc, cells, kc, K, o.min_peak);
    if (p.ok) {
      ws.sector_mm[size_t(s)] = global_mm + p.shift_rows * r.step;
      use.push_back(s);
    }
  }
  if (int(use.size()) < std::max(4, (S + 1) / 2)) return;
  double s0, A, B, rss;
  fit_sectors(r, ws, use, s0, A, B, rss);
  if (use.size() > 5) {
    size_t worst = 0;
    double we = -1;
    for (size_t u = 0; u < use.size(); ++u) {
      const int s = use[u];
      const double e = std::abs(ws.sector_mm[size_t(s)] - (s0 + A * r.sec_sin[size_t(s)] + B * r.sec_cos[size_t(s)]));
      if (e > we) we = e, worst = u;
    }
    if (we > 3 * std::sqrt(rss / double(use.size() - 3))) {
      use.erase(use.begin() + long(worst));
      fit_sectors(r, ws, use, s0, A, B, rss);
    }
  }
  const int n = int(use.size());
  ws.shift_mm = s0;
  ws.tilt_sin_mm = A;
  ws.tilt_cos_mm = B;
  ws.sectors_used = n;
  // s0's standard error (sectors spread evenly: var = sigma^2 / n), never below the curvature's.
  ws.sigma_mm = std::max(crb, std::sqrt(rss / double(std::max(1, n - 3)) / double(n)));
}

// Window w searched around kc rows from the global shift.
void solve_window(const map::Grid& a, const WindowSearch& r, size_t w, int kc, double global_mm, const AlignOptions& o,
                  WindowShift& ws) {
  const double step = r.step;
  const int S = r.S, K = r.K;
  const int i0 = r.starts[w], i1 = std::min(a.rows(), r.starts[w] + r.wrows);
  ws.chainage_m = a.chainage_m(i0) + 0.5 * (i1 - 1 - i0) * step / 1000;
  const WindowSums sums = window_sums(r, i0, i1, kc);
  std::vector<double> ncc;
  std::vector<long> cells;
  ncc_curve(sums, S, size_t(2 * K + 1), -1, ncc, cells);
  const LocalPeak all = peak_of(ncc, cells, kc, K, o.min_peak);
  ws.peak = all.peak;
  ws.all_mm = global_mm + all.shift_rows * step;
  ws.ok = all.ok;
  if (!ws.ok) return;
  // Cramer-Rao-like floor from the peak's curvature (as correlate's), in mm.
  const double kappa = -all.curv / std::max(all.peak, 1e-6) / (step * step);
  const double width = std::max(1.0, 1 / std::sqrt(kappa) / step);
  const double rho = std::clamp(all.peak, 1e-6, 1 - 1e-9);
  const double crb = std::sqrt((1 - rho) / (rho * std::max(1.0, double(all.cells) / (width * 3)) * kappa));
  ws.shift_mm = ws.all_mm;
  ws.sigma_mm = crb;
  ws.sector_mm.assign(size_t(S > 1 ? S : 0), std::numeric_limits<double>::quiet_NaN());
  if (S < 4) return;
  fit_tilt(r, sums, kc, global_mm, crb, o, ws);
}

}  // namespace

ShiftField window_shifts(const map::Grid& a, const map::Grid& b, double global_mm, double roll_deg,
                         const AlignOptions& o, double start_m) {
  ShiftField field;
  field.global_mm = global_mm;
  if (o.window_m <= 0) return field;
  const WindowSearch r = window_search(a, b, roll_deg, o);
  if (r.starts.empty()) return field;
  const double step = r.step;
  const int wrows = r.wrows;
  const size_t W = r.starts.size();
  field.windows.resize(W);
  // Track from the centre outward, each window searching around its accepted neighbour's shift:
  // the smoothness prior (an encoder's stretch changes the shift slowly) and what bounds the work.
  size_t mid = W / 2;
  if (std::isfinite(start_m)) {  // the window nearest where the global shift was measured
    double best = 1e300;
    for (size_t w = 0; w < W; ++w) {
      const double c = a.chainage_m(r.starts[w]) + 0.5 * wrows * step / 1000;
      if (std::abs(c - start_m) < best) best = std::abs(c - start_m), mid = w;
    }
  }
  for (int dir : {+1, -1}) {
    double pred_rows = 0;
    bool have = false;
    for (long w = long(mid) + (dir < 0 ? -1 : 0); w >= 0 && w < long(W); w += dir) {
      if (!have && dir < 0 && field.windows[mid].ok) {
        pred_rows = (field.windows[mid].all_mm - global_mm) / step;
        have = true;
      }
      solve_window(a, r, size_t(w), int(std::lround(pred_rows)), global_mm, o, field.windows[size_t(w)]);
      const WindowShift& ws = field.windows[size_t(w)];
      if (ws.ok) {
        pred_rows = (ws.all_mm - global_mm) / step;
        have = true;
      }
    }
  }
  return field;
}

}  // namespace pipescan::align
