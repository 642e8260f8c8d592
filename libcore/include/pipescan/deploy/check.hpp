#pragma once
// Whole-folder validation behind `checkdeploy`: every present part loaded with the strict
// readers, frames.csv checked against the image folders, image size against the calibration.
// Also the checks every frame-processing tool (triangulate, undistort) makes before it writes
// anything, and its per-frame image reader, so that they refuse and skip alike.
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pipescan/deploy/deployment.hpp"

namespace pipescan::deploy {

struct CheckReport {
  std::vector<std::string> lines;     // human-readable, one finding per line
  std::vector<std::string> problems;  // the subset that are errors
};

struct CheckOptions {
  bool all_images = false;  // decode every image (slow) instead of the first and last
};

CheckReport check_deployment(const std::string& dir, const CheckOptions& options);

// The frames a tool will process: frames.csv (the first `frames_max`, 0: all) checked against
// frames/left and frames/right. Throws DataError, before any output, when an image folder is
// missing, when a folder holds images that frames.csv does not list, when most of the listed
// frames have no image pair (a few are skipped by the caller and named), or when an image has
// another size than the calibration (PNG headers, no decoding; frames/rgb too when `rgb` and
// the folder exists). The caller has required Part::Calib and Part::Frames.
std::vector<FrameStamp> frames_to_process(const Deployment& d, const StereoCalib& calib, long frames_max, bool rgb);

// What a frame file's first bytes say: "empty image file", "JPEG data, not a PNG", "unreadable
// image" (any other non-PNG), or "" for a PNG signature (nothing is decoded).
std::string frame_file_problem(const std::string& path);

// One frame image as stored (8/16-bit, grey or colour). Empty, with `why` set to "missing image",
// one of frame_file_problem's reasons or "unreadable image", when it cannot be had (the caller
// skips the frame); throws DataError when its size is not width x height.
cv::Mat read_frame_image(const std::string& path, int width, int height, std::string& why);

// Frames a tool skipped, named as "000123 (missing image)": kept for the sidecar's summary and
// listed (the first 20) in one warning at the end of the run.
struct SkippedFrames {
  std::vector<std::string> names;
  void add(long frame, const std::string& why);
  std::string list() const;  // "000003 (missing image), 000005 (unreadable image)[, ...]"
  void warn() const;         // "<n> frame(s) skipped: <list>", when any
  void warn(const std::string& what) const;  // "<n> frame(s) <what>: <list>", when any
};

// Width and height from a PNG header (no decoding); false when the file is not a PNG.
bool png_size(const std::string& path, int& width, int& height);

}  // namespace pipescan::deploy
