#pragma once
// Stereo geometry of the IR pair at point level (the fast path: no image is remapped), and the
// one rectification of the project (triangulate and undistort both build it here).
//  - StereoRig: cv::stereoRectify of the calibration (R1, R2, P1, P2, Q), and the remap tables
//    of the same rectification for whole images (undistort --images).
//  - Precise point undistortion: our own damped Newton inversion of OpenCV's lens model on its
//    analytic Jacobian (OpenCV's undistortPoints with its default 5 iterations leaves this kind
//    of wide-angle lens several pixels off toward the image corners; iterated to convergence and
//    polished on projectPoints it costs ~30x more), OpenCV's path for pixels past a fold.
//  - Ring correspondence along the rectified rows with the thesis's two-intersection side rule.
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/profile/ring_extract.hpp"

namespace pipescan::profile {

// Normalised image coordinates (x/z, y/z) of distorted pixels, to < 1e-9 px (re-projected).
std::vector<cv::Point2d> undistort_normalized(const std::vector<cv::Point2d>& px, const cv::Matx33d& K,
                                              const cv::Mat& D);

// The lens model K, D must map every pixel of an image of `size` back to one ray: checked on
// the border (every 16 px) and a 16x9 interior grid, each pixel inverted by
// undistort_normalized and re-projected. Throws DataError(file, "key '<key>': ...") when a
// pixel is reached by no ray or only past a fold (the distortion's Jacobian singular or
// negative there); such a calibration cannot be undistorted, at point or at image level.
void check_lens_invertible(const cv::Matx33d& K, const cv::Mat& D, cv::Size size, const std::string& file,
                           const std::string& key);
// The same check as a warning (false when the lens folds over): a wide-angle lens whose model
// folds over in the image corners (no ray reaches them, as with pipesim's 125 deg lens) still
// serves every pixel inside the fold, where the laser ring is; rectified images are black past it.
bool warn_if_lens_folds(const cv::Matx33d& K, const cv::Mat& D, cv::Size size, const std::string& file,
                        const std::string& key);

struct StereoRig {
  cv::Size size;
  cv::Matx33d K1, K2;
  cv::Mat D1, D2;
  cv::Matx33d R1, R2;     // rectified-from-camera rotations
  cv::Matx34d P1, P2;     // rectified projections
  cv::Matx44d Q;          // (x, y, d, 1) -> homogeneous 3-D point in the rectified left frame
  double f = 0;           // rectified focal length (px)
  double baseline = 0;    // |T| (mm)
  double cx1 = 0, cx2 = 0, cy = 0;
  double alpha = 0;       // stereoRectify's free scaling that made P1, P2 (0: only valid pixels)
  cv::Rect roi1, roi2;    // valid pixels of the rectified images (stereoRectify's validPixROI)

  // cv::stereoRectify with CALIB_ZERO_DISPARITY and `alpha` (-1: OpenCV's default, or [0, 1]).
  // Both IR lenses are checked with warn_if_lens_folds. Throws DataError naming `source`
  // for a degenerate pair (zero or vertical baseline, non-finite result).
  static StereoRig from_calib(const deploy::StereoCalib& calib, double alpha = 0,
                              const std::string& source = "calib/stereo.yml");
  // Remap tables of the same rectification (cv::initUndistortRectifyMap with K, D, R, P of
  // camera 1 or 2): rectified pixel -> distorted source pixel. `m1type` CV_32FC1 gives float
  // x and y tables (map2 the y table); CV_16SC2 the fixed-point pair cv::remap runs fastest on.
  void rectify_maps(int camera, int m1type, cv::Mat& map1, cv::Mat& map2) const;
  // Distorted pixels of camera 1 or 2 -> rectified pixels.
  std::vector<cv::Point2d> rectify(int camera, const std::vector<cv::Point2d>& px) const;
  // Left rectified pixel -> unit-free ray (x, y, 1) in the LEFT camera frame.
  cv::Vec3d left_ray(const cv::Point2d& rect_px) const;
  // Left rectified pixel and disparity -> point in the LEFT camera frame (mm), eq. 2.5 via Q.
  cv::Vec3d triangulate(const cv::Point2d& rect_px, double disparity) const;
};

struct StereoOptions {
  double gate_deg = 10;         // a right crossing must lie within this image angle of the left point
  double max_gap_px = 8;        // right ring samples farther apart than this are not joined
};

// Result of the correspondence for one left ring sample.
struct StereoMatch {
  bool ok = false;
  cv::Point2d left_rect;        // rectified left pixel
  double right_x = 0;           // rectified right x on the same row
  double disparity = 0;         // left_rect.x - right_x (px)
  double tangent_deg = 0;       // smaller angle of the left/right ring tangents to the rows [0, 90]
  double right_confidence = 0;  // interpolated confidence of the right samples
  double right_pos_std_px = 0;
};

// For each left sample (same order as left.samples) find the right ring crossing of its
// rectified row: the ring crosses each row twice; the thesis's rule takes the crossing on the
// same side of the ring centre, and we also gate by image angle so a wavy ring (defects) cannot
// pick a far crossing. Sub-pixel: linear interpolation of the right ring curve at that row.
// `left_rect`/`right_rect`: rectified positions of every sample (invalid ones ignored).
std::vector<StereoMatch> match_rings(const Ring& left, const std::vector<cv::Point2d>& left_rect, const Ring& right,
                                     const std::vector<cv::Point2d>& right_rect, const StereoOptions& options = {});

// ---------- laser plane ----------
struct Plane {
  cv::Vec4d p{0, 0, 0, 0};  // a x + b y + c z + d = 0, (a, b, c) unit, c > 0
  double rms_mm = 0;
  int inliers = 0;
  bool ok = false;
  double distance(const cv::Vec3d& x) const { return p[0] * x[0] + p[1] * x[1] + p[2] * x[2] + p[3]; }
};
// RANSAC (deterministic: fixed seed) + least squares on the inliers.
Plane fit_plane_ransac(const std::vector<cv::Vec3d>& pts, double inlier_mm = 1.5, int iterations = 300);
// Ray (from the origin, direction `ray`) meets the plane; nullopt when nearly parallel or behind.
std::optional<cv::Vec3d> intersect_plane(const Plane& plane, const cv::Vec3d& ray);

}  // namespace pipescan::profile
