// Tool-level checks of the contract readers through a real executable: each bad input gives
// exit code 1 and one clear line naming file, line and what was expected; usage errors exit 2.
#include <gtest/gtest.h>

#include <filesystem>

#include "pipescan/deploy/deployment.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

// A small valid deployment: metadata, calibration, odometry and RFID (no frames).
void make_valid(const std::string& dir) {
  deploy::DeploymentMeta m;
  m.pipe_id = "SW-000123";
  m.stage = "pre";
  m.date = "2026-11-03";
  m.nominal_diameter_mm = 445;
  deploy::write_deployment_yml(dir + "/deployment.yml", m);
  deploy::write_odometry_csv(dir + "/odometry/encoder.csv", {{0.0, 0.0}, {0.1, 0.02}, {0.2, 0.04}});
  deploy::write_reads_csv(dir + "/rfid/reads.csv",
                          {{0.0, "E2001", 1, -61.5, 1.0, 902750}, {0.05, "E2001", 2, -63.0, 2.0, 902750}}, true);
  deploy::write_tags_csv(dir + "/rfid/tags.csv", {{"E2001", 1.0}});
}

std::string last_line(const std::string& s) {
  std::string t = s;
  while (!t.empty() && t.back() == '\n') t.pop_back();
  auto p = t.rfind('\n');
  return p == std::string::npos ? t : t.substr(p + 1);
}

}  // namespace

TEST(CheckDeploy, ValidFolderExitsZero) {
  test::TempDir d;
  make_valid(d.path());
  auto r = test::run_tool("checkdeploy", "'" + d.path() + "'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("ok    odometry/encoder.csv: 3 rows"), std::string::npos) << r.out;
  EXPECT_EQ(r.err, "checkdeploy: deployment is valid\n");
}

TEST(CheckDeploy, UsageErrorsExitTwo) {
  EXPECT_EQ(test::run_tool("checkdeploy", "").exit_code, 2);
  EXPECT_EQ(test::run_tool("checkdeploy", "--no-such-option x").exit_code, 2);
  EXPECT_EQ(test::run_tool("checkdeploy", "a b").exit_code, 2);
  auto h = test::run_tool("checkdeploy", "--help");
  EXPECT_EQ(h.exit_code, 0);
  EXPECT_NE(h.out.find("--all-images"), std::string::npos);
  auto v = test::run_tool("checkdeploy", "--version");
  EXPECT_EQ(v.exit_code, 0);
  EXPECT_EQ(v.out.rfind("checkdeploy 0.1.0+", 0), 0u) << v.out;
}

TEST(CheckDeploy, MissingFolderExitsOne) {
  test::TempDir d;
  auto r = test::run_tool("checkdeploy", "'" + d.file("nope") + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.err, "checkdeploy: error: " + d.file("nope") +
                       ": cannot open deployment folder: No such file or directory\n");
}

struct BadCase {
  const char* name;
  const char* file;     // relative to the deployment
  const char* content;  // replaces the file
  const char* message;  // expected problem, after "<dir>/<file>"
};

class CheckDeployBad : public testing::TestWithParam<BadCase> {};

TEST_P(CheckDeployBad, ExitsOneNamingFileLineAndExpectation) {
  const BadCase& c = GetParam();
  test::TempDir d;
  make_valid(d.path());
  test::write_file(d.file(c.file), c.content);
  auto r = test::run_tool("checkdeploy", "'" + d.path() + "'");
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_EQ(last_line(r.err), "checkdeploy: error: 1 problem(s); first: " + d.file(c.file) + c.message) << r.err;
}

INSTANTIATE_TEST_SUITE_P(
    Contract, CheckDeployBad,
    testing::Values(
        BadCase{"EmptyFile", "odometry/encoder.csv", "", ": empty file, expected header 't_s,distance_m'"},
        BadCase{"HeaderMismatch", "odometry/encoder.csv", "t,dist\n0,0\n",
                ":1: expected header starting with 't_s,distance_m', got 't,dist'"},
        BadCase{"NotANumber", "odometry/encoder.csv", "t_s,distance_m\n0,0\n0.1,abc\n",
                ":3:distance_m: expected a number, got 'abc'"},
        BadCase{"NaN", "odometry/encoder.csv", "t_s,distance_m\n0,0\n0.1,nan\n",
                ":3:distance_m: expected a finite number, got 'nan'"},
        BadCase{"Inf", "odometry/encoder.csv", "t_s,distance_m\n0,inf\n",
                ":2:distance_m: expected a finite number, got 'inf'"},
        BadCase{"TimeBackwards", "odometry/encoder.csv", "t_s,distance_m\n0,0\n2.0,0.1\n1.5,0.2\n",
                ":4:t_s: time goes backwards: t_s 1.5 after 2.0"},
        BadCase{"TruncatedLastLine", "odometry/encoder.csv", "t_s,distance_m\n0,0\n0.1",
                ":3: truncated line: expected 2 fields, got 1"},
        BadCase{"AbsurdRssi", "rfid/reads.csv", "t_s,epc,antenna,rssi_dbm,phase_rad\n0,E2001,1,45,1.0\n",
                ":2:rssi_dbm: absurd RSSI: 45 dBm (expected -150..30)"},
        BadCase{"NegativeDiameter", "deployment.yml",
                "%YAML:1.0\npipe_id: \"X\"\nstage: \"pre\"\ndate: \"2026-11-03\"\nnominal_diameter_mm: -445.\n"
                "start_chainage_m: 0.\ndirection: 1\n",
                ": key 'nominal_diameter_mm': expected a diameter in (0, 5000] mm, got -445"}),
    [](const testing::TestParamInfo<BadCase>& i) { return std::string(i.param.name); });

TEST(CheckDeploy, AcceptsBomAndCrlf) {
  test::TempDir d;
  make_valid(d.path());
  test::write_file(d.file("odometry/encoder.csv"), "\xEF\xBB\xBFt_s,distance_m\r\n0,0\r\n0.1,0.02\r\n");
  auto r = test::run_tool("checkdeploy", "'" + d.path() + "'");
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

TEST(CheckDeploy, BadCalibrationMatrixShape) {
  test::TempDir d;
  make_valid(d.path());
  test::write_file(d.file("calib/stereo.yml"),
                   "%YAML:1.0\nimage_width: 1280\nimage_height: 720\nrgb_width: 1280\nrgb_height: 720\n"
                   "K1: !!opencv-matrix\n   rows: 3\n   cols: 2\n   dt: d\n   data: [ 1., 0., 0., 1., 0., 0. ]\n");
  auto r = test::run_tool("checkdeploy", "'" + d.path() + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(last_line(r.err), "checkdeploy: error: 1 problem(s); first: " + d.file("calib/stereo.yml") +
                                  ": key 'K1': expected a 3x3 matrix, got 3x2")
      << r.err;
}

TEST(CheckDeploy, FramesCsvDisagreesWithFolder) {
  test::TempDir d;
  make_valid(d.path());
  deploy::write_frames_csv(d.file("frames/frames.csv"), {{0, 0.0}, {1, 0.033}});
  fs::create_directories(d.file("frames/left"));
  fs::create_directories(d.file("frames/right"));
  auto r = test::run_tool("checkdeploy", "'" + d.path() + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(d.file("frames/left") +
                       ": 2 frames listed in frames/frames.csv have no image (first: 000000.png)"),
            std::string::npos)
      << r.err;
}

TEST(CheckDeploy, InputIsNotModified) {
  test::TempDir d;
  make_valid(d.path());
  auto before = test::read_file(d.file("odometry/encoder.csv"));
  size_t n_before = 0, n_after = 0;
  for (auto& e : fs::recursive_directory_iterator(d.path())) n_before += e.is_regular_file();
  test::run_tool("checkdeploy", "'" + d.path() + "'");
  for (auto& e : fs::recursive_directory_iterator(d.path())) n_after += e.is_regular_file();
  EXPECT_EQ(n_before, n_after);
  EXPECT_EQ(before, test::read_file(d.file("odometry/encoder.csv")));
}

// gtest prints parameters as raw bytes otherwise.
void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

}}  // namespace PIPESCAN_TEST_UNIT
