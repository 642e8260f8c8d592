// fitcircle's methods against cv::HoughCircles on rendered rings with defects (issue 4:
// "the thesis says Hough fails"). Truth: the circle through the projected ring of the
// undeformed wall, which is what ray casting needs as its centre.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdio>

#include "pipescan/profile/circle_fit.hpp"
#include "pipescan/profile/fitcircle.hpp"
#include "pipescan/sim/render.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {

// A cylinder with raised-cosine bumps (into the bore) and dimples around the clock.
class DefectSurface : public sim::PipeSurface {
 public:
  explicit DefectSurface(double r) : r_(r) {}
  double radius_mm(double, double clock_deg) const override {
    double r = r_;
    const double centres[] = {40, 130, 220, 300}, heights[] = {12, -6, 8, 15}, half_widths[] = {12, 8, 20, 6};
    for (int i = 0; i < 4; ++i) {
      double d = std::remainder(clock_deg - centres[i], 360.0);
      if (std::abs(d) < half_widths[i]) r -= heights[i] * 0.5 * (1 + std::cos(M_PI * d / half_widths[i]));
    }
    return r;
  }
  sim::SurfaceSample sample(double z, double c) const override {
    sim::SurfaceSample s;
    s.radius_mm = radius_mm(z, c);
    s.rgb[0] = s.rgb[1] = s.rgb[2] = 0.5f;
    return s;
  }
  double min_radius_mm() const override { return r_ - 15; }
  double max_radius_mm() const override { return r_ + 6; }

 private:
  double r_;
};

profile::Circle truth_circle(const deploy::StereoCalib& rig, const sim::RobotPose& pose, double r_mm, double laser_mm) {
  // Nominal ring in the pipe frame -> left camera -> distorted pixels, then an exact circle fit.
  Eigen::Isometry3d camera_from_pipe = sim::pipe_from_camera(pose).inverse();
  std::vector<cv::Point3d> pts;
  for (int i = 0; i < 720; ++i) {
    double th = 2 * M_PI * i / 720;
    // On the laser plane z_cam = laser_mm: solve along the wall line for that plane (pose is
    // nearly axis-aligned; iterate the chainage so the point lies on the plane).
    double z = pose.chainage_m * 1000 + laser_mm;
    Eigen::Vector3d pc;
    for (int it = 0; it < 20; ++it) {
      Eigen::Vector3d pp(r_mm * std::sin(th), -r_mm * std::cos(th), z);
      pc = camera_from_pipe * pp;
      z += (laser_mm - pc.z());
    }
    pts.emplace_back(pc.x(), pc.y(), pc.z());
  }
  std::vector<cv::Point2d> px;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv::Mat(rig.K1), rig.D1, px);
  return profile::fit_circle_points(px);
}

}  // namespace

TEST(FitcircleRendered, DtAndPointFitBeatHoughOnRingsWithDefects) {
  const deploy::StereoCalib rig = sim::default_rig();
  sim::LaserConfig laser;
  laser.distance_mm = 300;
  sim::Renderer renderer(rig, laser, sim::RgbConfig{});
  const double r_mm = 222.5;
  DefectSurface surface(r_mm);
  double worst_dt = 0, worst_pts = 0, worst_hough = 0;
  int hough_fail = 0;
  const double offsets[][2] = {{0, 0}, {8, -5}, {-12, 6}};
  for (int k = 0; k < 3; ++k) {
    sim::RobotPose pose;
    pose.chainage_m = 1.0;
    pose.lateral_x_mm = offsets[k][0];
    pose.lateral_y_mm = offsets[k][1];
    const cv::Mat img = renderer.render(surface, pose, 100 + k).left;
    const profile::Circle truth = truth_circle(rig, pose, r_mm, laser.distance_mm);
    ASSERT_TRUE(truth.ok);
    auto err = [&](const profile::Circle& c) {
      return c.ok ? std::max(std::hypot(c.xc - truth.xc, c.yc - truth.yc), std::abs(c.r - truth.r)) : 1e9;
    };
    const profile::Circle dt = profile::fit_circle_dt(img, {});
    cv::Mat tmp;
    const double thr = cv::threshold(img, tmp, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
    const profile::Circle pts = profile::fit_circle_points(profile::laser_pixels(img, thr));
    const profile::Circle hough = profile::fit_circle_hough(img, 20, 800);
    worst_dt = std::max(worst_dt, err(dt));
    worst_pts = std::max(worst_pts, err(pts));
    if (!hough.ok) ++hough_fail;
    else worst_hough = std::max(worst_hough, err(hough));
    std::printf("offset (%+.0f,%+.0f) mm: truth r %.2f px; error dt %.3f, points %.3f, hough %s px\n", offsets[k][0],
                offsets[k][1], truth.r, err(dt), err(pts), hough.ok ? std::to_string(err(hough)).c_str() : "failed");
  }
  // Both of ours are sub-pixel on rings whose defects reach 15 mm; Hough is not.
  EXPECT_LT(worst_dt, 0.5);
  EXPECT_LT(worst_pts, 0.5);
  EXPECT_TRUE(hough_fail > 0 || worst_hough > 1.0) << "Hough worst " << worst_hough;
}

}}  // namespace PIPESCAN_TEST_UNIT
