// heatmap end to end: pipesim lab-445 (first 30 frames) -> triangulate -> raycast -> heatmap;
// the plates of truth/defects.csv must appear in heatmap.exr at their chainage and clock with
// about their height, and the outputs must exist.
#include <gtest/gtest.h>

#include <ImfDoubleAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <sstream>

#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

using Table = test::CsvTable;
using test::read_csv;

// The same cached simulation as the raycast suite (tag, scene, arguments and tools match).
std::string prepared() {
  const std::string scene = test::read_file(test::source_dir() + "/samples/scenes/lab-445.yml");
  return test::cached_simulation("raycast", scene, "--frames-max 30", {"pipesim", "triangulate"}, [](const std::string& dir) {
    auto t = test::run_tool("triangulate", "'" + dir + "' '" + dir + "/derived/points.ply'");
    if (t.exit_code != 0) ADD_FAILURE() << "triangulate failed: " << t.err;
    return t.exit_code == 0;
  });
}

struct Exr {
  double chainage0_m = 0, step_mm = 0, clock_step_deg = 0;
  cv::Mat1f dev;
  explicit Exr(const std::string& path) {
    Imf::InputFile in(path.c_str());
    const Imath::Box2i dw = in.header().dataWindow();
    const int W = dw.max.x - dw.min.x + 1, H = dw.max.y - dw.min.y + 1;
    chainage0_m = in.header().typedAttribute<Imf::DoubleAttribute>("chainage0_m").value();
    step_mm = in.header().typedAttribute<Imf::DoubleAttribute>("chainage_step_mm").value();
    clock_step_deg = in.header().typedAttribute<Imf::DoubleAttribute>("clock_step_deg").value();
    dev.create(H, W);
    Imf::FrameBuffer fb;
    fb.insert("deviation_mm", Imf::Slice(Imf::FLOAT, (char*)dev.ptr<float>(0), 4, dev.step[0]));
    in.setFrameBuffer(fb);
    in.readPixels(dw.min.y, dw.max.y);
  }
  double chainage(int row) const { return chainage0_m + row * step_mm / 1000; }
  double clock(int col) const { return col * clock_step_deg; }
};

double clock_diff(double a, double b) { return std::remainder(a - b, 360.0); }

}  // namespace

TEST(HeatmapE2E, LabPlatesAppearAtTheirChainageClockAndHeight) {
  const std::string dep = prepared();
  ASSERT_FALSE(dep.empty());
  test::TempDir tmp;
  const std::string rings = tmp.file("rings"), out = tmp.file("derived");
  auto r = test::run_tool("raycast", "'" + dep + "' '" + dep + "/derived/points.ply' '" + rings + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = test::run_tool("heatmap", "'" + dep + "' '" + rings + "' '" + out + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::printf("%s", r.err.c_str());
  for (const char* f : {"heatmap/sheet_001.png", "heatmap/heatmap.exr", "cloud_heat.ply", "mesh.ply", "pipe.vtk"})
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  const Exr g(out + "/heatmap/heatmap.exr");
  ASSERT_EQ(g.dev.cols, 1000);
  const Table defects = read_csv(dep + "/truth/defects.csv");
  const double R = 222.5;
  size_t checked = 0;
  for (size_t i = 1; i < defects.size(); ++i) {
    if (defects[i][1] != "plate") continue;
    const double ch = std::stod(defects[i][3]), clock = std::stod(defects[i][4]), len = std::stod(defects[i][5]),
                 wid = std::stod(defects[i][6]), radial = std::stod(defects[i][8]);
    const double ir = defects[i][11].empty() ? 1.0 : std::stod(defects[i][11]);
    if (ir < 0.3) continue;  // the dark plate: the laser barely returns (profiling.md), no height to check
    // The plate's footprint shrunk by 15 mm each side (chainage error, edges), inside the scan.
    const double c0 = std::max(ch - len / 2000 + 0.015, g.chainage(0)),
                 c1 = std::min(ch + len / 2000 - 0.015, g.chainage(g.dev.rows - 1));
    const double half_deg = (wid / 2 - 15) / R * 180 / M_PI;
    if (c1 - c0 < 0.02) continue;  // not scanned in these 30 frames
    std::vector<float> inside;
    double sum_c = 0, sum_k = 0, n_low = 0;
    for (int row = 0; row < g.dev.rows; ++row)
      for (int col = 0; col < g.dev.cols; ++col) {
        const float d = g.dev(row, col);
        if (!std::isfinite(d)) continue;
        const double dc = g.chainage(row), dk = clock_diff(g.clock(col), clock);
        if (dc >= c0 && dc <= c1 && std::abs(dk) <= half_deg) inside.push_back(d);
        // Where the wall reads below half the plate's height, within 0.2 m / 60 deg of it.
        if (std::abs(dc - ch) < 0.2 && std::abs(dk) < 60 && d < radial / 2) {
          sum_c += dc;
          sum_k += dk;
          ++n_low;
        }
      }
    ASSERT_GT(inside.size(), 100u) << "defect " << i;
    std::nth_element(inside.begin(), inside.begin() + long(inside.size() / 2), inside.end());
    const double median = inside[inside.size() / 2];
    // The low cells' centroid against the footprint's (the scanned part of it).
    const double cc = ch - len / 2000 < g.chainage(0) || ch + len / 2000 > g.chainage(g.dev.rows - 1)
                          ? (std::max(ch - len / 2000, g.chainage(0)) + std::min(ch + len / 2000, g.chainage(g.dev.rows - 1))) / 2
                          : ch;
    std::printf("plate %zu (%.0f mm at %.2f m, %.0f deg): median %.2f mm over %zu cells; low cells centred at %.3f m "
                "(footprint %.3f), %+.1f deg\n",
                i, -radial, ch, clock, median, inside.size(), n_low ? sum_c / n_low : NAN, cc,
                n_low ? sum_k / n_low : NAN);
    EXPECT_NEAR(median, radial, 1.0) << "defect " << i;
    ASSERT_GT(n_low, 0) << "defect " << i;
    EXPECT_NEAR(sum_c / n_low, cc, 0.015) << "defect " << i;
    EXPECT_NEAR(sum_k / n_low, 0, 2.0) << "defect " << i;
    ++checked;
  }
  EXPECT_GE(checked, 2u);
}

}}  // namespace PIPESCAN_TEST_UNIT
