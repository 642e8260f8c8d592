#include "pipescan/profile/fitcircle.hpp"

#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <sstream>

#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/core/memory.hpp"
#include "pipescan/deploy/check.hpp"
#include "pipescan/deploy/plausibility.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/csv.hpp"

namespace pipescan::profile {

Circle fit_circle_hough(const cv::Mat& image, double r_min_px, double r_max_px) {
  Circle out;
  cv::Mat grey = image;
  if (grey.depth() == CV_16U) grey.convertTo(grey, CV_8U, 1.0 / 257.0);
  cv::Mat blurred;
  cv::GaussianBlur(grey, blurred, cv::Size(5, 5), 1.5);
  std::vector<cv::Vec3f> circles;
  // One circle expected: a large minDist keeps only the strongest.
  cv::HoughCircles(blurred, circles, cv::HOUGH_GRADIENT, 1, double(grey.cols), 100, 30, int(r_min_px),
                   int(r_max_px));
  if (circles.empty()) return out;
  out.xc = circles[0][0];
  out.yc = circles[0][1];
  out.r = circles[0][2];
  out.ok = true;
  return out;
}

void FitcircleOptions::register_options(cli::OptionSet& set) {
  set.add("methods", methods, "", "circle methods, comma separated: dt (thesis DT search), points (robust fit), hough");
  set.add("threshold", threshold, "grey", "laser threshold grey level (0: Otsu per frame)", 0.0, 65535.0);
  set.add("frames-max", frames_max, "frames", "process only the first N frames (0: all)", 0L, 100000000L);
}

std::vector<std::string> parse_circle_methods(const std::string& list, const std::string& option) {
  std::vector<std::string> methods;
  std::stringstream ss(list);
  for (std::string m; std::getline(ss, m, ',');) {
    if (m != "dt" && m != "points" && m != "hough")
      throw UsageError(option + ": unknown method '" + m + "' (expected dt, points or hough)");
    methods.push_back(m);
  }
  if (methods.empty()) throw UsageError(option + ": expected at least one method");
  return methods;
}

void to_grey(cv::Mat& image) {
  if (image.channels() == 3) cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2GRAY);
}

std::vector<Circle> fit_frame_circles(const cv::Mat& image, const std::vector<std::string>& methods, double threshold) {
  cv::Mat img = image;
  to_grey(img);
  // dt and points fit the same ridge points (Otsu on the 8-bit image unless a threshold is
  // given): extracted once per frame.
  std::vector<cv::Point2d> ridge;
  bool have_ridge = false;
  auto ridge_points = [&]() -> const std::vector<cv::Point2d>& {
    if (!have_ridge) {
      cv::Mat g8 = img;
      if (g8.depth() == CV_16U) g8.convertTo(g8, CV_8U, 1.0 / 257.0);
      const double thr = threshold > 0 ? threshold : otsu_level(g8);
      ridge = laser_pixels(g8, thr);
      have_ridge = true;
    }
    return ridge;
  };
  // The points fit is also the DT search's seed: computed once.
  Circle points;
  bool have_points = false;
  auto points_fit = [&]() -> const Circle& {
    if (!have_points) points = fit_circle_points(ridge_points());
    have_points = true;
    return points;
  };
  std::vector<Circle> out;
  out.reserve(methods.size());
  for (const auto& m : methods) {
    if (m == "dt") {
      DtFitOptions dto;
      dto.threshold = threshold;
      out.push_back(fit_circle_dt_ridge(ridge_points(), img.size(), dto, &points_fit()));
    } else if (m == "points") {
      out.push_back(points_fit());
    } else {
      out.push_back(fit_circle_hough(img, 20, 0.5 * std::hypot(img.cols, img.rows)));
    }
  }
  return out;
}

CirclesCsv::CirclesCsv(const std::string& path)
    : out_(path, {"frame", "t_s", "method", "xc_px", "yc_px", "r_px", "rms_px", "ok"}) {}

void CirclesCsv::add(long frame, double t_s, const std::vector<std::string>& methods, const std::vector<Circle>& circles) {
  for (size_t i = 0; i < methods.size() && i < circles.size(); ++i) {
    const Circle& c = circles[i];
    out_.row({std::to_string(frame), io::format_double(t_s), methods[i], io::format_fixed(c.xc, 4),
              io::format_fixed(c.yc, 4), io::format_fixed(c.r, 4), io::format_fixed(c.rms_px, 4), c.ok ? "1" : "0"});
  }
}

long run_fitcircle(const std::string& deployment, const std::string& out_csv, const FitcircleOptions& o) {
  core::reuse_frame_buffers();  // the decoded image and the DT's buffers, frame after frame
  deploy::Deployment d = deploy::Deployment::open(deployment);
  d.require(deploy::Part::Frames, "fitcircle");
  // With a calibration, the same up-front checks as triangulate (folder vs frames.csv, image
  // sizes); without one (fitcircle needs none), frames.csv as it is and the first image's size.
  std::vector<deploy::FrameStamp> frames;
  int width = 0, height = 0;
  if (d.has(deploy::Part::Calib)) {
    const deploy::StereoCalib calib = d.calib();
    frames = deploy::frames_to_process(d, calib, o.frames_max, false);
    width = calib.image_width;
    height = calib.image_height;
  } else {
    frames = d.frames();
    if (o.frames_max > 0 && long(frames.size()) > o.frames_max) frames.resize(size_t(o.frames_max));
  }

  const std::vector<std::string> methods = parse_circle_methods(o.methods);
  CirclesCsv out(out_csv);
  log::Progress progress("fitcircle", frames.size());
  deploy::SkippedFrames skipped;
  for (const auto& f : frames) {
    const std::string path = d.frame_path(deploy::Camera::Left, f.frame);
    std::string why;
    // Without a calibration the first readable image sets the size.
    if (width == 0 && !deploy::png_size(path, width, height)) width = height = 0;
    cv::Mat img;
    if (width > 0) img = deploy::read_frame_image(path, width, height, why);
    else why = std::filesystem::exists(path) ? "unreadable image" : "missing image";
    if (!img.empty() && deploy::noise_like_image(img)) {  // as triangulate --circles skips it
      img.release();
      why = "noise-like IR image";
    }
    if (img.empty()) {
      progress.skip(why);
      skipped.add(f.frame, why);
      continue;
    }
    out.add(f.frame, f.t_s, methods, fit_frame_circles(img, methods, o.threshold));
    progress.tick();
  }
  if (skipped.names.size() == frames.size())
    throw DataError(d.path(deploy::Part::Frames),
                    "at least one readable left image (all " + std::to_string(frames.size()) + " frames skipped)");
  out.commit();
  progress.finish();
  skipped.warn();
  return long(skipped.names.size());
}

}  // namespace pipescan::profile
