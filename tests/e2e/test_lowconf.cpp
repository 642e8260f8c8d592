// One low-confidence rule in every output, end to end on the lab-445 demo's black plate (truth
// defect 4: 14 mm, IR reflectance 0.03, at 0.82 m, 4:30): pipesim (the frames whose laser ring
// sweeps 0.70-0.92 m, no RGB) -> triangulate -> raycast -> heatmap, defects -> report. The plate
// is hatched on the sheet, listed in report.html with its chainage, clock, size and what was
// read there, and kept out of the summary's deviation extremes and the ovality maximum; the
// report states one coverage figure.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <regex>
#include <string>

#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

// Camera at 0.40-0.62 m: the ring, 300 mm ahead, sweeps 0.70-0.92 m (plates 3 and 4).
std::string prepared() {
  const std::string scene = test::read_file(test::source_dir() + "/samples/scenes/lab-445.yml");
  return test::cached_simulation("lowconf-lab445", scene, "--frames-from-m 0.40 --frames-to-m 0.62 --no-rgb",
                                 {"pipesim", "triangulate", "raycast"}, [](const std::string& dir) {
                                   auto t = test::run_tool("triangulate", "-q " + q(dir) + " " + q(dir + "/derived/points.ply"));
                                   if (t.exit_code != 0) ADD_FAILURE() << "triangulate failed: " << t.err;
                                   if (t.exit_code != 0) return false;
                                   auto r = test::run_tool("raycast", "-q " + q(dir) + " " + q(dir + "/derived/points.ply") +
                                                                          " " + q(dir + "/derived/rings"));
                                   if (r.exit_code != 0) ADD_FAILURE() << "raycast failed: " << r.err;
                                   return r.exit_code == 0;
                                 });
}

nlohmann::json read_json(const std::string& p) { return nlohmann::json::parse(test::read_file(p)); }

}  // namespace

TEST(LowConfidenceE2E, BlackPlateHatchedListedAndKeptOutOfTheSummary) {
  const std::string dep = prepared();
  ASSERT_FALSE(dep.empty());
  test::TempDir tmp;
  const std::string out = tmp.file("derived");
  fs::create_directories(out + "/rings");
  for (const char* f : {"rings.csv", "profiles.csv"}) fs::copy_file(dep + "/derived/rings/" + f, out + "/rings/" + f);
  auto r = test::run_tool("heatmap", "--no-ply --no-vtk --no-exr " + q(dep) + " " + q(out + "/rings") + " " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = test::run_tool("defects", q(dep) + " " + q(out + "/rings") + " " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = test::run_tool("report", q(dep) + " " + q(out) + " " + q(out + "/report.html"));
  ASSERT_EQ(r.exit_code, 0) << r.err;

  // The heat map: low-confidence cells counted, the extremes from the confident ones only.
  const nlohmann::json heat = read_json(out + "/heatmap/sheet_001.png.meta.json")["summary"];
  // The plate's cells of confidence 0.02-0.04 read -29.3 and +27.1 mm: counted apart. (The
  // confident extreme left, -21.9 mm at confidence 0.33, is a ray grazing plate 2's far edge at
  // 0.72 m, 9 o'clock: a spike the defects tool rejects, not a low-confidence cell.)
  EXPECT_GT(heat["low_confidence_cells"].get<long>(), 50) << heat.dump();
  EXPECT_LT(heat["low_confidence_deviation_min_mm"].get<double>(), -25.0) << heat.dump();
  EXPECT_GT(heat["low_confidence_deviation_max_mm"].get<double>(), 20.0) << heat.dump();
  EXPECT_GT(heat["deviation_min_mm"].get<double>(), -25.0) << "a low-confidence cell set the extreme: " << heat.dump();
  EXPECT_LT(heat["deviation_max_mm"].get<double>(), 5.0) << "a low-confidence cell set the extreme: " << heat.dump();
  const double coverage = heat["coverage_pct"].get<double>();
  EXPECT_GT(coverage, 80.0);
  EXPECT_LT(coverage, 100.0);

  // The plate is a listed area at 0.79-0.85 m around 4:30, with what was read there.
  const nlohmann::json def = read_json(out + "/defects.json");
  const nlohmann::json* plate = nullptr;
  for (const auto& a : def["unmeasured"])
    if (a["extent"]["chainage_start_m"].get<double>() < 0.83 && a["extent"]["chainage_end_m"].get<double>() > 0.81 &&
        a["extent"]["clock_start_deg"].get<double>() < 135 && a["extent"]["clock_end_deg"].get<double>() > 135)
      plate = &a;
  ASSERT_NE(plate, nullptr) << def["unmeasured"].dump();
  EXPECT_GT((*plate)["cells_with_data"].get<int>(), 0) << plate->dump();
  EXPECT_TRUE(plate->contains("read")) << plate->dump();
  EXPECT_NEAR(def["coverage_pct"].get<double>(), coverage, 3.0) << "one definition, two grids (2.5 and 5 mm rows)";
  // No defect at the plate: its radii are not trusted.
  for (const auto& d : def["defects"])
    EXPECT_FALSE(std::abs(d["centre_chainage_m"].get<double>() - 0.82) < 0.04 &&
                 std::abs(std::remainder(d["centre_clock_deg"].get<double>() - 135, 360.0)) < 20)
        << d.dump();

  // The sheet: the plate's centre pixel neighbourhood is hatched (light lines, 225 225 225, on the
  // dark blue of what was read there).
  const cv::Mat3b sheet = test::imread(out + "/heatmap/sheet_001.png", cv::IMREAD_COLOR);
  ASSERT_FALSE(sheet.empty());
  const double from = heat["chainage0_m"].get<double>() - heat["step_mm"].get<double>() / 2000,
               to = heat["chainage_end_m"].get<double>() + heat["step_mm"].get<double>() / 2000;
  const int ml = 90, mt = 74, W = 2000, H = 720;
  const int px = ml + int((0.82 - from) / (to - from) * W), py = mt + int(135.0 / 360 * H);
  int hatch = 0;
  for (int y = py - 10; y <= py + 10; ++y)
    for (int x = px - 10; x <= px + 10; ++x) hatch += sheet(y, x) == cv::Vec3b(225, 225, 225);
  EXPECT_GT(hatch, 40) << "no hatching at the black plate (" << px << ", " << py << ")";

  // report.html: one coverage figure, the area listed, the plate out of the ovality maximum.
  const std::string html = test::read_file(out + "/report.html");
  EXPECT_EQ(html.find("% of cells measured"), std::string::npos);
  EXPECT_EQ(html.find("% of the wall measured"), std::string::npos);
  std::smatch m;
  EXPECT_TRUE(std::regex_search(html, m, std::regex("<th>Coverage</th><td>([0-9.]+) % of the wall")));
  EXPECT_NE(html.find("id=\"lowconf\""), std::string::npos);
  EXPECT_NE(html.find("rings crossing low-confidence or unseen areas left out"), std::string::npos);
  ASSERT_TRUE(std::regex_search(html, m, std::regex("max ([0-9.]+) % at ([0-9.]+) m")));
  const double at = std::stod(m[2].str());
  EXPECT_FALSE(at >= (*plate)["extent"]["chainage_start_m"].get<double>() &&
               at <= (*plate)["extent"]["chainage_end_m"].get<double>())
      << "the ovality maximum is on the plate: " << m[0];
  std::printf("lowconf: coverage %.1f %% (defects %.1f %%), %ld low-confidence cells, deviation %.2f .. %.2f mm, %s\n",
              coverage, def["coverage_pct"].get<double>(), heat["low_confidence_cells"].get<long>(),
              heat["deviation_min_mm"].get<double>(), heat["deviation_max_mm"].get<double>(), m[0].str().c_str());
}

}}  // namespace PIPESCAN_TEST_UNIT
