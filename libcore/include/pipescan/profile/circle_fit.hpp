#pragma once
// Circle and ellipse fits of the laser ring in the image (the thesis's eq. 2.7-2.15 and better).
//  - fit_circle_dt: the thesis's search: distance transform of the laser mask, minimise the sum
//    of DT values along a candidate circle over (xc, yc, rc). We search a Euclidean DT with
//    bilinear sampling, which is smooth enough for sub-pixel refinement: by default a simplex
//    from the robust points fit on the DT of a band around it (DtFitOptions::seeded), else
//    coarse-to-fine from the centroid; the Chebyshev DT of the thesis is available for comparison.
//  - fit_circle_points: algebraic (Taubin) initialisation + geometric Gauss-Newton with a
//    Huber-then-Cauchy loss, so defects and stray pixels do not pull the circle.
//  - fit_ellipse_points: cv::fitEllipseDirect (Fitzgibbon), robust reweighting on top.
#include <opencv2/core.hpp>
#include <cstdint>
#include <vector>

namespace pipescan::profile {

struct Circle {
  double xc = 0, yc = 0, r = 0;  // px
  double rms_px = 0;             // RMS geometric residual of the inliers (points fits) or mean DT (dt fit)
  int inliers = 0;
  bool ok = false;
};

struct Ellipse {
  cv::RotatedRect box;  // OpenCV convention: full axis lengths in size
  double rms_px = 0;
  bool ok = false;
};

struct DtFitOptions {
  double threshold = 0;       // grey level above which a pixel is laser; 0 = Otsu on the image
  int samples = 720;          // points along the candidate circle
  bool chebyshev = false;     // thesis's Chebyshev DT (coarser) instead of Euclidean
  double r_min_px = 20;       // search range of the radius
  double r_max_px = 0;        // 0 = half the image diagonal
  double trim = 0.1;          // ignore this fraction of the largest DT samples (defects, gaps)
  // Seeded search (default): start at the robust points fit of the same ridge and refine it by
  // the simplex alone, on the DT of a band of +-band_px around it, capped at cap_px (the same
  // circles on lab-445 as a band of +-12.6 px capped at 24, and as a grid level around the seed).
  // false: the full coarse-to-fine search from the centroid on the whole crop's exact DT.
  bool seeded = true;
  double band_px = 6;
  int cap_px = 16;
};

// Exact Euclidean distance of every pixel to the nearest zero pixel of an 8-bit image, CV_32F:
// the values of cv::distanceTransform(DIST_L2, DIST_MASK_PRECISE) (tested equal), in ~half its
// time (one thread, no parallel_for_ overhead). All-non-zero images give W + H + 1 everywhere.
cv::Mat distance_transform_l2(const cv::Mat& src);
void distance_transform_l2(const cv::Mat& src, cv::Mat& dst);  // dst reused when its size fits
// The same, only where it is needed for a circle search near a known circle: dst = min(DT, cap)
// (exactly) at every pixel whose distance from (cx, cy) is in [r_in, r_out], `cap` at the other
// pixels. Cost ~ the band's area plus 2 cap per row instead of the whole image's.
void distance_transform_l2_band(const cv::Mat& src, cv::Mat& dst, double cx, double cy, double r_in, double r_out,
                                int cap);

Circle fit_circle_dt(const cv::Mat& image, const DtFitOptions& options);
// The same search on ridge points already extracted (laser_pixels(image, threshold)) of an
// image of `size`: fitcircle shares one extraction between its dt and points methods.
// options.threshold is not used.
// `seed`: the points fit of the same ridge when the caller has it (else it is computed).
Circle fit_circle_dt_ridge(const std::vector<cv::Point2d>& ridge, cv::Size size, const DtFitOptions& options,
                           const Circle* seed = nullptr);

struct PointFitOptions {
  double huber_px = 1.5;      // robust scale: residuals beyond this are down-weighted
  int iterations = 30;
};

Circle fit_circle_points(const std::vector<cv::Point2d>& pts, const PointFitOptions& options = {});
Ellipse fit_ellipse_points(const std::vector<cv::Point2d>& pts, const PointFitOptions& options = {});

// The grey-level histogram of every row_step-th row of an 8-bit single-channel image (exact
// counts), for the two Otsu levels: otsu_level here (fitcircle's, cv::threshold's value) and
// ring_extract's otsu_threshold (every other row, its own loop: the rough ring's threshold).
void grey_histogram(const cv::Mat& grey8, int row_step, uint32_t hist[256]);

// Otsu's grey level of an 8-bit single-channel image: the value cv::threshold(..., THRESH_OTSU)
// returns in an OpenCV without IPP (as Debian's), computed the same way (the whole image's
// histogram, OpenCV 4.6's loop), without writing the thresholded image cv::threshold makes and
// fitcircle never used.
double otsu_level(const cv::Mat& grey8);

// Laser pixels of an image: the intensity-weighted peak along each image row and column
// (coarse, pixel-level), for the point fits when no ring profile is at hand.
// `stride` > 1 scans every stride-th row and column only (a rough circle needs no more).
std::vector<cv::Point2d> laser_pixels(const cv::Mat& image, double threshold, int stride = 1);

}  // namespace pipescan::profile
