#pragma once
// ICP (PCL, libcore/src/align/icp_pcl.cpp: the one translation unit with PCL headers) of two wall
// clouds in the pipe frame (x to 3 o'clock, y to 6 o'clock, z chainage, mm). Only the two
// degrees of freedom the scans disagree in are estimated: the axial shift tz and the roll about
// the axis rz (a 2-parameter warp under pcl::IterativeClosestPoint with Levenberg-Marquardt), so
// the radial gap of a liner cannot turn into a lateral offset or a tilt.
#include <Eigen/Core>
#include <vector>

namespace pipescan::align {

struct IcpResult {
  bool converged = false;
  double tz_mm = 0;         // source (b) moves by +tz along the axis
  double roll_deg = 0;      // and turns by +roll (clock angle increases)
  double rms_before_mm = 0;  // RMS nearest-neighbour distance within max_distance_mm, before and after
  double rms_after_mm = 0;
  double inliers_before = 0, inliers_after = 0;  // fraction of source points within max_distance_mm
  int iterations = 0;
  size_t target_points = 0, source_points = 0;
};

// `target` (scan a) and `source` (scan b) in the pipe frame, mm. max_distance_mm bounds the
// correspondences; iterations the ICP loop.
IcpResult icp_axial_roll(const std::vector<Eigen::Vector3f>& target, const std::vector<Eigen::Vector3f>& source,
                         double max_distance_mm, int iterations);

}  // namespace pipescan::align
