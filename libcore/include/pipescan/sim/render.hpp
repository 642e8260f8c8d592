#pragma once
// Image formation for pipesim: the laser ring in the two IR cameras and the textured wall
// in the RGB camera, through full pinhole + lens-distortion models.
#include <opencv2/core.hpp>
#include <cstdint>
#include <memory>
#include <vector>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/sim/world.hpp"

namespace pipescan::sim {

struct LaserConfig {
  double distance_mm = 200;      // laser plane ahead of the left IR camera, along the robot axis
  double sigma_mm = 0.8;         // Gaussian cross-profile (1 sigma) of the sheet's thickness
  double peak = 230;             // grey level at reflectance 1, 250 mm range, normal incidence
  double reference_range_mm = 250;
  double speckle = 0.25;         // relative std of multiplicative speckle
  double ambient = 6;            // dark-pipe background grey level
  double read_noise = 1.5;       // sensor noise std (grey levels)
  int bit_depth = 8;             // 8 or 16
  // Projector shape: 0, a plane (the sheet); in (0, 90), a cone of that half-angle about the
  // robot axis with its apex at distance_mm, opening forward (a cone-mirror projector).
  double cone_half_angle_deg = 0;
  // A visible red laser seen by a colour camera (mono rigs): the left image is the wall's
  // colour (through the left lens) with the ring added mostly in red, 8-bit BGR.
  bool red = false;
};

struct RgbConfig {
  double light = 1.0;            // robot light gain
  double reference_range_mm = 250;
  double noise = 0.01;           // std, in [0,1] units
};

// Per-camera precomputed unit rays (camera frame) for every pixel centre, through the
// inverse of the lens distortion.
class RayTable {
 public:
  RayTable(const cv::Matx33d& K, const cv::Mat& D, int width, int height);
  const cv::Vec3f& ray(int u, int v) const { return rays_[size_t(v) * width_ + size_t(u)]; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  int width_, height_;
  std::vector<cv::Vec3f> rays_;
};

struct FrameImages {
  cv::Mat left, right, rgb;  // CV_8UC1 / CV_16UC1, and CV_8UC3 (BGR, as cv::imwrite wants)
                             // mono calibration: no right; red laser: left is CV_8UC3
};

class Renderer {
 public:
  // Without `with_rgb` (pipesim --no-rgb) the RGB camera's ray table is not built and render()
  // leaves FrameImages::rgb empty; the IR images are the same bytes either way.
  Renderer(const deploy::StereoCalib& calib, const LaserConfig& laser, const RgbConfig& rgb, bool with_rgb = true);
  // Deterministic for a given noise_seed whatever the thread count.
  FrameImages render(const PipeSurface& surface, const RobotPose& pose, uint64_t noise_seed) const;
  // The laser plane in the left IR frame (a x + b y + c z + d = 0, mm), as calib/stereo.yml stores it.
  cv::Vec4d laser_plane_left() const;
  // The laser cone in the left IR frame (with cone_half_angle_deg > 0), as calib/stereo.yml stores it.
  deploy::LaserCone laser_cone_left() const;
  // Worker threads for render() (0: one per hardware core; pipesim may use 1 and render
  // frames in parallel instead). The output bytes never depend on it.
  void set_threads(int n) { threads_ = n < 0 ? 0 : n; }
  int threads() const { return threads_; }

 private:
  int threads_ = 0;
  deploy::StereoCalib calib_;
  LaserConfig laser_;
  RgbConfig rgb_;
  RayTable left_, right_;
  std::unique_ptr<RayTable> colour_;  // null without RGB
};

// A default rig like the thesis's: 1280x720 IR pair and RGB camera, wide lenses with
// realistic distortion, `baseline_mm` between the IR cameras, RGB camera between them.
deploy::StereoCalib default_rig(double baseline_mm = 60, double hfov_deg = 100, int width = 1280, int height = 720);

}  // namespace pipescan::sim
