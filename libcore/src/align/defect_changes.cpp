// align-scans, step 7: the defects of both scans in a's frame, matched, and each change's
// thumbnail (align/stages.hpp, docs/align.md).
#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "align_util.hpp"
#include "pipescan/align/stages.hpp"
#include "pipescan/core/math.hpp"
#include "pipescan/map/heatmap.hpp"

namespace pipescan::align {

namespace {

// b's defects matched to a's of the same direction whose centres are within --match-distance-mm
// (new, grown, unchanged), then a's left over (gone); by centre chainage.
std::vector<DefectChange> match_defects(const map::DefectResult& da, const map::DefectResult& db, double R,
                                        const AlignOptions& o) {
  auto dist = [&](const map::Defect& x, const map::Defect& y) {
    double dc = std::fmod(std::abs(x.centre_clock_deg - y.centre_clock_deg), 360.0);
    dc = std::min(dc, 360 - dc);
    return std::hypot((x.centre_chainage_m - y.centre_chainage_m) * 1000, dc * kPi / 180 * R);
  };
  std::vector<int> a_used(da.defects.size(), 0);
  std::vector<DefectChange> list;
  for (size_t kb = 0; kb < db.defects.size(); ++kb) {
    const map::Defect& y = db.defects[kb];
    int best = -1;
    double bd = o.match_distance_mm;
    for (size_t k = 0; k < da.defects.size(); ++k) {
      const map::Defect& x = da.defects[k];
      if (a_used[k] || x.direction != y.direction) continue;
      const double d = dist(x, y);
      if (d <= bd) {
        bd = d;
        best = int(k);
      }
    }
    DefectChange c;
    c.b = int(kb);
    if (best < 0) {
      c.status = "new";
    } else {
      a_used[size_t(best)] = 1;
      c.a = best;
      const map::Defect& x = da.defects[size_t(best)];
      const bool grown = y.area_mm2 > x.area_mm2 * (1 + o.grow_area_pct / 100) || y.height_mm > x.height_mm + o.grow_height_mm;
      c.status = grown ? "grown" : "unchanged";
    }
    list.push_back(c);
  }
  for (size_t k = 0; k < da.defects.size(); ++k)
    if (!a_used[k]) list.push_back({"gone", int(k), -1});
  auto centre = [&](const DefectChange& c) {
    return (c.b >= 0 ? db.defects[size_t(c.b)] : da.defects[size_t(c.a)]).centre_chainage_m;
  };
  std::sort(list.begin(), list.end(),
            [&](const DefectChange& x, const DefectChange& y) { return centre(x) < centre(y); });
  return list;
}

// The smallest difference over the defect's cells (its scan's labels); infinite when none.
double min_difference(const map::Grid& ga, const Difference& d, const map::DefectResult& dr, const map::Defect& defect) {
  double mind = INFINITY;
  for (int i = 0; i < ga.rows(); ++i)
    for (int j = 0; j < ga.rays; ++j)
      if (dr.labels(i, j) == defect.id) {
        const int ii = i - d.first_row;
        if (ii >= 0 && ii < d.grid.rows() && std::isfinite(d.grid.deviation_mm(ii, j)))
          mind = std::min(mind, double(d.grid.deviation_mm(ii, j)));
      }
  return mind;
}

}  // namespace

DefectChanges defect_changes(const LoadedScans& s, const Difference& d, const AlignOptions& o) {
  const map::Grid& ga = s.grid_a;
  const Resampled& rb = d.b_on_a;
  map::Grid gbr = ga;  // b on a's cells
  gbr.radius_mm = rb.radius_mm;
  gbr.deviation_mm = rb.deviation_mm;
  gbr.confidence = rb.confidence;
  gbr.rgb = cv::Mat3b(ga.rows(), ga.rays, cv::Vec3b(128, 128, 128));
  gbr.stage = s.b.meta.stage;
  gbr.date = s.b.meta.date;
  map::DefectOptions dopt;
  dopt.min_confidence = o.min_confidence;
  DefectChanges r;
  r.a = map::detect_defects(ga, dopt);
  r.b = map::detect_defects(gbr, dopt);
  r.list = match_defects(r.a, r.b, ga.reference_radius_mm, o);
  for (DefectChange& c : r.list)
    c.min_difference_mm = min_difference(ga, d, c.b >= 0 ? r.b : r.a, r.defect(c));
  r.deviation_range_mm = std::max(1.0, map::auto_range_mm(ga));
  r.difference_range_mm = sheet_range_mm(d.total, o);
  return r;
}

cv::Mat3b change_thumbnail(const map::Grid& ga, const Difference& d, const DefectChanges& changes,
                           const map::Defect& defect, const AlignOptions& o) {
  const Resampled& rb = d.b_on_a;
  const map::Grid& diff = d.grid;
  const int hr = int(std::lround(150 / ga.step_mm)), hc = int(std::lround(40 / ga.clock_step_deg()));
  const int ci = int(std::lround((defect.centre_chainage_m - ga.chainage0_m) * 1000 / ga.step_mm));
  const int cj = int(std::lround(defect.centre_clock_deg / ga.clock_step_deg()));
  const int th = 2 * hc + 1, tw = 2 * hr + 1;
  cv::Mat3b img(th, 3 * tw + 4, cv::Vec3b(255, 255, 255));
  for (int p = 0; p < 3; ++p)
    for (int x = 0; x < tw; ++x)
      for (int y = 0; y < th; ++y) {
        const int i = ci - hr + x, j = ((cj - hc + y) % ga.rays + ga.rays) % ga.rays;
        float v = kNaN;
        double range = changes.deviation_range_mm, centre = 0;
        if (i >= 0 && i < ga.rows()) {
          if (p == 0) v = usable(ga, i, j, o.min_confidence) ? ga.deviation_mm(i, j) : kNaN;
          if (p == 1) v = rb.confidence(i, j) >= o.min_confidence ? rb.deviation_mm(i, j) : kNaN;
          if (p == 2) {
            const int ii = i - d.first_row;
            v = ii >= 0 && ii < diff.rows() ? diff.deviation_mm(ii, j) : kNaN;
            range = changes.difference_range_mm;
            centre = o.min_thickness_mm;
          }
        }
        const cv::Vec3b col = map::deviation_rgb(std::isfinite(v) ? float(v - centre) : kNaN, range);
        img(y, p * (tw + 2) + x) = cv::Vec3b(col[2], col[1], col[0]);
      }
  cv::Mat3b big;
  cv::resize(img, big, cv::Size(), 2, 2, cv::INTER_NEAREST);
  return big;
}

}  // namespace pipescan::align
