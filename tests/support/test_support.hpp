#pragma once
// Helpers shared by the test suites: scratch folders, writing small files, running tools.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <functional>
#include <string>
#include <vector>

namespace pipescan::test {

// A fresh empty directory under the build tree's temp area, removed at destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::string& path() const { return path_; }
  std::string file(const std::string& rel) const { return path_ + "/" + rel; }

 private:
  std::string path_;
};

// Writes `content` byte for byte (creating parent directories).
void write_file(const std::string& path, const std::string& content);
std::string read_file(const std::string& path);

struct RunResult {
  int exit_code = -1;
  std::string out, err;
};
// Runs a pipescan tool from the build's bin/ with a shell-quoted argument string.
RunResult run_tool(const std::string& tool, const std::string& args);
// Runs any shell command, capturing stdout and stderr.
RunResult run_shell(const std::string& command);
// True when `program` is on PATH (for optional peer checks such as meshlabserver).
bool have_program(const std::string& program);
// The first python3 on PATH that imports every module of `modules` (its path), or "": the
// Debian peer modules (python3-vtk9, python3-sklearn) belong to /usr/bin/python3, which another
// python3 earlier on PATH (pyenv, a virtualenv) may hide.
std::string python3_with(const std::vector<std::string>& modules);
// The programs of `programs` that are not on PATH, space-separated ("" when all are).
std::string missing_programs(const std::vector<std::string>& programs);

// Skips the calling test, naming what is missing and what to install, unless every program is
// on PATH. A macro because gtest's skip is a return from the function it is written in: it
// must expand in the test body, not in a helper (which would return and let the test run on).
#define PIPESCAN_SKIP_UNLESS_ON_PATH(install_hint, ...)                                           \
  if (const std::string pipescan_missing_ = ::pipescan::test::missing_programs({__VA_ARGS__});   \
      !pipescan_missing_.empty())                                                                \
  GTEST_SKIP() << pipescan_missing_ << " not on PATH: " << (install_hint)

// The message of the DataError `f` throws; any other exception or none gives a text that no
// expected message equals ("not a DataError: ...", "no exception"), so the EXPECT_EQ fails.
std::string data_error(const std::function<void()>& f);

// Same type, size and every pixel byte (an image against its decoded PNG, say).
::testing::AssertionResult same_pixels(const cv::Mat& a, const cv::Mat& b);

// A CSV file as rows of cells, the header row first ("a,b," has three cells; CRLF tolerated).
using CsvTable = std::vector<std::vector<std::string>>;
CsvTable read_csv(const std::string& path);
// Index of column `name` in the header row; ADD_FAILURE and 0 when there is none.
int csv_col(const CsvTable& t, const std::string& name);

// A pipesim deployment rendered once per build tree and shared by every test process that asks
// for the same scene text and arguments (ctest runs each test in its own process, two at a time):
// keyed by the scene text, the arguments and the bytes of bin/pipesim and lib/*, under
// render_cache_dir(), built under a lock so parallel tests wait for one render instead of
// rendering it twice. With `after`, the render's files are hard-linked into a second entry,
// keyed also by `tag` (naming the step) and the bytes of `tools`, and `after(dir)` runs once on
// it (e.g. triangulate into dir/derived). The folder is shared: copy it before writing into it
// (every later request of a changed entry fails, naming it). Returns "" after ADD_FAILURE when
// pipesim or `after` fails.
std::string cached_simulation(const std::string& tag, const std::string& scene_text, const std::string& args,
                              const std::vector<std::string>& tools = {"pipesim"},
                              const std::function<bool(const std::string& dir)>& after = {});
// A cached simulation with its gptrain model (gptrain -q `gptrain_args`) in derived/`model`,
// trained once with it: tests that train the same run alike share the tag.
std::string trained_run(const std::string& tag, const std::string& scene_text, const std::string& args,
                        const std::string& gptrain_args = "", const std::string& model = "gp.json");
// The lab run of the field's tags (samples/scenes/lab-rfid-field-tags.yml, RFID only, seed 1)
// with its gptrain model derived/lab-gp.json (--max-points 120: the lab fit within a slow
// test's budget): the rfidslam and trajectory tests' lab model.
std::string field_tags_lab_model();
// The thesis's 50 m field run (samples/scenes/field-600-50m-rfid.yml, RFID only, seed 101) with
// its model: the trained run the pflocalise and trajectory tests share (one training, ~25 s of
// CPU, per build tree).
std::string field_training_run();

// $PIPESCAN_RENDER_CACHE_DIR when set, else build/tests/render-cache.
std::string render_cache_dir();

std::string source_dir();  // repository root
std::string bin_dir();     // build/bin

}  // namespace pipescan::test
