#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <random>

#include "pipescan/profile/circle_fit.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan::profile;

namespace {

// A ring of Gaussian cross-profile (sigma px) with optional bumps (radial offsets) and noise.
cv::Mat ring_image(double xc, double yc, double r, double sigma, double bump_px, double noise, unsigned seed) {
  cv::Mat img(720, 1280, CV_8U);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, noise);
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      double a = std::atan2(y - yc, x - xc);
      double rr = r;
      // two bumps of bump_px inward, 20 deg wide, at 30 and 200 deg: defects on the wall
      for (double c : {30.0, 200.0}) {
        double d = std::remainder(a * 180 / M_PI - c, 360.0);
        if (std::abs(d) < 10) rr -= bump_px * 0.5 * (1 + std::cos(M_PI * d / 10));
      }
      double d = std::hypot(x - xc, y - yc) - rr;
      double v = 8 + 220 * std::exp(-d * d / (2 * sigma * sigma)) + n(rng);
      img.at<uchar>(y, x) = cv::saturate_cast<uchar>(v);
    }
  return img;
}

}  // namespace

TEST(CircleFit, PointFitRecoversCircleThroughOutliers) {
  std::vector<cv::Point2d> pts;
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 0.3);
  for (int i = 0; i < 1000; ++i) {
    double a = 2 * M_PI * i / 1000;
    double r = 250 + n(rng) + ((i % 97) < 6 ? 15.0 : 0.0);  // ~6% outliers (defects)
    pts.emplace_back(640.3 + r * std::cos(a), 361.7 + r * std::sin(a));
  }
  Circle c = fit_circle_points(pts);
  ASSERT_TRUE(c.ok);
  EXPECT_NEAR(c.xc, 640.3, 0.05);
  EXPECT_NEAR(c.yc, 361.7, 0.05);
  EXPECT_NEAR(c.r, 250.0, 0.05);
}

TEST(CircleFit, EllipseFitRecoversAxes) {
  std::vector<cv::Point2d> pts;
  for (int i = 0; i < 720; ++i) {
    double a = 2 * M_PI * i / 720;
    double u = 300 * std::cos(a), v = 260 * std::sin(a), th = 0.3;
    pts.emplace_back(600 + u * std::cos(th) - v * std::sin(th), 350 + u * std::sin(th) + v * std::cos(th));
  }
  Ellipse e = fit_ellipse_points(pts);
  ASSERT_TRUE(e.ok);
  double big = std::max(e.box.size.width, e.box.size.height) / 2, small = std::min(e.box.size.width, e.box.size.height) / 2;
  EXPECT_NEAR(big, 300, 0.05);
  EXPECT_NEAR(small, 260, 0.05);
  EXPECT_NEAR(e.box.center.x, 600, 0.05);
}

TEST(CircleFit, DtSearchFindsRingWithDefects) {
  cv::Mat img = ring_image(633.4, 371.2, 280.0, 1.5, 12.0, 3.0, 7);
  DtFitOptions o;
  Circle c = fit_circle_dt(img, o);
  ASSERT_TRUE(c.ok);
  EXPECT_NEAR(c.xc, 633.4, 0.3);
  EXPECT_NEAR(c.yc, 371.2, 0.3);
  EXPECT_NEAR(c.r, 280.0, 0.3);
  // The point fit on extracted laser pixels agrees with the DT search.
  Circle p = fit_circle_points(laser_pixels(img, 60));
  ASSERT_TRUE(p.ok);
  EXPECT_NEAR(p.xc, 633.4, 0.3);
  EXPECT_NEAR(p.r, 280.0, 0.3);
}

// fit_circle_dt's own exact DT gives cv::distanceTransform(DIST_L2, DIST_MASK_PRECISE)'s values,
// bit for bit: on sparse random zeros, on a ridge-like ring with gaps, on a single zero in a
// corner, on dense noise, on 1-pixel-wide and 1-pixel-high images; no zero at all is W + H + 1.
TEST(CircleFit, ExactDistanceTransformEqualsOpenCvPrecise) {
  std::mt19937 rng(11);
  auto check = [](const cv::Mat& src, const char* what) {
    cv::Mat ref;
    cv::distanceTransform(src, ref, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    const cv::Mat ours = distance_transform_l2(src);
    ASSERT_EQ(ours.type(), CV_32F);
    ASSERT_EQ(ours.size(), src.size());
    int diff = 0;
    for (int y = 0; y < src.rows; ++y)
      for (int x = 0; x < src.cols; ++x)
        if (ours.at<float>(y, x) != ref.at<float>(y, x)) ++diff;
    EXPECT_EQ(diff, 0) << what;
  };
  for (double density : {0.0005, 0.01, 0.3}) {
    cv::Mat src(300, 457, CV_8U, cv::Scalar(255));
    std::uniform_real_distribution<double> u(0, 1);
    for (int y = 0; y < src.rows; ++y)
      for (int x = 0; x < src.cols; ++x)
        if (u(rng) < density) src.at<uchar>(y, x) = 0;
    src.at<uchar>(7, 9) = 0;
    check(src, "random zeros");
  }
  {
    cv::Mat src(720, 768, CV_8U, cv::Scalar(255));
    for (int i = 0; i < 4000; ++i) {
      const double a = 2 * M_PI * i / 4000;
      if (std::remainder(a * 180 / M_PI - 100, 360.0) > 0 && std::remainder(a * 180 / M_PI - 100, 360.0) < 15) continue;
      src.at<uchar>(int(std::lround(360 + 346.3 * std::sin(a))), int(std::lround(384 + 346.3 * std::cos(a)))) = 0;
    }
    check(src, "ring with a gap");
  }
  {
    cv::Mat src(200, 300, CV_8U, cv::Scalar(255));
    src.at<uchar>(199, 0) = 0;
    check(src, "one zero in a corner");
  }
  for (cv::Size sz : {cv::Size(1, 50), cv::Size(60, 1)}) {
    cv::Mat src(sz, CV_8U, cv::Scalar(255));
    src.at<uchar>(sz.height / 2, sz.width / 2) = 0;
    check(src, "thin image");
  }
  cv::Mat none(40, 30, CV_8U, cv::Scalar(255));
  const cv::Mat d = distance_transform_l2(none);
  EXPECT_EQ(d.at<float>(0, 0), 71.f);
  EXPECT_EQ(d.at<float>(39, 29), 71.f);
}

// The band DT a seeded search uses: min(exact DT, cap) at every pixel of the annulus, cap at
// every other pixel; on a ridge-like ring with a gap and a displaced (defect) arc, stray zeros
// inside and outside, for bands on and off the ring, narrow and wide, and caps of 1-40, 254
// (the largest the byte-capped column distances take) and 300 (the int path).
TEST(CircleFit, BandDistanceTransformIsTheCappedExactOneInTheBand) {
  cv::Mat src(600, 700, CV_8U, cv::Scalar(255));
  const double cx = 351.3, cy = 298.6, r = 240.4;
  for (int i = 0; i < 3000; ++i) {
    const double a = 2 * M_PI * i / 3000, deg = a * 180 / M_PI;
    if (deg > 100 && deg < 115) continue;                      // a gap
    const double rr = (deg > 200 && deg < 230) ? r - 19 : r;  // a defect arc 19 px inward
    src.at<uchar>(int(std::lround(cy + rr * std::sin(a))), int(std::lround(cx + rr * std::cos(a)))) = 0;
  }
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> ux(0, src.cols - 1), uy(0, src.rows - 1);
  for (int i = 0; i < 40; ++i) src.at<uchar>(uy(rng), ux(rng)) = 0;
  cv::Mat ref;
  cv::distanceTransform(src, ref, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  struct Case { double cx, cy, r_in, r_out; int cap; };
  for (const Case& c : {Case{cx, cy, r - 12, r + 12, 24}, Case{cx + 3.7, cy - 2.2, r - 6, r + 6, 8},
                        Case{cx, cy, r - 30, r + 5, 40}, Case{cx, cy, 0, 80, 16}, Case{cx, cy, r - 2, r + 2, 1},
                        Case{cx - 150, cy + 90, r - 10, r + 10, 24}, Case{cx, cy, r - 8, r + 8, 254},
                        Case{cx, cy, r - 8, r + 8, 300}}) {  // the last byte cap, and past it (ints)
    cv::Mat band;
    distance_transform_l2_band(src, band, c.cx, c.cy, c.r_in, c.r_out, c.cap);
    ASSERT_EQ(band.type(), CV_32F);
    ASSERT_EQ(band.size(), src.size());
    int wrong = 0, in_band = 0;
    for (int y = 0; y < src.rows; ++y)
      for (int x = 0; x < src.cols; ++x) {
        const double rho = std::hypot(x - c.cx, y - c.cy);
        const bool inside = rho >= c.r_in && rho <= c.r_out;
        in_band += inside;
        const float want = inside ? std::min(ref.at<float>(y, x), float(c.cap)) : float(c.cap);
        // Pixels beside the band may hold their capped exact value too (a row's two segments
        // are merged when close): either is right there.
        const float got = band.at<float>(y, x);
        if (got != want && !(!inside && got == std::min(ref.at<float>(y, x), float(c.cap)))) ++wrong;
      }
    EXPECT_GT(in_band, 100);
    EXPECT_EQ(wrong, 0) << "band r " << c.r_in << ".." << c.r_out << " cap " << c.cap;
  }
}

// The seeded search (the default: the points fit as the seed, the finest level, the band DT)
// finds the full coarse-to-fine search's circle on rings with defects, to well under the
// methods' own errors (FitcircleRendered: ~0.1 px).
TEST(CircleFit, SeededDtSearchAgreesWithTheFullSearch) {
  for (unsigned seed : {21u, 22u, 23u}) {
    const double xc = 600 + 17.0 * seed / 7, yc = 350 - 5.0 * (seed - 20), r = 230 + 9.0 * (seed - 21);
    cv::Mat img = ring_image(xc, yc, r, 1.5, 14.0, 3.0, seed);
    DtFitOptions full;
    full.seeded = false;
    const Circle a = fit_circle_dt(img, full), b = fit_circle_dt(img, DtFitOptions{});
    ASSERT_TRUE(a.ok);
    ASSERT_TRUE(b.ok);
    const double d = std::max({std::abs(a.xc - b.xc), std::abs(a.yc - b.yc), std::abs(a.r - b.r)});
    EXPECT_LT(d, 0.05) << "seed " << seed;
    EXPECT_NEAR(b.xc, xc, 0.3);
    EXPECT_NEAR(b.yc, yc, 0.3);
    EXPECT_NEAR(b.r, r, 0.3);
  }
}

namespace {
// laser_pixels without the dark-block skipping: every pixel compared, the reference
// the fast scan must equal point for point.
std::vector<cv::Point2d> laser_pixels_reference(const cv::Mat& grey, double threshold, int stride) {
  stride = std::max(1, stride);
  std::vector<cv::Point2d> out;
  const int max_run = 25;
  for (int y = 0; y < grey.rows; y += stride) {
    const uchar* row = grey.ptr(y);
    int x = 0;
    while (x < grey.cols) {
      if (row[x] <= threshold) { ++x; continue; }
      double sw = 0, sx = 0;
      int start = x;
      for (; x < grey.cols && row[x] > threshold; ++x) {
        double w = row[x] - threshold;
        sw += w;
        sx += w * x;
      }
      if (x - start <= max_run && sw > 0) out.emplace_back(sx / sw, y);
    }
  }
  for (int x = 0; x < grey.cols; x += stride) {
    int y = 0;
    while (y < grey.rows) {
      if (grey.at<uchar>(y, x) <= threshold) { ++y; continue; }
      double sw = 0, sy = 0;
      int start = y;
      for (; y < grey.rows && grey.at<uchar>(y, x) > threshold; ++y) {
        double w = grey.at<uchar>(y, x) - threshold;
        sw += w;
        sy += w * y;
      }
      if (y - start <= max_run && sw > 0) out.emplace_back(x, sy / sw);
    }
  }
  return out;
}
}  // namespace

TEST(CircleFit, LaserPixelsEqualsPixelByPixelScan) {
  // Rings (thin and thick, partly off the image), sparse bright specks, odd widths (a last
  // partial block), fractional, negative and saturating thresholds, strides 1 to 5.
  int compared = 0;
  for (unsigned seed = 1; seed <= 6; ++seed) {
    cv::Mat img = ring_image(600 + 40.0 * seed, 330, 250 + 30.0 * seed, 1.2 + 0.4 * seed, 0, 2, seed);
    std::mt19937 rng(seed);
    for (int k = 0; k < 300; ++k) img.at<uchar>(int(rng() % 720), int(rng() % 1280)) = uchar(rng() % 256);
    const cv::Mat odd = img(cv::Rect(3, 5, 1280 - 3 - int(seed) * 5, 700));
    for (const cv::Mat& m : {img, odd.clone(), cv::Mat(odd)})
      for (double thr : {-1.0, 0.0, 37.5, 60.0, 128.0, 254.0, 255.0, 300.0})
        for (int stride : {1, 3, 4, 5}) {
          const auto fast = laser_pixels(m, thr, stride);
          const auto ref = laser_pixels_reference(m, thr, stride);
          ASSERT_EQ(fast.size(), ref.size()) << "seed " << seed << " thr " << thr << " stride " << stride;
          for (size_t i = 0; i < ref.size(); ++i) {
            ASSERT_EQ(fast[i].x, ref[i].x) << i;
            ASSERT_EQ(fast[i].y, ref[i].y) << i;
          }
          compared += int(ref.size());
        }
  }
  EXPECT_GT(compared, 100000);
}

// otsu_level is cv::threshold's Otsu level without the thresholded image: the same double on
// images of every kind (two-level, noisy, constant, one bright pixel, odd sizes, ROI views).
TEST(CircleFit, OtsuLevelIsOpenCvsOtsu) {
  cv::RNG rng(7);
  std::vector<cv::Mat> imgs;
  for (int k = 0; k < 40; ++k) {
    cv::Mat m(17 + k * 13, 29 + k * 7, CV_8U);
    if (k % 4 == 0) rng.fill(m, cv::RNG::UNIFORM, 0, 256);
    else if (k % 4 == 1) rng.fill(m, cv::RNG::NORMAL, 60 + k, 10 + k);
    else if (k % 4 == 2) {
      m.setTo(20 + k);
      cv::circle(m, {m.cols / 2, m.rows / 2}, std::min(m.cols, m.rows) / 3, cv::Scalar(200 - k), 2);
    } else {
      m.setTo(k);
      if (k > 10) m.at<uchar>(3, 4) = 255;
    }
    imgs.push_back(m);
  }
  imgs.push_back(imgs[5](cv::Rect(3, 2, 20, 15)));  // not continuous
  for (size_t i = 0; i < imgs.size(); ++i) {
    cv::Mat tmp;
    const double cvl = cv::threshold(imgs[i], tmp, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
    EXPECT_EQ(otsu_level(imgs[i]), cvl) << i;
  }
}

}}  // namespace PIPESCAN_TEST_UNIT
