// Chessboard detection (calib/chessboard.hpp): OpenCV's detectors, the classic one at full and
// half scale, corners refined at full scale.
#include "pipescan/calib/chessboard.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>

namespace pipescan::calib {

std::vector<cv::Point3f> board_object_points(int cols, int rows, double square_mm) {
  std::vector<cv::Point3f> p;
  p.reserve(size_t(cols) * size_t(rows));
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) p.emplace_back(float(c * square_mm), float(r * square_mm), 0.f);
  return p;
}

namespace {

bool detect_sb(const cv::Mat& img, cv::Size pattern, std::vector<cv::Point2f>& corners) {
  corners.clear();
  if (cv::findChessboardCornersSB(img, pattern, corners, cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY))
    return true;
  corners.clear();
  return false;
}

bool detect_classic(const cv::Mat& img, cv::Size pattern, std::vector<cv::Point2f>& corners) {
  // Full scale, then half scale (large images with small or strongly distorted boards),
  // as OpenCV's stereo_calib sample does; corners are refined at full scale either way.
  const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK;
  bool found = false;
  const bool large = img.cols >= 1000;  // large images: half scale first (faster, fewer noise quads)
  for (int pass = 0; pass < 2 && !found; ++pass) {
    const int scale = large ? 2 - pass : 1 + pass;
    corners.clear();
    if (scale == 1) {
      found = cv::findChessboardCorners(img, pattern, corners, flags);
    } else if (img.cols >= 640) {
      cv::Mat half;
      cv::resize(img, half, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
      found = cv::findChessboardCorners(half, pattern, corners, flags);
      for (auto& p : corners) p = (p + cv::Point2f(0.5f, 0.5f)) * 2.f - cv::Point2f(0.5f, 0.5f);
    }
  }
  if (!found) {
    corners.clear();
    return false;
  }
  // Sub-pixel window: under half the smallest corner spacing, at most 11 px.
  double spacing = 1e9;
  for (int r = 0; r < pattern.height; ++r)
    for (int c = 0; c + 1 < pattern.width; ++c) {
      const auto& a = corners[size_t(r * pattern.width + c)];
      const auto& b = corners[size_t(r * pattern.width + c + 1)];
      spacing = std::min(spacing, double(cv::norm(a - b)));
    }
  const int win = std::clamp(int(spacing * 0.4), 2, 11);
  cv::cornerSubPix(img, corners, cv::Size(win, win), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 0.001));
  return true;
}

}  // namespace

BoardDetection detect_board(const cv::Mat& img, cv::Size pattern, bool sb_first) {
  BoardDetection d;
  d.readable = true;
  d.found = sb_first ? (detect_sb(img, pattern, d.corners) || detect_classic(img, pattern, d.corners))
                     : detect_classic(img, pattern, d.corners);
  return d;
}

void align_corner_order(const std::vector<cv::Point2f>& ref, std::vector<cv::Point2f>& pts) {
  if (ref.empty() || pts.empty()) return;
  const cv::Point2f a = ref.back() - ref.front(), b = pts.back() - pts.front();
  if (a.dot(b) < 0) std::reverse(pts.begin(), pts.end());
}

}  // namespace pipescan::calib
