// align-scans, steps 5-6: the difference map and its statistics (align/stages.hpp, docs/align.md).
#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "align_util.hpp"
#include "pipescan/align/stages.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/map/heatmap.hpp"

namespace pipescan::align {

Stats stats_of(std::vector<float> v, double spec) {
  Stats s;
  s.cells = long(v.size());
  if (v.empty()) return s;
  double sum = 0, sq = 0;
  long under = 0;
  for (float x : v) {
    sum += x;
    sq += double(x) * x;
    if (x < spec) ++under;
  }
  s.mean = sum / double(v.size());
  s.rms = std::sqrt(sq / double(v.size()));
  s.under_pct = 100.0 * double(under) / double(v.size());
  std::sort(v.begin(), v.end());
  s.min = v.front();
  s.max = v.back();
  s.p05 = v[size_t(0.05 * double(v.size() - 1))];
  s.median = v[v.size() / 2];
  return s;
}

double sheet_range_mm(const Stats& tot, const AlignOptions& o) {
  return o.range_mm > 0 ? o.range_mm : std::max(0.5, map::range_ceil(std::abs(tot.median - o.min_thickness_mm) * 2));
}

namespace {

// NaN-aware Gaussian (normalised convolution) of the difference, wrapping around the clock: each
// radius is a single ray's, a liner's thickness varies over centimetres. `all` := the smoothed
// values.
void smooth_difference(map::Grid& diff, const AlignOptions& o, std::vector<float>& all) {
  const double sr = o.smooth_sigma_mm / diff.step_mm, sc = o.smooth_sigma_mm / diff.arc_step_mm();
  const int pad = int(std::ceil(3 * sc)) + 1;
  cv::Mat1f v(diff.rows(), diff.rays, 0.f), m(diff.rows(), diff.rays, 0.f);
  for (int i = 0; i < diff.rows(); ++i)
    for (int j = 0; j < diff.rays; ++j)
      if (std::isfinite(diff.deviation_mm(i, j))) {
        v(i, j) = diff.deviation_mm(i, j);
        m(i, j) = 1;
      }
  auto blur = [&](const cv::Mat1f& x) {
    cv::Mat1f p, b;
    cv::copyMakeBorder(x, p, 0, 0, std::min(pad, diff.rays), std::min(pad, diff.rays), cv::BORDER_WRAP);
    cv::GaussianBlur(p, b, cv::Size(0, 0), std::max(sc, 1e-3), std::max(sr, 1e-3), cv::BORDER_CONSTANT);
    return cv::Mat1f(b.colRange(std::min(pad, diff.rays), std::min(pad, diff.rays) + diff.rays).clone());
  };
  const cv::Mat1f bv = blur(v), bm = blur(m);
  all.clear();
  for (int i = 0; i < diff.rows(); ++i)
    for (int j = 0; j < diff.rays; ++j)
      if (m(i, j) > 0 && bm(i, j) > 1e-6) {
        diff.deviation_mm(i, j) = bv(i, j) / bm(i, j);
        all.push_back(diff.deviation_mm(i, j));
      }
}

// The grid cropped to the rows with a compared cell; returns the first row kept.
int crop_to_compared(map::Grid& diff, const map::Grid& ga) {
  int r0 = 0, r1 = diff.rows() - 1;
  auto row_has = [&](int i) {
    for (int j = 0; j < diff.rays; ++j)
      if (std::isfinite(diff.deviation_mm(i, j))) return true;
    return false;
  };
  while (r0 < r1 && !row_has(r0)) ++r0;
  while (r1 > r0 && !row_has(r1)) --r1;
  const cv::Range keep(r0, r1 + 1);
  diff.radius_mm = diff.radius_mm.rowRange(keep).clone();
  diff.deviation_mm = diff.deviation_mm.rowRange(keep).clone();
  diff.confidence = diff.confidence.rowRange(keep).clone();
  diff.rgb = diff.rgb.rowRange(keep).clone();
  diff.chainage0_m = ga.chainage_m(r0);
  return r0;
}

}  // namespace

Difference difference_map(const map::Grid& ga, const map::Grid& gb, double roll_deg, const Refinement& windows,
                          const AlignOptions& o, const std::string& deployment_b) {
  Difference d;
  d.b_on_a = resample_onto(ga, gb, roll_deg, windows.applied ? &windows.field : nullptr);
  const Resampled& rb = d.b_on_a;
  map::Grid& diff = d.grid;
  diff = ga;  // a's geometry and metadata; deviation_mm := the difference
  diff.radius_mm = ga.radius_mm.clone();
  diff.deviation_mm = cv::Mat1f(ga.rows(), ga.rays, kNaN);
  diff.confidence = cv::Mat1f(ga.rows(), ga.rays, 0.f);
  diff.rgb = ga.rgb.clone();
  std::vector<float> all;
  for (int i = 0; i < ga.rows(); ++i)
    for (int j = 0; j < ga.rays; ++j) {
      if (!usable(ga, i, j, o.min_confidence) || !(rb.confidence(i, j) >= o.min_confidence) ||
          !std::isfinite(rb.radius_mm(i, j))) {
        diff.radius_mm(i, j) = kNaN;
        continue;
      }
      const float v = ga.radius_mm(i, j) - rb.radius_mm(i, j);
      diff.deviation_mm(i, j) = v;
      diff.confidence(i, j) = std::min(ga.confidence(i, j), rb.confidence(i, j));
      all.push_back(v);
    }
  if (all.empty()) throw DataError(deployment_b, "cells in common with scan a after alignment (none compared)");
  if (o.smooth_sigma_mm > 0) smooth_difference(diff, o, all);
  d.first_row = crop_to_compared(diff, ga);
  d.cell_mm2 = diff.step_mm * diff.arc_step_mm();
  d.total = stats_of(all, o.min_thickness_mm);
  return d;
}

Statistics statistics(const map::Grid& diff, const AlignOptions& o) {
  Statistics r;
  // Per whole metre of chainage.
  const long m0 = long(std::floor(diff.chainage_m(0))), m1 = long(std::floor(diff.chainage_m(diff.rows() - 1)));
  for (long m = m0; m <= m1; ++m) {
    std::vector<float> v;
    long possible = 0;
    for (int i = 0; i < diff.rows(); ++i) {
      const double ch = diff.chainage_m(i);
      if (ch < double(m) || ch >= double(m + 1)) continue;
      possible += diff.rays;
      for (int j = 0; j < diff.rays; ++j)
        if (std::isfinite(diff.deviation_mm(i, j))) v.push_back(diff.deviation_mm(i, j));
    }
    if (v.empty()) continue;
    MetreStats ms;
    ms.from_m = m;
    ms.stats = stats_of(v, o.min_thickness_mm);
    ms.coverage_pct = 100.0 * double(ms.stats.cells) / double(std::max(1L, possible));
    r.per_metre.push_back(ms);
  }
  // Per row over the clock (the report's plot along chainage).
  for (int i = 0; i < diff.rows(); ++i) {
    double sum = 0, mn = 1e30, mx = -1e30;
    int n = 0;
    for (int j = 0; j < diff.rays; ++j) {
      const float v = diff.deviation_mm(i, j);
      if (!std::isfinite(v)) continue;
      sum += v;
      mn = std::min(mn, double(v));
      mx = std::max(mx, double(v));
      ++n;
    }
    if (!n) continue;
    r.along.push_back({diff.chainage_m(i), n, sum / n, mn, mx});
  }
  return r;
}

}  // namespace pipescan::align
