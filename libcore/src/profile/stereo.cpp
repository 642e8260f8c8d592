#include "pipescan/profile/stereo.hpp"
#include "pipescan/core/math.hpp"

#include <Eigen/Dense>
#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/deploy/lens.hpp"

namespace pipescan::profile {

using deploy::Lens;
using deploy::lens_of;

namespace {
double wrap180(double a) {
  a = std::fmod(a + 180.0, 360.0);
  if (a < 0) a += 360;
  return a - 180;
}
}  // namespace

namespace {

// The OpenCV path: cv::undistortPoints with a tight TermCriteria, then Newton steps on
// cv::projectPoints's own Jacobian. Kept for what the direct inversion below leaves: a tilted
// sensor model, or a pixel whose Newton iteration does not settle on the unfolded side.
void undistort_opencv(const std::vector<cv::Point2d>& px, const cv::Matx33d& K, const cv::Mat& D,
                      std::vector<cv::Point2d>& und) {
  const cv::Mat Km(K);
  cv::undistortPoints(px, und, Km, D, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-8));
  // Newton polish with projectPoints's Jacobian (d pixel / d translation = d pixel / d point at z = 1).
  const cv::Vec3d zero(0, 0, 0);
  std::vector<cv::Point3d> obj(px.size());
  for (size_t i = 0; i < px.size(); ++i) obj[i] = cv::Point3d(und[i].x, und[i].y, 1.0);
  for (int it = 0; it < 3; ++it) {
    std::vector<cv::Point2d> p1;
    cv::Mat J;
    cv::projectPoints(obj, zero, zero, Km, D, p1, J);
    double worst = 0;
    for (size_t k = 0; k < obj.size(); ++k) {
      const double a = J.at<double>(int(2 * k), 3), b = J.at<double>(int(2 * k), 4);
      const double c = J.at<double>(int(2 * k + 1), 3), d = J.at<double>(int(2 * k + 1), 4);
      const double det = a * d - b * c;
      const double eu = px[k].x - p1[k].x, ev = px[k].y - p1[k].y;
      worst = std::max(worst, std::hypot(eu, ev));
      if (!(std::abs(det) > 1e-12)) continue;
      obj[k].x += (d * eu - b * ev) / det;
      obj[k].y += (-c * eu + a * ev) / det;
    }
    if (worst < 1e-7) break;
  }
  for (size_t i = 0; i < px.size(); ++i) und[i] = cv::Point2d(obj[i].x, obj[i].y);
}

}  // namespace

std::vector<cv::Point2d> undistort_normalized(const std::vector<cv::Point2d>& px, const cv::Matx33d& K,
                                              const cv::Mat& D) {
  std::vector<cv::Point2d> und;
  if (px.empty()) return und;
  const Lens L = lens_of(D);
  if (L.tilted) {
    undistort_opencv(px, K, D, und);
    return und;
  }
  // Direct inversion: damped Newton on the model's analytic 2x2 Jacobian from the distorted
  // normalised point (the ideal point of a mild lens; a few steps for pipesim's wide one), to
  // < 1e-9 px. cv::undistortPoints's fixed-point iteration with its per-iteration reprojection
  // check, and projectPoints's 15-column Jacobians for the polish, cost ~30x more per point.
  // projectPoints's pixel = (fx xd + cx, fy yd + cy), no skew: the inverse of that.
  const double fx = K(0, 0), fy = K(1, 1), cx = K(0, 2), cy = K(1, 2);
  und.resize(px.size());
  std::vector<size_t> left_over;
  for (size_t i = 0; i < px.size(); ++i) {
    const double tx = (px[i].x - cx) / fx, ty = (px[i].y - cy) / fy;
    double x = tx, y = ty, xd, yd, J[4];
    L.distort(x, y, xd, yd, J);
    double ex = tx - xd, ey = ty - yd, err = (fx * ex) * (fx * ex) + (fy * ey) * (fy * ey);  // px^2
    bool done = false;
    for (int it = 0; it < 40 && std::isfinite(err); ++it) {
      if (err < 1e-18) { done = true; break; }  // 1e-9 px
      const double det = J[0] * J[3] - J[1] * J[2];
      if (!(det > 0)) break;  // at or past a fold: OpenCV's path decides
      double dx = (J[3] * ex - J[1] * ey) / det, dy = (-J[2] * ex + J[0] * ey) / det;
      // Halve the step until the pixel residual falls (a full step can jump a wide lens's fold).
      bool fell = false;
      for (int h = 0; h < 30; ++h) {
        double nxd, nyd, nJ[4];
        L.distort(x + dx, y + dy, nxd, nyd, nJ);
        const double nex = tx - nxd, ney = ty - nyd, nerr = (fx * nex) * (fx * nex) + (fy * ney) * (fy * ney);
        if (nerr < err) {
          x += dx; y += dy;
          ex = nex; ey = ney; err = nerr;
          std::copy(nJ, nJ + 4, J);
          fell = true;
          break;
        }
        dx *= 0.5;
        dy *= 0.5;
      }
      if (!fell) { done = err < 1e-14; break; }  // 1e-7 px  // at double precision's floor
    }
    if (done && J[0] * J[3] - J[1] * J[2] > 0) und[i] = cv::Point2d(x, y);
    else left_over.push_back(i);
  }
  if (!left_over.empty()) {
    std::vector<cv::Point2d> sub(left_over.size()), sub_und;
    for (size_t k = 0; k < left_over.size(); ++k) sub[k] = px[left_over[k]];
    undistort_opencv(sub, K, D, sub_und);
    for (size_t k = 0; k < left_over.size(); ++k) und[left_over[k]] = sub_und[k];
  }
  return und;
}

void check_lens_invertible(const cv::Matx33d& K, const cv::Mat& D, cv::Size size, const std::string& file,
                           const std::string& key) {
  std::vector<cv::Point2d> px;
  const double w = size.width - 1, h = size.height - 1;
  for (double x = 0; x < w; x += 16) px.insert(px.end(), {{x, 0}, {x, h}});
  for (double y = 0; y < h; y += 16) px.insert(px.end(), {{0, y}, {w, y}});
  px.emplace_back(w, h);
  for (int j = 1; j < 10; ++j)
    for (int i = 1; i < 17; ++i) px.emplace_back(w * i / 17.0, h * j / 10.0);
  const std::vector<cv::Point2d> n = undistort_normalized(px, K, D);
  std::vector<cv::Point3d> obj(n.size());
  for (size_t i = 0; i < n.size(); ++i) obj[i] = cv::Point3d(n[i].x, n[i].y, 1.0);
  std::vector<cv::Point2d> back;
  cv::Mat J;
  const cv::Vec3d zero(0, 0, 0);
  cv::projectPoints(obj, zero, zero, cv::Mat(K), D, back, J);
  const double scale = K(0, 0) * K(1, 1);
  for (size_t k = 0; k < px.size(); ++k) {
    // d pixel / d (x, y) at z = 1: the translation columns of projectPoints's Jacobian.
    const double a = J.at<double>(int(2 * k), 3), b = J.at<double>(int(2 * k), 4);
    const double c = J.at<double>(int(2 * k + 1), 3), d = J.at<double>(int(2 * k + 1), 4);
    const double err = std::hypot(back[k].x - px[k].x, back[k].y - px[k].y);
    const bool reached = std::isfinite(err) && err < 1e-3;
    const bool unfolded = a * d - b * c > 1e-6 * scale;
    if (reached && unfolded) continue;
    char where[64];
    std::snprintf(where, sizeof where, "(%.0f, %.0f)", px[k].x, px[k].y);
    throw DataError(file, "key '" + key + "': a lens model that can be inverted over the " + std::to_string(size.width) +
                              "x" + std::to_string(size.height) + " image, but pixel " + where +
                              (reached ? " lies past a fold of the distortion (its Jacobian is singular or negative)"
                                       : " is reached by no ray (the distortion folds over inside the image)"));
  }
}

bool warn_if_lens_folds(const cv::Matx33d& K, const cv::Mat& D, cv::Size size, const std::string& file,
                        const std::string& key) {
  try {
    check_lens_invertible(K, D, size, file, key);
    return true;
  } catch (const DataError& e) {
    log::warn(std::string(e.what()) + "; pixels past the fold cannot be undistorted (points there are not trusted, "
                                      "rectified images are black there)");
    return false;
  }
}

StereoRig StereoRig::from_calib(const deploy::StereoCalib& c, double alpha, const std::string& source) {
  if (!(alpha == -1 || (alpha >= 0 && alpha <= 1)))
    throw UsageError("alpha: expected -1 or a value in [0, 1], got " + std::to_string(alpha));
  StereoRig r;
  r.size = cv::Size(c.image_width, c.image_height);
  r.K1 = c.K1;
  r.K2 = c.K2;
  r.D1 = c.D1.clone();
  r.D2 = c.D2.clone();
  r.alpha = alpha;
  warn_if_lens_folds(r.K1, r.D1, r.size, source, "D1");
  warn_if_lens_folds(r.K2, r.D2, r.size, source, "D2");
  r.baseline = cv::norm(c.T);
  if (!(r.baseline > 0)) throw DataError(source, "key 'T': the baseline between the IR cameras must not be zero, got T = 0");
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(cv::Mat(c.K1), c.D1, cv::Mat(c.K2), c.D2, r.size, cv::Mat(c.R), cv::Mat(c.T), R1, R2, P1, P2, Q,
                    cv::CALIB_ZERO_DISPARITY, alpha, r.size, &r.roi1, &r.roi2);
  for (const cv::Mat* m : {&R1, &R2, &P1, &P2, &Q})
    if (!cv::checkRange(*m))
      throw DataError(source, "keys 'R', 'T': a stereo pair cv::stereoRectify can rectify, but it gave non-finite matrices");
  r.R1 = cv::Matx33d(R1);
  r.R2 = cv::Matx33d(R2);
  r.P1 = cv::Matx34d(P1);
  r.P2 = cv::Matx34d(P2);
  r.Q = cv::Matx44d(Q);
  r.f = r.P1(0, 0);
  r.cx1 = r.P1(0, 2);
  r.cx2 = r.P2(0, 2);
  r.cy = r.P1(1, 2);
  if (!(r.f > 0) || std::abs(r.P2(1, 3)) > 1e-6 * r.baseline * r.f)
    throw DataError(source, "a horizontal stereo pair (cv::stereoRectify gave a vertical or degenerate one)");
  return r;
}

void StereoRig::rectify_maps(int camera, int m1type, cv::Mat& map1, cv::Mat& map2) const {
  const bool left = camera == 1;
  cv::initUndistortRectifyMap(cv::Mat(left ? K1 : K2), left ? D1 : D2, cv::Mat(left ? R1 : R2),
                              cv::Mat(left ? P1 : P2), size, m1type, map1, map2);
}

std::vector<cv::Point2d> StereoRig::rectify(int camera, const std::vector<cv::Point2d>& px) const {
  const bool left = camera == 1;
  std::vector<cv::Point2d> n = undistort_normalized(px, left ? K1 : K2, left ? D1 : D2);
  const cv::Matx33d& R = left ? R1 : R2;
  const cv::Matx34d& P = left ? P1 : P2;
  std::vector<cv::Point2d> out(n.size());
  for (size_t i = 0; i < n.size(); ++i) {
    cv::Vec3d x = R * cv::Vec3d(n[i].x, n[i].y, 1.0);
    double u = P(0, 0) * x[0] / x[2] + P(0, 2);
    double v = P(1, 1) * x[1] / x[2] + P(1, 2);
    out[i] = cv::Point2d(u, v);
  }
  return out;
}

cv::Vec3d StereoRig::left_ray(const cv::Point2d& p) const {
  const cv::Vec3d r((p.x - cx1) / P1(0, 0), (p.y - cy) / P1(1, 1), 1.0);
  return R1.t() * r;
}

cv::Vec3d StereoRig::triangulate(const cv::Point2d& p, double d) const {
  cv::Vec4d h = Q * cv::Vec4d(p.x, p.y, d, 1.0);
  cv::Vec3d xr(h[0] / h[3], h[1] / h[3], h[2] / h[3]);
  return R1.t() * xr;
}

std::vector<StereoMatch> match_rings(const Ring& left, const std::vector<cv::Point2d>& lr, const Ring& right,
                                     const std::vector<cv::Point2d>& rr, const StereoOptions& o) {
  const size_t NL = left.samples.size(), NR = right.samples.size();
  std::vector<StereoMatch> out(NL);
  if (!NL || !NR) return out;
  // Ring centres in the rectified images: robust circle fits of the rectified samples.
  auto centre = [](const Ring& ring, const std::vector<cv::Point2d>& rect) {
    std::vector<cv::Point2d> pts;
    for (size_t i = 0; i < ring.samples.size(); ++i)
      if (ring.samples[i].valid) pts.push_back(rect[i]);
    return pts.size() >= 10 ? fit_circle_points(pts) : Circle{};
  };
  Circle cl = centre(left, lr), cr = centre(right, rr);
  if (!cl.ok || !cr.ok) return out;
  auto angle_of = [](const cv::Point2d& p, const Circle& c) {
    double a = std::atan2(p.y - c.yc, p.x - c.xc) * 180 / kPi;
    return a < 0 ? a + 360 : a;
  };
  // Right ring as a closed polyline of joined neighbours, its segments grouped by the whole
  // degree of their mid-point angle (counting sort: within a degree in ring order, as a
  // vector per degree held them), in one per-thread buffer.
  struct Seg { double ay, by, ax, bx; size_t j, k; };
  thread_local std::vector<Seg> segs, sorted;
  thread_local std::vector<int> seg_bin;
  thread_local std::vector<size_t> bin_start;
  segs.clear();
  seg_bin.clear();
  bin_start.assign(361, 0);
  for (size_t j = 0; j < NR; ++j) {
    size_t k = (j + 1) % NR;
    if (!right.samples[j].valid || !right.samples[k].valid) continue;
    if (std::hypot(rr[j].x - rr[k].x, rr[j].y - rr[k].y) > o.max_gap_px) continue;
    const double ang = angle_of(0.5 * (rr[j] + rr[k]), cr);
    const int bin = int(std::min(359.0, std::floor(ang)));
    segs.push_back(Seg{rr[j].y, rr[k].y, rr[j].x, rr[k].x, j, k});
    seg_bin.push_back(bin);
    ++bin_start[size_t(bin) + 1];
  }
  for (size_t b = 0; b < 360; ++b) bin_start[b + 1] += bin_start[b];
  sorted.resize(segs.size());
  {
    thread_local std::vector<size_t> fill;
    fill.assign(bin_start.begin(), bin_start.end() - 1);
    for (size_t si = 0; si < segs.size(); ++si) sorted[fill[size_t(seg_bin[si])]++] = segs[si];
  }
  // Each degree's row span, widened by a pixel: a row more than a pixel outside it meets none
  // of its segments (every ya, yb of one sign and at least 1 in size, so ya yb > 0 exactly),
  // and the degree is passed over without looking at them.
  thread_local std::vector<double> bin_ylo, bin_yhi;
  bin_ylo.assign(360, 1e300);
  bin_yhi.assign(360, -1e300);
  for (size_t b = 0; b < 360; ++b)
    for (size_t si = bin_start[b]; si < bin_start[b + 1]; ++si) {
      const double ay = sorted[si].ay, by = sorted[si].by;
      if (std::isnan(ay) || std::isnan(by)) {  // never passed over (as before, whatever NaN does)
        bin_ylo[b] = -HUGE_VAL;
        bin_yhi[b] = HUGE_VAL;
      }
      bin_ylo[b] = std::min({bin_ylo[b], ay, by});
      bin_yhi[b] = std::max({bin_yhi[b], ay, by});
    }
  for (size_t b = 0; b < 360; ++b) {
    bin_ylo[b] -= 1;
    bin_yhi[b] += 1;
  }
  const int gate_bins = int(std::ceil(o.gate_deg)) + 1;
  for (size_t i = 0; i < NL; ++i) {
    if (!left.samples[i].valid) continue;
    const cv::Point2d p = lr[i];
    const double side = p.x - cl.xc;
    const double ang = angle_of(p, cl);
    double best = 1e9;
    StereoMatch m;
    // The best crossing so far; its tangent, confidence and std are derived once, at the end
    // (the same expressions of the same values).
    const Seg* bs = nullptr;
    double bt = 0;
    int b0 = int(std::floor(ang));
    for (int db = -gate_bins; db <= gate_bins; ++db) {
      const size_t bin = size_t(((b0 + db) % 360 + 360) % 360);
      if (p.y < bin_ylo[bin] || p.y > bin_yhi[bin]) continue;  // (a NaN row: never)
      for (size_t si = bin_start[bin]; si < bin_start[bin + 1]; ++si) {
        const Seg& s = sorted[si];
        double ya = s.ay - p.y, yb = s.by - p.y;
        if (ya * yb > 0 || ya == yb) continue;
        double t = ya / (ya - yb);
        double x = s.ax + t * (s.bx - s.ax);
        // The side rule: the crossing on the same side of the ring centre as the left point.
        if ((x - cr.xc) * side < 0) continue;
        double da = std::abs(wrap180(angle_of(cv::Point2d(x, p.y), cr) - ang));
        if (da > o.gate_deg || da >= best) continue;
        best = da;
        m.right_x = x;
        bs = &s;
        bt = t;
      }
    }
    if (!bs) continue;
    {
      const Seg& s = *bs;
      const double t = bt;
      const RingSample &ra = right.samples[s.j], &rb = right.samples[s.k];
      m.ok = true;
      m.left_rect = p;
      m.disparity = p.x - m.right_x;
      m.tangent_deg = std::atan2(std::abs(s.by - s.ay), std::abs(s.bx - s.ax)) * 180 / kPi;
      m.right_confidence = (1 - t) * ra.confidence + t * rb.confidence;
      m.right_pos_std_px = (1 - t) * ra.pos_std_px + t * rb.pos_std_px;
    }
    // Left tangent from the neighbouring samples.
    size_t ip = (i + NL - 1) % NL, in = (i + 1) % NL;
    cv::Point2d a = left.samples[ip].valid ? lr[ip] : p, b = left.samples[in].valid ? lr[in] : p;
    if (a == b) continue;
    double lt = std::atan2(std::abs(b.y - a.y), std::abs(b.x - a.x)) * 180 / kPi;
    m.tangent_deg = std::min(m.tangent_deg, lt);
    out[i] = m;
  }
  return out;
}

Plane fit_plane_ransac(const std::vector<cv::Vec3d>& pts, double inlier_mm, int iterations) {
  Plane best;
  const size_t n = pts.size();
  if (n < 10) return best;
  std::mt19937_64 rng(20251103);
  std::uniform_int_distribution<size_t> pick(0, n - 1);
  size_t best_count = 0;
  cv::Vec4d best_p;
  for (int it = 0; it < iterations; ++it) {
    const cv::Vec3d &a = pts[pick(rng)], &b = pts[pick(rng)], &c = pts[pick(rng)];
    cv::Vec3d nrm = (b - a).cross(c - a);
    double len = cv::norm(nrm);
    if (len < 1e-6) continue;
    nrm /= len;
    double d = -nrm.dot(a);
    // Counted in blocks; a hypothesis that can no longer beat the best (its count plus every
    // point left) is dropped: only `cnt > best_count` is used, and that stays false.
    size_t cnt = 0;
    for (size_t i0 = 0; i0 < n; i0 += 128) {
      if (cnt + (n - i0) <= best_count) break;
      const size_t i1 = std::min(n, i0 + 128);
      for (size_t i = i0; i < i1; ++i)
        if (std::abs(nrm.dot(pts[i]) + d) < inlier_mm) ++cnt;
    }
    if (cnt > best_count) { best_count = cnt; best_p = cv::Vec4d(nrm[0], nrm[1], nrm[2], d); }
  }
  if (best_count < 10) return best;
  // Least squares on the inliers (twice: refit, re-select).
  cv::Vec4d pl = best_p;
  std::vector<char> in(n);
  for (int round = 0; round < 3; ++round) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    size_t cnt = 0;
    for (size_t i = 0; i < n; ++i) {
      in[i] = std::abs(pl[0] * pts[i][0] + pl[1] * pts[i][1] + pl[2] * pts[i][2] + pl[3]) < inlier_mm;
      if (in[i]) { mean += Eigen::Vector3d(pts[i][0], pts[i][1], pts[i][2]); ++cnt; }
    }
    if (cnt < 10) return best;
    mean /= double(cnt);
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < n; ++i)
      if (in[i]) {
        Eigen::Vector3d d = Eigen::Vector3d(pts[i][0], pts[i][1], pts[i][2]) - mean;
        C += d * d.transpose();
      }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
    Eigen::Vector3d nrm = es.eigenvectors().col(0);
    if (nrm.z() < 0) nrm = -nrm;
    pl = cv::Vec4d(nrm.x(), nrm.y(), nrm.z(), -nrm.dot(mean));
    best.inliers = int(cnt);
    best.rms_mm = std::sqrt(std::max(0.0, es.eigenvalues()(0)) / double(cnt));
  }
  best.p = pl;
  best.ok = true;
  return best;
}

std::optional<cv::Vec3d> intersect_plane(const Plane& plane, const cv::Vec3d& ray) {
  double den = plane.p[0] * ray[0] + plane.p[1] * ray[1] + plane.p[2] * ray[2];
  if (std::abs(den) < 1e-9) return std::nullopt;
  double t = -plane.p[3] / den;
  if (!(t > 0)) return std::nullopt;
  return cv::Vec3d(ray * t);
}

}  // namespace pipescan::profile
