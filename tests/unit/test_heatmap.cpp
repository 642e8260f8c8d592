// heatmap exports on synthetic grids: the colour scale, the automatic range, the sheets
// (pixels, tiling, stale sheets, deterministic bytes), EXR read back with Imf, the coloured cloud
// and the mesh (counts, positions in the PIPE frame, seam, holes, outward normals).
#include <gtest/gtest.h>

#include <ImfChannelList.h>
#include <ImfDoubleAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfStringAttribute.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "pipescan/core/error.hpp"
#include "pipescan/io/ply.hpp"
#include "pipescan/map/heatmap.hpp"
#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using pipescan::test::read_file;
using pipescan::test::TempDir;
using pipescan::test::write_file;
namespace fs = std::filesystem;

namespace {

// A grid of `rows` x `rays` on a 200 mm cylinder, deviation = 0 except where set.
map::Grid make_grid(int rows, int rays, double chainage0_m = 1.0, double step_mm = 10) {
  map::Grid g;
  g.chainage0_m = chainage0_m;
  g.step_mm = step_mm;
  g.rays = rays;
  g.nominal_radius_mm = 200;
  g.reference_radius_mm = 200;
  g.radius_mm = cv::Mat1f(rows, rays, 200.f);
  g.deviation_mm = cv::Mat1f(rows, rays, 0.f);
  g.confidence = cv::Mat1f(rows, rays, 0.8f);
  g.rgb = cv::Mat3b(rows, rays, cv::Vec3b(10, 20, 30));
  g.pipe_id = "T-1";
  g.date = "2026-02-03";
  g.stage = "post";
  return g;
}
void set(map::Grid& g, int i, int j, float dev) {
  g.deviation_mm(i, j) = dev;
  g.radius_mm(i, j) = 200 + dev;
}
void unset(map::Grid& g, int i, int j) {
  g.deviation_mm(i, j) = g.radius_mm(i, j) = NAN;
  g.confidence(i, j) = 0;
  g.rgb(i, j) = map::kUnmeasuredRgb;
}

}  // namespace

TEST(HeatmapColour, DivergingScaleSymmetricAboutZero) {
  EXPECT_EQ(map::deviation_rgb(0, 5), cv::Vec3b(247, 247, 247));
  EXPECT_EQ(map::deviation_rgb(5, 5), cv::Vec3b(103, 0, 31));   // dark red
  EXPECT_EQ(map::deviation_rgb(-5, 5), cv::Vec3b(5, 48, 97));   // dark blue
  EXPECT_EQ(map::deviation_rgb(50, 5), map::deviation_rgb(5, 5));  // clamped
  EXPECT_EQ(map::deviation_rgb(-50, 5), map::deviation_rgb(-5, 5));
  EXPECT_EQ(map::deviation_rgb(NAN, 5), map::kUnmeasuredRgb);
  // Half way up: midway between RdBu's anchors (244,165,130) and (214,96,77) (round half to even).
  EXPECT_EQ(map::deviation_rgb(2.5f, 5), cv::Vec3b(229, 130, 104));
  // Positive is red-ish (r > b), negative blue-ish, for every level.
  for (float d = 0.25f; d <= 5; d += 0.25f) {
    const cv::Vec3b p = map::deviation_rgb(d, 5), n = map::deviation_rgb(-d, 5);
    EXPECT_GT(p[0], p[2]) << d;
    EXPECT_GT(n[2], n[0]) << d;
  }
  // The grey for no data is none of the scale's colours.
  for (float d = -5; d <= 5; d += 0.01f) ASSERT_NE(map::deviation_rgb(d, 5), map::kUnmeasuredRgb) << d;
}

TEST(HeatmapColour, AutomaticRangeIsThe99thPercentileRoundedUp) {
  EXPECT_DOUBLE_EQ(map::nice_ceil(0.7), 1);
  EXPECT_DOUBLE_EQ(map::nice_ceil(1.2), 2);
  EXPECT_DOUBLE_EQ(map::nice_ceil(3), 5);
  EXPECT_DOUBLE_EQ(map::nice_ceil(0.05), 0.05);
  EXPECT_DOUBLE_EQ(map::range_ceil(1.2), 1.5);
  EXPECT_DOUBLE_EQ(map::range_ceil(12.4), 15);
  EXPECT_DOUBLE_EQ(map::range_ceil(3.5), 4);
  EXPECT_DOUBLE_EQ(map::range_ceil(0.61), 0.8);
  map::Grid g = make_grid(100, 100);
  // |dev| uniform 0 .. 0.99 mm over 99 % of the cells, 20 mm on 1 %: the 99th percentile is ~0.99.
  for (int i = 0; i < 100; ++i)
    for (int j = 0; j < 100; ++j) set(g, i, j, (j % 2 ? 1 : -1) * (i < 99 ? float(j) / 100.f : 20.f));
  EXPECT_DOUBLE_EQ(map::auto_range_mm(g), 1.0);
  // 2 % at 20 mm: the 99th percentile is inside them.
  for (int j = 0; j < 100; ++j) set(g, 98, j, 20);
  EXPECT_DOUBLE_EQ(map::auto_range_mm(g), 20);
  // No data cells do not count; an all-zero grid gets the floor.
  map::Grid z = make_grid(10, 10);
  unset(z, 3, 3);
  EXPECT_DOUBLE_EQ(map::auto_range_mm(z), 0.1);
}

TEST(HeatmapSheet, PixelsShowTheCellsTheirColoursAndNoData) {
  map::Grid g = make_grid(100, 36, 2.0, 10);  // 2.00 .. 2.99 m
  for (int i = 40; i < 50; ++i)
    for (int j = 9; j < 12; ++j) set(g, i, j, -3);  // 2.40-2.49 m at 90-110 deg
  for (int i = 70; i < 80; ++i)
    for (int j = 0; j < 36; ++j) unset(g, i, j);  // no data at 2.70-2.79 m
  map::HeatmapOptions opt;
  opt.sheet_width_px = 1000;
  opt.sheet_height_px = 360;
  const cv::Mat3b img = map::render_sheet(g, 2.0, 3.0, 5.0, opt, 1, 1);
  const int ml = 90, mt = 74;  // plot origin (render_sheet's margins)
  auto at = [&](double ch, double clock) {
    const cv::Vec3b b = img(mt + int(clock), ml + int((ch - 2.0) * 1000));
    return cv::Vec3b(b[2], b[1], b[0]);
  };
  EXPECT_EQ(at(2.445, 100), map::deviation_rgb(-3, 5));
  EXPECT_EQ(at(2.445, 130), map::deviation_rgb(0, 5));
  EXPECT_EQ(at(2.300, 100), map::deviation_rgb(0, 5));
  EXPECT_EQ(at(2.745, 200), map::kUnmeasuredRgb);
  // Beyond the grid (2.995 is past the last row's cell at 2.985-2.995): the page, not "no data".
  EXPECT_EQ(at(2.9975, 200), cv::Vec3b(255, 255, 255));
  // Clock down the y axis, 1 deg per pixel here: column 9 (90 deg) covers 85-95 deg.
  EXPECT_EQ(at(2.445, 84), map::deviation_rgb(0, 5));
  EXPECT_EQ(at(2.445, 86), map::deviation_rgb(-3, 5));
  EXPECT_EQ(at(2.445, 114), map::deviation_rgb(-3, 5));
  EXPECT_EQ(at(2.445, 116), map::deviation_rgb(0, 5));
  // The page around the plot carries the title, axes and colour bar: not blank.
  EXPECT_EQ(img.cols, 1000 + 90 + 190);
  EXPECT_EQ(img.rows, 360 + 74 + 70);
  cv::Mat gray;
  cv::cvtColor(img(cv::Rect(0, 0, img.cols, mt - 2)), gray, cv::COLOR_BGR2GRAY);
  EXPECT_GT(cv::countNonZero(gray < 128), 500) << "no title text";
  // The colour bar runs from dark red at the top to dark blue at the bottom.
  const int bx = ml + 1000 + 40 + 12;
  for (int y : {1, 180, 358}) {
    const cv::Vec3b b = img(mt + y, bx);
    EXPECT_EQ(cv::Vec3b(b[2], b[1], b[0]), map::deviation_rgb(float(5 * (1 - 2 * (y + 0.5) / 360)), 5)) << y;
  }
  EXPECT_GT(img(mt + 1, bx)[2], 100);  // red at the top (BGR)
  EXPECT_GT(img(mt + 358, bx)[0], 90);  // blue at the bottom
  // Downsampling (1000 rays onto 360 px) averages: a ray-wide line at -3 mm shows at ~ -3 / 2.8.
  map::Grid fine = make_grid(10, 1000, 2.0, 10);
  for (int i = 0; i < 10; ++i) set(fine, i, 500, -3);
  const cv::Mat3b f = map::render_sheet(fine, 2.0, 2.1, 5.0, opt, 1, 1);
  const cv::Vec3b c = f(mt + 180, ml + 500);
  EXPECT_EQ(cv::Vec3b(c[2], c[1], c[0]), map::deviation_rgb(-3.0f / 3, 5));  // 3 cells per pixel here
}

// Low confidence: hatched over the colour of what was read, a legend swatch only when present,
// out of the automatic range and the coverage.
TEST(HeatmapSheet, LowConfidenceCellsAreHatchedAndLeftOutOfRangeAndCoverage) {
  map::Grid g = make_grid(100, 36, 2.0, 10);
  map::HeatmapOptions opt;
  opt.sheet_width_px = 1000;
  opt.sheet_height_px = 360;
  const cv::Mat3b clean = map::render_sheet(g, 2.0, 3.0, 5.0, opt, 1, 1);
  for (int i = 40; i < 50; ++i)
    for (int j = 9; j < 12; ++j) {
      set(g, i, j, -25);  // a dark plate's wrong radii
      g.confidence(i, j) = 0.05f;
    }
  const cv::Mat3b img = map::render_sheet(g, 2.0, 3.0, 5.0, opt, 1, 1);
  const int ml = 90, mt = 74;
  int hatch = 0, read = 0;
  for (int y = 95; y < 105; ++y)
    for (int x = 445; x < 455; ++x) {
      const cv::Vec3b b = img(mt + y, ml + x), c(b[2], b[1], b[0]);
      hatch += c == cv::Vec3b(225, 225, 225);  // light lines on the dark blue of -25 mm
      read += c == map::deviation_rgb(-25, 5);
    }
  EXPECT_GT(hatch, 15);  // 2 px in 7 of diagonal lines
  EXPECT_GT(read, 50);   // between them, what was read there
  // The swatch under "no data", only on a sheet with low-confidence cells.
  const cv::Rect swatch(ml + 1000 + 40, mt + 360 + 40, 24, 14);
  EXPECT_GT(cv::norm(img(swatch), clean(swatch), cv::NORM_L1), 0);
  cv::Mat diff;
  cv::absdiff(img(cv::Rect(ml + 1000, 0, 190, img.rows)), clean(cv::Rect(ml + 1000, 0, 190, img.rows)), diff);
  EXPECT_GT(cv::countNonZero(diff.reshape(1)), 0);
  // With the threshold at 0 nothing is hatched: the plot shows the values plainly.
  map::HeatmapOptions none = opt;
  none.min_confidence = 0;
  const cv::Mat3b plain = map::render_sheet(g, 2.0, 3.0, 5.0, none, 1, 1);
  const cv::Vec3b p = plain(mt + 100, ml + 450);
  EXPECT_EQ(cv::Vec3b(p[2], p[1], p[0]), map::deviation_rgb(-25, 5));
  // Range and coverage: the 30 low-confidence cells count for neither.
  EXPECT_DOUBLE_EQ(map::auto_range_mm(g, 0.3), 0.1);
  EXPECT_DOUBLE_EQ(map::auto_range_mm(g, 0.0, 99.9), 30);
  EXPECT_NEAR(map::coverage_fraction(g, 0.3), 1 - 30.0 / 3600, 1e-12);
  unset(g, 0, 0);
  EXPECT_NEAR(map::coverage_fraction(g, 0.3), 1 - 31.0 / 3600, 1e-12);
  EXPECT_NEAR(map::coverage_fraction(g, 0.0), 1 - 1.0 / 3600, 1e-12);
  EXPECT_NE(map::coverage_definition(0.3).find(">= 0.3"), std::string::npos);
}

// Defects outlined with their ids; a clock range across 12 o'clock gives two boxes.
TEST(HeatmapSheet, DefectOutlinesAndIds) {
  map::Grid g = make_grid(100, 36, 2.0, 10);
  map::HeatmapOptions opt;
  opt.sheet_width_px = 1000;
  opt.sheet_height_px = 360;
  const cv::Mat3b clean = map::render_sheet(g, 2.0, 3.0, 5.0, opt, 1, 1);
  opt.outlines = {{7, 2.40, 2.50, 90, 120}, {8, 2.70, 2.80, 350, 10}};
  const cv::Mat3b img = map::render_sheet(g, 2.0, 3.0, 5.0, opt, 1, 1);
  const int ml = 90, mt = 74;
  auto black = [&](int x, int y) { return img(mt + y, ml + x) == cv::Vec3b(0, 0, 0); };
  // A line within 2 px of (x, y), across (dx, dy).
  auto line_near = [&](int x, int y, int dx, int dy) {
    for (int k = -2; k <= 2; ++k)
      if (black(x + k * dx, y + k * dy)) return true;
    return false;
  };
  EXPECT_TRUE(line_near(400, 105, 1, 0));  // left edge of box 7 (2.40 m)
  EXPECT_TRUE(line_near(500, 105, 1, 0));  // right edge (2.50 m)
  EXPECT_TRUE(line_near(450, 90, 0, 1));   // top edge (90 deg)
  EXPECT_TRUE(line_near(450, 120, 0, 1));  // bottom edge (120 deg)
  EXPECT_FALSE(black(450, 105));           // inside: the map
  EXPECT_TRUE(line_near(750, 350, 0, 1));  // box 8, top at 350 deg
  EXPECT_TRUE(line_near(750, 10, 0, 1));   // and its bottom at 10 deg, past the seam
  EXPECT_FALSE(black(750, 180));           // not a box over the whole clock
  // The id is drawn near the box's top-left corner (text differs from the clean sheet there).
  cv::Mat diff;
  cv::absdiff(img(cv::Rect(ml + 400, mt + 72, 30, 14)), clean(cv::Rect(ml + 400, mt + 72, 30, 14)), diff);
  EXPECT_GT(cv::countNonZero(diff.reshape(1)), 20);
  // defects.json read back; a bad one names the file and the entry.
  TempDir t;
  write_file(t.file("d.json"),
             R"({"defects":[{"id":3,"extent":{"chainage_start_m":1.5,"chainage_end_m":1.6,"clock_start_deg":10,"clock_end_deg":20}}]})");
  const auto o = map::read_outlines(t.file("d.json"));
  ASSERT_EQ(o.size(), 1u);
  EXPECT_EQ(o[0].id, 3);
  EXPECT_DOUBLE_EQ(o[0].clock_end_deg, 20);
  write_file(t.file("bad.json"), R"({"defects":[{"id":3,"extent":{"chainage_start_m":"x"}}]})");
  try {
    map::read_outlines(t.file("bad.json"));
    ADD_FAILURE() << "no error";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("defects[0].chainage_start_m"), std::string::npos) << e.what();
  }
}

TEST(HeatmapSheet, TilesLongPipesAtWholeSheetLengthsAndRemovesStaleSheets) {
  TempDir t;
  map::Grid g = make_grid(250, 24, 3.0, 100);  // 3.0 .. 27.9 m
  map::HeatmapOptions opt;
  opt.sheet_width_px = 200;
  opt.sheet_height_px = 120;
  write_file(t.file("heatmap/sheet_007.png"), "stale");
  write_file(t.file("heatmap/sheet_007.png.meta.json"), "{}");
  write_file(t.file("heatmap/other.png"), "kept");
  auto sheets = map::write_sheets(g, t.file("heatmap"), 2, opt);
  ASSERT_EQ(sheets.size(), 3u);
  EXPECT_DOUBLE_EQ(sheets[0].chainage_from_m, 0);
  EXPECT_DOUBLE_EQ(sheets[0].chainage_to_m, 10);
  EXPECT_DOUBLE_EQ(sheets[2].chainage_from_m, 20);
  EXPECT_DOUBLE_EQ(sheets[2].chainage_to_m, 30);
  for (int k = 1; k <= 3; ++k) {
    const cv::Mat im = test::imread(t.file("heatmap/sheet_00" + std::to_string(k) + ".png"));
    ASSERT_FALSE(im.empty()) << k;
    EXPECT_EQ(im.cols, 200 + 280);
  }
  EXPECT_FALSE(fs::exists(t.file("heatmap/sheet_007.png")));
  EXPECT_FALSE(fs::exists(t.file("heatmap/sheet_007.png.meta.json")));
  EXPECT_TRUE(fs::exists(t.file("heatmap/other.png")));
  // Deterministic bytes.
  const std::string a = read_file(t.file("heatmap/sheet_002.png"));
  map::write_sheets(g, t.file("heatmap"), 2, opt);
  EXPECT_EQ(read_file(t.file("heatmap/sheet_002.png")), a);
  // Only temp-free output: sheets and the file we planted.
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(t.file("heatmap"))) n += e.path().extension() == ".png";
  EXPECT_EQ(n, 4u);
  // A short pipe inside one window: one sheet over its data.
  map::Grid s = make_grid(30, 24, 3.0, 10);  // 3.00 .. 3.29
  auto one = map::write_sheets(s, t.file("short"), 2, opt);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_NEAR(one[0].chainage_from_m, 2.995, 1e-9);
  EXPECT_NEAR(one[0].chainage_to_m, 3.295, 1e-9);
}

TEST(HeatmapExr, ReadsBackWithChannelsAndAttributes) {
  TempDir t;
  map::Grid g = make_grid(7, 12, 4.25, 5);
  set(g, 3, 4, -2.5f);
  unset(g, 5, 6);
  g.confidence(1, 2) = 0.25f;
  g.direction = -1;
  const std::string path = t.file("heatmap/heatmap.exr");
  map::write_exr(g, path, "nominal");
  Imf::InputFile in(path.c_str());
  const Imf::Header& h = in.header();
  const Imath::Box2i dw = h.dataWindow();
  EXPECT_EQ(dw.max.x - dw.min.x + 1, 12);
  EXPECT_EQ(dw.max.y - dw.min.y + 1, 7);
  for (const char* c : {"deviation_mm", "radius_mm", "confidence"}) {
    ASSERT_NE(h.channels().findChannel(c), nullptr) << c;
    EXPECT_EQ(h.channels().findChannel(c)->type, Imf::FLOAT) << c;
  }
  EXPECT_DOUBLE_EQ(h.typedAttribute<Imf::DoubleAttribute>("chainage0_m").value(), 4.25);
  EXPECT_DOUBLE_EQ(h.typedAttribute<Imf::DoubleAttribute>("chainage_step_mm").value(), 5);
  EXPECT_DOUBLE_EQ(h.typedAttribute<Imf::DoubleAttribute>("clock_step_deg").value(), 30);
  EXPECT_EQ(h.typedAttribute<Imf::StringAttribute>("pipe_id").value(), "T-1");
  EXPECT_EQ(h.typedAttribute<Imf::StringAttribute>("stage").value(), "post");
  EXPECT_EQ(h.typedAttribute<Imf::StringAttribute>("reference").value(), "nominal");
  EXPECT_NE(h.typedAttribute<Imf::StringAttribute>("units").value().find("mm"), std::string::npos);
  cv::Mat1f dev(7, 12), rad(7, 12), conf(7, 12);
  Imf::FrameBuffer fb;
  fb.insert("deviation_mm", Imf::Slice(Imf::FLOAT, (char*)dev.ptr<float>(0), 4, dev.step[0]));
  fb.insert("radius_mm", Imf::Slice(Imf::FLOAT, (char*)rad.ptr<float>(0), 4, rad.step[0]));
  fb.insert("confidence", Imf::Slice(Imf::FLOAT, (char*)conf.ptr<float>(0), 4, conf.step[0]));
  in.setFrameBuffer(fb);
  in.readPixels(dw.min.y, dw.max.y);
  EXPECT_FLOAT_EQ(dev(3, 4), -2.5f);
  EXPECT_FLOAT_EQ(rad(3, 4), 197.5f);
  EXPECT_FLOAT_EQ(conf(1, 2), 0.25f);
  EXPECT_TRUE(std::isnan(dev(5, 6)));
  EXPECT_FLOAT_EQ(conf(5, 6), 0.f);
  EXPECT_FLOAT_EQ(dev(0, 0), 0.f);
  // Nothing but the target in the folder (atomic write: the temp file is gone).
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(t.file("heatmap"))) n += bool(e.path().filename().string().size());
  EXPECT_EQ(n, 1u);
}

TEST(HeatmapPly, CloudIsInThePipeFrameWithDeviationColourAndQuality) {
  TempDir t;
  map::Grid g = make_grid(5, 4, 1.0, 10);  // clocks 0, 90, 180, 270
  set(g, 2, 1, 4);                         // 3 o'clock, chainage 1.02 m, +4 mm
  unset(g, 4, 3);
  g.confidence(2, 1) = 0.5f;
  const size_t n = map::write_cloud_ply(g, t.file("cloud_heat.ply"), 5);
  EXPECT_EQ(n, 19u);
  const io::PlyData d = io::read_ply(t.file("cloud_heat.ply"));
  ASSERT_EQ(d.xyz.size(), 19u);
  // Vertex order: row by row, clock by clock, cells without data left out.
  const size_t v = 2 * 4 + 1;
  EXPECT_NEAR(d.xyz[v][0], 204, 1e-4);  // x toward 3 o'clock
  EXPECT_NEAR(d.xyz[v][1], 0, 1e-4);
  EXPECT_NEAR(d.xyz[v][2], 1020, 1e-3);  // z = chainage in mm
  EXPECT_NEAR(d.xyz[0][1], -200, 1e-4);  // crown: y = -r (y points to 6 o'clock)
  EXPECT_NEAR(d.xyz[2][1], 200, 1e-4);   // invert
  EXPECT_NEAR(d.xyz[3][0], -200, 1e-4);  // 9 o'clock
  const cv::Vec3b c = map::deviation_rgb(4, 5);
  EXPECT_EQ(d.rgb[v], (std::array<uint8_t, 3>{c[0], c[1], c[2]}));
  // CloudCompare loads only `scalar_*` floats as scalar fields; MeshLab reads `quality`.
  ASSERT_NE(d.scalar("quality"), nullptr);
  ASSERT_NE(d.scalar("scalar_deviation_mm"), nullptr);
  ASSERT_NE(d.scalar("scalar_radius_mm"), nullptr);
  ASSERT_NE(d.scalar("scalar_confidence"), nullptr);
  EXPECT_FLOAT_EQ(d.scalar("quality")->values[v], 4);
  EXPECT_FLOAT_EQ(d.scalar("scalar_deviation_mm")->values[v], 4);
  EXPECT_FLOAT_EQ(d.scalar("scalar_radius_mm")->values[v], 204);
  EXPECT_FLOAT_EQ(d.scalar("scalar_confidence")->values[v], 0.5f);
  // Normals: unit length, outward; radial on the plain cylinder.
  const auto *nx = d.scalar("nx"), *ny = d.scalar("ny"), *nz = d.scalar("nz");
  ASSERT_TRUE(nx && ny && nz);
  for (size_t k = 0; k < d.xyz.size(); ++k) {
    const double len = std::sqrt(nx->values[k] * nx->values[k] + ny->values[k] * ny->values[k] + nz->values[k] * nz->values[k]);
    ASSERT_NEAR(len, 1, 1e-5) << k;
    ASSERT_GT(nx->values[k] * d.xyz[k][0] + ny->values[k] * d.xyz[k][1], 0) << "inward normal at vertex " << k;
  }
  EXPECT_NEAR(ny->values[0], -1, 1e-6);  // crown of row 0: radial
  EXPECT_NEAR(nx->values[v], 1, 0.05);   // the raised cell still faces 3 o'clock
  // Its chainage neighbours see the slope: the wall rises from row 1 to row 2 and falls to row 3.
  EXPECT_LT(nz->values[v - 4], 0);
  EXPECT_GT(nz->values[v + 4], 0);
}

TEST(HeatmapPly, MeshWrapsTheSeamSkipsHolesAndFacesOutward) {
  TempDir t;
  map::Grid g = make_grid(6, 8, 1.0, 10);
  g.rgb(0, 0) = cv::Vec3b(1, 2, 3);
  size_t faces = map::write_mesh_ply(g, t.file("mesh.ply"));
  EXPECT_EQ(faces, size_t(2 * 5 * 8));  // two per quad, seam included
  io::PlyData d = io::read_ply(t.file("mesh.ply"));
  EXPECT_EQ(d.xyz.size(), 48u);
  EXPECT_EQ(d.faces.size(), 80u);
  EXPECT_EQ(d.rgb[0], (std::array<uint8_t, 3>{1, 2, 3}));  // camera colour, not deviation colour
  ASSERT_NE(d.scalar("quality"), nullptr);
  ASSERT_NE(d.scalar("scalar_deviation_mm"), nullptr);
  const auto *nx = d.scalar("nx"), *ny = d.scalar("ny"), *nz = d.scalar("nz");
  ASSERT_TRUE(nx && ny && nz);
  for (size_t k = 0; k < d.xyz.size(); ++k) {
    const Eigen::Vector3f n(nx->values[k], ny->values[k], nz->values[k]), radial(d.xyz[k][0], d.xyz[k][1], 0);
    ASSERT_NEAR(n.norm(), 1, 1e-5) << k;
    ASSERT_NEAR(n.dot(radial.normalized()), 1, 1e-5) << "a cylinder's normal is radial, outward, at vertex " << k;
  }
  for (const auto& f : d.faces) {
    Eigen::Vector3f a(d.xyz[f[0]].data()), b(d.xyz[f[1]].data()), c(d.xyz[f[2]].data());
    Eigen::Vector3f n = (b - a).cross(c - a);
    Eigen::Vector3f centre = (a + b + c) / 3;
    Eigen::Vector3f radial(centre.x(), centre.y(), 0);
    ASSERT_GT(n.dot(radial), 0) << "inward-facing triangle " << f[0] << " " << f[1] << " " << f[2];
    // No triangle spans more than one row and one column step (seam: 7 -> 0 is one step).
    for (int k = 0; k < 3; ++k)
      ASSERT_LT((Eigen::Vector3f(d.xyz[f[k]].data()) - Eigen::Vector3f(d.xyz[f[(k + 1) % 3]].data())).norm(), 200.f);
  }
  // A hole: the cell touches four quads = eight triangles.
  unset(g, 2, 0);
  faces = map::write_mesh_ply(g, t.file("mesh.ply"));
  EXPECT_EQ(faces, size_t(80 - 8));
  d = io::read_ply(t.file("mesh.ply"));
  EXPECT_EQ(d.xyz.size(), 47u);
  // --mesh-colour deviation: the sheets' colours (inward blue), not the camera's.
  set(g, 3, 3, -4);
  map::write_mesh_ply(g, t.file("mesh_dev.ply"), "deviation", 5);
  const io::PlyData dv = io::read_ply(t.file("mesh_dev.ply"));
  const cv::Vec3b blue = map::deviation_rgb(-4, 5), white = map::deviation_rgb(0, 5);
  EXPECT_EQ(dv.rgb[1], (std::array<uint8_t, 3>{white[0], white[1], white[2]}));
  EXPECT_EQ(dv.rgb[3 * 8 + 3 - 1], (std::array<uint8_t, 3>{blue[0], blue[1], blue[2]}));  // one cell of row 2 unset
  EXPECT_THROW(map::write_mesh_ply(g, t.file("mesh_bad.ply"), "quality", 5), UsageError);
  // A full row without data splits the mesh: rows 0-1 and 3-5 only.
  map::Grid h = make_grid(6, 8, 1.0, 10);
  for (int j = 0; j < 8; ++j) unset(h, 2, j);
  EXPECT_EQ(map::write_mesh_ply(h, t.file("mesh2.ply")), size_t(2 * 8 * (1 + 2)));
}

// heatmap's pipe.vtk, written by pipescan a block of rows at a time (write_vtk over GridRows),
// is vtkStructuredGridWriter's file byte for byte: with and without blanked points (the ghost
// array), a part of the rows with its comment, the nominal reference, a header with markup.
TEST(HeatmapVtk, StreamedFileIsVtksByteForByte) {
  TempDir t;
  map::Grid g = make_grid(700, 36, 2.0, 5);  // more rows than a block
  for (int i = 0; i < g.rows(); ++i)
    for (int j = 0; j < g.rays; ++j) {
      set(g, i, j, float(std::sin(i * 0.1) * 3 + j * 0.01));
      g.confidence(i, j) = float((i + j) % 10) / 10;
      g.rgb(i, j) = cv::Vec3b(uchar(i % 256), uchar(j * 7), uchar((i + j) % 256));
    }
  for (const bool holes : {false, true}) {
    if (holes) unset(g, 3, 5), unset(g, 650, 0), g.pipe_id = "<b>\"x\"&</b>";
    for (const auto& [part, reference] : std::vector<std::pair<map::ExportPart, std::string>>{
             {{}, "ring"}, {{260, 600, "section 2/3: chainage 3.300 - 5.000 m"}, "nominal"}}) {
      map::write_vtk_by_vtk(g, t.file("vtk.vtk"), reference, part);
      map::write_vtk(map::WholeGrid(g), t.file("ours.vtk"), reference, part);
      const std::string a = read_file(t.file("vtk.vtk")), b = read_file(t.file("ours.vtk"));
      EXPECT_GT(a.size(), 100000u);
      EXPECT_EQ(a.find("vtkGhostType") != std::string::npos, holes && part.row_end < 0);
      EXPECT_TRUE(a == b) << "holes " << holes << " part " << part.row_begin << ": sizes " << a.size() << " " << b.size();
    }
  }
}

}}  // namespace PIPESCAN_TEST_UNIT
