#pragma once
// align-scans (docs/align.md): two scans of one pipe in one frame, and their difference.
//   1. each scan's rings in chainage from its best pose source: <derived>/poses/pf.csv >
//      slam.csv > the wheel encoder (or a file given with --poses-a / --poses-b);
//   2. scan b's axial shift and roll against scan a by masked normalised cross-correlation of
//      the two high-passed radius-deviation grids (FFT), refused where the peak is flat or
//      ambiguous (a featureless pipe lets a registration slide anywhere);
//   3. a PCL ICP refinement of the shift and roll on the wall clouds, bounded by the
//      correlation's own uncertainty;
//   4. the difference radius(a) - radius(b) on a's grid (pre/post: the liner thickness),
//      statistics per metre, thin spots under the spec, defects of both scans matched.
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipescan/map/grid.hpp"

namespace pipescan::cli {
class OptionSet;
}

namespace pipescan::align {

struct AlignOptions {
  map::GridOptions grid;            // both scans' grids (rows at whole multiples of step_mm)
  std::string derived_a, derived_b; // derived folders (default <deployment>/derived)
  std::string poses_a, poses_b;     // explicit pose files (default: the best pose source)
  double max_shift_m = 1.0;         // axial search range of the correlation, +-
  double max_roll_deg = 10;         // roll search range, +-
  double highpass_mm = 150;         // correlation signal: deviation minus its running mean over this chainage window
  double lowpass_mm = 0;            // correlation signal low-passed along the pipe, Gaussian sigma (< 0: x ring spacing; 0: off)
  double min_overlap_m = 0.3;       // shifts leaving less common chainage are not considered
  double min_peak = 0.2;            // correlation peak below this: no axial/roll refinement
  double max_second_ratio = 0.8;    // a second peak >= this x the first (beyond exclusion): ambiguous, refused
  double exclusion_mm = 50;         // the second peak is sought this far from the first
  double coarse_length_m = 4;       // the FFT correlation uses at most this much of a's overlap (its centre): memory
  double window_m = 0.2;            // windowed refinement: windows of this length along the pipe (0: one global shift)
  double window_search_mm = 25;     // each window searches +- this around its neighbour's shift
  int sectors = 0;                  // clock sectors per window for the relative tilt (s0 + A sin + B cos; < 4: none; experimental)
  double outlier_mm = 0;            // experimental second pass without cells whose difference is this far from its median (0: one pass)
  std::string icp = "check";        // apply | check (report only: it moved the simulator pairs away from the truth) | off
  double icp_max_distance_mm = 15;  // ICP correspondence distance
  int icp_iterations = 40;
  int icp_max_points = 200000;      // per cloud (cells subsampled)
  double icp_max_step_mm = 5;       // ICP may move the correlation's shift by at most this
  double icp_max_roll_deg = 1;      // and its roll by at most this
  double min_confidence = 0.3;      // cells below are not compared
  double smooth_sigma_mm = 4;       // the difference map is smoothed by a Gaussian of this sigma (0: raw cells)
  double min_thickness_mm = 2;      // spec: difference below is "under spec" (thin)
  double min_spot_mm = 20;          // thin spots smaller than this along or around the pipe are not listed
  double max_under_pct = 1;         // spec: at most this % of the compared area under min_thickness_mm
  double match_distance_mm = 100;   // defects of a and b closer than this (centres) are the same defect
  double grow_area_pct = 25;        // a matched defect whose area grew by more is "grown"
  double grow_height_mm = 1;        // ... or whose height grew by more
  double sheet_length_m = 10;       // difference map PNG sheets
  double range_mm = 0;              // colour range about the median difference (0: from the data)
  bool force = false;               // compare scans of different pipe_id
  bool no_png = false, no_exr = false, no_ply = false, no_vtk = false;
  void register_options(cli::OptionSet& set);
};

// A pose source resolved for one scan.
struct PoseSource {
  std::string name;  // pf | slam | encoder | file
  std::string path;  // the file read (encoder: odometry/encoder.csv)
};
// The best pose source of a deployment: explicit file, <derived>/poses/pf.csv, slam.csv,
// odometry/encoder.csv. Throws DataError listing what was looked for when none exists.
PoseSource best_pose_source(const std::string& deployment, const std::string& derived, const std::string& explicit_file);

// ---- the registration core, on grids (exposed for tests).
struct Correlation {
  bool ok = false;            // a peak was found inside the search window
  double shift_mm = 0;        // b moves by +shift along chainage
  double roll_deg = 0;        // b's clock angles increase by +roll
  double peak = 0;            // NCC at the peak
  double second = 0;          // best NCC beyond exclusion_mm of the peak (same roll)
  double second_shift_mm = 0;
  double sigma_shift_mm = 0, sigma_roll_deg = 0;  // 1-sigma estimates (docs/align.md#uncertainty)
  double overlap_m = 0;       // common chainage at the peak
  long overlap_cells = 0;
  bool flat = false;          // peak < min_peak or second >= max_second_ratio x peak: refused
  std::string verdict;        // why refused, or "sharp"
  std::vector<std::pair<double, double>> profile;  // (shift_mm, NCC) at the peak's roll, for the report
};
// Scan b against scan a: deviation grids, masked (confidence >= min_confidence), high-passed.
// `exclude_a`/`exclude_b` (optional, each grid's size, non-zero = left out): cells that differ
// between the scans (a thin spot, a liner-only defect) and would bias the peak.
Correlation correlate(const map::Grid& a, const map::Grid& b, const AlignOptions& options,
                      const cv::Mat1b& exclude_a = cv::Mat1b(), const cv::Mat1b& exclude_b = cv::Mat1b());

// Windowed refinement (docs/align.md#windows): b's axial shift along the pipe and around the
// clock, shift(z, clock) = s0(z) + A(z) sin(clock) + B(z) cos(clock), piecewise linear in z
// between window centres. s0 is the shift at the pipe axis (pose correction, e.g. an encoder's
// stretch); A and B are the relative tilt of the two scans' laser rings (the robots' yaw and
// pitch in the pipe, r x angle: ~1.5 mm per 0.3 deg at 300 mm), which no pose source sees.
struct WindowShift {
  double chainage_m = 0;       // window centre, a's chainage
  double shift_mm = 0;         // s0 (total: the global shift included)
  double tilt_sin_mm = 0, tilt_cos_mm = 0;  // A, B
  double all_mm = 0;           // the window's shift from all columns at once (feature-weighted)
  double peak = 0;             // its NCC
  double sigma_mm = 0;         // 1-sigma of s0: sector-fit residuals and the peak's curvature
  int sectors_used = 0;
  bool ok = false;             // accepted (peak >= min_peak, not at the search edge)
  std::vector<double> sector_mm;  // per sector (NaN: refused)
};
struct ShiftField {
  double global_mm = 0;        // the shift b was loaded with
  std::vector<WindowShift> windows;  // every window, by chainage
  // Total shift (mm) of b at a's chainage z and clock (deg): interpolated over accepted windows,
  // constant beyond the first/last; global_mm when none was accepted.
  double at(double chainage_m, double clock_deg) const;
  double axis_at(double chainage_m) const;  // s0 only
  int accepted() const;
};
// b_at_global: scan b loaded with `global_mm` applied; roll_deg: the correlation's roll; start_m:
// where global_mm was measured (the tracking starts there; NaN: the overlap's middle).
ShiftField window_shifts(const map::Grid& a, const map::Grid& b_at_global, double global_mm, double roll_deg,
                         const AlignOptions& options, double start_m = NAN);

// b's cells resampled onto a's rows and columns after rolling b by roll_deg (linear in clock,
// wrapping; b was loaded with the shift applied). NaN where b has no data. With `field`, b is
// moved further by field.at(z, clock) - field.global_mm (linear between b's rows).
struct Resampled {
  cv::Mat1f radius_mm, deviation_mm, confidence;
};
Resampled resample_onto(const map::Grid& a, const map::Grid& b, double roll_deg, const ShiftField* field = nullptr);

// ---- the tool.
struct AlignResult {
  std::vector<std::string> outputs;  // every file written, for the sidecars
  std::vector<std::string> inputs;
  nlohmann::json summary;            // align.json's content
};
// Writes into out_dir: align.json, difference.csv, difference.exr, difference/sheet_NNN.png,
// per_metre.csv, thin_spots.csv, defect_changes.csv, difference.ply, difference.vtk.
AlignResult run_align(const std::string& deployment_a, const std::string& deployment_b, const std::string& out_dir,
                      const AlignOptions& options);

}  // namespace pipescan::align
