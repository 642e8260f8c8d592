// Mirrored laser light, end to end (docs/rendering.md#specular-surfaces): pipesim renders the
// ring's mirror image in still water (tests/data/scenes/water-445.yml with the water's
// `specular`) and a glossy plate throwing the ring onto another part of the wall (lab-445's
// black plate, `specular`); triangulate -> raycast (-> heatmap, defects) do not read either as
// wall: the water's level is still found and its mirror image flagged with it, the plate's
// false line is not sized.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

bool triangulate_and_raycast(const std::string& dir) {
  auto t = test::run_tool("triangulate", "-q " + q(dir) + " " + q(dir + "/derived/points.ply"));
  if (t.exit_code != 0) ADD_FAILURE() << "triangulate failed: " << t.err;
  if (t.exit_code != 0) return false;
  auto r = test::run_tool("raycast", "-q " + q(dir) + " " + q(dir + "/derived/points.ply") + " " + q(dir + "/derived/rings"));
  if (r.exit_code != 0) ADD_FAILURE() << "raycast failed: " << r.err;
  return r.exit_code == 0;
}

// The frames whose ring (300 mm ahead) sweeps 0.40-0.60 m: water alone, 26 -> 22 mm deep.
const char* kWaterArgs = "--fps 4 --frames-from-m 0.10 --frames-to-m 0.30 --no-rgb";

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const size_t k = s.find(from);
  EXPECT_NE(k, std::string::npos) << from;
  if (k != std::string::npos) s.replace(k, from.size(), to);
  return s;
}

std::string water_scene() { return test::read_file(test::source_dir() + "/tests/data/scenes/water-445.yml"); }
std::string mirror_scene() {
  return replaced(water_scene(), "water: { depth_mm: 34, depth_end_mm: 10 }",
                  "water: { depth_mm: 34, depth_end_mm: 10, specular: 0.3 }");
}

double num(const test::CsvTable& t, size_t row, const std::string& col) {
  return std::stod(t[row][size_t(test::csv_col(t, col))]);
}

// Pixels of frame `a` brighter than in `b` by more than 4 grey levels, by image half.
struct Brighter {
  int upper = 0, lower = 0;
};
Brighter brighter(const std::string& a_png, const std::string& b_png) {
  const cv::Mat a = test::imread(a_png, cv::IMREAD_UNCHANGED), b = test::imread(b_png, cv::IMREAD_UNCHANGED);
  Brighter out;
  EXPECT_FALSE(a.empty()) << a_png;
  EXPECT_FALSE(b.empty()) << b_png;
  if (a.empty() || b.empty() || a.size() != b.size()) return out;
  for (int v = 0; v < a.rows; ++v)
    for (int u = 0; u < a.cols; ++u)
      if (int(a.at<uint8_t>(v, u)) - int(b.at<uint8_t>(v, u)) > 4) ++(v < a.rows / 2 ? out.upper : out.lower);
  return out;
}

}  // namespace

TEST(SpecularE2E, WaterMirrorRenderedAndTheLevelAndWallKept) {
  const std::string wet = test::cached_simulation("specular-water", mirror_scene(), kWaterArgs,
                                                  {"pipesim", "triangulate", "raycast"}, triangulate_and_raycast);
  ASSERT_FALSE(wet.empty());
  test::TempDir tmp;

  // The mirrored light is in the frames: one frame rendered again without it. (The water
  // slopes 1.1 deg, so the sheet it mirrors lights a faint line near the crown, off the ring's
  // plane; the camera's mirror image of the ring is confined to the chord's ends.)
  auto r = test::run_tool("pipesim", "-q --no-rgb --fps 4 --frames-from-m 0.20 --frames-to-m 0.22 " +
                                         q(test::source_dir() + "/tests/data/scenes/water-445.yml") + " " + q(tmp.file("matte")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const test::CsvTable mf = test::read_csv(tmp.file("matte/frames/frames.csv"));
  ASSERT_EQ(mf.size(), 2u);
  char left[32];
  std::snprintf(left, sizeof left, "left/%06ld.png", long(num(mf, 1, "frame")));
  const Brighter b = brighter(wet + "/frames/" + left, tmp.file("matte/frames/") + left);
  std::printf("water mirror: %d pixels brighter in the upper half, %d in the lower\n", b.upper, b.lower);
  EXPECT_GT(b.upper, 500) << "no mirrored light rendered";

  // Every ring's water found at its level, as without the mirror: within 2 mm of truth.
  const test::CsvTable found = test::read_csv(wet + "/derived/rings/invert.csv");
  const test::CsvTable rings = test::read_csv(wet + "/derived/rings/rings.csv");
  const test::CsvTable truth = test::read_csv(wet + "/truth/invert.csv");
  ASSERT_GT(rings.size(), 4u);
  ASSERT_EQ(found.size(), rings.size()) << "a ring's water not found";
  double worst_level = 0, worst_d = 0, worst_fit = 0;
  for (size_t i = 1; i < found.size(); ++i) {
    EXPECT_EQ(found[i][size_t(test::csv_col(found, "kind"))], "water");
    const double c = num(found, i, "chainage_m");
    size_t k = 1;
    while (k + 1 < truth.size() && num(truth, k + 1, "chainage_m") < c) ++k;
    worst_level = std::max(worst_level, std::abs(num(found, i, "level_mm") - num(truth, k, "level_mm")));
    worst_d = std::max(worst_d, std::abs(num(rings, i, "d_mean_mm") - 445.0));
    worst_fit = std::max(worst_fit, num(found, i, "ovality_fit_pct"));
  }
  std::printf("water mirror: %zu rings, level within %.2f mm, mean diameter within %.3f mm of 445, "
              "fitted ovality at most %.3f %% (round pipe)\n",
              found.size() - 1, worst_level, worst_d, worst_fit);
  EXPECT_LT(worst_level, 2.0);
  EXPECT_LT(worst_d, 0.5);
  EXPECT_LT(worst_fit, 0.15);

  // No defect: neither the mirror image nor the crown's faint line is read as wall.
  const std::string out = tmp.file("maps");
  r = test::run_tool("heatmap", "-q --no-ply --no-vtk --no-exr " + q(wet) + " " + q(wet + "/derived/rings") + " " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = test::run_tool("defects", "-q " + q(wet) + " " + q(wet + "/derived/rings") + " " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const test::CsvTable defects = test::read_csv(out + "/defects.csv");
  for (size_t k = 1; k < defects.size(); ++k)
    ADD_FAILURE() << "false defect: " << defects[k][1] << " " << defects[k][size_t(test::csv_col(defects, "peak_mm"))]
                  << " mm";
}

namespace {

// lab-445 with the robot pitched 4 deg and a glossy wet film (specular 0.6) at 10:30 opposite
// the black plate (4:30): the film throws the ring across the pipe, ~40 mm off the laser's
// plane, onto the wall about the plate, where the ring itself is too dark to outshine it.
std::string glossy_scene(bool glossy) {
  std::string s = test::read_file(test::source_dir() + "/samples/scenes/lab-445.yml");
  s = replaced(s, "robot:\n", "robot:\n  pitch_deg: 4\n");
  if (glossy)
    s = replaced(s, "  patches:\n",
                 "  patches:\n    - { chainage_m: 0.82, clock_deg: 315, length_mm: 300, width_mm: 200, rgb: [ 0.50, 0.49, 0.46 ],"
                 " ir_reflectance: 0.75, specular: 0.6 }\n");
  return s;
}

}  // namespace

TEST(SpecularE2E, GlossyFilmsFalseLineNotSizedAsWall) {
  // Camera at 0.48-0.54 m: the ring, 300 mm ahead, on the plate (0.79-0.85 m).
  const char* args = "--frames-from-m 0.48 --frames-to-m 0.54 --no-rgb";
  const std::string dep = test::cached_simulation("specular-glossy", glossy_scene(true), args,
                                                  {"pipesim", "triangulate", "raycast"}, triangulate_and_raycast);
  ASSERT_FALSE(dep.empty());
  test::TempDir tmp;

  // The false line is in the frames: one frame rendered again without the film.
  test::write_file(tmp.file("matte.yml"), glossy_scene(false));
  auto r = test::run_tool("pipesim", "-q --no-rgb --frames-from-m 0.50 --frames-to-m 0.51 " + q(tmp.file("matte.yml")) + " " +
                                    q(tmp.file("matte")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const test::CsvTable mf = test::read_csv(tmp.file("matte/frames/frames.csv"));
  ASSERT_GE(mf.size(), 2u);
  char left[32];
  std::snprintf(left, sizeof left, "left/%06ld.png", long(num(mf, 1, "frame")));
  const Brighter b = brighter(dep + "/frames/" + left, tmp.file("matte/frames/") + left);
  std::printf("glossy film: %d pixels brighter in the upper half, %d in the lower\n", b.upper, b.lower);
  EXPECT_GT(b.lower, 500) << "no false line rendered";

  // triangulate saw light off the plane and kept it unmeasured.
  const std::string meta = test::read_file(dep + "/derived/points.ply.meta.json");
  const size_t k = meta.find("\"off_plane_light\": ");
  ASSERT_NE(k, std::string::npos) << meta;
  const long off = std::stol(meta.substr(k + 19));
  const long second = nlohmann::json::parse(meta)["summary"].value("unconfirmed_second_line", -1L);
  std::printf("glossy film: %ld ring points off the laser plane kept unmeasured, %ld more on a left profile with a "
              "second line that the right image does not confirm\n", off, second);
  EXPECT_GT(off, 20);
  EXPECT_GT(second, 20);

  // No ray trusted (confidence >= 0.3, raycast's and heatmap's) reads the false line: the
  // plate is 14 mm proud (a deviation of -14 mm), the false line read as wall would be 20-45 mm
  // outward about it.
  const test::CsvTable prof = test::read_csv(dep + "/derived/rings/profiles.csv");
  const int dc = test::csv_col(prof, "deviation_mm"), cc = test::csv_col(prof, "confidence");
  int trusted = 0, false_wall = 0;
  double worst = 0;
  for (size_t i = 1; i < prof.size(); ++i) {
    if (prof[i][size_t(dc)].empty() || std::stod(prof[i][size_t(cc)]) < 0.3) continue;
    ++trusted;
    const double dev = std::stod(prof[i][size_t(dc)]);
    worst = std::max(worst, dev);
    false_wall += dev > 10;
  }
  std::printf("glossy film: %d trusted rays, largest outward deviation %.2f mm, %d beyond 10 mm\n", trusted, worst,
              false_wall);
  EXPECT_GT(trusted, 1000);
  // Measured: 6 of ~2500 trusted rays, all in one frame, still read 13-28 mm outward: plane
  // points the right image confirms (its false line runs along the row through where the plane
  // puts them), or does not see at all with a single line on the left profile, as an occlusion
  // gives (docs/profiling.md, "What the off-plane rules cannot catch"); the bound keeps that
  // from growing. (13 without the second-line rule; without any rule 24-44 mm at confidence up
  // to 0.88 over ~50 rays of one frame.)
  EXPECT_LE(false_wall, 8);

  // defects: no defect on this 3-ring stretch (tilted ~3 deg: its first and last rows hold arcs
  // of the first and last ring, once read as 5-7 mm "bulges"), and the dark plate (truth: 14 mm
  // at 0.82 m, 4:30) inside a listed unmeasured area, flagged, not sized.
  r = test::run_tool("defects", "-q " + q(dep) + " " + q(dep + "/derived/rings") + " " + q(tmp.file("maps")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const test::CsvTable defects = test::read_csv(tmp.file("maps/defects.csv"));
  for (size_t i = 1; i < defects.size(); ++i)
    ADD_FAILURE() << "false defect: " << defects[i][1] << " " << defects[i][size_t(test::csv_col(defects, "peak_mm"))]
                  << " mm at " << defects[i][size_t(test::csv_col(defects, "centre_chainage_m"))] << " m";
  const nlohmann::json dj = nlohmann::json::parse(test::read_file(tmp.file("maps/defects.json")));
  bool plate_flagged = false;
  for (const auto& a : dj["unmeasured"]) {
    const auto& e = a["extent"];
    const double c0 = e["clock_start_deg"].get<double>(), c1 = e["clock_end_deg"].get<double>();
    const bool in_clock = c0 <= c1 ? c0 <= 135 && 135 <= c1 : 135 >= c0 || 135 <= c1;
    plate_flagged |= in_clock && e["chainage_start_m"].get<double>() <= 0.82 && 0.82 <= e["chainage_end_m"].get<double>();
  }
  EXPECT_TRUE(plate_flagged) << dj["unmeasured"].dump();
}

}}  // namespace PIPESCAN_TEST_UNIT
