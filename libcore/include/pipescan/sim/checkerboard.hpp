#pragma once
// Rendered chessboards for `calibrate`: a planar board seen by the rig's three cameras through
// their full lens models (per-pixel ray-plane intersection on RayTable rays, 3x3 supersampling
// of the pixels an edge crosses), a generator of varied, well-conditioned board poses, and the
// writer of <deployment>/calib/checkerboard/{left,right,rgb}/NNN.png. See docs/calibration.md.
#include <opencv2/core.hpp>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/sim/render.hpp"

namespace pipescan::sim {

struct ChessboardSpec {
  int inner_cols = 9;      // inner corners along a row (squares: inner_cols + 1)
  int inner_rows = 6;      // inner corners along a column
  double square_mm = 30;
  double margin_mm = 25;   // white border around the squares
};

// Board frame: origin at the first inner corner, x along a row of corners, y down the
// columns, z = 0 the printed plane (the calibrate tool's object points). X_left = R X_board + t.
struct BoardPose {
  cv::Matx33d R = cv::Matx33d::eye();
  cv::Vec3d t{0, 0, 500};
};

struct BoardLight {
  double gain = 215;          // grey level of white paper lit head-on
  double ambient = 0.35;      // share of the light that does not depend on the incidence
  double black = 0.07;        // reflectance of the black squares (white = 1)
  double background = 40;     // grey level where the board is not (a dim lab wall; a near-black,
                              // noisy background makes findChessboardCorners take minutes)
  double noise = 1.5;         // Gaussian sensor noise std, grey levels
};

class ChessboardRenderer {
 public:
  // Builds the three cameras' ray tables (rgb only when `with_rgb`).
  ChessboardRenderer(const deploy::StereoCalib& calib, const ChessboardSpec& board, const BoardLight& light = {},
                     bool with_rgb = true);
  ~ChessboardRenderer();
  // CV_8UC1 for the IR cameras, CV_8UC3 (BGR) for the RGB camera. Deterministic for a seed.
  cv::Mat render(deploy::Camera cam, const BoardPose& pose, uint64_t seed) const;
  const deploy::StereoCalib& calib() const { return calib_; }
  const ChessboardSpec& board() const { return board_; }

 private:
  deploy::StereoCalib calib_;
  ChessboardSpec board_;
  BoardLight light_;
  std::unique_ptr<RayTable> left_, right_, rgb_;
};

// `n` varied board poses (positions over the whole field, tilts of 15-40 deg about both
// axes, distances chosen so that the squares lie fully inside every camera's image with a
// margin, and obliqueness under 60 deg). Deterministic for (calib, board, n, seed).
std::vector<BoardPose> checkerboard_poses(const deploy::StereoCalib& calib, const ChessboardSpec& board, int n,
                                          uint64_t seed = 1, bool with_rgb = true);

// Renders `n_views` poses into <dir>/left/NNN.png, <dir>/right/NNN.png and (with_rgb)
// <dir>/rgb/NNN.png, each image written atomically. Returns the poses used.
std::vector<BoardPose> write_checkerboard_set(const std::string& dir, const deploy::StereoCalib& calib,
                                              const ChessboardSpec& board, int n_views, uint64_t seed,
                                              bool with_rgb = true, int png_compression = 1);

}  // namespace pipescan::sim
