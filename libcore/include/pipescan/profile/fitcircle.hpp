#pragma once
// fitcircle: the ring's circle in every left IR frame, by the thesis's DT search, by the robust
// point fit, and (for comparison) by cv::HoughCircles. Output: one CSV row per frame and method.
#include <string>

#include "pipescan/cli/harness.hpp"
#include "pipescan/profile/circle_fit.hpp"

namespace pipescan::profile {

// cv::HoughCircles (gradient method) on the same image, best circle only: the baseline the
// thesis found wanting.
Circle fit_circle_hough(const cv::Mat& image, double r_min_px, double r_max_px);

struct FitcircleOptions {
  std::string methods = "dt,points";  // any of dt, points, hough, comma separated
  double threshold = 0;               // laser grey level; 0 = Otsu per frame
  long frames_max = 0;                // 0 = all frames
  void register_options(cli::OptionSet& set);
};

// Reads <deployment>/frames (left camera), writes `out_csv`:
//   frame,t_s,method,xc_px,yc_px,r_px,rms_px,ok
// Returns the number of frames skipped (unreadable images).
long run_fitcircle(const std::string& deployment, const std::string& out_csv, const FitcircleOptions& options);

}  // namespace pipescan::profile
