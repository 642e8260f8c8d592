// Inputs the fuzz targets (tests/fuzz/, docs/reliability.md) found to crash or hang a reader,
// or to escape it as an exception other than DataError: each must now be a DataError naming
// the file. One test per finding, the input made here (minimised by hand from the fuzzer's).
#include <gtest/gtest.h>

#include <string>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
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
