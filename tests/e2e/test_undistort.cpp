// undistort end to end on a pipesim deployment with rendered chessboards and laser rings:
//  - chessboard corners found in the rectified left and right images lie on common rows;
//  - corners found in the original images and mapped at point level (--points) land where the
//    same corners are found in the rectified images (image level);
//  - a calibration off by 0.1 deg about the baseline breaks the rows (the check can fail);
//  - the laser ring's top and bottom rows (where it is tangent to the rows) agree between the
//    rectified left and right images, and with the point-level rectification of the ring.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/profile/ring_extract.hpp"
#include "pipescan/profile/stereo.hpp"
#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

constexpr int kViews = 6;
const cv::Size kPattern(9, 6);  // pipesim's board: 9x6 inner corners

std::string q(const std::string& s) { return "'" + s + "'"; }

std::string simulated() {
  const std::string scene = test::read_file(test::source_dir() + "/samples/scenes/lab-445.yml");
  return test::cached_simulation("undistort", scene,
                                 "--frames-max 3 --no-truth-maps --checkerboard " + std::to_string(kViews));
}

struct Stats {
  size_t n = 0;
  double median = 0, p95 = 0, max = 0;
};
Stats stats(std::vector<double> e) {
  Stats s;
  s.n = e.size();
  if (e.empty()) return s;
  for (auto& v : e) v = std::abs(v);
  std::sort(e.begin(), e.end());
  s.median = e[e.size() / 2];
  s.p95 = e[size_t(0.95 * double(e.size() - 1))];
  s.max = e.back();
  return s;
}

// Mean of each board row's 9 values (corner detection noise / 3): dy is in board-row order.
std::vector<double> row_means(const std::vector<double>& dy) {
  std::vector<double> m;
  for (size_t i = 0; i + 9 <= dy.size(); i += 9) {
    double s = 0;
    for (size_t k = 0; k < 9; ++k) s += dy[i + k];
    m.push_back(s / 9);
  }
  return m;
}

// findChessboardCorners (half scale first on large images) + cornerSubPix, as calibrate does.
bool corners_of(const cv::Mat& img, std::vector<cv::Point2f>& c) {
  const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK;
  cv::Mat half;
  cv::resize(img, half, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  bool found = cv::findChessboardCorners(half, kPattern, c, flags);
  if (found) {
    for (auto& p : c) p = (p + cv::Point2f(0.5f, 0.5f)) * 2.f - cv::Point2f(0.5f, 0.5f);
  } else {
    found = cv::findChessboardCorners(img, kPattern, c, flags);
  }
  if (!found) return false;
  double spacing = 1e9;
  for (int r = 0; r < kPattern.height; ++r)
    for (int k = 0; k + 1 < kPattern.width; ++k)
      spacing = std::min(spacing, double(cv::norm(c[size_t(r * 9 + k)] - c[size_t(r * 9 + k + 1)])));
  const int win = std::clamp(int(spacing * 0.4), 2, 11);
  cv::cornerSubPix(img, c, cv::Size(win, win), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 0.001));
  return true;
}

// The board's corner order is fixed up to a 180 degree turn: make `pts` follow `ref`.
void align(const std::vector<cv::Point2f>& ref, std::vector<cv::Point2f>& pts) {
  if ((ref.back() - ref.front()).dot(pts.back() - pts.front()) < 0) std::reverse(pts.begin(), pts.end());
}

cv::Mat grey(const std::string& path) {
  cv::Mat m = test::imread(path, cv::IMREAD_GRAYSCALE);
  EXPECT_FALSE(m.empty()) << path;
  return m;
}

// A deployment whose frames are the chessboard views (frame k = view k), with `calib`.
void board_deployment(const std::string& sim, const std::string& dir, const deploy::StereoCalib& calib) {
  deploy::write_stereo_yml(dir + "/calib/stereo.yml", calib);
  std::vector<deploy::FrameStamp> fr;
  for (int k = 0; k < kViews; ++k) {
    fr.push_back({k, k / 30.0});
    char view[16];
    std::snprintf(view, sizeof view, "%03d.png", k);
    for (const char* cam : {"left", "right"}) {
      fs::create_directories(dir + "/frames/" + cam);
      fs::copy_file(sim + "/calib/checkerboard/" + cam + "/" + view, dir + "/frames/" + cam + "/" + deploy::frame_file_name(k));
    }
  }
  deploy::write_frames_csv(dir + "/frames/frames.csv", fr);
}

std::vector<cv::Point2d> read_points_rectified(const std::string& path) {
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  EXPECT_EQ(line, "camera,u,v,u_rect,v_rect");
  std::vector<cv::Point2d> out;
  while (std::getline(f, line)) {
    std::stringstream s(line);
    std::string c[5];
    for (auto& x : c) std::getline(s, x, ',');
    out.emplace_back(std::stod(c[3]), std::stod(c[4]));
  }
  return out;
}

// Rows of the rectified board corners in one rectified pair folder: |y_left - y_right| per corner.
std::vector<double> board_rows(const std::string& out, std::vector<std::vector<cv::Point2f>>* left_rect = nullptr,
                               std::vector<std::vector<cv::Point2f>>* right_rect = nullptr) {
  std::vector<double> dy;
  for (int k = 0; k < kViews; ++k) {
    std::vector<cv::Point2f> l, r;
    const bool fl = corners_of(grey(out + "/left/" + deploy::frame_file_name(k)), l);
    const bool fr = corners_of(grey(out + "/right/" + deploy::frame_file_name(k)), r);
    EXPECT_TRUE(fl && fr) << "view " << k << ": no board in the rectified pair";
    if (!fl || !fr) {
      l.clear();
      r.clear();
    } else {
      align(l, r);
      for (size_t i = 0; i < l.size(); ++i) dy.push_back(l[i].y - r[i].y);
    }
    if (left_rect) left_rect->push_back(l);
    if (right_rect) right_rect->push_back(r);
  }
  return dy;
}

// Sub-pixel row of the ring where it is tangent to the rows: a parabola v(u) through the
// valid samples within `half_deg` of the image angle `at_deg` (270 top, 90 bottom).
bool tangent_row(const std::vector<cv::Point2d>& pts, const std::vector<double>& angle, double at_deg, double half_deg,
                 double& row) {
  std::vector<cv::Point2d> sel;
  for (size_t i = 0; i < pts.size(); ++i)
    if (std::abs(std::remainder(angle[i] - at_deg, 360.0)) <= half_deg) sel.push_back(pts[i]);
  if (sel.size() < 20) return false;
  double u0 = 0;
  for (auto& p : sel) u0 += p.x;
  u0 /= double(sel.size());
  cv::Mat A(int(sel.size()), 3, CV_64F), b(int(sel.size()), 1, CV_64F), x;
  for (size_t i = 0; i < sel.size(); ++i) {
    const double du = sel[i].x - u0;
    A.at<double>(int(i), 0) = 1;
    A.at<double>(int(i), 1) = du;
    A.at<double>(int(i), 2) = du * du;
    b.at<double>(int(i)) = sel[i].y;
  }
  if (!cv::solve(A, b, x, cv::DECOMP_SVD)) return false;
  const double c0 = x.at<double>(0), c1 = x.at<double>(1), c2 = x.at<double>(2);
  if (std::abs(c2) < 1e-9) return false;
  row = c0 - c1 * c1 / (4 * c2);
  return true;
}

struct RingRows {
  bool ok = false;
  double top = 0, bottom = 0;
};
RingRows ring_rows(const std::vector<cv::Point2d>& pts, const std::vector<double>& angle) {
  RingRows r;
  r.ok = tangent_row(pts, angle, 270, 12, r.top) && tangent_row(pts, angle, 90, 12, r.bottom);
  return r;
}

RingRows ring_rows_of_image(const cv::Mat& img) {
  const profile::Ring ring = profile::extract_ring(img);
  std::vector<cv::Point2d> pts;
  std::vector<double> ang;
  for (const auto& s : ring.samples)
    if (s.valid) {
      pts.emplace_back(s.u, s.v);
      ang.push_back(s.angle_deg);
    }
  return ring_rows(pts, ang);
}

}  // namespace

TEST(UndistortE2E, ChessboardCornersShareRowsInTheRectifiedPair) {
  const std::string sim = simulated();
  ASSERT_FALSE(sim.empty());
  test::TempDir tmp;
  const deploy::StereoCalib calib = deploy::read_stereo_yml(sim + "/calib/stereo.yml");
  const std::string dep = tmp.file("boards"), out = tmp.file("out");
  board_deployment(sim, dep, calib);

  // Corners in the original (distorted) images, to be mapped at point level by the tool.
  std::vector<std::vector<cv::Point2f>> orig_l(kViews), orig_r(kViews);
  std::string csv = "camera,u,v\n";
  for (int k = 0; k < kViews; ++k) {
    ASSERT_TRUE(corners_of(grey(dep + "/frames/left/" + deploy::frame_file_name(k)), orig_l[size_t(k)])) << k;
    ASSERT_TRUE(corners_of(grey(dep + "/frames/right/" + deploy::frame_file_name(k)), orig_r[size_t(k)])) << k;
    align(orig_l[size_t(k)], orig_r[size_t(k)]);
    for (const auto* set : {&orig_l[size_t(k)], &orig_r[size_t(k)]})
      for (const auto& p : *set) {
        char line[64];
        std::snprintf(line, sizeof line, "%s,%.4f,%.4f\n", set == &orig_l[size_t(k)] ? "left" : "right", p.x, p.y);
        csv += line;
      }
  }
  test::write_file(tmp.file("corners.csv"), csv);
  auto r = test::run_tool("undistort", "--images --points " + q(tmp.file("corners.csv")) + " " + q(dep) + " " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;

  // 1. Image level: corners found in the rectified left and right images, row against row.
  std::vector<std::vector<cv::Point2f>> rect_l, rect_r;
  const std::vector<double> img_dy = board_rows(out, &rect_l, &rect_r);
  const Stats img_rows = stats(img_dy), img_row_means = stats(row_means(img_dy));
  // 2. Point level: the original corners mapped by --points, row against row.
  const std::vector<cv::Point2d> mapped = read_points_rectified(out + "/points_rectified.csv");
  ASSERT_EQ(mapped.size(), size_t(kViews) * 2 * 54);
  std::vector<double> pt_dy, img_vs_pt;
  for (int k = 0; k < kViews; ++k) {
    const cv::Point2d* ml = &mapped[size_t(k) * 108];
    const cv::Point2d* mr = ml + 54;
    for (size_t i = 0; i < 54; ++i) {
      pt_dy.push_back(ml[i].y - mr[i].y);
      // 3. The same corners through the two paths.
      if (!rect_l[size_t(k)].empty()) {
        std::vector<cv::Point2f> l = rect_l[size_t(k)], rr = rect_r[size_t(k)];
        align(orig_l[size_t(k)], l);
        align(orig_l[size_t(k)], rr);
        img_vs_pt.push_back(std::hypot(l[i].x - ml[i].x, l[i].y - ml[i].y));
        img_vs_pt.push_back(std::hypot(rr[i].x - mr[i].x, rr[i].y - mr[i].y));
      }
    }
  }
  const Stats pt_rows = stats(pt_dy), pt_row_means = stats(row_means(pt_dy)), both = stats(img_vs_pt);
  std::printf("chessboard, %d views x 54 corners, true calibration (|dy| left-right, px):\n"
              "  rectified images (image level): median %.4f, p95 %.4f, max %.4f (%zu corners); board-row means: "
              "median %.4f, max %.4f\n"
              "  point level (--points):         median %.4f, p95 %.4f, max %.4f (%zu corners); board-row means: "
              "median %.4f, max %.4f\n"
              "  image level vs point level, same corners: median %.4f px, p95 %.4f, max %.4f px (%zu)\n",
              kViews, img_rows.median, img_rows.p95, img_rows.max, img_rows.n, img_row_means.median, img_row_means.max,
              pt_rows.median, pt_rows.p95, pt_rows.max, pt_rows.n, pt_row_means.median, pt_row_means.max, both.median,
              both.p95, both.max, both.n);
  // Per corner the detector's own noise dominates (the point level, exact with the true
  // calibration, shows the same spread): the median and p95 per corner, the max per board row.
  EXPECT_EQ(img_rows.n, size_t(kViews) * 54);
  EXPECT_LT(img_rows.median, 0.1);
  EXPECT_LT(img_rows.p95, 0.3);
  EXPECT_LT(img_row_means.max, 0.15);
  EXPECT_LT(pt_rows.median, 0.1);
  EXPECT_LT(pt_rows.p95, 0.3);
  EXPECT_LT(pt_row_means.max, 0.15);
  EXPECT_LT(both.median, 0.1);
  EXPECT_LT(both.p95, 0.3);

  // A calibration 0.1 deg off about the baseline (x) axis: rows ~0.8 px apart, the check fails.
  deploy::StereoCalib bad = calib;
  cv::Matx33d Rx;
  cv::Rodrigues(cv::Vec3d(0.1 * CV_PI / 180, 0, 0), Rx);
  bad.R = Rx * calib.R;
  const std::string dep_bad = tmp.file("boards-bad"), out_bad = tmp.file("out-bad");
  board_deployment(sim, dep_bad, bad);
  r = test::run_tool("undistort", "--images " + q(dep_bad) + " " + q(out_bad));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Stats bad_rows = stats(board_rows(out_bad));
  std::printf("  with R off by 0.1 deg about x: |dy| median %.4f px, p95 %.4f, max %.4f px\n", bad_rows.median,
              bad_rows.p95, bad_rows.max);
  EXPECT_GT(bad_rows.median, 0.5);
  EXPECT_GT(bad_rows.p95, 0.3);
}

TEST(UndistortE2E, LaserRingTangentRowsAgreeInTheRectifiedPair) {
  const std::string sim = simulated();
  ASSERT_FALSE(sim.empty());
  test::TempDir tmp;
  const std::string out = tmp.file("out");
  auto r = test::run_tool("undistort", "--images --rgb " + q(sim) + " " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(fs::exists(out + "/rgb/000002.png"));
  const deploy::StereoCalib calib = deploy::read_stereo_yml(sim + "/calib/stereo.yml");
  const profile::StereoRig rig = profile::StereoRig::from_calib(calib);
  std::vector<double> img_lr, pt_lr, img_vs_pt;
  for (long k = 0; k < 3; ++k) {
    const std::string name = deploy::frame_file_name(k);
    // Image level: the ring extracted in the rectified images.
    const RingRows il = ring_rows_of_image(test::imread(out + "/left/" + name, cv::IMREAD_UNCHANGED));
    const RingRows ir = ring_rows_of_image(test::imread(out + "/right/" + name, cv::IMREAD_UNCHANGED));
    // Point level: the ring extracted in the original images, its samples rectified.
    RingRows pl, pr;
    for (int cam : {1, 2}) {
      const profile::Ring ring =
          profile::extract_ring(test::imread(sim + "/frames/" + (cam == 1 ? "left/" : "right/") + name, cv::IMREAD_UNCHANGED));
      std::vector<cv::Point2d> px;
      for (const auto& s : ring.samples)
        if (s.valid) px.emplace_back(s.u, s.v);
      const std::vector<cv::Point2d> rect = rig.rectify(cam, px);
      // Angles around the rectified ring's own centre (mean of the samples: a closed ring).
      cv::Point2d c(0, 0);
      for (const auto& p : rect) c += p;
      c /= double(rect.size());
      std::vector<double> ang;
      for (const auto& p : rect) {
        double a = std::atan2(p.y - c.y, p.x - c.x) * 180 / CV_PI;
        ang.push_back(a < 0 ? a + 360 : a);
      }
      (cam == 1 ? pl : pr) = ring_rows(rect, ang);
    }
    ASSERT_TRUE(il.ok && ir.ok && pl.ok && pr.ok) << "frame " << k << ": ring top/bottom not found";
    std::printf("frame %ld: top row L %.3f R %.3f (points L %.3f R %.3f), bottom row L %.3f R %.3f (points L %.3f R %.3f)\n",
                k, il.top, ir.top, pl.top, pr.top, il.bottom, ir.bottom, pl.bottom, pr.bottom);
    img_lr.insert(img_lr.end(), {il.top - ir.top, il.bottom - ir.bottom});
    pt_lr.insert(pt_lr.end(), {pl.top - pr.top, pl.bottom - pr.bottom});
    img_vs_pt.insert(img_vs_pt.end(), {il.top - pl.top, il.bottom - pl.bottom, ir.top - pr.top, ir.bottom - pr.bottom});
  }
  const Stats a = stats(img_lr), b = stats(pt_lr), c = stats(img_vs_pt);
  std::printf("laser ring tangent rows, 3 frames (top and bottom):\n"
              "  rectified images left vs right: median %.4f px, max %.4f px\n"
              "  point level left vs right:      median %.4f px, max %.4f px\n"
              "  image level vs point level:     median %.4f px, max %.4f px\n",
              a.median, a.max, b.median, b.max, c.median, c.max);
  EXPECT_LT(a.max, 0.3);
  EXPECT_LT(b.max, 0.3);
  EXPECT_LT(c.max, 0.3);
}

}}  // namespace PIPESCAN_TEST_UNIT
