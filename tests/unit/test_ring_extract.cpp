// Sub-pixel laser peak location and ring extraction on synthetic profiles and images.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "pipescan/profile/ring_extract.hpp"
#include "pipescan/profile/stereo.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan::profile;

namespace {

// Pixel-integrated Gaussian line (what a sensor pixel of width 1 records) plus background.
std::vector<float> profile(int n, double mu, double sigma, double amp, double bg, bool integrate = true) {
  std::vector<float> p(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    double v;
    if (integrate) {
      double a = (k - 0.5 - mu) / (sigma * std::sqrt(2.0)), b = (k + 0.5 - mu) / (sigma * std::sqrt(2.0));
      v = amp * sigma * std::sqrt(M_PI / 2) * (std::erf(b) - std::erf(a));
    } else {
      v = amp * std::exp(-(k - mu) * (k - mu) / (2 * sigma * sigma));
    }
    p[size_t(k)] = float(bg + v);
  }
  return p;
}

int argmax(const std::vector<float>& p) { return int(std::max_element(p.begin(), p.end()) - p.begin()); }

}  // namespace

TEST(PeakLocator, GaussianFitIsUnbiasedOnSyntheticProfiles) {
  double worst_fit = 0, worst_lp_nobg = 0, worst_lp_bg = 0;
  for (double sigma : {0.7, 1.0, 1.5, 2.5})
    for (double frac = -0.5; frac <= 0.5001; frac += 0.05) {
      const double mu = 20 + frac;
      auto p = profile(41, mu, sigma, 150, 6);
      Peak pk = peak_gaussian_fit(p.data(), 41, argmax(p), 5);
      ASSERT_TRUE(pk.ok) << sigma << " " << frac;
      worst_fit = std::max(worst_fit, std::abs(pk.pos - mu));
      auto q = profile(41, mu, sigma, 150, 0, false);
      Peak lp = peak_log_parabola(q.data(), 41, argmax(q));
      ASSERT_TRUE(lp.ok);
      worst_lp_nobg = std::max(worst_lp_nobg, std::abs(lp.pos - mu));
      Peak lpb = peak_log_parabola(p.data(), 41, argmax(p));
      if (lpb.ok) worst_lp_bg = std::max(worst_lp_bg, std::abs(lpb.pos - mu));
    }
  std::printf("peak bias (noise-free): LS Gaussian+background %.5f px; log-parabola, sampled Gaussian %.2e px; "
              "log-parabola with background 6 on a pixel-integrated line %.4f px\n",
              worst_fit, worst_lp_nobg, worst_lp_bg);
  EXPECT_LT(worst_fit, 0.02);
  EXPECT_LT(worst_lp_nobg, 1e-6);
}

TEST(PeakLocator, NoisyProfilesMeanErrorBelowTwoHundredths) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 1.5);
  double worst_bias = 0, worst_std = 0;
  for (double sigma : {0.8, 1.2, 2.0})
    for (double frac : {-0.4, -0.2, 0.0, 0.1, 0.3, 0.45}) {
      double sum = 0, sum2 = 0;
      const int trials = 400;
      for (int t = 0; t < trials; ++t) {
        const double mu = 20 + frac;
        auto p = profile(41, mu, sigma, 120, 6);
        for (auto& v : p) v = float(std::round(v + noise(rng)));  // 8-bit quantisation too
        Peak pk = peak_gaussian_fit(p.data(), 41, argmax(p), 5);
        ASSERT_TRUE(pk.ok);
        sum += pk.pos - mu;
        sum2 += (pk.pos - mu) * (pk.pos - mu);
      }
      double bias = sum / trials, sd = std::sqrt(sum2 / trials - bias * bias);
      worst_bias = std::max(worst_bias, std::abs(bias));
      worst_std = std::max(worst_std, sd);
    }
  std::printf("peak with read noise 1.5 + quantisation, amplitude 120: worst bias %.4f px, worst std %.4f px\n",
              worst_bias, worst_std);
  EXPECT_LT(worst_bias, 0.02);
  EXPECT_LT(worst_std, 0.05);
}

TEST(PeakLocator, SaturatedTopIsFittedByItsFlanks) {
  double worst = 0;
  for (double frac = -0.5; frac <= 0.5001; frac += 0.1) {
    const double mu = 20 + frac;
    auto p = profile(41, mu, 1.5, 500, 6);
    for (auto& v : p) v = std::min(v, 255.f);
    Peak pk = peak_gaussian_fit(p.data(), 41, argmax(p), 6, 254.5f);
    ASSERT_TRUE(pk.ok);
    EXPECT_GT(pk.saturated, 0);
    worst = std::max(worst, std::abs(pk.pos - mu));
  }
  std::printf("saturated peak (true amplitude 2x the clip): worst error %.4f px\n", worst);
  EXPECT_LT(worst, 0.05);
}

namespace {
// A ring of radius r about (xc, yc), Gaussian across (sigma px), amplitude scaled by `gain(angle)`.
template <class Gain>
cv::Mat ring_image(int depth, double xc, double yc, double r, double sigma, double amp, Gain gain) {
  cv::Mat img(720, 1280, depth);
  std::mt19937 rng(11);
  std::normal_distribution<double> read_noise(0, 1.5);  // the renderer's default read noise
  const double scale = depth == CV_16U ? 257.0 : 1.0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      double rho = std::hypot(x - xc, y - yc);
      double a = std::atan2(y - yc, x - xc) * 180 / M_PI;
      double v = 6 + amp * gain(a < 0 ? a + 360 : a) * std::exp(-(rho - r) * (rho - r) / (2 * sigma * sigma)) + read_noise(rng);
      v = std::clamp(v * scale, 0.0, depth == CV_16U ? 65535.0 : 255.0);
      if (depth == CV_16U) img.at<uint16_t>(y, x) = uint16_t(std::lround(v));
      else img.at<uint8_t>(y, x) = uint8_t(std::lround(v));
    }
  return img;
}
}  // namespace

TEST(RingExtract, SubPixelRingIn8And16BitImagesWithADarkSector) {
  const double xc = 641.3, yc = 358.6, r = 330.4;
  auto gain = [](double a) { return (a > 100 && a < 120) ? 0.06 : 1.0; };  // a dark patch
  for (int depth : {CV_8U, CV_16U}) {
    cv::Mat img = ring_image(depth, xc, yc, r, 1.1, 150, gain);
    Ring ring = extract_ring(img);
    ASSERT_TRUE(ring.rough.ok);
    std::vector<double> err;
    int valid = 0, dark_low = 0, dark = 0, dark_valid = 0, bright_low = 0;
    for (const auto& s : ring.samples) {
      const bool in_dark = s.angle_deg > 101 && s.angle_deg < 119;
      const bool bright = s.angle_deg < 98 || s.angle_deg > 122;
      if (in_dark) ++dark;
      if (!s.valid) continue;
      ++valid;
      if (in_dark) ++dark_valid;
      if (in_dark && s.confidence < 0.3) ++dark_low;
      if (bright && s.confidence < 0.9) ++bright_low;
      if (bright) err.push_back(std::abs(std::hypot(s.u - xc, s.v - yc) - r));
    }
    std::sort(err.begin(), err.end());
    double med = err[err.size() / 2], p95 = err[size_t(err.size() * 0.95)];
    std::printf("ring extraction %s-bit: %d/%zu valid, radial error median %.4f px p95 %.4f px, noise %.2f, "
                "dark sector low-confidence %d/%d\n",
                depth == CV_16U ? "16" : "8", valid, ring.samples.size(), med, p95, ring.noise, dark_low, dark);
    EXPECT_GT(valid, int(0.99 * double(ring.samples.size()) - dark));
    EXPECT_LT(med, 0.03);
    EXPECT_LT(p95, 0.08);
    EXPECT_EQ(bright_low, 0);
    EXPECT_EQ(dark_low, dark_valid) << "every valid dark sample has low confidence";
  }
}

TEST(RingExtract, SecondLineOnAProfileIsFlagged) {
  // The ring, and over 40-60 deg a second line 20 px outside it at half its amplitude (the ring
  // thrown onto the wall by a glossy film, beside the ring itself): the profiles there hold two
  // lines; the rest of the ring, read noise 1.5 levels, none.
  const double xc = 641.3, yc = 358.6, r = 330.4;
  cv::Mat img = ring_image(CV_8U, xc, yc, r, 1.1, 150, [](double) { return 1.0; });
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const double a = std::atan2(y - yc, x - xc) * 180 / M_PI, rho = std::hypot(x - xc, y - yc) - (r + 20);
      if (a > 40 && a < 60) img.at<uint8_t>(y, x) = cv::saturate_cast<uint8_t>(img.at<uint8_t>(y, x) + 75 * std::exp(-rho * rho / 2.42));
    }
  const Ring ring = extract_ring(img);
  ASSERT_TRUE(ring.rough.ok);
  int inside = 0, inside_flagged = 0, outside = 0, outside_flagged = 0;
  for (const auto& s : ring.samples) {
    if (!s.valid) continue;
    const bool two = s.angle_deg > 43 && s.angle_deg < 57, one = s.angle_deg < 35 || s.angle_deg > 65;
    inside += two, inside_flagged += two && s.second_line;
    outside += one, outside_flagged += one && s.second_line;
  }
  std::printf("second line: %d of %d samples flagged where it is, %d of %d elsewhere\n", inside_flagged, inside,
              outside_flagged, outside);
  EXPECT_GT(inside, 40);
  EXPECT_GE(inside_flagged, inside * 9 / 10);
  EXPECT_EQ(outside_flagged, 0);
}

TEST(Stereo, PlaneFitIgnoresOutliersAndRayMeetsIt) {
  std::vector<cv::Vec3d> pts;
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 0.2);
  for (int i = 0; i < 400; ++i) {
    double a = i * 0.0157;
    cv::Vec3d p(200 * std::cos(a), 200 * std::sin(a), 0);
    p[2] = 300 + 0.01 * p[0] - 0.02 * p[1] + n(rng);
    pts.push_back(p);
  }
  for (int i = 0; i < 60; ++i) pts.push_back(cv::Vec3d(i, -i, 250 + i));  // mismatches
  Plane pl = fit_plane_ransac(pts, 1.0);
  ASSERT_TRUE(pl.ok);
  EXPECT_NEAR(pl.rms_mm, 0.2, 0.05);
  EXPECT_GE(pl.inliers, 395);
  auto hit = intersect_plane(pl, cv::Vec3d(0, 0, 1));
  ASSERT_TRUE(hit.has_value());
  EXPECT_NEAR((*hit)[2], 300, 0.05);
}

}}  // namespace PIPESCAN_TEST_UNIT
