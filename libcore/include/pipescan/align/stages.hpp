#pragma once
// align-scans' stages, in the order run_align_scans (align/align_scans.hpp) runs them (docs/align.md,
// "Method"). Each takes the earlier stages' results and returns its own; none writes a file (the
// writers are in align/outputs.hpp).
#include <cmath>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pipescan/align/correlate.hpp"
#include "pipescan/align/icp.hpp"
#include "pipescan/align/options.hpp"
#include "pipescan/align/scan.hpp"
#include "pipescan/map/defects.hpp"
#include "pipescan/map/grid.hpp"

namespace pipescan::align {

// ---- 1. both scans, each gridded in its pose source's chainage.
struct LoadedScans {
  Scan a, b;
  map::Grid grid_a;
  map::Grid grid_b;  // unshifted: the correlation's input only
  double a_lo_m = 0, a_hi_m = 0, b_lo_m = 0, b_hi_m = 0;  // chainage of each grid's first and last row
  std::vector<std::string> inputs;  // the files read, for the sidecars
};
// Throws DataError when the scans are of different pipe_id (unless --force) or their chainage
// ranges cannot overlap by --min-overlap-m within --max-shift-m.
LoadedScans load_scans(const std::string& deployment_a, const std::string& deployment_b, const AlignOptions& options);
// What the difference is for these two scans ("liner thickness (pre - post radius)" for pre/post).
std::string compared_quantity(const LoadedScans& scans);

// ---- 2. coarse correlation of the deviation grids: chunks of a's overlap until one is sharp,
// then (--outlier-mm) a second pass without the cells where the scans differ for real.
struct SecondPass {
  bool run = false;
  long excluded_cells = 0;
  long compared_cells = 0;  // cells the first pass's difference had
  double first_shift_mm = 0, first_roll_deg = 0;
  double shift_mm = 0, roll_deg = 0;
  std::string verdict;
};
struct CoarseResult {
  Correlation correlation;   // the one kept (the second pass's when it is sharp)
  double chunk_mid_m = NAN;  // middle of a's rows it was measured on: the windows track from there
  SecondPass second_pass;
  double shift_mm = 0, roll_deg = 0;  // b's transform after this stage (0 when the correlation is flat)
};
CoarseResult coarse_correlation(const LoadedScans& scans, const AlignOptions& options);

// ---- 3. ICP on the ring clouds (rings/cloud.ply), bounded by the correlation.
struct IcpCheck {
  std::string verdict;  // empty with --icp off
  bool ran = false;     // `icp` and `radial_offset_mm` hold a result
  IcpResult icp;
  double radial_offset_mm = 0;        // b's median radius brought to a's
  bool applied = false;
  double shift_mm = 0, roll_deg = 0;  // b's transform after this stage
};
// grid_b: scan b at the correlation's shift.
IcpCheck check_icp(const LoadedScans& scans, const map::Grid& grid_b, const CoarseResult& coarse,
                   const AlignOptions& options);

// ---- 4. windows along the pipe, and the axial result.
struct Refinement {
  ShiftField field;
  bool applied = false;  // the windows replace the one shift (they see it vary beyond their sampling noise)
  double rms_about_global_mm = 0, sampling_floor_mm = 0;
  double axis_mean_mm = 0, axis_min_mm = 0, axis_max_mm = 0;  // s0 over the accepted windows
  double axis_sigma_mm = NAN;
  double tilt_mean_mm = 0;
};
// grid_b: scan b at icp.shift_mm.
Refinement refine_windows(const map::Grid& grid_a, const map::Grid& grid_b, const CoarseResult& coarse,
                          const IcpCheck& icp, const AlignOptions& options);

// ---- 5. the difference radius(a) - radius(b) on a's cells.
struct Stats {
  long cells = 0;
  double mean = 0, min = 0, max = 0, p05 = 0, median = 0, under_pct = 0, rms = 0;
};
Stats stats_of(std::vector<float> values, double spec_mm);
struct Difference {
  Resampled b_on_a;    // b on all of a's cells
  map::Grid grid;      // a's geometry, deviation_mm := the difference; cropped to the compared rows
  int first_row = 0;   // a's row of grid's first row
  Stats total;
  double cell_mm2 = 0;
};
// Throws DataError naming deployment_b when no cell is compared.
Difference difference_map(const map::Grid& grid_a, const map::Grid& grid_b, double roll_deg, const Refinement& windows,
                          const AlignOptions& options, const std::string& deployment_b);
// The colour range of the difference sheets and thumbnails: --range-mm, else from the median.
double sheet_range_mm(const Stats& total, const AlignOptions& options);

// ---- 6. statistics per whole metre and per row along chainage.
struct MetreStats {
  long from_m = 0;
  Stats stats;
  double coverage_pct = 0;
};
struct RowStats {
  double chainage_m = 0;
  int cells = 0;
  double mean_mm = 0, min_mm = 0, max_mm = 0;
};
struct Statistics {
  std::vector<MetreStats> per_metre;
  std::vector<RowStats> along;
};
Statistics statistics(const map::Grid& difference, const AlignOptions& options);

// ---- 7. thin spots: connected regions under the spec (wrapping at 12 o'clock).
struct ThinSpot {
  int id = 0;
  double ch0 = 0, ch1 = 0, clock0 = 0, clock1 = 0, length_mm = 0, arc_mm = 0, area_mm2 = 0, min_mm = 0, mean_mm = 0;
  double centre_ch = 0, centre_clock = 0;
  int cells = 0;
};
std::vector<ThinSpot> thin_spots(const map::Grid& difference, const AlignOptions& options);

// ---- 8. defects of both scans in a's frame, matched.
struct DefectChange {
  std::string status;  // new | grown | unchanged | gone
  int a = -1, b = -1;  // index into DefectChanges::a.defects / b.defects (-1: none)
  double min_difference_mm = INFINITY;  // over the defect's cells (infinite: none compared)
};
struct DefectChanges {
  map::DefectResult a, b;         // detect_defects on a's grid and on b's cells on a's
  std::vector<DefectChange> list;  // by centre chainage; id = position + 1
  double deviation_range_mm = 0, difference_range_mm = 0;  // the thumbnails' colour ranges
  const map::Defect& defect(const DefectChange& c) const { return c.b >= 0 ? b.defects[size_t(c.b)] : a.defects[size_t(c.a)]; }
};
DefectChanges defect_changes(const LoadedScans& scans, const Difference& difference, const AlignOptions& options);
// A change's thumbnail: a's deviation | b's deviation | difference, +-150 mm x +-40 deg around the
// defect (BGR, 2x nearest).
cv::Mat3b change_thumbnail(const map::Grid& grid_a, const Difference& difference, const DefectChanges& changes,
                           const map::Defect& defect, const AlignOptions& options);

// ---- 9. chainage errors against the simulator's truth/pose.csv, when both scans have one.
struct WindowError {
  bool have = false;  // truth, and the window was accepted
  double a_pose_mm = 0, b_pose_mm = 0, b_registered_mm = 0;
  bool have_window = false;  // --window-m > 0: b - a over the window's length
  double window_mean_mm = 0, window_spread_mm = 0;
  bool have_a_encoder = false, have_b_encoder = false;
  double a_encoder_mm = 0, b_encoder_mm = 0;
};
struct AlongError {
  bool have = false;
  double from_m = 0, to_m = 0;
  long points = 0;
  double pose_rms_mm = 0, registered_rms_mm = 0, registered_max_mm = 0;  // b - a, before and after registration
  double inner_from_m = 0, inner_to_m = 0;  // between the first and the last accepted window
  long inner_points = 0;
  double inner_rms_mm = 0, inner_max_mm = 0;
};
struct TruthCheck {
  bool have_truth = false;
  AlongError along;
  std::vector<WindowError> windows;  // one per Refinement::field.windows
};
TruthCheck truth_check(const LoadedScans& scans, const map::Grid& grid_b, const Refinement& windows, double shift_mm,
                       const AlignOptions& options);

// Every stage's result: what the writers take.
struct AlignStages {
  LoadedScans scans;
  CoarseResult coarse;
  map::Grid grid_b;  // scan b at the applied shift
  IcpCheck icp;
  Refinement windows;
  Difference difference;
  Statistics statistics;
  std::vector<ThinSpot> spots;
  DefectChanges defects;
  TruthCheck truth;
};

}  // namespace pipescan::align
