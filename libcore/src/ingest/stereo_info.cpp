// calib/stereo.yml from CameraInfo (ingest/stereo_info.hpp).
#include "pipescan/ingest/stereo_info.hpp"

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"

namespace pipescan::ingest {
namespace {

cv::Matx33d mat3(const std::vector<double>& v) {
  cv::Matx33d m;
  for (int i = 0; i < 9; ++i) m.val[i] = v[size_t(i)];
  return m;
}

cv::Mat distortion(const CameraInfo& c, const std::string& topic) {
  const size_t n = c.D.size();
  if (c.distortion_model != "plumb_bob" && c.distortion_model != "rational_polynomial" && !c.distortion_model.empty())
    throw DataError(topic, "a CameraInfo distortion_model plumb_bob or rational_polynomial (OpenCV's k1 k2 p1 p2 k3 ...), "
                           "got '" + c.distortion_model + "': give --calib");
  if (n == 0) return cv::Mat::zeros(1, 5, CV_64F);
  if (n != 4 && n != 5 && n != 8 && n != 12 && n != 14)
    throw DataError(topic, "4, 5, 8, 12 or 14 distortion coefficients D, got " + std::to_string(n));
  cv::Mat d(1, int(n), CV_64F);
  for (size_t i = 0; i < n; ++i) d.at<double>(0, int(i)) = c.D[i];
  return d;
}

const CameraInfo& need(const std::optional<CameraInfo>& c, const std::string& role, const std::string& topic) {
  if (!c)
    throw DataError(topic.empty() ? role : topic,
                    "a sensor_msgs/CameraInfo for " + role + " (topic map key " + role +
                        "_info) to make calib/stereo.yml from, or --calib");
  return *c;
}

// root_T_frame: the frame's pose in the root of its tree (at most 64 links, no cycles).
std::pair<std::string, TfLink> to_root(const std::map<std::string, TfLink>& tf, const std::string& frame) {
  TfLink acc;
  std::string at = frame;
  for (int depth = 0; depth < 64; ++depth) {
    auto it = tf.find(at);
    if (it == tf.end()) return {at, acc};
    acc.t = it->second.R * acc.t + it->second.t;
    acc.R = it->second.R * acc.R;
    at = it->second.parent;
  }
  return {"", acc};  // a cycle or a chain too deep: not linked
}

}  // namespace

std::optional<TfLink> tf_between(const std::map<std::string, TfLink>& tf, const std::string& to, const std::string& from) {
  if (to.empty() || from.empty()) return std::nullopt;
  const auto [root_a, a] = to_root(tf, to);
  const auto [root_b, b] = to_root(tf, from);
  if (root_a.empty() || root_a != root_b) return std::nullopt;
  // X_root = Ra X_to + ta = Rb X_from + tb  ->  X_to = Ra^T Rb X_from + Ra^T (tb - ta).
  TfLink r;
  r.parent = to;
  r.R = a.R.t() * b.R;
  r.t = a.R.t() * (b.t - a.t);
  return r;
}

deploy::StereoCalib stereo_from_camera_info(const std::array<std::optional<CameraInfo>, kCameras>& info,
                                            const std::array<std::string, kRoles>& topics, bool have_rgb,
                                            const std::map<std::string, TfLink>& tf) {
  const std::string lt = topics[size_t(Role::LeftInfo)], rt = topics[size_t(Role::RightInfo)];
  const CameraInfo& l = need(info[0], "left", lt);
  const CameraInfo& r = need(info[1], "right", rt);
  deploy::StereoCalib c;
  c.image_width = l.width;
  c.image_height = l.height;
  c.K1 = mat3(l.K);
  c.K2 = mat3(r.K);
  c.D1 = distortion(l, lt);
  c.D2 = distortion(r, rt);
  // X_rect_left = R1 X_left, X_rect_right = R2 X_right = X_rect_left - (B, 0, 0).
  const double fx = r.P[0], tx = r.P[3];
  if (fx > 0 && tx != 0) {
    const double baseline_mm = -tx / fx * 1000.0;
    const cv::Matx33d R1 = mat3(l.R), R2 = mat3(r.R);
    c.R = R2.t() * R1;
    c.T = -(R2.t() * cv::Vec3d(baseline_mm, 0, 0));
  } else if (const auto link = tf_between(tf, r.frame_id, l.frame_id)) {
    c.R = link->R;
    c.T = link->t * 1000.0;
  } else {
    throw DataError(rt, "a right CameraInfo projection P with fx > 0 and Tx = -fx B != 0 (the stereo baseline), or tf "
                        "between frames " + l.frame_id + " and " + r.frame_id + "; got fx " + std::to_string(fx) +
                            ", Tx " + std::to_string(tx) + ": give --calib");
  }
  const std::optional<CameraInfo>& rgb = info[2];
  if (have_rgb && rgb) {
    c.rgb_width = rgb->width;
    c.rgb_height = rgb->height;
    c.K3 = mat3(rgb->K);
    c.D3 = distortion(*rgb, topics[size_t(Role::RgbInfo)]);
  } else {
    if (have_rgb) throw DataError(topics[size_t(Role::Rgb)], "a CameraInfo for the RGB camera (rgb_info), or --calib");
    c.rgb_width = l.width;
    c.rgb_height = l.height;
    c.K3 = c.K1;
    c.D3 = c.D1.clone();
  }
  c.R3 = cv::Matx33d::eye();
  c.T3 = cv::Vec3d(0, 0, 0);
  if (!have_rgb) return c;
  if (const auto link = tf_between(tf, rgb->frame_id, l.frame_id)) {
    c.R3 = link->R;
    c.T3 = link->t * 1000.0;
  } else {
    log::warn("calib/stereo.yml from CameraInfo: no tf between " + l.frame_id + " and " + rgb->frame_id +
              " for the RGB camera's pose (R3, T3), written as the left camera's; give --calib for the rig's own");
  }
  return c;
}

}  // namespace pipescan::ingest
