// The deployment folder: which parts it holds, where they live, and a precise message for
// the part a tool needs and does not find (a deployment may legitimately hold only some).
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/plausibility.hpp"

namespace fs = std::filesystem;

namespace pipescan::deploy {

namespace {

struct PartInfo {
  const char* name;         // short label (describe, part_name)
  const char* description;  // what the part is, for "no <description>" messages
  const char* rel;          // file or folder relative to the deployment
  bool is_dir;
};

const PartInfo& info(Part p) {
  static const PartInfo table[] = {
      {"deployment.yml", "deployment metadata", "deployment.yml", false},
      {"calibration", "stereo calibration", "calib/stereo.yml", false},
      {"checkerboard", "checkerboard images", "calib/checkerboard", true},
      {"frames", "camera frames", "frames/frames.csv", false},
      {"encoder", "wheel encoder log", "odometry/encoder.csv", false},
      {"laser", "laser distance log", "odometry/laser.csv", false},
      {"cmd", "commanded speed log", "odometry/cmd.csv", false},
      {"rfid reads", "RFID read log", "rfid/reads.csv", false},
      {"rfid tags", "RFID tag positions", "rfid/tags.csv", false},
      {"truth", "ground truth", "truth", true},
      {"imu", "inclinometer log", "odometry/imu.csv", false},
  };
  const auto i = static_cast<size_t>(p);
  if (i >= sizeof table / sizeof table[0]) throw std::invalid_argument("unknown deployment part");
  return table[i];
}

bool is_file(const std::string& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec);
}
bool is_dir(const std::string& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}

}  // namespace

const char* part_name(Part p) { return info(p).name; }

std::string frame_file_name(long frame) {
  // The contract fixes six digits; a number that does not fit cannot name a contract file.
  if (frame < 0 || frame > 999999)
    throw std::out_of_range("frame number " + std::to_string(frame) + " does not fit the 6-digit file name");
  char buf[16];
  std::snprintf(buf, sizeof buf, "%06ld.png", frame);
  return buf;
}

Deployment Deployment::open(const std::string& dir) {
  std::string d = dir;
  // Strip trailing slashes so paths join cleanly and messages show the folder once.
  while (d.size() > 1 && d.back() == '/') d.pop_back();
  std::error_code ec;
  fs::file_status st = fs::status(d, ec);
  if (ec || !fs::exists(st)) {
    const int e = ec ? ec.value() : ENOENT;
    throw DataError(d, std::string("cannot open deployment folder: ") + std::strerror(e));
  }
  if (!fs::is_directory(st)) throw DataError(d, "not a directory (expected a deployment folder)");
  Deployment out;
  out.dir_ = d;
  return out;
}

std::string Deployment::path(Part p) const { return dir_ + "/" + info(p).rel; }

std::string Deployment::camera_dir(Camera cam) const {
  switch (cam) {
    case Camera::Left: return dir_ + "/frames/left";
    case Camera::Right: return dir_ + "/frames/right";
    case Camera::Rgb: return dir_ + "/frames/rgb";
  }
  throw std::invalid_argument("unknown camera");
}

std::string Deployment::frame_path(Camera cam, long frame) const {
  return camera_dir(cam) + "/" + frame_file_name(frame);
}

namespace {

// A mono calibration (`mono: 1`) takes frames/left alone; an unreadable calibration counts as
// stereo here (its own check reports it).
bool calib_says_mono(const Deployment& d) {
  if (!is_file(d.path(Part::Calib))) return false;
  try {
    return read_stereo_yml(d.path(Part::Calib)).mono;
  } catch (const std::exception&) {
    return false;
  }
}

// The first piece of a part that is missing, relative to the folder ("" when complete).
std::string first_missing(const Deployment& d, Part p) {
  const PartInfo& pi = info(p);
  switch (p) {
    case Part::Checkerboard:
      if (!is_dir(d.path(p))) return "calib/checkerboard/";
      if (!is_dir(d.path(p) + "/left")) return "calib/checkerboard/left/";
      if (!is_dir(d.path(p) + "/right")) return "calib/checkerboard/right/";
      return "";
    case Part::Frames:
      if (!is_file(d.path(p))) return "frames/frames.csv";
      if (!is_dir(d.camera_dir(Camera::Left))) return "frames/left/";
      if (!is_dir(d.camera_dir(Camera::Right)) && !calib_says_mono(d)) return "frames/right/";
      return "";
    default:
      if (pi.is_dir) return is_dir(d.path(p)) ? "" : std::string(pi.rel) + "/";
      return is_file(d.path(p)) ? "" : pi.rel;
  }
}

}  // namespace

bool Deployment::has(Part p) const { return first_missing(*this, p).empty(); }

void Deployment::require(Part p, const std::string& needed_by) const {
  const std::string missing = first_missing(*this, p);
  if (missing.empty()) return;
  throw DataError(dir_, std::string("no ") + info(p).description + " (missing " + missing + "), which " +
                            needed_by + " needs");
}

// Loaders do not know the calling tool; tools that want their name in the message call
// require() themselves first.
DeploymentMeta Deployment::meta() const {
  require(Part::Meta, "this tool");
  return read_deployment_yml(path(Part::Meta));
}
StereoCalib Deployment::calib() const {
  require(Part::Calib, "this tool");
  return read_stereo_yml(path(Part::Calib));
}
std::vector<FrameStamp> Deployment::frames() const {
  require(Part::Frames, "this tool");
  return read_frames_csv(path(Part::Frames));
}
std::vector<OdomSample> Deployment::encoder() const {
  require(Part::Encoder, "this tool");
  std::vector<OdomSample> rows = read_odometry_csv(path(Part::Encoder));
  check_encoder_plausible(path(Part::Encoder), rows);
  return rows;
}
std::vector<OdomSample> Deployment::laser() const {
  require(Part::Laser, "this tool");
  return read_odometry_csv(path(Part::Laser));
}
std::vector<SpeedCmd> Deployment::cmd() const {
  require(Part::Cmd, "this tool");
  return read_cmd_csv(path(Part::Cmd));
}
std::vector<RfidRead> Deployment::reads() const {
  require(Part::Reads, "this tool");
  return read_reads_csv(path(Part::Reads));
}
std::vector<ImuSample> Deployment::imu() const {
  require(Part::Imu, "this tool");
  return read_imu_csv(path(Part::Imu));
}

std::vector<TagPosition> Deployment::tags() const {
  require(Part::Tags, "this tool");
  return read_tags_csv(path(Part::Tags));
}

std::vector<std::string> Deployment::describe() const {
  static const Part all[] = {Part::Meta,    Part::Calib, Part::Checkerboard, Part::Frames, Part::Encoder,
                             Part::Laser,   Part::Cmd,   Part::Imu,          Part::Reads,  Part::Tags,
                             Part::Truth};
  std::vector<std::string> lines;
  for (Part p : all) {
    const PartInfo& pi = info(p);
    const std::string missing = first_missing(*this, p);
    std::string where = std::string(pi.rel) + (pi.is_dir ? "/" : "");
    if (p == Part::Frames) {
      const std::string ir = calib_says_mono(*this) ? "left/" : "left/ right/";
      where += missing.empty() && is_dir(camera_dir(Camera::Rgb)) ? " (+ " + ir + " rgb/)" : " (+ " + ir + ")";
    } else if (p == Part::Checkerboard) {
      where += missing.empty() && is_dir(path(p) + "/rgb") ? " (left/ right/ rgb/)" : " (left/ right/)";
    }
    // A part that is there but incomplete is worth a word: its absence would otherwise surprise.
    const bool partly = !missing.empty() &&
                        ((p == Part::Frames && (is_file(path(p)) || is_dir(camera_dir(Camera::Left)) ||
                                                is_dir(camera_dir(Camera::Right)))) ||
                         (p == Part::Checkerboard && is_dir(path(p))));
    if (partly) where += ", missing " + missing;
    std::string name = pi.name;
    name.resize(std::max<size_t>(name.size() + 1, 17), ' ');
    lines.push_back(std::string("  [") + (missing.empty() ? "x" : " ") + "] " + name + where);
  }
  return lines;
}

}  // namespace pipescan::deploy
