// Input bounds (docs/layout.md, limits): nesting depth and size of every parsed document.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/png.hpp"
#include "pipescan/io/read_file.hpp"
#include "pipescan/io/text_bounds.hpp"
#include "pipescan/io/yaml_text.hpp"
#include "pipescan/report/summary.hpp"
#include "pipescan/rfid/gp_model.hpp"
#include "pipescan/sim/render.hpp"
#include "pipescan/sim/scene.hpp"
#include "test_support.hpp"

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

std::string repeat(const std::string& s, size_t n) {
  std::string out;
  for (size_t i = 0; i < n; ++i) out += s;
  return out;
}

const std::string kMeta =
    "%YAML:1.0\npipe_id: \"T-1\"\nstage: \"pre\"\ndate: \"2026-12-23\"\nnominal_diameter_mm: 445\n"
    "start_chainage_m: 0\ndirection: 1\n";

std::string too_deep(const std::string& path, long line, const char* kinds) {
  return path + ":" + std::to_string(line) + ": at most 64 levels of nesting (" + kinds +
         "), got deeper: not a document pipescan reads (its own files need fewer than 10)";
}
constexpr const char* kYamlKinds = "indentation, keys, '- ' items, '[' and '{'";
constexpr const char* kJsonKinds = "'[' and '{'";

}  // namespace

// ---------- nesting depth and size of YAML and JSON documents ----------

TEST(TextBounds, DeepYamlIsRefusedWithItsLineBeforeOpenCvParsesIt) {
  test::TempDir t;
  const std::string p = t.file("deployment.yml");
  // The 100 KB file of 50 000 '[' that crashed every tool (SIGSEGV in OpenCV's recursive parser).
  test::write_file(p, kMeta + "liner: " + repeat("[", 50000) + "\n");
  EXPECT_EQ(test::data_error([&] { deploy::read_deployment_yml(p); }), too_deep(p, 8, kYamlKinds));
  // Block sequences on one line and a staircase of indentation: the same limit.
  test::write_file(p, kMeta + "liner: " + repeat("- ", 50000) + "x\n");
  EXPECT_EQ(test::data_error([&] { deploy::read_deployment_yml(p); }), too_deep(p, 8, kYamlKinds));
  std::string stairs = kMeta + "liner:\n";
  for (int i = 1; i <= 80; ++i) stairs += std::string(size_t(i), ' ') + "k" + std::to_string(i) + ":\n";
  test::write_file(p, stairs);
  EXPECT_EQ(test::data_error([&] { deploy::read_deployment_yml(p); }), too_deep(p, 8 + 64, kYamlKinds));
  // Across lines, brackets count until they close.
  test::write_file(p, kMeta + "liner:\n" + repeat("  [\n", 70));
  EXPECT_EQ(test::data_error([&] { deploy::read_deployment_yml(p); }), too_deep(p, 8 + 63, kYamlKinds));
}

TEST(TextBounds, YamlWithinTheLimitReadsAsBefore) {
  // Brackets inside quotes and comments are text, not nesting.
  test::TempDir t;
  const std::string p = t.file("deployment.yml");
  test::write_file(p, kMeta + "liner: \"" + repeat("[", 200) + "\"  # " + repeat("{", 200) + "\n");
  EXPECT_EQ(deploy::read_deployment_yml(p).liner, repeat("[", 200));
  EXPECT_NO_THROW(io::check_yaml_nesting(p, "%YAML:1.0\na: [" + repeat("[", 62) + repeat("]", 63) + "\n"));
  EXPECT_THROW(io::check_yaml_nesting(p, "%YAML:1.0\na: [" + repeat("[", 63) + repeat("]", 64) + "\n"), DataError);
  // Every sample scene and a calibration pass (the limit is far above pipescan's own files).
  for (const auto& e : fs::directory_iterator(test::source_dir() + "/samples/scenes"))
    EXPECT_NO_THROW(sim::load_scene(e.path().string())) << e.path();
  deploy::write_stereo_yml(t.file("stereo.yml"), sim::default_rig(60, 100, 320, 180));
  EXPECT_NO_THROW(deploy::read_stereo_yml(t.file("stereo.yml")));
}

TEST(TextBounds, DeepSceneIsRefused) {
  const std::string text = test::read_file(test::source_dir() + "/samples/scenes/lab-445.yml");
  const std::string deep = text + "extra: " + repeat("{a: ", 100) + "\n";
  const long line = long(std::count(text.begin(), text.end(), '\n')) + 1;
  EXPECT_EQ(test::data_error([&] { sim::parse_scene(deep, "scene.yml"); }), too_deep("scene.yml", line, kYamlKinds));
}

TEST(TextBounds, OversizedYamlIsRefusedBeforeItIsRead) {
  test::TempDir t;
  const std::string p = t.file("deployment.yml");
  test::write_file(p, kMeta + "liner: \"" + std::string(io::kMaxYamlBytes, 'x') + "\"\n");
  const auto size = fs::file_size(p);
  EXPECT_EQ(test::data_error([&] { deploy::read_deployment_yml(p); }),
            p + ": a file of at most 16777216 bytes (a YAML document), got " + std::to_string(size) + " bytes");
  // Text from elsewhere (parse_scene) is held to the same size.
  EXPECT_EQ(test::data_error([&] { io::check_yaml_bounds("s.yml", test::read_file(p)); }),
            "s.yml: a YAML document of at most 16777216 bytes, got " + std::to_string(size));
}

TEST(TextBounds, DeepJsonIsRefusedWithItsLine) {
  test::TempDir t;
  const std::string p = t.file("model.json");
  test::write_file(p, "{\n\"format\": \"pipescan-rfid-gp-model\",\n\"x\": " + repeat("[", 100000) + repeat("]", 100000) + "}\n");
  EXPECT_EQ(test::data_error([&] { rfid::GpModel::load(p); }), too_deep(p, 3, kJsonKinds));
  EXPECT_EQ(test::data_error([&] { report::read_json_object(p); }), too_deep(p, 3, kJsonKinds));
  // Brackets in strings (with escaped quotes) are not nesting.
  EXPECT_NO_THROW(io::check_json_nesting(p, "{\"a\": \"\\\"" + repeat("[", 500) + "\"}"));
  EXPECT_NO_THROW(io::check_json_nesting(p, repeat("[", 64) + repeat("]", 64)));
  EXPECT_THROW(io::check_json_nesting(p, repeat("[", 65) + repeat("]", 65)), DataError);
}

TEST(TextBounds, ReadFileStopsAtTheLimitOnAPipe) {
  // /dev/zero never ends: the limit, not the memory, stops the read.
  EXPECT_EQ(test::data_error([] { io::read_file("/dev/zero", 1000, "a test"); }),
            "/dev/zero: a file of at most 1000 bytes (a test), got more");
}
