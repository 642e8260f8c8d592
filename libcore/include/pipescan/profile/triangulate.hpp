#pragma once
// `triangulate`: from a deployment's IR stereo frames to one coloured point cloud of the laser
// rings, each point in the LEFT IR camera frame of its own frame (docs/profiling.md).
//   ring extraction (ring_extract.hpp) in both IR images
//   -> point-level rectification and row correspondence with the two-intersection side rule
//   -> disparity -> 3-D (eq. 2.5 via Q) where the ring crosses the rows steeply
//   -> robust laser-plane fit to those points; camera ray x plane wherever stereo is
//      ill-conditioned (the ring near-parallel to the rows: 12 and 6 o'clock) or failed
//   -> colour from the RGB camera through K3 D3 R3 T3.
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/profile/ring_extract.hpp"
#include "pipescan/profile/stereo.hpp"

namespace pipescan::cli {
class OptionSet;
}

namespace pipescan::profile {

struct TriangulateOptions {
  long frames_max = 0;             // 0: all
  int angles = 1440;               // ring samples per frame
  std::string plane = "fit";       // fit: per-frame fit (calib's plane as fallback); calib: calib's laser_plane
  double min_tangent_deg = 20;     // stereo only where the ring meets the rows at least this steeply
  double max_depth_std_mm = 1.5;   // ... and the predicted depth std is below this
  double min_snr = 4;              // ring samples below: none
  double good_snr = 30;            // confidence 1 from here
  double search_px = 45;           // half-length of the profile across the ring
  double plane_inlier_mm = 1.5;    // RANSAC inlier distance
  double min_grazing_deg = 10;     // mono: rays meeting the laser surface at less than this are refused
  int threads = 0;                 // 0: one per core
  // fitcircle's work on the left image triangulate has decoded (one decode, one process):
  // with a path, circles.csv as `fitcircle --methods <circle_methods> --threshold
  // <circle_threshold>` writes it (the same bytes, same libcore code).
  std::string circles;
  std::string circle_methods = "dt,points";
  double circle_threshold = 0;

  void register_options(cli::OptionSet& set);
  RingExtractOptions ring_options() const;
};

enum class Method : int { Stereo = 0, Plane = 1, Cone = 2 };  // Cone: mono, laser_cone

struct RingPoint {
  cv::Vec3d X;                 // mm, left IR camera frame
  uint8_t rgb[3] = {128, 128, 128};
  double angle_deg = 0;        // image angle around the left ring's rough centre
  Method method = Method::Stereo;
  double confidence = 0;       // [0, 1]
  double u = 0, v = 0;         // left pixel
};

struct FrameResult {
  long frame = 0;
  bool skipped = false;
  std::string skip_reason;
  std::vector<RingPoint> points;
  int samples = 0, stereo = 0, plane = 0, demoted = 0;  // demoted: stereo points off the plane
  int off_plane = 0;  // of the demoted, those the right image does not see on the plane: light off it, not the ring
  int second_line = 0;  // plane points the right image does not confirm, on a left profile with a second line: unmeasured
  Plane fitted;                 // the per-frame fit (ok == false when too few stereo points)
  bool plane_from_calib = false;
  double plane_tilt_deg = -1;   // fitted vs calib normal (when both exist)
  double plane_offset_mm = 0;   // fitted vs calib along the normal at the stereo points' centroid
  int rgb_outside = 0;          // points that project outside the RGB image
  int missed = 0, grazing = 0;  // mono: ring samples whose ray misses the laser surface / meets it too flat
};

class Triangulator {
 public:
  Triangulator(const deploy::StereoCalib& calib, const TriangulateOptions& options);
  // `rgb` may be empty (no colour camera: grey 128). Images as read (8/16-bit grey, BGR).
  FrameResult process(long frame, const cv::Mat& left, const cv::Mat& right, const cv::Mat& rgb) const;
  const StereoRig& rig() const { return rig_; }

 private:
  deploy::StereoCalib calib_;
  TriangulateOptions opt_;
  StereoRig rig_;
  cv::Vec3d rvec3_;
};

// The whole tool: reads the deployment, streams `out_ply` (and writes options.circles when set),
// returns a summary (for the sidecar).
// Throws DataError (nothing written) for missing parts, images of another size than the
// calibration, and a frames/ folder that disagrees with frames.csv.
nlohmann::json run_triangulate(const std::string& deployment, const std::string& out_ply,
                               const TriangulateOptions& options);

}  // namespace pipescan::profile
