// Defects and ovality on synthetic grids and rings: cosine bumps of known height and size
// (also across the 12 o'clock seam), elongated folds, full rings, noise alone, low-confidence
// patches, an oval pipe, severity limits; ring ovality of exact ellipses.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "pipescan/core/error.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/map/defect_detection.hpp"
#include "pipescan/map/defects.hpp"
#include "pipescan/map/ovality.hpp"
#include "pipescan/map/synthetic.hpp"
#include "defect_test_grids.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using map::Defect;
using map::DefectOptions;
using map::Grid;
using namespace pipescan::test_grids;

TEST(Defects, CosineBumpAcrossTheSeamPeakAreaClock) {
  Grid g = make_grid(200);
  // Inward (radius smaller) 4 mm bump, 60 mm along, 40 mm around, centred 1 deg left of 12 o'clock,
  // off the grid's cell centres in both directions.
  const double ch = 1.4321, clock = 359.05, len = 60, wid = 40, h = -4;
  add_cosine(g, ch, clock, len, wid, h);
  auto res = map::detect_defects(g, DefectOptions{});
  EXPECT_NEAR(res.noise_sigma_mm, 0.05, 0.005);
  ASSERT_EQ(res.defects.size(), 1u);
  const Defect& d = res.defects[0];
  EXPECT_EQ(d.type, "bulge");
  EXPECT_EQ(d.direction, "inward");
  EXPECT_EQ(d.severity, "minor");  // 4 mm = 0.9 % of 445 mm
  EXPECT_NEAR(d.peak_mm, h, 0.05);
  EXPECT_NEAR(d.height_mm, 4, 0.05);
  EXPECT_NEAR(d.peak_chainage_m, ch, 0.001);
  EXPECT_NEAR(wrap180(d.peak_clock_deg - clock), 0, 0.1);
  // Wraps across 12 o'clock: starts before 360 and ends after 0.
  EXPECT_GT(d.extent.clock_start_deg, 300);
  EXPECT_LT(d.extent.clock_end_deg, 60);
  EXPECT_EQ(map::oclock(d.peak_clock_deg), "11:58");
  // Thresholded area: cells of the noiseless bump at or beyond the growth threshold.
  int cells = 0;
  for (int r = 0; r < g.rows(); ++r)
    for (int c = 0; c < g.rays; ++c)
      if (std::abs(h * cosine_at(g, r, c, ch, clock, len, wid)) >= res.low_threshold_mm) ++cells;
  const double cell = g.step_mm * g.arc_step_mm();
  EXPECT_NEAR(d.area_mm2, cells * cell, 0.05 * cells * cell);
  // Footprint: the bump's support.
  EXPECT_NEAR(d.footprint_length_mm, len, 0.05 * len);
  EXPECT_NEAR(d.footprint_width_mm, wid, 0.05 * wid);
  EXPECT_NEAR(d.footprint_mm2, len * wid, 0.05 * len * wid);
  // Volume of the cosine product: h L W / 4, less the tails under the threshold.
  EXPECT_NEAR(d.volume_mm3, 4 * len * wid / 4, 0.1 * len * wid);
  EXPECT_FALSE(d.touches_unmeasured);
  // The label image marks the defect's cells, across the seam.
  EXPECT_EQ(res.labels(10, 0), 0);
  int r_peak = int(std::lround((ch - g.chainage0_m) * 1000 / g.step_mm));
  EXPECT_EQ(res.labels(r_peak, 0), 1);
  EXPECT_EQ(res.labels(r_peak, g.rays - 3), 1);
}

TEST(Defects, DimpleAtThreeOClockIsOutwardAndGradedBySeverity) {
  DefectOptions o;
  for (auto [h, grade] : std::vector<std::pair<double, std::string>>{{3, "minor"}, {10, "moderate"}, {25, "severe"}}) {
    Grid g = make_grid(120);
    add_cosine(g, 1.3, 90, 50, 60, h);
    auto res = map::detect_defects(g, o);
    ASSERT_EQ(res.defects.size(), 1u) << h;
    const Defect& d = res.defects[0];
    EXPECT_EQ(d.type, "dimple");
    EXPECT_EQ(d.direction, "outward");
    EXPECT_EQ(d.severity, grade) << h;
    EXPECT_NEAR(d.peak_mm, h, 0.05 + 0.002 * h);
    EXPECT_NEAR(d.height_pct, 100 * h / 445, 0.02);
    EXPECT_EQ(map::oclock(d.peak_clock_deg), "3:00");
    EXPECT_NEAR(d.footprint_mm2, 50 * 60, 0.05 * 50 * 60);
  }
}

TEST(Defects, ElongatedAlongTheAxisIsAWrinkle) {
  Grid g = make_grid(200);
  add_cosine(g, 1.5, 200, 300, 40, -3);
  auto res = map::detect_defects(g, DefectOptions{});
  ASSERT_EQ(res.defects.size(), 1u);
  EXPECT_EQ(res.defects[0].type, "wrinkle");
  EXPECT_NEAR(res.defects[0].footprint_length_mm, 300, 15);
}

TEST(Defects, ParallelRidgesMergeIntoOneWrinkle) {
  // The simulator's multi-wave wrinkle: three 30 mm ridges side by side along the axis.
  Grid g = make_grid(200);
  for (int k = 0; k < 3; ++k) add_cosine(g, 1.47 + 0.03 * k, 315, 30, 150, -3);
  auto res = map::detect_defects(g, DefectOptions{});
  ASSERT_EQ(res.defects.size(), 1u);
  EXPECT_EQ(res.defects[0].type, "wrinkle");
  EXPECT_EQ(res.defects[0].parts, 3);
  EXPECT_NEAR(res.defects[0].footprint_length_mm, 90, 5);
  EXPECT_NEAR(res.defects[0].footprint_width_mm, 150, 8);
  DefectOptions apart;
  apart.merge_gap_mm = 0;
  EXPECT_EQ(map::detect_defects(g, apart).defects.size(), 3u);
}

TEST(Defects, LongFlatPlateIsABulgeNotAWrinkle) {
  // lab-445's second plate: 250 mm along the axis, 60 mm around, 6 mm, 1 mm ramps; rings 5 mm apart.
  Grid g = make_grid(200);
  const double ch = 1.5, clock = 270, len = 250, wid = 60;
  for (int r = 0; r < g.rows(); ++r)
    for (int c = 0; c < g.rays; ++c) {
      const double dz = std::abs(g.chainage_m(r) - ch) * 1000;
      const double arc = std::abs(wrap180(g.clock_deg(c) - clock)) * M_PI / 180 * kR;
      g.radius_mm(r, c) -= float(6 * std::clamp(len / 2 - dz, 0.0, 1.0) * std::clamp(wid / 2 - arc, 0.0, 1.0));
    }
  update_deviation(g);
  auto res = map::detect_defects(g, DefectOptions{});
  ASSERT_EQ(res.defects.size(), 1u);
  const Defect& d = res.defects[0];
  EXPECT_EQ(d.type, "bulge");
  EXPECT_TRUE(d.flat_top);
  EXPECT_EQ(d.ridges, 1);
  EXPECT_NEAR(d.footprint_mm2, len * wid, 0.05 * len * wid);
  // The same footprint with a cosine profile across: a fold, a wrinkle.
  Grid f = make_grid(200);
  for (int r = 0; r < f.rows(); ++r)
    for (int c = 0; c < f.rays; ++c) {
      const double dz = std::abs(f.chainage_m(r) - ch) * 1000;
      const double y = wrap180(f.clock_deg(c) - clock) * M_PI / 180 * kR / (wid / 2);
      if (std::abs(y) < 1) f.radius_mm(r, c) -= float(6 * std::clamp(len / 2 - dz, 0.0, 1.0) * 0.5 * (1 + std::cos(M_PI * y)));
    }
  update_deviation(f);
  auto fold = map::detect_defects(f, DefectOptions{});
  ASSERT_EQ(fold.defects.size(), 1u);
  EXPECT_EQ(fold.defects[0].type, "wrinkle");
  EXPECT_NEAR(fold.defects[0].footprint_width_mm, wid, 3);
}

TEST(Defects, TouchingRidgesAreOneWrinkleOfThreeCrests) {
  // Three 15 mm ridges 11 mm apart (overlapping: one region, one part, as a scan blurs
  // pipesim's touching ridges), sampled every 2.5 mm; its crests make it a wrinkle, and the
  // span is the whole 37 mm.
  Grid g = make_grid(200, 1000, 2.5);
  for (int k = 0; k < 3; ++k) add_cosine(g, 1.239 + 0.011 * k, 120, 15, 60, -3);
  auto res = map::detect_defects(g, DefectOptions{});
  ASSERT_EQ(res.defects.size(), 1u);
  const Defect& d = res.defects[0];
  EXPECT_EQ(d.parts, 1);
  EXPECT_EQ(d.ridges, 3);
  EXPECT_EQ(d.type, "wrinkle");
  EXPECT_NEAR(d.footprint_length_mm, 37, 3);
  EXPECT_NEAR(d.footprint_width_mm, 60, 3);
  // One cosine bump of the same size: one crest, a bulge.
  Grid b = make_grid(200, 1000, 2.5);
  add_cosine(b, 1.25, 120, 45, 60, -3);
  auto one = map::detect_defects(b, DefectOptions{});
  ASSERT_EQ(one.defects.size(), 1u);
  EXPECT_EQ(one.defects[0].ridges, 1);
  EXPECT_EQ(one.defects[0].type, "bulge");
}

TEST(Defects, FullRingIsCircumferential) {
  Grid g = make_grid(200);
  // A joint: a flat 3 mm groove round the whole circumference, 40 mm long, with 1 mm ramps.
  for (int r = 0; r < g.rows(); ++r) {
    const double dz = std::abs(g.chainage_m(r) - 1.5) * 1000;
    const double f = std::clamp((20 - dz) / 1.0, 0.0, 1.0);
    for (int c = 0; c < g.rays; ++c) g.radius_mm(r, c) += float(3 * f);
  }
  update_deviation(g);
  auto res = map::detect_defects(g, DefectOptions{});
  ASSERT_EQ(res.defects.size(), 1u);
  const Defect& d = res.defects[0];
  EXPECT_EQ(d.type, "ring");
  EXPECT_EQ(d.direction, "outward");
  EXPECT_DOUBLE_EQ(d.extent.coverage, 1.0);
  EXPECT_EQ(d.extent.clock_start_deg, 0);
  EXPECT_EQ(d.extent.clock_end_deg, 360);
  EXPECT_NEAR(d.peak_mm, 3, 0.05);
  EXPECT_NEAR(d.footprint_length_mm, 40, g.step_mm + 1);  // sharp edges: known to a row
  EXPECT_NEAR(d.footprint_width_mm, 2 * M_PI * kR, 1);
  // The grid's own reference would be each ring's circle in a real run: the local baseline's
  // running median keeps the groove visible whatever the grid's reference.
  for (int r = 0; r < g.rows(); ++r)
    for (int c = 0; c < g.rays; ++c) g.deviation_mm(r, c) = 0;
  EXPECT_EQ(map::detect_defects(g, DefectOptions{}).defects.size(), 1u);
}

TEST(Defects, NoiseAloneGivesNoDefects) {
  for (unsigned seed : {1u, 2u, 3u}) {
    Grid g = make_grid(400, 1000, 5, 0.15, seed);
    update_deviation(g);
    auto res = map::detect_defects(g, DefectOptions{});
    EXPECT_NEAR(res.noise_sigma_mm, 0.15, 0.01);
    EXPECT_NEAR(res.threshold_mm, 0.75, 0.05);
    EXPECT_EQ(res.defects.size(), 0u) << seed;
    EXPECT_EQ(res.unmeasured.size(), 0u);
  }
  // Smooth noise (correlated over a few cells, like roughness) needs its sigma too.
  Grid g = make_grid(400, 1000, 5, 0.3, 9);
  cv::GaussianBlur(g.radius_mm, g.radius_mm, cv::Size(0, 0), 1.5, 1.5, cv::BORDER_REFLECT);
  update_deviation(g);
  auto res = map::detect_defects(g, DefectOptions{});
  EXPECT_EQ(res.defects.size(), 0u);
}

TEST(Defects, LowConfidencePatchIsUnmeasuredNotADefect) {
  Grid g = make_grid(200);
  add_cosine(g, 1.2, 45, 60, 60, -5);  // a real defect elsewhere
  // A dark patch: radius garbage (+12 mm, the thesis's black plate error) at low confidence.
  int r0 = 100, r1 = 129, c0 = 480, c1 = 579;  // 150 mm x ~140 mm about 6 o'clock
  for (int r = r0; r <= r1; ++r)
    for (int c = c0; c <= c1; ++c) {
      g.radius_mm(r, c) += 12;
      g.confidence(r, c) = 0.1f;
    }
  // An unmeasured strip (rays NaN) across the seam.
  for (int r = 150; r < 160; ++r)
    for (int c = -20; c < 20; ++c) {
      g.radius_mm(r, (c + 1000) % 1000) = NAN;
      g.confidence(r, (c + 1000) % 1000) = 0;
    }
  update_deviation(g);
  auto res = map::detect_defects(g, DefectOptions{});
  ASSERT_EQ(res.defects.size(), 1u);
  EXPECT_NEAR(res.defects[0].peak_clock_deg, 45, 0.5);
  ASSERT_EQ(res.unmeasured.size(), 2u);
  const auto& a = res.unmeasured[0];
  EXPECT_EQ(a.cells, 30 * 100);
  EXPECT_NEAR(a.extent.chainage_start_m, g.chainage_m(r0) - 0.0025, 1e-9);
  EXPECT_NEAR(a.extent.chainage_end_m, g.chainage_m(r1) + 0.0025, 1e-9);
  EXPECT_NEAR(a.extent.clock_start_deg, 172.62, 0.01);
  EXPECT_NEAR(a.extent.clock_end_deg, 208.62, 0.01);
  EXPECT_NEAR(a.area_mm2, 3000 * g.step_mm * g.arc_step_mm(), 1e-6);
  const auto& b = res.unmeasured[1];
  EXPECT_EQ(b.cells, 400);
  EXPECT_NEAR(b.extent.clock_start_deg, 352.62, 0.01);
  EXPECT_NEAR(b.extent.clock_end_deg, 7.02, 0.01);
  EXPECT_EQ(res.unmeasured_cells, 3400u);
  // What was read there: the dark patch's cells all hold data, +12 mm at confidence 0.1; the
  // strip is unseen.
  EXPECT_EQ(a.cells_with_data, 3000);
  EXPECT_NEAR(a.read_median_mm, 12, 0.5);
  EXPECT_NEAR(a.confidence_median, 0.1, 1e-6);
  EXPECT_LE(a.read_min_mm, a.read_median_mm);
  EXPECT_GE(a.read_max_mm, a.read_median_mm);
  EXPECT_EQ(b.cells_with_data, 0);
  EXPECT_TRUE(std::isnan(b.read_median_mm));
  // A defect next to the unmeasured patch says so.
  Grid g2 = g;
  add_cosine(g2, 1.66, 190, 60, 60, -5);
  auto res2 = map::detect_defects(g2, DefectOptions{});
  ASSERT_EQ(res2.defects.size(), 2u);
  EXPECT_TRUE(res2.defects[1].touches_unmeasured);
  EXPECT_FALSE(res2.defects[0].touches_unmeasured);
}

TEST(Defects, OvalPipeBaselineRemovesTheEllipse) {
  Grid g = make_grid(200);
  // 2 % ovality: radius 222.5 + 2.2 cos 2 (theta - 30 deg), and a 3 mm bump.
  for (int r = 0; r < g.rows(); ++r)
    for (int c = 0; c < g.rays; ++c) g.radius_mm(r, c) += float(2.2 * std::cos(2 * (g.clock_deg(c) - 30) * M_PI / 180));
  add_cosine(g, 1.5, 120, 60, 60, -3);
  auto res = map::detect_defects(g, DefectOptions{});
  ASSERT_EQ(res.defects.size(), 1u);
  EXPECT_NEAR(res.defects[0].peak_mm, -3, 0.05);
  EXPECT_NEAR(res.noise_sigma_mm, 0.05, 0.005);
  // Against a plain circle the ellipse's lobes count as noise, and the threshold hides the bump.
  DefectOptions plain;
  plain.baseline = "grid";
  auto res_plain = map::detect_defects(g, plain);
  EXPECT_GT(res_plain.noise_sigma_mm, 1.0);
  EXPECT_EQ(res_plain.defects.size(), 0u);
}

TEST(Defects, HysteresisSeedsAndGrowth) {
  Grid g = make_grid(120, 1000, 5, 0.0);
  DefectOptions o;
  o.floor_mm = 1.0;  // no noise: the floor is the threshold
  // Peak below the seed threshold: nothing, however large.
  add_cosine(g, 1.3, 180, 100, 100, -0.9);
  EXPECT_EQ(map::detect_defects(g, o).defects.size(), 0u);
  add_cosine(g, 1.3, 180, 100, 100, -0.2);  // now 1.1 mm: seeds, grows down to 0.5 mm
  auto res = map::detect_defects(g, o);
  ASSERT_EQ(res.defects.size(), 1u);
  EXPECT_DOUBLE_EQ(res.threshold_mm, 1.0);
  EXPECT_DOUBLE_EQ(res.low_threshold_mm, 0.5);
  int cells = 0;
  for (int r = 0; r < g.rows(); ++r)
    for (int c = 0; c < g.rays; ++c) cells += std::abs(g.deviation_mm(r, c)) >= 0.5 ? 1 : 0;
  EXPECT_EQ(res.defects[0].cells, cells);
  o.min_area_mm2 = res.defects[0].area_mm2 + 1;
  EXPECT_EQ(map::detect_defects(g, o).defects.size(), 0u);
}

TEST(Defects, FlatPlateWithEdgeOvershootSpikesAndStreaks) {
  // A 6 mm plate 100 mm along x 60 mm around (1 mm ramps) at 270 deg whose measured edge column
  // reads 1.2 mm too high (the laser grazing the step), a single-ray spike of -20 mm elsewhere,
  // and a 1.5 mm streak three rays (4 mm) wide along the axis (a colour edge).
  Grid g = make_grid(200, 1000, 5, 0.1);
  const double ch = 1.5, clock = 270, len = 100, wid = 60;
  for (int r = 0; r < g.rows(); ++r)
    for (int c = 0; c < g.rays; ++c) {
      const double dz = std::abs(g.chainage_m(r) - ch) * 1000;
      const double arc = std::abs(wrap180(g.clock_deg(c) - clock)) * M_PI / 180 * kR;
      const double f = std::clamp(len / 2 - dz, 0.0, 1.0) * std::clamp(wid / 2 - arc, 0.0, 1.0);
      g.radius_mm(r, c) -= float(6 * f);
    }
  const int edge = int(std::lround((clock + wid / 2 / kR * 180 / M_PI) / g.clock_step_deg())) - 1;
  for (int r = 0; r < g.rows(); ++r)
    if (g.radius_mm(r, edge) < kR - 5) g.radius_mm(r, edge) -= 1.2f;
  g.radius_mm(40, 100) -= 20;  // the spike
  for (int r = 120; r < 190; ++r)
    for (int c = 599; c <= 601; ++c) g.radius_mm(r, c) -= 1.5f;  // the streak
  update_deviation(g);
  auto res = map::detect_defects(g, DefectOptions{});
  ASSERT_EQ(res.defects.size(), 1u);
  const Defect& d = res.defects[0];
  EXPECT_NEAR(d.peak_mm, -6, 0.1);  // the plateau, not the overshoot
  EXPECT_NEAR(d.footprint_length_mm, len, 5);
  EXPECT_NEAR(d.footprint_width_mm, wid, 3);
  EXPECT_NEAR(d.footprint_mm2, len * wid, 0.08 * len * wid);
  EXPECT_NEAR(d.centre_chainage_m, ch, 0.003);
  EXPECT_NEAR(d.centre_clock_deg, clock, 0.5);
  EXPECT_EQ(d.type, "bulge");  // 100 / 60 < 3: not elongated
  EXPECT_GE(res.rejected_cells, 1u);
  EXPECT_TRUE(std::isnan(res.deviation_mm(40, 100)));  // the spike is unmeasured
  DefectOptions no_width;
  no_width.min_width_mm = 0;
  EXPECT_EQ(map::detect_defects(g, no_width).defects.size(), 2u);  // the streak survives without the width limit
}

TEST(Defects, NoDefectStartsAtTheEdgeOfADarkArea) {
  Grid g = make_grid(200, 1000, 5, 0.05);
  // A dark patch (low confidence) with a ring of biased radii (+1.5 mm) one row deep on its
  // edge, as a ring half on the dark spot reads.
  for (int r = 80; r < 120; ++r)
    for (int c = 300; c < 400; ++c) g.confidence(r, c) = 0.05f;
  for (int c = 300; c < 400; ++c) g.radius_mm(120, c) += 1.5f;
  update_deviation(g);
  auto res = map::detect_defects(g, DefectOptions{});
  EXPECT_EQ(res.defects.size(), 0u);
  ASSERT_EQ(res.unmeasured.size(), 1u);
  DefectOptions no_guard;
  no_guard.edge_guard_mm = 0;
  ASSERT_EQ(map::detect_defects(g, no_guard).defects.size(), 1u);
  EXPECT_TRUE(map::detect_defects(g, no_guard).defects[0].touches_unmeasured);
}

TEST(Defects, LabelsWrapAcrossTheSeam) {
  cv::Mat1b m = cv::Mat1b::zeros(5, 10);
  m(1, 0) = m(2, 9) = 1;  // diagonal neighbours across the seam
  m(4, 4) = 1;
  cv::Mat1i lab;
  EXPECT_EQ(map::label_wrapped(m, lab), 2);
  EXPECT_EQ(lab(1, 0), 1);
  EXPECT_EQ(lab(2, 9), 1);
  EXPECT_EQ(lab(4, 4), 2);
  m(2, 9) = 0;
  m(4, 9) = 1;
  EXPECT_EQ(map::label_wrapped(m, lab), 3);
}

TEST(Defects, OClock) {
  EXPECT_EQ(map::oclock(0), "12:00");
  EXPECT_EQ(map::oclock(359.9), "12:00");
  EXPECT_EQ(map::oclock(75), "2:30");
  EXPECT_EQ(map::oclock(90), "3:00");
  EXPECT_EQ(map::oclock(180), "6:00");
  EXPECT_EQ(map::oclock(337.5), "11:15");
  EXPECT_EQ(map::oclock(-30), "11:00");
}

TEST(Defects, CsvAndJson) {
  Grid g = make_grid(100);
  add_cosine(g, 1.25, 90, 50, 50, -4);
  auto res = map::detect_defects(g, DefectOptions{});
  ASSERT_EQ(res.defects.size(), 1u);
  test::TempDir tmp;
  map::write_defects_csv(tmp.file("defects.csv"), res);
  const std::string csv = test::read_file(tmp.file("defects.csv"));
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "id,type,direction,severity,chainage_start_m,chainage_end_m,clock_start_deg,clock_end_deg,clock_start,"
            "clock_end,length_mm,arc_mm,area_mm2,footprint_length_mm,footprint_width_mm,footprint_mm2,peak_mm,height_mm,"
            "height_pct_dn,peak_chainage_m,peak_clock_deg,peak_clock,centre_chainage_m,centre_clock_deg,volume_mm3,cells,"
            "parts,coverage_pct,"
            "touches_unmeasured");
  EXPECT_NE(csv.find("\n1,bulge,inward,minor,"), std::string::npos);
  auto j = map::defects_json(g, DefectOptions{}, res);
  EXPECT_EQ(j["defects"].size(), 1u);
  EXPECT_EQ(j["defects"][0]["peak_clock"], "3:00");
  EXPECT_NEAR(j["noise_sigma_mm"].get<double>(), 0.05, 0.005);
  EXPECT_EQ(j["summary"]["defects"], 1);
}

// ---------- ovality ----------

namespace {
// Rays of an ellipse with diameters major/minor, major axis at axis_deg (clock), centred.
std::vector<double> ellipse_rays(int n, double major, double minor, double axis_deg) {
  std::vector<double> r(static_cast<size_t>(n));
  const double a = major / 2, b = minor / 2;
  for (int j = 0; j < n; ++j) {
    const double phi = (360.0 * j / n - axis_deg) * M_PI / 180;
    r[size_t(j)] = a * b / std::sqrt(b * b * std::cos(phi) * std::cos(phi) + a * a * std::sin(phi) * std::sin(phi));
  }
  return r;
}
}  // namespace

TEST(Ovality, ExactEllipse) {
  map::OvalityOptions o;
  const double major = 460, minor = 430, axis = 30;
  auto rays = ellipse_rays(1000, major, minor, axis);
  auto q = map::ring_ovality(rays, 445, o);
  ASSERT_TRUE(q.ok);
  EXPECT_EQ(q.valid_pairs, 500);
  double dmean = 0;
  for (int j = 0; j < 1000; ++j) dmean += rays[size_t(j)] + rays[size_t((j + 500) % 1000)];
  dmean /= 1000;
  EXPECT_NEAR(q.d_mean_mm, dmean, 1e-9);
  // The local quadratic over +-15 deg follows the ellipse: its extremes are kept.
  EXPECT_NEAR(q.d_max_mm, major, 0.05);
  EXPECT_NEAR(q.d_min_mm, minor, 0.05);
  EXPECT_NEAR(q.clock_d_max_deg, axis, 0.5);
  EXPECT_NEAR(q.clock_d_min_deg, axis + 90, 0.5);
  EXPECT_NEAR(q.ovality_astm_pct, 100 * (dmean - minor) / dmean, 0.015);
  EXPECT_NEAR(q.ovality_dn_pct, 100 * (major - minor) / 445, 0.025);
  EXPECT_NEAR(q.ellipse_major_mm, major, 1e-6);
  EXPECT_NEAR(q.ellipse_minor_mm, minor, 1e-6);
  EXPECT_NEAR(q.ellipse_ovality_astm_pct, 100 * (dmean - minor) / dmean, 1e-6);
  EXPECT_NEAR(q.ellipse_major_clock_deg, axis, 1e-6);
  // 3-9 o'clock: 60 deg from the major axis; 12-6 o'clock: 30 deg.
  EXPECT_NEAR(q.d_x_mm, 2 * ellipse_rays(360, major, minor, axis)[90], 0.05);
  EXPECT_NEAR(q.d_y_mm, 2 * ellipse_rays(360, major, minor, axis)[0], 0.05);
  EXPECT_NEAR(q.area_mm2, M_PI * major * minor / 4, 1e-6);
  EXPECT_NEAR(q.area_change_pct, 100 * (major * minor / (445.0 * 445.0) - 1), 0.001);
}

TEST(Ovality, NoiseGapsAndTooFewRays) {
  map::OvalityOptions o;
  auto rays = ellipse_rays(1000, 450, 440, 100);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 0.15);
  for (double& r : rays) r += n(rng);
  const auto clean = rays;
  for (double& r : rays) r += n(rng);
  for (int j = 200; j < 300; ++j) rays[size_t(j)] = NAN;  // 36 deg unmeasured (its opposite too)
  auto q = map::ring_ovality(rays, 445, o);
  ASSERT_TRUE(q.ok);
  EXPECT_EQ(q.valid_rays, 900);
  EXPECT_EQ(q.valid_pairs, 400);
  // The gap holds the major axis (100 deg): Dmean is that of the measured pairs.
  double dmean = 0;
  for (int j = 0; j < 1000; ++j)
    if (j % 500 < 200 || j % 500 >= 300) dmean += clean[size_t(j)] + clean[size_t((j + 500) % 1000)];
  dmean /= 800;
  EXPECT_NEAR(q.d_mean_mm, dmean, 0.01);
  EXPECT_NEAR(q.ovality_astm_pct, 100 * (dmean - 440) / dmean, 0.05);
  // The ellipse fit sees through the gap and the noise.
  EXPECT_NEAR(q.ellipse_major_mm, 450, 0.05);
  EXPECT_NEAR(q.ellipse_minor_mm, 440, 0.05);
  EXPECT_NEAR(q.ellipse_major_clock_deg, 100, 0.5);
  EXPECT_NEAR(q.area_mm2, M_PI * 450 * 440 / 4, 150);  // the gap bridged by a chord of the arc
  for (int j = 0; j < 600; ++j) rays[size_t(j)] = NAN;
  auto bad = map::ring_ovality(rays, 445, o);
  EXPECT_FALSE(bad.ok);
  EXPECT_TRUE(std::isnan(bad.d_min_mm));
}

TEST(Ovality, ReadsRingsPerMetreAndRejectsBadRows) {
  test::TempDir tmp;
  std::string rings = "frame,t_s,distance_m,chainage_m\n", prof = "frame,ray,clock_deg,radius_mm,deviation_mm,confidence\n";
  for (int f = 0; f < 6; ++f) {
    rings += std::to_string(f) + "," + std::to_string(0.1 * f) + ",," + std::to_string(0.6 + 0.3 * f) + "\n";
    auto r = ellipse_rays(100, 446 + f, 444, 0);
    for (int j = 0; j < 100; ++j)
      prof += std::to_string(f) + "," + std::to_string(j) + "," + std::to_string(3.6 * j) + "," +
              (j == 7 ? std::string() : io::format_fixed(r[size_t(j)], 4)) + ",0," + (j == 8 ? "0.1" : "0.9") + "\n";
  }
  test::write_file(tmp.file("rings.csv"), rings);
  test::write_file(tmp.file("profiles.csv"), prof);
  map::OvalityOptions o;
  auto q = map::read_ring_ovality(tmp.path(), 445, o);
  ASSERT_EQ(q.size(), 6u);
  EXPECT_EQ(q[2].frame, 2);
  EXPECT_DOUBLE_EQ(q[2].chainage_m, 1.2);
  EXPECT_EQ(q[2].valid_rays, 98);  // ray 7 empty, ray 8 below the confidence limit
  auto bins = map::ovality_per_bin(q, 1.0);
  ASSERT_EQ(bins.size(), 3u);  // 0.6 0.9 | 1.2 1.5 1.8 | 2.1
  EXPECT_EQ(bins[1].rings, 3);
  EXPECT_DOUBLE_EQ(bins[1].from_m, 1.0);
  EXPECT_NEAR(bins[1].max[2], 450, 0.2);  // d_max_mm: rings 2..4 have majors 448..450
  EXPECT_NEAR(bins[1].min[2], 448, 0.2);
  map::write_ovality_csv(tmp.file("ovality.csv"), q, {"", "1", "", "", "", "2;3"});
  map::write_ovality_per_bin_csv(tmp.file("ovality_per_m.csv"), bins);
  EXPECT_NE(test::read_file(tmp.file("ovality.csv")).find(",2;3\n"), std::string::npos);
  EXPECT_EQ(test::read_file(tmp.file("ovality_per_m.csv")).substr(0, 62),
            "chainage_from_m,chainage_to_m,rings,d_mean_mm_min,d_mean_mm_ma");
  // A ray out of order names the file, line and column.
  std::string bad = prof;
  bad.replace(bad.find("\n0,5,"), 5, "\n0,6,");
  test::write_file(tmp.file("profiles.csv"), bad);
  try {
    map::read_ring_ovality(tmp.path(), 445, o);
    FAIL() << "no error";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("profiles.csv:7:ray"), std::string::npos) << e.what();
  }
}
// Peak and footprint over seeds and sizes (docs/defects.md's synthetic accuracy table): cosine
// bumps 20-100 mm, 2-15 mm high, off the cell centres, 0.05 mm white noise.
TEST(Defects, PeakAndFootprintAccuracyOverSeeds) {
  struct Case { double len, wid, h; };
  for (Case cs : {Case{60, 60, -3}, Case{20, 40, -2}, Case{40, 20, 2}, Case{100, 100, 10}, Case{30, 80, -15}}) {
    double sum = 0, sum2 = 0, fa = 0, fa2 = 0;
    int n = 0;
    for (unsigned seed = 1; seed <= 6; ++seed) {
      Grid g = make_grid(100, 1000, 5, 0.05, seed);
      add_cosine(g, 1.25 + 0.0013 * seed, 40 + 0.11 * seed, cs.len, cs.wid, cs.h);
      auto res = map::detect_defects(g, DefectOptions{});
      ASSERT_EQ(res.defects.size(), 1u) << cs.len << " x " << cs.wid << " seed " << seed;
      const Defect& d = res.defects[0];
      const double e = d.peak_mm - cs.h, ef = d.footprint_mm2 / (cs.len * cs.wid) - 1;
      sum += e, sum2 += e * e, fa += ef, fa2 += ef * ef, ++n;
      EXPECT_LT(std::abs(e), 0.1) << cs.len << " x " << cs.wid << " seed " << seed;
      EXPECT_LT(std::abs(ef), 0.05) << cs.len << " x " << cs.wid << " seed " << seed;
    }
    std::printf("cosine %g x %g mm, %g mm: peak error mean %+.3f rms %.3f mm; footprint error mean %+.1f rms %.1f %%\n",
                cs.len, cs.wid, cs.h, sum / n, std::sqrt(sum2 / n), 100 * fa / n, 100 * std::sqrt(fa2 / n));
    EXPECT_LT(std::sqrt(sum2 / n), 0.05);
    EXPECT_LT(std::abs(fa / n), 0.02);
  }
}

namespace {

// A grid as load_grid makes it from rings `spacing_mm` apart: each ring's reading on its row,
// rows between interpolated. `reading(z_mm)` is what the ring at chainage z read (deviation).
Grid grid_from_rings(double spacing_mm, double ahead_mm, int direction, const std::function<double(double)>& reading) {
  Grid g = make_grid(200, 360, 2.5, 0.05);  // 360 rays: a ring test needs no fine clock
  g.ahead_mm = ahead_mm;
  g.direction = direction;
  g.ring_spacing_mm = spacing_mm;
  const double z0 = g.chainage_m(0) * 1000, z1 = g.chainage_m(g.rows() - 1) * 1000;
  for (double z = z0 + 0.37; z <= z1; z += spacing_mm) g.ring_chainage_mm.push_back(z);
  for (int r = 0; r < g.rows(); ++r) {
    const double z = g.chainage_m(r) * 1000;
    auto it = std::upper_bound(g.ring_chainage_mm.begin(), g.ring_chainage_mm.end(), z);
    double v;
    if (it == g.ring_chainage_mm.begin() || it == g.ring_chainage_mm.end()) {
      v = reading(z);
    } else if (std::abs(z - *(it - 1)) <= g.step_mm / 2 || std::abs(*it - z) <= g.step_mm / 2) {
      v = reading(std::abs(z - *(it - 1)) < std::abs(*it - z) ? *(it - 1) : *it);  // the ring's own row
    } else {
      const double za = *(it - 1), zb = *it, f = (z - za) / (zb - za);
      v = (1 - f) * reading(za) + f * reading(zb);
    }
    for (int c = 0; c < g.rays; ++c) g.radius_mm(r, c) += float(v);
  }
  update_deviation(g);
  return g;
}

}  // namespace

TEST(Defects, GrooveShadowedPastItsNearEdge) {
  // A 20 mm groove, 3 mm deep, sharp edges (1200-1220 mm), camera 300 mm behind the laser: a
  // ring within s = 300 x 3 / 225.5 = 4.0 mm past the near edge cannot see the floor and reads
  // the lip. Rings 4.9 mm apart (defects-445).
  const double za = 1200, zb = 1220, depth = 3, ahead = 300;
  const double shadow = ahead * depth / (kR + depth);
  // The rings leave each edge anywhere within one spacing: per edge the error is up to half a
  // spacing whatever the method; over the phases the mean must be unbiased, where the visible
  // length is short by the shadow.
  const double spacing = 4.9;
  for (int direction : {+1, -1}) {
    double sum = 0, sum_vis = 0, worst = 0;
    int n = 0;
    for (double phase = 0; phase < spacing; phase += spacing / 8) {
      auto reading = [&](double z) {
        z += phase;
        if (z < za || z > zb) return 0.0;
        const bool hidden = direction > 0 ? z - za < shadow : zb - z < shadow;
        return hidden ? 0.0 : depth;
      };
      Grid g = grid_from_rings(spacing, ahead, direction, reading);
      auto res = map::detect_defects(g, DefectOptions{});
      ASSERT_EQ(res.defects.size(), 1u);
      const Defect& d = res.defects[0];
      EXPECT_EQ(d.type, "ring");
      const double err = d.footprint_length_mm - (zb - za), centre = d.centre_chainage_m * 1000 + phase - 0.5 * (za + zb);
      EXPECT_LT(std::abs(err), spacing + 0.2) << "direction " << direction << " phase " << phase;
      EXPECT_LT(std::abs(centre), spacing / 2 + 0.2) << "direction " << direction << " phase " << phase;
      EXPECT_GT(d.shadow_mm, 2.0) << "direction " << direction << " phase " << phase;
      // Without the camera's distance (ahead unknown): the visible length.
      g.ahead_mm = 0;
      auto vis = map::detect_defects(g, DefectOptions{});
      ASSERT_EQ(vis.defects.size(), 1u);
      EXPECT_EQ(vis.defects[0].shadow_mm, 0);
      sum += err, sum_vis += vis.defects[0].footprint_length_mm - (zb - za), worst = std::max(worst, std::abs(err)), ++n;
    }
    std::printf("groove 20 x 3 mm, direction %+d, 8 ring phases: length error mean %+.2f mm, worst %.2f (visible length: "
                "mean %+.2f)\n", direction, sum / n, worst, sum_vis / n);
    EXPECT_NEAR(sum / n, 0, 0.7) << "direction " << direction;
    EXPECT_NEAR(sum_vis / n, -shadow, 1.0) << "direction " << direction;
  }
  // A groove whose near flank is gentler than the line of sight (slope 0.3 < R / ahead = 0.74)
  // hides nothing: its rings read it all, and the length stays the profile's own.
  auto gentle = [&](double z) { return depth * std::clamp(std::min(z - za, zb - z) / 10.0, 0.0, 1.0); };
  Grid g = grid_from_rings(4.9, ahead, +1, gentle);
  auto res = map::detect_defects(g, DefectOptions{});
  ASSERT_EQ(res.defects.size(), 1u);
  EXPECT_EQ(res.defects[0].shadow_mm, 0);
  EXPECT_NEAR(res.defects[0].footprint_length_mm, 20, 2.6);  // its support (a peaked profile: span + band)
}

TEST(Defects, PlateShadowedBehindItsFarEdge) {
  // A plate 60 mm long, 100 mm wide, 13 mm high (lab-445's), sharp edges at 1120 and 1180 mm,
  // camera 300 mm behind the laser: the wall within s = 300 x 13 / 222.5 = 17.5 mm past the far
  // edge is behind the plate's top; a ring there has those rays low-confidence (or none), so the
  // grid's rows from the last ring on the top to the next one that sees the wall are a ramp one
  // or two ring spacings wide and the plate read long (lab-445: +10 %). Rings 16 mm apart
  // (lab-445), written and loaded as raycast's output is (map::load_grid: fill, binned cells).
  const double za = 1120, zb = 1180, h = 13, half_deg = 50 / kR * 180 / M_PI;
  const double shadow = 300 * h / kR, spacing = 16;
  for (int direction : {+1, -1}) {
    double sum = 0, sum_vis = 0, worst = 0;
    int n = 0;
    for (double phase = 0; phase < spacing; phase += spacing / 8, ++n) {
      test::TempDir t;
      map::SyntheticRings spec;
      spec.rays = 360;
      spec.direction = direction;
      for (double z = 900 + phase; z <= 1400; z += spacing) spec.ring_chainage_m.push_back(z / 1000);
      if (direction < 0) std::reverse(spec.ring_chainage_m.begin(), spec.ring_chainage_m.end());
      auto on_plate = [&](double clock) { return std::abs(wrap180(clock - 90)) <= half_deg; };
      auto hidden = [&](long ring, int ray) {
        const double z = spec.ring_chainage_m[size_t(ring)] * 1000;
        const bool behind = direction > 0 ? z > zb && z < zb + shadow : z < za && z > za - shadow;
        return behind && on_plate(360.0 * ray / spec.rays);
      };
      spec.radius_mm = [&](double ch_m, double clock) {
        const double z = ch_m * 1000;
        return z >= za && z <= zb && on_plate(clock) ? kR - h : kR;
      };
      std::mt19937 rng(unsigned(7 + n));
      std::normal_distribution<double> noise(0, 0.05);
      spec.radius_noise_mm = [&](long, int) { return noise(rng); };
      // The hidden rays: low confidence, or (odd phases) none at all.
      spec.valid = [&](long ring, int ray) { return n % 2 == 0 || !hidden(ring, ray); };
      spec.confidence = [&](long ring, int ray) { return hidden(ring, ray) ? 0.1 : 0.95; };
      map::write_synthetic_rings(t.path(), t.file("rings"), spec);
      Grid g = map::load_grid(t.path(), t.file("rings"), map::DefectsToolOptions::fine_grid());
      ASSERT_GT(g.ahead_mm, 0);
      auto res = map::detect_defects(g, DefectOptions{});
      ASSERT_EQ(res.defects.size(), 1u) << "direction " << direction << " phase " << phase;
      const Defect& d = res.defects[0];
      EXPECT_EQ(d.type, "bulge");
      EXPECT_NE(d.shadow_mm, 0) << "direction " << direction << " phase " << phase;
      const double err = d.footprint_length_mm - (zb - za);
      EXPECT_LT(std::abs(err), spacing) << "direction " << direction << " phase " << phase;
      EXPECT_NEAR(d.footprint_width_mm, 100, 8);  // two of the 360 columns
      EXPECT_NEAR(d.centre_chainage_m * 1000, 0.5 * (za + zb), spacing / 2 + 1) << "direction " << direction;
      // Without the camera's distance: the length the visible profile gives.
      g.ahead_mm = 0;
      auto vis = map::detect_defects(g, DefectOptions{});
      ASSERT_EQ(vis.defects.size(), 1u);
      EXPECT_EQ(vis.defects[0].shadow_mm, 0);
      sum += err, sum_vis += vis.defects[0].footprint_length_mm - (zb - za), worst = std::max(worst, std::abs(err));
    }
    std::printf("plate 60 x 100 x 13 mm, direction %+d, 8 ring phases: length error mean %+.2f mm, worst %.2f (visible "
                "profile: mean %+.2f)\n", direction, sum / n, worst, sum_vis / n);
    EXPECT_NEAR(sum / n, 0, 2.0) << "direction " << direction;
    EXPECT_GT(sum_vis / n, 4.0) << "direction " << direction << ": the shadow lengthens the visible plate";
  }
}

TEST(Defects, NoisierClockSectorDropsStreaksNotDefectsOrTheirSize) {
  // Stereo at a shallow angle to the image rows reads a sector of the clock noisier than the
  // rest (lab-445: 0.23 mm at 20-45 deg, 0.17 mm overall): against the grid's sigma its noise
  // makes streaks; against the sector's own (noise model "clock") it does not. A real bump in
  // that sector is found either way with the same cells.
  Grid g = make_grid(160, 1000, 5, 0.0);
  std::mt19937 rng(5);
  std::normal_distribution<double> unit(0, 1);
  for (int r = 0; r < g.rows(); ++r)
    for (int c = 0; c < g.rays; ++c) {
      const double clock = g.clock_deg(c);
      g.radius_mm(r, c) += float(unit(rng) * (clock >= 20 && clock < 45 ? 0.3 : 0.1));
    }
  add_cosine(g, 1.4, 32, 60, 60, -2.5);
  DefectOptions global;
  global.noise_model = "global";
  const auto a = map::detect_defects(g, global), b = map::detect_defects(g, DefectOptions{});
  auto bump = [](const map::DefectResult& res) {
    for (const Defect& d : res.defects)
      if (std::abs(d.peak_chainage_m - 1.4) < 0.02 && std::abs(wrap180(d.peak_clock_deg - 32)) < 5) return &d;
    return static_cast<const Defect*>(nullptr);
  };
  std::printf("noisy sector: global sigma %.3f mm, %zu defects; clock model: threshold up to %.2f mm, %zu defects\n",
              a.noise_sigma_mm, a.defects.size(), b.max_threshold_mm, b.defects.size());
  // The global threshold seeds the sector's noise; each streak's peak is then below 5 x the
  // noise around it (the local sigma), and dropped, in either model.
  EXPECT_GT(a.defects.size() + a.below_noise, 1u) << "the global threshold seeds the sector's noise";
  EXPECT_EQ(a.defects.size(), 1u) << "a peak below the local noise is no defect";
  ASSERT_EQ(b.defects.size(), 1u);
  EXPECT_GT(b.max_threshold_mm, 1.2 * b.threshold_mm);
  const Defect *da = bump(a), *db = bump(b);
  ASSERT_TRUE(da && db);
  EXPECT_EQ(da->cells, db->cells);
  EXPECT_DOUBLE_EQ(da->peak_mm, db->peak_mm);
  // (The size fit leaves other defects' cells out: the global model's streaks nearby move it a little.)
  EXPECT_NEAR(da->footprint_mm2, db->footprint_mm2, 0.01 * da->footprint_mm2);
  EXPECT_NEAR(db->footprint_mm2, 3600, 360);
  global.noise_model = "per-ray";
  EXPECT_THROW(map::detect_defects(g, global), UsageError);
}

TEST(Defects, TriangleAndFlatProfilesFootprint) {
  // pipesim's other two profiles (docs/pipesim.md): a prism, triangle along the axis and flat
  // across (1 mm ramps), and a plate; the size fit's family holds both (+13 % for the triangle
  // fitted as a cosine before).
  for (bool triangle : {true, false}) {
    for (unsigned seed = 1; seed <= 3; ++seed) {
      Grid g = make_grid(100, 1000, 5, 0.05, seed);
      const double ch = 1.25 + 0.0013 * seed, clock = 40 + 0.11 * seed, len = 80, wid = 60, h = -4;
      for (int r = 0; r < g.rows(); ++r)
        for (int c = 0; c < g.rays; ++c) {
          const double x = std::abs(g.chainage_m(r) - ch) * 1000, y = std::abs(wrap180(g.clock_deg(c) - clock)) * M_PI / 180 * kR;
          if (x >= len / 2 || y >= wid / 2) continue;
          const double across = std::min(1.0, (wid / 2 - y) / 1.0);
          const double along = triangle ? 1 - x / (len / 2) : std::min(1.0, (len / 2 - x) / 1.0);
          g.radius_mm(r, c) += float(h * along * across);
        }
      update_deviation(g);
      auto res = map::detect_defects(g, DefectOptions{});
      ASSERT_EQ(res.defects.size(), 1u);
      const Defect& d = res.defects[0];
      const double ef = d.footprint_mm2 / (len * wid) - 1;
      std::printf("%s 80 x 60 mm, -4 mm, seed %u: footprint %.1f x %.1f mm (%+.1f %%), peak %+.2f mm\n",
                  triangle ? "triangle" : "plate", seed, d.footprint_length_mm, d.footprint_width_mm, 100 * ef, d.peak_mm);
      EXPECT_LT(std::abs(ef), 0.05) << (triangle ? "triangle" : "plate") << " seed " << seed;
      EXPECT_NEAR(d.peak_mm, h, 0.25);
    }
  }
}

TEST(Defects, RidgeBetweenRingsPeakFromTheFlanksFit) {
  // A prism (pipesim's `triangle`: straight flanks along the axis, flat across with 1 mm ramps)
  // read by rings `spacing` apart, written and loaded as raycast's output is: the grid's top is
  // the chord between the two rings around the apex, up to height x spacing / length low. The
  // size fit's straight flanks meet at the apex (peak_source "model"); a raised cosine and a
  // plate in the same rings keep their measured peak. Ring phases across one spacing.
  struct Case {
    const char* profile;
    double len, wid, h, spacing;
  };
  const Case cases[] = {{"triangle", 110, 110, -15, 16.7},  // lab-445 (0.5 m/s at 30 fps)
                        {"triangle", 70, 50, -4, 6.7},      // 0.2 m/s
                        {"triangle", 70, 50, -4, 4.9},      // defects-445
                        {"cosine", 110, 110, -15, 16.7},
                        {"plate", 60, 100, -13, 16.7}};
  const double z0 = 1150;
  for (const Case& k : cases) {
    const std::string profile = k.profile;
    double worst = 0, worst_measured = 0;
    int n = 0, modelled = 0;
    for (double phase = 0; phase < k.spacing; phase += k.spacing / 6, ++n) {
      test::TempDir t;
      map::SyntheticRings spec;
      spec.rays = 360;
      for (double z = 900 + phase; z <= 1400; z += k.spacing) spec.ring_chainage_m.push_back(z / 1000);
      const double half_deg = k.wid / 2 / kR * 180 / M_PI, ramp_deg = 1.0 / kR * 180 / M_PI;
      spec.radius_mm = [&](double ch_m, double clock) {
        const double x = std::abs(ch_m * 1000 - z0), y = std::abs(wrap180(clock - 225));
        if (x >= k.len / 2 || y >= half_deg) return kR;
        double along, across;
        if (profile == "cosine") {
          along = 0.5 * (1 + std::cos(M_PI * x / (k.len / 2)));
          across = 0.5 * (1 + std::cos(M_PI * y / half_deg));
        } else {
          across = std::min(1.0, (half_deg - y) / ramp_deg);
          along = profile == "triangle" ? 1 - x / (k.len / 2) : std::min(1.0, (k.len / 2 - x) / 1.0);
        }
        return kR + k.h * along * across;
      };
      std::mt19937 rng(unsigned(11 + n));
      std::normal_distribution<double> noise(0, 0.1);
      spec.radius_noise_mm = [&](long, int) { return noise(rng); };
      map::write_synthetic_rings(t.path(), t.file("rings"), spec);
      Grid g = map::load_grid(t.path(), t.file("rings"), map::DefectsToolOptions::fine_grid());
      auto res = map::detect_defects(g, DefectOptions{});
      ASSERT_EQ(res.defects.size(), 1u) << profile << " phase " << phase;
      const Defect& d = res.defects[0];
      const double err = d.peak_mm - k.h, err_measured = d.measured_peak_mm - k.h;
      worst = std::max(worst, std::abs(err)), worst_measured = std::max(worst_measured, std::abs(err_measured));
      std::printf("%s %.0f x %.0f mm, %+.0f mm, rings %.1f mm, phase %.1f: peak %+.2f mm (%s; measured %+.2f, model %+.2f)\n",
                  k.profile, k.len, k.wid, k.h, k.spacing, phase, d.peak_mm, d.peak_source.c_str(), d.measured_peak_mm,
                  d.model_peak_mm);
      if (profile == "triangle") {
        // At 6.7 mm one phase of six has the size fit keep the cosine (the chords look rounded);
        // compared again on the rings' own cells, the straight taper wins there too.
        if (d.peak_source == "model") {
          ++modelled;
          EXPECT_LT(std::abs(err), 0.5) << profile << " rings " << k.spacing << " phase " << phase;
          EXPECT_LT(std::abs(err), std::abs(err_measured)) << profile << " rings " << k.spacing << " phase " << phase;
        }
      } else {
        // Rounded and flat tops keep their measured peak (the cosine's own between-ring error
        // at 16.7 mm, up to 0.6 mm, is the quadric's: not this model's business).
        EXPECT_EQ(d.peak_source, "measured") << profile << " phase " << phase;
        EXPECT_EQ(d.peak_mm, d.measured_peak_mm) << profile << " phase " << phase;
        EXPECT_LT(std::abs(err), profile == "plate" ? 0.5 : 0.8) << profile << " phase " << phase;
      }
    }
    std::printf("%s %.0f x %.0f mm, rings %.1f mm, %d phases: worst peak error %.2f mm (measured %.2f), model used %d\n",
                k.profile, k.len, k.wid, k.spacing, n, worst, worst_measured, modelled);
    if (profile == "triangle") EXPECT_EQ(modelled, n) << "rings " << k.spacing;
  }
}

}}  // namespace PIPESCAN_TEST_UNIT
