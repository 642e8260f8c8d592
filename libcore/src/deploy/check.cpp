#include "pipescan/deploy/check.hpp"

#include "pipescan/core/log.hpp"

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/plausibility.hpp"
#include "pipescan/io/codecs.hpp"
#include "pipescan/io/png.hpp"

namespace fs = std::filesystem;

namespace pipescan::deploy {

namespace {

template <class F>
void try_part(CheckReport& r, const std::string& label, F&& load) {
  try {
    std::string summary = load();
    r.lines.push_back("ok    " + label + (summary.empty() ? "" : ": " + summary));
  } catch (const std::exception& e) {
    r.lines.push_back("FAIL  " + label + ": " + e.what());
    r.problems.push_back(e.what());
  }
}

// A probed frame judged by its first bytes (nothing decoded: a header claiming 60000x60000 costs
// nothing): an empty or non-PNG file, or a PNG header of another size than the calibration's.
bool probe_header(CheckReport& r, const std::string& path, int w, int h) {
  std::string msg = frame_file_problem(path);
  int pw = 0, ph = 0;
  if (msg.empty() && w && png_size(path, pw, ph) && (pw != w || ph != h))
    msg = "image is " + std::to_string(pw) + "x" + std::to_string(ph) + ", calibration expects " + std::to_string(w) +
          "x" + std::to_string(h);
  if (msg.empty()) return false;
  r.problems.push_back(path + ": " + msg);
  r.lines.push_back("FAIL  " + path + ": " + msg);
  return true;
}

// The logs against each other: frames within the encoder's span, the others within the run's.
void add_time_span_problems(CheckReport& r, const Deployment& d) {
  const std::vector<std::string> problems = time_span_problems(d);
  for (const std::string& p : problems) r.lines.push_back("FAIL  time spans: " + p);
  r.problems.insert(r.problems.end(), problems.begin(), problems.end());
}

void check_frames(CheckReport& r, const Deployment& d, const CheckOptions& opt) {
  std::vector<FrameStamp> frames;
  try_part(r, "frames/frames.csv", [&] {
    frames = d.frames();
    return std::to_string(frames.size()) + " frames";
  });
  if (frames.empty()) return;
  std::optional<StereoCalib> calib;
  if (d.has(Part::Calib)) {
    try {
      calib = d.calib();
    } catch (const std::exception&) {
      // already reported by the calibration check
    }
  }
  for (Camera cam : {Camera::Left, Camera::Right, Camera::Rgb}) {
    const std::string dir = d.camera_dir(cam);
    const std::string name = fs::path(dir).filename().string();
    if (cam == Camera::Right && calib && calib->mono) {
      r.lines.push_back("note  frames/" + name + "/: not read (mono calibration: one camera)");
      continue;
    }
    if (!fs::is_directory(dir)) {
      if (cam != Camera::Rgb) r.problems.push_back(dir + ": missing image folder");
      r.lines.push_back(std::string(cam == Camera::Rgb ? "note  " : "FAIL  ") + "frames/" + name + "/: missing");
      continue;
    }
    std::set<std::string> on_disk;
    for (const auto& entry : fs::directory_iterator(dir))
      if (entry.path().extension() == ".png") on_disk.insert(entry.path().filename().string());
    size_t missing = 0;
    std::string first_missing;
    for (const auto& f : frames) {
      std::string file = frame_file_name(f.frame);
      if (!on_disk.erase(file)) {
        if (!missing++) first_missing = file;
      }
    }
    if (missing) {
      std::string msg = dir + ": " + std::to_string(missing) + " frames listed in frames/frames.csv have no image (first: " +
                        first_missing + ")";
      r.problems.push_back(msg);
      r.lines.push_back("FAIL  frames/" + name + "/: " + msg);
    }
    if (!on_disk.empty()) {
      r.lines.push_back("note  frames/" + name + "/: " + std::to_string(on_disk.size()) +
                        " images not listed in frames.csv (ignored), e.g. " + *on_disk.begin());
    }
    // Decoding every image is slow on long runs; by default the first and last stand for all.
    std::vector<long> probe;
    if (opt.all_images) {
      for (const auto& f : frames) probe.push_back(f.frame);
    } else {
      probe = {frames.front().frame, frames.back().frame};
    }
    int w = 0, h = 0;
    if (calib) {
      w = cam == Camera::Rgb ? calib->rgb_width : calib->image_width;
      h = cam == Camera::Rgb ? calib->rgb_height : calib->image_height;
    }
    size_t bad = 0;
    for (long fr : probe) {
      std::string path = d.frame_path(cam, fr);
      if (!fs::exists(path)) continue;
      if (probe_header(r, path, w, h)) {
        ++bad;
        continue;
      }
      cv::Mat img;
      try {
        img = io::read_image(path);  // cv::imread's pixels; OpenCV's codecs only where needed
      } catch (const DataError&) {
      }
      std::string msg;
      if (img.empty()) msg = path + ": unreadable image";
      else if (w && (img.cols != w || img.rows != h))
        msg = path + ": image is " + std::to_string(img.cols) + "x" + std::to_string(img.rows) +
              ", calibration expects " + std::to_string(w) + "x" + std::to_string(h);
      if (!msg.empty()) {
        ++bad;
        r.problems.push_back(msg);
        r.lines.push_back("FAIL  " + msg);
      }
    }
    if (!missing && !bad) r.lines.push_back("ok    frames/" + name + "/: " + std::to_string(frames.size()) + " images");
  }
}

}  // namespace

CheckReport check_deployment(const std::string& dir, const CheckOptions& opt) {
  CheckReport r;
  Deployment d = Deployment::open(dir);
  for (const auto& line : d.describe()) r.lines.push_back(line);
  if (!d.has(Part::Meta)) r.problems.push_back(d.path(Part::Meta) + ": missing (every deployment needs it)");
  else try_part(r, "deployment.yml", [&] {
    auto m = d.meta();
    return m.pipe_id + ", stage " + m.stage + ", " + m.date;
  });
  if (d.has(Part::Calib)) try_part(r, "calib/stereo.yml", [&] {
    auto c = d.calib();
    return std::to_string(c.image_width) + "x" + std::to_string(c.image_height) +
           (c.mono ? ", mono (one camera)" : "") + (c.laser_plane ? ", laser plane given" : "") +
           (c.laser_cone ? ", laser cone given" : "");
  });
  if (d.has(Part::Frames)) check_frames(r, d, opt);
  auto odom = [&](Part p, const char* label, auto loader) {
    if (d.has(p)) try_part(r, label, [&] { return std::to_string((d.*loader)().size()) + " rows"; });
  };
  odom(Part::Encoder, "odometry/encoder.csv", &Deployment::encoder);
  odom(Part::Laser, "odometry/laser.csv", &Deployment::laser);
  odom(Part::Cmd, "odometry/cmd.csv", &Deployment::cmd);
  odom(Part::Imu, "odometry/imu.csv", &Deployment::imu);
  odom(Part::Reads, "rfid/reads.csv", &Deployment::reads);
  odom(Part::Tags, "rfid/tags.csv", &Deployment::tags);
  add_time_span_problems(r, d);
  return r;
}

bool png_size(const std::string& path, int& width, int& height) {
  std::ifstream f(path, std::ios::binary);
  unsigned char h[24];
  if (!f.read(reinterpret_cast<char*>(h), 24)) return false;
  static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (!std::equal(sig, sig + 8, h) || std::string(reinterpret_cast<char*>(h + 12), 4) != "IHDR") return false;
  width = int((h[16] << 24) | (h[17] << 16) | (h[18] << 8) | h[19]);
  height = int((h[20] << 24) | (h[21] << 16) | (h[22] << 8) | h[23]);
  return true;
}

std::vector<FrameStamp> frames_to_process(const Deployment& d, const StereoCalib& calib, long frames_max, bool rgb) {
  std::vector<FrameStamp> frames = d.frames();
  const std::string csv = d.path(Part::Frames);
  // A mono calibration: frames/left alone (frames/right, if any, is not read).
  const std::vector<Camera> ir =
      calib.mono ? std::vector<Camera>{Camera::Left} : std::vector<Camera>{Camera::Left, Camera::Right};
  for (Camera cam : ir)
    if (!fs::is_directory(d.camera_dir(cam)))
      throw DataError(d.camera_dir(cam), "an image folder (frames.csv lists " + std::to_string(frames.size()) + " frames)");
  const bool have_rgb = rgb && fs::is_directory(d.camera_dir(Camera::Rgb));

  // frames.csv against the folders: images the CSV does not list mean the two were not written
  // together; a few listed frames without images are skipped (and named), most of them missing
  // is a disagreement.
  std::set<long> listed;
  for (auto& f : frames) listed.insert(f.frame);
  for (Camera cam : ir) {
    size_t extra = 0;
    std::string first;
    for (const auto& e : fs::directory_iterator(d.camera_dir(cam))) {
      if (e.path().extension() != ".png") continue;
      const std::string stem = e.path().stem().string();
      char* end = nullptr;
      long k = std::strtol(stem.c_str(), &end, 10);
      if (stem.size() != 6 || *end || !listed.count(k)) {
        if (!extra++ || e.path().filename().string() < first) first = e.path().filename().string();
      }
    }
    if (extra)
      throw DataError(csv, "frames.csv to list every image of " + d.camera_dir(cam) + ", but " + std::to_string(extra) +
                               " are not listed (e.g. " + first + "): frames.csv and the folder disagree");
  }
  if (frames_max > 0 && long(frames.size()) > frames_max) frames.resize(size_t(frames_max));
  size_t absent = 0;
  for (auto& f : frames)
    if (!fs::exists(d.frame_path(Camera::Left, f.frame)) ||
        (!calib.mono && !fs::exists(d.frame_path(Camera::Right, f.frame))))
      ++absent;
  if (!frames.empty() && absent * 2 > frames.size())
    throw DataError(csv, "an image pair for most listed frames, but " + std::to_string(absent) + " of " +
                             std::to_string(frames.size()) + " have none: frames.csv and frames/ disagree");
  for (auto& f : frames)
    for (Camera cam : {Camera::Left, Camera::Right, Camera::Rgb}) {
      if (cam == Camera::Rgb && !have_rgb) continue;
      if (cam == Camera::Right && calib.mono) continue;
      const std::string p = d.frame_path(cam, f.frame);
      int w = 0, h = 0;
      if (!fs::exists(p) || !png_size(p, w, h)) continue;  // skipped (and named) when decoded
      const int ew = cam == Camera::Rgb ? calib.rgb_width : calib.image_width;
      const int eh = cam == Camera::Rgb ? calib.rgb_height : calib.image_height;
      if (w != ew || h != eh)
        throw DataError(p, "an image of " + std::to_string(ew) + "x" + std::to_string(eh) +
                               " (the calibration's size), got " + std::to_string(w) + "x" + std::to_string(h));
    }
  return frames;
}

std::string frame_file_problem(const std::string& path) {
  static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::ifstream f(path, std::ios::binary);
  unsigned char b[8] = {};
  f.read(reinterpret_cast<char*>(b), 8);
  const std::streamsize n = f.gcount();
  if (n == 0) return "empty image file";
  if (n == 8 && std::equal(sig, sig + 8, b)) return "";
  if (n >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) return "JPEG data, not a PNG";
  return "unreadable image";
}

cv::Mat read_frame_image(const std::string& path, int width, int height, std::string& why) {
  why.clear();
  if (!fs::exists(path)) {
    why = "missing image";
    return {};
  }
  // The contract's frames are PNGs: anything else is skipped by its first bytes, undecoded.
  if (why = frame_file_problem(path); !why.empty()) return {};
  cv::Mat img;
  try {
    img = io::read_image(path);  // cv::imread's pixels, faster for PNGs (io/png.hpp)
  } catch (const DataError& e) {
    log::debug(e.what());  // the reason in detail; the summary groups skips by "unreadable image"
    why = "unreadable image";
    return {};
  }
  if (img.cols != width || img.rows != height)
    throw DataError(path, "an image of " + std::to_string(width) + "x" + std::to_string(height) +
                              " (the calibration's size), got " + std::to_string(img.cols) + "x" + std::to_string(img.rows));
  return img;
}

void SkippedFrames::add(long frame, const std::string& why) {
  names.push_back(frame_file_name(frame).substr(0, 6) + " (" + why + ")");
}

std::string SkippedFrames::list() const {
  std::string out;
  for (size_t i = 0; i < names.size() && i < 20; ++i) out += (i ? ", " : "") + names[i];
  if (names.size() > 20) out += ", ...";
  return out;
}

void SkippedFrames::warn() const {
  if (!names.empty()) log::warn(std::to_string(names.size()) + " frame(s) skipped: " + list());
}

void SkippedFrames::warn(const std::string& what) const {
  if (!names.empty()) log::warn(std::to_string(names.size()) + " frame(s) " + what + ": " + list());
}

}  // namespace pipescan::deploy
