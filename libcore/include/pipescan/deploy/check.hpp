#pragma once
// Whole-folder validation behind `checkdeploy`: every present part loaded with the strict
// readers, frames.csv checked against the image folders, image size against the calibration.
#include <string>
#include <vector>

namespace pipescan::deploy {

struct CheckReport {
  std::vector<std::string> lines;     // human-readable, one finding per line
  std::vector<std::string> problems;  // the subset that are errors
};

struct CheckOptions {
  bool all_images = false;  // decode every image (slow) instead of the first and last
};

CheckReport check_deployment(const std::string& dir, const CheckOptions& options);

}  // namespace pipescan::deploy
