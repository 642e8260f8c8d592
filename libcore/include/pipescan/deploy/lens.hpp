// OpenCV's lens distortion model, evaluated directly: the one place that knows it (profile's
// undistortion and pipesim's ray tables invert it by Newton instead of cv::undistortPoints).
#pragma once

#include <opencv2/core.hpp>

#include <algorithm>

namespace pipescan::deploy {

// OpenCV's distortion model as cv::projectPoints applies it (k1..k6, p1, p2, s1..s4; no tilt):
// ideal normalised (x, y) -> distorted normalised (xd, yd), with its 2x2 Jacobian.
struct Lens {
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0, k4 = 0, k5 = 0, k6 = 0, s1 = 0, s2 = 0, s3 = 0, s4 = 0;
  bool tilted = false;  // a 14-coefficient model with a non-zero tilt: left to OpenCV
  void distort(double x, double y, double& xd, double& yd, double J[4]) const {
    const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
    const double num = 1 + k1 * r2 + k2 * r4 + k3 * r6, den = 1 + k4 * r2 + k5 * r4 + k6 * r6;
    const double g = num / den;
    const double dg = ((k1 + 2 * k2 * r2 + 3 * k3 * r4) * den - num * (k4 + 2 * k5 * r2 + 3 * k6 * r4)) / (den * den);
    const double sx = s1 + 2 * s2 * r2, sy = s3 + 2 * s4 * r2;  // d (thin prism) / d r2
    xd = x * g + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) + s1 * r2 + s2 * r4;
    yd = y * g + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y + s3 * r2 + s4 * r4;
    J[0] = g + 2 * x * x * dg + 2 * p1 * y + 6 * p2 * x + 2 * x * sx;
    J[1] = 2 * x * y * dg + 2 * p1 * x + 2 * p2 * y + 2 * y * sx;
    J[2] = 2 * x * y * dg + 2 * p1 * x + 2 * p2 * y + 2 * x * sy;
    J[3] = g + 2 * y * y * dg + 6 * p1 * y + 2 * p2 * x + 2 * y * sy;
  }
};

inline Lens lens_of(const cv::Mat& D) {
  Lens L;
  if (D.empty()) return L;
  cv::Mat d;
  D.reshape(1, 1).convertTo(d, CV_64F);
  double c[14] = {};
  for (int i = 0; i < std::min(d.cols, 14); ++i) c[i] = d.at<double>(0, i);
  L.k1 = c[0]; L.k2 = c[1]; L.p1 = c[2]; L.p2 = c[3]; L.k3 = c[4]; L.k4 = c[5]; L.k5 = c[6]; L.k6 = c[7];
  L.s1 = c[8]; L.s2 = c[9]; L.s3 = c[10]; L.s4 = c[11];
  L.tilted = c[12] != 0 || c[13] != 0 || d.cols > 14;
  return L;
}

}  // namespace pipescan::deploy
