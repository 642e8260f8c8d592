#pragma once
// The on-screen distance counter of CCTV video, read by tesseract (the CLI, Debian's
// tesseract-ocr) from a box of each frame, and a plausibility filter over the readings: the
// counter moves monotonically and no faster than the robot can (docs/ingest.md#video).
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace pipescan::ingest {

struct OverlayReading {
  double t_s = 0;
  std::string text;       // what tesseract read (trimmed)
  bool parsed = false;    // text holds a number
  double distance_m = 0;
  bool accepted = false;  // parsed and plausible
};

// "x,y,w,h" in pixels, inside a frame of `frame`; UsageError naming `option` otherwise.
cv::Rect parse_overlay_box(const std::string& spec, cv::Size frame, const std::string& option = "--overlay-box");

// The crop prepared for OCR: grey, scaled up 3x, dark text on white, with a margin.
cv::Mat prepare_for_ocr(const cv::Mat& crop_bgr);

// Runs `tesseract` once over every crop (written as PNGs into work_dir, which it then empties);
// one text per crop. Throws pipescan::Error when tesseract is not on PATH or fails.
std::vector<std::string> ocr_texts(const std::vector<cv::Mat>& crops, const std::string& work_dir);

// The first decimal number of `text` ("12.345 m", "0012.3M"), with common OCR confusions
// (O->0, l/I->1, S->5, ',' as the decimal point) mended; false when there is none.
bool parse_distance(const std::string& text, double* distance_m);

// Marks the plausible readings. First, worst first, readings off the line through their kept
// neighbours by more than tolerance_m + a 2 m/s^2 acceleration's worth are dropped (a misread
// digit); then, from the reading most others agree with, each next one (in time, either way)
// must lie within max_speed_mps x dt + tolerance_m of the last accepted, and not move
// backwards by more than tolerance_m unless allow_reverse.
void filter_plausible(std::vector<OverlayReading>& r, double max_speed_mps, double tolerance_m, bool allow_reverse);

}  // namespace pipescan::ingest
