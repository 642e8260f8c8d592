// heatmap on long pipes (docs/heatmap.md, "Sections"): the cloud, mesh and VTK grid per section
// of chainage, an index of them, and a decimated overview of the whole pipe. A section's files
// are written one after the other from the grid, so what the writers hold beyond the grid is one
// section (VTK's copy) whatever the pipe's length.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <regex>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/map/heatmap.hpp"

namespace fs = std::filesystem;

namespace pipescan::map {

namespace {

std::string numbered(const std::string& stem, int index, const std::string& ext) {  // 1-based
  char b[64];
  std::snprintf(b, sizeof b, "%s_%03d.%s", stem.c_str(), index, ext.c_str());
  return b;
}

// Section files numbered past `count` (and their sidecars), left from an earlier, longer run,
// would be read as this one's; count 0 removes every one.
void remove_stale_sections(const std::string& dir, int count) {
  if (!fs::is_directory(dir)) return;
  const std::regex re("(cloud_heat|mesh|pipe)_([0-9]{3,})\\.(ply|vtk)(\\.meta\\.json)?");
  std::smatch m;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (std::regex_match(name, m, re) && std::stol(m[2].str()) > count) fs::remove(e.path());
  }
  if (count == 0) {
    fs::remove(dir + "/index.csv");
    fs::remove(dir + "/index.csv.meta.json");
  }
}

// Block sums of one overview row.
struct BlockSums {
  std::vector<double> r, d, q, rgb;
  std::vector<int> n;
  explicit BlockSums(int cols) : r(size_t(cols)), d(size_t(cols)), q(size_t(cols)), rgb(3 * size_t(cols)), n(size_t(cols)) {}
  void clear() {
    std::fill(r.begin(), r.end(), 0), std::fill(d.begin(), d.end(), 0), std::fill(q.begin(), q.end(), 0);
    std::fill(rgb.begin(), rgb.end(), 0), std::fill(n.begin(), n.end(), 0);
  }
};

}  // namespace

std::vector<Section> plan_sections(const Grid& g, double section_m) { return plan_sections(WholeGrid(g), section_m); }

std::vector<Section> plan_sections(const GridRows& g, double section_m) {
  std::vector<Section> out;
  if (!(section_m > 0) || g.rows() < 2) return out;
  const double first = g.chainage_m(0), last = g.chainage_m(g.rows() - 1);
  if (last - first <= 2 * section_m) return out;
  // Each row to the window of its chainage; rows ascend, so a section is a run of rows. A last
  // row on a window's edge stays in the window before (as the sheets' windows).
  const long k_last = std::max(long(std::floor(first / section_m + 1e-9)), long(std::ceil(last / section_m - 1e-9)) - 1);
  for (int i = 0; i < g.rows(); ++i) {
    const long k = std::min(k_last, long(std::floor(g.chainage_m(i) / section_m + 1e-9)));
    const double from = double(k) * section_m;
    if (out.empty() || std::abs(out.back().chainage_from_m - from) > 1e-9) out.push_back({i, i, from, from + section_m});
    out.back().row_end = i + 1;
  }
  return out;
}

Grid overview_grid(const Grid& g, double step_mm, double clock_deg) {
  return overview_grid(WholeGrid(g), step_mm, clock_deg);
}

void overview_rows(const GridRows& rows, double step_mm, double clock_deg, GridRowSink& sink) {
  if (!(step_mm > 0) || !(clock_deg > 0)) throw UsageError("overview: step and clock width must be > 0");
  const Grid& g = rows.header();
  const int nrows = rows.rows();
  const int fr = std::max(1, int(std::lround(step_mm / g.step_mm)));
  const int fc = std::max(1, int(std::lround(clock_deg / g.clock_step_deg())));
  const int cols = std::max(3, int(std::lround(double(g.rays) / fc)));
  const int orows = nrows ? (nrows - 1 + fr / 2) / fr + 1 : 0;
  Grid o;
  o.chainage0_m = g.chainage0_m, o.step_mm = g.step_mm * fr, o.rays = cols;
  o.nominal_radius_mm = g.nominal_radius_mm, o.reference_radius_mm = g.reference_radius_mm, o.direction = g.direction;
  o.pipe_id = g.pipe_id, o.date = g.date, o.stage = g.stage;
  sink.begin(o, orows);
  const size_t nc = size_t(cols);
  std::vector<float> radius(nc), deviation(nc), confidence(nc);
  std::vector<cv::Vec3b> rgb(nc);
  const std::vector<uint8_t> none(nc, 0);  // an overview has no binned or occluded marks
  // Input column j to the block whose centre column is nearest: block c is centred on clock 360 c / cols.
  std::vector<int> col_of(size_t(g.rays));
  for (int j = 0; j < g.rays; ++j) col_of[size_t(j)] = int(std::floor(double(j) * cols / g.rays + 0.5)) % cols;
  BlockSums b(cols);
  auto emit = [&](int r) {
    for (int c = 0; c < cols; ++c) {
      const int n = b.n[size_t(c)];
      const size_t k = size_t(c);
      radius[k] = n ? float(b.r[k] / n) : NAN;
      deviation[k] = n ? float(b.d[k] / n) : NAN;
      confidence[k] = n ? float(b.q[k] / n) : 0.f;
      rgb[k] = n ? cv::Vec3b(cv::saturate_cast<uint8_t>(b.rgb[3 * k] / n), cv::saturate_cast<uint8_t>(b.rgb[3 * k + 1] / n),
                             cv::saturate_cast<uint8_t>(b.rgb[3 * k + 2] / n))
                 : kUnmeasuredRgb;
    }
    sink.row(r, {radius.data(), deviation.data(), confidence.data(), rgb.data(), none.data(), none.data()});
    b.clear();
  };
  // Input row i to block (i + fr/2) / fr: block r is centred on row r * fr.
  int current = 0;
  constexpr int kBlockRows = 512;  // grid rows read at a time
  Grid w;
  for (int i = 0; i < nrows; ++i) {
    if (i % kBlockRows == 0) w = rows.window(i, i + kBlockRows);
    const int r = (i + fr / 2) / fr;
    if (r != current) emit(current), current = r;
    const int li = i % kBlockRows;
    const float *gr = w.radius_mm[li], *gd = w.deviation_mm[li], *gq = w.confidence[li];
    const cv::Vec3b* gk = w.rgb[li];
    for (int j = 0; j < g.rays; ++j) {
      if (!std::isfinite(gr[j])) continue;
      const size_t k = size_t(col_of[size_t(j)]);
      b.r[k] += gr[j], b.d[k] += std::isfinite(gd[j]) ? gd[j] : 0, b.q[k] += gq[j], ++b.n[k];
      for (int q = 0; q < 3; ++q) b.rgb[3 * k + size_t(q)] += gk[j][q];
    }
  }
  if (orows) emit(current);
}

Grid overview_grid(const GridRows& rows, double step_mm, double clock_deg) {
  // The overview's rows into a grid in memory.
  struct Collect : GridRowSink {
    Grid o;
    void begin(const Grid& h, long n) override {
      o = h;
      o.radius_mm.create(int(n), h.rays), o.deviation_mm.create(int(n), h.rays), o.confidence.create(int(n), h.rays);
      o.rgb.create(int(n), h.rays);
    }
    void row(long r, const GridRow& c) override {
      const int i = int(r), N = o.rays;
      std::copy(c.radius_mm, c.radius_mm + N, o.radius_mm[i]);
      std::copy(c.deviation_mm, c.deviation_mm + N, o.deviation_mm[i]);
      std::copy(c.confidence, c.confidence + N, o.confidence[i]);
      std::copy(c.rgb, c.rgb + N, o.rgb[i]);
    }
  } collect;
  overview_rows(rows, step_mm, clock_deg, collect);
  return collect.o;
}

void remove_section_files(const std::string& out_dir) { remove_stale_sections(out_dir + "/sections", 0); }

SectionsResult write_sections(const Grid& g, const std::vector<Section>& sections, const std::string& out_dir,
                              double range_mm, const HeatmapOptions& opt) {
  return write_sections(WholeGrid(g), sections, out_dir, range_mm, opt);
}

SectionsResult write_sections(const GridRows& rows, const std::vector<Section>& sections, const std::string& out_dir,
                              double range_mm, const HeatmapOptions& opt) {
  SectionsResult res;
  const std::string dir = out_dir + "/sections";
  fs::create_directories(dir);
  const int n = int(sections.size());
  io::CsvWriter index(dir + "/index.csv", {"section", "chainage_from_m", "chainage_to_m", "first_row_chainage_m", "rows",
                                           "cloud", "mesh", "vtk", "vertices", "triangles"});
  log::Progress progress("sections", size_t(n), "sections");
  for (int s = 0; s < n; ++s) {
    const Section& sec = sections[size_t(s)];
    const std::string comment = "section " + std::to_string(s + 1) + "/" + std::to_string(n) + ": chainage " +
                                io::format_fixed(sec.chainage_from_m, 3) + " - " + io::format_fixed(sec.chainage_to_m, 3) + " m";
    std::string cloud, mesh, vtk;
    size_t v = 0, t = 0;
    // The mesh (and the VTK grid) runs on to the next section's first row: the sections join
    // without a gap.
    const int mesh_end = std::min(rows.rows(), sec.row_end + 1);
    if (!opt.no_ply) {
      cloud = numbered("cloud_heat", s + 1, "ply"), mesh = numbered("mesh", s + 1, "ply");
      v = write_cloud_ply(rows, dir + "/" + cloud, range_mm, {sec.row_begin, sec.row_end, comment});
      t = write_mesh_ply(rows, dir + "/" + mesh, opt.mesh_colour, range_mm, {sec.row_begin, mesh_end, comment});
      res.outputs.push_back(dir + "/" + cloud), res.outputs.push_back(dir + "/" + mesh);
      res.vertices += v, res.triangles += t;
    }
    if (!opt.no_vtk) {
      vtk = numbered("pipe", s + 1, "vtk");
      write_vtk(rows, dir + "/" + vtk, opt.grid.reference, {sec.row_begin, mesh_end, comment});
      res.outputs.push_back(dir + "/" + vtk);
    }
    index.row({std::to_string(s + 1), io::format_fixed(sec.chainage_from_m, 3), io::format_fixed(sec.chainage_to_m, 3),
                   io::format_fixed(rows.chainage_m(sec.row_begin), 4), std::to_string(sec.row_end - sec.row_begin), cloud,
                   mesh, vtk, std::to_string(v), std::to_string(t)});
    progress.tick();
  }
  progress.finish();
  remove_stale_sections(dir, n);
  index.commit();
  res.outputs.push_back(dir + "/index.csv");
  // The overview through a row file of its own: its writers too hold a block of rows.
  GridRowFile o_file(out_dir, opt.min_confidence);
  overview_rows(rows, opt.overview_step_mm, opt.overview_clock_deg, o_file);
  o_file.finish_whole();
  const GridRows& o_rows = o_file;
  const Grid& o = o_file.header();
  const std::string what = "overview: " + io::format_double(o.step_mm) + " mm x " + io::format_fixed(o.clock_step_deg(), 2) +
                           " deg blocks (mean of the grid's cells with data)";
  if (!opt.no_ply) {
    res.overview_triangles = write_mesh_ply(o_rows, out_dir + "/mesh_overview.ply", opt.mesh_colour, range_mm, {0, -1, what});
    res.outputs.push_back(out_dir + "/mesh_overview.ply");
  }
  if (!opt.no_vtk) {
    write_vtk(o_rows, out_dir + "/pipe.vtk", opt.grid.reference, {0, -1, what});
    res.outputs.push_back(out_dir + "/pipe.vtk");
  }
  return res;
}

}  // namespace pipescan::map
