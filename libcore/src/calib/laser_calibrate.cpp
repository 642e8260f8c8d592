// calibrate --laser-of (calib/laser_calibrate.hpp).
#include "pipescan/calib/laser_calibrate.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/png.hpp"

namespace pipescan::calib {
namespace fs = std::filesystem;

namespace {

std::vector<std::string> view_names(const std::string& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  if (!fs::is_directory(dir + "/on", ec))
    throw DataError(dir, "a folder on/ of laser-on chessboard views (and off/ of the same poses, laser off)");
  for (const auto& e : fs::directory_iterator(dir + "/on"))
    if (e.path().extension() == ".png") names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

struct Collected {
  std::vector<cv::Vec3d> points;
  int used = 0;
  nlohmann::json views = nlohmann::json::array();
};

Collected collect_views(const std::string& dir, const deploy::StereoCalib& calib, const LaserCalibrateOptions& opt) {
  Collected c;
  for (const std::string& name : view_names(dir)) {
    const cv::Mat on = io::read_image(dir + "/on/" + name);
    std::error_code ec;
    const std::string off_path = dir + "/off/" + name;
    const cv::Mat off = fs::exists(off_path, ec) ? io::read_image(off_path) : cv::Mat();
    const BoardLaserView v = laser_on_board(on, off, calib.K1, calib.D1, opt.board);
    nlohmann::json j{{"view", name}, {"board_found", v.board_found}, {"points", v.points_mm.size()}};
    if (!v.note.empty()) j["note"] = v.note;
    if (v.board_found) j["corner_rms_px"] = v.corner_rms_px;
    c.views.push_back(j);
    if (v.points_mm.empty()) {
      log::warn(dir + "/on/" + name + ": " + (v.note.empty() ? "no laser points" : v.note) + "; view not used");
      continue;
    }
    c.points.insert(c.points.end(), v.points_mm.begin(), v.points_mm.end());
    ++c.used;
  }
  return c;
}

}  // namespace

nlohmann::json run_laser_calibrate(const std::string& dir, const std::string& calib_in, const std::string& out,
                                   const LaserCalibrateOptions& opt) {
  deploy::StereoCalib calib = deploy::read_stereo_yml(calib_in);
  const Collected c = collect_views(dir, calib, opt);
  if (c.used < opt.min_views)
    throw DataError(dir + "/on", "at least " + std::to_string(opt.min_views) + " views with the board and the laser line, got " +
                                     std::to_string(c.used) + " of " + std::to_string(c.views.size()));
  const PlaneFit f = fit_plane(c.points);
  if (f.points == 0) throw DataError(dir + "/on", "laser points of at least two board poses (one pose's points are a line)");
  // The plane's distance is known to about rms / sqrt(n): its diameter effect; and the change
  // from the plane the given calibration had.
  const double se_mm = f.rms_mm / std::sqrt(double(f.points));
  const cv::Vec4d shifted(f.plane[0], f.plane[1], f.plane[2], f.plane[3] - se_mm);
  const double dd_se = std::abs(diameter_change_mm(f.plane, shifted, opt.pipe_diameter_mm));
  nlohmann::json s;
  s["views"] = c.views;
  s["views_used"] = c.used;
  s["points"] = f.points;
  s["rms_mm"] = f.rms_mm;
  s["max_mm"] = f.max_mm;
  s["laser_plane"] = {f.plane[0], f.plane[1], f.plane[2], f.plane[3]};
  s["pipe_diameter_mm"] = opt.pipe_diameter_mm;
  s["diameter_std_mm"] = dd_se;
  std::string line = out + ": laser plane from " + std::to_string(c.used) + " of " + std::to_string(c.views.size()) +
                     " views, " + std::to_string(f.points) + " points, RMS " + io::format_fixed(f.rms_mm, 3) +
                     " mm (max " + io::format_fixed(f.max_mm, 3) + "); diameter std in a " +
                     io::format_fixed(opt.pipe_diameter_mm, 0) + " mm pipe " + io::format_fixed(dd_se, 3) + " mm";
  if (calib.laser_plane) {
    const double dd = diameter_change_mm(*calib.laser_plane, f.plane, opt.pipe_diameter_mm);
    s["diameter_change_from_given_mm"] = dd;
    line += ", " + io::format_fixed(dd, 3) + " mm from the given plane's";
  }
  log::info(line);
  calib.laser_plane = f.plane;
  calib.laser_cone.reset();
  deploy::write_stereo_yml(out, calib);
  return s;
}

}  // namespace pipescan::calib
