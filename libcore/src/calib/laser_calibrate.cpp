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
#include "pipescan/profile/ring_extract.hpp"
#include "pipescan/profile/triangulate.hpp"

namespace pipescan::calib {
namespace fs = std::filesystem;

LaserSurfaceChoice parse_laser_surface(const std::string& text) {
  if (text == "auto") return LaserSurfaceChoice::Auto;
  if (text == "plane") return LaserSurfaceChoice::Plane;
  if (text == "cone") return LaserSurfaceChoice::Cone;
  throw UsageError("--laser-surface: expected auto, plane or cone, got '" + text + "'");
}

namespace {

std::string mm3(double v) { return io::format_fixed(v, 3); }

std::vector<std::string> png_names(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".png") names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<std::string> view_names(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir + "/on", ec))
    throw DataError(dir, "a folder on/ of laser-on chessboard views (and off/ of the same poses, laser off)");
  return png_names(dir + "/on");
}

struct Collected {
  std::vector<cv::Vec3d> points;
  int used = 0;
  nlohmann::json views = nlohmann::json::array();
  std::string notes;  // "name: why; ..." of the views not used
};

void note_unused(std::string& notes, const std::string& name, const std::string& why) {
  notes += (notes.empty() ? "" : "; ") + name + ": " + why;
}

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
      const std::string why = v.note.empty() ? "no laser points" : v.note;
      log::warn(dir + "/on/" + name + ": " + why + "; view not used");
      note_unused(c.notes, name, why);
      continue;
    }
    c.points.insert(c.points.end(), v.points_mm.begin(), v.points_mm.end());
    ++c.used;
  }
  return c;
}

void require_views(const std::string& where, int used, size_t total, int min_views, const std::string& what,
                   const std::string& notes) {
  if (used >= min_views) return;
  throw DataError(where, "at least " + std::to_string(min_views) + " " + what + ", got " + std::to_string(used) +
                             " of " + std::to_string(total) + (notes.empty() ? "" : " (" + notes + ")"));
}

nlohmann::json cone_json(const deploy::LaserCone& c) {
  return {c.apex_mm[0], c.apex_mm[1], c.apex_mm[2], c.axis[0], c.axis[1], c.axis[2], c.half_angle_deg};
}

// The surface's diameter effects: the std from its distance's standard error `se_mm` along its
// normal, and the change from the given calibration's surface (when it has one).
struct DiameterEffect {
  double std_mm = 0;
  std::optional<double> change_from_given_mm;
};
DiameterEffect diameter_effect(const deploy::StereoCalib& given, const SurfaceChoice& s, double se_mm, double pipe_mm) {
  DiameterEffect e;
  const profile::LaserSurface fitted = s.cone ? profile::LaserSurface::cone(s.cone_fit->cone)
                                              : profile::LaserSurface::plane(s.plane.plane);
  if (s.cone) {
    deploy::LaserCone shifted = s.cone_fit->cone;
    shifted.apex_mm += shifted.axis * (se_mm / std::sin(shifted.half_angle_deg * CV_PI / 180));
    e.std_mm = std::abs(diameter_change_mm(fitted, profile::LaserSurface::cone(shifted), pipe_mm));
  } else {
    const cv::Vec4d& p = s.plane.plane;
    e.std_mm = std::abs(diameter_change_mm(p, cv::Vec4d(p[0], p[1], p[2], p[3] - se_mm), pipe_mm));
  }
  if (given.laser_plane && !s.cone) {
    e.change_from_given_mm = diameter_change_mm(*given.laser_plane, s.plane.plane, pipe_mm);
  } else if (given.laser_plane || given.laser_cone) {
    const profile::LaserSurface g = given.laser_plane ? profile::LaserSurface::plane(*given.laser_plane)
                                                      : profile::LaserSurface::cone(*given.laser_cone);
    const double d = diameter_change_mm(g, fitted, pipe_mm);
    if (std::isfinite(d)) e.change_from_given_mm = d;
  }
  return e;
}

// The summary's surface keys, the log line's tail, and the calibration written; plane_rms_mm
// only where a cone was a choice (board views, not the tube).
void record_surface(const SurfaceChoice& s, nlohmann::json& j, deploy::StereoCalib& calib, bool with_plane_rms = true) {
  j["surface"] = s.cone ? "cone" : "plane";
  j["rms_mm"] = s.rms_mm();
  j["max_mm"] = s.max_mm();
  if (with_plane_rms) j["plane_rms_mm"] = s.plane.rms_mm;
  if (s.cone_fit) j["cone_rms_mm"] = s.cone_fit->rms_mm;
  if (!s.reason.empty()) j["plane_reason"] = s.reason;
  if (s.cone) {
    j["laser_cone"] = cone_json(s.cone_fit->cone);
    calib.laser_cone = s.cone_fit->cone;
    calib.laser_plane.reset();
  } else {
    j["laser_plane"] = {s.plane.plane[0], s.plane.plane[1], s.plane.plane[2], s.plane.plane[3]};
    calib.laser_plane = s.plane.plane;
    calib.laser_cone.reset();
  }
}

std::string effect_text(const DiameterEffect& e, double pipe_mm) {
  std::string t = "diameter std in a " + io::format_fixed(pipe_mm, 0) + " mm pipe " + mm3(e.std_mm) + " mm";
  if (e.change_from_given_mm) t += ", " + mm3(*e.change_from_given_mm) + " mm from the given surface's";
  return t;
}

void record_effect(const DiameterEffect& e, double pipe_mm, nlohmann::json& j) {
  j["pipe_diameter_mm"] = pipe_mm;
  j["diameter_std_mm"] = e.std_mm;
  if (e.change_from_given_mm) j["diameter_change_from_given_mm"] = *e.change_from_given_mm;
}

nlohmann::json board_calibrate(const std::string& dir, deploy::StereoCalib& calib, const std::string& out,
                               const LaserCalibrateOptions& opt) {
  const Collected c = collect_views(dir, calib, opt);
  require_views(dir + "/on", c.used, c.views.size(), opt.min_views, "views with the board and the laser line", c.notes);
  const SurfaceChoice s = choose_surface(c.points, opt.surface, calib.laser_cone);
  if (s.plane.points == 0) throw DataError(dir + "/on", "laser points of at least two board poses (one pose's points are a line)");
  if (!s.reason.empty()) {
    const std::string msg = dir + ": a laser plane, not a cone: " + s.reason;
    opt.surface == LaserSurfaceChoice::Cone ? log::warn(msg) : log::info(msg);
  }
  // The surface's distance is known to about rms / sqrt(n): its diameter effect; and the change
  // from the surface the given calibration had.
  const double se_mm = s.rms_mm() / std::sqrt(double(s.plane.points));
  const DiameterEffect e = diameter_effect(calib, s, se_mm, opt.pipe_diameter_mm);
  nlohmann::json j;
  j["method"] = "board";
  j["views"] = c.views;
  j["views_used"] = c.used;
  j["points"] = s.plane.points;
  record_surface(s, j, calib);
  record_effect(e, opt.pipe_diameter_mm, j);
  std::string line = out + ": laser " + (s.cone ? "cone" : "plane") + " from " + std::to_string(c.used) + " of " +
                     std::to_string(c.views.size()) + " views, " + std::to_string(s.plane.points) + " points, RMS " +
                     mm3(s.rms_mm()) + " mm (max " + mm3(s.max_mm()) + ")";
  if (s.cone) {
    const deploy::LaserCone& k = s.cone_fit->cone;
    line += ", apex (" + io::format_fixed(k.apex_mm[0], 2) + ", " + io::format_fixed(k.apex_mm[1], 2) + ", " +
            io::format_fixed(k.apex_mm[2], 2) + ") mm, half-angle " + mm3(k.half_angle_deg) + " deg";
  }
  log::info(line + "; " + effect_text(e, opt.pipe_diameter_mm));
  return j;
}

// ---- calibration tube

struct TubeRings {
  std::vector<cv::Point2d> px;
  int used = 0;
  nlohmann::json images = nlohmann::json::array();
  std::string notes;
};

TubeRings collect_rings(const std::string& dir, const deploy::StereoCalib& calib) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw DataError(dir, "a folder of .png images of the laser ring in the calibration tube");
  TubeRings t;
  const profile::RingExtractOptions ro = profile::TriangulateOptions{}.ring_options();
  for (const std::string& name : png_names(dir)) {
    const cv::Mat img = io::read_image(dir + "/" + name);
    if (img.cols != calib.image_width || img.rows != calib.image_height)
      throw DataError(dir + "/" + name, "an image of the calibration's size " + std::to_string(calib.image_width) + "x" +
                                            std::to_string(calib.image_height) + ", got " + std::to_string(img.cols) +
                                            "x" + std::to_string(img.rows));
    const profile::Ring ring = profile::extract_ring(profile::red_laser_channel(img), ro);
    size_t n = 0;
    if (ring.rough.ok)
      for (const auto& s : ring.samples)
        if (s.valid) t.px.emplace_back(s.u, s.v), ++n;
    t.images.push_back({{"image", name}, {"ring_samples", n}});
    if (n < 8) {
      log::warn(dir + "/" + name + ": no laser ring found; image not used");
      note_unused(t.notes, name, "no laser ring found");
      continue;
    }
    ++t.used;
  }
  return t;
}

double on_axis_mm(const cv::Vec4d& p) { return std::abs(p[2]) > 1e-12 ? -p[3] / p[2] : 0; }

nlohmann::json tube_calibrate(const std::string& dir, deploy::StereoCalib& calib, const std::string& out,
                              const LaserCalibrateOptions& opt, const std::string& calib_in) {
  if (calib.laser_cone)
    throw DataError(calib_in, "laser_plane: a calibration tube gives a laser plane; a cone projector's cone is fitted "
                              "from board views (--laser-surface cone)");
  if (!calib.laser_plane)
    throw DataError(calib_in, "laser_plane: the nominal laser plane the tube's fit starts from");
  if (opt.surface == LaserSurfaceChoice::Cone)
    throw UsageError("--laser-surface cone: a calibration tube gives a plane (--tube-diameter-mm)");
  const TubeRings t = collect_rings(dir, calib);
  require_views(dir, t.used, t.images.size(), opt.min_tube_images, "images with the laser ring", t.notes);
  const TubeFit f = fit_plane_in_tube(t.px, calib.K1, calib.D1, opt.tube_diameter_mm, *calib.laser_plane);
  const double z_given = on_axis_mm(*calib.laser_plane), z_fit = on_axis_mm(f.plane.plane);
  // A wrong tube diameter scales the plane's distance with it: the ring's own shape cannot tell.
  if (!(std::abs(z_fit - z_given) <= opt.max_tube_shift * std::abs(z_given)))
    throw DataError(dir, "a tube of " + io::format_fixed(opt.tube_diameter_mm, 1) + " mm puts the laser plane " +
                             io::format_fixed(z_fit, 1) + " mm ahead, the given calibration's is " +
                             io::format_fixed(z_given, 1) + " mm (more than " +
                             io::format_fixed(100 * opt.max_tube_shift, 0) +
                             " % apart): the images show a tube of about " +
                             io::format_fixed(opt.tube_diameter_mm * z_given / z_fit, 0) + " mm, check --tube-diameter-mm");
  SurfaceChoice s;
  s.plane = f.plane;
  // A radial error dr at the wall is a plane distance error dr z / R.
  const double se_mm = f.plane.rms_mm / std::sqrt(double(f.plane.points)) * z_fit / (opt.tube_diameter_mm / 2);
  const DiameterEffect e = diameter_effect(calib, s, se_mm, opt.pipe_diameter_mm);
  nlohmann::json j;
  j["method"] = "tube";
  j["tube_diameter_mm"] = opt.tube_diameter_mm;
  j["images"] = t.images;
  j["images_used"] = t.used;
  j["points"] = f.plane.points;
  j["axis_offset_mm"] = {f.axis_offset_mm[0], f.axis_offset_mm[1]};
  record_surface(s, j, calib, false);
  record_effect(e, opt.pipe_diameter_mm, j);
  log::info(out + ": laser plane from the ring in a " + io::format_fixed(opt.tube_diameter_mm, 1) + " mm tube, " +
            std::to_string(t.used) + " of " + std::to_string(t.images.size()) + " images, " +
            std::to_string(f.plane.points) + " ring samples, radial RMS " + mm3(f.plane.rms_mm) + " mm (max " +
            mm3(f.plane.max_mm) + "), " + io::format_fixed(z_fit, 2) + " mm ahead on the axis (given " +
            io::format_fixed(z_given, 2) + "), tube axis (" + io::format_fixed(f.axis_offset_mm[0], 2) + ", " +
            io::format_fixed(f.axis_offset_mm[1], 2) + ") mm; " + effect_text(e, opt.pipe_diameter_mm));
  return j;
}

}  // namespace

SurfaceChoice choose_surface(const std::vector<cv::Vec3d>& pts, LaserSurfaceChoice mode,
                             const std::optional<deploy::LaserCone>& given) {
  SurfaceChoice s;
  s.plane = fit_plane(pts);
  if (mode == LaserSurfaceChoice::Plane || s.plane.points == 0) return s;
  // From the points' own start and, when the calibration has one, from its cone: the better.
  std::vector<deploy::LaserCone> starts;
  if (auto c = cone_start(pts, s.plane)) starts.push_back(*c);
  if (given) starts.push_back(*given);
  for (const auto& st : starts) {
    const ConeFit f = fit_cone(pts, st);
    if (f.points > 0 && std::isfinite(f.rms_mm) && (!s.cone_fit || f.rms_mm < s.cone_fit->rms_mm)) s.cone_fit = f;
  }
  if (!s.cone_fit) {
    s.reason = "the points' height along the plane's normal does not change with their distance from the axis "
               "(a half-angle above 89 deg), plane RMS " + mm3(s.plane.rms_mm) + " mm";
  } else if (!(s.cone_fit->rms_mm < 0.8 * s.plane.rms_mm)) {
    s.reason = "the cone explains the points no better than the plane (RMS " + mm3(s.cone_fit->rms_mm) + " against " +
               mm3(s.plane.rms_mm) + " mm, half-angle " + io::format_fixed(s.cone_fit->cone.half_angle_deg, 2) + " deg)";
  } else if (!(s.cone_fit->cone.half_angle_deg > 0.5 && s.cone_fit->cone.half_angle_deg < 89.5)) {
    s.reason = "the cone's half-angle " + io::format_fixed(s.cone_fit->cone.half_angle_deg, 2) + " deg is a plane's";
  } else {
    s.cone = true;
  }
  return s;
}

nlohmann::json run_laser_calibrate(const std::string& dir, const std::string& calib_in, const std::string& out,
                                   const LaserCalibrateOptions& opt) {
  deploy::StereoCalib calib = deploy::read_stereo_yml(calib_in);
  nlohmann::json j = opt.tube_diameter_mm > 0 ? tube_calibrate(dir, calib, out, opt, calib_in)
                                              : board_calibrate(dir, calib, out, opt);
  deploy::write_stereo_yml(out, calib);
  return j;
}

}  // namespace pipescan::calib
