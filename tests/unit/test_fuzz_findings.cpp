// What the fuzz targets and the sanitizer build (tests/fuzz/, docs/reliability.md) found: inputs
// that crashed or hung a reader or escaped it as an exception other than DataError (each must
// now be a DataError naming the file; the input made here, minimised from the fuzzer's), and
// results that depended on the compiler.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <sstream>
#include <string>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/ply.hpp"
#include "pipescan/profile/raycast.hpp"
#include "pipescan/sim/pipesim.hpp"
#include "pipescan/sim/scene.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {

// Runs f, which must throw a DataError whose message names `path`.
template <class F>
::testing::AssertionResult data_error_naming(const std::string& path, F&& f) {
  try {
    f();
  } catch (const DataError& e) {
    if (std::string(e.what()).find(path) == std::string::npos)
      return ::testing::AssertionFailure() << "DataError without the path: " << e.what();
    return ::testing::AssertionSuccess();
  } catch (const std::exception& e) {
    return ::testing::AssertionFailure() << "not a DataError: " << typeid(e).name() << ": " << e.what();
  }
  return ::testing::AssertionFailure() << "no error";
}

}  // namespace

// OpenCV's YAML parser threw std::length_error (basic_string::_M_create) on an indented key
// followed by a bare ':' (fuzz_stereo_yml, fuzz_scene_yml).
TEST(FuzzFindings, YamlMalformedKeyIsADataError) {
  test::TempDir dir;
  const std::string text = "%YAML:1.0\n   s:3\n   :";
  const std::string path = dir.file("stereo.yml");
  test::write_file(path, text);
  EXPECT_TRUE(data_error_naming(path, [&] { deploy::read_stereo_yml(path); }));
  EXPECT_TRUE(data_error_naming(path, [&] { deploy::read_deployment_yml(path); }));
  EXPECT_TRUE(data_error_naming(path, [&] { sim::parse_scene(text, path); }));
}

// OpenCV's YAML parser looped for ever on a document marker with text after it, then a plain
// scalar line and a "-" (fuzz_deployment_yml, a 184-byte deployment.yml hung every tool).
TEST(FuzzFindings, YamlDocumentMarkerWithTextIsADataErrorNotAHang) {
  test::TempDir dir;
  const std::string path = dir.file("deployment.yml");
  for (const std::string text : {"%YAML:1.0\n---t:t\nA%\n-", "%YAML:1.0\n  --- t: t\nA#\n- x\n"}) {
    test::write_file(path, text);
    EXPECT_TRUE(data_error_naming(path, [&] { deploy::read_deployment_yml(path); })) << text;
    EXPECT_TRUE(data_error_naming(path, [&] { deploy::read_stereo_yml(path); })) << text;
    EXPECT_TRUE(data_error_naming(path, [&] { sim::parse_scene(text, path); })) << text;
  }
  // What OpenCV writes (a marker alone, or with a comment) still reads.
  test::write_file(path, "%YAML:1.0\n---   # doc\npipe_id: \"P\"\nstage: \"lab\"\ndate: \"2026-01-01\"\n"
                         "nominal_diameter_mm: 445\nstart_chainage_m: 0\ndirection: 1\n");
  EXPECT_EQ(deploy::read_deployment_yml(path).pipe_id, "P");
}

// pipesim's RFID run drew random numbers in an unspecified order (the two arguments of a
// complex normal, the two halves of a stray tag's EPC): clang's build simulated other tags than
// GCC's (SimRfid.InterAntennaCorrelationAboutHalf failed under clang). Now sequenced as GCC did,
// so these bytes are the same with either compiler.
TEST(FuzzFindings, PipesimRfidDoesNotDependOnTheCompiler) {
  test::TempDir dir;
  sim::PipesimOptions opt;
  opt.no_truth_maps = true;
  opt.threads = 1;
  sim::run_pipesim(std::string(PIPESCAN_SOURCE_DIR) + "/samples/scenes/lab-rfid-5m.yml", dir.file("run"), opt);
  const std::string tags = test::read_file(dir.file("run/truth/tags.csv"));
  EXPECT_NE(tags.find("\nF5F54580D631A9F9E8248DF2,3.2507,"), std::string::npos) << tags;
  const std::string reads = test::read_file(dir.file("run/rfid/reads.csv"));
  EXPECT_EQ(reads.substr(0, reads.find('\n', reads.find('\n') + 1) + 1),
            "t_s,epc,antenna,rssi_dbm,phase_rad,freq_khz\n"
            "0.023389259699140505,E28011606000020000000001,1,-56.5,3.8090170944130533,907750\n");
}

// raycast's points.ply reader cast colour values to uchar whatever their type: a float colour
// outside 0..255 (or NaN) was undefined behaviour (fuzz_points_ply, UBSan). Now clamped.
TEST(FuzzFindings, RaycastClampsFloatColoursOutOfRange) {
  test::TempDir dir;
  const std::string dep = dir.file("dep");
  test::write_file(dep + "/frames/left/.keep", "");
  test::write_file(dep + "/frames/right/.keep", "");
  deploy::DeploymentMeta meta;
  meta.pipe_id = "FUZZ";
  meta.stage = "lab";
  meta.date = "2026-01-01";
  meta.nominal_diameter_mm = 445;
  deploy::write_deployment_yml(dep + "/deployment.yml", meta);
  deploy::write_frames_csv(dep + "/frames/frames.csv", {{0, 0.0}});
  deploy::write_odometry_csv(dep + "/odometry/encoder.csv", {{0.0, 0.0}, {1.0, 0.1}});
  // One ring of 720 points, 220 mm round the optical axis at 300 mm, colours 300, -5 and NaN.
  std::ostringstream ply;
  const int n = 720;
  ply << "ply\nformat binary_little_endian 1.0\nelement vertex " << n
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty float red\nproperty float green\n"
         "property float blue\nproperty float frame\nproperty float confidence\nend_header\n";
  std::string body;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * 3.14159265358979 * i / n;
    const float v[8] = {float(220 * std::cos(a)), float(220 * std::sin(a)), 300.0f, 300.0f, -5.0f, std::nanf(""), 0.0f, 1.0f};
    body.append(reinterpret_cast<const char*>(v), sizeof v);
  }
  test::write_file(dir.file("points.ply"), ply.str() + body);
  profile::RaycastOptions opt;
  opt.orientation = "none";
  opt.roll = "none";
  opt.no_cloud = true;
  profile::run_raycast(dep, dir.file("points.ply"), dir.file("rings"), opt);
  std::istringstream prof(test::read_file(dir.file("rings/profiles.csv")));
  std::string line;
  std::getline(prof, line);
  ASSERT_EQ(line, "frame,ray,clock_deg,radius_mm,deviation_mm,confidence,axial_mm,red,green,blue");
  int valid = 0;
  while (std::getline(prof, line)) {
    if (line.find(",,") != std::string::npos) continue;  // an invalid ray: grey 128
    ++valid;
    ASSERT_EQ(line.substr(line.size() - 8), ",255,0,0") << line;
  }
  EXPECT_GT(valid, 900);
}

// A PLY element without properties but a count of 2^64 - 1 kept read_ply looping over empty
// records (fuzz_ply: a 140-byte file, timeout). Without the fix this test does not end.
TEST(FuzzFindings, PlyElementWithoutPropertiesIsSkipped) {
  test::TempDir dir;
  const std::string path = dir.file("hang.ply");
  test::write_file(path,
                   "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
                   "element junk 18446744073709551615\nend_header\n1 2 3\n");
  const io::PlyData d = io::read_ply(path);
  ASSERT_EQ(d.xyz.size(), 1u);
  EXPECT_EQ(d.xyz[0][2], 3.0f);
}

}}  // namespace PIPESCAN_TEST_UNIT
