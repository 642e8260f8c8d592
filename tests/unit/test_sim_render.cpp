// pipesim image formation: the ray table inverts the lens, the rendered laser ring lies where
// projecting the true ring through the calibration puts it, and the images are deterministic.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <cmath>
#include <functional>
#include <memory>
#include <numeric>
#include <string>
#include <vector>

#include "pipescan/core/error.hpp"
#include "pipescan/sim/render.hpp"
#include "pipescan/sim/scene.hpp"
#include "pipescan/sim/scene_surface.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using namespace pipescan::sim;

namespace {

constexpr double kPi = 3.14159265358979323846;

// The clean sensor: no speckle, no read noise, so the only errors left are geometric.
LaserConfig clean_laser(double distance_mm) {
  LaserConfig l;
  l.distance_mm = distance_mm;
  l.speckle = 0;
  l.read_noise = 0;
  return l;
}

struct RingPoint {
  double theta_deg;
  cv::Point2d predicted;
  double peak;       // profile maximum above ambient (grey levels)
  double error_px;   // |rendered centroid - predicted| along the ring's image normal
};

double bilinear(const cv::Mat& img, double x, double y) {
  const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
  const double ax = x - x0, ay = y - y0;
  auto at = [&](int u, int v) {
    return img.depth() == CV_16U ? img.at<uint16_t>(v, u) / 257.0 : double(img.at<uint8_t>(v, u));
  };
  return (1 - ay) * ((1 - ax) * at(x0, y0) + ax * at(x0 + 1, y0)) + ay * ((1 - ax) * at(x0, y0 + 1) + ax * at(x0 + 1, y0 + 1));
}

// The truth: for each clock angle, the wall point that lies on the laser plane (radius from
// `radius_at`, solved by fixed point since the plane may be tilted), projected into the camera
// with cv::projectPoints; then the rendered profile across the ring at that point.
std::vector<RingPoint> measure_ring(const cv::Mat& img, const cv::Matx33d& K, const cv::Mat& D,
                                    const Eigen::Isometry3d& cam_from_pipe, const Eigen::Isometry3d& pipe_from_left,
                                    double laser_distance_mm, const std::function<double(double, double)>& radius_at,
                                    double ambient) {
  const Eigen::Vector3d n = pipe_from_left.linear() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d c = pipe_from_left.translation() + laser_distance_mm * n;
  auto ring_point = [&](double th_deg) {
    const double t = th_deg * kPi / 180;
    // g(z): signed distance to the plane of the wall point (r(z) sin t, -r(z) cos t, z).
    // (Oriented to increase with z: the sheet faces -z when the robot does.)
    const double sgn = n.z() >= 0 ? 1.0 : -1.0;
    auto g = [&](double z) {
      const double r = radius_at(z * 1e-3, th_deg);
      return sgn * (n.x() * r * std::sin(t) - n.y() * r * std::cos(t) + n.z() * z - n.dot(c));
    };
    // Fixed point for a start, then bisection on a bracket to 1e-9 mm, so a steep wall (where
    // the fixed point need not converge) is solved as tightly as a cylinder.
    double z = c.z();
    for (int i = 0; i < 20; ++i) z -= g(z) / std::abs(n.z());
    double lo = z, hi = z;
    for (double h = 1e-6; !(g(lo) <= 0 && g(hi) >= 0) && h < 100; h *= 2) {
      lo = z - h;
      hi = z + h;
    }
    if (g(lo) <= 0 && g(hi) >= 0)
      while (hi - lo > 1e-9) {
        const double m = 0.5 * (lo + hi);
        (g(m) < 0 ? lo : hi) = m;
      }
    z = 0.5 * (lo + hi);
    const double r = radius_at(z * 1e-3, th_deg);
    return Eigen::Vector3d(r * std::sin(t), -r * std::cos(t), z);
  };
  auto project = [&](const Eigen::Vector3d& p_pipe, bool* ok) {
    const Eigen::Vector3d pc = cam_from_pipe * p_pipe;
    *ok = pc.z() > 1;
    std::vector<cv::Point3d> obj{cv::Point3d(pc.x(), pc.y(), pc.z())};
    std::vector<cv::Point2d> out;
    cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv::Mat(K), D, out);
    return out[0];
  };
  std::vector<RingPoint> pts;
  const double margin = 14;
  for (int k = 0; k < 720; ++k) {
    const double th = k * 0.5;
    bool ok0, ok1, ok2;
    const cv::Point2d p = project(ring_point(th), &ok0);
    const cv::Point2d pa = project(ring_point(th - 0.05), &ok1);
    const cv::Point2d pb = project(ring_point(th + 0.05), &ok2);
    if (!ok0 || !ok1 || !ok2) continue;
    cv::Point2d tan = pb - pa;
    tan *= 1.0 / std::hypot(tan.x, tan.y);
    const cv::Point2d nrm(-tan.y, tan.x);
    if (p.x < margin || p.y < margin || p.x > img.cols - 1 - margin || p.y > img.rows - 1 - margin) continue;
    // Profile across the ring, 0.25 px steps over +-10 px.
    std::vector<double> t, w;
    for (int i = -40; i <= 40; ++i) {
      const double s = i * 0.25;
      t.push_back(s);
      w.push_back(bilinear(img, p.x + s * nrm.x, p.y + s * nrm.y) - ambient);
    }
    const size_t im = size_t(std::max_element(w.begin(), w.end()) - w.begin());
    const double wmax = w[im];
    if (!(wmax > 3)) continue;
    // Intensity-weighted centroid over the contiguous part above 5% of the maximum.
    const double thr = 0.05 * wmax;
    size_t a = im, b = im;
    while (a > 0 && w[a - 1] > thr) --a;
    while (b + 1 < w.size() && w[b + 1] > thr) ++b;
    if (a == 0 || b + 1 == w.size()) continue;  // profile cut by the window: not measurable
    double sw = 0, st = 0;
    for (size_t i = a; i <= b; ++i) {
      sw += w[i] - thr;
      st += (w[i] - thr) * t[i];
    }
    pts.push_back({th, p, wmax, std::abs(st / sw)});
  }
  return pts;
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5))];
}

Eigen::Isometry3d right_from_left(const deploy::StereoCalib& c) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) t.linear()(r, k) = c.R(r, k);
    t.translation()[r] = c.T[r];
  }
  return t;
}

// A cylinder with a dark, low-IR-reflectance band of clock angles (the thesis's black surface).
class DarkPatchSurface : public PipeSurface {
 public:
  DarkPatchSurface(double r, double th0, double th1) : r_(r), th0_(th0), th1_(th1) {}
  double radius_mm(double, double) const override { return r_; }
  SurfaceSample sample(double, double th) const override {
    SurfaceSample s;
    s.radius_mm = r_;
    const bool dark = th >= th0_ && th <= th1_;
    s.rgb[0] = s.rgb[1] = s.rgb[2] = dark ? 0.03f : 0.5f;
    s.ir_reflectance = dark ? 0.04f : 0.6f;
    return s;
  }
  double min_radius_mm() const override { return r_; }
  double max_radius_mm() const override { return r_; }

 private:
  double r_, th0_, th1_;
};

// A cylinder with a smooth inward bump (cosine cap), for the non-analytic ray-casting path.
class BumpSurface : public PipeSurface {
 public:
  BumpSurface(double r, double z0_m, double th0, double height, double half_size_mm)
      : r_(r), z0_(z0_m), th0_(th0), h_(height), a_(half_size_mm) {}
  double radius_mm(double z_m, double th) const override {
    double dth = std::remainder(th - th0_, 360.0);
    const double dx = dth * kPi / 180 * r_, dz = (z_m - z0_) * 1000;
    const double q = std::hypot(dx, dz) / a_;
    return q >= 1 ? r_ : r_ - h_ * 0.5 * (1 + std::cos(kPi * q));
  }
  SurfaceSample sample(double z, double th) const override {
    SurfaceSample s;
    s.radius_mm = radius_mm(z, th);
    s.rgb[0] = s.rgb[1] = s.rgb[2] = 0.5f;
    s.ir_reflectance = 0.6f;
    return s;
  }
  double min_radius_mm() const override { return r_ - h_; }
  double max_radius_mm() const override { return r_; }

 private:
  double r_, z0_, th0_, h_, a_;
};

class SimRender : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { rig_ = std::make_unique<deploy::StereoCalib>(default_rig()); }
  static void TearDownTestSuite() { rig_.reset(); }
  static std::unique_ptr<deploy::StereoCalib> rig_;
};
std::unique_ptr<deploy::StereoCalib> SimRender::rig_;

struct Stats {
  double median = NAN, p95 = NAN;
  size_t n = 0;
};
Stats stats_of(const std::vector<RingPoint>& pts) {
  std::vector<double> e;
  for (const auto& p : pts) e.push_back(p.error_px);
  return {quantile(e, 0.5), quantile(e, 0.95), e.size()};
}

// Renders `surface` from `pose` and measures the ring in both IR images against the truth.
void check_truth(const deploy::StereoCalib& rig, const LaserConfig& laser, const PipeSurface& surface,
                 const RobotPose& pose, double max_median_px, double max_p95_px, size_t min_points,
                 const char* what) {
  const Renderer renderer(rig, laser, RgbConfig{});
  const FrameImages img = renderer.render(surface, pose, 7);
  const Eigen::Isometry3d pipe_left = pipe_from_camera(pose);
  auto radius = [&](double z, double th) { return surface.radius_mm(z, th); };
  const auto left = measure_ring(img.left, rig.K1, rig.D1, pipe_left.inverse(), pipe_left, laser.distance_mm, radius,
                                 laser.ambient);
  const auto right = measure_ring(img.right, rig.K2, rig.D2, right_from_left(rig) * pipe_left.inverse(), pipe_left,
                                  laser.distance_mm, radius, laser.ambient);
  const Stats sl = stats_of(left), sr = stats_of(right);
  if (std::getenv("RENDER_DEBUG"))
    for (const auto& p : left)
      if (p.error_px > 0.2) std::printf("  left th %.1f err %.3f peak %.1f at (%.1f, %.1f)\n", p.theta_deg, p.error_px, p.peak, p.predicted.x, p.predicted.y);
  std::printf("[ truth ] %s: left n=%zu median %.4f p95 %.4f px; right n=%zu median %.4f p95 %.4f px\n", what, sl.n,
              sl.median, sl.p95, sr.n, sr.median, sr.p95);
  EXPECT_GE(sl.n, min_points) << what;
  EXPECT_GE(sr.n, min_points) << what;
  EXPECT_LT(sl.median, max_median_px) << what;
  EXPECT_LT(sl.p95, max_p95_px) << what;
  EXPECT_LT(sr.median, max_median_px) << what;
  EXPECT_LT(sr.p95, max_p95_px) << what;
}

}  // namespace

TEST_F(SimRender, RayTableRoundTripsThroughProjectPoints) {
  const deploy::StereoCalib& rig = *rig_;
  const struct {
    const cv::Matx33d* K;
    const cv::Mat* D;
  } cams[] = {{&rig.K1, &rig.D1}, {&rig.K2, &rig.D2}, {&rig.K3, &rig.D3}};
  for (const auto& cam : cams) {
    const RayTable table(*cam.K, *cam.D, rig.image_width, rig.image_height);
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> px;
    for (int v = 0; v < table.height(); v += 5)
      for (int u = 0; u < table.width(); u += 5) {
        const cv::Vec3f& r = table.ray(u, v);
        ASSERT_NEAR(cv::norm(r), 1.0, 1e-6);
        ASSERT_GT(r[2], 0);
        obj.emplace_back(r[0], r[1], r[2]);
        px.emplace_back(u, v);
      }
    // Corners and edges explicitly: that is where the inversion is hardest.
    for (int v : {0, table.height() - 1})
      for (int u : {0, table.width() / 2, table.width() - 1}) {
        const cv::Vec3f& r = table.ray(u, v);
        obj.emplace_back(r[0], r[1], r[2]);
        px.emplace_back(u, v);
      }
    std::vector<cv::Point2d> back;
    cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv::Mat(*cam.K), *cam.D, back);
    double worst = 0;
    for (size_t i = 0; i < px.size(); ++i) worst = std::max(worst, cv::norm(back[i] - px[i]));
    EXPECT_LT(worst, 0.01);
  }
}

TEST_F(SimRender, RayTableRejectsALensThatFoldsOver) {
  // k3 = -0.01 with k1 = -0.28, k2 = 0.08 at 100 deg: the radial map peaks inside the sensor.
  cv::Mat D = (cv::Mat_<double>(1, 5) << -0.28, 0.08, 0, 0, -0.01);
  EXPECT_THROW(RayTable(rig_->K1, D, rig_->image_width, rig_->image_height), Error);
}

// The table's analytic inversion against OpenCV's own (undistortPoints run to convergence and
// polished), every 7th pixel of the colour and left lenses, corners included.
TEST_F(SimRender, RayTableMatchesOpenCvsInversion) {
  const deploy::StereoCalib& rig = *rig_;
  for (const auto& [K, D] : {std::pair{&rig.K1, &rig.D1}, std::pair{&rig.K3, &rig.D3}}) {
    const RayTable table(*K, *D, rig.image_width, rig.image_height);
    std::vector<cv::Point2d> px;
    for (int v = 0; v < table.height(); v += 7)
      for (int u = 0; u < table.width(); u += 7) px.emplace_back(u, v);
    px.emplace_back(table.width() - 1, table.height() - 1);
    std::vector<cv::Point2d> und;
    cv::undistortPoints(px, und, cv::Mat(*K), *D, cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 2000, 1e-12));
    double worst_rad = 0;
    for (size_t i = 0; i < px.size(); ++i) {
      const cv::Vec3d r(und[i].x, und[i].y, 1.0);
      const cv::Vec3f ref(r / cv::norm(r));
      worst_rad = std::max(worst_rad, double(cv::norm(table.ray(int(px[i].x), int(px[i].y)) - ref)));
    }
    // ~1e-3 px at a 330 px focal length: far below what a rendered pixel resolves.
    EXPECT_LT(worst_rad, 3e-6);
  }
}

TEST_F(SimRender, DefaultRigMatchesTheContract) {
  const deploy::StereoCalib& rig = *rig_;
  EXPECT_EQ(rig.image_width, 1280);
  EXPECT_EQ(rig.image_height, 720);
  EXPECT_EQ(rig.rgb_width, 1280);
  EXPECT_NEAR(rig.K1(0, 0), 537, 1.0);
  EXPECT_NE(rig.K1(0, 2), 639.5);
  EXPECT_NEAR(rig.T[0], -60, 1e-12);
  EXPECT_NEAR(cv::determinant(rig.R), 1.0, 1e-12);
  cv::Vec3d rv;
  cv::Rodrigues(rig.R, rv);
  EXPECT_NEAR(cv::norm(rv) * 180 / kPi, 0.3, 0.05);
  const Renderer r(rig, LaserConfig{}, RgbConfig{});
  const cv::Vec4d plane = r.laser_plane_left();
  EXPECT_EQ(plane, cv::Vec4d(0, 0, 1, -200));
}

// THE truth test: rendered laser peaks against the projected true ring, both IR cameras.
TEST_F(SimRender, LaserPeaksLieOnTheProjectedTrueRing445) {
  RobotPose pose;
  pose.chainage_m = 1.0;
  // At 300 mm ahead the whole 445 mm ring, 12 and 6 o'clock included, fits in 720 rows.
  check_truth(*rig_, clean_laser(300), CylinderSurface(222.5, 0.5f, 0.6f), pose, 0.3, 0.3, 600, "445 centred");
}

TEST_F(SimRender, LaserPeaksLieOnTheProjectedTrueRing600OffsetTilted) {
  RobotPose pose;
  pose.chainage_m = 3.2;
  pose.lateral_x_mm = 18;
  pose.lateral_y_mm = -11;
  pose.yaw_deg = 4;
  pose.pitch_deg = -3;
  pose.roll_deg = 7;
  check_truth(*rig_, clean_laser(260), CylinderSurface(300, 0.5f, 0.6f), pose, 0.3, 0.3, 250, "600 offset+tilted");
}

TEST_F(SimRender, LaserPeaksLieOnTheProjectedTrueRingReverseFacing) {
  RobotPose pose;
  pose.chainage_m = 5.0;
  pose.facing = -1;
  pose.lateral_y_mm = 8;
  check_truth(*rig_, clean_laser(300), CylinderSurface(222.5, 0.5f, 0.6f), pose, 0.3, 0.3, 600, "445 reverse");
}

// A defect: the ring must follow the exact wall, through the marching path of the ray caster.
TEST_F(SimRender, LaserPeaksFollowAnExactBump) {
  RobotPose pose;
  pose.chainage_m = 1.0;
  const double d = 300;
  const BumpSurface bump(222.5, 1.0 + d * 1e-3, 90.0, 12.0, 40.0);
  check_truth(*rig_, clean_laser(d), bump, pose, 0.3, 0.3, 600, "445 with 12 mm bump");
}

// A scene's wall (ScenePipeSurface: ovality, roughness, defects binned by chainage) with a
// 10 mm cosine bump, a 15 mm triangular profile and a 4 mm dimple where the ring falls, seen
// from an off-centre, tilted robot. The truth solves the plane/wall intersection per clock
// angle by bisection to 1e-9 mm (measure_ring), so this bounds the ray caster's own error on
// a general wall: it must be as tight as on a cylinder, 0.05 px.
static Scene defect_scene() {
  return parse_scene(
      "%YAML:1.0\n"
      "deployment: { pipe_id: \"T-DEF\", stage: \"lab\" }\n"
      "pipe:\n"
      "  nominal_diameter_mm: 445\n"
      "  length_m: 2\n"
      "  ovality: { major_mm: 445.8, minor_mm: 444.3, axis_deg: 80 }\n"
      "  geometry_seed: 445\n"
      "  roughness_mm: 0.15\n"
      "defects:\n"
      "  - { type: bump, chainage_m: 1.30, clock_deg: 90, length_mm: 120, width_mm: 160, height_mm: 10 }\n"
      "  - { type: bump, profile: triangle, chainage_m: 1.31, clock_deg: 225, length_mm: 110, width_mm: 110, "
      "height_mm: 15 }\n"
      "  - { type: dimple, chainage_m: 1.29, clock_deg: 330, length_mm: 80, width_mm: 80, height_mm: 4 }\n",
      "defects.yml");
}

TEST_F(SimRender, LaserPeaksFollowASceneWallWithDefects) {
  const ScenePipeSurface wall(defect_scene());
  RobotPose pose;
  pose.chainage_m = 1.0;
  pose.lateral_x_mm = 5;
  pose.lateral_y_mm = -3;
  pose.yaw_deg = 1.5;
  pose.pitch_deg = -1;
  pose.roll_deg = 3;
  check_truth(*rig_, clean_laser(300), wall, pose, 0.05, 0.05, 600, "445 scene wall with defects");
}

// The ray caster trusts radius_bounds(): every radius in a window must lie inside them, and
// on a plain stretch they must be tight (that is their point).
static void check_bounds_contain(const ScenePipeSurface& wall, double z_lo, double z_hi, const std::string& what) {
  uint64_t x = 12345;
  auto uni = [&] {
    x = x * 6364136223846793005ull + 1442695040888963407ull;
    return double(x >> 11) * (1.0 / 9007199254740992.0);
  };
  for (int w = 0; w < 3000; ++w) {
    const double z0 = z_lo - 1.2 + (z_hi - z_lo + 2.4) * uni(), len = 0.08 * uni() * uni();  // some off the pipe
    const double c0 = 720 * uni() - 360, span = (w % 10 == 0) ? 400 : 40 * uni() * uni();
    const PipeSurface::RadiusBounds b = wall.radius_bounds(z0, z0 + len, c0, span);
    for (int i = 0; i < 60; ++i) {
      double c = std::fmod(c0 + span * uni(), 360.0);
      if (c < 0) c += 360;
      const double z = z0 + len * uni(), r = wall.radius_mm(z, c);
      ASSERT_GE(r, b.min_mm) << what << ": z " << z << " clock " << c << " window " << z0 << "+" << len << ", " << c0 << "+" << span;
      ASSERT_LE(r, b.max_mm) << what << ": z " << z << " clock " << c << " window " << z0 << "+" << len << ", " << c0 << "+" << span;
    }
  }
}

TEST_F(SimRender, SceneRadiusBoundsContainTheWall) {
  const ScenePipeSurface wall(defect_scene());
  check_bounds_contain(wall, 0, 2, "defect scene");
  // Every sample scene too (the lined post-liner pipe: liner noise, thin spots, liner defects).
  for (const char* name : {"lab-445.yml", "pipe-600-post.yml", "pipe-600-pre.yml"}) {
    const Scene sc = load_scene(std::string(PIPESCAN_SOURCE_DIR) + "/samples/scenes/" + name);
    check_bounds_contain(ScenePipeSurface(sc), sc.pipe.chainage0_m, sc.pipe.chainage0_m + sc.pipe.length_m, name);
  }
  // A plain stretch, away from the defects: ovality in the sector and roughness only.
  const PipeSurface::RadiusBounds plain = wall.radius_bounds(0.3, 0.31, 100, 2);
  EXPECT_LT(plain.max_mm - plain.min_mm, 2.0);
  EXPECT_GT(wall.max_radius_mm() - wall.min_radius_mm(), 18.0);  // the global shell: 15 + 4 mm of defects
  // On the bump (10 mm at 1.30 m, 90 deg) the window's lower bound knows it.
  EXPECT_LE(wall.radius_bounds(1.29, 1.31, 85, 10).min_mm, wall.radius_mm(1.30, 90));
}

// With the default speckle and read noise the peak is noisier but still sub-pixel.
TEST_F(SimRender, LaserPeaksStaySubPixelWithDefaultNoise) {
  RobotPose pose;
  pose.chainage_m = 1.0;
  LaserConfig laser;
  laser.distance_mm = 300;
  check_truth(*rig_, laser, CylinderSurface(222.5, 0.5f, 0.6f), pose, 0.3, 1.0, 600, "445 default noise");
}

TEST_F(SimRender, DarkPatchDimsTheRing) {
  RobotPose pose;
  pose.chainage_m = 1.0;
  const LaserConfig laser = clean_laser(300);
  const DarkPatchSurface surface(222.5, 60, 120);
  const Renderer renderer(*rig_, laser, RgbConfig{});
  const FrameImages img = renderer.render(surface, pose, 3);
  const Eigen::Isometry3d pipe_left = pipe_from_camera(pose);
  const auto pts = measure_ring(img.left, rig_->K1, rig_->D1, pipe_left.inverse(), pipe_left, laser.distance_mm,
                                [](double, double) { return 222.5; }, laser.ambient);
  std::vector<double> dark, bright;
  for (const auto& p : pts) {
    if (p.theta_deg > 70 && p.theta_deg < 110) dark.push_back(p.peak);
    if (p.theta_deg > 250 && p.theta_deg < 290) bright.push_back(p.peak);
  }
  ASSERT_FALSE(bright.empty());
  const double b = quantile(bright, 0.5);
  const double dk = dark.empty() ? 0 : quantile(dark, 0.5);
  std::printf("[ dark ] ring peak above ambient: bright %.1f, dark patch %.1f grey levels\n", b, dk);
  EXPECT_GT(b, 60);
  EXPECT_LT(dk, 0.12 * b);  // reflectance 0.04 against 0.6
}

// Speckle is a property of the lit wall, so the two IR cameras see the same grains: the
// speckle-to-clean ratio of the ring's peak correlates between left and right.
TEST_F(SimRender, BothCamerasSeeTheSameSpeckle) {
  RobotPose pose;
  pose.chainage_m = 1.0;
  LaserConfig speckled = clean_laser(300);
  speckled.speckle = 0.25;
  const CylinderSurface surface(222.5, 0.5f, 0.6f);
  const Eigen::Isometry3d pipe_left = pipe_from_camera(pose);
  auto radius = [](double, double) { return 222.5; };
  auto peaks = [&](const LaserConfig& laser, bool right) {
    const FrameImages img = Renderer(*rig_, laser, RgbConfig{}).render(surface, pose, 11);
    const auto pts = right ? measure_ring(img.right, rig_->K2, rig_->D2, right_from_left(*rig_) * pipe_left.inverse(),
                                          pipe_left, laser.distance_mm, radius, laser.ambient)
                           : measure_ring(img.left, rig_->K1, rig_->D1, pipe_left.inverse(), pipe_left,
                                          laser.distance_mm, radius, laser.ambient);
    std::map<int, double> m;
    for (const auto& p : pts) m[int(std::lround(p.theta_deg * 2))] = p.peak;
    return m;
  };
  const auto l0 = peaks(clean_laser(300), false), r0 = peaks(clean_laser(300), true);
  const auto l1 = peaks(speckled, false), r1 = peaks(speckled, true);
  std::vector<double> a, b;
  for (const auto& [k, v] : l1)
    if (l0.count(k) && r0.count(k) && r1.count(k)) {
      a.push_back(v / l0.at(k));
      b.push_back(r1.at(k) / r0.at(k));
    }
  ASSERT_GT(a.size(), 300u);
  const double ma = std::accumulate(a.begin(), a.end(), 0.0) / a.size(), mb = std::accumulate(b.begin(), b.end(), 0.0) / b.size();
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  const double corr = sab / std::sqrt(saa * sbb);
  std::printf("[ speckle ] left/right peak-ratio correlation %.2f over %zu angles, left ratio std %.3f\n", corr, a.size(),
              std::sqrt(saa / a.size()));
  EXPECT_GT(corr, 0.3);
  EXPECT_GT(std::sqrt(saa / a.size()), 0.03);  // the speckle is there at all
}

TEST_F(SimRender, SameSeedSameBytesWhateverTheThreadCount) {
  RobotPose pose;
  pose.chainage_m = 2.0;
  pose.yaw_deg = 2;
  const BumpSurface surface(222.5, 2.2, 150.0, 8.0, 30.0);
  Renderer renderer(*rig_, LaserConfig{}, RgbConfig{});
  renderer.set_threads(1);
  const FrameImages a = renderer.render(surface, pose, 42);
  renderer.set_threads(2);
  const FrameImages b = renderer.render(surface, pose, 42);
  renderer.set_threads(5);
  const FrameImages c = renderer.render(surface, pose, 42);
  renderer.set_threads(0);
  const FrameImages d = renderer.render(surface, pose, 43);
  for (const FrameImages* x : {&b, &c}) {
    EXPECT_EQ(cv::norm(a.left, x->left, cv::NORM_INF), 0);
    EXPECT_EQ(cv::norm(a.right, x->right, cv::NORM_INF), 0);
    EXPECT_EQ(cv::norm(a.rgb, x->rgb, cv::NORM_INF), 0);
  }
  EXPECT_GT(cv::norm(a.left, d.left, cv::NORM_L1), 0);
  EXPECT_GT(cv::norm(a.rgb, d.rgb, cv::NORM_L1), 0);
  EXPECT_EQ(a.left.type(), CV_8UC1);
  EXPECT_EQ(a.rgb.type(), CV_8UC3);
  EXPECT_EQ(a.left.size(), cv::Size(1280, 720));
}

// pipesim --no-rgb: no RGB image, and the IR images are the same bytes as with it.
TEST_F(SimRender, WithoutRgbTheSameIrBytes) {
  RobotPose pose;
  pose.chainage_m = 2.0;
  const BumpSurface surface(222.5, 2.2, 150.0, 8.0, 30.0);
  const FrameImages with = Renderer(*rig_, LaserConfig{}, RgbConfig{}).render(surface, pose, 42);
  const FrameImages without = Renderer(*rig_, LaserConfig{}, RgbConfig{}, false).render(surface, pose, 42);
  EXPECT_EQ(cv::norm(with.left, without.left, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(with.right, without.right, cv::NORM_INF), 0);
  EXPECT_FALSE(with.rgb.empty());
  EXPECT_TRUE(without.rgb.empty());
}

TEST_F(SimRender, RgbShowsNoLaser) {
  RobotPose pose;
  pose.chainage_m = 1.0;
  const CylinderSurface surface(222.5, 0.4f, 0.9f);
  LaserConfig on;
  on.distance_mm = 250;
  LaserConfig off = on;
  off.peak = 0;
  LaserConfig moved = on;
  moved.distance_mm = 150;
  moved.peak = 255;
  const FrameImages a = Renderer(*rig_, on, RgbConfig{}).render(surface, pose, 5);
  const FrameImages b = Renderer(*rig_, off, RgbConfig{}).render(surface, pose, 5);
  const FrameImages c = Renderer(*rig_, moved, RgbConfig{}).render(surface, pose, 5);
  EXPECT_EQ(cv::norm(a.rgb, b.rgb, cv::NORM_INF), 0);
  EXPECT_EQ(cv::norm(a.rgb, c.rgb, cv::NORM_INF), 0);
  // ...while the IR image does change with the laser.
  EXPECT_GT(cv::norm(a.left, b.left, cv::NORM_INF), 50);
  // And the RGB image does see the wall.
  EXPECT_GT(cv::mean(a.rgb)[1], 20);
}

TEST_F(SimRender, SixteenBitKeepsTheSameExposure) {
  RobotPose pose;
  pose.chainage_m = 1.0;
  LaserConfig l8 = clean_laser(300);
  LaserConfig l16 = l8;
  l16.bit_depth = 16;
  const CylinderSurface surface(222.5, 0.5f, 0.6f);
  const FrameImages a = Renderer(*rig_, l8, RgbConfig{}).render(surface, pose, 1);
  const FrameImages b = Renderer(*rig_, l16, RgbConfig{}).render(surface, pose, 1);
  ASSERT_EQ(b.left.type(), CV_16UC1);
  cv::Mat b8;
  b.left.convertTo(b8, CV_8U, 1.0 / 257.0);
  EXPECT_LE(cv::norm(a.left, b8, cv::NORM_INF), 1);
}

TEST_F(SimRender, CameraOutsideThePipeIsAnError) {
  RobotPose pose;
  pose.lateral_x_mm = 400;
  const Renderer renderer(*rig_, LaserConfig{}, RgbConfig{});
  EXPECT_THROW(renderer.render(CylinderSurface(222.5), pose, 1), Error);
}

}}  // namespace PIPESCAN_TEST_UNIT
