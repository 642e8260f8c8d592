// The viewer's stages (view/view_data.hpp): ray binning, bin clocks, which frames are embedded,
// the colour range, and the page's no-network head and script-safe data block.
#include <gtest/gtest.h>

#include <cmath>

#include "pipescan/view/view_data.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using namespace pipescan::view;

TEST(ViewerData, BinRingMeansValidRaysAndMarksEmptyBins) {
  // 8 rays into 4 bins: rays 2 and 3 invalid (NaN radius, zero confidence) leave bin 1 empty.
  const std::vector<double> radius = {101, 103, NAN, 100, 100, 100, 99, 97};
  const std::vector<double> conf = {1, 1, 1, 0, 1, 1, 1, 1};
  const std::vector<int16_t> b = bin_ring(radius, conf, 100, 4);
  ASSERT_EQ(b.size(), 4u);
  EXPECT_EQ(b[0], 200);  // +2.00 mm in 0.01 mm steps
  EXPECT_EQ(b[1], kNoRay);
  EXPECT_EQ(b[2], 0);
  EXPECT_EQ(b[3], -200);
  // A deviation beyond the int16 range is clamped, never wrapped or taken for kNoRay.
  EXPECT_EQ(bin_ring({-1000}, {1}, 0, 1)[0], INT16_MIN + 1);
}

TEST(ViewerData, BinClocksAreTheMeanClockOfTheirRays) {
  const std::vector<float> c = bin_clocks(1000, 360);
  ASSERT_EQ(c.size(), 360u);
  // Bin 0 holds rays 0, 1, 2 (0, 0.36, 0.72 deg).
  EXPECT_NEAR(c[0], 0.36, 1e-4);
  for (size_t i = 1; i < c.size(); ++i) EXPECT_GT(c[i], c[i - 1]);
  EXPECT_LT(c.back(), 360);
  const std::vector<float> same = bin_clocks(360, 360);
  EXPECT_FLOAT_EQ(same[90], 90);
}

TEST(ViewerData, StillRingsAtTheSpacingPlusTheDefects) {
  RingTable t;
  for (int i = 0; i <= 100; ++i) t.chainage_m.push_back(0.01 * i), t.frame.push_back(i);
  const std::vector<size_t> every = pick_still_rings(t, 0, {});
  EXPECT_EQ(every.size(), 101u);
  const std::vector<size_t> p = pick_still_rings(t, 0.25, {0.333, 0.335, 5.0});
  // 0, 0.25, 0.50, 0.75, 1.00 (floating steps may pick the next ring), the ring nearest 0.333
  // (0.33) and 0.335 (0.33: ties go to the lower), the last ring for 5.0; sorted, unique.
  ASSERT_GE(p.size(), 6u);
  EXPECT_EQ(p.front(), 0u);
  EXPECT_TRUE(std::is_sorted(p.begin(), p.end()));
  EXPECT_NE(std::find(p.begin(), p.end(), 33u), p.end());
  EXPECT_EQ(std::count(p.begin(), p.end(), 33u), 1);
  EXPECT_EQ(p.back(), 100u);
  for (size_t i = 1; i < p.size(); ++i) EXPECT_NE(p[i], p[i - 1]);
}

TEST(ViewerData, ColourRangeIsThe99thPercentile) {
  Profiles p;
  p.rays = 1;
  for (int i = 0; i < 3000; ++i) p.deviation.push_back(int16_t(i % 600 == 0 ? 2000 : 100));  // 0.5 % of the cells sampled at 20 mm
  p.deviation.push_back(kNoRay);
  EXPECT_DOUBLE_EQ(colour_range_mm(p), 1.0);
  for (auto& d : p.deviation)
    if (d != kNoRay) d = 350;
  EXPECT_DOUBLE_EQ(colour_range_mm(p), 3.5);
}

TEST(ViewerPage, NoNetworkPolicyAndScriptSafeData) {
  ScanData s;
  s.meta.pipe_id = "</script><script>alert(1)</script>";
  s.meta.nominal_diameter_mm = 445;
  s.rings.frame = {1, 2};
  s.rings.chainage_m = {1.0, 1.01};
  for (auto* v : {&s.rings.t_s, &s.rings.fit_radius_mm, &s.rings.centre_x_mm, &s.rings.centre_y_mm, &s.rings.d_min_mm,
                  &s.rings.d_max_mm, &s.rings.ovality_pct, &s.rings.ahead_mm, &s.rings.roll_deg, &s.rings.chainage_std_m})
    *v = {0.0, 0.0};
  s.profiles.rays = 4;
  s.profiles.clock_deg = bin_clocks(4, 4);
  s.profiles.deviation.assign(8, 0);
  const Page p = build_page(s, Trajectory{}, nlohmann::json{{"defects", nlohmann::json::array()}}, Stills{}, CompareData{},
                            "var THREE={};");
  EXPECT_NE(p.html.find("default-src 'none'"), std::string::npos);
  const size_t data = p.html.find("id=\"pipescan-data\">");
  ASSERT_NE(data, std::string::npos);
  const size_t end = p.html.find("</script>", data);
  const std::string block = p.html.substr(data, end - data);
  EXPECT_EQ(block.find('<', 1), std::string::npos);  // after the tag's own '>'
  EXPECT_NE(block.find("\\u003c/script>\\u003cscript>alert(1)\\u003c/script>"), std::string::npos);
  EXPECT_EQ(p.html.find("<script>alert(1)"), std::string::npos);
  EXPECT_EQ(p.sizes["total"].get<size_t>(), p.html.size());
}

}}  // namespace PIPESCAN_TEST_UNIT
