// pipesim's water and deposits (scene section `invert`, sim/invert_surface.hpp): the keys,
// their checks, and the floor they put in the invert (a level plane in polar form).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "pipescan/core/error.hpp"
#include "pipescan/sim/invert_surface.hpp"
#include "pipescan/sim/scene.hpp"
#include "pipescan/sim/scene_surface.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using namespace pipescan::sim;

namespace {

std::string scene_text(const std::string& invert) {
  return "%YAML:1.0\n"
         "deployment:\n"
         "  pipe_id: \"T-1\"\n"
         "  stage: \"lab\"\n"
         "pipe:\n"
         "  nominal_diameter_mm: 445\n"
         "  length_m: 2\n"
         "  roughness_mm: 0\n" +
         invert;
}

std::string error_of(const std::string& text) {
  try {
    parse_scene(text, "scene.yml");
  } catch (const DataError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(SimInvert, WaterIsALevelSurfaceWithItsDepthAlongThePipe) {
  const Scene s = parse_scene(scene_text("invert:\n  water: { depth_mm: 30, depth_end_mm: 50, from_m: 0.5, to_m: 1.5 }\n"),
                              "scene.yml");
  ASSERT_TRUE(s.invert.any());
  const ScenePipeSurface wall(s);
  const InvertSurface inv(s, wall);
  const double R = 222.5;
  EXPECT_DOUBLE_EQ(inv.water_depth_mm(0.4), 0);
  EXPECT_NEAR(inv.water_depth_mm(1.0), 40, 1e-9);
  // Straight down, and 20 deg off: (R - depth) / cos(20 deg), the plane y = R - depth.
  EXPECT_NEAR(inv.radius_mm(1.0, 180), R - 40, 1e-9);
  EXPECT_NEAR(inv.radius_mm(1.0, 200), (R - 40) / std::cos(20 * M_PI / 180), 1e-9);
  EXPECT_EQ(inv.kind(1.0, 200), InvertSurface::Kind::Water);
  // Above the waterline, before the water and at the crown: the wall.
  EXPECT_DOUBLE_EQ(inv.radius_mm(1.0, 120), wall.radius_mm(1.0, 120));
  EXPECT_DOUBLE_EQ(inv.radius_mm(0.4, 180), wall.radius_mm(0.4, 180));
  EXPECT_DOUBLE_EQ(inv.radius_mm(1.0, 0), wall.radius_mm(1.0, 0));
  EXPECT_EQ(inv.kind(1.0, 120), InvertSurface::Kind::Wall);
  // The bounds hold the floor, and the water's colour is its own.
  EXPECT_LE(inv.min_radius_mm(), R - 50);
  EXPECT_LE(inv.radius_bounds(0.9, 1.1, 170, 20).min_mm, R - 40);
  EXPECT_NEAR(inv.appearance(1.0, 180).ir_reflectance, 0.3, 1e-6);
}

TEST(SimInvert, DepositHasRampsARoughTopAndStandsOutOfShallowWater) {
  const Scene s = parse_scene(scene_text("invert:\n  water: { depth_mm: 10 }\n  sediment:\n"
                                         "    - { chainage_m: 1.0, length_mm: 400, height_mm: 25, ramp_mm: 100 }\n"),
                              "scene.yml");
  const ScenePipeSurface wall(s);
  const InvertSurface inv(s, wall);
  EXPECT_NEAR(inv.sediment_height_mm(1.0), 25, 1e-9);
  EXPECT_NEAR(inv.sediment_height_mm(1.15), 12.5, 1e-9);  // half-way up the ramp
  EXPECT_DOUBLE_EQ(inv.sediment_height_mm(1.25), 0);
  EXPECT_EQ(inv.kind(1.0, 180), InvertSurface::Kind::Deposit);
  EXPECT_EQ(inv.kind(0.5, 180), InvertSurface::Kind::Water);
  // The top is rough: 1.5 mm RMS by default, so within a few mm of 25 and not flat.
  double lo = 1e9, hi = -1e9;
  for (int k = 0; k < 40; ++k) {
    const double level = 222.5 - inv.radius_mm(0.95 + 0.0025 * k, 180);
    lo = std::min(lo, level), hi = std::max(hi, level);
  }
  EXPECT_GT(lo, 25 - 8);
  EXPECT_LT(hi, 25 + 8);
  EXPECT_GT(hi - lo, 1.0);
}

TEST(SimInvert, KeysCheckedWithTheirPath) {
  EXPECT_NE(error_of(scene_text("invert:\n  water: { depth_mm: 300 }\n")).find("invert.water.depth_mm"), std::string::npos);
  EXPECT_NE(error_of(scene_text("invert:\n  water: { dept_mm: 3 }\n")).find("did you mean 'invert.water.depth_mm'"), std::string::npos)
      << error_of(scene_text("invert:\n  water: { dept_mm: 3 }\n"));
  EXPECT_NE(error_of(scene_text("invert:\n  sediment:\n    - { chainage_m: 3, length_mm: 100, height_mm: 5 }\n"))
                .find("outside the pipe"),
            std::string::npos);
  EXPECT_NE(error_of(scene_text("invert:\n  sediment:\n    - { chainage_m: 1, length_mm: 100, height_mm: 5, "
                                "roughness_mm: 4 }\n"))
                .find("roughness_mm"),
            std::string::npos);
  EXPECT_EQ(error_of(scene_text("")), "");
}

TEST(SimScenePlain, TexturePoorStretchHasAUniformColour) {
  const Scene s = parse_scene(scene_text("colour:\n  plain:\n    - { from_m: 0.5, to_m: 1.0 }\n"), "scene.yml");
  ASSERT_EQ(s.colour.plain.size(), 1u);
  const ScenePipeSurface wall(s);
  double lo_in = 1, hi_in = 0, lo_out = 1, hi_out = 0;
  for (int k = 0; k < 200; ++k) {
    const double clock = 1.8 * k;
    const float in = wall.appearance(0.75 + 0.001 * k, clock).rgb[0], out = wall.appearance(1.5 + 0.001 * k, clock).rgb[0];
    lo_in = std::min(lo_in, double(in)), hi_in = std::max(hi_in, double(in));
    lo_out = std::min(lo_out, double(out)), hi_out = std::max(hi_out, double(out));
  }
  EXPECT_EQ(lo_in, hi_in) << "texture left in the plain stretch";
  EXPECT_NEAR(lo_in, 0.55, 1e-6);  // the base colour's red
  EXPECT_GT(hi_out - lo_out, 0.05) << "the wall outside lost its texture";
  EXPECT_NE(error_of(scene_text("colour:\n  plain:\n    - { from_m: 1.0, to_m: 0.5 }\n")).find("colour.plain[0].to_m"),
            std::string::npos)
      << error_of(scene_text("colour:\n  plain:\n    - { from_m: 1.0, to_m: 0.5 }\n"));
}

}}  // namespace PIPESCAN_TEST_UNIT
