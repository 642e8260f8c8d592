#pragma once
// fitcircle: the ring's circle in every left IR frame, by the thesis's DT search, by the robust
// point fit, and (for comparison) by cv::HoughCircles. Output: one CSV row per frame and method.
#include <string>
#include <vector>

#include "pipescan/cli/harness.hpp"
#include "pipescan/io/csv.hpp"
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

// "dt,points" -> {"dt", "points"}; UsageError (naming `option`) for an unknown or no method.
std::vector<std::string> parse_circle_methods(const std::string& methods, const std::string& option = "--methods");

// A BGR or BGRA frame to grey in place (grey frames unchanged): triangulate and fitcircle.
void to_grey(cv::Mat& image);

// One left image's circles (as read: 8/16-bit grey or BGR[A]), one per method, in order. dt and
// points fit the same ridge points (Otsu on the 8-bit image unless threshold > 0). This is all
// of fitcircle's per-frame work; triangulate --circles calls it on the image it has decoded.
std::vector<Circle> fit_frame_circles(const cv::Mat& image, const std::vector<std::string>& methods, double threshold);

// circles.csv: frame,t_s,method,xc_px,yc_px,r_px,rms_px,ok (one row per frame and method),
// published atomically by commit().
class CirclesCsv {
 public:
  explicit CirclesCsv(const std::string& path);
  void add(long frame, double t_s, const std::vector<std::string>& methods, const std::vector<Circle>& circles);
  void commit() { out_.commit(); }

 private:
  io::CsvWriter out_;
};

// Reads <deployment>/frames (left camera), writes `out_csv`:
//   frame,t_s,method,xc_px,yc_px,r_px,rms_px,ok
// Returns the number of frames skipped (unreadable images).
long run_fitcircle(const std::string& deployment, const std::string& out_csv, const FitcircleOptions& options);

}  // namespace pipescan::profile
