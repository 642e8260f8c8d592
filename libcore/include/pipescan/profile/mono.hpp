#pragma once
// Mono laser profiling (docs/profiling.md#mono): one camera and a calibrated laser surface
// (calib/stereo.yml `mono: 1` with `laser_plane` or `laser_cone`). Every ring sample's camera
// ray (K1 D1, inverted exactly) is intersected with the surface; rays meeting it at less than
// a grazing bound are refused (a small ray error moves such a hit far along the surface).
// A red laser on colour frames is extracted on R - max(G, B), which removes the wall's grey
// and most of its own colour; IR frames as they are. Same RingPoint/FrameResult as stereo.
#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/profile/triangulate.hpp"

namespace pipescan::profile {

struct SurfaceHit {
  cv::Vec3d X;               // mm, camera frame
  double grazing_deg = 0;    // angle between the ray and the surface at X (90: head-on)
};

// The laser surface in the (left) camera frame: a plane or a cone.
class LaserSurface {
 public:
  enum class Kind { Plane, Cone };
  // From the calibration's laser_plane or laser_cone. Throws DataError naming `source` and the
  // key when there is none, or when the surface cannot meet the pipe ahead of the camera (a
  // plane the optical axis meets behind the camera or never).
  static LaserSurface from_calib(const deploy::StereoCalib& calib, const std::string& source);
  static LaserSurface plane(const cv::Vec4d& abcd);
  static LaserSurface cone(const deploy::LaserCone& cone);

  // First hit in front of the camera of the ray from the origin along `ray`; nullopt when it
  // misses the surface (or only meets it behind the camera).
  std::optional<SurfaceHit> intersect(const cv::Vec3d& ray) const;
  Kind kind() const { return kind_; }
  const char* key() const { return kind_ == Kind::Plane ? "laser_plane" : "laser_cone"; }

 private:
  Kind kind_ = Kind::Plane;
  cv::Vec4d plane_{0, 0, 1, 0};  // unit normal
  cv::Vec3d apex_, axis_;        // cone: unit axis
  double cos2_ = 0;              // cos^2 of the half-angle
};

// The laser's own channel of a colour frame (8-bit BGR, or 16-bit scaled to 8): max(0, R -
// max(G, B)), CV_8U. A grey image is returned as it is.
cv::Mat red_laser_channel(const cv::Mat& image);

class MonoTriangulator {
 public:
  MonoTriangulator(const deploy::StereoCalib& calib, const TriangulateOptions& options,
                   const std::string& source = "calib/stereo.yml");
  // `image`: the mono frame as read (grey IR, or BGR with a red laser); `rgb`: the colour
  // camera's frame, or empty (then a colour `image` colours the points itself, else grey).
  FrameResult process(long frame, const cv::Mat& image, const cv::Mat& rgb) const;
  // The same with the laser channel already extracted (red_laser_channel of `image`, or the
  // grey IR frame itself), as triangulate has it: the frame is not split again.
  FrameResult process(long frame, const cv::Mat& laser, const cv::Mat& image, const cv::Mat& rgb) const;
  const LaserSurface& surface() const { return surface_; }

 private:
  deploy::StereoCalib calib_;
  TriangulateOptions opt_;
  LaserSurface surface_;
  cv::Vec3d rvec3_;
};

}  // namespace pipescan::profile
