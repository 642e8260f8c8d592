// align-scans, step 2: the coarse correlation of the two scans' deviation grids (align/stages.hpp,
// docs/align.md).
#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>
#include <vector>

#include "align_util.hpp"
#include "pipescan/align/stages.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/io/csv.hpp"

namespace pipescan::align {

namespace {

// Rows of g within [lo_m, hi_m] (a view copied: the FFT's input only).
map::Grid crop_rows(const map::Grid& g, double lo_m, double hi_m) {
  const int r0 = std::clamp(int(std::floor((lo_m - g.chainage0_m) * 1000 / g.step_mm)), 0, g.rows() - 1);
  const int r1 = std::clamp(int(std::ceil((hi_m - g.chainage0_m) * 1000 / g.step_mm)), r0, g.rows() - 1);
  map::Grid c = g;
  c.radius_mm = g.radius_mm.rowRange(r0, r1 + 1).clone();
  c.deviation_mm = g.deviation_mm.rowRange(r0, r1 + 1).clone();
  c.confidence = g.confidence.rowRange(r0, r1 + 1).clone();
  c.rgb = g.rgb.rowRange(r0, r1 + 1).clone();
  c.chainage0_m = g.chainage_m(r0);
  return c;
}

// The rows the correlation ran on, and its result.
struct Chunk {
  map::Grid a, b;  // a's rows, b's rows within --max-shift-m of them
  double mid_m = NAN;
  Correlation correlation;
};

// The FFT covers every shift of the two grids at once: its memory is ~13 arrays of (rows a +
// rows b) x rays doubles (2.7 GB for a 50 m pair). It is run on at most --coarse-length-m of a's
// overlap (its centre) against b's rows within --max-shift-m of it; the windows then follow
// the shift along the whole pipe.
// Chunks tried in turn until one gives a sharp peak: --coarse-length-m at the overlap's centre,
// then two windows' length at its centre, a quarter and three quarters (a stretched pose source,
// 2.4 % between two encoders, smears a long chunk's peak: 100 mm over 4 m).
Chunk chunked_correlation(const LoadedScans& s, const AlignOptions& o) {
  const map::Grid& ga = s.grid_a;
  const map::Grid& gb_full = s.grid_b;
  const double ov_lo = std::max(s.a_lo_m, s.b_lo_m), ov_hi = std::min(s.a_hi_m, s.b_hi_m);
  std::vector<std::pair<double, double>> chunks = {{0.5 * (ov_lo + ov_hi), o.coarse_length_m}};
  if (o.window_m > 0 && 2 * o.window_m < o.coarse_length_m)
    for (double f : {0.5, 0.25, 0.75}) chunks.push_back({ov_lo + f * (ov_hi - ov_lo), 2 * o.window_m});
  Chunk c;
  for (size_t k = 0; k < chunks.size(); ++k) {
    const double half = 0.5 * std::max(chunks[k].second, o.min_overlap_m + 0.05), mid = chunks[k].first;
    if (ov_hi - ov_lo <= 2 * half) {
      if (k) break;  // the whole overlap fits the first chunk: nothing shorter to try
      c.a = ga;
      c.b = gb_full;
    } else {
      c.a = crop_rows(ga, mid - half, mid + half);
      c.b = crop_rows(gb_full, c.a.chainage_m(0) - o.max_shift_m, c.a.chainage_m(c.a.rows() - 1) + o.max_shift_m);
      log::info("correlation on " + io::format_fixed(c.a.chainage_m(0), 2) + " .. " +
                io::format_fixed(c.a.chainage_m(c.a.rows() - 1), 2) + " m of scan a");
    }
    c.correlation = correlate(c.a, c.b, o);
    c.mid_m = 0.5 * (c.a.chainage_m(0) + c.a.chainage_m(c.a.rows() - 1));
    if (!c.correlation.flat) break;
    if (k + 1 < chunks.size()) log::info("correlation " + c.correlation.verdict + ": trying a shorter chunk");
  }
  return c;
}

// Cells of a's chunk where the scans differ by more than --outlier-mm from the median difference
// (b at the first pass's shift and roll), grown by ~2 cm; empty when no cell is compared.
cv::Mat1b differing_cells(const map::Grid& gac, const Resampled& r1, const AlignOptions& o, long& compared) {
  std::vector<float> v;
  cv::Mat1f d1(gac.rows(), gac.rays, kNaN);
  for (int i = 0; i < gac.rows(); ++i)
    for (int j = 0; j < gac.rays; ++j)
      if (usable(gac, i, j, o.min_confidence) && r1.confidence(i, j) >= o.min_confidence &&
          std::isfinite(r1.radius_mm(i, j))) {
        d1(i, j) = gac.radius_mm(i, j) - r1.radius_mm(i, j);
        v.push_back(d1(i, j));
      }
  compared = long(v.size());
  if (v.empty()) return cv::Mat1b();
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  const float med = v[v.size() / 2];
  // Smoothed over ~1 cm so single noisy rays are not outliers.
  cv::Mat1f num(d1.size(), 0.f), den(d1.size(), 0.f);
  for (int i = 0; i < d1.rows; ++i)
    for (int j = 0; j < d1.cols; ++j)
      if (std::isfinite(d1(i, j))) {
        num(i, j) = d1(i, j) - med;
        den(i, j) = 1;
      }
  const double sr = 5 / gac.step_mm, sc = 5 / gac.arc_step_mm();
  cv::GaussianBlur(num, num, cv::Size(0, 0), std::max(sc, 0.3), std::max(sr, 0.3));
  cv::GaussianBlur(den, den, cv::Size(0, 0), std::max(sc, 0.3), std::max(sr, 0.3));
  cv::Mat1b ex_a(d1.size(), uint8_t(0));
  for (int i = 0; i < d1.rows; ++i)
    for (int j = 0; j < d1.cols; ++j)
      if (den(i, j) > 0.2 && std::abs(num(i, j) / den(i, j)) > o.outlier_mm) ex_a(i, j) = 1;
  // Grown by ~2 cm: the edges of a thin spot are where the bias comes from.
  const int kr = std::max(1, int(std::lround(20 / gac.step_mm))), kc = std::max(1, int(std::lround(20 / gac.arc_step_mm())));
  cv::dilate(ex_a, ex_a, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * kc + 1, 2 * kr + 1)));
  return ex_a;
}

// The cells `ex_a` of a's chunk in b's own (unshifted) chunk grid.
cv::Mat1b cells_in_b(const cv::Mat1b& ex_a, const map::Grid& gac, const map::Grid& gb0, const Correlation& cor) {
  cv::Mat1b ex_b(gb0.rows(), gb0.rays, uint8_t(0));
  for (int i = 0; i < gb0.rows(); ++i) {
    const long ia = std::lround((gb0.chainage_m(i) + cor.shift_mm / 1000 - gac.chainage0_m) * 1000 / gac.step_mm);
    if (ia < 0 || ia >= gac.rows()) continue;
    for (int j = 0; j < gb0.rays; ++j) {
      const int ja = ((int(std::lround((gb0.clock_deg(j) + cor.roll_deg) / gac.clock_step_deg())) % gac.rays) + gac.rays) % gac.rays;
      ex_b(i, j) = ex_a(int(ia), ja);
    }
  }
  return ex_b;
}

// Second pass: cells where the scans differ for real (a thin spot, a liner-only defect) are
// structure only one scan has; they pull the peak, so they are left out and the peak re-found.
// Replaces the chunk's correlation when the second one is sharp.
SecondPass second_pass(const LoadedScans& s, Chunk& c, const AlignOptions& o) {
  SecondPass p;
  Correlation& cor = c.correlation;
  const map::Grid gb1 = load_scan_grid(s.b, o, cor.shift_mm / 1000);
  const Resampled r1 = resample_onto(c.a, gb1, cor.roll_deg);
  const cv::Mat1b ex_a = differing_cells(c.a, r1, o, p.compared_cells);
  if (ex_a.empty()) return p;
  const cv::Mat1b ex_b = cells_in_b(ex_a, c.a, c.b, cor);
  p.run = true;
  p.excluded_cells = long(cv::countNonZero(ex_a));
  const Correlation c2 = correlate(c.a, c.b, o, ex_a, ex_b);
  p.first_shift_mm = cor.shift_mm;
  p.first_roll_deg = cor.roll_deg;
  p.shift_mm = c2.shift_mm;
  p.roll_deg = c2.roll_deg;
  p.verdict = c2.verdict;
  log::info("correlation, second pass without " + std::to_string(p.excluded_cells) + " differing cells: shift " +
            io::format_fixed(c2.shift_mm, 2) + " mm (first " + io::format_fixed(cor.shift_mm, 2) + "), roll " +
            io::format_fixed(c2.roll_deg, 3) + " deg: " + c2.verdict);
  if (!c2.flat) cor = c2;
  return p;
}

}  // namespace

CoarseResult coarse_correlation(const LoadedScans& s, const AlignOptions& o) {
  Chunk c = chunked_correlation(s, o);
  CoarseResult r;
  if (!c.correlation.flat && o.outlier_mm > 0) r.second_pass = second_pass(s, c, o);
  r.correlation = std::move(c.correlation);
  r.chunk_mid_m = c.mid_m;
  const Correlation& cor = r.correlation;
  if (!cor.flat) {
    r.shift_mm = cor.shift_mm;
    r.roll_deg = cor.roll_deg;
    log::info("correlation: shift " + io::format_fixed(cor.shift_mm, 2) + " +- " + io::format_fixed(cor.sigma_shift_mm, 2) +
              " mm, roll " + io::format_fixed(cor.roll_deg, 2) + " deg, peak " + io::format_fixed(cor.peak, 3) +
              ", second " + io::format_fixed(cor.second, 3));
  } else {
    log::warn("correlation not applied (" + cor.verdict + "): scan b keeps its pose source's chainage; the axial "
              "alignment is only as good as the poses");
  }
  return r;
}

}  // namespace pipescan::align
