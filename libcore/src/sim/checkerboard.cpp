// Rendered chessboards for calibrate (see sim/checkerboard.hpp, docs/calibration.md).
#include "pipescan/sim/checkerboard.hpp"
#include "pipescan/core/math.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/io/image_write.hpp"

namespace fs = std::filesystem;

namespace pipescan::sim {

namespace {



// A standard normal variate, a pure function of (key, index).
double gauss(uint64_t key, uint64_t index) {
  const uint64_t a = splitmix64(key ^ splitmix64(index));
  const uint64_t b = splitmix64(a);
  const double u1 = (double(a >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  const double u2 = double(b >> 11) * (1.0 / 9007199254740992.0);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * kPi * u2);
}

// Camera c from left: X_c = Rc X_left + Tc.
void camera_from_left(const deploy::StereoCalib& c, deploy::Camera cam, cv::Matx33d& R, cv::Vec3d& T) {
  switch (cam) {
    case deploy::Camera::Left: R = cv::Matx33d::eye(), T = cv::Vec3d(0, 0, 0); break;
    case deploy::Camera::Right: R = c.R, T = c.T; break;
    case deploy::Camera::Rgb: R = c.R3, T = c.T3; break;
  }
}

void intrinsics_of(const deploy::StereoCalib& c, deploy::Camera cam, cv::Matx33d& K, cv::Mat& D, cv::Size& size) {
  switch (cam) {
    case deploy::Camera::Left: K = c.K1, D = c.D1, size = {c.image_width, c.image_height}; break;
    case deploy::Camera::Right: K = c.K2, D = c.D2, size = {c.image_width, c.image_height}; break;
    case deploy::Camera::Rgb: K = c.K3, D = c.D3, size = {c.rgb_width, c.rgb_height}; break;
  }
}

cv::Matx33d rot_x(double deg) {
  const double a = deg * kPi / 180, c = std::cos(a), s = std::sin(a);
  return {1, 0, 0, 0, c, -s, 0, s, c};
}
cv::Matx33d rot_y(double deg) {
  const double a = deg * kPi / 180, c = std::cos(a), s = std::sin(a);
  return {c, 0, s, 0, 1, 0, -s, 0, c};
}
cv::Matx33d rot_z(double deg) {
  const double a = deg * kPi / 180, c = std::cos(a), s = std::sin(a);
  return {c, -s, 0, s, c, 0, 0, 0, 1};
}

// The board's plane in one camera: X_cam = Rb X_board + tb.
struct PlaneInCam {
  cv::Matx33d Rb;
  cv::Vec3d tb, n;
  double n_t;
};

PlaneInCam plane_in(const cv::Matx33d& Rc, const cv::Vec3d& Tc, const BoardPose& pose) {
  PlaneInCam p;
  p.Rb = Rc * pose.R;
  p.tb = Rc * pose.t + Tc;
  p.n = cv::Vec3d(p.Rb(0, 2), p.Rb(1, 2), p.Rb(2, 2));
  p.n_t = p.n.dot(p.tb);
  return p;
}

}  // namespace

ChessboardRenderer::ChessboardRenderer(const deploy::StereoCalib& calib, const ChessboardSpec& board,
                                       const BoardLight& light, bool with_rgb)
    : calib_(calib), board_(board), light_(light) {
  if (board.inner_cols < 2 || board.inner_rows < 2 || !(board.square_mm > 0) || board.margin_mm < 0)
    throw DataError("checkerboard: expected at least 2x2 inner corners, a positive square and a margin >= 0");
  left_ = std::make_unique<RayTable>(calib.K1, calib.D1, calib.image_width, calib.image_height);
  right_ = std::make_unique<RayTable>(calib.K2, calib.D2, calib.image_width, calib.image_height);
  if (with_rgb) rgb_ = std::make_unique<RayTable>(calib.K3, calib.D3, calib.rgb_width, calib.rgb_height);
}

ChessboardRenderer::~ChessboardRenderer() = default;

cv::Mat ChessboardRenderer::render(deploy::Camera cam, const BoardPose& pose, uint64_t seed) const {
  const RayTable* table = cam == deploy::Camera::Left ? left_.get() : cam == deploy::Camera::Right ? right_.get()
                                                                                                   : rgb_.get();
  if (!table) throw DataError("checkerboard: the renderer was built without the RGB camera");
  cv::Matx33d Rc;
  cv::Vec3d Tc;
  camera_from_left(calib_, cam, Rc, Tc);
  const PlaneInCam P = plane_in(Rc, Tc, pose);
  const int W = table->width(), H = table->height();
  const double s = board_.square_mm, m = board_.margin_mm;
  const double x_sq0 = -s, x_sq1 = board_.inner_cols * s, y_sq0 = -s, y_sq1 = board_.inner_rows * s;

  // Ray (bilinear between the four neighbouring pixel-centre rays; extrapolated at the border).
  auto ray_at = [&](double u, double v) {
    const int u0 = std::clamp(int(std::floor(u)), 0, W - 2), v0 = std::clamp(int(std::floor(v)), 0, H - 2);
    const double a = u - u0, b = v - v0;
    const cv::Vec3f& r00 = table->ray(u0, v0);
    const cv::Vec3f& r10 = table->ray(u0 + 1, v0);
    const cv::Vec3f& r01 = table->ray(u0, v0 + 1);
    const cv::Vec3f& r11 = table->ray(u0 + 1, v0 + 1);
    cv::Vec3d r;
    for (int k = 0; k < 3; ++k)
      r[k] = (1 - a) * (1 - b) * r00[k] + a * (1 - b) * r10[k] + (1 - a) * b * r01[k] + a * b * r11[k];
    return r;
  };
  // Class of what a ray sees: 0 background, 1 white, 2 black; `shade` the incidence factor.
  auto look = [&](const cv::Vec3d& d, double& shade) -> int {
    const double nd = P.n.dot(d);
    if (std::abs(nd) < 1e-12) return 0;
    const double t = P.n_t / nd;
    if (t <= 0) return 0;
    const cv::Vec3d q = P.Rb.t() * (t * d - P.tb);
    const double x = q[0], y = q[1];
    if (x < x_sq0 - m || x > x_sq1 + m || y < y_sq0 - m || y > y_sq1 + m) return 0;
    shade = std::abs(nd) / cv::norm(d);
    if (x < x_sq0 || x >= x_sq1 || y < y_sq0 || y >= y_sq1) return 1;
    const long i = long(std::floor((x - x_sq0) / s)), j = long(std::floor((y - y_sq0) / s));
    return ((i + j) % 2 == 0) ? 2 : 1;  // the square at the board's first corner is black
  };
  auto radiance = [&](int cls, double shade) {
    if (cls == 0) return light_.background;
    const double albedo = cls == 2 ? light_.black : 1.0;
    return light_.gain * albedo * (light_.ambient + (1 - light_.ambient) * shade);
  };

  // Classes at the pixel corners (u - 0.5, v - 0.5); pixels whose four corners agree take
  // their centre sample, the others (an edge crosses them) a 3x3 supersample.
  cv::Mat corner_cls(H + 1, W + 1, CV_8U);
  cv::parallel_for_(cv::Range(0, H + 1), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      uint8_t* row = corner_cls.ptr<uint8_t>(v);
      for (int u = 0; u <= W; ++u) {
        double sh = 0;
        row[u] = uint8_t(look(ray_at(u - 0.5, v - 0.5), sh));
      }
    }
  });

  const bool colour = cam == deploy::Camera::Rgb;
  cv::Mat out(H, W, colour ? CV_8UC3 : CV_8UC1);
  const uint64_t key = splitmix64(seed ^ (0xC4E55B0A2Dull * (uint64_t(cam) + 1)));
  const double tint[3] = {0.94, 1.0, 1.03};  // BGR: slightly warm paper under the robot light
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      const uint8_t* c0 = corner_cls.ptr<uint8_t>(v);
      const uint8_t* c1 = corner_cls.ptr<uint8_t>(v + 1);
      for (int u = 0; u < W; ++u) {
        double L = 0, sh = 0;
        if (c0[u] == c0[u + 1] && c0[u] == c1[u] && c0[u] == c1[u + 1]) {
          const int cls = look(ray_at(u, v), sh);
          L = radiance(cls, sh);
        } else {
          for (int j = -1; j <= 1; ++j)
            for (int i = -1; i <= 1; ++i) {
              sh = 0;
              const int cls = look(ray_at(u + i / 3.0, v + j / 3.0), sh);
              L += radiance(cls, sh);
            }
          L /= 9;
        }
        const uint64_t idx = uint64_t(v) * uint64_t(W) + uint64_t(u);
        if (!colour) {
          const double g = L + light_.noise * gauss(key, idx);
          out.at<uint8_t>(v, u) = uint8_t(std::clamp(std::lround(g), 0L, 255L));
        } else {
          cv::Vec3b& px = out.at<cv::Vec3b>(v, u);
          for (int k = 0; k < 3; ++k) {
            const double g = L * tint[k] + light_.noise * gauss(key + uint64_t(k) * 0x51ED27ull, idx);
            px[k] = uint8_t(std::clamp(std::lround(g), 0L, 255L));
          }
        }
      }
    }
  });
  return out;
}

std::vector<BoardPose> checkerboard_poses(const deploy::StereoCalib& calib, const ChessboardSpec& board, int n,
                                          uint64_t seed, bool with_rgb) {
  struct Target {
    double fx, fy;  // board centre in the left image, fraction of the half size from the principal point
    double ax, ay, az;  // tilts about the board's x and y axes, roll about its normal (deg)
  };
  static const Target base[] = {
      {0.0, 0.0, 20, 0, 5},        {0.0, 0.0, 0, 30, -5},      {0.0, 0.0, -30, -20, 10},
      {-0.55, -0.5, 25, 25, 0},    {0.55, -0.5, 25, -25, 5},   {-0.55, 0.5, -25, 25, -5},
      {0.55, 0.5, -25, -25, 0},    {-0.65, 0.0, 0, 35, 8},     {0.65, 0.0, 10, -35, -8},
      {0.0, -0.6, 35, 0, 3},       {0.0, 0.6, -35, 5, -3},     {-0.35, 0.25, 15, 40, 12},
      {0.35, -0.25, -15, -40, -12}, {0.3, 0.3, 40, 15, 0},     {-0.3, -0.3, -40, -15, 0}};
  const int nbase = int(sizeof(base) / sizeof(base[0]));

  std::vector<deploy::Camera> cams = {deploy::Camera::Left, deploy::Camera::Right};
  if (with_rgb) cams.push_back(deploy::Camera::Rgb);
  // Per camera: pose, intrinsics, and the largest undistorted radius inside the image (beyond
  // it a lens model can fold back, so a projection inside the image proves nothing).
  struct Cam {
    cv::Matx33d R, K;
    cv::Vec3d T;
    cv::Mat D;
    cv::Size size;
    double r_limit;
  };
  std::vector<Cam> cs;
  const cv::TermCriteria undist(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 300, 1e-10);
  for (auto c : cams) {
    Cam k;
    camera_from_left(calib, c, k.R, k.T);
    intrinsics_of(calib, c, k.K, k.D, k.size);
    std::vector<cv::Point2d> px = {{0, 0}, {double(k.size.width - 1), 0}, {0, double(k.size.height - 1)},
                                   {double(k.size.width - 1), double(k.size.height - 1)}},
                             un;
    cv::undistortPoints(px, un, k.K, k.D, cv::noArray(), cv::noArray(), undist);
    k.r_limit = 0;
    for (const auto& p : un) k.r_limit = std::max(k.r_limit, std::hypot(p.x, p.y));
    k.r_limit *= 1.05;
    cs.push_back(k);
  }

  const double s = board.square_mm, half_m = board.margin_mm;
  const cv::Vec3d centre((board.inner_cols - 1) * s / 2, (board.inner_rows - 1) * s / 2, 0);
  std::vector<cv::Point3d> outline;
  const double x0 = -s - half_m, x1 = board.inner_cols * s + half_m, y0 = -s - half_m, y1 = board.inner_rows * s + half_m;
  for (int i = 0; i <= 16; ++i) {
    const double a = i / 16.0;
    outline.push_back({x0 + a * (x1 - x0), y0, 0});
    outline.push_back({x0 + a * (x1 - x0), y1, 0});
    outline.push_back({x0, y0 + a * (y1 - y0), 0});
    outline.push_back({x1, y0 + a * (y1 - y0), 0});
  }
  const double edge_px = 8, max_oblique_cos = std::cos(60 * kPi / 180);

  auto visible = [&](const BoardPose& pose) {
    for (const auto& k : cs) {
      const cv::Matx33d Rb = k.R * pose.R;
      const cv::Vec3d tb = k.R * pose.t + k.T;
      const cv::Vec3d n(Rb(0, 2), Rb(1, 2), Rb(2, 2));
      const cv::Vec3d c = Rb * centre + tb;
      if (c[2] <= 0 || std::abs(n.dot(c)) / cv::norm(c) < max_oblique_cos) return false;
      std::vector<cv::Point3d> pc;
      for (const auto& p : outline) {
        const cv::Vec3d X = Rb * cv::Vec3d(p.x, p.y, p.z) + tb;
        if (X[2] < 50 || std::hypot(X[0] / X[2], X[1] / X[2]) > k.r_limit) return false;
        pc.push_back({X[0], X[1], X[2]});
      }
      std::vector<cv::Point2d> img;
      cv::projectPoints(pc, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k.K, k.D, img);
      for (const auto& q : img)
        if (q.x < edge_px || q.y < edge_px || q.x > k.size.width - 1 - edge_px || q.y > k.size.height - 1 - edge_px)
          return false;
    }
    return true;
  };

  std::vector<BoardPose> poses;
  const Cam& L = cs[0];
  for (int v = 0; v < n; ++v) {
    Target t = base[v % nbase];
    if (v >= nbase) {  // further rounds: the same layout, jittered
      const uint64_t key = splitmix64(seed * 0x9E37ull + uint64_t(v));
      auto jit = [&](int k, double amp) { return amp * std::tanh(gauss(key, uint64_t(k))); };
      t.fx = std::clamp(t.fx + jit(0, 0.1), -0.7, 0.7);
      t.fy = std::clamp(t.fy + jit(1, 0.1), -0.65, 0.65);
      t.ax += jit(2, 8);
      t.ay += jit(3, 8);
      t.az += jit(4, 10);
    }
    std::vector<cv::Point2d> px = {{L.K(0, 2) + t.fx * L.size.width / 2, L.K(1, 2) + t.fy * L.size.height / 2}}, un;
    cv::undistortPoints(px, un, L.K, L.D, cv::noArray(), cv::noArray(), undist);
    const cv::Vec3d dir(un[0].x, un[0].y, 1);
    // Tilts are relative to the line of sight: first turn the board to face the camera
    // along `dir`, then tilt it, so that obliqueness is the tilt wherever the board is.
    const cv::Vec3d ez(0, 0, 1), d_unit = cv::normalize(dir);
    cv::Vec3d axis = ez.cross(d_unit);
    const double sin_a = cv::norm(axis);
    cv::Matx33d face = cv::Matx33d::eye();
    if (sin_a > 1e-12) {
      axis *= std::atan2(sin_a, d_unit.dot(ez)) / sin_a;
      cv::Rodrigues(axis, face);
    }
    BoardPose pose;
    pose.R = face * rot_z(t.az) * rot_y(t.ay) * rot_x(t.ax);
    bool ok = false;
    for (double z = 200; z < 5000; z *= 1.02) {
      pose.t = z * dir - pose.R * centre;
      if (visible(pose)) {
        ok = true;
        break;
      }
    }
    if (!ok)
      throw DataError("checkerboard: cannot place view " + std::to_string(v) +
                      " of the board in every camera's field (board too large for the rig?)");
    poses.push_back(pose);
  }
  return poses;
}

std::vector<BoardPose> write_checkerboard_set(const std::string& dir, const deploy::StereoCalib& calib,
                                              const ChessboardSpec& board, int n_views, uint64_t seed, bool with_rgb,
                                              int png_compression) {
  const auto poses = checkerboard_poses(calib, board, n_views, seed, with_rgb);
  ChessboardRenderer renderer(calib, board, BoardLight{}, with_rgb);
  std::vector<std::pair<deploy::Camera, std::string>> cams = {{deploy::Camera::Left, "left"},
                                                               {deploy::Camera::Right, "right"}};
  if (with_rgb) cams.push_back({deploy::Camera::Rgb, "rgb"});
  for (const auto& c : cams) {
    std::error_code ec;
    fs::create_directories(dir + "/" + c.second, ec);
    if (ec) throw DataError(dir + "/" + c.second, "cannot create the folder: " + ec.message());
  }
  log::Progress progress("checkerboard", size_t(n_views), "views");
  for (int v = 0; v < n_views; ++v) {
    char name[32];
    std::snprintf(name, sizeof name, "%03d.png", v);
    for (const auto& c : cams) {
      const cv::Mat img = renderer.render(c.first, poses[size_t(v)], splitmix64(seed + 0x5EEDull * uint64_t(v + 1)));
      const std::string path = dir + "/" + c.second + "/" + name;
      io::write_png(path, img, png_compression, /*sync=*/false);  // as the frames (pipesim.cpp)
    }
    progress.tick();
  }
  progress.finish();
  return poses;
}

}  // namespace pipescan::sim
