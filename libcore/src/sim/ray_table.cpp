// Per-pixel unit rays of a camera through the inverse of its lens model (see sim/render.hpp).
#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/lens.hpp"
#include "pipescan/sim/render.hpp"
#include "render_detail.hpp"

namespace pipescan::sim {

using detail::for_stripes;
using detail::kInf;
using detail::resolve_threads;

namespace {

// Newton on the model from a nearby pixel's solution: a few steps to the float rays' precision.
// Returns false when it does not converge (a fold of the lens model).
bool invert(const deploy::Lens& d, double xd, double yd, double& x, double& y) {
  for (int it = 0; it < 30; ++it) {
    double fx, fy, J[4];
    d.distort(x, y, fx, fy, J);
    const double ex = xd - fx, ey = yd - fy;
    const double det = J[0] * J[3] - J[1] * J[2];
    if (!(std::abs(det) > 1e-12)) return false;
    const double dx = (J[3] * ex - J[1] * ey) / det, dy = (-J[2] * ex + J[0] * ey) / det;
    x += dx;
    y += dy;
    if (std::abs(dx) + std::abs(dy) < 1e-13) return true;
  }
  return false;
}

// The analytic inversion (every model but a tilted sensor's): each row starts from the principal
// point by continuation and then walks from pixel to pixel, so Newton starts within a pixel
// of the answer. Returns the worst re-projection error (px).
double fill_analytic(const cv::Matx33d& K, const deploy::Lens& d, int width, int height, std::vector<cv::Vec3f>& rays) {
  const int stripe = 48;
  std::vector<double> worst_of((height + stripe - 1) / stripe, 0.0);
  // projectPoints's pixel = (fx xd + cx, fy yd + cy): no skew, as OpenCV's own inversion.
  const double fx = K(0, 0), cx = K(0, 2), fy = K(1, 1), cy = K(1, 2);
  auto normalized = [&](double u, double v, double& xd, double& yd) {
    yd = (v - cy) / fy;
    xd = (u - cx) / fx;
  };
  for_stripes(resolve_threads(0), height, stripe, [&](int v0, int v1) {
    double worst = 0;
    for (int v = v0; v < v1; ++v) {
      // Continuation from the principal point to the row's first pixel.
      double x = 0, y = 0, xd, yd;
      bool ok = true;
      const int steps = 32;
      for (int k = 1; k <= steps && ok; ++k) {
        const double t = double(k) / steps;
        normalized(cx + t * (0 - cx), cy + t * (v - cy), xd, yd);
        ok = invert(d, xd, yd, x, y);
      }
      for (int u = 0; u < width; ++u) {
        normalized(u, v, xd, yd);
        if (ok) ok = invert(d, xd, yd, x, y);
        double px = NAN, py = NAN, J[4];
        if (ok) {
          double bx, by;
          d.distort(x, y, bx, by, J);
          py = fy * by + cy;
          px = fx * bx + cx;
        }
        const double e = std::hypot(px - u, py - v);
        worst = std::max(worst, std::isnan(e) ? kInf : e);
        const cv::Vec3d r(x, y, 1.0);
        rays[size_t(v) * width + size_t(u)] = cv::Vec3f(r / cv::norm(r));
      }
    }
    worst_of[size_t(v0 / stripe)] = worst;
  });
  return *std::max_element(worst_of.begin(), worst_of.end());
}

// A tilted sensor (or any OpenCV model), through undistortPoints and a Newton polish with
// projectPoints' Jacobian.
double fill_generic(const cv::Matx33d& K, const cv::Mat& D, int width, int height, std::vector<cv::Vec3f>& rays) {
  const int stripe = 48;
  std::vector<double> worst_of((height + stripe - 1) / stripe, 0.0);
  const cv::Vec3d zero(0, 0, 0);
  const cv::Mat Km(K);
  for_stripes(resolve_threads(0), height, stripe, [&](int v0, int v1) {
    const size_t n = size_t(v1 - v0) * size_t(width);
    std::vector<cv::Point2d> px(n), und;
    for (int v = v0; v < v1; ++v)
      for (int u = 0; u < width; ++u) px[size_t(v - v0) * width + u] = cv::Point2d(u, v);
    // OpenCV's fixed-point inversion with a re-projection stop: its default 5 iterations leave
    // the corners of this wide lens ~15 px off; ~50 reach 1e-6 px.
    cv::undistortPoints(px, und, Km, D, cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 300, 1e-6));
    std::vector<cv::Point3d> obj(n);
    for (size_t i = 0; i < n; ++i) obj[i] = cv::Point3d(und[i].x, und[i].y, 1.0);
    std::vector<cv::Point2d> back;
    cv::projectPoints(obj, zero, zero, Km, D, back);

    // Newton polish where the fixed point has not converged, with the projection's own
    // Jacobian (d pixel / d translation == d pixel / d point at z = 1), so any OpenCV model
    // works; all unconverged pixels go through projectPoints together.
    constexpr double kTolPx = 1e-4;
    auto err_of = [&](size_t i, const cv::Point2d& p) { return std::hypot(p.x - px[i].x, p.y - px[i].y); };
    std::vector<size_t> todo;
    for (size_t i = 0; i < n; ++i)
      if (!(err_of(i, back[i]) < kTolPx)) todo.push_back(i);
    for (int it = 0; it < 20 && !todo.empty(); ++it) {
      std::vector<cv::Point3d> sub(todo.size());
      for (size_t k = 0; k < todo.size(); ++k) sub[k] = obj[todo[k]];
      std::vector<cv::Point2d> p1;
      cv::Mat J;
      cv::projectPoints(sub, zero, zero, Km, D, p1, J);
      for (size_t k = 0; k < todo.size(); ++k) {
        const double a = J.at<double>(int(2 * k), 3), b = J.at<double>(int(2 * k), 4);
        const double c = J.at<double>(int(2 * k + 1), 3), d = J.at<double>(int(2 * k + 1), 4);
        const double det = a * d - b * c;
        if (!(std::abs(det) > 1e-12)) continue;  // a fold: left for the check below to report
        const double eu = px[todo[k]].x - p1[k].x, ev = px[todo[k]].y - p1[k].y;
        obj[todo[k]].x += (d * eu - b * ev) / det;
        obj[todo[k]].y += (-c * eu + a * ev) / det;
        sub[k] = obj[todo[k]];
      }
      cv::projectPoints(sub, zero, zero, Km, D, p1);
      std::vector<size_t> next;
      for (size_t k = 0; k < todo.size(); ++k) {
        back[todo[k]] = p1[k];
        if (!(err_of(todo[k], p1[k]) < kTolPx)) next.push_back(todo[k]);
      }
      todo.swap(next);
    }
    double worst = 0;
    for (size_t i = 0; i < n; ++i) {
      const double e = err_of(i, back[i]);
      worst = std::max(worst, std::isnan(e) ? kInf : e);
      const cv::Vec3d r(obj[i].x, obj[i].y, 1.0);
      rays[size_t(v0) * width + i] = cv::Vec3f(r / cv::norm(r));
    }
    worst_of[size_t(v0 / stripe)] = worst;
  });
  return *std::max_element(worst_of.begin(), worst_of.end());
}

}  // namespace

RayTable::RayTable(const cv::Matx33d& K, const cv::Mat& D, int width, int height) : width_(width), height_(height) {
  if (width < 2 || height < 2) throw Error("RayTable: image size must be at least 2x2");
  rays_.resize(size_t(width) * size_t(height));
  const deploy::Lens lens = deploy::lens_of(D);
  const double worst = lens.tilted ? fill_generic(K, D, width, height, rays_) : fill_analytic(K, lens, width, height, rays_);
  if (!(worst < 0.01)) {
    std::ostringstream m;
    m << "RayTable: the lens model cannot be inverted over the whole " << width << "x" << height
      << " image (worst re-projection " << worst << " px): the distortion folds over inside the sensor";
    throw Error(m.str());
  }
}

}  // namespace pipescan::sim
