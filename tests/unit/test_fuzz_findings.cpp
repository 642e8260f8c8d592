// What the fuzz targets and the sanitizer build (tests/fuzz/, docs/reliability.md) found: inputs
// that crashed or hung a reader or escaped it as an exception other than DataError (each must
// now be a DataError naming the file; the input made here, minimised from the fuzzer's), and
// results that depended on the compiler.
#include <gtest/gtest.h>

#include <string>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/sim/pipesim.hpp"
#include "pipescan/sim/scene.hpp"
#include "test_support.hpp"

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
