// Mono laser profilers end to end: pipesim mono scenes (one camera; an IR plane in a 300 mm
// pipe, a red laser on colour frames in a 445 mm pipe, an IR cone in a 600 mm pipe) through
// `make -f pipelines/deployment.mk`, against truth/: mean diameter and the plate's height,
// each within 1 mm, and no other defect. And a laser surface that misses the pipe: a clear message.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

using Table = test::CsvTable;
using test::read_csv;
const auto col = test::csv_col;

std::string q(const std::string& s) { return "'" + s + "'"; }

// 12 frames over the plate (the camera at 0.40-0.56 m in every mono scene).
std::string simulated(const std::string& scene) {
  const std::string text = test::read_file(test::source_dir() + "/tests/data/scenes/" + scene + ".yml");
  return test::cached_simulation("mono", text, "--seed 1 --frames-from-m 0.40 --frames-to-m 0.56");
}

double num(const Table& t, size_t row, const char* name) { return std::stod(t[row][size_t(col(t, name))]); }

// truth/radius_map.csv's mean radius at the chainage nearest `ch`.
double truth_mean_radius(const Table& m, double ch) {
  size_t best = 1;
  for (size_t i = 1; i < m.size(); ++i)
    if (std::abs(std::stod(m[i][0]) - ch) < std::abs(std::stod(m[best][0]) - ch)) best = i;
  double s = 0;
  for (size_t k = 1; k < m[best].size(); ++k) s += std::stod(m[best][k]);
  return s / double(m[best].size() - 1);
}

double wrap180(double a) { return std::remainder(a, 360.0); }

}  // namespace

TEST(MonoE2E, DiameterAndPlateHeightWithinOneMillimetreIn300_445_600mmPipes) {
  struct Case { const char* scene; double radius_mm; };
  for (Case c : {Case{"mono-300-ir", 150}, Case{"mono-445-red", 222.5}, Case{"mono-600-cone", 300}}) {
    const std::string dep = simulated(c.scene);
    ASSERT_FALSE(dep.empty()) << c.scene;
    EXPECT_FALSE(fs::exists(dep + "/frames/right")) << c.scene;
    test::TempDir tmp;
    const std::string out = tmp.file("out");
    auto r = test::run_shell("make -s -f " + q(test::source_dir() + "/pipelines/deployment.mk") + " DEPLOY=" + q(dep) +
                             " OUT=" + q(out) + " BIN=" + q(test::bin_dir()) + " -j2");
    ASSERT_EQ(r.exit_code, 0) << c.scene << "\n" << r.out << r.err;
    for (const char* f : {"points.ply", "rings/rings.csv", "defects.csv", "report.html"})
      EXPECT_TRUE(fs::exists(out + "/" + f)) << c.scene << " " << f;
    // Diameter: every ring's mean against the truth's at its chainage.
    const Table rings = read_csv(out + "/rings/rings.csv"), map = read_csv(dep + "/truth/radius_map.csv");
    const Table truth = read_csv(dep + "/truth/defects.csv");
    ASSERT_EQ(truth.size(), 2u) << c.scene;
    const double plate_ch = num(truth, 1, "chainage_m"), plate_len = num(truth, 1, "length_mm"),
                 plate_h = num(truth, 1, "radial_deviation_mm"), plate_clock = num(truth, 1, "clock_deg");
    double worst_d = 0, sum_d = 0, worst_valid = 1;
    size_t clean = 0;
    for (size_t i = 1; i < rings.size(); ++i) {
      const double ch = num(rings, i, "chainage_m");
      // The plate's own edges cast shadows and gaps in the ring: coverage away from it.
      if (std::abs(ch - plate_ch) * 1000 > plate_len / 2 + 10)
        worst_valid = std::min(worst_valid, num(rings, i, "valid_rays") / 1000);
      // truth's mean includes the plate; only rings near its edges (a step within the encoder's error) are left out
      if (std::abs(std::abs(ch - plate_ch) * 1000 - plate_len / 2) < 10) continue;
      const double err = 2 * num(rings, i, "mean_radius_mm") - 2 * truth_mean_radius(map, ch);
      worst_d = std::max(worst_d, std::abs(err));
      sum_d += err;
      ++clean;
    }
    // The plate: defects.csv's match (same sign, peak inside the footprint). Nothing else: the
    // stretch's first and last rows, which hold an arc of its first and last ring, are no
    // feature (docs/defects.md, "Baseline").
    const Table found = read_csv(out + "/defects.csv");
    double best_peak = NAN;
    for (size_t k = 1; k < found.size(); ++k) {
      const double dz = std::abs(num(found, k, "centre_chainage_m") - plate_ch);
      const double arc = std::abs(wrap180(num(found, k, "centre_clock_deg") - plate_clock)) * M_PI / 180 * c.radius_mm;
      if (dz * 1000 > plate_len / 2 + 10 || arc > 60 || num(found, k, "peak_mm") * plate_h < 0) {
        ADD_FAILURE() << c.scene << ": a defect where the scene has none: " << found[k][1] << " " << found[k][2] << " "
                      << num(found, k, "peak_mm") << " mm at " << num(found, k, "centre_chainage_m") << " m";
        continue;
      }
      if (std::isnan(best_peak) || std::abs(num(found, k, "peak_mm")) > std::abs(best_peak)) best_peak = num(found, k, "peak_mm");
    }
    std::printf("%s: %zu rings (%zu compared, none within 10 mm of a plate edge): worst mean-diameter error %.3f mm (mean %+.3f), worst valid rays %.1f %%; "
                "plate %+.1f mm measured %+.3f mm\n",
                c.scene, rings.size() - 1, clean, worst_d, clean ? sum_d / double(clean) : 0.0, 100 * worst_valid, plate_h,
                best_peak);
    EXPECT_GE(clean, 3u) << c.scene;
    EXPECT_LT(worst_d, 1.0) << c.scene;
    EXPECT_GE(worst_valid, 0.95) << c.scene;
    ASSERT_FALSE(std::isnan(best_peak)) << c.scene << ": the plate not found\n" << test::read_file(out + "/defects.csv");
    EXPECT_NEAR(best_peak, plate_h, 1.0) << c.scene;
  }
}

// A laser plane the camera's axis meets behind the camera, and rays that all meet the plane
// below the grazing bound: exit 1, the key named, nothing written.
TEST(MonoE2E, LaserSurfaceThatMissesThePipeIsRefused) {
  const std::string dep = simulated("mono-300-ir");
  ASSERT_FALSE(dep.empty());
  test::TempDir tmp;
  const std::string copy = tmp.file("dep");
  fs::copy(dep, copy, fs::copy_options::recursive);
  const std::string calib = copy + "/calib/stereo.yml";
  std::string text = test::read_file(calib);
  const std::string plane = "data: [ 0., 0., 1., -250. ]";
  const size_t at = text.find(plane);
  ASSERT_NE(at, std::string::npos) << text;
  text.replace(at, plane.size(), "data: [ 0., 0., 1., 150. ]");  // the plane z = -150 mm
  fs::permissions(calib, fs::perms::owner_write, fs::perm_options::add);
  test::write_file(calib, text);
  auto r = test::run_tool("triangulate", q(copy) + " " + q(tmp.file("points.ply")));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find(calib + ": key 'laser_plane': the laser surface misses the pipe ahead of the camera"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(tmp.file("points.ply")));
  auto g = test::run_tool("triangulate", "--frames-max 2 --min-grazing-deg 89 " + q(dep) + " " + q(tmp.file("g.ply")));
  EXPECT_EQ(g.exit_code, 1) << g.err;
  EXPECT_NE(g.err.find("key 'laser_plane': the laser surface misses the pipe: of "), std::string::npos) << g.err;
  EXPECT_NE(g.err.find("meet it at less than 89.0 deg (--min-grazing-deg)"), std::string::npos) << g.err;
  EXPECT_FALSE(fs::exists(tmp.file("g.ply")));
}

}}  // namespace PIPESCAN_TEST_UNIT
