#pragma once
// Defects on the unrolled wall (docs/defects.md): local deviation from a smooth wall baseline,
// noise-scaled hysteresis threshold, connected components that wrap across the 12 o'clock seam,
// and per defect its extent, peak, area, footprint, volume, type and severity. Cells below the
// confidence limit are UNMEASURED: never part of a defect, reported as their own areas.
//
// Sign convention (the grid's): deviation = radius - baseline.
//   negative: the wall is closer to the axis, it intrudes into the bore  -> "inward"  (bulge)
//   positive: the wall is farther from the axis, a depression outward    -> "outward" (dimple)
#include <opencv2/core.hpp>
#include <limits>
#include <cmath>
#include <string>
#include <vector>

#include "pipescan/map/grid.hpp"

namespace pipescan::cli {
class OptionSet;
}

namespace pipescan::map {

struct DefectOptions {
  double min_confidence = 0.3;    // cells below are unmeasured
  double k_sigma = 5;             // seed threshold = max(k_sigma * noise sigma, floor_mm)
  double floor_mm = 0.5;          // lowest seed threshold whatever the noise
  std::string noise_model = "clock";  // clock: the threshold raised where a clock sector is noisier than
                                     // the whole (stereo at a shallow angle to the rows); global: one sigma
  double noise_window_deg = 10;   // clock model: sigma per column smoothed over this window
  double grow_fraction = 0.5;     // hysteresis: regions grow over cells >= grow_fraction * threshold
  double min_area_mm2 = 50;       // smaller regions are dropped
  double min_width_mm = 8;        // regions narrower than this around the pipe are dropped (single-ray streaks)
  double spike_k = 5;             // despiking: a cell off its 5 clock neighbours' median by more than
  double spike_fraction = 0.2;    //   max(spike_k sigma, spike_fraction |median|) is unmeasured (0: off)
  double edge_guard_mm = 5;       // no seed this close to a listed unmeasured area (biased edge rings)
  double merge_gap_mm = 10;       // same-sign regions closer than this are one defect (ridges of a wrinkle)
  std::string baseline = "local"; // local: running-median radius and ovality, each ring's centre offset; grid: the grid's deviation
  double baseline_window_m = 1;   // local baseline: running median over this chainage window (0: whole grid)
  double moderate_pct = 2;        // severity: height >= this % of the nominal diameter is moderate
  double severe_pct = 5;          // ... and >= this is severe
  double wrinkle_aspect = 3;      // axial length >= this x arc width: a wrinkle (fold along the axis)
  double ring_coverage = 0.75;    // covering >= this fraction of the circumference: a circumferential ring
  double min_unmeasured_area_mm2 = 100;  // smaller unmeasured areas are counted, not listed

  void register_options(cli::OptionSet& set);
};

// Chainage/clock extent of a set of cells, to the cells' edges. Clock runs clockwise from
// clock_start_deg to clock_end_deg; clock_start_deg > clock_end_deg when it crosses 12 o'clock;
// 0..360 when the set covers every column.
struct CellExtent {
  double chainage_start_m = 0, chainage_end_m = 0;
  double clock_start_deg = 0, clock_end_deg = 0;
  double length_mm = 0;   // axial: rows spanned x step
  double arc_mm = 0;      // columns spanned x arc step (at the reference radius)
  double coverage = 0;    // fraction of the columns that hold a cell
  int rows = 0, cols = 0; // rows and columns spanned
};

struct Defect {
  int id = 0;
  std::string type;       // bulge | dimple | wrinkle | ring (docs/defects.md#types)
  std::string direction;  // inward (into the bore, deviation < 0) | outward (deviation > 0)
  std::string severity;   // minor | moderate | severe
  CellExtent extent;      // the thresholded region
  double area_mm2 = 0;    // thresholded region: cells x step x arc step
  double footprint_length_mm = 0, footprint_width_mm = 0, footprint_mm2 = 0;  // estimated support (docs/defects.md#size)
  double peak_mm = 0;     // signed: the chosen peak (peak_source)
  double measured_peak_mm = 0;  // signed deviation at the sub-cell peak of the grid's top
  double model_peak_mm = std::numeric_limits<double>::quiet_NaN();  // signed apex of the size fit's straight taper (NaN: none)
  std::string peak_source = "measured";  // measured | model (a ridge between rings, docs/defects.md#measures-of-a-defect)
  double height_mm = 0;   // |peak_mm|
  double height_pct = 0;  // of the nominal diameter
  double peak_chainage_m = 0, peak_clock_deg = 0;
  double centre_chainage_m = 0, centre_clock_deg = 0;  // middle of the half-peak span through the peak
  double volume_mm3 = 0;  // sum |deviation| x cell area
  int cells = 0;
  int parts = 1;          // hysteresis regions of at least min_area_mm2 merged into it (merge_gap_mm)
  int ridges = 1;         // separate crests along or across it (a wrinkle's waves)
  bool flat_top = false;  // the size fit found flat tops both ways (a plate)
  bool flat_across = false;  // ... across the pipe (a long plate, not a fold)
  double shadow_mm = 0;  // length change from the camera's shadow: past a groove's near edge, behind a plate's far edge (docs/defects.md)
  bool touches_unmeasured = false;  // borders unmeasured cells: it may extend into them
  double local_sigma_mm = 0;  // the noise around it (docs/defects.md, "Significance"): height >= k_sigma x this
};

struct UnmeasuredArea {
  int id = 0;
  CellExtent extent;
  double area_mm2 = 0;
  int cells = 0;
  // What the grid read there: its cells with data (the rest are unseen) and their deviation
  // (the grid's, as the heat-map sheets show it) and confidence; NaN when none has data.
  int cells_with_data = 0;
  double read_min_mm = NAN, read_median_mm = NAN, read_max_mm = NAN, confidence_median = NAN;
};

struct DefectResult {
  double noise_sigma_mm = 0;     // 1.4826 MAD of the local deviation over measured cells
  double threshold_mm = 0;       // seed threshold
  double low_threshold_mm = 0;   // growth threshold
  double max_threshold_mm = 0;   // the highest per-clock seed threshold (noise_model clock; else threshold_mm)
  std::vector<double> clock_sigma_mm;  // noise sigma used per column (clock model: >= noise_sigma_mm)
  size_t measured_cells = 0, unmeasured_cells = 0;  // unmeasured includes the rejected spikes
  size_t rejected_cells = 0;     // despiked
  size_t below_noise = 0;        // regions dropped: peak below k_sigma x their local noise
  double unmeasured_listed_mm2 = 0, unmeasured_total_mm2 = 0;
  std::vector<Defect> defects;           // ordered by chainage start, then clock
  std::vector<UnmeasuredArea> unmeasured;  // those >= min_unmeasured_area_mm2
  cv::Mat1f deviation_mm;  // what the detector thresholded (baseline removed); NaN unmeasured
  cv::Mat1i labels;        // defect id per cell, 0 none
};

DefectResult detect_defects(const Grid& grid, const DefectOptions& options);

// The local deviation alone (baseline "local" or "grid"); NaN where unmeasured.
cv::Mat1f local_deviation(const Grid& grid, const DefectOptions& options);

// Connected components of `mask` (8-neighbours), with column 0 and column cols-1 neighbours.
// Labels 1..n in row-major order of first appearance; returns n.
int label_wrapped(const cv::Mat1b& mask, cv::Mat1i& labels);

// Clock angle as a clock-face time, to the nearest minute: 0 -> "12:00", 75 -> "2:30".
std::string oclock(double clock_deg);

}  // namespace pipescan::map
