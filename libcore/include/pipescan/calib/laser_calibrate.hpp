#pragma once
// calibrate --laser-of: the laser plane of a mono profiler from chessboard views showing the
// laser line (<dir>/on/NNN.png, and the same poses laser-off in <dir>/off/NNN.png), with the
// camera's K1 D1 from a calibration; writes that calibration with the fitted laser_plane
// (docs/calibration.md#laser-surface).
#include <nlohmann/json.hpp>
#include <string>

#include "pipescan/calib/laser_calib.hpp"

namespace pipescan::calib {

struct LaserCalibrateOptions {
  BoardSpec board;
  double pipe_diameter_mm = 300;  // where the diameter effect is reported
  int min_views = 3;
};

// Returns the summary the sidecar records (views, points, residual, plane, diameter effects).
nlohmann::json run_laser_calibrate(const std::string& dir, const std::string& calib_in, const std::string& out,
                                   const LaserCalibrateOptions& opt);

}  // namespace pipescan::calib
