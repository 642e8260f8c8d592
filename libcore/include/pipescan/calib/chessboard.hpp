#pragma once
// Chessboard corners in one image (calibrate's detection stage) and the board's object points.
#include <opencv2/core.hpp>
#include <vector>

namespace pipescan::calib {

struct BoardDetection {
  bool readable = false, found = false;
  std::vector<cv::Point2f> corners;  // row-major over the inner corners, sub-pixel
};

// findChessboardCorners + cornerSubPix (fast), or with `sb_first` findChessboardCornersSB first
// (slow on large images: up to minutes per image where it fails) and the classic one after.
// `grey`: an 8-bit grey image (readable is set).
BoardDetection detect_board(const cv::Mat& grey, cv::Size pattern, bool sb_first);

// The corner order of a rectangular board is fixed up to a 180 degree turn; make `pts`' order
// agree with `ref`'s (similarly oriented cameras).
void align_corner_order(const std::vector<cv::Point2f>& ref, std::vector<cv::Point2f>& pts);

// Object points of the board (z = 0), row-major over the inner corners, mm.
std::vector<cv::Point3f> board_object_points(int cols, int rows, double square_mm);

}  // namespace pipescan::calib
