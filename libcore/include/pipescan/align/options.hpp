#pragma once
// align-scans' options (docs/align.md, docs/tools.md#align-scans): the grids, the correlation's
// search, the windows, ICP, the comparison and the spec, the outputs.
#include <string>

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

}  // namespace pipescan::align
