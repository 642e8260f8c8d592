#pragma once
// ingest: robot logs (ROS 1 bags, ROS 2 MCAP and .db3 bags; several files = one run) -> a
// deployment folder (docs/layout.md), streamed. The folder is assembled as "<out>.partial"
// beside the target and renamed into place only when complete: a failed run publishes nothing.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipescan/cli/harness.hpp"
#include "pipescan/ingest/video.hpp"

namespace pipescan::ingest {

struct IngestOptions {
  std::string topic_map;          // "" = the rules of docs/ingest.md
  std::string template_path;      // deployment.yml template ("" = built from the options below)
  std::string calib;              // calib/stereo.yml to use ("" = from the bag's CameraInfo)
  std::string rfid_csv;           // a reader's CSV export: the reads, instead of the bags' RFID topic
  std::string pipe_id;            // without a template: "" = the first bag's file name stem
  std::string stage = "survey";
  double nominal_diameter_mm = 0;  // without a template: required
  double stereo_tolerance_ms = 5;  // left/right (and RGB) stamps further apart are not a pair
  int png_compression = 1;
  int threads = 0;
  bool allow_truncated = false;
  bool force = false;
  VideoOptions video;             // a video input (MP4, AVI, MKV) instead of bags

  void register_options(cli::OptionSet& set);
};

// Runs the conversion; returns the summary the sidecar records.
nlohmann::json run_ingest(const std::vector<std::string>& bags, const std::string& out_dir, const IngestOptions& opt);

}  // namespace pipescan::ingest
