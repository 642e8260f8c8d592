#pragma once
// A laser line on a rendered chessboard (a mono profiler's laser calibration views): the laser
// plane's trace on the board, through the left camera's lens (docs/calibration.md#laser-surface).
#include <opencv2/core.hpp>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/sim/checkerboard.hpp"

namespace pipescan::sim {

// Adds to `grey` (the board rendered by ChessboardRenderer for the left camera, CV_8UC1) the
// line where the laser plane (left frame, mm) meets the board: a Gaussian across it of
// `sigma_mm` on the board, `peak` grey levels on white paper (times the paper's own
// brightness: dimmer on black squares), clipped at 255.
void add_laser_line(cv::Mat& grey, const deploy::StereoCalib& calib, const BoardPose& pose, const ChessboardSpec& board,
                    const cv::Vec4d& plane, double peak = 60, double sigma_mm = 0.6, double white = 215);

}  // namespace pipescan::sim
