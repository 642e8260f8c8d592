#include "pipescan/profile/motion_axis.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <deque>
#include <filesystem>
#include <limits>

#include "pipescan/core/error.hpp"
#include "pipescan/core/math.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/png.hpp"
#include "pipescan/profile/stereo.hpp"

namespace fs = std::filesystem;

namespace pipescan::profile {

namespace {
using V3 = Eigen::Vector3d;
using M3 = Eigen::Matrix3d;

V3 bearing(const cv::Point2d& p) { return V3(p.x, p.y, 1.0).normalized(); }

M3 rotation_of(const V3& w) {
  const double a = w.norm();
  if (a < 1e-15) return M3::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

// Signed sine of the angle between bearing b and the epipolar plane of bearing a under
// x_b = R x_a + t: the plane's normal is t x (R a).
double epipolar_residual(const V3& a, const V3& b, const M3& R, const V3& t) {
  const V3 n = t.cross(R * a);
  const double nn = n.norm();
  return nn > 1e-15 ? b.dot(n) / nn : 0.0;
}

// Two unit vectors perpendicular to t (the translation's tangent plane).
void tangent_basis(const V3& t, V3& e1, V3& e2) {
  const V3 ref = std::abs(t.x()) < 0.9 ? V3::UnitX() : V3::UnitY();
  e1 = (ref - ref.dot(t) * t).normalized();
  e2 = t.cross(e1);
}

struct Pose {
  M3 R = M3::Identity();
  V3 t{0, 0, 1};
};

// Gauss-Newton (Huber-weighted) on the 5 degrees of freedom of a relative pose: a rotation
// increment w (R <- exp(w) R) and a step of t in its tangent plane. Forward-difference
// Jacobian: 5 extra residual passes over a few hundred points are cheap next to the tracking.
double refine_pose(const std::vector<V3>& A, const std::vector<V3>& B, const std::vector<int>& use, Pose& p,
                   double huber, bool rotation) {
  double rms = 0;
  for (int it = 0; it < 15; ++it) {
    V3 e1, e2;
    tangent_basis(p.t, e1, e2);
    auto pose_of = [&](const Eigen::Matrix<double, 5, 1>& x) {
      Pose q;
      q.R = rotation_of(x.head<3>()) * p.R;
      q.t = (p.t + x[3] * e1 + x[4] * e2).normalized();
      return q;
    };
    Eigen::Matrix<double, 5, 5> H = Eigen::Matrix<double, 5, 5>::Zero();
    Eigen::Matrix<double, 5, 1> g = Eigen::Matrix<double, 5, 1>::Zero();
    const double h = 1e-7;
    Pose dq[5];
    for (int k = 0; k < 5; ++k) {
      Eigen::Matrix<double, 5, 1> x = Eigen::Matrix<double, 5, 1>::Zero();
      x[k] = h;
      dq[k] = pose_of(x);
    }
    double ss = 0, sw = 0;
    for (int i : use) {
      const double r = epipolar_residual(A[size_t(i)], B[size_t(i)], p.R, p.t);
      Eigen::Matrix<double, 5, 1> J;
      for (int k = 0; k < 5; ++k) J[k] = (epipolar_residual(A[size_t(i)], B[size_t(i)], dq[k].R, dq[k].t) - r) / h;
      const double w = std::abs(r) <= huber ? 1.0 : huber / std::abs(r);
      H += w * J * J.transpose();
      g += w * J * r;
      ss += w * r * r;
      sw += w;
    }
    rms = std::sqrt(ss / std::max(sw, 1e-12));
    Eigen::Matrix<double, 5, 1> dx = Eigen::Matrix<double, 5, 1>::Zero();
    if (rotation) dx = H.ldlt().solve(-g);
    else dx.tail<2>() = H.bottomRightCorner<2, 2>().ldlt().solve(-g.tail<2>());
    if (!dx.allFinite()) break;
    p = pose_of(dx);
    if (dx.norm() < 1e-10) break;
  }
  return rms;
}
}  // namespace

MotionPair relative_motion(const std::vector<cv::Point2d>& a, const std::vector<cv::Point2d>& b, int forward,
                           const MotionAxisOptions& opt, const Eigen::Matrix3d& R_ab) {
  MotionPair out;
  out.tracks = int(a.size());
  if (int(a.size()) < opt.min_tracks) {
    out.why = std::to_string(a.size()) + " tracks (fewer than " + std::to_string(opt.min_tracks) + ")";
    return out;
  }
  std::vector<V3> A(a.size()), B(b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    A[i] = bearing(a[i]);
    B[i] = bearing(b[i]);
  }
  // Essential matrix on normalised points (focal 1): Sampson distances there are angles near
  // the centre and smaller toward a wide lens's edge, so the RANSAC gate is generous and the
  // angular refinement below re-selects the inliers.
  const double thr = 3 * std::tan(opt.ransac_deg * kDeg);
  cv::Mat mask;
  cv::Mat E = cv::findEssentialMat(a, b, 1.0, cv::Point2d(0, 0), cv::RANSAC, 0.9999, thr, mask);
  if (E.rows != 3 || E.cols != 3) {
    out.why = "no essential matrix";
    return out;
  }
  cv::Mat Rcv, tcv;
  cv::recoverPose(E, a, b, Rcv, tcv, 1.0, cv::Point2d(0, 0), mask);
  Pose p;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) p.R(r, c) = Rcv.at<double>(r, c);
    p.t[r] = tcv.at<double>(r);
  }
  p.t.normalize();
  if (!opt.rotation) {
    const V3 C = -(p.R.transpose() * p.t);  // the same camera centre under the given rotation
    p.R = R_ab;
    p.t = -(R_ab * C).normalized();
  }
  const double gate = std::sin(opt.ransac_deg * kDeg);
  std::vector<int> use;
  for (int i = 0; i < mask.rows; ++i)
    if (mask.at<uchar>(i)) use.push_back(i);
  double rms = 0;
  for (int pass = 0; pass < 3 && int(use.size()) >= opt.min_tracks; ++pass) {
    rms = refine_pose(A, B, use, p, gate, opt.rotation);
    use.clear();
    for (size_t i = 0; i < A.size(); ++i)
      if (std::abs(epipolar_residual(A[i], B[i], p.R, p.t)) <= 2 * gate) use.push_back(int(i));
  }
  out.inliers = int(use.size());
  if (out.inliers < opt.min_tracks) {
    out.why = std::to_string(out.inliers) + " inliers of " + std::to_string(a.size()) + " tracks";
    return out;
  }
  // Camera b's centre in frame a: x_b = R x_a + t  =>  C_b = -R^T t.
  V3 dir = -(p.R.transpose() * p.t);
  if (dir.z() * forward < 0) dir = -dir;
  out.dir_camera = dir.normalized();
  out.rotation_deg = Eigen::AngleAxisd(p.R).angle() / kDeg;
  out.turn_camera = p.R;
  out.rms_deg = std::asin(std::min(1.0, rms)) / kDeg;
  out.ok = true;
  return out;
}

// ---------- tracking ----------

int FrameTracker::add(const cv::Mat& grey) {
  std::vector<cv::Mat> pyr;
  const cv::Size win(opt_.lk_window_px, opt_.lk_window_px);
  cv::buildOpticalFlowPyramid(grey, pyr, win, opt_.lk_levels);
  const int margin = opt_.lk_window_px / 2 + 2;
  if (n_ > 0) {
    std::vector<cv::Point2f> p0, p1, pb;
    std::vector<size_t> idx;
    for (size_t k = 0; k < tracks_.size(); ++k) {
      Track& t = tracks_[k];
      if (!t.alive) continue;
      p0.push_back(t.pos.back());
      idx.push_back(k);
    }
    if (!p0.empty()) {
      std::vector<uchar> st, stb;
      std::vector<float> err, errb;
      const cv::TermCriteria tc(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.005);
      cv::calcOpticalFlowPyrLK(prev_pyr_, pyr, p0, p1, st, err, win, opt_.lk_levels, tc);
      cv::calcOpticalFlowPyrLK(pyr, prev_pyr_, p1, pb, stb, errb, win, opt_.lk_levels, tc);
      for (size_t m = 0; m < p0.size(); ++m) {
        Track& t = tracks_[idx[m]];
        const cv::Point2f q = p1[m];
        const bool inside = q.x >= margin && q.y >= margin && q.x < grey.cols - margin && q.y < grey.rows - margin;
        const bool good = st[m] && stb[m] && inside && cv::norm(pb[m] - p0[m]) <= opt_.max_fb_px &&
                          grey.at<uchar>(int(q.y), int(q.x)) >= opt_.min_grey;
        if (good) t.pos.push_back(q);
        else t.alive = false;
      }
    }
  }
  detect(grey);
  prev_pyr_ = std::move(pyr);
  return n_++;
}

void FrameTracker::detect(const cv::Mat& grey) {
  int alive = 0;
  for (const Track& t : tracks_) alive += t.alive;
  if (alive >= opt_.max_features * 4 / 5) return;
  // Where new corners may go: lit wall, away from the border and from the live tracks.
  cv::Mat mask = grey >= opt_.min_grey;
  const int margin = opt_.lk_window_px / 2 + 2;
  cv::rectangle(mask, cv::Rect(0, 0, grey.cols, grey.rows), cv::Scalar(0), margin);
  for (const Track& t : tracks_)
    if (t.alive) cv::circle(mask, t.pos.back(), int(opt_.min_distance_px), cv::Scalar(0), -1);
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(grey, corners, opt_.max_features - alive, opt_.quality, opt_.min_distance_px, mask, 7);
  for (const cv::Point2f& c : corners) {
    Track t;
    t.first = n_;
    t.pos.push_back(c);
    tracks_.push_back(std::move(t));
  }
}

void FrameTracker::matches(int i, int j, std::vector<cv::Point2f>& pi, std::vector<cv::Point2f>& pj) const {
  pi.clear();
  pj.clear();
  for (const Track& t : tracks_) {
    const int last = t.first + int(t.pos.size()) - 1;
    if (t.first > i || last < j) continue;
    pi.push_back(t.pos[size_t(i - t.first)]);
    pj.push_back(t.pos[size_t(j - t.first)]);
  }
}

void FrameTracker::forget_before(int keep_from) {
  tracks_.erase(std::remove_if(tracks_.begin(), tracks_.end(),
                               [&](const Track& t) { return !t.alive && t.first + int(t.pos.size()) - 1 < keep_from; }),
                tracks_.end());
}

// ---------- the run ----------

namespace {
double interp_distance(const std::vector<deploy::OdomSample>& enc, double t) {
  if (enc.empty()) return 0;
  if (t <= enc.front().t_s) return enc.front().distance_m;
  if (t >= enc.back().t_s) return enc.back().distance_m;
  auto it = std::lower_bound(enc.begin(), enc.end(), t, [](const deploy::OdomSample& s, double v) { return s.t_s < v; });
  auto lo = it - 1;
  const double span = it->t_s - lo->t_s;
  const double f = span > 0 ? (t - lo->t_s) / span : 0;
  return lo->distance_m + f * (it->distance_m - lo->distance_m);
}

cv::Mat grey_of(const cv::Mat& img) {
  cv::Mat g;
  if (img.channels() == 3) cv::cvtColor(img, g, cv::COLOR_BGR2GRAY);
  else if (img.channels() == 4) cv::cvtColor(img, g, cv::COLOR_BGRA2GRAY);
  else g = img;
  if (g.depth() == CV_16U) g.convertTo(g, CV_8U, 1.0 / 257);
  return g;
}
// The robot's own lamp lights the wall by 1 / range^2: a brightness field fixed in the image,
// which the tracks, drawn toward it, follow by a fraction of their flow (the travel then reads
// short by that fraction, docs/profiling.md#travel-from-the-cameras-motion). Dividing by the
// local mean over light_sigma_px leaves the wall's own texture. Pixels darker than min_grey stay
// dark (masked).
cv::Mat flatten_light(const cv::Mat& g, const MotionAxisOptions& opt) {
  if (!(opt.light_sigma_px > 0)) return g;
  cv::Mat f, m;
  g.convertTo(f, CV_32F);
  cv::GaussianBlur(f, m, cv::Size(), opt.light_sigma_px);
  cv::Mat out;
  cv::divide(f, cv::max(m, 1.0f), out, 96.0);
  cv::Mat o8;
  out.convertTo(o8, CV_8U);
  o8.setTo(0, g < opt.min_grey);
  return o8;
}
}  // namespace

namespace {
using PairTracks = MotionTracks;

// The inclinometer at t: the mean roll and pitch (deg) of the samples within +-0.1 s (its
// noise is per sample); NaN when there are none.
struct Incline {
  double roll_deg, pitch_deg;
};
Incline incline_at(const std::vector<deploy::ImuSample>& imu, double t) {
  double r = 0, p = 0;
  int n = 0;
  for (auto it = std::lower_bound(imu.begin(), imu.end(), t - 0.1,
                                  [](const deploy::ImuSample& x, double v) { return x.t_s < v; });
       it != imu.end() && it->t_s <= t + 0.1; ++it, ++n) {
    r += it->roll_deg;
    p += it->pitch_deg;
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  return n ? Incline{r / n, p / n} : Incline{nan, nan};
}

// Pass 1: tracking through the colour frames, a pair whenever the camera has travelled
// pair_travel_mm since a frame; each pair estimated with no rotation.
void track_pairs(const deploy::Deployment& d, const std::vector<deploy::FrameStamp>& frames,
                 const deploy::StereoCalib& calib, const Eigen::Matrix3d& R3, const MotionAxisOptions& opt,
                 MotionAxes& out, std::vector<PairTracks>& kept) {
  const std::vector<deploy::OdomSample> enc = d.encoder();
  std::vector<double> dist(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    dist[i] = interp_distance(enc, frames[i].t_s);
    out.distance_mm[frames[i].frame] = 1000 * dist[i];
  }
  const double travel_m = opt.pair_travel_mm / 1000.0;
  FrameTracker tracker(opt);
  std::deque<int> pending;  // frame indices waiting for their partner
  std::vector<int> gaps;
  for (size_t j = 0; j < frames.size(); ++j) {
    const std::string path = d.frame_path(deploy::Camera::Rgb, frames[j].frame);
    if (!fs::exists(path)) throw DataError(path, "a colour frame (frames.csv lists frame " + std::to_string(frames[j].frame) + ")");
    tracker.add(flatten_light(grey_of(io::read_image(path)), opt));
    pending.push_back(int(j));
    while (!pending.empty() && std::abs(dist[j] - dist[size_t(pending.front())]) >= travel_m) {
      const int i = pending.front();
      pending.pop_front();
      std::vector<cv::Point2f> pi, pj;
      tracker.matches(i, int(j), pi, pj);
      std::vector<cv::Point2d> ai(pi.begin(), pi.end()), bj(pj.begin(), pj.end());
      const std::vector<cv::Point2d> na = undistort_normalized(ai, calib.K3, calib.D3),
                                     nb = undistort_normalized(bj, calib.K3, calib.D3);
      PairTracks t;
      t.forward = dist[j] >= dist[size_t(i)] ? 1 : -1;
      for (size_t k = 0; k < na.size(); ++k) {
        const double ra = std::hypot(na[k].x, na[k].y), rb = std::hypot(nb[k].x, nb[k].y);
        if (ra >= opt.min_tan && ra <= opt.max_tan && rb <= opt.max_tan) {
          t.a.push_back(na[k]);
          t.b.push_back(nb[k]);
        }
      }
      MotionPair p = relative_motion(t.a, t.b, t.forward, opt);
      p.frame_a = frames[size_t(i)].frame;
      p.frame_b = frames[j].frame;
      p.t_a_s = frames[size_t(i)].t_s;
      p.t_b_s = frames[j].t_s;
      p.dir_left = (R3.transpose() * p.dir_camera).normalized();
      p.travel_mm = 1000 * (dist[j] - dist[size_t(i)]);
      gaps.push_back(int(j) - i);
      out.pairs.push_back(p);
      // A deterministic thinning for the second pass (memory: the run's pairs are all kept).
      const size_t step = t.a.size() / size_t(std::max(1, opt.max_stored)) + 1;
      PairTracks thin;
      thin.forward = t.forward;
      for (size_t k = 0; k < t.a.size(); k += step) {
        thin.a.push_back(t.a[k]);
        thin.b.push_back(t.b[k]);
      }
      kept.push_back(std::move(thin));
    }
    // A frame waiting longer than 4x the usual gap is in a pause: its partner would mix the
    // pause's drift in; it is dropped.
    while (pending.size() > 1 && int(j) - pending.front() > 4 * std::max(1, gaps.empty() ? 30 : gaps.back()))
      pending.pop_front();
    tracker.forget_before(pending.empty() ? int(j) : pending.front());
  }
  if (!gaps.empty()) {
    std::nth_element(gaps.begin(), gaps.begin() + long(gaps.size() / 2), gaps.end());
    out.gap = gaps[gaps.size() / 2];
  }
}

// Pass 2: each pair again, with the turn the inclinometer logs between its frames held in
// the fit: the pitch change about the camera's x axis and the roll change about its z axis
// (pipe_from_camera's Rx(pitch) Rz(roll): x_b = Rx(-dpitch) Rz(-droll) x_a for small turns).
// The pipe's own slope cancels in the change; yaw is not logged and stays uncorrected.
void imu_turn_pairs(const std::vector<deploy::ImuSample>& imu, const Eigen::Matrix3d& R3,
                    const MotionAxisOptions& opt, const std::vector<PairTracks>& kept, MotionAxes& out) {
  for (size_t k = 0; k < out.pairs.size(); ++k) {
    MotionPair& p = out.pairs[k];
    if (!p.ok) continue;
    const Incline a = incline_at(imu, p.t_a_s), b = incline_at(imu, p.t_b_s);
    if (!std::isfinite(a.roll_deg) || !std::isfinite(b.roll_deg)) continue;
    const Eigen::Matrix3d R_left = (Eigen::AngleAxisd(-(b.pitch_deg - a.pitch_deg) * kDeg, V3::UnitX()) *
                                    Eigen::AngleAxisd(-(b.roll_deg - a.roll_deg) * kDeg, V3::UnitZ()))
                                       .toRotationMatrix();
    const MotionPair q = relative_motion(kept[k].a, kept[k].b, kept[k].forward, opt, R3 * R_left * R3.transpose());
    if (!q.ok) continue;
    p.dir_camera = q.dir_camera;
    p.dir_left = (R3.transpose() * q.dir_camera).normalized();
    p.rotation_deg = q.rotation_deg;
    p.turn_camera = q.turn_camera;
    p.inliers = q.inliers;
    p.rms_deg = q.rms_deg;
  }
}
}  // namespace

MotionAxes estimate_motion_axes(const deploy::Deployment& d, const MotionAxisOptions& opt) {
  MotionAxes out;
  if (!d.has(deploy::Part::Frames)) return out.why = "no frames", out;
  if (!d.has(deploy::Part::Encoder)) return out.why = "no encoder log (odometry/encoder.csv) to pair frames by travel", out;
  std::vector<deploy::FrameStamp> frames = d.frames();
  if (opt.frames_max > 0 && long(frames.size()) > opt.frames_max) frames.resize(size_t(opt.frames_max));
  if (frames.size() < 2) return out.why = "fewer than two frames", out;
  if (!fs::exists(d.frame_path(deploy::Camera::Rgb, frames.front().frame)))
    return out.why = "no colour frames (" + d.frame_path(deploy::Camera::Rgb, frames.front().frame) + ")", out;
  const deploy::StereoCalib calib = d.calib();
  Eigen::Matrix3d R3;  // rgb_from_left
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R3(r, c) = calib.R3(r, c);
  out.rgb_from_left_R = R3;
  for (int r = 0; r < 3; ++r) out.rgb_from_left_T[r] = calib.T3[r];
  std::vector<PairTracks> kept;
  track_pairs(d, frames, calib, R3, opt, out, kept);
  // A pure-translation estimate moves by ~10x the turn between a pair's frames: the turn the
  // inclinometer logs is held in a second fit (docs/profiling.md#pipe-axis-from-motion).
  if (!opt.rotation && opt.imu_turn && d.has(deploy::Part::Imu)) {
    const std::vector<deploy::ImuSample> imu = d.imu();
    if (!imu.empty()) {
      imu_turn_pairs(imu, R3, opt, kept, out);
      out.turn_source = d.path(deploy::Part::Imu);
    }
  }
  if (opt.keep_tracks) out.tracks = std::move(kept);
  size_t ok = 0;
  for (const MotionPair& p : out.pairs) ok += p.ok;
  if (!ok) out.why = out.pairs.empty() ? "the camera never travelled " + io::format_double(opt.pair_travel_mm) + " mm"
                                       : "no pair with enough tracked wall texture";
  return out;
}

namespace {
// The mean of unit directions (left IR camera frame) and their spread about it.
WindowAxis mean_axis(const std::vector<V3>& dirs) {
  WindowAxis w;
  if (dirs.empty()) return w;
  V3 sum = V3::Zero();
  for (const V3& d : dirs) sum += d;
  w.axis = sum.normalized();
  double ss = 0;
  for (const V3& d : dirs) {
    const double a = std::acos(std::clamp(d.dot(w.axis), -1.0, 1.0)) / kDeg;
    ss += a * a;
  }
  w.pairs = int(dirs.size());
  w.std_deg = std::sqrt(ss / double(dirs.size()));
  w.sem_deg = w.std_deg / std::sqrt(double(dirs.size()));
  w.ok = true;
  return w;
}

// A pair's direction is its travel's: a robot reversing within the window points the other
// way, so each is turned to the camera's forward half (z > 0) before the mean.
V3 ahead(const V3& v) { return v.z() < 0 ? V3(-v) : v; }
bool in_window(const MotionPair& p, long frame, long half) {
  return p.ok && p.frame_a <= frame + half && p.frame_b >= frame - half;
}
}  // namespace

WindowAxis window_axis(const std::vector<MotionPair>& pairs, long frame, long half) {
  std::vector<V3> dirs;
  for (const MotionPair& p : pairs)
    if (in_window(p, frame, half)) dirs.push_back(ahead(p.dir_left));
  return mean_axis(dirs);
}

namespace {
// Least squares line c(s) = c0 + g (s - s0) through the points marked in `use`.
bool fit_centre_line(const std::vector<double>& s, const std::vector<V3>& c, const std::vector<bool>& use, AxisDrift& d) {
  double s0 = 0, smin = std::numeric_limits<double>::infinity(), smax = -smin;
  int n = 0;
  V3 c0 = V3::Zero();
  for (size_t i = 0; i < s.size(); ++i)
    if (use[i]) {
      s0 += s[i];
      c0 += c[i];
      smin = std::min(smin, s[i]);
      smax = std::max(smax, s[i]);
      ++n;
    }
  if (n < 3 || smax - smin < 10) return false;
  s0 /= n;
  c0 /= n;
  V3 sc = V3::Zero();
  double ss = 0;
  for (size_t i = 0; i < s.size(); ++i)
    if (use[i]) {
      sc += (s[i] - s0) * (c[i] - c0);
      ss += (s[i] - s0) * (s[i] - s0);
    }
  d.centre = c0;
  d.slope = sc / ss;
  d.distance_mm = s0;
  d.points = n;
  d.ok = c0.allFinite() && d.slope.allFinite();
  return d.ok;
}
}  // namespace

AxisDrift axis_drift(const std::vector<AxisPoint>& points, const MotionAxes& motion) {
  AxisDrift d;
  std::vector<double> s;
  std::vector<V3> c;
  for (const AxisPoint& p : points) {
    s.push_back(p.distance_mm);
    c.push_back(motion.rgb_from_left_R * p.centre_left + motion.rgb_from_left_T);
  }
  std::vector<bool> use(points.size(), true);
  if (!fit_centre_line(s, c, use, d)) return AxisDrift();
  // A ring whose centre is off the line (a bad ellipse: a partial or disturbed ring) is left
  // out: past 3 sigma (1.4826 MAD of the distances from the line), at least 0.3 mm.
  std::vector<double> r(points.size());
  for (size_t i = 0; i < points.size(); ++i) r[i] = (c[i] - d.centre - d.slope * (s[i] - d.distance_mm)).norm();
  const double gate = std::max(0.3, 3 * 1.4826 * median_upper(r));
  bool drop = false;
  for (size_t i = 0; i < points.size(); ++i) drop |= !(use[i] = r[i] <= gate);
  if (drop && !fit_centre_line(s, c, use, d)) return AxisDrift();
  return d;
}

WindowAxis window_axis(const MotionAxes& motion, long frame, long half, const AxisDrift& drift) {
  if (!drift.ok) return window_axis(motion.pairs, frame, half);
  const M3& R3 = motion.rgb_from_left_R;
  std::vector<V3> dirs;
  for (const MotionPair& p : motion.pairs) {
    if (!in_window(p, frame, half) || std::abs(p.travel_mm) < 1e-6) continue;
    // The axis point at b, seen from a (x_a = R^T x_b, the camera's travel apart), minus the
    // one at a, per mm of travel; the line fit's centre at b's distance.
    const V3 cb = drift.centre + drift.slope * (motion.distance_mm.count(p.frame_b)
                                                    ? motion.distance_mm.at(p.frame_b) - drift.distance_mm
                                                    : 0.0);
    const V3 shift = drift.slope + (p.turn_camera.transpose() - M3::Identity()) * cb / p.travel_mm;
    const V3 d_cam = ahead(p.dir_camera) + shift;
    dirs.push_back(ahead((R3.transpose() * d_cam).normalized()));
  }
  return mean_axis(dirs);
}

}  // namespace pipescan::profile
