// align-scans, step 6: thin spots, connected regions of the difference under the spec
// (align/stages.hpp, docs/align.md).
#include <algorithm>
#include <cstdint>
#include <cmath>
#include <opencv2/core.hpp>
#include <vector>

#include "pipescan/align/stages.hpp"
#include "pipescan/core/math.hpp"
#include "pipescan/map/defects.hpp"

namespace pipescan::align {

namespace {

// Clock span of a set of occupied columns: the complement of the largest empty circular gap.
void clock_span(const std::vector<char>& occ, int& first, int& count) {
  const int C = int(occ.size());
  int best_gap = 0, best_end = -1, run = 0;
  // two passes around the circle to catch a gap across the seam
  for (int k = 0; k < 2 * C; ++k) {
    if (!occ[size_t(k % C)]) {
      ++run;
      if (run > best_gap && run <= C) {
        best_gap = run;
        best_end = k % C;
      }
    } else {
      run = 0;
    }
  }
  if (best_gap == 0) {
    first = 0;
    count = C;
    return;
  }
  first = (best_end + 1) % C;
  count = C - best_gap;
}

// One labelled region's cells.
struct Region {
  int rmin = INT32_MAX, rmax = -1, cells = 0;
  double sum = 0, min = 1e30, sx = 0, sy = 0, sch = 0;
  std::vector<char> occ;
};

// The regions under the spec (8-neighbours, across 12 o'clock); index 0 unused.
std::vector<Region> regions_under_spec(const map::Grid& diff, const AlignOptions& o) {
  cv::Mat1b mask(diff.rows(), diff.rays, uint8_t(0));
  for (int i = 0; i < diff.rows(); ++i)
    for (int j = 0; j < diff.rays; ++j)
      if (std::isfinite(diff.deviation_mm(i, j)) && diff.deviation_mm(i, j) < o.min_thickness_mm) mask(i, j) = 1;
  cv::Mat1i labels;
  const int nl = map::label_wrapped(mask, labels);
  std::vector<Region> acc(size_t(nl) + 1);
  for (auto& a : acc) a.occ.assign(size_t(diff.rays), 0);
  for (int i = 0; i < diff.rows(); ++i)
    for (int j = 0; j < diff.rays; ++j) {
      const int l = labels(i, j);
      if (l <= 0) continue;
      Region& a = acc[size_t(l)];
      a.rmin = std::min(a.rmin, i);
      a.rmax = std::max(a.rmax, i);
      ++a.cells;
      const double v = diff.deviation_mm(i, j);
      a.sum += v;
      a.min = std::min(a.min, v);
      a.occ[size_t(j)] = 1;
      a.sx += std::sin(diff.clock_deg(j) * kPi / 180);
      a.sy += std::cos(diff.clock_deg(j) * kPi / 180);
      a.sch += diff.chainage_m(i);
    }
  return acc;
}

}  // namespace

std::vector<ThinSpot> thin_spots(const map::Grid& diff, const AlignOptions& o) {
  const double cell_mm2 = diff.step_mm * diff.arc_step_mm();
  std::vector<Region> acc = regions_under_spec(diff, o);
  std::vector<ThinSpot> spots;
  for (size_t l = 1; l < acc.size(); ++l) {
    Region& a = acc[l];
    ThinSpot s;
    int first = 0, count = 0;
    clock_span(a.occ, first, count);
    s.length_mm = (a.rmax - a.rmin + 1) * diff.step_mm;
    s.arc_mm = count * diff.arc_step_mm();
    if (s.length_mm < o.min_spot_mm || s.arc_mm < o.min_spot_mm) continue;
    s.ch0 = diff.chainage_m(a.rmin) - diff.step_mm / 2000;
    s.ch1 = diff.chainage_m(a.rmax) + diff.step_mm / 2000;
    s.clock0 = diff.clock_deg(first) - diff.clock_step_deg() / 2;
    s.clock1 = diff.clock_deg((first + count - 1) % diff.rays) + diff.clock_step_deg() / 2;
    s.clock0 = std::fmod(s.clock0 + 360, 360);
    s.clock1 = std::fmod(s.clock1 + 360, 360);
    s.cells = a.cells;
    s.area_mm2 = a.cells * cell_mm2;
    s.min_mm = a.min;
    s.mean_mm = a.sum / a.cells;
    s.centre_ch = a.sch / a.cells;
    s.centre_clock = std::fmod(std::atan2(a.sx, a.sy) * 180 / kPi + 360, 360);
    spots.push_back(s);
  }
  std::sort(spots.begin(), spots.end(), [](const ThinSpot& x, const ThinSpot& y) { return x.ch0 < y.ch0; });
  for (size_t k = 0; k < spots.size(); ++k) spots[k].id = int(k + 1);
  return spots;
}

}  // namespace pipescan::align
