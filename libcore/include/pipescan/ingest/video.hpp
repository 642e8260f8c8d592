#pragma once
// ingest of CCTV video (MP4, AVI, MKV through OpenCV's FFmpeg backend) into a mono deployment:
// every frame to frames/left/ by its presentation time, the distance from a counter log
// (time -> metres) or from the on-screen counter read by tesseract (docs/ingest.md#video).
#include <nlohmann/json.hpp>
#include <string>

#include "pipescan/cli/harness.hpp"

namespace pipescan::ingest {

struct IngestOptions;

struct VideoOptions {
  std::string counter;          // counter log CSV: t_s (s from the video's first frame), distance_m
  std::string overlay_box;      // "x,y,w,h": read the distance from this box of every frame
  std::string mask_box;         // "x,y,w,h": blacked out in the frames written (an overlay's text)
  double overlay_max_speed_mps = 1.0;  // the plausibility bound of the overlay's readings
  double overlay_tolerance_m = 0.002;  // what the counter's last digit and OCR may be off by
  bool overlay_allow_reverse = false;  // accept a counter that runs backwards (reversing)

  void register_options(cli::OptionSet& set);
};

// A video container by its first bytes: ISO BMFF (MP4/MOV: "ftyp" at byte 4), RIFF AVI, or
// EBML (Matroska/WebM).
bool is_video_file(const std::string& path);

// The video -> a mono deployment. Needs opt.calib (a mono calib/stereo.yml) and one distance
// source; returns the summary the sidecar records.
nlohmann::json run_video_ingest(const std::string& video, const std::string& out_dir, const IngestOptions& opt);

}  // namespace pipescan::ingest
