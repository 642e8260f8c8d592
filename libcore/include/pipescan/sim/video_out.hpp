#pragma once
// pipesim's video output: the rendered left (mono) frames encoded as the CCTV recorder of a
// crawler would write them (H.264 or MPEG-4 part 2 at a set bit rate, io/video.hpp), with the
// distance counter's log beside it and, optionally, the counter burnt into the picture.
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pipescan/cli/harness.hpp"

namespace pipescan::sim {

struct VideoOutOptions {
  std::string bit_rates_mbps;  // "" = no video; "5" or "2,5,10": one file per rate
  std::string codec = "h264";  // h264 (libx264; MPEG-4 part 2 when FFmpeg lacks it) or mpeg4
  bool overlay = false;        // burn the counter's distance into the top-left corner

  void register_options(cli::OptionSet& set);
  std::vector<double> rates() const;  // parsed and checked (UsageError)
};

// The overlay's box in a frame of `size`: a black band at the top left holding "12.345 m".
cv::Rect overlay_box(cv::Size size);
// Draws the counter reading into `bgr` (8-bit, 3 channels) inside overlay_box.
void burn_overlay(cv::Mat& bgr, double distance_m);

// A video frame of a rendered frame: 16-bit grey to 8-bit, grey to BGR.
cv::Mat video_frame(const cv::Mat& rendered);

struct VideoOutResult {
  std::string codec;               // what was used
  std::vector<std::string> files;  // relative to the deployment folder
  std::vector<double> bytes_per_s;  // each file's size over the video's duration (what it holds)
  cv::Size frame_size;
};

// Encodes frames/left/<frame>.png of the folder P ("<dir>/") in `frames` order, at `fps`, into
// video/left_<R>mbps.mp4 per rate, and video/counter.csv (t_s from the first frame, distance_m
// the counter's reading at it).
VideoOutResult write_videos(const std::string& P, const std::vector<long>& frames, const std::vector<double>& t_s,
                            const std::vector<double>& distance_m, double fps, const VideoOutOptions& opt);

}  // namespace pipescan::sim
