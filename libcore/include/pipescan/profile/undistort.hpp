#pragma once
// `undistort`: the rectification of the IR pair as a file, rectified images when asked, and
// point-level undistortion for the fast path (docs/profiling.md#undistort).
//   rectification.yml       cv::stereoRectify of calib/stereo.yml (StereoRig, the same one
//                           triangulate uses): R1 R2 P1 P2 Q, focal, baseline, valid ROIs
//   --images                left/ right/ NNNNNN.png: cv::remap through the rig's tables
//   --rgb                   rgb/ NNNNNN.png: undistorted with K3 D3, camera matrix K3 kept
//   --points <csv>          points_rectified.csv: camera,u,v -> u_rect,v_rect (StereoRig::rectify;
//                           rgb: undistorted pixel in K3)
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/profile/stereo.hpp"

namespace pipescan::cli {
class OptionSet;
}

namespace pipescan::profile {

struct UndistortOptions {
  bool images = false;       // rectified left/right PNGs
  bool rgb = false;          // undistorted RGB PNGs too (implies images)
  long frames_max = 0;       // 0: all
  double alpha = 0;          // stereoRectify's free scaling: -1 (OpenCV's default) or [0, 1]
  std::string points;        // CSV camera,u,v to map ("" none)
  int threads = 0;           // 0: one per core
  int png_compression = 1;   // zlib level of the written PNGs

  void register_options(cli::OptionSet& set);
  void check() const;        // UsageError for an alpha in (-1, 0)
};

// Distorted pixels of the RGB camera -> undistorted pixels with the same camera matrix K3
// (what cv::undistort's images show), through the polished undistort_normalized.
std::vector<cv::Point2d> undistort_rgb(const deploy::StereoCalib& calib, const std::vector<cv::Point2d>& px);

// One point of a --points CSV. camera: 1 left, 2 right, 3 rgb.
struct PixelQuery {
  int camera = 1;
  double u = 0, v = 0;
};
// Reads a `camera,u,v` CSV (camera left|right|rgb, u v inside that camera's image of
// `calib`). Throws DataError naming file, line and column.
std::vector<PixelQuery> read_pixel_queries(const std::string& path, const deploy::StereoCalib& calib);

// <path> as cv::FileStorage YAML, atomically: the rig's rectification and where it came from.
void write_rectification_yml(const std::string& path, const StereoRig& rig, const deploy::StereoCalib& calib,
                             const std::string& source);

// The whole tool: checks everything (calibration, frames.csv against frames/, image sizes, the
// points CSV) before any output; writes images, then points_rectified.csv, then
// rectification.yml last (the pipeline's target). A fatal error part-way removes the images
// already written. Returns a summary for the sidecar.
nlohmann::json run_undistort(const std::string& deployment, const std::string& out_dir, const UndistortOptions& options);

}  // namespace pipescan::profile
