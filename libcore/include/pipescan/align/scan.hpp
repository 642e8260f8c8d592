#pragma once
// One scan of align-scans (docs/align.md, step 1): its deployment, ring profiles and best pose
// source, and its grid with every ring at that pose source's chainage.
#include <map>
#include <string>

#include "pipescan/align/options.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/poses.hpp"
#include "pipescan/map/grid.hpp"

namespace pipescan::align {

// A pose source resolved for one scan.
struct PoseSource {
  std::string name;  // pf | slam | encoder | file
  std::string path;  // the file read (encoder: odometry/encoder.csv)
};
// The best pose source of a deployment: explicit file, <derived>/poses/pf.csv, slam.csv,
// odometry/encoder.csv. Throws DataError listing what was looked for when none exists.
PoseSource best_pose_source(const std::string& deployment, const std::string& derived, const std::string& explicit_file);

// Pose track of one scan in camera chainage, with the name of its source.
struct Scan {
  std::string deployment, derived, rings_dir;
  deploy::DeploymentMeta meta;
  PoseSource pose;
  deploy::PoseTrack track;
  std::map<long, double> file_chainage;  // rings.csv's chainage_m per frame (the cloud's z)
  std::map<long, double> t_of_frame;     // ring times
  std::map<long, double> ahead_of_frame; // rings.csv's ahead_mm (0 when absent)
  deploy::PoseTrack encoder, truth;      // for the chainage-error plot: the encoder's track, truth/pose.csv (simulator)
  double std_max_m = 0, std_mean_m = 0;  // pose uncertainty over the rings
};

// The scan of `deployment` (derived folder: `derived`, default <deployment>/derived; pose file:
// `poses`, default the best pose source). Throws DataError when its rings are missing.
Scan open_scan(const std::string& deployment, const std::string& derived, const std::string& poses);

// The scan's grid, each ring at its pose source's chainage plus `shift_m`.
map::Grid load_scan_grid(const Scan& scan, const AlignOptions& options, double shift_m);

}  // namespace pipescan::align
