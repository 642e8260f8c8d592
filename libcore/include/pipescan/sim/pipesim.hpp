#pragma once
// pipesim: a scene file -> a complete deployment folder (docs/layout.md)
// plus truth/ (docs/pipesim.md). The folder is assembled beside the target as
// "<out>.partial" and renamed into place only when complete, so a killed run never leaves
// a deployment that looks finished.
#include <nlohmann/json.hpp>
#include <string>

#include "pipescan/cli/harness.hpp"
#include "pipescan/sim/video_out.hpp"

namespace pipescan::sim {

struct PipesimOptions {
  long seed = 1;              // the run: slip, wobble, sensor noise, RFID run-to-run
  std::string stage;          // empty: the scene's
  long frames_max = 0;        // 0: every frame of the run
  double frames_from_m = -1e9;  // render only while the true chainage is in [from, to]
  double frames_to_m = 1e9;     // (the defaults: the whole run)
  bool no_frames = false;     // no images (and no calibration): an RFID/odometry-only run
  bool no_rgb = false;
  double fps = 0;             // 0: the scene's
  int threads = 0;            // 0: one per core
  bool force = false;         // replace a non-empty output folder
  int png_compression = 1;    // zlib level for the PNGs (1: fast)
  bool no_truth_maps = false; // skip truth/radius_map.csv (and the liner map)
  int checkerboard = 0;       // rendered chessboard views in calib/checkerboard/ (0: none)
  VideoOutOptions video;      // video/ output of the left frames (none by default)

  void register_options(cli::OptionSet& set);
};

// Runs the simulation; returns a summary (also what the sidecar records as "summary").
nlohmann::json run_pipesim(const std::string& scene_path, const std::string& out_dir, const PipesimOptions& opt);

}  // namespace pipescan::sim
