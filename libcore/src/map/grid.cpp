// The unrolled wall grid from raycast's rings (docs/heatmap.md): stream_grid over its stages:
// read_rings (rings.csv) -> grid_rows (the extent) -> ProfileBinner (profiles.csv streamed into
// a window of rows) -> mean_confidence -> FillStage (grid_stages.hpp) -> a row sink, with the
// measured rows' extent for the crop; load_grid's sink keeps every row.
#include "pipescan/map/grid.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <vector>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/csv.hpp"
#include "grid_stages.hpp"

namespace pipescan::map {

namespace {
// A ray's point lies ahead of its ring's centre by r tan(tilt) at most; beyond two radii the
// ring would be tilted more than 63 deg, which no profile can be.
constexpr double kMaxAxialRadii = 2.0;
// Grids beyond this many cells (about 15 GB) are refused rather than thrashing the machine.
constexpr double kMaxCells = 1e9;
// A ring misses a cell when a run of at least this many of its rays is missing (no radius, or
// confidence 0) while it has kMinRingValid of its rays: the camera's shadow behind a protrusion
// (the wall's laser line hidden by its top), not a dropped frame (no ray at all: interpolated
// across as before) or a lone ray lost to noise.
constexpr int kMinMissedRun = 3;
constexpr double kMinRingValid = 0.25;

struct Ring {
  double chainage_m = 0, fit_radius_mm = 0;
  long line = 0;
  long index = 0;  // position in rings.csv (frame order)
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

// ---- rings.csv: one row per ring, small enough to hold (a few numbers per ring).
struct RingTable {
  std::map<long, Ring> rings;  // by frame
  std::vector<double> fit_radii, aheads;
  double ch_min = std::numeric_limits<double>::infinity(), ch_max = -ch_min, r_max = 0;
};
RingTable read_rings(const std::string& rings_csv, const RingChainage& ring_chainage) {
  RingTable t;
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
    ring.index = long(t.rings.size());
    if (!(ring.fit_radius_mm > 0)) r.fail(16, "a fit radius > 0");
    t.rings[frame] = ring;
    t.fit_radii.push_back(ring.fit_radius_mm);
    t.aheads.push_back(r.number(14));
    t.ch_min = std::min(t.ch_min, ring.chainage_m);
    t.ch_max = std::max(t.ch_max, ring.chainage_m);
    t.r_max = std::max(t.r_max, ring.fit_radius_mm);
  }
  if (t.rings.empty()) throw DataError(rings_csv, "at least one ring");
  return t;
}

// The rings' statistics the grid keeps: reference radius, distance ahead, chainages, spacing.
void ring_statistics(const RingTable& t, Grid& g) {
  g.reference_radius_mm = median_of(t.fit_radii);
  g.ahead_mm = median_of(t.aheads);
  for (const auto& [frame, ring] : t.rings) g.ring_chainage_mm.push_back(1000 * ring.chainage_m);
  std::sort(g.ring_chainage_mm.begin(), g.ring_chainage_mm.end());
  // Rings taken standing still (same chainage) say nothing of the spacing while moving.
  std::vector<double> steps;
  const Ring* prev = nullptr;
  for (const auto& [frame, ring] : t.rings) {
    if (prev && std::abs(ring.chainage_m - prev->chainage_m) > 1e-4) steps.push_back(1000 * std::abs(ring.chainage_m - prev->chainage_m));
    prev = &ring;
  }
  g.ring_spacing_mm = median_of(steps);
}

// ---- grid extent: rows at whole multiples of step_mm (so scans of one pipe share rows), over
// the rings' chainage range padded by the largest axial offset a ray can have; cropped to
// the measured rows at the end.
struct RowRange {
  long row_lo = 0;  // grid row 0 is chainage row_lo x step_mm
  long nrows = 0;
};
RowRange grid_rows(const RingTable& t, double step_mm) {
  const double pad_mm = kMaxAxialRadii * t.r_max;
  RowRange rr;
  rr.row_lo = long(std::floor((t.ch_min * 1000 - pad_mm) / step_mm));
  const long row_hi = long(std::ceil((t.ch_max * 1000 + pad_mm) / step_mm));
  rr.nrows = row_hi - rr.row_lo + 1;
  return rr;
}

// ---- which rows each ring can reach (its chainage +- the largest axial offset a ray may have,
// a row's margin), and from them, after each ring, the rows no later ring can reach: rings in
// frame order, rows handed on in increasing order when the rings' chainage increases over the
// run, else decreasing.
struct RingReach {
  int order = 1;
  std::vector<long> bound;  // after ring k (k + 1 entries): rows before bound[k + 1] in order are final
};
RingReach ring_reach(const RingTable& t, const RowRange& rows, double step_mm) {
  RingReach r;
  std::vector<long> lo, hi;
  for (const auto& [frame, ring] : t.rings) {
    const double pad_mm = kMaxAxialRadii * ring.fit_radius_mm;
    lo.push_back(std::lround((ring.chainage_m * 1000 - pad_mm) / step_mm) - rows.row_lo - 1);
    hi.push_back(std::lround((ring.chainage_m * 1000 + pad_mm) / step_mm) - rows.row_lo + 1);
  }
  r.order = t.rings.rbegin()->second.chainage_m < t.rings.begin()->second.chainage_m ? -1 : 1;
  const size_t n = lo.size();
  r.bound.assign(n + 1, r.order > 0 ? rows.nrows : -1);
  for (size_t k = n; k-- > 0;)
    r.bound[k] = r.order > 0 ? std::min(r.bound[k + 1], lo[k]) : std::max(r.bound[k + 1], hi[k]);
  return r;
}

// ---- profiles.csv, streamed ring by ring into running confidence-weighted means in the rows
// of a window (grid_stages.hpp): radius / deviation / rgb hold the means, `weight` the sum of
// confidences so far and `confidence` the number of rays (turned into their mean confidence by
// mean_confidence). Rows no later ring can reach go on to the fill and then to the sink.
class ProfileBinner {
 public:
  ProfileBinner(Grid& g, const GridOptions& options, RingTable& rings, const RowRange& rows, std::string rings_csv,
                std::string prof_csv, const RingCallback& on_ring, GridRowSink& sink)
      : g_(g), options_(options), rings_(rings.rings), rows_(rows), rings_csv_(std::move(rings_csv)),
        prof_csv_(std::move(prof_csv)), on_ring_(on_ring),
        ref_mm_(options.reference == "nominal" ? g.nominal_radius_mm : g.reference_radius_mm),
        reach_(ring_reach(rings, rows, g.step_mm)), sink_(sink) {}

  // Reads every row; throws DataError naming the file and line for malformed input.
  void run();

  size_t rings_used = 0, rays_valid = 0;
  long filled = 0, occluded = 0;
  long first_measured = -1, last_measured = -1, cells_measured = 0;

 private:
  Ray read_ray(io::CsvReader& p, long frame);
  void allocate();
  void add(const Ray& y);
  void end_ring();
  void mark_missed();
  void finish_row(detail::RowPtr r);

  Grid& g_;
  const GridOptions& options_;
  std::map<long, Ring>& rings_;
  RowRange rows_;
  std::string rings_csv_, prof_csv_;
  const RingCallback& on_ring_;
  double ref_mm_;
  int c_red_ = -1, c_green_ = -1, c_blue_ = -1;
  bool has_rgb_ = false;
  int rays_ = 0;  // rays per ring: 0 until the first ring ends
  std::vector<Ray> first_ring_;  // held until the first ring ends: it gives the ray count
  long cur_frame_ = std::numeric_limits<long>::min(), cur_line_ = 0;
  const Ring* cur_ring_ = nullptr;
  int expect_ray_ = 0;
  std::vector<double> ring_radius_, ring_conf_;  // the current ring's rays, for on_ring
  std::vector<double> ring_axial_;               // the current ring's axial offsets, NaN for a missing ray
  std::unique_ptr<log::Progress> progress_;
  RingReach reach_;
  GridRowSink& sink_;
  detail::RowPool pool_;
  detail::RowWindow window_;
  std::unique_ptr<detail::FillStage> fill_;
  std::function<void(detail::RowPtr)> to_fill_;
};

void ProfileBinner::run() {
  io::CsvReader p(prof_csv_, {"frame", "ray", "clock_deg", "radius_mm", "deviation_mm", "confidence", "axial_mm"});
  c_red_ = p.column_index("red"), c_green_ = p.column_index("green"), c_blue_ = p.column_index("blue");
  has_rgb_ = c_red_ >= 0 && c_green_ >= 0 && c_blue_ >= 0;
  progress_ = std::make_unique<log::Progress>("grid", rings_.size(), "rings");
  while (p.next()) {
    const long frame = long(p.integer(0));
    if (frame != cur_frame_) {
      if (frame < cur_frame_)
        p.fail(0, "rows grouped by increasing frame, got " + std::to_string(frame) + " after " + std::to_string(cur_frame_));
      end_ring();
      auto it = rings_.find(frame);
      if (it == rings_.end()) p.fail(0, "a frame listed in " + rings_csv_ + ", got " + std::to_string(frame));
      cur_ring_ = &it->second;
      it->second.seen = true;
      cur_frame_ = frame;
      expect_ray_ = 0;
    }
    cur_line_ = p.line();
    const Ray y = read_ray(p, frame);
    if (rays_ == 0) {
      first_ring_.push_back(y);
    } else {
      add(y);
    }
  }
  if (!cur_ring_) throw DataError(prof_csv_, "at least one ring of rays");
  end_ring();
  window_.release_all(to_fill_);
  fill_->flush();
  filled = fill_->filled, occluded = fill_->occluded;
  progress_->finish();
  if (rays_valid == 0) throw DataError(prof_csv_, "at least one valid ray (non-empty radius_mm, confidence > 0)");
  if (on_ring_)
    for (const auto& [frame, ring] : rings_)
      if (!ring.seen) throw DataError(prof_csv_, p.line(), "the rays of every ring of rings.csv; frame " + std::to_string(frame) + " has none");
}

// One row of profiles.csv, checked against the current ring (and the ray count once known).
Ray ProfileBinner::read_ray(io::CsvReader& p, long frame) {
  Ray y;
  y.line = p.line();
  const long long ray = p.integer(1);
  if (ray != expect_ray_)
    p.fail(1, "rays 0, 1, 2, ... in order within frame " + std::to_string(frame) + ": expected " +
                  std::to_string(expect_ray_) + ", got " + std::to_string(ray));
  if (rays_ > 0 && ray >= rays_)
    p.fail(1, std::to_string(rays_) + " rays per ring (as the first ring), got ray " + std::to_string(ray));
  y.ray = int(ray);
  ++expect_ray_;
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
  if (y.valid && std::abs(y.axial_mm) > kMaxAxialRadii * cur_ring_->fit_radius_mm)
    p.fail(6, "an axial offset within 2 ring radii (" + io::format_fixed(kMaxAxialRadii * cur_ring_->fit_radius_mm, 1) +
                  " mm), got " + io::format_double(y.axial_mm));
  if (on_ring_) {
    ring_radius_.push_back(y.valid ? y.radius_mm : std::numeric_limits<double>::quiet_NaN());
    ring_conf_.push_back(y.confidence);
  }
  ring_axial_.push_back(y.valid && y.confidence > 0 ? y.axial_mm : std::numeric_limits<double>::quiet_NaN());
  for (int k = 0; k < 3; ++k) {
    y.rgb[k] = 128;
    if (!has_rgb_) continue;
    const int col = k == 0 ? c_red_ : k == 1 ? c_green_ : c_blue_;
    const long long v = p.integer(size_t(col));
    if (v < 0 || v > 255) p.fail(size_t(col), "a colour 0..255, got " + std::to_string(v));
    y.rgb[k] = uint8_t(v);
  }
  // Ray j of N sits at 360 j / N: a file from another ray count or order is refused (the first ring's
  // rays when it ends, in end_ring).
  if (rays_ > 0 && std::abs(y.clock_deg - 360.0 * y.ray / rays_) > 0.01)
    p.fail(2, "clock_deg 360 ray / " + std::to_string(rays_) + " = " + io::format_fixed(360.0 * y.ray / rays_, 3) +
                  ", got " + io::format_double(y.clock_deg));
  return y;
}

void ProfileBinner::allocate() {
  const long nrows = rows_.nrows;
  if (double(nrows) * rays_ > kMaxCells)
    throw DataError(rings_csv_, "a chainage range that fits a grid (" + std::to_string(nrows) + " rows x " +
                                    std::to_string(rays_) + " rays at " + io::format_double(g_.step_mm) +
                                    " mm is too large; raise --step-mm)");
  g_.rays = rays_;
  pool_ = detail::RowPool(rays_);
  window_.init(&pool_, nrows, reach_.order);
  const long max_gap_rows = long(std::floor(options_.max_gap_mm / g_.step_mm + 1e-9));
  fill_ = std::make_unique<detail::FillStage>(rays_, max_gap_rows, reach_.order,
                                              [this](detail::RowPtr r) { finish_row(std::move(r)); });
  to_fill_ = [this](detail::RowPtr r) {
    detail::mean_confidence(*r);
    fill_->push(std::move(r));
  };
  sink_.begin(g_, nrows);
}

// A row no ring or fill changes any more: counted, handed to the sink, its storage reused.
void ProfileBinner::finish_row(detail::RowPtr r) {
  const long n = long(std::count(r->binned.begin(), r->binned.end(), uint8_t(1)));
  if (n > 0) {
    if (first_measured < 0 || r->row < first_measured) first_measured = r->row;
    last_measured = std::max(last_measured, r->row);
    cells_measured += n;
  }
  sink_.row(r->row, {r->radius.data(), r->deviation.data(), r->confidence.data(), r->rgb.data(), r->binned.data(),
                     r->occluded.data()});
  pool_.give(std::move(r));
}

// The current ring's runs of missing rays (kMinMissedRun or more, round the seam), each marked
// at the row its rays would have fallen in: the ring's chainage plus the axial offset
// interpolated between the valid rays either side of the run (a tilted ring's offset is smooth
// in clock). fill_gaps does not fill across such a mark.
void ProfileBinner::mark_missed() {
  const int N = int(ring_axial_.size());
  if (N != rays_ || N == 0) return;
  int valid = 0;
  for (double a : ring_axial_) valid += std::isfinite(a);
  if (valid < kMinRingValid * N) return;
  int start = 0;  // a valid ray: runs are walked from it, so none wraps unseen
  while (!std::isfinite(ring_axial_[size_t(start)])) ++start;
  for (int k = 1; k <= N; ++k) {
    const int j = (start + k) % N;
    if (std::isfinite(ring_axial_[size_t(j)])) continue;
    int len = 0;
    while (!std::isfinite(ring_axial_[size_t((j + len) % N)])) ++len;
    if (len >= kMinMissedRun) {
      const double a0 = ring_axial_[size_t((j + N - 1) % N)], a1 = ring_axial_[size_t((j + len) % N)];
      for (int q = 0; q < len; ++q) {
        const double axial = a0 + (a1 - a0) * (q + 1) / (len + 1);
        const long row = std::lround((cur_ring_->chainage_m * 1000 + g_.direction * axial) / g_.step_mm) - rows_.row_lo;
        if (row >= 0 && row < rows_.nrows) window_.at(row).missed[size_t((j + q) % N)] = 1;
      }
    }
    k += len - 1;
  }
}

void ProfileBinner::add(const Ray& y) {
  Grid& g = g_;
  if (!y.valid || !(y.confidence > 0)) return;
  const double ch_mm = cur_ring_->chainage_m * 1000 + g.direction * y.axial_mm;
  const long row = std::lround(ch_mm / g.step_mm) - rows_.row_lo;
  if (row < 0 || row >= rows_.nrows) return;  // cannot happen: |axial| is checked against the padding
  detail::CellRow& cells = window_.at(row);
  const size_t j = size_t(y.ray);
  float& W = cells.weight[j];
  float& n = cells.confidence[j];
  const float w = float(y.confidence);
  const double dev = options_.reference == "ring" ? y.deviation_mm : y.radius_mm - ref_mm_;
  if (n == 0) {
    cells.radius[j] = float(y.radius_mm);
    cells.deviation[j] = float(dev);
    cells.rgb[j] = cv::Vec3b(y.rgb[0], y.rgb[1], y.rgb[2]);
  } else {
    // Running means: no large sums to lose precision in, however many passes see the cell.
    const float f = w / (W + w);
    cells.radius[j] += f * (float(y.radius_mm) - cells.radius[j]);
    cells.deviation[j] += f * (float(dev) - cells.deviation[j]);
    cv::Vec3b& c = cells.rgb[j];
    for (int k = 0; k < 3; ++k) c[k] = cv::saturate_cast<uint8_t>(c[k] + f * (float(y.rgb[k]) - c[k]));
  }
  W += w;
  n += 1;
  ++rays_valid;
}

void ProfileBinner::end_ring() {
  if (!cur_ring_) return;
  if (on_ring_) {
    on_ring_(cur_frame_, cur_ring_->chainage_m, ring_radius_, ring_conf_);
    ring_radius_.clear();
    ring_conf_.clear();
  }
  if (rays_ == 0) {
    rays_ = expect_ray_;
    if (rays_ < 2) throw DataError(prof_csv_, cur_line_, "at least 2 rays per ring, got " + std::to_string(rays_));
    // The first ring's clock angles, checked now that the ray count is known (later rings row by row).
    for (const Ray& y : first_ring_)
      if (std::abs(y.clock_deg - 360.0 * y.ray / rays_) > 0.01)
        throw DataError(prof_csv_, y.line, "clock_deg",
                        "360 ray / " + std::to_string(rays_) + " = " + io::format_fixed(360.0 * y.ray / rays_, 3) +
                            " (ray " + std::to_string(y.ray) + " of " + std::to_string(rays_) + "), got " +
                            io::format_double(y.clock_deg));
    allocate();
    for (const Ray& y : first_ring_) add(y);
    first_ring_.clear();
    first_ring_.shrink_to_fit();
  } else if (expect_ray_ != rays_) {
    throw DataError(prof_csv_, cur_line_, "frame " + std::to_string(cur_frame_) + ": " + std::to_string(rays_) +
                                              " rays (as the first ring), got " + std::to_string(expect_ray_));
  }
  mark_missed();
  ring_axial_.clear();
  ++rings_used;
  progress_->tick();
  window_.release(reach_.bound[size_t(cur_ring_->index) + 1], to_fill_);
}

// ---- load_grid's sink: every row into the whole grid's matrices (cropped by load_grid).
class MatSink : public GridRowSink {
 public:
  Grid cells;
  void begin(const Grid& h, long rows) override {
    const int n = int(rows), N = h.rays;
    cells.radius_mm.create(n, N), cells.deviation_mm.create(n, N), cells.confidence.create(n, N);
    cells.rgb.create(n, N), cells.binned.create(n, N), cells.occluded.create(n, N);
  }
  void row(long row, const GridRow& c) override {
    const int i = int(row);
    const size_t N = size_t(cells.radius_mm.cols);
    std::copy(c.radius_mm, c.radius_mm + N, cells.radius_mm[i]);
    std::copy(c.deviation_mm, c.deviation_mm + N, cells.deviation_mm[i]);
    std::copy(c.confidence, c.confidence + N, cells.confidence[i]);
    std::copy(c.rgb, c.rgb + N, cells.rgb[i]);
    std::copy(c.binned, c.binned + N, cells.binned[i]);
    std::copy(c.occluded, c.occluded + N, cells.occluded[i]);
  }
};

}  // namespace


void GridOptions::register_options(cli::OptionSet& set) {
  set.add("step-mm", step_mm, "mm", "chainage spacing of the grid rows", 0.1, 1000.0);
  set.add("max-gap-mm", max_gap_mm, "mm",
          "rows between two measured rings are interpolated when the rings are at most this far apart (0: never)", 0.0,
          100000.0);
  set.add("reference", reference, "",
          "deviation reference: ring (each ring's robust circle), nominal (nominal radius), median (median ring radius)");
}

StreamedGrid stream_grid(const std::string& deployment, const std::string& rings_dir, const GridOptions& options,
                         GridRowSink& sink, const RingCallback& on_ring, const RingChainage& ring_chainage) {
  if (options.reference != "ring" && options.reference != "nominal" && options.reference != "median")
    throw UsageError("--reference: expected ring, nominal or median, got '" + options.reference + "'");
  if (!(options.step_mm > 0)) throw UsageError("--step-mm: expected > 0");
  const deploy::DeploymentMeta meta = deploy::Deployment::open(deployment).meta();

  StreamedGrid out;
  Grid& g = out.header;
  g.step_mm = options.step_mm;
  g.nominal_radius_mm = meta.nominal_diameter_mm / 2;
  g.direction = meta.direction < 0 ? -1 : 1;
  g.pipe_id = meta.pipe_id;
  g.date = meta.date;
  g.stage = meta.stage;

  const std::string rings_csv = rings_dir + "/rings.csv", prof_csv = rings_dir + "/profiles.csv";
  RingTable rings = read_rings(rings_csv, ring_chainage);
  ring_statistics(rings, g);
  const RowRange rows = grid_rows(rings, g.step_mm);
  ProfileBinner binner(g, options, rings, rows, rings_csv, prof_csv, on_ring, sink);
  binner.run();
  // The measured rows: the padding rows beyond them are a few hundred at most.
  out.first_row = binner.first_measured;
  out.rows = binner.last_measured - binner.first_measured + 1;
  g.chainage0_m = double(rows.row_lo + out.first_row) * g.step_mm / 1000.0;
  g.cells_measured = binner.cells_measured;
  g.rings = long(binner.rings_used);
  g.cells_interpolated = binner.filled;
  g.cells_occluded = binner.occluded;
  g.rays_used = long(binner.rays_valid);
  log::info("grid: " + std::to_string(out.rows) + " rows x " + std::to_string(g.rays) + " rays over chainage " +
            io::format_fixed(g.chainage_m(0), 3) + " .. " + io::format_fixed(g.chainage_m(int(out.rows - 1)), 3) +
            " m; " + std::to_string(g.cells_measured) + " cells measured, " + std::to_string(binner.filled) +
            " interpolated, " + std::to_string(binner.occluded) + " occluded (a ring between missed them), from " +
            std::to_string(binner.rings_used) + " rings");
  return out;
}

Grid load_grid(const std::string& deployment, const std::string& rings_dir, const GridOptions& options,
               const RingCallback& on_ring, const RingChainage& ring_chainage) {
  MatSink sink;
  StreamedGrid s = stream_grid(deployment, rings_dir, options, sink, on_ring, ring_chainage);
  Grid g = std::move(s.header);
  const cv::Range keep(int(s.first_row), int(s.first_row + s.rows));
  g.radius_mm = sink.cells.radius_mm.rowRange(keep);
  g.deviation_mm = sink.cells.deviation_mm.rowRange(keep);
  g.confidence = sink.cells.confidence.rowRange(keep);
  g.rgb = sink.cells.rgb.rowRange(keep);
  g.binned = sink.cells.binned.rowRange(keep);
  g.occluded = sink.cells.occluded.rowRange(keep);
  return g;
}

double coverage_fraction(const Grid& g, double min_confidence) {
  const long total = long(g.rows()) * g.rays;
  if (total <= 0) return 0;
  long covered = 0;
  for (int i = 0; i < g.rows(); ++i) covered += covered_cells(g.radius_mm[i], g.confidence[i], g.rays, min_confidence);
  return double(covered) / double(total);
}

long covered_cells(const float* r, const float* c, int rays, double min_confidence) {
  long n = 0;
  for (int j = 0; j < rays; ++j) n += std::isfinite(r[j]) && c[j] >= min_confidence;
  return n;
}

std::string coverage_definition(double min_confidence) {
  return "cells with data (measured, or interpolated between rings) of confidence >= " +
         io::format_double(min_confidence) + ", of all cells over the scanned chainage and the full circumference";
}

}  // namespace pipescan::map
