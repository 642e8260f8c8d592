#include "pipescan/deploy/check.hpp"

#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <set>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"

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
      cv::Mat img = cv::imread(path, cv::IMREAD_UNCHANGED);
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
           (c.laser_plane ? ", laser plane given" : "");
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
  return r;
}

}  // namespace pipescan::deploy
