// The report's engineering figures (report/engineering.hpp) on hand-made rings: the F3080
// resampling, the per-metre table's bins, extremes and grades, the rings left out, the picks of
// the cross-sections and the SVG cross-section.
#include <gtest/gtest.h>

#include <cmath>

#include "pipescan/report/engineering.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan::report;

namespace {
SectionRow ring(long frame, double chainage_m, double d_min, double d_max, double ovality_pct, double area_change_pct) {
  SectionRow s;
  s.frame = frame;
  s.chainage_m = chainage_m;
  s.d_min_mm = d_min;
  s.d_max_mm = d_max;
  s.d_mean_mm = (d_min + d_max) / 2;
  s.d_x_mm = d_max;
  s.d_y_mm = d_min;
  s.ovality_pct = ovality_pct;
  s.area_change_pct = area_change_pct;
  return s;
}
}  // namespace

TEST(ReportEngineering, ResampleRingInterpolatesAndLeavesGapsBlank) {
  RingProfile p;
  for (int j = 0; j < 360; ++j) {
    p.clock_deg.push_back(j);
    p.radius_mm.push_back(200 + j * 0.01);
  }
  p.radius_mm[100] = NAN;
  const std::vector<double> v = resample_ring(p, kF3080Measurements);
  ASSERT_EQ(v.size(), 1080u);
  EXPECT_DOUBLE_EQ(v[0], 200);
  EXPECT_NEAR(v[1], 200 + 0.01 / 3, 1e-9);     // 1/3 deg between rays 0 and 1
  EXPECT_NEAR(v[1079], 203.59 + (200 - 203.59) * (2.0 / 3), 1e-9);  // across the seam: 359 2/3 deg
  EXPECT_TRUE(std::isnan(v[299]));              // 99 2/3 deg: ray 100 invalid
  EXPECT_TRUE(std::isnan(v[300]));
  EXPECT_TRUE(std::isnan(v[301]));
  EXPECT_FALSE(std::isnan(v[297]));
  EXPECT_FALSE(std::isnan(v[303]));
  RingProfile few;
  few.clock_deg = {0, 90};
  few.radius_mm = {200, 200};
  for (double r : resample_ring(few, 12)) EXPECT_TRUE(std::isnan(r)) << "fewer than 3 valid rays";
}

TEST(ReportEngineering, PerMetreBinsExtremesAndGrades) {
  SectionData d;
  d.source = "ovality.csv";
  d.rows = {ring(0, 0.2, 440, 450, 1.0, -0.5), ring(1, 0.7, 430, 452, 3.0, -2.0),  // bin 0-1
            ring(2, 1.4, 444, 446, 0.2, 0.1),                                       // bin 1-2
            ring(3, 2.5, 400, 480, 9.0, -9.0)};                                     // bin 2-3, left out
  d.rows[3].unreliable = true;
  DefectRow def;
  def.id = 7;
  def.chainage_start_m = 1.95;
  def.chainage_end_m = 2.05;  // overlaps bins 1-2 and 2-3
  def.height_mm = 12;
  EngineeringLimits lim;  // 5 %, 10 mm, 5 %, 10 mm
  const std::vector<MetreRow> t = per_metre_table(d, {def}, 445, lim, 1.0);
  ASSERT_EQ(t.size(), 3u);
  EXPECT_DOUBLE_EQ(t[0].from_m, 0);
  EXPECT_EQ(t[0].rings, 2);
  EXPECT_DOUBLE_EQ(t[0].ovality_max_pct, 3.0);
  EXPECT_DOUBLE_EQ(t[0].capacity_loss_max_pct, 2.0);
  EXPECT_DOUBLE_EQ(t[0].diameter_deviation_mm, -15.0);  // 430 - 445: the furthest from DN, signed
  EXPECT_DOUBLE_EQ(t[0].min_bore_mm, 430);
  EXPECT_DOUBLE_EQ(t[0].d_x_mean_mm, 451);
  EXPECT_EQ(t[0].ovality, Grade::Pass);
  EXPECT_EQ(t[0].diameter, Grade::Fail);
  EXPECT_EQ(t[0].capacity, Grade::Pass);
  EXPECT_EQ(t[0].overall, Grade::Fail);
  EXPECT_EQ(t[1].overall, Grade::Fail) << "the 12 mm defect against 10 mm";
  EXPECT_EQ(t[1].defect_ids, std::vector<int>{7});
  EXPECT_EQ(t[2].rings, 0);
  EXPECT_EQ(t[2].rings_left_out, 1);
  EXPECT_EQ(t[2].ovality, Grade::NotMeasured);
  EXPECT_EQ(t[2].overall, Grade::Fail) << "its defect still fails it";
  // At the limit passes, above fails.
  lim.defect_height_mm = 12;
  lim.diameter_deviation_mm = 15;
  const std::vector<MetreRow> u = per_metre_table(d, {def}, 445, lim, 1.0);
  EXPECT_EQ(u[0].diameter, Grade::Pass);
  EXPECT_EQ(u[1].overall, Grade::Pass);
  EXPECT_EQ(u[2].overall, Grade::NotMeasured);
  EXPECT_TRUE(per_metre_table(SectionData{}, {def}, 445, lim, 1.0).empty());
}

TEST(ReportEngineering, PicksSectionsAtMajorDefectsAndTheMedianRing) {
  SectionData d;
  for (int i = 0; i < 5; ++i) d.rows.push_back(ring(10 + i, 1.0 + 0.1 * i, 440 + i, 446 + i, 1, 0));
  d.rows[2].unreliable = true;
  DefectRow minor, severe, moderate;
  minor.id = 1, minor.severity = "minor", minor.peak_chainage_m = 1.0;
  severe.id = 2, severe.severity = "severe", severe.peak_chainage_m = 1.31;
  moderate.id = 3, moderate.severity = "moderate", moderate.peak_chainage_m = 1.08;
  const SectionPick p = pick_sections(d, {minor, moderate, severe}, 6);
  ASSERT_EQ(p.defect_frames.size(), 2u);
  EXPECT_EQ(p.defect_frames[0], 13);  // severe first, the ring nearest its peak
  EXPECT_EQ(p.defect_frames[1], 11);
  EXPECT_EQ(p.reference_frame, 13);   // median d_mean of the reliable rings 10, 11, 13, 14
  EXPECT_EQ(pick_sections(d, {minor, moderate, severe}, 1).defect_frames.size(), 1u);

  RingProfile prof;
  prof.frame = 13;
  for (int j = 0; j < 36; ++j) prof.clock_deg.push_back(10 * j), prof.radius_mm.push_back(j == 9 ? NAN : 220);
  const std::vector<CrossSection> cs = cross_sections(p, {prof}, 445, 5);
  ASSERT_EQ(cs.size(), 2u);  // the severe defect's and the reference (frame 11 has no profile)
  EXPECT_EQ(cs[0].purpose, "defect");
  EXPECT_EQ(cs[1].purpose, "reference");
  EXPECT_NEAR(cs[0].mean_offset_mm, -2.5, 1e-9);
  EXPECT_NEAR(cs[0].valid_pct, 100.0 * 35 / 36, 1e-9);
  EXPECT_DOUBLE_EQ(cs[0].drawn_radius_mm(220), 222.5 - 12.5);
  const std::string svg = svg_cross_section(cs[0], 320);
  EXPECT_EQ(svg.rfind("<svg class=\"plot\"", 0), 0u);
  EXPECT_NE(svg.find("<polyline"), std::string::npos) << "a gap breaks the profile into a polyline";
  EXPECT_NE(svg.find("stroke-dasharray"), std::string::npos);  // the nominal circle
  EXPECT_EQ(svg, svg_cross_section(cs[0], 320));
}

}}  // namespace PIPESCAN_TEST_UNIT
