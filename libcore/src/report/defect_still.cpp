// The report's RGB still at each listed defect (report/engineering.hpp, defect_stills): the
// colour frame of the ring nearest the defect's peak, cropped around the defect's extent
// projected into the colour camera, with that extent outlined.
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/image_write.hpp"
#include "pipescan/io/png.hpp"
#include "pipescan/report/engineering.hpp"

namespace fs = std::filesystem;

namespace pipescan::report {

namespace {
struct RingGeometry {
  double chainage_m = 0, centre_x_mm = 0, centre_y_mm = 0, ahead_mm = 0, roll_deg = 0;
};

std::map<long, RingGeometry> ring_geometry(const std::string& derived_dir) {
  std::map<long, RingGeometry> m;
  const std::string path = derived_dir + "/rings/rings.csv";
  if (!fs::exists(path)) return m;
  io::CsvReader r(path, {"frame", "t_s", "distance_m", "chainage_m"});
  const int cx = r.column_index("centre_x_mm"), cy = r.column_index("centre_y_mm"), ah = r.column_index("ahead_mm"),
            roll = r.column_index("roll_deg");
  if (cx < 0 || cy < 0 || ah < 0) return m;
  while (r.next()) {
    RingGeometry g;
    g.chainage_m = r.number(3);
    g.centre_x_mm = r.number(size_t(cx));
    g.centre_y_mm = r.number(size_t(cy));
    g.ahead_mm = r.number(size_t(ah));
    if (roll >= 0 && !r.empty_cell(size_t(roll))) g.roll_deg = r.number(size_t(roll));
    m[long(r.integer(0))] = g;
  }
  return m;
}

// A wall point at `clock_deg`, radius r_mm and `axial_mm` ahead of the ring, in the left IR
// camera's frame: raycast's pipe frame undone (roll, the mirror of direction -1, the ring's
// centre); the pipe axis taken along the optical axis (pitch and yaw of a few degrees move the
// point by less than the crop's margin).
cv::Point3d camera_point(const RingGeometry& g, int direction, double clock_deg, double r_mm, double axial_mm) {
  const double th = clock_deg * M_PI / 180, X = r_mm * std::sin(th), Y = -r_mm * std::cos(th);
  const double rho = direction * g.roll_deg * M_PI / 180, cr = std::cos(rho), sr = std::sin(rho);
  const double X0 = X * cr + Y * sr, Y0 = Y * cr - X * sr;
  return {X0 * (direction < 0 ? -1 : 1) + g.centre_x_mm, Y0 + g.centre_y_mm, g.ahead_mm + axial_mm};
}
}  // namespace

std::vector<DefectStill> defect_stills(const std::string& deployment_dir, const std::string& derived_dir,
                                       const SectionData& sections, const std::vector<DefectRow>& defects,
                                       double nominal_mm, int direction) {
  std::vector<DefectStill> out;
  if (defects.empty() || sections.rows.empty()) return out;
  const deploy::Deployment dep = deploy::Deployment::open(deployment_dir);
  if (!dep.has(deploy::Part::Calib)) {
    for (const DefectRow& d : defects) out.push_back({d.id, -1, "", {}, "no calibration (calib/stereo.yml) to place it in a colour frame"});
    return out;
  }
  const deploy::StereoCalib cal = dep.calib();
  const std::map<long, RingGeometry> geo = ring_geometry(derived_dir);
  const cv::Matx33d R3 = cal.R3;
  cv::Mat rvec;
  cv::Rodrigues(cv::Mat(R3), rvec);
  const cv::Mat tvec = (cv::Mat_<double>(3, 1) << cal.T3[0], cal.T3[1], cal.T3[2]);
  for (const DefectRow& d : defects) {
    DefectStill st;
    st.defect_id = d.id;
    const SectionRow* best = &sections.rows.front();
    for (const SectionRow& s : sections.rows)
      if (std::fabs(s.chainage_m - d.peak_chainage_m) < std::fabs(best->chainage_m - d.peak_chainage_m)) best = &s;
    st.frame = best->frame;
    const std::string img_path = dep.frame_path(deploy::Camera::Rgb, st.frame);
    auto g = geo.find(st.frame);
    if (g == geo.end() || !fs::exists(img_path) || !std::isfinite(d.clock_start_deg) || !std::isfinite(d.clock_end_deg)) {
      st.note = !fs::exists(img_path) ? "no colour frame (" + fs::path(img_path).filename().string() + ")" : "no ring geometry";
      out.push_back(st);
      continue;
    }
    cv::Mat img = io::read_image(img_path);
    if (img.depth() != CV_8U) img.convertTo(img, CV_8U, 1.0 / 256);
    if (img.channels() == 1) cv::cvtColor(img, img, cv::COLOR_GRAY2BGR);
    if (img.channels() == 4) cv::cvtColor(img, img, cv::COLOR_BGRA2BGR);
    // The extent's outline: clock start -> end at the near and far chainage, on the nominal wall.
    double span = std::fmod(d.clock_end_deg - d.clock_start_deg + 360.0, 360.0);
    const double ch0 = (d.chainage_start_m - g->second.chainage_m) * 1000 * direction,
                 ch1 = (d.chainage_end_m - g->second.chainage_m) * 1000 * direction;
    std::vector<cv::Point3d> outline;
    for (int k = 0; k <= 12; ++k) outline.push_back(camera_point(g->second, direction, d.clock_start_deg + span * k / 12, nominal_mm / 2, ch0));
    for (int k = 12; k >= 0; --k) outline.push_back(camera_point(g->second, direction, d.clock_start_deg + span * k / 12, nominal_mm / 2, ch1));
    std::vector<cv::Point2d> px;
    cv::projectPoints(outline, rvec, tvec, cv::Mat(cal.K3), cal.D3, px);
    std::vector<cv::Point> poly;
    for (const cv::Point2d& p : px)
      if (std::isfinite(p.x) && std::isfinite(p.y)) poly.push_back(cv::Point(int(std::lround(p.x)), int(std::lround(p.y))));
    if (poly.size() < 3) {
      st.note = "the defect projects outside the colour frame";
      out.push_back(st);
      continue;
    }
    cv::Rect box = cv::boundingRect(poly);
    // Context around the extent: at least 120 px each side, so the wall around it shows.
    const int margin = std::max(120, std::max(box.width, box.height) / 2);
    box = cv::Rect(box.x - margin, box.y - margin, box.width + 2 * margin, box.height + 2 * margin) & cv::Rect(0, 0, img.cols, img.rows);
    if (box.width < 8 || box.height < 8) {
      st.note = "the defect projects outside the colour frame";
      out.push_back(st);
      continue;
    }
    cv::Mat crop = img(box).clone();
    std::vector<cv::Point> shifted;
    for (const cv::Point& p : poly) shifted.push_back(p - box.tl());
    cv::polylines(crop, std::vector<std::vector<cv::Point>>{shifted}, true, cv::Scalar(0, 230, 255), 2, cv::LINE_AA);
    const double k = 320.0 / std::max(crop.cols, crop.rows);
    if (k < 1) cv::resize(crop, crop, cv::Size(), k, k, cv::INTER_AREA);
    const std::vector<unsigned char> png = io::encode_png(crop);
    st.png = {"still_defect_" + std::to_string(d.id) + ".png", std::string(png.begin(), png.end())};
    st.title = "defect " + std::to_string(d.id) + ": " + d.severity + " " + d.type + " at " + fixed_text(d.peak_chainage_m, 3) +
               " m, " + d.peak_clock + "; colour frame " + std::to_string(st.frame) + ", extent outlined";
    out.push_back(st);
  }
  return out;
}

}  // namespace pipescan::report
