#pragma once
// The unrolled pipe wall: raycast's ring profiles (rings/rings.csv + rings/profiles.csv)
// resampled onto a regular chainage x clock-angle grid. The heat maps, exports, defect and
// ovality figures all read this one structure (docs/heatmap.md).
//   row i    : chainage chainage0_m + i * step_mm / 1000 (increasing chainage)
//   column j : clock angle 360 j / rays deg (0 = crown, clockwise looking toward increasing chainage)
#include <cmath>
#include <functional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace pipescan::cli {
class OptionSet;
}

namespace pipescan::map {

struct GridOptions {
  double step_mm = 5;            // chainage spacing of the grid rows
  double max_gap_mm = 50;        // rows between two measured cells of a column at most this far apart are
                                 // interpolated; wider gaps stay unmeasured
  std::string reference = "ring";  // deviation reference: ring (each ring's robust circle), nominal, median
  void register_options(cli::OptionSet& set);
};

struct Grid {
  // Geometry.
  double chainage0_m = 0;        // chainage of row 0
  double step_mm = 5;            // row spacing (> 0)
  int rays = 0;                  // columns
  double nominal_radius_mm = 0;  // deployment.yml's nominal diameter / 2
  double reference_radius_mm = 0;  // median of the rings' fit radii
  int direction = 1;             // deployment.yml's travel direction (+1/-1), for reference only
  // Cells (rows x rays). Unmeasured cells: radius and deviation NaN, confidence 0, rgb grey.
  cv::Mat1f radius_mm, deviation_mm, confidence;
  cv::Mat3b rgb;
  cv::Mat1b binned;              // 1 where rays fell into the cell (0: filled between rings, or empty); may be empty: all
  cv::Mat1b occluded;            // 1 where a ring passed without a ray there (a run of its rays missing: the shadow
                                 // behind a protrusion): not filled, unmeasured (docs/heatmap.md); may be empty: none
  // Metadata for titles and headers.
  std::string pipe_id, date, stage;
  // Statistics of the load.
  long rings = 0;                // rings read from profiles.csv
  long rays_used = 0;            // valid rays (radius given, confidence > 0) binned into cells
  long cells_measured = 0;       // cells with at least one ray
  long cells_interpolated = 0;   // cells filled between rings
  long cells_occluded = 0;       // cells left unfilled: a ring between passed without seeing them
  double ring_spacing_mm = 0;    // median chainage step between consecutive moving rings (0: one ring)
  std::vector<double> ring_chainage_mm;  // every ring's chainage (mm), ascending: where the grid holds measurements
  double ahead_mm = 0;           // median distance of the laser ring ahead of the camera (rings.csv ahead_mm):
                                 // what the camera cannot see past a step's edge follows from it
  double camera_offset_mm = 0;   // the cameras' largest distance from the rig's axis (half the stereo
                                 // baseline, calib/stereo.yml; set by the defects tool): the shadows' spread

  int row0 = 0;                  // the whole grid's index of row 0 here (a window of rows, heatmap's GridRows)

  int rows() const { return radius_mm.rows; }
  bool measured(int row, int col) const { return std::isfinite(radius_mm(row, col)); }  // or interpolated
  double chainage_m(int row) const { return chainage0_m + (row0 + row) * step_mm / 1000.0; }
  double clock_deg(int col) const { return 360.0 * col / rays; }
  double clock_step_deg() const { return 360.0 / rays; }
  // Arc length of one column at the reference radius (mm).
  double arc_step_mm() const { return reference_radius_mm * 2 * 3.14159265358979323846 / rays; }
  // sin and cos of every column's clock angle: cell (i, j) of radius r sits in the pipe frame at
  // (r sin, -r cos, chainage) (x to 3 o'clock, y to 6), as raycast's cloud.ply.
  void clock_sin_cos(std::vector<double>& sin_clock, std::vector<double>& cos_clock) const {
    sin_clock.resize(size_t(rays));
    cos_clock.resize(size_t(rays));
    for (int j = 0; j < rays; ++j) {
      sin_clock[size_t(j)] = std::sin(clock_deg(j) * 3.14159265358979323846 / 180);
      cos_clock[size_t(j)] = std::cos(clock_deg(j) * 3.14159265358979323846 / 180);
    }
  }
};

// The confidence below which a cell with data is low-confidence, in every output: hatched on the
// heat-map sheets, left out of the deviation extremes, the colour range and the coverage, never
// part of a defect (the defects tool's --min-confidence; raycast's and align-scans' defaults).
constexpr double kMinConfidence = 0.3;

// Coverage, the one figure every output states: the fraction of the grid's cells (every row from
// the first to the last with data, every clock) that hold data (measured, or interpolated between
// rings at most --max-gap-mm apart) of confidence >= min_confidence. 0 for an empty grid.
double coverage_fraction(const Grid& grid, double min_confidence);
// One row's covered cells (coverage_fraction's count): a radius and confidence >= min_confidence.
long covered_cells(const float* radius_mm, const float* confidence, int rays, double min_confidence);
// A one-line statement of that definition, for reports and sidecars.
std::string coverage_definition(double min_confidence);

// One ring as read, for a caller that needs the rings themselves too (the defects tool's
// ovality): radius per ray (NaN for an invalid ray: empty radius_mm) and its confidence.
using RingCallback = std::function<void(long frame, double chainage_m, const std::vector<double>& radius_mm,
                                        const std::vector<double>& confidence)>;

// Each ring's chainage from another pose source or with an alignment applied (align-scans):
// called once per rings.csv row with its frame, t_s, ahead_mm and chainage_m; returns the ring's
// chainage (m). An empty function keeps rings.csv's chainage_m.
using RingChainage = std::function<double(long frame, double t_s, double ahead_mm, double chainage_m)>;

// Reads <rings_dir>/rings.csv and profiles.csv (streamed: memory is the grid) and resamples.
// With `on_ring`, calls it for every ring in file order (one pass over profiles.csv) and
// requires every ring of rings.csv to have rays. With `ring_chainage`, places each ring where
// it says. Throws DataError naming file and line for malformed input.
Grid load_grid(const std::string& deployment, const std::string& rings_dir, const GridOptions& options,
               const RingCallback& on_ring = {}, const RingChainage& ring_chainage = {});

// ---- the grid row by row, for a caller that keeps the rows elsewhere (heatmap's row file)
// One finished row (measured, interpolated, occluded as load_grid leaves it); valid during the call.
struct GridRow {
  const float *radius_mm, *deviation_mm, *confidence;
  const cv::Vec3b* rgb;
  const uint8_t *binned, *occluded;
};
class GridRowSink {
 public:
  virtual ~GridRowSink() = default;
  // Once, before any row: the grid's geometry and metadata (no cells) and its rows before cropping.
  virtual void begin(const Grid& header, long rows) = 0;
  // Every row 0 .. rows-1 (before cropping) once, in increasing or, for rings of decreasing
  // chainage, decreasing order.
  virtual void row(long row, const GridRow& cells) = 0;
};
struct StreamedGrid {
  Grid header;         // load_grid's grid without cells: geometry, metadata, statistics, the cropped chainage0_m
  long first_row = 0;  // the sink's row that is the cropped grid's row 0
  long rows = 0;       // the cropped grid's rows
};
// load_grid's stages with each row handed to `sink` once no ring can reach it any more: memory
// is the rows within two ring radii of the rings being read plus --max-gap-mm, whatever the
// pipe's length (rings out of chainage order, a reversing robot, hold the rows of that span).
StreamedGrid stream_grid(const std::string& deployment, const std::string& rings_dir, const GridOptions& options,
                         GridRowSink& sink, const RingCallback& on_ring = {}, const RingChainage& ring_chainage = {});

}  // namespace pipescan::map
