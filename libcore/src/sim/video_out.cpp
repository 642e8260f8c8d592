// pipesim's video output (sim/video_out.hpp, docs/pipesim.md#video-output).
#include "pipescan/sim/video_out.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/png.hpp"
#include "pipescan/io/video.hpp"

namespace pipescan::sim {
namespace fs = std::filesystem;

void VideoOutOptions::register_options(cli::OptionSet& set) {
  set.add("video-mbps", bit_rates_mbps, "Mbit/s",
          "also encode the left (mono) frames as video/left_<R>mbps.mp4 at each listed bit rate (e.g. 2,5,10), "
          "with video/counter.csv");
  set.add("video-codec", codec, "", "h264 (libx264; MPEG-4 part 2 when FFmpeg lacks it) or mpeg4");
  set.flag("video-overlay", overlay, "burn the distance counter into the video's top-left corner");
}

std::vector<double> VideoOutOptions::rates() const {
  std::vector<double> out;
  if (bit_rates_mbps.empty()) return out;
  std::stringstream ss(bit_rates_mbps);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double r = std::strtod(item.c_str(), &end);
    if (item.empty() || *end || !(r >= 0.05 && r <= 200))
      throw UsageError("--video-mbps: bit rates in Mbit/s between 0.05 and 200, comma-separated; got '" + item + "'");
    out.push_back(r);
  }
  if (codec != "h264" && codec != "mpeg4") throw UsageError("--video-codec: h264 or mpeg4, got '" + codec + "'");
  return out;
}

cv::Rect overlay_box(cv::Size size) {
  const int h = std::max(16, size.height / 16);
  return {0, 0, std::min(size.width, h * 6), std::min(size.height, h)};
}

void burn_overlay(cv::Mat& bgr, double distance_m) {
  const cv::Rect box = overlay_box(bgr.size());
  cv::rectangle(bgr, box, cv::Scalar(0, 0, 0), cv::FILLED);
  char text[32];
  std::snprintf(text, sizeof text, "%.3f m", distance_m);
  const double scale = box.height / 34.0;  // Hershey simplex: ~22 px of digit per unit scale
  const int thick = std::max(1, int(std::lround(box.height / 14.0)));
  cv::putText(bgr, text, cv::Point(box.height / 4, box.height * 3 / 4), cv::FONT_HERSHEY_SIMPLEX, scale,
              cv::Scalar(255, 255, 255), thick, cv::LINE_AA);
}

cv::Mat video_frame(const cv::Mat& rendered) {
  cv::Mat eight = rendered, bgr;
  if (rendered.depth() == CV_16U) rendered.convertTo(eight, CV_8U, 255.0 / 65535.0);
  if (eight.channels() == 1) cv::cvtColor(eight, bgr, cv::COLOR_GRAY2BGR);
  else bgr = eight.clone();
  return bgr;
}

namespace {

std::string rate_name(double r) {
  std::string s = io::format_double(r);
  for (char& c : s)
    if (c == '.') c = 'p';
  return "video/left_" + s + "mbps.mp4";
}

void write_counter(const std::string& path, const std::vector<double>& t_s, const std::vector<double>& distance_m) {
  std::vector<deploy::OdomSample> rows;
  // Microsecond stamps, as frames.csv has them.
  for (size_t i = 0; i < t_s.size(); ++i) rows.push_back({std::round((t_s[i] - t_s.front()) * 1e6) / 1e6, distance_m[i]});
  deploy::write_odometry_csv(path, rows);
}

}  // namespace

VideoOutResult write_videos(const std::string& P, const std::vector<long>& frames, const std::vector<double>& t_s,
                            const std::vector<double>& distance_m, double fps, const VideoOutOptions& opt) {
  VideoOutResult r;
  const std::vector<double> rates = opt.rates();
  if (rates.empty() || frames.empty()) return r;
  fs::create_directories(P + "video");
  write_counter(P + "video/counter.csv", t_s, distance_m);
  for (double rate : rates) {
    const std::string name = rate_name(rate), path = P + name;
    std::unique_ptr<io::VideoWriter> w;
    for (size_t i = 0; i < frames.size(); ++i) {
      cv::Mat bgr = video_frame(io::read_image(P + "frames/left/" + deploy::frame_file_name(frames[i])));
      if (opt.overlay) burn_overlay(bgr, distance_m[i]);
      r.frame_size = bgr.size();
      if (!w) w = std::make_unique<io::VideoWriter>(path, bgr.size(), io::VideoEncoding{opt.codec, rate, fps});
      w->write(bgr);
    }
    w->finish();
    r.codec = w->codec();
    r.files.push_back(name);
    const double seconds = double(frames.size()) / fps;
    r.bytes_per_s.push_back(double(fs::file_size(path)) / seconds);
    log::info(name + ": " + std::to_string(frames.size()) + " frames, " + r.codec + " at " + io::format_double(rate) +
              " Mbit/s set, " + io::format_fixed(8 * r.bytes_per_s.back() / 1e6, 2) + " Mbit/s written");
  }
  return r;
}

}  // namespace pipescan::sim
