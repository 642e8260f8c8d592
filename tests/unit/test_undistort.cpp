// The one rectification (StereoRig) at point level and at image level: the remap tables and the
// polished point path must agree pixel for pixel, for every alpha; remapped image content lands
// where the point path says; lens models that cannot be inverted and a zero baseline are refused.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "pipescan/core/error.hpp"
#include "pipescan/profile/stereo.hpp"
#include "pipescan/profile/undistort.hpp"
#include "pipescan/sim/render.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {

struct Stats {
  double median = 0, max = 0;
};
Stats stats(std::vector<double> e) {
  Stats s;
  if (e.empty()) return s;
  std::sort(e.begin(), e.end());
  s.median = e[e.size() / 2];
  s.max = e.back();
  return s;
}

std::string data_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const DataError& e) {
    return e.what();
  }
  return "(no DataError)";
}

// Point-level rectification of the pixels the float remap tables name for a grid of rectified
// pixels: the distance back to the rectified pixel (0 when the two paths are one mapping).
std::vector<double> table_vs_points(const profile::StereoRig& rig, const profile::StereoRig& tables_of, int cam,
                                    int step = 23) {
  cv::Mat mx, my;
  tables_of.rectify_maps(cam, CV_32FC1, mx, my);
  const cv::Rect roi = cam == 1 ? tables_of.roi1 : tables_of.roi2;
  std::vector<cv::Point2d> src, rect;
  for (int y = roi.y; y < roi.y + roi.height; y += step)
    for (int x = roi.x; x < roi.x + roi.width; x += step) {
      const double u = mx.at<float>(y, x), v = my.at<float>(y, x);
      if (!(u >= 0 && v >= 0 && u <= rig.size.width - 1 && v <= rig.size.height - 1)) continue;
      src.emplace_back(u, v);
      rect.emplace_back(x, y);
    }
  const std::vector<cv::Point2d> q = rig.rectify(cam, src);
  std::vector<double> e;
  for (size_t i = 0; i < q.size(); ++i) e.push_back(std::hypot(q[i].x - rect[i].x, q[i].y - rect[i].y));
  return e;
}

}  // namespace

TEST(UndistortRig, RemapTablesAndPointPathAgreeForEveryAlpha) {
  const deploy::StereoCalib calib = sim::default_rig();
  double f0 = 0;
  for (double alpha : {0.0, 0.5, 1.0, -1.0}) {
    const profile::StereoRig rig = profile::StereoRig::from_calib(calib, alpha);
    EXPECT_EQ(rig.alpha, alpha);
    if (alpha == 0) f0 = rig.f;
    for (int cam : {1, 2}) {
      const std::vector<double> e = table_vs_points(rig, rig, cam);
      ASSERT_GT(e.size(), 1000u);
      const Stats s = stats(e);
      std::printf("alpha %+.1f camera %d: f %.3f px, ROI %dx%d, table vs point path over %zu pixels: median %.2e px, "
                  "max %.2e px\n",
                  alpha, cam, rig.f, (cam == 1 ? rig.roi1 : rig.roi2).width, (cam == 1 ? rig.roi1 : rig.roi2).height,
                  e.size(), s.median, s.max);
      // Float tables hold ~1e-4 px (float32 at 1280); the point path is polished to 1e-7 px.
      EXPECT_LT(s.median, 2e-4);
      EXPECT_LT(s.max, 1e-3);
    }
  }
  // alpha changes the rig: the tables of alpha 1 are pixels away from the points of alpha 0.
  const profile::StereoRig r0 = profile::StereoRig::from_calib(calib, 0), r1 = profile::StereoRig::from_calib(calib, 1);
  EXPECT_GT(std::abs(r1.f - f0), 10.0);
  const Stats mixed = stats(table_vs_points(r0, r1, 1, 61));
  std::printf("tables of alpha 1 against points of alpha 0: median %.1f px\n", mixed.median);
  EXPECT_GT(mixed.median, 5.0);
}

TEST(UndistortRig, RemappedSpotsLandWherePointsSay) {
  const deploy::StereoCalib calib = sim::default_rig();
  const profile::StereoRig rig = profile::StereoRig::from_calib(calib);
  // Gaussian spots (sigma 1.3 px) at known distorted positions, sampled at the pixel centres.
  const double sigma = 1.3;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> U(0, 1);
  for (int cam : {1, 2}) {
    cv::Mat img(rig.size, CV_32F, cv::Scalar(0));
    std::vector<cv::Point2d> spots;
    for (int j = 0; j < 9; ++j)
      for (int i = 0; i < 15; ++i)
        spots.emplace_back(40 + (i + U(rng) * 0.8) * 80, 30 + (j + U(rng) * 0.8) * 72);
    for (const auto& p : spots)
      for (int y = int(p.y) - 7; y <= int(p.y) + 7; ++y)
        for (int x = int(p.x) - 7; x <= int(p.x) + 7; ++x)
          img.at<float>(y, x) += float(200 * std::exp(-((x - p.x) * (x - p.x) + (y - p.y) * (y - p.y)) / (2 * sigma * sigma)));
    cv::Mat m1, m2, out;
    rig.rectify_maps(cam, CV_16SC2, m1, m2);  // what undistort --images uses
    cv::remap(img, out, m1, m2, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar());
    const std::vector<cv::Point2d> q = rig.rectify(cam, spots);
    std::vector<double> e;
    for (const auto& c : q) {
      // Intensity centroid in a window around the point path's answer.
      const int x0 = int(std::lround(c.x)), y0 = int(std::lround(c.y));
      if (x0 < 10 || y0 < 10 || x0 >= out.cols - 10 || y0 >= out.rows - 10) continue;
      double s = 0, sx = 0, sy = 0;
      for (int y = y0 - 8; y <= y0 + 8; ++y)
        for (int x = x0 - 8; x <= x0 + 8; ++x) {
          const double w = out.at<float>(y, x);
          s += w;
          sx += w * x;
          sy += w * y;
        }
      e.push_back(std::hypot(sx / s - c.x, sy / s - c.y));
    }
    ASSERT_GT(e.size(), 100u);
    const Stats s = stats(e);
    std::printf("camera %d: %zu remapped spots vs the point path: median %.4f px, max %.4f px\n", cam, e.size(), s.median,
                s.max);
    // Not 0: bilinear resampling of a ~1 px spot moves its centroid by a phase-dependent few
    // hundredths of a pixel (sigma 1.0: max 0.08; 2.0: median 0.025), the price of image level.
    EXPECT_LT(s.median, 0.03);
    EXPECT_LT(s.max, 0.1);
  }
}

TEST(UndistortRig, RgbPointsMatchTheUndistortTables) {
  const deploy::StereoCalib calib = sim::default_rig();
  const cv::Size size(calib.rgb_width, calib.rgb_height);
  cv::Mat mx, my;
  cv::initUndistortRectifyMap(cv::Mat(calib.K3), calib.D3, cv::noArray(), cv::Mat(calib.K3), size, CV_32FC1, mx, my);
  std::vector<cv::Point2d> src, und;
  for (int y = 0; y < size.height; y += 19)
    for (int x = 0; x < size.width; x += 19) {
      const double u = mx.at<float>(y, x), v = my.at<float>(y, x);
      if (!(u >= 0 && v >= 0 && u <= size.width - 1 && v <= size.height - 1)) continue;
      src.emplace_back(u, v);
      und.emplace_back(x, y);
    }
  const std::vector<cv::Point2d> q = profile::undistort_rgb(calib, src);
  std::vector<double> e;
  for (size_t i = 0; i < q.size(); ++i) e.push_back(std::hypot(q[i].x - und[i].x, q[i].y - und[i].y));
  ASSERT_GT(e.size(), 1000u);
  const Stats s = stats(e);
  std::printf("rgb: table vs point path over %zu pixels: median %.2e px, max %.2e px\n", e.size(), s.median, s.max);
  EXPECT_LT(s.max, 1e-3);
}

TEST(UndistortRig, RefusesLensesThatFoldOver) {
  deploy::StereoCalib calib = sim::default_rig();
  // k3 -0.01 with k1 -0.28, k2 0.08: the radial map peaks at r = 1.85, inside the 100 deg sensor.
  calib.D2 = (cv::Mat_<double>(1, 5) << -0.280, 0.080, 0.0004, -0.0003, -0.0100);
  const std::string msg = data_error([&] { profile::check_lens_invertible(calib.K2, calib.D2, {1280, 720}, "dep/calib/stereo.yml", "D2"); });
  EXPECT_EQ(msg,
            "dep/calib/stereo.yml: key 'D2': a lens model that can be inverted over the 1280x720 image, but pixel "
            "(0, 0) is reached by no ray (the distortion folds over inside the image)");
  // StereoRig only warns: pixels inside the fold (where the ring is) still undistort.
  EXPECT_NO_THROW(profile::StereoRig::from_calib(calib, 0, "dep/calib/stereo.yml"));
  EXPECT_FALSE(profile::warn_if_lens_folds(calib.K2, calib.D2, {1280, 720}, "f", "D2"));
  // The default lens is invertible everywhere.
  EXPECT_NO_THROW(profile::check_lens_invertible(sim::default_rig().K2, sim::default_rig().D2, {1280, 720}, "f", "D2"));
}

TEST(UndistortRig, RefusesAZeroBaseline) {
  deploy::StereoCalib calib = sim::default_rig();
  calib.T = cv::Vec3d(0, 0, 0);
  EXPECT_EQ(data_error([&] { profile::StereoRig::from_calib(calib, 0, "s.yml"); }),
            "s.yml: key 'T': the baseline between the IR cameras must not be zero, got T = 0");
  // A vertical pair cannot be rectified along rows.
  calib.T = cv::Vec3d(0, -60, 0);
  EXPECT_EQ(data_error([&] { profile::StereoRig::from_calib(calib, 0, "s.yml"); }),
            "s.yml: a horizontal stereo pair (cv::stereoRectify gave a vertical or degenerate one)");
}

// undistort_normalized inverts the lens itself (Newton on the model's analytic Jacobian), no
// longer through cv::undistortPoints: its rays must re-project through cv::projectPoints onto the
// pixels, and agree with OpenCV's own inversion (undistortPoints iterated to convergence) to
// < 1e-4 px, for the rig's lenses and for rational + thin-prism models.
TEST(UndistortRig, OwnLensInversionMatchesOpenCv) {
  const deploy::StereoCalib rig = sim::default_rig();
  struct Lens { const char* name; cv::Matx33d K; cv::Mat D; };
  std::vector<Lens> lenses = {
      {"rig left", rig.K1, rig.D1},
      {"rig right", rig.K2, rig.D2},
      {"rig rgb", rig.K3, rig.D3},
      {"rational + prism", cv::Matx33d(900, 0, 650, 0, 905, 355, 0, 0, 1),
       (cv::Mat_<double>(1, 12) << -0.21, 0.05, 0.0007, -0.0004, -0.004, 0.02, 0.003, 0.0005, 0.0008, -0.0002,
        -0.0006, 0.0001)},
  };
  for (const Lens& L : lenses) {
    std::vector<cv::Point2d> px;
    for (double y = 0; y <= 719; y += 23.9) {
      for (double x = 0; x <= 1279; x += 31.7) px.emplace_back(x, y);
    }
    const std::vector<cv::Point2d> n = profile::undistort_normalized(px, L.K, L.D);
    ASSERT_EQ(n.size(), px.size());
    std::vector<cv::Point3d> obj;
    for (const auto& p : n) obj.emplace_back(p.x, p.y, 1.0);
    std::vector<cv::Point2d> back;
    cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv::Mat(L.K), L.D, back);
    std::vector<cv::Point2d> ref;
    cv::undistortPoints(px, ref, cv::Mat(L.K), L.D, cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 1000, 1e-12));
    std::vector<double> reproj, vs_cv;
    for (size_t i = 0; i < px.size(); ++i) {
      const double e = std::hypot(back[i].x - px[i].x, back[i].y - px[i].y);
      if (e > 1e-3) continue;  // past a fold of a wide lens: no ray, judged by check_lens_invertible
      reproj.push_back(e);
      vs_cv.push_back(std::hypot(L.K(0, 0) * (n[i].x - ref[i].x), L.K(1, 1) * (n[i].y - ref[i].y)));
    }
    ASSERT_GT(reproj.size(), px.size() * 9 / 10) << L.name;
    const Stats r = stats(reproj), c = stats(vs_cv);
    std::printf("%s: %zu pixels, re-projection max %.1e px, against cv::undistortPoints median %.1e max %.1e px\n",
                L.name, reproj.size(), r.max, c.median, c.max);
    EXPECT_LT(r.max, 1e-6) << L.name;
    EXPECT_LT(c.max, 1e-4) << L.name;
  }
}

}}  // namespace PIPESCAN_TEST_UNIT
