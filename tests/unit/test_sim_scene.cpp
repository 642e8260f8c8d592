// pipesim scenes: strict parsing with exact messages, and the wall they describe (defect
// heights at their centres, ovality, liner, colour), plus the pipe-frame helpers.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "pipescan/core/error.hpp"
#include "pipescan/sim/scene.hpp"
#include "pipescan/sim/scene_surface.hpp"
#include "pipescan/sim/world.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using namespace pipescan::sim;
namespace fs = std::filesystem;

namespace {

const std::string kHead =
    "%YAML:1.0\n"
    "deployment:\n"
    "  pipe_id: \"T-1\"\n"
    "  stage: \"lab\"\n";

// A small valid scene; `pipe_extra` goes into pipe:, `rest` after it.
std::string scene_text(const std::string& pipe_extra = "", const std::string& rest = "") {
  return kHead +
         "pipe:\n"
         "  nominal_diameter_mm: 445\n"
         "  length_m: 2\n" +
         pipe_extra + rest;
}

// The message parse_scene throws for `text` ("" when it does not throw).
std::string error_of(const std::string& text) {
  try {
    parse_scene(text, "scene.yml");
  } catch (const DataError& e) {
    return e.what();
  }
  return "";
}

Scene smooth(const std::string& rest, const std::string& pipe_extra = "  roughness_mm: 0\n") {
  return parse_scene(scene_text(pipe_extra, rest), "scene.yml");
}

}  // namespace

// ---------------------------------------------------------------- parsing

TEST(SimScene, MinimalSceneGetsDocumentedDefaults) {
  Scene s = parse_scene(scene_text(), "scene.yml");
  EXPECT_EQ(s.pipe_id, "T-1");
  EXPECT_EQ(s.stage, "lab");
  EXPECT_EQ(s.date, "2026-01-01");
  EXPECT_DOUBLE_EQ(s.pipe.major_mm, 445);
  EXPECT_DOUBLE_EQ(s.pipe.minor_mm, 445);
  EXPECT_DOUBLE_EQ(s.pipe.roughness_mm, 0.15);
  EXPECT_EQ(s.robot.facing, 1);
  EXPECT_DOUBLE_EQ(s.robot.start_chainage_m, 0);
  ASSERT_EQ(s.robot.segments.size(), 1u);
  EXPECT_DOUBLE_EQ(s.robot.segments[0].speed_mps, 0.2);
  EXPECT_DOUBLE_EQ(s.robot.segments[0].distance_m, 1.7);
  EXPECT_EQ(s.robot.pulses_per_rev, 2400);
  EXPECT_DOUBLE_EQ(s.cameras.fps, 30);
  EXPECT_EQ(s.cameras.width, 1280);
  EXPECT_TRUE(s.cameras.frames);
  EXPECT_FALSE(s.rfid.enabled);
  EXPECT_FALSE(s.lined());
  deploy::DeploymentMeta m = deployment_meta(s);
  EXPECT_EQ(m.direction, 1);
  EXPECT_DOUBLE_EQ(m.nominal_diameter_mm, 445);
  EXPECT_EQ(m.liner, "");
}

TEST(SimScene, UnknownKeysAreNamedWithTheirPath) {
  EXPECT_EQ(error_of(kHead + "pipe:\n  diamter_mm: 445\n  length_m: 2\n"),
            "scene.yml: unknown key 'pipe.diamter_mm' (expected one of: nominal_diameter_mm, length_m, chainage0_m, "
            "ovality, geometry_seed, roughness_mm, roughness_length_mm)");
  EXPECT_EQ(error_of(kHead + "pipe:\n  nominal_diameter_mm: 445\n  lenght_m: 2\n"),
            "scene.yml: unknown key 'pipe.lenght_m' (did you mean 'pipe.length_m'?)");
  EXPECT_EQ(error_of(scene_text("", "pipes:\n  x: 1\n")),
            "scene.yml: unknown key 'pipes' (did you mean 'pipe'?)");
  EXPECT_EQ(error_of(scene_text("", "defects:\n  - { type: bump, chainage_m: 1, clock_deg: 0, length_mm: 50, "
                                    "width_mm: 50, hieght_mm: 3 }\n")),
            "scene.yml: unknown key 'defects[0].hieght_mm' (did you mean 'defects[0].height_mm'?)");
  EXPECT_EQ(error_of(scene_text("  ovality: { major_mm: 446, minor_mm: 444, axis_dg: 3 }\n")),
            "scene.yml: unknown key 'pipe.ovality.axis_dg' (did you mean 'pipe.ovality.axis_deg'?)");
}

TEST(SimScene, BadValuesGetExactMessages) {
  auto pipe = [](const std::string& d) {
    return kHead + "pipe:\n  nominal_diameter_mm: " + d + "\n  length_m: 2\n";
  };
  EXPECT_EQ(error_of(pipe("-445")), "scene.yml: key 'pipe.nominal_diameter_mm': expected a diameter > 0 mm, got -445");
  EXPECT_EQ(error_of(pipe("0")), "scene.yml: key 'pipe.nominal_diameter_mm': expected a diameter > 0 mm, got 0");
  EXPECT_EQ(error_of(pipe("5000")),
            "scene.yml: key 'pipe.nominal_diameter_mm': expected a diameter in [100, 3000] mm, got 5000");
  EXPECT_EQ(error_of(pipe("\"big\"")),
            "scene.yml: key 'pipe.nominal_diameter_mm': expected a number, got a string 'big'");
  EXPECT_EQ(error_of(pipe("[ 1, 2 ]")),
            "scene.yml: key 'pipe.nominal_diameter_mm': expected a number, got a sequence");
  EXPECT_EQ(error_of(kHead + "pipe:\n  nominal_diameter_mm: 445\n"), "scene.yml: missing key 'pipe.length_m'");
  EXPECT_EQ(error_of("%YAML:1.0\npipe:\n  nominal_diameter_mm: 445\n  length_m: 2\n"),
            "scene.yml: missing key 'deployment'");
  EXPECT_EQ(error_of(kHead + "pipe:\n  nominal_diameter_mm: 445\n  length_m: 2\n  length_m: 3\n"),
            "scene.yml: key 'pipe.length_m' appears more than once");
  EXPECT_EQ(error_of(scene_text("  ovality: { major_mm: 440, minor_mm: 450 }\n")),
            "scene.yml: key 'pipe.ovality.minor_mm': expected minor_mm <= major_mm (440), got 450");
  EXPECT_EQ(error_of("pipe:\n  length_m: 2\n"),
            "scene.yml: not a valid OpenCV YAML scene: no %YAML:1.0 header on the first line");
  EXPECT_EQ(error_of(""), "scene.yml: not a valid OpenCV YAML scene: empty file");
}

TEST(SimScene, DeploymentSection) {
  auto with = [](const std::string& dep) {
    return "%YAML:1.0\ndeployment:\n" + dep + "pipe:\n  nominal_diameter_mm: 445\n  length_m: 2\n";
  };
  EXPECT_EQ(error_of(with("  pipe_id: \"A\"\n  stage: \"before\"\n")),
            "scene.yml: key 'deployment.stage': expected pre, post, survey or lab, got 'before'");
  EXPECT_EQ(error_of(with("  pipe_id: \"A\"\n  stage: \"lab\"\n  date: \"3/11/2026\"\n")),
            "scene.yml: key 'deployment.date': expected a date YYYY-MM-DD, got '3/11/2026'");
  EXPECT_EQ(error_of(with("  pipe_id: A   # the id\n  stage: \"lab\"\n")),
            "scene.yml: key 'deployment.pipe_id': the value 'A   # the id' has a comment in it: quote the string "
            "(\"...\") before a comment");
  EXPECT_EQ(error_of(with("  pipe_id: \"A\"\n  stage: \"post\"\n")),
            "scene.yml: key 'deployment.stage': stage 'post' needs a 'liner' section");
}

TEST(SimScene, DefectsAreValidated) {
  auto defect = [](const std::string& d) { return error_of(scene_text("", "defects:\n  - " + d + "\n")); };
  EXPECT_EQ(error_of(scene_text("", "defects:\n  - { type: bump, chainage_m: 1, clock_deg: 0, length_mm: 50, "
                                    "width_mm: 50, height_mm: 3 }\n  - { type: plate, chainage_m: 2.5, clock_deg: 0, "
                                    "length_mm: 50, width_mm: 50, height_mm: 3 }\n")),
            "scene.yml: key 'defects[1].chainage_m': 2.5 m is outside the pipe (chainage 0..2 m)");
  EXPECT_EQ(defect("{ type: crack, chainage_m: 1, clock_deg: 0, length_mm: 50, width_mm: 50, height_mm: 3 }"),
            "scene.yml: key 'defects[0].type': expected bump, dimple, wrinkle, fold, joint or plate, got 'crack'");
  EXPECT_EQ(defect("{ type: bump, profile: square, chainage_m: 1, clock_deg: 0, length_mm: 50, width_mm: 50, "
                   "height_mm: 3 }"),
            "scene.yml: key 'defects[0].profile': expected cosine, flat or triangle, got 'square'");
  EXPECT_EQ(defect("{ type: bump, chainage_m: 1, clock_deg: 0, length_mm: 50, width_mm: 50, height_mm: -3 }"),
            "scene.yml: key 'defects[0].height_mm': expected a height in (0, 50] mm, got -3");
  EXPECT_EQ(defect("{ type: bump, chainage_m: 1, clock_deg: 360, length_mm: 50, width_mm: 50, height_mm: 3 }"),
            "scene.yml: key 'defects[0].clock_deg': expected a clock angle in [0, 360) deg, got 360");
  EXPECT_EQ(defect("{ type: bump, chainage_m: 1, clock_deg: 0, length_mm: 0, width_mm: 50, height_mm: 3 }"),
            "scene.yml: key 'defects[0].length_mm': expected a value > 0 mm, got 0");
  EXPECT_EQ(defect("{ type: bump, chainage_m: 1, clock_deg: 0, length_mm: 50, height_mm: 3 }"),
            "scene.yml: missing key 'defects[0].width_mm'");
  EXPECT_EQ(defect("{ type: joint, chainage_m: 1, clock_deg: 0, length_mm: 20, height_mm: 3 }"),
            "scene.yml: key 'defects[0].clock_deg': a joint is a full-circumference groove: remove clock_deg");
  EXPECT_EQ(defect("{ type: bump, chainage_m: 1, clock_deg: 0, length_mm: 50, width_mm: 50, height_mm: 3, waves: 2 }"),
            "scene.yml: key 'defects[0].waves': only wrinkles and folds have waves");
  EXPECT_EQ(error_of(scene_text("", "defects:\n  type: bump\n")),
            "scene.yml: key 'defects': expected a sequence of maps (\"- key: value\" items), got a map");
}

TEST(SimScene, RobotPathMustStayInThePipe) {
  EXPECT_EQ(error_of(scene_text("", "robot:\n  start_chainage_m: 1.5\n  travel_m: 1\n")),
            "scene.yml: key 'robot': the camera's path spans chainage 1.500..2.500 m, outside the pipe (chainage 0..2 m)");
  EXPECT_EQ(error_of(scene_text("", "robot:\n  facing: -1\n  start_chainage_m: 0.5\n  travel_m: 1\n")),
            "scene.yml: key 'robot': the camera's path spans chainage -0.500..0.500 m, outside the pipe (chainage 0..2 m)");
  EXPECT_EQ(error_of(scene_text("", "robot:\n  facing: 2\n")), "scene.yml: key 'robot.facing': expected 1 or -1, got 2");
  EXPECT_EQ(error_of(scene_text("", "robot:\n  speed_mps: 0.2\n  segments:\n    - { speed_mps: 0.2, distance_m: 1 }\n")),
            "scene.yml: key 'robot.speed_mps': give either segments or speed_mps and travel_m, not both");
  EXPECT_EQ(error_of(scene_text("", "robot:\n  segments:\n    - { speed_mps: 0.2, distance_m: 1, duration_s: 3 }\n")),
            "scene.yml: key 'robot.segments[0]': expected exactly one of distance_m and duration_s");
  EXPECT_EQ(error_of(scene_text("", "robot:\n  segments:\n    - { speed_mps: 0, distance_m: 1 }\n")),
            "scene.yml: key 'robot.segments[0].distance_m': a zero-speed segment (a pause) needs duration_s, not "
            "distance_m");
  EXPECT_EQ(error_of(scene_text("", "robot:\n  speed_mps: 5\n")),
            "scene.yml: key 'robot.speed_mps': expected a speed in [-2, 2] m/s, got 5");
  EXPECT_EQ(error_of(scene_text("", "robot:\n  laser_meter: \"yes\"\n")),
            "scene.yml: key 'robot.laser_meter': expected true, false, 1 or 0, got a string 'yes'");
  // A reversing segment that stays inside is fine.
  Scene s = parse_scene(scene_text("", "robot:\n  start_chainage_m: 0.5\n  segments:\n"
                                        "    - { speed_mps: 0.2, distance_m: 1 }\n"
                                        "    - { speed_mps: 0, duration_s: 1 }\n"
                                        "    - { speed_mps: -0.1, distance_m: 1.2 }\n"),
                        "scene.yml");
  EXPECT_EQ(s.robot.segments.size(), 3u);
}

TEST(SimScene, StageOverride) {
  Scene s = parse_scene(scene_text(), "scene.yml");
  EXPECT_THROW(set_stage(s, "later"), UsageError);
  try {
    set_stage(s, "post");
    FAIL() << "no error";
  } catch (const DataError& e) {
    EXPECT_STREQ(e.what(), "scene.yml: stage 'post' (from --stage) needs a 'liner' section in the scene");
  }
  Scene l = parse_scene(scene_text("", "liner:\n  thickness_mm: 5\n  name: \"CIPP\"\n"), "scene.yml");
  EXPECT_FALSE(l.lined());
  set_stage(l, "post");
  EXPECT_TRUE(l.lined());
  EXPECT_EQ(deployment_meta(l).liner, "CIPP");
  EXPECT_EQ(deployment_meta(l).stage, "post");
}

TEST(SimScene, RfidSection) {
  EXPECT_EQ(error_of(scene_text("", "rfid:\n  tags: { spacing_m: 1, count: 5, first_chainage_m: 0.5 }\n")),
            "scene.yml: key 'rfid.tags.count': 5 tags 1 m apart from 0.5 m do not fit in the pipe (ends at 2 m)");
  EXPECT_EQ(error_of(scene_text("", "rfid:\n  tags: { epc_prefix: \"E2XY\" }\n")),
            "scene.yml: key 'rfid.tags.epc_prefix': expected hex digits, got 'E2XY'");
  EXPECT_EQ(error_of(scene_text("", "rfid:\n  reads_per_s: 0\n")),
            "scene.yml: key 'rfid.reads_per_s': expected a value in [0.1, 10000] 1/s, got 0");
  Scene s = parse_scene(scene_text("  geometry_seed: 9\n", "rfid:\n  tags: { spacing_m: 0.5 }\n  antennas:\n"
                                                            "    - { offset_m: 0.2 }\n"),
                        "scene.yml");
  EXPECT_TRUE(s.rfid.enabled);  // a tags section switches it on
  EXPECT_EQ(s.rfid.reader.antennas.size(), 1u);
  EXPECT_EQ(s.rfid.reader.world_seed, 9u);  // the pipe's seed: same pattern for every run of this pipe
}

TEST(SimScene, SampleScenesParse) {
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(test::source_dir() + "/samples/scenes")) {
    if (e.path().extension() != ".yml") continue;
    ++n;
    EXPECT_NO_THROW(load_scene(e.path().string())) << e.path();
  }
  EXPECT_GE(n, 6u);
}

// ---------------------------------------------------------------- the wall

TEST(SimSurface, DefectCentresAreNominalMinusHeight) {
  Scene s = smooth(
      "defects:\n"
      "  - { type: plate, chainage_m: 0.3, clock_deg: 90, length_mm: 60, width_mm: 250, height_mm: 13 }\n"
      "  - { type: bump, chainage_m: 0.6, clock_deg: 358, length_mm: 80, width_mm: 80, height_mm: 5 }\n"
      "  - { type: bump, profile: triangle, chainage_m: 0.9, clock_deg: 225, length_mm: 110, width_mm: 110, "
      "height_mm: 15 }\n"
      "  - { type: dimple, chainage_m: 1.2, clock_deg: 0, length_mm: 80, width_mm: 80, height_mm: 4 }\n"
      "  - { type: wrinkle, chainage_m: 1.4, clock_deg: 315, length_mm: 90, width_mm: 150, height_mm: 3 }\n"
      "  - { type: fold, chainage_m: 1.6, clock_deg: 180, length_mm: 30, width_mm: 200, height_mm: 2 }\n"
      "  - { type: joint, chainage_m: 1.8, length_mm: 20, height_mm: 6 }\n");
  ScenePipeSurface w(s);
  const double R = 222.5;
  EXPECT_NEAR(w.radius_mm(0.3, 90), R - 13, 1e-9);
  EXPECT_NEAR(w.radius_mm(0.6, 358), R - 5, 1e-9);
  EXPECT_NEAR(w.radius_mm(0.9, 225), R - 15, 1e-9);
  EXPECT_NEAR(w.radius_mm(1.2, 0), R + 4, 1e-9);
  EXPECT_NEAR(w.radius_mm(1.4, 315), R - 3, 1e-9);   // the middle one of 3 ridges
  EXPECT_NEAR(w.radius_mm(1.6, 180), R - 2, 1e-9);
  for (double clock : {0.0, 77.0, 181.5, 359.9}) EXPECT_NEAR(w.radius_mm(1.8, clock), R + 6, 1e-9);
  // Shapes: a flat plate is flat inside its 1 mm edge ramp; the triangle falls linearly; the
  // cosine bump is half height at half its half-length; the wrinkle has 3 crests and 2 troughs.
  EXPECT_NEAR(w.radius_mm(0.3 + 0.028, 90), R - 13, 1e-9);
  EXPECT_NEAR(w.radius_mm(0.3 + 0.0295, 90), R - 6.5, 1e-9);
  EXPECT_NEAR(w.radius_mm(0.9 + 0.0275, 225), R - 7.5, 1e-9);
  EXPECT_NEAR(w.radius_mm(0.6 + 0.020, 358), R - 2.5, 1e-9);
  EXPECT_NEAR(w.radius_mm(1.4 + 0.030, 315), R - 3, 1e-9);
  EXPECT_NEAR(w.radius_mm(1.4 + 0.015, 315), R, 1e-9);
  // Clock angle wraps: the bump at 358 deg reaches across 0 deg (40 mm half-width = 10.3 deg).
  EXPECT_LT(w.radius_mm(0.6, 3), R - 1);
  // Outside every footprint: the plain wall.
  EXPECT_NEAR(w.radius_mm(0.3, 270), R, 1e-12);
  EXPECT_NEAR(w.radius_mm(0.35, 90), R, 1e-12);
  EXPECT_NEAR(w.radius_mm(-0.5, 90), R, 1e-12);  // beyond the pipe's ends the wall continues
  EXPECT_LE(w.min_radius_mm(), R - 15);
  EXPECT_GE(w.max_radius_mm(), R + 6);
}

TEST(SimSurface, OvalityIsAnEllipse) {
  Scene s = smooth("", "  roughness_mm: 0\n  ovality: { major_mm: 450, minor_mm: 440, axis_deg: 30 }\n");
  ScenePipeSurface w(s);
  EXPECT_NEAR(w.radius_mm(1, 30), 225, 1e-6);
  EXPECT_NEAR(w.radius_mm(1, 210), 225, 1e-6);
  EXPECT_NEAR(w.radius_mm(1, 120), 220, 1e-6);
  EXPECT_NEAR(w.radius_mm(1, 300), 220, 1e-6);
  // Between the axes, the polar ellipse r = ab / sqrt(b^2 cos^2 + a^2 sin^2).
  const double a = 225, b = 220, phi = 45 * M_PI / 180;
  EXPECT_NEAR(w.radius_mm(1, 75), a * b / std::sqrt(b * b * std::cos(phi) * std::cos(phi) + a * a * std::sin(phi) * std::sin(phi)),
              1e-6);
  EXPECT_NEAR(w.min_radius_mm(), 220, 1e-9);
  EXPECT_NEAR(w.max_radius_mm(), 225, 1e-9);
}

TEST(SimSurface, RoughnessHasTheConfiguredRmsAndBounds) {
  Scene s = parse_scene(scene_text("  roughness_mm: 0.2\n  geometry_seed: 4\n"), "scene.yml");
  ScenePipeSurface w(s);
  double sum = 0, sum2 = 0;
  int n = 0;
  for (int i = 0; i < 400; ++i)
    for (int j = 0; j < 360; ++j) {
      const double d = w.radius_mm(0.1 + i * 0.0043, j + 0.5) - 222.5;
      EXPECT_GE(d + 222.5, w.min_radius_mm());
      EXPECT_LE(d + 222.5, w.max_radius_mm());
      sum += d;
      sum2 += d * d;
      ++n;
    }
  const double mean = sum / n, rms = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(rms, 0.2, 0.03);
  EXPECT_NEAR(mean, 0, 0.03);
  // Same geometry seed -> the very same wall; another seed -> another wall.
  ScenePipeSurface again(s);
  EXPECT_EQ(again.radius_mm(0.77, 123.4), w.radius_mm(0.77, 123.4));
  Scene other = parse_scene(scene_text("  roughness_mm: 0.2\n  geometry_seed: 5\n"), "scene.yml");
  EXPECT_NE(ScenePipeSurface(other).radius_mm(0.77, 123.4), w.radius_mm(0.77, 123.4));
}

TEST(SimSurface, LinerIsSubtractedOnlyWhenPost) {
  const std::string rest =
      "defects:\n"
      "  - { type: bump, chainage_m: 1.0, clock_deg: 90, length_mm: 80, width_mm: 80, height_mm: 5 }\n"
      "liner:\n"
      "  thickness_mm: 4\n"
      "  variation_mm: 0.5\n"
      "  thin_spots:\n"
      "    - { chainage_m: 1.5, clock_deg: 180, length_mm: 100, width_mm: 100, thickness_mm: 1 }\n";
  Scene pre = smooth(rest);
  ScenePipeSurface wp(pre);
  EXPECT_FALSE(wp.lined());
  EXPECT_NEAR(wp.radius_mm(1.0, 90), 222.5 - 5, 1e-9);
  Scene post = pre;
  set_stage(post, "post");
  ScenePipeSurface w(post);
  EXPECT_TRUE(w.lined());
  double sum = 0;
  int n = 0;
  for (int i = 0; i < 200; ++i)
    for (int j = 0; j < 36; ++j) {
      const double c = 0.01 * i, k = 10.0 * j;
      const double t = w.liner_thickness_mm(c, k);
      EXPECT_NEAR(w.radius_mm(c, k), wp.radius_mm(c, k) - t, 1e-9);
      EXPECT_GE(w.radius_mm(c, k), w.min_radius_mm());
      sum += t;
      ++n;
    }
  EXPECT_NEAR(sum / n, 4, 0.3);
  EXPECT_NEAR(w.liner_thickness_mm(1.5, 180), 1, 1e-9);  // the thin spot's centre
  // The host pipe's defects show through the liner.
  EXPECT_NEAR(w.radius_mm(1.0, 90), 222.5 - 5 - w.liner_thickness_mm(1.0, 90), 1e-9);
}

TEST(SimSurface, ColourPatchesAndDarkSurfaces) {
  Scene s = smooth(
      "defects:\n"
      "  - { type: plate, chainage_m: 1.0, clock_deg: 90, length_mm: 60, width_mm: 60, height_mm: 14, "
      "rgb: [ 0.03, 0.03, 0.03 ], ir_reflectance: 0.03 }\n"
      "colour:\n"
      "  base_rgb: [ 0.5, 0.5, 0.5 ]\n"
      "  texture: 0\n"
      "  ir_reflectance: 0.8\n"
      "  ir_texture: 0\n"
      "  patches:\n"
      "    - { chainage_m: 0.5, clock_deg: 0, length_mm: 400, width_mm: 40, rgb: [ 0.8, 0.1, 0.1 ] }\n"
      "    - { chainage_m: 1.5, clock_deg: 180, length_mm: 100, width_mm: 100, rgb: [ 0.04, 0.04, 0.04 ], "
      "ir_reflectance: 0.04 }\n"
      "liner:\n"
      "  rgb: [ 0.7, 0.7, 0.9 ]\n"
      "  texture: 0\n");
  ScenePipeSurface w(s);
  SurfaceSample a = w.sample(0.5, 0);
  EXPECT_FLOAT_EQ(a.rgb[0], 0.8f);
  EXPECT_FLOAT_EQ(a.rgb[1], 0.1f);
  EXPECT_FLOAT_EQ(a.ir_reflectance, 0.8f);  // a patch keeps the wall's IR unless told
  EXPECT_FLOAT_EQ(w.sample(1.5, 180).ir_reflectance, 0.04f);
  EXPECT_FLOAT_EQ(w.sample(1.0, 90).ir_reflectance, 0.03f);
  EXPECT_FLOAT_EQ(w.sample(1.0, 90).rgb[2], 0.03f);
  EXPECT_NEAR(w.sample(1.0, 90).radius_mm, 222.5 - 14, 1e-9);
  EXPECT_FLOAT_EQ(w.sample(0.5, 90).rgb[0], 0.5f);
  // Lined: the host's paint is under the liner.
  Scene post = s;
  set_stage(post, "post");
  ScenePipeSurface wl(post);
  EXPECT_FLOAT_EQ(wl.sample(0.5, 0).rgb[0], 0.7f);
  EXPECT_FLOAT_EQ(wl.sample(0.5, 0).rgb[2], 0.9f);
  EXPECT_FLOAT_EQ(wl.sample(1.5, 180).ir_reflectance, 0.85f);
}

// ---------------------------------------------------------------- pipe frame

TEST(SimWorld, ClockAnglesAndWallPoints) {
  EXPECT_NEAR(clock_deg_of(wall_point(0, 0, 100)), 0, 1e-12);  // crown: -y
  EXPECT_NEAR(wall_point(0, 0, 100).y(), -100, 1e-12);
  EXPECT_NEAR(wall_point(0, 90, 100).x(), 100, 1e-12);  // 3 o'clock: +x
  EXPECT_NEAR(wall_point(2.5, 180, 100).y(), 100, 1e-12);
  EXPECT_NEAR(wall_point(2.5, 180, 100).z(), 2500, 1e-12);
  for (double k : {0.0, 12.5, 90.0, 179.0, 181.0, 270.0, 359.5}) EXPECT_NEAR(clock_deg_of(wall_point(1, k, 200)), k, 1e-9);
  EXPECT_FALSE(std::signbit(clock_deg_of(Eigen::Vector3d(-0.0, -5, 0))));
}

TEST(SimWorld, PipeFromCamera) {
  RobotPose p;
  p.chainage_m = 1.5;
  p.lateral_x_mm = 3;
  p.lateral_y_mm = -2;
  Eigen::Isometry3d T = pipe_from_camera(p);
  EXPECT_TRUE(T.linear().isApprox(Eigen::Matrix3d::Identity()));
  EXPECT_TRUE(T.translation().isApprox(Eigen::Vector3d(3, -2, 1500)));
  p.facing = -1;
  T = pipe_from_camera(p);
  // Facing back: the optical axis looks toward decreasing chainage, x toward 9 o'clock, y still down.
  EXPECT_TRUE((T.linear() * Eigen::Vector3d::UnitZ()).isApprox(-Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE((T.linear() * Eigen::Vector3d::UnitX()).isApprox(-Eigen::Vector3d::UnitX()));
  EXPECT_TRUE((T.linear() * Eigen::Vector3d::UnitY()).isApprox(Eigen::Vector3d::UnitY()));
  // Yaw turns the optical axis toward 3 o'clock (about y, down); pitch raises it (about x).
  RobotPose y;
  y.yaw_deg = 10;
  const Eigen::Vector3d zy = pipe_from_camera(y).linear() * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(zy.x(), std::sin(10 * M_PI / 180), 1e-12);
  RobotPose q;
  q.pitch_deg = 10;
  const Eigen::Vector3d zq = pipe_from_camera(q).linear() * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(zq.y(), -std::sin(10 * M_PI / 180), 1e-12);
}

}}  // namespace PIPESCAN_TEST_UNIT
