#include "pipescan/map/grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <vector>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/csv.hpp"

namespace pipescan::map {

namespace {
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
// A ray's point lies ahead of its ring's centre by r tan(tilt) at most; beyond two radii the
// ring would be tilted more than 63 deg, which no profile can be.
constexpr double kMaxAxialRadii = 2.0;
// Grids beyond this many cells (about 15 GB) are refused rather than thrashing the machine.
constexpr double kMaxCells = 1e9;

struct Ring {
  double chainage_m = 0, fit_radius_mm = 0;
  long line = 0;
  bool seen = false;
};

struct Ray {
  int ray;
  double clock_deg;
  bool valid;
  double radius_mm, deviation_mm, confidence, axial_mm;
  uint8_t rgb[3];
  long line;
};

double median_of(std::vector<double> v) {
  if (v.empty()) return 0;
  const size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + long(h), v.end());
  double m = v[h];
  if (v.size() % 2 == 0) m = (m + *std::max_element(v.begin(), v.begin() + long(h))) / 2;
  return m;
}
}  // namespace

void GridOptions::register_options(cli::OptionSet& set) {
  set.add("step-mm", step_mm, "mm", "chainage spacing of the grid rows", 0.1, 1000.0);
  set.add("max-gap-mm", max_gap_mm, "mm",
          "rows between two measured rings are interpolated when the rings are at most this far apart (0: never)", 0.0,
          100000.0);
  set.add("reference", reference, "",
          "deviation reference: ring (each ring's robust circle), nominal (nominal radius), median (median ring radius)");
}

Grid load_grid(const std::string& deployment, const std::string& rings_dir, const GridOptions& options,
               const RingCallback& on_ring, const RingChainage& ring_chainage) {
  if (options.reference != "ring" && options.reference != "nominal" && options.reference != "median")
    throw UsageError("--reference: expected ring, nominal or median, got '" + options.reference + "'");
  if (!(options.step_mm > 0)) throw UsageError("--step-mm: expected > 0");
  const deploy::DeploymentMeta meta = deploy::Deployment::open(deployment).meta();

  Grid g;
  g.step_mm = options.step_mm;
  g.nominal_radius_mm = meta.nominal_diameter_mm / 2;
  g.direction = meta.direction < 0 ? -1 : 1;
  g.pipe_id = meta.pipe_id;
  g.date = meta.date;
  g.stage = meta.stage;

  // ---- rings.csv: one row per ring, small enough to hold (a few numbers per ring).
  const std::string rings_csv = rings_dir + "/rings.csv", prof_csv = rings_dir + "/profiles.csv";
  std::map<long, Ring> rings;
  std::vector<double> fit_radii, aheads;
  double ch_min = std::numeric_limits<double>::infinity(), ch_max = -ch_min, r_max = 0;
  {
    io::CsvReader r(rings_csv, {"frame", "t_s", "distance_m", "chainage_m", "centre_x_mm", "centre_y_mm",
                                "mean_radius_mm", "d_min_mm", "d_max_mm", "ovality_pct", "ovality_astm_pct",
                                "valid_rays", "pitch_deg", "yaw_deg", "ahead_mm", "d_mean_mm", "fit_radius_mm"});
    long last = std::numeric_limits<long>::min();
    while (r.next()) {
      const long frame = long(r.integer(0));
      if (frame <= last) r.fail(0, "frames strictly increasing, got " + std::to_string(frame) + " after " + std::to_string(last));
      last = frame;
      Ring ring;
      ring.chainage_m = r.number(3);
      if (ring_chainage) {
        ring.chainage_m = ring_chainage(frame, r.number(1), r.number(14), ring.chainage_m);
        if (!std::isfinite(ring.chainage_m)) r.fail(3, "a finite chainage from the pose source");
      }
      ring.fit_radius_mm = r.number(16);
      ring.line = r.line();
      if (!(ring.fit_radius_mm > 0)) r.fail(16, "a fit radius > 0");
      rings[frame] = ring;
      fit_radii.push_back(ring.fit_radius_mm);
      aheads.push_back(r.number(14));
      ch_min = std::min(ch_min, ring.chainage_m);
      ch_max = std::max(ch_max, ring.chainage_m);
      r_max = std::max(r_max, ring.fit_radius_mm);
    }
    if (rings.empty()) throw DataError(rings_csv, "at least one ring");
  }
  g.reference_radius_mm = median_of(fit_radii);
  g.ahead_mm = median_of(aheads);
  for (const auto& [frame, ring] : rings) g.ring_chainage_mm.push_back(1000 * ring.chainage_m);
  std::sort(g.ring_chainage_mm.begin(), g.ring_chainage_mm.end());
  {
    // Rings taken standing still (same chainage) say nothing of the spacing while moving.
    std::vector<double> steps;
    const Ring* prev = nullptr;
    for (const auto& [frame, ring] : rings) {
      if (prev && std::abs(ring.chainage_m - prev->chainage_m) > 1e-4) steps.push_back(1000 * std::abs(ring.chainage_m - prev->chainage_m));
      prev = &ring;
    }
    g.ring_spacing_mm = median_of(steps);
  }
  const double ref_mm = options.reference == "nominal" ? g.nominal_radius_mm : g.reference_radius_mm;

  // ---- grid extent: rows at whole multiples of step_mm (so scans of one pipe share rows), over
  // the rings' chainage range padded by the largest axial offset a ray can have; cropped to
  // the measured rows at the end.
  const double pad_mm = kMaxAxialRadii * r_max;
  const long row_lo = long(std::floor((ch_min * 1000 - pad_mm) / g.step_mm));
  const long row_hi = long(std::ceil((ch_max * 1000 + pad_mm) / g.step_mm));
  const long nrows = row_hi - row_lo + 1;

  // ---- profiles.csv, streamed ring by ring into running confidence-weighted means:
  // radius_mm / deviation_mm / rgb hold the means, `weight` the sum of confidences so far and
  // `confidence` the number of rays (turned into their mean confidence at the end).
  io::CsvReader p(prof_csv, {"frame", "ray", "clock_deg", "radius_mm", "deviation_mm", "confidence", "axial_mm"});
  const int c_red = p.column_index("red"), c_green = p.column_index("green"), c_blue = p.column_index("blue");
  const bool has_rgb = c_red >= 0 && c_green >= 0 && c_blue >= 0;
  cv::Mat1f weight;
  int N = 0;
  std::vector<Ray> first_ring;  // held until the first ring ends: it gives the ray count
  long cur_frame = std::numeric_limits<long>::min(), cur_line = 0;
  const Ring* cur_ring = nullptr;
  int expect_ray = 0;
  size_t rings_used = 0, rays_valid = 0;
  std::vector<double> ring_radius, ring_conf;  // the current ring's rays, for on_ring
  log::Progress progress("grid", rings.size(), "rings");

  auto allocate = [&]() {
    if (double(nrows) * N > kMaxCells)
      throw DataError(rings_csv, "a chainage range that fits a grid (" + std::to_string(nrows) + " rows x " +
                                     std::to_string(N) + " rays at " + io::format_double(g.step_mm) +
                                     " mm is too large; raise --step-mm)");
    g.rays = N;
    g.radius_mm.create(int(nrows), N);
    g.radius_mm = kNaN;
    g.deviation_mm.create(int(nrows), N);
    g.deviation_mm = kNaN;
    g.confidence.create(int(nrows), N);
    g.confidence = 0.f;
    g.rgb.create(int(nrows), N);
    g.rgb = cv::Vec3b(128, 128, 128);
    weight.create(int(nrows), N);
    weight = 0.f;
  };
  auto add = [&](const Ray& y) {
    if (!y.valid || !(y.confidence > 0)) return;
    const double ch_mm = cur_ring->chainage_m * 1000 + g.direction * y.axial_mm;
    const long row = std::lround(ch_mm / g.step_mm) - row_lo;
    if (row < 0 || row >= nrows) return;  // cannot happen: |axial| is checked against the padding
    const int i = int(row), j = y.ray;
    float& W = weight(i, j);
    float& n = g.confidence(i, j);
    const float w = float(y.confidence);
    const double dev = options.reference == "ring" ? y.deviation_mm : y.radius_mm - ref_mm;
    if (n == 0) {
      g.radius_mm(i, j) = float(y.radius_mm);
      g.deviation_mm(i, j) = float(dev);
      g.rgb(i, j) = cv::Vec3b(y.rgb[0], y.rgb[1], y.rgb[2]);
    } else {
      // Running means: no large sums to lose precision in, however many passes see the cell.
      const float f = w / (W + w);
      g.radius_mm(i, j) += f * (float(y.radius_mm) - g.radius_mm(i, j));
      g.deviation_mm(i, j) += f * (float(dev) - g.deviation_mm(i, j));
      cv::Vec3b& c = g.rgb(i, j);
      for (int k = 0; k < 3; ++k) c[k] = cv::saturate_cast<uint8_t>(c[k] + f * (float(y.rgb[k]) - c[k]));
    }
    W += w;
    n += 1;
    ++rays_valid;
  };
  auto end_ring = [&]() {
    if (!cur_ring) return;
    if (on_ring) {
      on_ring(cur_frame, cur_ring->chainage_m, ring_radius, ring_conf);
      ring_radius.clear();
      ring_conf.clear();
    }
    if (N == 0) {
      N = expect_ray;
      if (N < 2) throw DataError(prof_csv, cur_line, "at least 2 rays per ring, got " + std::to_string(N));
      // The first ring's clock angles, checked now that N is known (later rings row by row).
      for (const Ray& y : first_ring)
        if (std::abs(y.clock_deg - 360.0 * y.ray / N) > 0.01)
          throw DataError(prof_csv, y.line, "clock_deg",
                          "360 ray / " + std::to_string(N) + " = " + io::format_fixed(360.0 * y.ray / N, 3) +
                              " (ray " + std::to_string(y.ray) + " of " + std::to_string(N) + "), got " +
                              io::format_double(y.clock_deg));
      allocate();
      for (const Ray& y : first_ring) add(y);
      first_ring.clear();
      first_ring.shrink_to_fit();
    } else if (expect_ray != N) {
      throw DataError(prof_csv, cur_line, "frame " + std::to_string(cur_frame) + ": " + std::to_string(N) +
                                              " rays (as the first ring), got " + std::to_string(expect_ray));
    }
    ++rings_used;
    progress.tick();
  };

  while (p.next()) {
    const long frame = long(p.integer(0));
    if (frame != cur_frame) {
      if (frame < cur_frame)
        p.fail(0, "rows grouped by increasing frame, got " + std::to_string(frame) + " after " + std::to_string(cur_frame));
      end_ring();
      auto it = rings.find(frame);
      if (it == rings.end()) p.fail(0, "a frame listed in " + rings_csv + ", got " + std::to_string(frame));
      cur_ring = &it->second;
      it->second.seen = true;
      cur_frame = frame;
      expect_ray = 0;
    }
    cur_line = p.line();
    Ray y;
    y.line = p.line();
    const long long ray = p.integer(1);
    if (ray != expect_ray)
      p.fail(1, "rays 0, 1, 2, ... in order within frame " + std::to_string(frame) + ": expected " +
                    std::to_string(expect_ray) + ", got " + std::to_string(ray));
    if (N > 0 && ray >= N)
      p.fail(1, std::to_string(N) + " rays per ring (as the first ring), got ray " + std::to_string(ray));
    y.ray = int(ray);
    ++expect_ray;
    y.clock_deg = p.number(2);
    y.valid = !p.empty_cell(3);
    if (!p.empty_cell(4) && !y.valid) p.fail(4, "an empty deviation_mm for an invalid ray (empty radius_mm)");
    y.radius_mm = y.valid ? p.number(3) : 0;
    if (y.valid && p.empty_cell(4)) p.fail(4, "a deviation_mm beside radius_mm");
    y.deviation_mm = y.valid ? p.number(4) : 0;
    if (y.valid && !(y.radius_mm > 0)) p.fail(3, "a radius > 0");
    y.confidence = p.number(5);
    if (y.confidence < 0 || y.confidence > 1) p.fail(5, "a confidence in [0, 1], got " + io::format_double(y.confidence));
    y.axial_mm = y.valid ? p.number(6) : 0;
    if (y.valid && std::abs(y.axial_mm) > kMaxAxialRadii * cur_ring->fit_radius_mm)
      p.fail(6, "an axial offset within 2 ring radii (" + io::format_fixed(kMaxAxialRadii * cur_ring->fit_radius_mm, 1) +
                    " mm), got " + io::format_double(y.axial_mm));
    if (on_ring) {
      ring_radius.push_back(y.valid ? y.radius_mm : std::numeric_limits<double>::quiet_NaN());
      ring_conf.push_back(y.confidence);
    }
    for (int k = 0; k < 3; ++k) {
      y.rgb[k] = 128;
      if (!has_rgb) continue;
      const int col = k == 0 ? c_red : k == 1 ? c_green : c_blue;
      const long long v = p.integer(size_t(col));
      if (v < 0 || v > 255) p.fail(size_t(col), "a colour 0..255, got " + std::to_string(v));
      y.rgb[k] = uint8_t(v);
    }
    if (N == 0) {
      first_ring.push_back(y);
    } else {
      // Ray j sits at 360 j / N: a file from another ray count or order is refused.
      if (std::abs(y.clock_deg - 360.0 * y.ray / N) > 0.01)
        p.fail(2, "clock_deg 360 ray / " + std::to_string(N) + " = " + io::format_fixed(360.0 * y.ray / N, 3) +
                      ", got " + io::format_double(y.clock_deg));
      add(y);
    }
  }
  if (!cur_ring) throw DataError(prof_csv, "at least one ring of rays");
  end_ring();
  progress.finish();
  if (rays_valid == 0) throw DataError(prof_csv, "at least one valid ray (non-empty radius_mm, confidence > 0)");
  if (on_ring)
    for (const auto& [frame, ring] : rings)
      if (!ring.seen) throw DataError(prof_csv, p.line(), "the rays of every ring of rings.csv; frame " + std::to_string(frame) + " has none");

  // ---- per-cell mean confidence; the measured mask.
  cv::Mat1b measured(g.confidence.size(), uint8_t(0));
  for (int i = 0; i < g.confidence.rows; ++i) {
    float* c = g.confidence[i];
    const float* W = weight[i];
    uint8_t* m = measured[i];
    for (int j = 0; j < N; ++j)
      if (c[j] > 0) {
        c[j] = W[j] / c[j];
        m[j] = 1;
      }
  }
  weight.release();

  // ---- fill: per column, rows between two measured cells at most max_gap_mm apart.
  const long max_gap_rows = long(std::floor(options.max_gap_mm / g.step_mm + 1e-9));
  long filled = 0;
  if (max_gap_rows >= 2) {
    std::vector<int> prev(size_t(N), -1);
    for (int i = 0; i < g.confidence.rows; ++i) {
      const uint8_t* m = measured[i];
      for (int j = 0; j < N; ++j) {
        if (!m[j]) continue;
        const int p0 = prev[size_t(j)];
        prev[size_t(j)] = i;
        if (p0 < 0 || i - p0 < 2 || i - p0 > max_gap_rows) continue;
        const float r0 = g.radius_mm(p0, j), r1 = g.radius_mm(i, j);
        const float d0 = g.deviation_mm(p0, j), d1 = g.deviation_mm(i, j);
        const float c0 = g.confidence(p0, j), c1 = g.confidence(i, j);
        const cv::Vec3b k0 = g.rgb(p0, j), k1 = g.rgb(i, j);
        for (int k = p0 + 1; k < i; ++k) {
          const float f = float(k - p0) / float(i - p0);
          g.radius_mm(k, j) = r0 + f * (r1 - r0);
          g.deviation_mm(k, j) = d0 + f * (d1 - d0);
          // An interpolated cell is only as trustworthy as its worse end: a low-confidence ray's
          // wrong radius (a dark or grazing spot) must not reach confident cells.
          g.confidence(k, j) = std::min(c0, c1);
          cv::Vec3b& c = g.rgb(k, j);
          for (int q = 0; q < 3; ++q) c[q] = cv::saturate_cast<uint8_t>(k0[q] + f * (float(k1[q]) - k0[q]));
          ++filled;
        }
      }
    }
  }

  // ---- crop to the measured rows (a view: the padding rows are a few hundred at most).
  int first = -1, last = -1;
  for (int i = 0; i < measured.rows && first < 0; ++i)
    if (cv::countNonZero(measured.row(i))) first = i;
  for (int i = measured.rows - 1; i >= 0 && last < 0; --i)
    if (cv::countNonZero(measured.row(i))) last = i;
  const cv::Range keep(first, last + 1);
  g.radius_mm = g.radius_mm.rowRange(keep);
  g.deviation_mm = g.deviation_mm.rowRange(keep);
  g.confidence = g.confidence.rowRange(keep);
  g.rgb = g.rgb.rowRange(keep);
  g.binned = measured.rowRange(keep);
  g.chainage0_m = double(row_lo + first) * g.step_mm / 1000.0;
  g.rings = long(rings_used);
  g.cells_measured = long(cv::countNonZero(measured.rowRange(keep)));
  g.cells_interpolated = filled;
  g.rays_used = long(rays_valid);
  log::info("grid: " + std::to_string(g.rows()) + " rows x " + std::to_string(N) + " rays over chainage " +
            io::format_fixed(g.chainage_m(0), 3) + " .. " + io::format_fixed(g.chainage_m(g.rows() - 1), 3) + " m; " +
            std::to_string(g.cells_measured) + " cells measured, " + std::to_string(filled) + " interpolated, from " +
            std::to_string(rings_used) + " rings");
  return g;
}

}  // namespace pipescan::map
