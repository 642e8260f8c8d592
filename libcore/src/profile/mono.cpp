#include "pipescan/profile/mono.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "pipescan/core/error.hpp"
#include "pipescan/core/math.hpp"
#include "pipescan/profile/ring_extract.hpp"
#include "pipescan/profile/stereo.hpp"

namespace pipescan::profile {

LaserSurface LaserSurface::plane(const cv::Vec4d& q) {
  LaserSurface s;
  s.kind_ = Kind::Plane;
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
  s.plane_ = q / n;
  return s;
}

LaserSurface LaserSurface::cone(const deploy::LaserCone& c) {
  LaserSurface s;
  s.kind_ = Kind::Cone;
  s.apex_ = c.apex_mm;
  s.axis_ = cv::normalize(c.axis);
  const double ca = std::cos(c.half_angle_deg * kPi / 180);
  s.cos2_ = ca * ca;
  return s;
}

LaserSurface LaserSurface::from_calib(const deploy::StereoCalib& calib, const std::string& source) {
  if (calib.laser_cone) return cone(*calib.laser_cone);
  if (!calib.laser_plane)
    throw DataError(source, "a laser surface for the mono camera (key 'laser_plane' or 'laser_cone'), got neither");
  LaserSurface s = plane(*calib.laser_plane);
  // The ring lies ahead of the camera: a plane its optical axis meets behind it (or never)
  // cannot cut the pipe where the camera looks.
  const double den = s.plane_[2];
  const double z = std::abs(den) > 1e-9 ? -s.plane_[3] / den : -1;
  if (!(z > 0))
    throw DataError(source, "key 'laser_plane': the laser surface misses the pipe ahead of the camera: the camera's "
                            "optical axis meets the plane " +
                                (std::abs(den) > 1e-9 ? "behind the camera (z = " + std::to_string(z) + " mm)"
                                                      : std::string("nowhere (parallel)")) +
                                "; expected a plane crossing the view ahead (z > 0)");
  return s;
}

std::optional<SurfaceHit> LaserSurface::intersect(const cv::Vec3d& ray) const {
  const cv::Vec3d d = cv::normalize(ray);
  if (kind_ == Kind::Plane) {
    const cv::Vec3d n(plane_[0], plane_[1], plane_[2]);
    const double den = n.dot(d);
    if (std::abs(den) < 1e-12) return std::nullopt;
    const double t = -plane_[3] / den;
    if (!(t > 0)) return std::nullopt;
    return SurfaceHit{d * t, std::asin(std::min(1.0, std::abs(den))) * 180 / kPi};
  }
  // Cone: ((X - A).a)^2 = cos^2 |X - A|^2 on the nappe (X - A).a > 0, X = t d.
  const double da = d.dot(axis_), Aa = apex_.dot(axis_), dA = d.dot(apex_), AA = apex_.dot(apex_);
  const double qa = da * da - cos2_, qb = -2 * (da * Aa - cos2_ * dA), qc = Aa * Aa - cos2_ * AA;
  double roots[2];
  int nr = 0;
  if (std::abs(qa) < 1e-12) {
    if (std::abs(qb) > 1e-12) roots[nr++] = -qc / qb;
  } else {
    const double disc = qb * qb - 4 * qa * qc;
    if (disc < 0) return std::nullopt;
    const double sq = std::sqrt(disc);
    // The numerically stable pair of roots.
    const double q = -0.5 * (qb + (qb >= 0 ? sq : -sq));
    roots[nr++] = q / qa;
    if (q != 0) roots[nr++] = qc / q;
  }
  std::sort(roots, roots + nr);
  for (int k = 0; k < nr; ++k) {
    const double t = roots[k];
    if (!(t > 0)) continue;
    const cv::Vec3d X = d * t, w = X - apex_;
    if (!(w.dot(axis_) > 0)) continue;  // the other nappe
    // Surface normal: the gradient of (w.a)^2 - cos^2 |w|^2.
    const cv::Vec3d g = 2 * w.dot(axis_) * axis_ - 2 * cos2_ * w;
    const double gn = cv::norm(g);
    if (!(gn > 0)) continue;  // the apex itself
    return SurfaceHit{X, std::asin(std::min(1.0, std::abs(g.dot(d)) / gn)) * 180 / kPi};
  }
  return std::nullopt;
}

cv::Mat red_laser_channel(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  cv::Mat img8 = image;
  if (image.depth() == CV_16U) image.convertTo(img8, CV_8U, 1.0 / 257.0);
  std::vector<cv::Mat> ch;
  cv::split(img8, ch);  // B G R [A]
  cv::Mat gb, out;
  cv::max(ch[0], ch[1], gb);
  cv::subtract(ch[2], gb, out);  // saturates at 0
  return out;
}

namespace {

// Bilinear colour at (x, y) of a BGR image (8 or 16 bit) as RGB 0..255; false outside.
bool colour_at(const cv::Mat& img, double x, double y, uint8_t out[3]) {
  if (!(x >= 0 && y >= 0 && x <= img.cols - 1 && y <= img.rows - 1) || img.channels() < 3) return false;
  cv::Mat patch;
  cv::Mat src = img;
  if (img.depth() != CV_8U && img.depth() != CV_32F) img.convertTo(src, CV_32F);  // 16-bit
  cv::getRectSubPix(src, cv::Size(1, 1), cv::Point2f(float(x), float(y)), patch, CV_32F);
  const double scale = img.depth() == CV_16U ? 1.0 / 257.0 : 1.0;
  const float* f = patch.ptr<float>();
  const cv::Vec3d bgr(f[0], f[1], f[2]);
  for (int c = 0; c < 3; ++c) out[c] = uint8_t(std::clamp(std::lround(bgr[2 - c] * scale), 0L, 255L));
  return true;
}

}  // namespace

MonoTriangulator::MonoTriangulator(const deploy::StereoCalib& calib, const TriangulateOptions& options,
                                   const std::string& source)
    : calib_(calib), opt_(options), surface_(LaserSurface::from_calib(calib, source)) {
  warn_if_lens_folds(calib.K1, calib.D1, cv::Size(calib.image_width, calib.image_height), source, "D1");
  cv::Mat rv;
  cv::Rodrigues(cv::Mat(calib.R3), rv);
  rvec3_ = cv::Vec3d(rv.at<double>(0), rv.at<double>(1), rv.at<double>(2));
}

FrameResult MonoTriangulator::process(long frame, const cv::Mat& image, const cv::Mat& rgb) const {
  return process(frame, red_laser_channel(image), image, rgb);
}

FrameResult MonoTriangulator::process(long frame, const cv::Mat& laser, const cv::Mat& image, const cv::Mat& rgb) const {
  FrameResult res;
  res.frame = frame;
  const Ring ring = extract_ring(laser, opt_.ring_options());
  if (!ring.rough.ok) {
    res.skipped = true;
    res.skip_reason = "no laser ring found";
    return res;
  }
  std::vector<cv::Point2d> px;
  std::vector<size_t> idx;
  for (size_t i = 0; i < ring.samples.size(); ++i)
    if (ring.samples[i].valid) {
      px.emplace_back(ring.samples[i].u, ring.samples[i].v);
      idx.push_back(i);
    }
  res.samples = int(px.size());
  const std::vector<cv::Point2d> xy = undistort_normalized(px, calib_.K1, calib_.D1);
  const Method method = surface_.kind() == LaserSurface::Kind::Plane ? Method::Plane : Method::Cone;
  for (size_t k = 0; k < idx.size(); ++k) {
    const RingSample& s = ring.samples[idx[k]];
    const auto hit = surface_.intersect(cv::Vec3d(xy[k].x, xy[k].y, 1.0));
    if (!hit) {
      ++res.missed;
      continue;
    }
    if (hit->grazing_deg < opt_.min_grazing_deg) {
      ++res.grazing;
      continue;
    }
    RingPoint pt;
    pt.X = hit->X;
    pt.angle_deg = s.angle_deg;
    pt.u = s.u;
    pt.v = s.v;
    pt.method = method;
    // Steeper rays carry less of the ray's error along the surface: full confidence from 30 deg.
    pt.confidence = s.confidence * std::clamp(std::sin(hit->grazing_deg * kPi / 180) / 0.5, 0.0, 1.0);
    res.points.push_back(pt);
  }
  res.plane = int(res.points.size());
  // Colour: the colour camera through K3 D3 R3 T3, or the colour frame itself.
  const cv::Mat& colour = !rgb.empty() ? rgb : (image.channels() >= 3 ? image : rgb);
  if (colour.empty() || res.points.empty()) return res;
  if (rgb.empty()) {
    for (RingPoint& p : res.points)
      if (!colour_at(colour, p.u, p.v, p.rgb)) ++res.rgb_outside;
    return res;
  }
  std::vector<cv::Point3d> obj(res.points.size());
  for (size_t k = 0; k < obj.size(); ++k)
    obj[k] = cv::Point3d(res.points[k].X[0], res.points[k].X[1], res.points[k].X[2]);
  std::vector<cv::Point2d> img;
  cv::projectPoints(obj, rvec3_, calib_.T3, cv::Mat(calib_.K3), calib_.D3, img);
  for (size_t k = 0; k < obj.size(); ++k) {
    const cv::Vec3d xr = calib_.R3 * res.points[k].X + calib_.T3;
    if (!(xr[2] > 0) || !colour_at(colour, img[k].x, img[k].y, res.points[k].rgb)) {
      res.points[k].rgb[0] = res.points[k].rgb[1] = res.points[k].rgb[2] = 128;
      ++res.rgb_outside;
    }
  }
  return res;
}

}  // namespace pipescan::profile
