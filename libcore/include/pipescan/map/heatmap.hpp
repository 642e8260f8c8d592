#pragma once
// `heatmap`: the unrolled-wall grid (map/grid.hpp) drawn and exported (docs/heatmap.md):
//   heatmap/sheet_NNN.png  deviation map per sheet of --sheet-length-m, colour bar in mm
//   heatmap/heatmap.exr    float32 channels deviation_mm, radius_mm, confidence + geometry attributes
//   cloud_heat.ply         one vertex per cell with data, deviation colour, scalar quality = deviation
//   mesh.ply               triangles over the grid, camera colour, deviation as quality
//   pipe.vtk               VTK structured grid for ParaView
// A long pipe (more than two --section-m): cloud_heat, mesh and pipe per section in sections/
// with sections/index.csv, and mesh_overview.ply + pipe.vtk at a decimated resolution.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pipescan/map/grid.hpp"

namespace pipescan::cli {
class OptionSet;
}
namespace pipescan::log {
class Progress;
}

namespace pipescan::map {

// A defect's extent drawn on the sheets (defects.json's extent; a clock range may wrap past 12).
struct SheetOutline {
  int id = 0;
  double chainage_start_m = 0, chainage_end_m = 0, clock_start_deg = 0, clock_end_deg = 0;
};

struct HeatmapOptions {
  GridOptions grid;
  double range_mm = 0;          // colour scale +-range; 0: from the data (99th percentile of |dev|, rounded up)
  double min_confidence = kMinConfidence;  // cells with data below: low-confidence (hatched; out of extremes, range, coverage)
  double range_percentile = 99;  // the automatic range's percentile of |deviation| (lower: a tighter scale)
  std::string defects_file;      // defects.json: its defects outlined and numbered on the sheets
  std::string mesh_colour = "camera";  // mesh.ply's rgb: camera | deviation (the sheets' colours)
  std::vector<SheetOutline> outlines;  // read from defects_file by run_heatmap
  double sheet_length_m = 10;   // chainage per PNG sheet
  int sheet_width_px = 2000;    // plot area of a sheet (chainage axis)
  int sheet_height_px = 720;    // plot area of a sheet (clock axis, 360 deg)
  bool no_png = false, no_exr = false, no_ply = false, no_vtk = false;
  // Long pipes (docs/heatmap.md, "Sections"): a grid spanning more than two sections gets the
  // cloud, mesh and VTK per section of section_m (sections/, with index.csv) plus a decimated
  // overview (mesh_overview.ply; pipe.vtk at the overview's resolution); 0: always one file each.
  double section_m = 10;
  double overview_step_mm = 10;   // the overview's row spacing (rounded to whole grid rows)
  double overview_clock_deg = 2;  // the overview's column width (rounded to whole grid columns)
  // Other quantities on the same sheets (align-scans' liner thickness; not command-line options):
  // the title's quantity (empty: radial deviation from the reference), the value drawn white
  // (the scale runs centre_mm +- range) and the colour bar's end labels.
  std::string quantity;
  double centre_mm = 0;
  std::string high_label = "outward", low_label = "inward";
  void register_options(cli::OptionSet& set);
};

// ---- the grid a window of rows at a time: the writers below read a long grid so, holding a
// window (a sheet's rows, a section's, a block of the EXR) rather than the whole grid.
class GridRows {
 public:
  virtual ~GridRows() = default;
  virtual const Grid& header() const = 0;  // geometry and metadata (its cells may be empty)
  virtual int rows() const = 0;
  // Rows [begin, end) (clamped to the grid) as a Grid with row0 = begin: cell values and
  // chainages as in the whole grid.
  virtual Grid window(int begin, int end) const = 0;
  double chainage_m(int row) const { return header().chainage_m(row); }
};
// A grid in memory, its windows views of it.
class WholeGrid : public GridRows {
 public:
  explicit WholeGrid(const Grid& g) : g_(g) {}
  const Grid& header() const override { return g_; }
  int rows() const override { return g_.rows(); }
  Grid window(int begin, int end) const override;

 private:
  const Grid& g_;
};

// Per-cell figures of the whole grid, gathered row by row: the colour range's histogram of
// |deviation|, the extremes, the low-confidence cells, the coverage's count.
struct CellStats {
  explicit CellStats(double min_confidence);
  void add_row(const float* radius_mm, const float* deviation_mm, const float* confidence, int rays);
  // The percentile (99th) of |deviation| over cells of confidence >= min_confidence, rounded up
  // by range_ceil (>= 0.1 mm); 1 when none.
  double range_mm(double percentile) const;
  double min_confidence;
  std::vector<uint64_t> hist;  // |deviation| at 0.01 mm, up to 10 m
  uint64_t confident = 0;      // cells with data of confidence >= min_confidence
  long covered = 0;            // cells with a radius of confidence >= min_confidence
  double dmin, dmax, lmin, lmax;  // deviation extremes of the confident, the low-confidence cells
  long low_cells = 0;
};

// heatmap's grid on disk: stream_grid's rows written to an unlinked temporary file in a folder
// (fixed-size records: radius, deviation, confidence, rgb, binned, occluded per cell; 17 bytes
// per cell) with their CellStats, read back a window at a time. Memory: a row.
class GridRowFile : public GridRowSink, public GridRows {
 public:
  GridRowFile(const std::string& dir, double min_confidence);
  ~GridRowFile() override;
  GridRowFile(const GridRowFile&) = delete;
  GridRowFile& operator=(const GridRowFile&) = delete;
  void begin(const Grid& header, long rows) override;
  void row(long row, const GridRow& cells) override;
  // After stream_grid: the header and the cropped rows (streamed.first_row on).
  void finish(const StreamedGrid& streamed);
  // After a writer whose rows are the whole grid (0 .. rows-1 of begin): that header and those rows.
  void finish_whole();
  const Grid& header() const override { return header_; }
  int rows() const override { return int(rows_); }
  Grid window(int begin, int end) const override;
  const CellStats& stats() const { return stats_; }

 private:
  std::string path_;
  std::vector<std::string> created_;  // folders the constructor created, innermost first
  int fd_ = -1, rays_ = 0;
  long first_ = 0, rows_ = 0;
  size_t record_ = 0;
  Grid header_, begun_;
  long begun_rows_ = 0;
  CellStats stats_;
  mutable std::vector<unsigned char> buf_;
};

// ---- the colour scale
// Diverging blue-white-red (ColorBrewer RdBu, 11 classes, interpolated): -range dark blue,
// 0 white, +range dark red; beyond the range clamped. Returned as RGB.
cv::Vec3b deviation_rgb(float deviation_mm, double range_mm);
const cv::Vec3b kUnmeasuredRgb(128, 128, 128);  // mid grey: no data
// The percentile (99th) of |deviation| over cells with data of confidence >= min_confidence,
// rounded up by range_ceil (>= 0.1 mm).
double auto_range_mm(const Grid& grid, double min_confidence = 0, double percentile = 99);
// The defects of a defects.json as outlines. Throws DataError naming the file when it is unreadable.
std::vector<SheetOutline> read_outlines(const std::string& defects_json);
double nice_ceil(double v);   // 1, 2, 5 x 10^k at or above v (axis ticks)
double range_ceil(double v);  // 1, 1.5, 2, 3, 4, 5, 6, 8 x 10^k at or above v (colour range)

// ---- the writers (each atomic); they return what they wrote for the summary.
struct Sheet {
  std::string path;
  double chainage_from_m, chainage_to_m;
};
std::vector<Sheet> write_sheets(const Grid& grid, const std::string& dir, double range_mm, const HeatmapOptions& opt);
std::vector<Sheet> write_sheets(const GridRows& grid, const std::string& dir, double range_mm, const HeatmapOptions& opt);
// The sheet's image (BGR, for cv::imwrite), without writing: for tests.
cv::Mat3b render_sheet(const Grid& grid, double from_m, double to_m, double range_mm, const HeatmapOptions& opt,
                       int index, int count);
void write_exr(const Grid& grid, const std::string& path, const std::string& reference);
void write_exr(const GridRows& grid, const std::string& path, const std::string& reference);  // a block of rows at a time
// Which rows of the grid an export writes ([row_begin, row_end); row_end < 0: to the last), a
// header line of its own (a section's chainage; none when empty) and a progress ticked per row.
struct ExportPart {
  int row_begin = 0, row_end = -1;
  std::string comment;
  log::Progress* progress = nullptr;
};
size_t write_cloud_ply(const Grid& grid, const std::string& path, double range_mm, const ExportPart& part = {});
// The same a block of rows at a time (memory: the block; part rows are the GridRows' rows).
size_t write_cloud_ply(const GridRows& grid, const std::string& path, double range_mm, const ExportPart& part = {});
// Returns the number of triangles. colour: "camera" (the grid's rgb) or "deviation" (the sheets'
// scale over +-range_mm: inward blue, outward red).
size_t write_mesh_ply(const Grid& grid, const std::string& path, const std::string& colour = "camera",
                      double range_mm = 0, const ExportPart& part = {});
size_t write_mesh_ply(const GridRows& grid, const std::string& path, const std::string& colour = "camera",
                      double range_mm = 0, const ExportPart& part = {});
// The legacy binary VTK structured grid, written by pipescan from a block of rows at a time
// (libcore/src/map/vtk_legacy.cpp): heatmap's pipe.vtk files and align-scans' difference.vtk.
void write_vtk(const Grid& grid, const std::string& path, const std::string& reference, const ExportPart& part = {});
void write_vtk(const GridRows& grid, const std::string& path, const std::string& reference, const ExportPart& part = {});
// The same file as vtkStructuredGridWriter writes it (libcore/src/map/vtk_export.cpp, the one
// translation unit with VTK headers; memory: VTK's copy of the part, ~28 bytes per point): the
// reference HeatmapVtk.StreamedFileIsVtksByteForByte holds write_vtk to.
void write_vtk_by_vtk(const Grid& grid, const std::string& path, const std::string& reference, const ExportPart& part = {});

// ---- long pipes (libcore/src/map/heatmap_sections.cpp)
// A section: the grid's rows [row_begin, row_end) whose chainage falls in [from, to), the
// windows at whole multiples of the section length (as the sheets).
struct Section {
  int row_begin = 0, row_end = 0;
  double chainage_from_m = 0, chainage_to_m = 0;
};
// The sections of section_m over the grid; empty when section_m is 0 or the grid spans at most
// two sections (then one file each, as for a short run).
std::vector<Section> plan_sections(const Grid& grid, double section_m);
std::vector<Section> plan_sections(const GridRows& grid, double section_m);
// The grid merged into blocks of ~step_mm x clock_deg (whole rows and columns, each block
// centred on its row and column): the mean radius, deviation, confidence and colour of its
// cells with data; no data where none has.
Grid overview_grid(const Grid& grid, double step_mm, double clock_deg);
Grid overview_grid(const GridRows& grid, double step_mm, double clock_deg);  // a block of rows at a time
// The overview's rows handed to a sink as they are made (heatmap: to a GridRowFile).
void overview_rows(const GridRows& grid, double step_mm, double clock_deg, GridRowSink& sink);
struct SectionsResult {
  std::vector<std::string> outputs;  // the section files, index.csv, the overview
  size_t vertices = 0, triangles = 0, overview_triangles = 0;
};
// Writes <out_dir>/sections/{cloud_heat,mesh}_NNN.ply and pipe_NNN.vtk (as opt.no_ply/no_vtk
// say), sections/index.csv, and the overview: mesh_overview.ply and pipe.vtk. Each section's mesh
// also holds the next section's first row, so the sections join without a gap.
SectionsResult write_sections(const Grid& grid, const std::vector<Section>& sections, const std::string& out_dir,
                              double range_mm, const HeatmapOptions& opt);
// The same from a window of each section's rows (with the rows either side its normals need).
SectionsResult write_sections(const GridRows& grid, const std::vector<Section>& sections, const std::string& out_dir,
                              double range_mm, const HeatmapOptions& opt);
// Removes a sectioned run's files (sections/'s numbered files and index.csv, with their sidecars).
void remove_section_files(const std::string& out_dir);

struct HeatmapResult {
  std::vector<std::string> outputs;  // every file written, for the sidecars
  nlohmann::json summary;
};
HeatmapResult run_heatmap(const std::string& deployment, const std::string& rings_dir, const std::string& out_dir,
                          const HeatmapOptions& opt);

}  // namespace pipescan::map
