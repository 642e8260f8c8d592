// Defect detection on the unrolled wall grid (docs/defects.md): the thin detect_defects over its
// stages (defect_stages.hpp), the stages up to the defect regions, and the shared helpers.
#include "pipescan/map/defect_detection.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <numeric>
#include <set>
#include <opencv2/imgproc.hpp>

#include "defect_stages.hpp"
#include "pipescan/cli/harness.hpp"
#include "pipescan/core/error.hpp"

namespace pipescan::map {

namespace detail {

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
      // Insertion sort of the <= 5 values (std::sort here trips GCC 12's -Warray-bounds at -O2).
      for (int i = 1; i < n; ++i)
        for (int j = i; j > 0 && w[j] < w[j - 1]; --j) std::swap(w[j], w[j - 1]);
      const double med = n % 2 ? w[n / 2] : 0.5 * (w[n / 2 - 1] + w[n / 2]);
      if (std::abs(v - med) > std::max(k * sigma, fraction * std::abs(med))) out.push_back({r, c});
    }
  for (auto [r, c] : out) dev(r, c) = std::numeric_limits<float>::quiet_NaN();
  return out.size();
}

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

NoiseModel noise_model(const Grid& g, const cv::Mat1f& dev, const DefectOptions& o) {
  const int R = dev.rows, N = dev.cols;
  NoiseModel nm;
  nm.measured = cv::Mat1b(R, N, uchar(0));
  std::vector<double> vals;
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < N; ++c)
      if (std::isfinite(dev(r, c))) {
        nm.measured(r, c) = 1;
        vals.push_back(dev(r, c));
      }
  nm.measured_cells = vals.size();
  if (!vals.empty()) {
    const double med = median_of(vals);
    nm.sigma_mm = mad_sigma(vals, med);
  }
  nm.threshold_mm = std::max(o.k_sigma * nm.sigma_mm, o.floor_mm);
  nm.low_threshold_mm = o.grow_fraction * nm.threshold_mm;
  if (!(nm.threshold_mm > 0)) nm.threshold_mm = nm.low_threshold_mm = std::numeric_limits<double>::min();
  // Per clock angle (column): where the stereo depth is ill-conditioned (the ring at a shallow
  // angle to the image rows: lab-445's 15-45 deg sectors read a sigma of 0.23 mm where the
  // whole reads 0.17) the wall's noise is higher, and 5 global sigmas let sub-millimetre streaks
  // through. Each column's sigma is the MAD of its cells below the global threshold (the
  // defects left out), smoothed over the window, never below the global one. It decides only
  // which groups are defects (group_parts); their cells, and so their sizes, are the global threshold's.
  nm.clock_sigma_mm.assign(size_t(N), nm.sigma_mm);
  if (o.noise_model == "clock" && nm.sigma_mm > 0) {
    std::vector<double> raw(size_t(N), std::numeric_limits<double>::quiet_NaN()), col;
    for (int c = 0; c < N; ++c) {
      col.clear();
      for (int r = 0; r < R; ++r)
        if (nm.measured(r, c) && std::abs(dev(r, c)) < nm.threshold_mm) col.push_back(dev(r, c));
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
      if (n) nm.clock_sigma_mm[size_t(c)] = std::max(nm.sigma_mm, sum / n);
    }
  } else if (o.noise_model != "global" && o.noise_model != "clock") {
    throw UsageError("--noise-model: expected clock or global, got '" + o.noise_model + "'");
  }
  nm.seed_threshold_mm.resize(size_t(N));
  nm.max_threshold_mm = nm.threshold_mm;
  for (int c = 0; c < N; ++c) {
    nm.seed_threshold_mm[size_t(c)] = std::max(nm.threshold_mm, o.k_sigma * nm.clock_sigma_mm[size_t(c)]);
    nm.max_threshold_mm = std::max(nm.max_threshold_mm, nm.seed_threshold_mm[size_t(c)]);
  }
  return nm;
}

namespace {
// What the grid holds in an unmeasured area's cells: a dark plate's wrong radii, for the report.
void read_there(const Grid& g, const std::vector<Cell>& cells, UnmeasuredArea& a) {
  std::vector<float> dev, conf;
  for (const Cell& k : cells) {
    const float d = g.deviation_mm(k.r, k.c);
    if (!std::isfinite(d)) continue;
    dev.push_back(d);
    conf.push_back(g.confidence(k.r, k.c));
  }
  a.cells_with_data = int(dev.size());
  if (dev.empty()) return;
  auto median = [](std::vector<float>& v) {
    std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
    return double(v[v.size() / 2]);
  };
  a.read_min_mm = *std::min_element(dev.begin(), dev.end());
  a.read_max_mm = *std::max_element(dev.begin(), dev.end());
  a.read_median_mm = median(dev);
  a.confidence_median = median(conf);
}
}  // namespace

UnmeasuredAreas unmeasured_areas(const Grid& g, const cv::Mat1b& measured, const DefectOptions& o) {
  const int R = measured.rows, N = measured.cols;
  const double cell_mm2 = g.step_mm * g.arc_step_mm();
  UnmeasuredAreas out;
  out.listed_mask = cv::Mat1b(R, N, uchar(0));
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
    out.total_mm2 += a.area_mm2;
    if (a.area_mm2 < o.min_unmeasured_area_mm2) continue;
    for (const Cell& k : cs) out.listed_mask(k.r, k.c) = 1;
    a.extent = extent_of(g, cs);
    read_there(g, cs, a);
    out.listed_mm2 += a.area_mm2;
    out.listed.push_back(a);
  }
  std::sort(out.listed.begin(), out.listed.end(), [](const UnmeasuredArea& a, const UnmeasuredArea& b) {
    if (a.extent.chainage_start_m != b.extent.chainage_start_m) return a.extent.chainage_start_m < b.extent.chainage_start_m;
    return a.extent.clock_start_deg < b.extent.clock_start_deg;
  });
  for (size_t i = 0; i < out.listed.size(); ++i) out.listed[i].id = int(i + 1);
  return out;
}

// A ring half on a dark spot reads biased radii with a confidence that looks fine: no defect may
// start beside a listed unmeasured area.
cv::Mat1b edge_guard(const Grid& g, const cv::Mat1b& listed_mask, const DefectOptions& o) {
  if (!(o.edge_guard_mm > 0)) return cv::Mat1b(listed_mask.rows, listed_mask.cols, uchar(0));
  return dilate_wrapped(listed_mask, int(std::floor(o.edge_guard_mm / g.step_mm + 1e-9)),
                        int(std::floor(o.edge_guard_mm / g.arc_step_mm() + 1e-9)));
}

Parts hysteresis_parts(const cv::Mat1f& dev, const NoiseModel& nm, const cv::Mat1b& guard, int sign) {
  const int R = dev.rows, N = dev.cols;
  cv::Mat1b grow(R, N, uchar(0));
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < N; ++c)
      if (nm.measured(r, c) && sign * dev(r, c) >= nm.low_threshold_mm) grow(r, c) = 1;
  Parts p;
  p.count = label_wrapped(grow, p.labels);
  // Seeded by the global threshold: a part of a defect. Strong (the clock model's test, in
  // group_parts): seeded by its clock's threshold.
  p.seeded.assign(size_t(p.count) + 1, 0);
  p.strong.assign(size_t(p.count) + 1, 0);
  p.cells.assign(size_t(p.count) + 1, 0);
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < N; ++c)
      if (const int id = p.labels(r, c)) {
        ++p.cells[size_t(id)];
        if (guard(r, c)) continue;
        const double v = sign * dev(r, c);
        if (v >= nm.threshold_mm) p.seeded[size_t(id)] = 1;
        if (v >= nm.seed_threshold_mm[size_t(c)]) p.strong[size_t(id)] = 1;
      }
  return p;
}

namespace {

// One part's rows and columns, for the wave test.
struct PartShape {
  int row_min = std::numeric_limits<int>::max(), row_max = -1;
  std::vector<char> cols;
};

// How many of a group's parts lie one after another along the axis, each spanning at least half
// of the group's columns: a wrinkle's waves are crests side by side along the axis, each across
// the whole wrinkle; a weak plate's fragments (its noisy top cut by the growth threshold) lie
// anywhere and overlap along the axis. Two parts are "after one another" when the middle halves
// of their row spans do not overlap (touching ridges blur into each other's flanks). Scale-free:
// fractions of the parts' own spans.
int parts_along(const std::vector<const PartShape*>& shapes, int N) {
  std::vector<char> group(size_t(N), 0);
  for (const PartShape* s : shapes)
    for (int c = 0; c < N; ++c) group[size_t(c)] |= s->cols[size_t(c)];
  const long group_cols = std::count(group.begin(), group.end(), 1);
  std::vector<std::pair<double, double>> spans;  // middle half of each wide part's rows
  for (const PartShape* s : shapes) {
    if (2 * std::count(s->cols.begin(), s->cols.end(), 1) < group_cols) continue;
    const double lo = s->row_min, hi = s->row_max + 1.0, q = (hi - lo) / 4;
    spans.emplace_back(lo + q, hi - q);
  }
  std::sort(spans.begin(), spans.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
  int n = 0;
  double end = -std::numeric_limits<double>::infinity();
  for (const auto& [lo, hi] : spans)
    if (lo >= end) ++n, end = hi;  // the most disjoint spans: greedy by their ends
  return std::max(1, n);
}

}  // namespace

std::vector<Region> group_parts(const Grid& g, const Parts& p, int sign, const DefectOptions& o) {
  const int R = p.labels.rows, N = p.labels.cols;
  const double cell_mm2 = g.step_mm * g.arc_step_mm();
  const bool clock_model = o.noise_model == "clock";
  const cv::Mat1i& parts = p.labels;
  cv::Mat1b kept(R, N, uchar(0));
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < N; ++c)
      if (parts(r, c) && p.seeded[size_t(parts(r, c))]) kept(r, c) = 1;
  // Groups: the kept regions dilated by half the merge gap, the dilation wrapping round the seam.
  const int kr = int(std::floor(o.merge_gap_mm / (2 * g.step_mm) + 1e-9));
  const int kc = std::min(N, int(std::floor(o.merge_gap_mm / (2 * g.arc_step_mm()) + 1e-9)));
  cv::Mat1i groups;
  if (kr > 0 || kc > 0) {
    label_wrapped(dilate_wrapped(kept, kr, kc), groups);
  } else {
    label_wrapped(kept, groups);
  }
  // Clock model: a group of parts is a defect of its own only with a part of at least
  // min_area_mm2 seeded by its clock's threshold (a noisier sector's thresholds drop lone
  // streaks, and groups of fragments none of which would be a defect alone; not a wrinkle's
  // lower ridges or a joint's ends).
  auto large = [&](int r, int c) { return p.cells[size_t(parts(r, c))] * cell_mm2 >= o.min_area_mm2; };
  std::set<int> strong_groups;
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < N; ++c)
      if (kept(r, c) && p.strong[size_t(parts(r, c))] && large(r, c)) strong_groups.insert(groups(r, c));
  std::map<int, Region> by_group;
  std::map<int, std::set<int>> group_parts;
  std::map<int, PartShape> shapes;  // the large parts of kept groups
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < N; ++c)
      if (kept(r, c) && (!clock_model || strong_groups.count(groups(r, c)))) {
        by_group[groups(r, c)].cells.push_back({r, c});
        if (!large(r, c)) continue;
        group_parts[groups(r, c)].insert(parts(r, c));
        PartShape& sh = shapes[parts(r, c)];
        if (sh.cols.empty()) sh.cols.assign(size_t(N), 0);
        sh.row_min = std::min(sh.row_min, r);
        sh.row_max = std::max(sh.row_max, r);
        sh.cols[size_t(c)] = 1;
      }
  std::vector<Region> out;
  for (auto& [gid, f] : by_group) {
    f.d.cells = int(f.cells.size());
    f.d.area_mm2 = f.d.cells * cell_mm2;
    if (f.d.area_mm2 < o.min_area_mm2 || f.d.area_mm2 <= 0) continue;
    f.d.parts = std::max(1, int(group_parts[gid].size()));
    std::vector<const PartShape*> members;
    for (int id : group_parts[gid]) members.push_back(&shapes[id]);
    f.parts_along = members.empty() ? 1 : parts_along(members, N);
    f.d.direction = sign < 0 ? "inward" : "outward";
    f.d.peak_mm = sign;  // sign carrier until measured
    out.push_back(std::move(f));
  }
  return out;
}

void order_defects(std::vector<Region> found, DefectResult& res) {
  res.below_noise = size_t(std::count_if(found.begin(), found.end(), [](const Region& f) { return f.below_noise; }));
  found.erase(std::remove_if(found.begin(), found.end(), [](const Region& f) { return f.d.type.empty(); }), found.end());
  std::sort(found.begin(), found.end(), [](const Region& a, const Region& b) {
    if (a.d.extent.chainage_start_m != b.d.extent.chainage_start_m) return a.d.extent.chainage_start_m < b.d.extent.chainage_start_m;
    if (a.d.extent.clock_start_deg != b.d.extent.clock_start_deg) return a.d.extent.clock_start_deg < b.d.extent.clock_start_deg;
    return a.d.peak_mm < b.d.peak_mm;
  });
  for (size_t i = 0; i < found.size(); ++i) {
    found[i].d.id = int(i + 1);
    for (const Cell& k : found[i].cells) res.labels(k.r, k.c) = int(i + 1);
    res.defects.push_back(std::move(found[i].d));
  }
}

}  // namespace detail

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
  long minutes = std::lround(detail::wrap360(clock_deg) * 2.0) % 720;  // 12 h = 360 deg: 0.5 deg a minute
  long h = minutes / 60, m = minutes % 60;
  if (h == 0) h = 12;
  char buf[16];
  std::snprintf(buf, sizeof buf, "%ld:%02ld", h, m);
  return buf;
}

DefectResult detect_defects(const Grid& g, const DefectOptions& o) {
  using namespace detail;
  const int R = g.rows(), N = g.rays;
  if (N < 3 || R < 1) throw DataError("grid of at least 1 row and 3 rays, got " + std::to_string(R) + " x " + std::to_string(N));
  if (!(g.step_mm > 0) || !(g.reference_radius_mm > 0 || g.nominal_radius_mm > 0))
    throw DataError("grid with a positive row step and a reference or nominal radius");
  DefectResult res;
  res.deviation_mm = local_deviation(g, o);
  cv::Mat1f& dev = res.deviation_mm;
  if (o.spike_k > 0) res.rejected_cells = despike(dev, o.spike_k, o.spike_fraction);

  const NoiseModel noise = noise_model(g, dev, o);
  res.measured_cells = noise.measured_cells;
  res.unmeasured_cells = size_t(R) * size_t(N) - noise.measured_cells;
  res.noise_sigma_mm = noise.sigma_mm;
  res.threshold_mm = noise.threshold_mm;
  res.low_threshold_mm = noise.low_threshold_mm;
  res.max_threshold_mm = noise.max_threshold_mm;
  res.clock_sigma_mm = noise.clock_sigma_mm;
  res.labels = cv::Mat1i::zeros(R, N);

  UnmeasuredAreas um = unmeasured_areas(g, noise.measured, o);
  res.unmeasured = std::move(um.listed);
  res.unmeasured_listed_mm2 = um.listed_mm2;
  res.unmeasured_total_mm2 = um.total_mm2;
  const cv::Mat1b guard = edge_guard(g, um.listed_mask, o);

  std::vector<Region> found;
  for (int sign : {-1, +1}) {
    std::vector<Region> regions = group_parts(g, hysteresis_parts(dev, noise, guard, sign), sign, o);
    for (Region& f : regions) found.push_back(std::move(f));
  }
  cv::Mat1i owner(R, N, 0);
  for (size_t i = 0; i < found.size(); ++i)
    for (const Cell& k : found[i].cells) owner(k.r, k.c) = int(i + 1);
  const MeasureInputs in{g, dev, noise.measured, owner, noise.sigma_mm, noise.low_threshold_mm, o, noise.clock_sigma_mm};
  for (size_t i = 0; i < found.size(); ++i) measure_defect(in, int(i), found[i]);
  order_defects(std::move(found), res);
  return res;
}

}  // namespace pipescan::map
