// Pipe-frame geometry shared by the simulator's parts (see sim/world.hpp for the frames).
#include "pipescan/sim/world.hpp"

#include <cmath>

#include "pipescan/core/math.hpp"

namespace pipescan::sim {

namespace {
}

Eigen::Isometry3d pipe_from_camera(const RobotPose& pose) {
  // Heading(-1): a half turn about the camera's y axis (down), so the camera looks toward
  // decreasing chainage with its x axis toward 9 o'clock and y still down.
  Eigen::Matrix3d heading = Eigen::Matrix3d::Identity();
  if (pose.facing < 0) heading = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d rot = heading * Eigen::AngleAxisd(pose.yaw_deg * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                              Eigen::AngleAxisd(pose.pitch_deg * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix() *
                              Eigen::AngleAxisd(pose.roll_deg * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = rot;
  t.translation() = Eigen::Vector3d(pose.lateral_x_mm, pose.lateral_y_mm, pose.chainage_m * 1000.0);
  return t;
}

double clock_deg_of(const Eigen::Vector3d& p_pipe) {
  // p = (r sin(theta), -r cos(theta), z)  =>  theta = atan2(x, -y).
  double deg = std::atan2(p_pipe.x(), -p_pipe.y()) / kDeg;
  deg += 0.0;  // no -0
  if (deg < 0) deg += 360.0;
  if (deg >= 360.0) deg -= 360.0;
  return deg;
}

Eigen::Vector3d wall_point(double chainage_m, double clock_deg, double radius_mm) {
  const double th = clock_deg * kDeg;
  return Eigen::Vector3d(radius_mm * std::sin(th), -radius_mm * std::cos(th), chainage_m * 1000.0);
}

}  // namespace pipescan::sim
