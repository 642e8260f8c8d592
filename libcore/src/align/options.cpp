// align-scans' options (align/options.hpp).
#include "pipescan/align/options.hpp"

#include "pipescan/cli/harness.hpp"

namespace pipescan::align {

void AlignOptions::register_options(cli::OptionSet& set) {
  grid.register_options(set);
  set.add("derived-a", derived_a, "", "scan a's derived folder (default <deployment-a>/derived)");
  set.add("derived-b", derived_b, "", "scan b's derived folder (default <deployment-b>/derived)");
  set.add("poses-a", poses_a, "", "pose file for scan a (t_s,chainage_m[,std_m]); default its best pose source");
  set.add("poses-b", poses_b, "", "pose file for scan b; default its best pose source");
  set.add("max-shift-m", max_shift_m, "m", "axial search range of the correlation, +-", 0.0, 1000.0);
  set.add("max-roll-deg", max_roll_deg, "deg", "roll search range of the correlation, +-", 0.0, 180.0);
  set.add("highpass-mm", highpass_mm, "mm",
          "correlation signal: deviation minus its running mean over this chainage window", 10.0, 100000.0);
  set.add("min-overlap-m", min_overlap_m, "m", "shifts leaving less common chainage are not considered", 0.01, 10000.0);
  set.add("min-peak", min_peak, "", "correlation peak below this: the shift and roll are not refined", 0.0, 1.0);
  set.add("max-second-ratio", max_second_ratio, "",
          "a second correlation peak at least this fraction of the first: ambiguous, not refined", 0.0, 1.0);
  set.add("exclusion-mm", exclusion_mm, "mm", "the second peak is sought at least this far from the first", 0.0, 10000.0);
  set.add("lowpass-mm", lowpass_mm, "mm",
          "correlation signal low-passed along the pipe by a Gaussian of this sigma (negative: that many ring spacings; 0: "
          "none)", -100.0, 10000.0);
  set.add("coarse-length-m", coarse_length_m, "m",
          "the FFT correlation uses at most this much of the overlap (its centre); bounds its memory", 0.1, 100000.0);
  set.add("window-m", window_m, "m", "windowed refinement along the pipe: window length (0: one global shift)", 0.0,
          100000.0);
  set.add("window-search-mm", window_search_mm, "mm", "each window searches +- this around its neighbour's shift", 1.0,
          10000.0);
  set.add("sectors", sectors, "", "clock sectors per window for the scans' relative ring tilt (below 4: no tilt)", 0,
          360);
  set.add("outlier-mm", outlier_mm, "mm",
          "second correlation pass without the cells whose difference is this far from its median (0: one pass)", 0.0,
          1000.0);
  set.add("icp", icp, "", "ICP refinement on the clouds: apply, check (run and report, not applied) or off");
  set.add("icp-max-distance-mm", icp_max_distance_mm, "mm", "ICP correspondence distance", 0.1, 1000.0);
  set.add("icp-iterations", icp_iterations, "", "ICP iterations", 1, 1000);
  set.add("icp-max-points", icp_max_points, "points", "points per ICP cloud (subsampled)", 100, 10000000);
  set.add("icp-max-step-mm", icp_max_step_mm, "mm", "largest axial change ICP may make to the correlation's shift",
          0.0, 1000.0);
  set.add("icp-max-roll-deg", icp_max_roll_deg, "deg", "largest roll change ICP may make", 0.0, 180.0);
  set.add("min-confidence", min_confidence, "", "cells below this confidence are not compared", 0.0, 1.0);
  set.add("smooth-sigma-mm", smooth_sigma_mm, "mm",
          "the difference map is smoothed by a Gaussian of this sigma, along and around the pipe (0: raw cells)", 0.0,
          1000.0);
  set.add("min-thickness-mm", min_thickness_mm, "mm",
          "spec: a difference (liner thickness) below this is under spec", -1000.0, 1000.0);
  set.add("min-spot-mm", min_spot_mm, "mm", "thin spots shorter or narrower than this are not listed", 0.0, 10000.0);
  set.add("max-under-pct", max_under_pct, "%", "spec: at most this share of the compared area under --min-thickness-mm",
          0.0, 100.0);
  set.add("match-distance-mm", match_distance_mm, "mm", "defects of a and b whose centres are closer are one defect",
          0.0, 10000.0);
  set.add("grow-area-pct", grow_area_pct, "%", "a matched defect whose area grew by more is grown", 0.0, 10000.0);
  set.add("grow-height-mm", grow_height_mm, "mm", "a matched defect whose height grew by more is grown", 0.0, 1000.0);
  set.add("sheet-length-m", sheet_length_m, "m", "chainage per difference-map PNG sheet", 0.1, 10000.0);
  set.add("range-mm", range_mm, "mm", "PNG colour scale: spec +- this (0: from the data)", 0.0, 1000.0);
  set.flag("force", force, "compare scans of different pipe_id");
  set.flag("no-png", no_png, "skip the PNG sheets");
  set.flag("no-exr", no_exr, "skip difference.exr");
  set.flag("no-ply", no_ply, "skip difference.ply");
  set.flag("no-vtk", no_vtk, "skip difference.vtk");
}

}  // namespace pipescan::align
