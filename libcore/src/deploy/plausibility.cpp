#include "pipescan/deploy/plausibility.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>

#include "pipescan/core/error.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/png.hpp"

namespace pipescan::deploy {

namespace {


bool blank(const std::string& s) { return s.find_first_not_of(" \t\r") == std::string::npos; }

// The span [first, last] of a log's times, as "a..b s".
std::string span_text(double first, double last) { return io::format_double(first) + ".." + io::format_double(last) + " s"; }

}  // namespace

double median_of_finite(std::vector<double> values) {
  values.erase(std::remove_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }), values.end());
  if (values.empty()) return std::nan("");
  const size_t m = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + long(m), values.end());
  if (values.size() % 2) return values[m];
  return 0.5 * (values[m] + *std::max_element(values.begin(), values.begin() + long(m)));
}

double diameter_deviation_pct(double measured_mm, double nominal_mm) {
  return 100.0 * (measured_mm - nominal_mm) / nominal_mm;
}

long csv_row_line(const std::string& path, size_t index) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  long no = 0;
  bool header = true;
  size_t row = 0;
  while (std::getline(in, line)) {
    ++no;
    if (blank(line)) continue;
    if (header) {
      header = false;
      continue;
    }
    if (row++ == index) return no;
  }
  return 0;
}

std::string image_size_problem(long long width, long long height) {
  const long long side = io::kMaxImageSide, pixels = static_cast<long long>(io::kMaxImagePixels);
  if (width > side || height > side || width * height > pixels)
    return "an image size of at most " + std::to_string(side) + " pixels a side and " + std::to_string(pixels) +
           " pixels in all, got " + std::to_string(width) + "x" + std::to_string(height);
  return "";
}

std::string log_span_problem(double first_s, double t_s) {
  if (!(t_s - first_s <= kMaxLogSpanS))
    return "a time within " + io::format_double(kMaxLogSpanS) + " s (one day) of the log's first row (" + io::format_double(first_s) + " s), got " +
           io::format_double(t_s) + " s: a clock jump or a bad time stamp";
  return "";
}

void check_encoder_plausible(const std::string& path, const std::vector<OdomSample>& encoder) {
  if (encoder.empty())
    throw DataError(path, "at least one encoder row (t_s,distance_m), got only the header: no chainage for any frame");
  for (size_t k = 1; k < encoder.size(); ++k) {
    const double dt = encoder[k].t_s - encoder[k - 1].t_s, dd = encoder[k].distance_m - encoder[k - 1].distance_m;
    if (std::abs(dd) <= kMaxEncoderSpeedMps * dt + kEncoderStepSlackM) continue;
    throw DataError(path, csv_row_line(path, k), "distance_m",
                    "a travel of at most " + io::format_double(kMaxEncoderSpeedMps) + " m/s between rows (+" + io::format_double(kEncoderStepSlackM) +
                        " m), got " + io::format_double(dd) + " m in " + io::format_double(dt) + " s after line " +
                        std::to_string(csv_row_line(path, k - 1)) + ": a jump in the encoder log");
  }
}

void check_times_within(const std::string& path, const std::vector<double>& t, const std::string& ref_path,
                        double ref_first_s, double ref_last_s, double slack_s) {
  for (size_t i = 0; i < t.size(); ++i) {
    if (t[i] >= ref_first_s - slack_s && t[i] <= ref_last_s + slack_s) continue;
    throw DataError(path, csv_row_line(path, i), "t_s",
                    "a time within " + ref_path + "'s span " + span_text(ref_first_s, ref_last_s) + " (+-" + io::format_double(slack_s) +
                        " s), got " + io::format_double(t[i]) + " s: the logs do not cover the same run" +
                        (t[i] > ref_last_s ? " (" + ref_path + " stops early?)" : ""));
  }
}

void check_frames_covered(const std::string& frames_path, const std::vector<FrameStamp>& frames,
                          const std::string& encoder_path, const std::vector<OdomSample>& encoder) {
  if (encoder.empty() || frames.empty()) return;
  std::vector<double> t;
  t.reserve(frames.size());
  for (const FrameStamp& f : frames) t.push_back(f.t_s);
  check_times_within(frames_path, t, encoder_path, encoder.front().t_s, encoder.back().t_s, kFrameCoverageSlackS);
}

std::vector<std::string> time_span_problems(const Deployment& d) {
  std::vector<std::string> problems;
  auto times = [&](Part p) {
    std::vector<double> t;
    if (!d.has(p)) return t;
    try {
      switch (p) {
        case Part::Frames: for (const auto& f : d.frames()) t.push_back(f.t_s); break;
        case Part::Encoder: for (const auto& o : read_odometry_csv(d.path(p))) t.push_back(o.t_s); break;
        case Part::Laser: for (const auto& o : d.laser()) t.push_back(o.t_s); break;
        case Part::Cmd: for (const auto& c : d.cmd()) t.push_back(c.t_s); break;
        case Part::Imu: for (const auto& m : d.imu()) t.push_back(m.t_s); break;
        case Part::Reads: for (const auto& r : d.reads()) t.push_back(r.t_s); break;
        default: break;
      }
    } catch (const std::exception&) {
      t.clear();  // reported by the part's own check
    }
    return t;
  };
  const std::vector<double> encoder = times(Part::Encoder), frames = times(Part::Frames);
  const Part ref = !encoder.empty() ? Part::Encoder : Part::Frames;
  const std::vector<double>& rt = ref == Part::Encoder ? encoder : frames;
  if (rt.empty()) return problems;
  auto check = [&](Part p, const std::vector<double>& t, double slack) {
    try {
      check_times_within(d.path(p), t, d.path(ref), rt.front(), rt.back(), slack);
    } catch (const DataError& e) {
      problems.push_back(e.what());
    }
  };
  if (ref == Part::Encoder) check(Part::Frames, frames, kFrameCoverageSlackS);
  for (Part p : {Part::Laser, Part::Cmd, Part::Imu, Part::Reads}) check(p, times(p), kLogSpanSlackS);
  return problems;
}

namespace {
// The statistics of noise_like_image on its grid of samples, in two passes (mean, then deviation).
template <class T>
bool noise_like(const cv::Mat& img) {
  const int ystep = std::max(1, img.rows / 48), ch = img.channels();
  double sum = 0, diff = 0, top = 0;
  long n = 0;
  for (int y = 0; y + 1 < img.rows; y += ystep) {
    const T* row = img.ptr<T>(y);
    const T* below = img.ptr<T>(y + 1);
    for (int x = 0; x + 1 < img.cols; x += 4) {
      const double p = row[x * ch];
      sum += p;
      top = std::max(top, p);
      diff += std::abs(double(row[(x + 1) * ch]) - p) + std::abs(double(below[x * ch]) - p);
      ++n;
    }
  }
  const double mean = sum / double(n);
  double dev = 0;
  for (int y = 0; y + 1 < img.rows; y += ystep) {
    const T* row = img.ptr<T>(y);
    for (int x = 0; x + 1 < img.cols; x += 4) dev += std::abs(double(row[x * ch]) - mean);
  }
  dev /= double(n);
  diff /= 2.0 * double(n);
  return top > 0 && dev >= kNoiseAmplitude * top && diff >= kNoiseNeighbourRatio * dev;
}
}  // namespace

bool noise_like_image(const cv::Mat& img) {
  if (img.rows < 2 || img.cols < 2) return false;
  if (img.depth() == CV_8U) return noise_like<uint8_t>(img);
  if (img.depth() == CV_16U) return noise_like<uint16_t>(img);
  return false;
}

void check_generated_rows(const std::string& path, double t0_s, double t1_s, double step_s, const std::string& option) {
  const double rows = (t1_s - t0_s) / step_s;
  if (!(rows <= kMaxGeneratedRows))
    throw DataError(path, "times spanning at most " + io::format_fixed(kMaxGeneratedRows, 0) + " rows of " + option +
                              " " + io::format_double(step_s) + " s, got " + span_text(t0_s, t1_s) + " (" + io::format_double(std::ceil(rows)) +
                              " rows): a bad time stamp, or a larger " + option);
}

}  // namespace pipescan::deploy
