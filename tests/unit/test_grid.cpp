// map::load_grid on synthetic raycast output (map::write_synthetic_rings): where a known bump
// lands, the deviation references, confidence-weighted means of a chainage seen twice,
// interpolation and gaps, a reversed tilted run, the rows streamed (stream_grid, GridRowFile),
// and the malformed inputs it must refuse.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <regex>

#include "pipescan/core/error.hpp"
#include "pipescan/map/grid.hpp"
#include "pipescan/map/heatmap.hpp"
#include "pipescan/map/synthetic.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using pipescan::test::read_file;
using pipescan::test::TempDir;
using pipescan::test::write_file;

namespace {

std::vector<double> ramp(double from, double to, double step_m) {
  std::vector<double> v;
  for (int i = 0; from + i * step_m <= to + 1e-9; ++i) v.push_back(from + i * step_m);
  return v;
}

// A rectangular inward bump: `height` mm at chainage [c0, c1] m and clock [k0, k1] deg.
std::function<double(double, double)> bump(double c0, double c1, double k0, double k1, double height,
                                           double base = 222.5) {
  return [=](double ch, double clock) { return ch >= c0 && ch <= c1 && clock >= k0 && clock <= k1 ? base - height : base; };
}

map::Grid load(const TempDir& t, const map::GridOptions& o = {}) {
  return map::load_grid(t.path(), t.file("rings"), o);
}

using test::data_error;

// Replaces line `line` (1-based) of a file.
void replace_line(const std::string& path, int line, const std::string& text) {
  std::string s = read_file(path), out;
  size_t pos = 0;
  for (int i = 1; pos < s.size(); ++i) {
    size_t e = s.find('\n', pos);
    std::string l = s.substr(pos, e - pos);
    out += (i == line ? text : l) + "\n";
    pos = e + 1;
  }
  write_file(path, out);
}

}  // namespace

TEST(HeatmapGrid, BumpLandsAtItsRowColumnAndHeight) {
  TempDir t;
  map::SyntheticRings s;
  s.rays = 360;
  s.ring_chainage_m = ramp(1.0, 2.0, 0.005);
  s.radius_mm = bump(1.4975, 1.5125, 89.5, 92.5, 10.0);  // rows 1.500 .. 1.510 m, columns 90 .. 92
  s.pipe_id = "P-7";
  s.stage = "pre";
  s.date = "2026-04-05";
  map::write_synthetic_rings(t.path(), t.file("rings"), s);
  const map::Grid g = load(t);
  EXPECT_EQ(g.rays, 360);
  EXPECT_EQ(g.rows(), 201);
  EXPECT_NEAR(g.chainage0_m, 1.0, 1e-9);
  EXPECT_DOUBLE_EQ(g.step_mm, 5);
  EXPECT_EQ(g.pipe_id, "P-7");
  EXPECT_EQ(g.stage, "pre");
  EXPECT_EQ(g.date, "2026-04-05");
  EXPECT_DOUBLE_EQ(g.nominal_radius_mm, 222.5);
  EXPECT_NEAR(g.reference_radius_mm, 222.5, 1e-9);
  EXPECT_EQ(g.rings, 201);
  EXPECT_EQ(g.cells_measured, 201 * 360);
  EXPECT_EQ(g.cells_interpolated, 0);
  for (int i = 0; i < g.rows(); ++i)
    for (int j = 0; j < g.rays; ++j) {
      const bool in = i >= 100 && i <= 102 && j >= 90 && j <= 92;
      ASSERT_NEAR(g.deviation_mm(i, j), in ? -10.0 : 0.0, 1e-4) << i << " " << j;
      ASSERT_NEAR(g.radius_mm(i, j), in ? 212.5 : 222.5, 1e-4) << i << " " << j;
      ASSERT_FLOAT_EQ(g.confidence(i, j), 1.0f);
    }
  EXPECT_NEAR(g.chainage_m(100), 1.5, 1e-9);
  EXPECT_NEAR(g.clock_deg(90), 90, 1e-9);
  EXPECT_EQ(g.rgb(100, 90), cv::Vec3b(100, 110, 120));
}

TEST(HeatmapGrid, RowsAlignToWholeStepsAndRaysBinToTheNearestRow) {
  TempDir t;
  map::SyntheticRings s;
  s.rays = 8;
  s.ring_chainage_m = {0.1234, 0.1261, 0.1302};  // rows 0.1225, 0.1250, (0.1275 interpolated), 0.1300
  s.radius_mm = [](double ch, double) { return ch < 0.125 ? 220.0 : ch < 0.128 ? 224.0 : 230.0; };
  map::write_synthetic_rings(t.path(), t.file("rings"), s);
  map::GridOptions o;
  o.step_mm = 2.5;
  o.reference = "nominal";
  const map::Grid g = load(t, o);
  ASSERT_EQ(g.rows(), 4);
  EXPECT_NEAR(g.chainage0_m, 0.1225, 1e-12);  // 0.1234 rounds to the 0.1225 row
  EXPECT_NEAR(g.radius_mm(0, 3), 220, 1e-4);
  EXPECT_NEAR(g.radius_mm(1, 3), 224, 1e-4);
  EXPECT_NEAR(g.radius_mm(2, 3), 227, 1e-4);
  EXPECT_NEAR(g.radius_mm(3, 3), 230, 1e-4);
  EXPECT_NEAR(g.deviation_mm(3, 3), 230 - 222.5, 1e-4);
  EXPECT_EQ(g.cells_interpolated, 8);
}

TEST(HeatmapGrid, DeviationReferences) {
  TempDir t;
  map::SyntheticRings s;
  s.rays = 100;
  s.nominal_diameter_mm = 450;
  s.ring_chainage_m = ramp(0, 0.1, 0.005);
  // Ring k has radius 220 + 0.1 k with a 3 mm inward dent at clock 180: the median fit radius
  // is that of ring 10 (221.0).
  s.radius_mm = [](double ch, double clock) {
    const double r = 220 + 0.1 * std::round(ch / 0.005);
    return std::abs(clock - 180) < 1 ? r - 3 : r;
  };
  map::write_synthetic_rings(t.path(), t.file("rings"), s);
  map::GridOptions o;
  const map::Grid ring = load(t, o);
  EXPECT_NEAR(ring.reference_radius_mm, 221.0, 1e-6);
  EXPECT_NEAR(ring.deviation_mm(4, 50), -3, 1e-4);
  EXPECT_NEAR(ring.deviation_mm(4, 10), 0, 1e-4);
  o.reference = "nominal";
  const map::Grid nom = load(t, o);
  EXPECT_NEAR(nom.deviation_mm(4, 10), 220.4 - 225, 1e-4);
  EXPECT_NEAR(nom.deviation_mm(4, 50), 217.4 - 225, 1e-4);
  o.reference = "median";
  const map::Grid med = load(t, o);
  EXPECT_NEAR(med.deviation_mm(4, 10), 220.4 - 221.0, 1e-4);
  EXPECT_NEAR(med.deviation_mm(20, 10), 222.0 - 221.0, 1e-4);
  o.reference = "circle";
  EXPECT_THROW(load(t, o), UsageError);
}

TEST(HeatmapGrid, ChainageSeenTwiceIsTheConfidenceWeightedMean) {
  TempDir t;
  map::SyntheticRings s;
  s.rays = 10;
  // Forward to 1.02 m, back to 1.0 m (a reversing robot): rows 1.000 .. 1.020 seen twice.
  s.ring_chainage_m = {1.000, 1.005, 1.010, 1.015, 1.020, 1.0151, 1.0101, 1.0051, 1.0001};
  s.radius_mm = [](double, double) { return 222.5; };
  std::vector<double> radius = {220, 220, 220, 220, 221, 223, 223, 223, 223};
  s.radius_mm = nullptr;
  map::write_synthetic_rings(t.path(), t.file("rings"), s);
  // Rewrite the radii per ring: ring k has radius radius[k], confidence 1 forward, 0.5 back.
  std::string prof = "frame,ray,clock_deg,radius_mm,deviation_mm,confidence,axial_mm,red,green,blue\n";
  for (int k = 0; k < 9; ++k)
    for (int j = 0; j < 10; ++j)
      prof += std::to_string(k) + "," + std::to_string(j) + "," + std::to_string(36 * j) + ".000," +
              std::to_string(int(radius[size_t(k)])) + ".000,0.000," + (k < 5 ? "1.000" : "0.500") + ",0.00," +
              (k < 5 ? "200,0,0" : "0,0,100") + "\n";
  write_file(t.file("rings/profiles.csv"), prof);
  map::GridOptions o;
  o.reference = "nominal";
  const map::Grid g = load(t, o);
  ASSERT_EQ(g.rows(), 5);
  EXPECT_NEAR(g.radius_mm(1, 0), (220 * 1.0 + 223 * 0.5) / 1.5, 1e-4);  // 221
  EXPECT_NEAR(g.deviation_mm(1, 0), 221 - 222.5, 1e-4);
  EXPECT_NEAR(g.confidence(1, 0), 0.75, 1e-6);  // mean confidence of the two rays
  EXPECT_EQ(g.rgb(1, 0), cv::Vec3b(133, 0, 33));  // (200, 0, 0) and (0, 0, 100), weights 2:1
  EXPECT_NEAR(g.radius_mm(4, 0), 221, 1e-4);  // seen once
  EXPECT_NEAR(g.confidence(4, 0), 1, 1e-6);
}

TEST(HeatmapGrid, InterpolatesAcrossShortGapsAndLeavesLongOnesUnmeasured) {
  TempDir t;
  map::SyntheticRings s;
  s.rays = 12;
  // Rings at 1.000, 1.040 (40 mm apart) and 1.100 (60 mm on).
  s.ring_chainage_m = {1.000, 1.040, 1.100};
  s.radius_mm = [](double ch, double) { return ch < 1.02 ? 220.0 : ch < 1.07 ? 224.0 : 226.0; };
  s.confidence = [](long ring, int) { return ring == 0 ? 1.0 : 0.6; };
  s.valid = [](long ring, int ray) { return !(ring == 1 && ray == 5); };  // a hole in the middle ring
  s.rgb = [](double ch, double, unsigned char c[3]) { c[0] = ch < 1.02 ? 0 : 200; c[1] = 0; c[2] = 0; };
  map::write_synthetic_rings(t.path(), t.file("rings"), s);
  map::GridOptions o;
  o.reference = "nominal";
  o.max_gap_mm = 50;
  const map::Grid g = load(t, o);
  ASSERT_EQ(g.rows(), 21);
  // Row 2 (1.010 m): a quarter of the way from 220 to 224.
  EXPECT_NEAR(g.radius_mm(2, 0), 221, 1e-4);
  EXPECT_NEAR(g.deviation_mm(2, 0), 221 - 222.5, 1e-4);
  EXPECT_NEAR(g.confidence(2, 0), 0.6, 1e-6);  // the lower of its two ends (1 and 0.6)
  EXPECT_EQ(g.rgb(2, 0), cv::Vec3b(50, 0, 0));
  EXPECT_TRUE(g.measured(2, 0));
  // Between 1.040 and 1.100: 60 mm > 50 mm, unmeasured: NaN, confidence 0, grey.
  for (int i = 9; i <= 19; ++i) {
    EXPECT_TRUE(std::isnan(g.radius_mm(i, 0))) << i;
    EXPECT_TRUE(std::isnan(g.deviation_mm(i, 0))) << i;
    EXPECT_EQ(g.confidence(i, 0), 0.f) << i;
    EXPECT_EQ(g.rgb(i, 0), cv::Vec3b(128, 128, 128)) << i;
    EXPECT_FALSE(g.measured(i, 0));
  }
  // Column 5 lacks the middle ring: 1.000 to 1.100 is 100 mm, too far: unmeasured.
  EXPECT_TRUE(std::isnan(g.radius_mm(8, 5)));
  EXPECT_TRUE(std::isnan(g.radius_mm(2, 5)));
  EXPECT_EQ(g.cells_measured, 3 * 12 - 1);
  EXPECT_EQ(g.cells_interpolated, 7 * 11);
  // A wider gap bridges column 5 as well (and 1.040 .. 1.100).
  o.max_gap_mm = 100;
  const map::Grid w = load(t, o);
  EXPECT_NEAR(w.radius_mm(8, 5), 220 + 0.4 * 6, 1e-4);
  EXPECT_NEAR(w.radius_mm(14, 0), 225, 1e-4);
  // No interpolation at all.
  o.max_gap_mm = 0;
  const map::Grid z = load(t, o);
  EXPECT_TRUE(std::isnan(z.radius_mm(2, 0)));
  EXPECT_EQ(z.cells_interpolated, 0);
}

TEST(HeatmapGrid, TiltedRingsInBothDirectionsPutTheBumpAtItsChainage) {
  for (int dir : {+1, -1}) {
    TempDir t;
    map::SyntheticRings s;
    s.rays = 72;
    s.direction = dir;
    s.ring_chainage_m = dir > 0 ? ramp(2.0, 3.0, 0.004) : std::vector<double>();
    if (dir < 0)
      for (double c : ramp(2.0, 3.0, 0.004)) s.ring_chainage_m.insert(s.ring_chainage_m.begin(), c);
    // Tilted ring: the crown ray sits 30 mm ahead of the ring centre (in travel direction),
    // the invert 30 mm behind.
    s.axial_mm = [](long, double clock) { return 30 * std::cos(clock * M_PI / 180); };
    s.radius_mm = bump(2.4975, 2.5025, -1, 1, 8.0);  // at the crown, chainage 2.500 m
    map::write_synthetic_rings(t.path(), t.file("rings"), s);
    const map::Grid g = load(t);
    EXPECT_EQ(g.direction, dir);
    // Row of 2.500 m, column 0.
    const int row = int(std::lround((2.5 - g.chainage0_m) * 200));
    EXPECT_NEAR(g.chainage_m(row), 2.5, 1e-9);
    EXPECT_NEAR(g.deviation_mm(row, 0), -8, 1e-3) << dir;
    EXPECT_NEAR(g.deviation_mm(row - 2, 0), 0, 1e-3) << dir;
    EXPECT_NEAR(g.deviation_mm(row + 2, 0), 0, 1e-3) << dir;
    // The crown rays reach 30 mm beyond the rings' chainage range, the invert rays 30 mm short.
    EXPECT_NEAR(g.chainage0_m, 1.970, 1e-9) << dir;
    EXPECT_NEAR(g.chainage_m(g.rows() - 1), 3.030, 1e-9) << dir;
    // At 1.970 m only the crown's neighbours (dir -1) or the invert's (dir +1) are measured.
    EXPECT_TRUE(g.measured(0, dir > 0 ? 36 : 0)) << dir;
    EXPECT_FALSE(g.measured(0, dir > 0 ? 0 : 36)) << dir;
  }
}

TEST(HeatmapGrid, MalformedInputIsRefusedWithFileAndLine) {
  TempDir t;
  map::SyntheticRings s;
  s.rays = 4;
  s.ring_chainage_m = {1.0, 1.005, 1.010};
  map::write_synthetic_rings(t.path(), t.file("rings"), s);
  const std::string prof = t.file("rings/profiles.csv"), rings = t.file("rings/rings.csv");
  const std::string good_prof = read_file(prof), good_rings = read_file(rings);
  auto expect = [&](const std::string& pattern) {
    const std::string m = data_error([&] { load(t); });
    EXPECT_TRUE(std::regex_search(m, std::regex(pattern))) << "message: " << m << "\nexpected: " << pattern;
    write_file(prof, good_prof);
    write_file(rings, good_rings);
  };
  ASSERT_NO_THROW(load(t));
  replace_line(prof, 3, "0,1,90.000,abc,0.000,1.000,0.00,1,2,3");
  expect("profiles.csv:3:radius_mm: expected a number, got 'abc'");
  replace_line(prof, 4, "0,3,180.000,222.500,0.000,1.000,0.00,1,2,3");
  expect("profiles.csv:4:ray: rays 0, 1, 2, ... in order within frame 0: expected 2, got 3");
  replace_line(prof, 10, "0,0,0.000,222.500,0.000,1.000,0.00,1,2,3");  // lines 2-5 ring 0, 6-9 ring 1, 10-13 ring 2
  expect("profiles.csv:10:frame: rows grouped by increasing frame, got 0 after 1");
  replace_line(prof, 10, "9,0,0.000,222.500,0.000,1.000,0.00,1,2,3");
  expect("profiles.csv:10:frame: a frame listed in .*rings.csv, got 9");
  replace_line(prof, 7, "1,1,91.000,222.500,0.000,1.000,0.00,1,2,3");
  expect("profiles.csv:7:clock_deg: clock_deg 360 ray / 4 = 90.000, got 91");
  replace_line(prof, 3, "0,1,91.000,222.500,0.000,1.000,0.00,1,2,3");
  expect("profiles.csv:3:clock_deg: 360 ray / 4 = 90.000 \\(ray 1 of 4\\), got 91");
  replace_line(prof, 3, "0,1,90.000,,0.000,0.000,,128,128,128");
  expect("profiles.csv:3:deviation_mm: an empty deviation_mm for an invalid ray");
  replace_line(prof, 3, "0,1,90.000,222.5,,1.000,0.00,1,2,3");
  expect("profiles.csv:3:deviation_mm: a deviation_mm beside radius_mm");
  replace_line(prof, 3, "0,1,90.000,222.5,0.0,1.500,0.00,1,2,3");
  expect("profiles.csv:3:confidence: a confidence in \\[0, 1\\], got 1.5");
  replace_line(prof, 3, "0,1,90.000,222.5,0.0,1.000,600.00,1,2,3");
  expect("profiles.csv:3:axial_mm: an axial offset within 2 ring radii \\(445.0 mm\\), got 600");
  replace_line(prof, 3, "0,1,90.000,222.5,0.0,1.000,0.00,1,2,300");
  expect("profiles.csv:3:blue: a colour 0..255, got 300");
  replace_line(prof, 3, "0,1,90.000,222.5,0.0");
  expect("profiles.csv:3: .*");
  replace_line(prof, 1, "frame,ray,clock,radius_mm,deviation_mm,confidence,axial_mm");
  expect("profiles.csv");
  // Ring 1 with 3 rays: the line of its last ray is named.
  {
    std::string s2 = good_prof;
    size_t a = s2.find("\n1,3,");
    size_t b = s2.find('\n', a + 1);
    s2.erase(a, b - a);
    write_file(prof, s2);
    expect("profiles.csv:8: frame 1: 4 rays \\(as the first ring\\), got 3");
  }
  replace_line(rings, 3, "1,0.0333,0.005,1.005,0,0,222.5,445,445,0,0,4,0,0,300,445,-1");
  expect("rings.csv:3:fit_radius_mm: a fit radius > 0");
  replace_line(rings, 3, "0,0.0333,0.005,1.005,0,0,222.5,445,445,0,0,4,0,0,300,445,222.5");
  expect("rings.csv:3:frame: frames strictly increasing, got 0 after 0");
  replace_line(rings, 3, "1,0.0333,0.005,nan,0,0,222.5,445,445,0,0,4,0,0,300,445,222.5");
  expect("rings.csv:3:chainage_m: expected a finite number");
  write_file(prof, "frame,ray,clock_deg,radius_mm,deviation_mm,confidence,axial_mm\n");
  expect("profiles.csv: at least one ring of rays");
  // Every ray invalid.
  {
    std::string p2 = "frame,ray,clock_deg,radius_mm,deviation_mm,confidence,axial_mm,red,green,blue\n";
    for (int j = 0; j < 4; ++j) p2 += "0," + std::to_string(j) + "," + std::to_string(90 * j) + ".000,,,0.000,,128,128,128\n";
    write_file(prof, p2);
    expect("profiles.csv: at least one valid ray");
  }
  write_file(t.file("deployment.yml"), "%YAML:1.0\n---\npipe_id: \"\"\n");
  EXPECT_NE(data_error([&] { load(t); }).find("deployment.yml"), std::string::npos);
}

TEST(HeatmapGrid, ProfilesWithoutColourColumnsAreGrey) {
  TempDir t;
  map::SyntheticRings s;
  s.rays = 4;
  s.ring_chainage_m = {1.0};
  map::write_synthetic_rings(t.path(), t.file("rings"), s);
  write_file(t.file("rings/profiles.csv"),
             "frame,ray,clock_deg,radius_mm,deviation_mm,confidence,axial_mm\n"
             "0,0,0.000,222.5,0.5,1.000,0.00\n0,1,90.000,222.5,0.5,1.000,0.00\n"
             "0,2,180.000,222.5,0.5,1.000,0.00\n0,3,270.000,222.5,0.5,1.000,0.00\n");
  const map::Grid g = load(t);
  ASSERT_EQ(g.rows(), 1);
  EXPECT_EQ(g.rgb(0, 2), cv::Vec3b(128, 128, 128));
  EXPECT_NEAR(g.deviation_mm(0, 2), 0.5, 1e-6);
}

TEST(HeatmapGrid, RingCallbackSeesEveryRingOnceWithItsRaysAndTheRingSpacing) {
  TempDir t;
  map::SyntheticRings s;
  s.rays = 50;
  s.ring_chainage_m = {1.0, 1.0, 1.004, 1.008, 1.012, 1.016};  // a stop, then rings 4 mm apart
  s.valid = [](long ring, int ray) { return !(ring == 2 && ray == 7); };
  s.confidence = [](long ring, int ray) { return ring == 3 && ray == 9 ? 0.2 : 1.0; };
  map::write_synthetic_rings(t.path(), t.file("rings"), s);
  std::vector<long> frames;
  std::vector<double> chainages;
  long nan_rays = 0, low_conf = 0;
  const map::Grid g = map::load_grid(t.path(), t.file("rings"), {},
                                     [&](long frame, double ch, const std::vector<double>& r, const std::vector<double>& c) {
                                       frames.push_back(frame);
                                       chainages.push_back(ch);
                                       ASSERT_EQ(r.size(), 50u);
                                       ASSERT_EQ(c.size(), 50u);
                                       for (size_t i = 0; i < r.size(); ++i) {
                                         if (std::isnan(r[i])) ++nan_rays;
                                         else EXPECT_NEAR(r[i], 222.5, 1e-3);
                                         if (c[i] < 0.5) ++low_conf;
                                       }
                                     });
  EXPECT_EQ(frames.size(), 6u);
  EXPECT_TRUE(std::is_sorted(frames.begin(), frames.end()));
  EXPECT_NEAR(chainages[2], 1.004, 1e-6);
  EXPECT_EQ(nan_rays, 1);
  EXPECT_GE(low_conf, 2);  // the invalid ray (confidence 0) and the 0.2 one
  EXPECT_NEAR(g.ring_spacing_mm, 4, 1e-3);  // the stop's zero step left out
  // Same grid with or without the callback.
  const map::Grid h = load(t);
  EXPECT_EQ(cv::norm(g.radius_mm, h.radius_mm, cv::NORM_INF), 0);
}

namespace {
// Records where each row arrives: in which order, and how many rings had been read by then.
struct RecordingSink : map::GridRowSink {
  const long* rings_read = nullptr;
  long rows = 0, max_in_flight = 0;
  std::vector<long> order, rings_at;
  void begin(const map::Grid&, long n) override { rows = n; }
  void row(long r, const map::GridRow&) override {
    order.push_back(r);
    rings_at.push_back(*rings_read);
  }
};
}  // namespace

// stream_grid hands each row on once no ring still to be read reaches it: on a 3 m run the rows
// arrive while the rings are being read (the first long before the last ring), each once, in
// chainage order (decreasing for a run of decreasing chainage), and a GridRowFile read back
// holds load_grid's cells exactly.
TEST(HeatmapGrid, StreamedRowsArriveWhileReadingInOrderAndMatchLoadGrid) {
  for (int dir : {+1, -1}) {
    TempDir t;
    map::SyntheticRings s;
    s.rays = 90;
    s.direction = dir;
    // A 24 mm gap between rings at 3.0 m: interpolated across.
    for (double c : ramp(1.0, 4.0, 0.004))
      if (c < 3.0 || c > 3.02) s.ring_chainage_m.insert(dir > 0 ? s.ring_chainage_m.end() : s.ring_chainage_m.begin(), c);
    s.axial_mm = [](long, double clock) { return 20 * std::cos(clock * M_PI / 180); };
    s.radius_mm = bump(2.0, 2.2, 40, 80, 6.0);
    // Rays 10-14 missing in rings 300-305 (a shadow): occluded, not filled.
    s.valid = [](long ring, int ray) { return !(ring >= 300 && ring <= 305 && ray >= 10 && ray < 15); };
    const long n_rings = map::write_synthetic_rings(t.path(), t.file("rings"), s);
    long rings_read = 0;
    RecordingSink sink;
    sink.rings_read = &rings_read;
    const map::StreamedGrid sg = map::stream_grid(t.path(), t.file("rings"), {}, sink,
                                                  [&](long, double, const std::vector<double>&, const std::vector<double>&) { ++rings_read; });
    ASSERT_EQ(long(sink.order.size()), sink.rows) << dir;
    for (size_t k = 1; k < sink.order.size(); ++k) ASSERT_EQ(sink.order[k], sink.order[k - 1] + dir) << dir << " at " << k;
    EXPECT_LT(sink.rings_at.front(), n_rings / 10) << dir << ": the first row waited for the rings";
    EXPECT_GT(sg.rows, 590) << dir;

    const map::Grid g = load(t);
    map::GridRowFile file(t.file("out"), 0.3);
    file.finish(map::stream_grid(t.path(), t.file("rings"), {}, file));
    // The row file is unlinked as soon as it is open: nothing is left in the folder, however the run ends.
    EXPECT_TRUE(std::filesystem::is_empty(t.file("out"))) << dir;
    ASSERT_EQ(file.rows(), g.rows());
    EXPECT_EQ(file.header().chainage0_m, g.chainage0_m);
    EXPECT_EQ(file.header().cells_interpolated, g.cells_interpolated);
    EXPECT_GT(g.cells_interpolated, 0);
    EXPECT_GT(g.cells_occluded, 0) << dir;
    const map::Grid w = file.window(100, 400);
    EXPECT_EQ(w.row0, 100);
    EXPECT_EQ(w.chainage_m(0), g.chainage_m(100));
    for (int i = 0; i < w.rows(); ++i)
      for (int j = 0; j < g.rays; ++j) {
        const int gi = i + 100;
        ASSERT_EQ(std::memcmp(&w.radius_mm(i, j), &g.radius_mm(gi, j), sizeof(float)), 0) << dir << " " << gi << " " << j;
        ASSERT_EQ(std::memcmp(&w.deviation_mm(i, j), &g.deviation_mm(gi, j), sizeof(float)), 0);
        ASSERT_EQ(w.confidence(i, j), g.confidence(gi, j));
        ASSERT_EQ(w.rgb(i, j), g.rgb(gi, j));
        ASSERT_EQ(w.binned(i, j), g.binned(gi, j));
        ASSERT_EQ(w.occluded(i, j), g.occluded(gi, j));
      }
  }
}

}}  // namespace PIPESCAN_TEST_UNIT
