// The report's RGB still at each listed defect (report/engineering.hpp, defect_stills): the
// colour frame of the ring nearest the defect's peak, cropped around the defect's extent
// projected into the colour camera (deploy/ring_frame.hpp: the ring's pose, tilt included), with
// that extent outlined.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/ring_frame.hpp"
#include "pipescan/io/image_write.hpp"
#include "pipescan/io/png.hpp"
#include "pipescan/report/engineering.hpp"

namespace fs = std::filesystem;

namespace pipescan::report {

std::vector<cv::Point2d> still_outline(const deploy::StereoCalib& cal, const deploy::RingFrame& ring,
                                       const DefectRow& d, double nominal_mm) {
  const double span = std::fmod(d.clock_end_deg - d.clock_start_deg + 360.0, 360.0);
  const double ax0 = deploy::axial_mm_of(ring, d.chainage_start_m), ax1 = deploy::axial_mm_of(ring, d.chainage_end_m);
  std::vector<cv::Point3d> outline;
  for (int k = 0; k <= 12; ++k) outline.push_back(deploy::camera_point(ring, d.clock_start_deg + span * k / 12, nominal_mm / 2, ax0));
  for (int k = 12; k >= 0; --k) outline.push_back(deploy::camera_point(ring, d.clock_start_deg + span * k / 12, nominal_mm / 2, ax1));
  return deploy::project_to_camera(cal, deploy::Camera::Rgb, outline);
}

std::vector<DefectStill> defect_stills(const std::string& deployment_dir, const std::string& derived_dir,
                                       const SectionData& sections, const std::vector<DefectRow>& defects,
                                       double nominal_mm, int direction) {
  std::vector<DefectStill> out;
  if (defects.empty() || sections.rows.empty()) return out;
  const deploy::Deployment dep = deploy::Deployment::open(deployment_dir);
  if (!dep.has(deploy::Part::Calib)) {
    for (const DefectRow& d : defects) out.push_back({d.id, -1, "", {}, "no calibration (calib/stereo.yml) to place it in a colour frame", {}});
    return out;
  }
  const deploy::StereoCalib cal = dep.calib();
  const std::map<long, deploy::RingFrame> geo = deploy::read_ring_frames(derived_dir + "/rings/rings.csv", direction);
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
    st.outline_px = still_outline(cal, g->second, d, nominal_mm);
    std::vector<cv::Point> poly;
    for (const cv::Point2d& p : st.outline_px)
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
