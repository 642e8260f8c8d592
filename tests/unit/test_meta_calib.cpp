// deployment.yml and calib/stereo.yml: round trips, and the exact message for every way a
// hand-edited file can be wrong (users read these messages, so they are part of the API).
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include <cmath>
#include <fstream>
#include <map>
#include <string>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "test_support.hpp"

namespace pipescan::deploy {
namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using test::TempDir;
using test::data_error;
using test::write_file;

// ---------- deployment.yml ----------

const std::string kContractExample =
    "%YAML:1.0\n"
    "pipe_id: \"SW-000123\"\n"
    "stage: \"pre\"                 # pre | post | survey | lab\n"
    "date: \"2026-11-03\"\n"
    "nominal_diameter_mm: 445.\n"
    "start_chainage_m: 0.         # chainage where distance_m = 0\n"
    "direction: 1                 # +1: travelling toward increasing chainage; -1: the other way\n"
    "liner: \"spray epoxy\"         # free text, may be empty\n";

// The contract example with one line replaced (or removed when `line` is empty).
std::string meta_with(const std::string& key, const std::string& line) {
  std::string out;
  size_t pos = 0;
  while (pos < kContractExample.size()) {
    size_t end = kContractExample.find('\n', pos) + 1;
    std::string l = kContractExample.substr(pos, end - pos);
    if (l.compare(0, key.size() + 1, key + ":") == 0) l = line.empty() ? "" : line + "\n";
    out += l;
    pos = end;
  }
  return out;
}

class MetaCalibMeta : public ::testing::Test {
 protected:
  TempDir tmp;
  std::string path = tmp.file("deployment.yml");
  std::string error_for(const std::string& text) {
    write_file(path, text);
    return data_error([&] { read_deployment_yml(path); });
  }
};

TEST_F(MetaCalibMeta, ReadsContractExample) {
  write_file(path, kContractExample);
  DeploymentMeta m = read_deployment_yml(path);
  EXPECT_EQ(m.pipe_id, "SW-000123");
  EXPECT_EQ(m.stage, "pre");
  EXPECT_EQ(m.date, "2026-11-03");
  EXPECT_EQ(m.nominal_diameter_mm, 445.0);
  EXPECT_EQ(m.start_chainage_m, 0.0);
  EXPECT_EQ(m.direction, 1);
  EXPECT_EQ(m.liner, "spray epoxy");
}

TEST_F(MetaCalibMeta, RoundTrip) {
  DeploymentMeta m;
  m.pipe_id = "SW-000123";
  m.stage = "post";
  m.date = "2024-02-29";
  m.nominal_diameter_mm = 445.25;
  m.start_chainage_m = -12.345678901234;
  m.direction = -1;
  m.liner = "spray \"epoxy\" # 2 coats, C:\\ \xC3\x98 300\tmm";
  write_deployment_yml(path, m);
  DeploymentMeta r = read_deployment_yml(path);
  EXPECT_EQ(r.pipe_id, m.pipe_id);
  EXPECT_EQ(r.stage, m.stage);
  EXPECT_EQ(r.date, m.date);
  EXPECT_EQ(r.nominal_diameter_mm, m.nominal_diameter_mm);
  EXPECT_EQ(r.start_chainage_m, m.start_chainage_m);
  EXPECT_EQ(r.direction, m.direction);
  EXPECT_EQ(r.liner, m.liner);
}

TEST_F(MetaCalibMeta, WritesContractLayout) {
  DeploymentMeta m;
  m.pipe_id = "SW-000123";
  m.stage = "pre";
  m.date = "2026-11-03";
  m.nominal_diameter_mm = 445;
  m.start_chainage_m = 0;
  m.direction = 1;
  m.liner = "";
  write_deployment_yml(path, m);
  const std::string text = test::read_file(path);
  EXPECT_EQ(text.rfind("%YAML:1.0\n", 0), 0u) << text;
  for (const char* line : {"pipe_id: \"SW-000123\"\n", "stage: \"pre\" # pre | post | survey | lab\n",
                           "date: \"2026-11-03\"\n", "nominal_diameter_mm: 445.\n", "start_chainage_m: 0.",
                           "direction: 1", "liner: \"\""})
    EXPECT_NE(text.find(line), std::string::npos) << line << " not in\n" << text;
  EXPECT_EQ(read_deployment_yml(path).liner, "");
}

TEST_F(MetaCalibMeta, LinerIsOptionalAndUnknownKeysAreTolerated) {
  write_file(path, meta_with("liner", "") + "operator: \"J. Doe\"\nrobot:\n  serial: 17\n");
  DeploymentMeta m = read_deployment_yml(path);
  EXPECT_EQ(m.liner, "");
  EXPECT_EQ(m.pipe_id, "SW-000123");
}

TEST_F(MetaCalibMeta, AcceptsIntegerDiameterAndMinusOneDirection) {
  write_file(path, meta_with("nominal_diameter_mm", "nominal_diameter_mm: 300") + "");
  EXPECT_EQ(read_deployment_yml(path).nominal_diameter_mm, 300.0);
  write_file(path, meta_with("direction", "direction: -1"));
  EXPECT_EQ(read_deployment_yml(path).direction, -1);
}

TEST_F(MetaCalibMeta, MissingFile) {
  EXPECT_THROW(read_deployment_yml(path), DataError);
  EXPECT_EQ(data_error([&] { read_deployment_yml(path); }), path + ": cannot open: No such file or directory");
}

TEST_F(MetaCalibMeta, DirectoryInsteadOfFile) {
  EXPECT_EQ(data_error([&] { read_deployment_yml(tmp.path()); }), tmp.path() + ": cannot open: Is a directory");
}

TEST_F(MetaCalibMeta, EmptyFile) {
  EXPECT_EQ(error_for(""), path + ": not a valid OpenCV YAML file: empty file");
  EXPECT_EQ(error_for(" \n\n"), path + ": not a valid OpenCV YAML file: empty file");
}

TEST_F(MetaCalibMeta, NotYaml) {
  EXPECT_EQ(error_for("pipe_id,stage\nSW-1,pre\n"),
            path + ": not a valid OpenCV YAML file: no %YAML:1.0 header on the first line");
  EXPECT_EQ(error_for("{ \"pipe_id\": \"SW-1\" }"),
            path + ": not a valid OpenCV YAML file: no %YAML:1.0 header on the first line");
  EXPECT_EQ(error_for("%YAML:1.0\npipe_id: [ 1, 2\n"),
            path + ": not a valid OpenCV YAML file: line 2: Missing , between the elements");
}

TEST_F(MetaCalibMeta, HeaderOnlyIsMissingKeys) {
  EXPECT_EQ(error_for("%YAML:1.0\n"), path + ": missing key 'pipe_id'");
}

TEST_F(MetaCalibMeta, TopLevelMustBeKeys) {
  EXPECT_EQ(error_for("%YAML:1.0\n- 1\n- 2\n"),
            path + ": not a valid OpenCV YAML file: expected keys at the top level, got a sequence");
}

TEST_F(MetaCalibMeta, MissingKey) {
  EXPECT_EQ(error_for(meta_with("pipe_id", "")), path + ": missing key 'pipe_id'");
  EXPECT_EQ(error_for(meta_with("direction", "")), path + ": missing key 'direction'");
}

TEST_F(MetaCalibMeta, DuplicateKey) {
  EXPECT_EQ(error_for(kContractExample + "direction: -1\n"), path + ": key 'direction' appears more than once");
}

TEST_F(MetaCalibMeta, WrongType) {
  EXPECT_EQ(error_for(meta_with("nominal_diameter_mm", "nominal_diameter_mm: \"445\"")),
            path + ": key 'nominal_diameter_mm': expected a number, got a string '445'");
  EXPECT_EQ(error_for(meta_with("pipe_id", "pipe_id: 123")),
            path + ": key 'pipe_id': expected a string, got an integer");
  EXPECT_EQ(error_for(meta_with("direction", "direction: 1.0")),
            path + ": key 'direction': expected an integer, got a real number");
  EXPECT_EQ(error_for(meta_with("liner", "liner: [ a, b ]")),
            path + ": key 'liner': expected a string, got a sequence");
}

TEST_F(MetaCalibMeta, DiameterRange) {
  EXPECT_EQ(error_for(meta_with("nominal_diameter_mm", "nominal_diameter_mm: -445.")),
            path + ": key 'nominal_diameter_mm': expected a diameter in (0, 5000] mm, got -445");
  EXPECT_EQ(error_for(meta_with("nominal_diameter_mm", "nominal_diameter_mm: 0")),
            path + ": key 'nominal_diameter_mm': expected a diameter in (0, 5000] mm, got 0");
  EXPECT_EQ(error_for(meta_with("nominal_diameter_mm", "nominal_diameter_mm: 5000.5")),
            path + ": key 'nominal_diameter_mm': expected a diameter in (0, 5000] mm, got 5000.5");
  EXPECT_EQ(error_for(meta_with("nominal_diameter_mm", "nominal_diameter_mm: .Nan")),
            path + ": key 'nominal_diameter_mm': expected a finite number, got nan");
}

TEST_F(MetaCalibMeta, ChainageMustBeFinite) {
  EXPECT_EQ(error_for(meta_with("start_chainage_m", "start_chainage_m: .Inf")),
            path + ": key 'start_chainage_m': expected a finite number, got inf");
}

TEST_F(MetaCalibMeta, DirectionZero) {
  EXPECT_THROW((write_file(path, meta_with("direction", "direction: 0")), read_deployment_yml(path)), DataError);
  EXPECT_EQ(error_for(meta_with("direction", "direction: 0")), path + ": key 'direction': expected +1 or -1, got 0");
  EXPECT_EQ(error_for(meta_with("direction", "direction: 2")), path + ": key 'direction': expected +1 or -1, got 2");
}

TEST_F(MetaCalibMeta, BadStage) {
  EXPECT_EQ(error_for(meta_with("stage", "stage: \"final\"")),
            path + ": key 'stage': expected one of pre, post, survey, lab, got \"final\"");
  EXPECT_EQ(error_for(meta_with("stage", "stage: \"Pre\"")),
            path + ": key 'stage': expected one of pre, post, survey, lab, got \"Pre\"");
}

TEST_F(MetaCalibMeta, BadDate) {
  EXPECT_EQ(error_for(meta_with("date", "date: \"03/11/2026\"")),
            path + ": key 'date': expected a date YYYY-MM-DD, got \"03/11/2026\"");
  EXPECT_EQ(error_for(meta_with("date", "date: \"2026-13-03\"")),
            path + ": key 'date': expected a date YYYY-MM-DD, got \"2026-13-03\" (no month 13)");
  EXPECT_EQ(error_for(meta_with("date", "date: \"2026-02-29\"")),
            path + ": key 'date': expected a date YYYY-MM-DD, got \"2026-02-29\" (no day 29 in month 2)");
  EXPECT_EQ(error_for(meta_with("date", "date: \"2026-04-31\"")),
            path + ": key 'date': expected a date YYYY-MM-DD, got \"2026-04-31\" (no day 31 in month 4)");
  write_file(path, meta_with("date", "date: \"2000-02-29\""));
  EXPECT_EQ(read_deployment_yml(path).date, "2000-02-29");
}

TEST_F(MetaCalibMeta, EmptyPipeId) {
  EXPECT_EQ(error_for(meta_with("pipe_id", "pipe_id: \"\"")), path + ": key 'pipe_id': must not be empty");
}

TEST_F(MetaCalibMeta, WriterRefusesInvalidMetadata) {
  DeploymentMeta m;
  m.pipe_id = "SW-1";
  m.date = "2026-11-03";
  m.nominal_diameter_mm = 445;
  m.direction = 0;
  EXPECT_EQ(data_error([&] { write_deployment_yml(path, m); }),
            path + ": refusing to write: key 'direction': expected +1 or -1, got 0");
  EXPECT_FALSE(std::ifstream(path).good());
}

// ---------- calib/stereo.yml ----------

std::string mat(int rows, int cols, const std::string& data, const char* dt = "d") {
  return std::string(" !!opencv-matrix\n   rows: ") + std::to_string(rows) + "\n   cols: " + std::to_string(cols) +
         "\n   dt: " + dt + "\n   data: [ " + data + " ]\n";
}

const char* kK = "800., 0., 640., 0., 805., 360., 0., 0., 1.";
const char* kI = "1., 0., 0., 0., 1., 0., 0., 0., 1.";

// A valid stereo.yml as text; `over` replaces a key's value (text after "key:"), or removes
// the key when the replacement is empty.
std::string stereo_text(const std::map<std::string, std::string>& over = {}) {
  const std::pair<std::string, std::string> keys[] = {
      {"image_width", " 1280\n"},
      {"image_height", " 720\n"},
      {"rgb_width", " 1280\n"},
      {"rgb_height", " 720\n"},
      {"K1", mat(3, 3, kK)},
      {"D1", mat(1, 5, "0.1, -0.2, 0.001, 0.002, 0.05")},
      {"K2", mat(3, 3, kK)},
      {"D2", mat(1, 5, "0.1, -0.2, 0.001, 0.002, 0.05")},
      {"R", mat(3, 3, kI)},
      {"T", mat(3, 1, "-60., 0., 0.")},
      {"K3", mat(3, 3, kK)},
      {"D3", mat(1, 4, "0., 0., 0., 0.")},
      {"R3", mat(3, 3, kI)},
      {"T3", mat(3, 1, "-30., 5., 0.")},
  };
  std::string out = "%YAML:1.0\n";
  for (const auto& [k, v] : keys) {
    auto it = over.find(k);
    if (it == over.end()) out += k + ":" + v;
    else if (!it->second.empty()) out += k + ":" + it->second;
  }
  for (const auto& [k, v] : over)
    if (out.find("\n" + k + ":") == std::string::npos && !v.empty()) out += k + ":" + v;
  return out;
}

StereoCalib sample_calib() {
  StereoCalib c;
  c.image_width = 1280;
  c.image_height = 720;
  c.rgb_width = 1920;
  c.rgb_height = 1080;
  c.K1 = cv::Matx33d(801.123456789, 0.5, 640.25, 0, 802.987654321, 359.75, 0, 0, 1);
  c.K2 = cv::Matx33d(799.5, 0, 641.5, 0, 799.25, 361.125, 0, 0, 1);
  c.K3 = cv::Matx33d(1400.1, 0, 960.3, 0, 1400.2, 540.7, 0, 0, 1);
  c.D1 = (cv::Mat_<double>(1, 5) << 0.1, -0.2, 1e-3, -2e-3, 0.05);
  c.D2 = (cv::Mat_<double>(1, 8) << 0.11, -0.21, 1e-4, 2e-4, 0.01, 0.001, 0.002, 0.003);
  c.D3 = (cv::Mat_<double>(1, 4) << 0.0, 0.01, 0.0, 0.0);
  cv::Mat r;
  cv::Rodrigues(cv::Vec3d(0.01, -0.02, 0.003), r);
  c.R = cv::Matx33d(r);
  cv::Rodrigues(cv::Vec3d(-0.1, 0.2, 0.05), r);
  c.R3 = cv::Matx33d(r);
  c.T = cv::Vec3d(-60.0123456789, 0.25, -0.125);
  c.T3 = cv::Vec3d(-30.5, 12.0, 1.0 / 3.0);
  c.laser_plane = cv::Vec4d(0.001, -0.002, 1.0, -180.5);
  return c;
}

void expect_mat_eq(const cv::Mat& a, const cv::Mat& b) {
  ASSERT_EQ(a.rows, b.rows);
  ASSERT_EQ(a.cols, b.cols);
  ASSERT_EQ(a.type(), b.type());
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
}

class MetaCalibStereo : public ::testing::Test {
 protected:
  TempDir tmp;
  std::string path = tmp.file("calib/stereo.yml");
  std::string error_for(const std::string& text) {
    write_file(path, text);
    return data_error([&] { read_stereo_yml(path); });
  }
};

TEST_F(MetaCalibStereo, RoundTrip) {
  const StereoCalib c = sample_calib();
  write_stereo_yml(path, c);
  const StereoCalib r = read_stereo_yml(path);
  EXPECT_EQ(r.image_width, c.image_width);
  EXPECT_EQ(r.image_height, c.image_height);
  EXPECT_EQ(r.rgb_width, c.rgb_width);
  EXPECT_EQ(r.rgb_height, c.rgb_height);
  // %.16e in OpenCV's writer round-trips doubles exactly.
  EXPECT_EQ(r.K1, c.K1);
  EXPECT_EQ(r.K2, c.K2);
  EXPECT_EQ(r.K3, c.K3);
  expect_mat_eq(r.D1, c.D1);
  expect_mat_eq(r.D2, c.D2);
  expect_mat_eq(r.D3, c.D3);
  EXPECT_EQ(r.R, c.R);
  EXPECT_EQ(r.R3, c.R3);
  EXPECT_EQ(r.T, c.T);
  EXPECT_EQ(r.T3, c.T3);
  ASSERT_TRUE(r.laser_plane.has_value());
  EXPECT_EQ(*r.laser_plane, *c.laser_plane);
}

TEST_F(MetaCalibStereo, WritesOpenCvMatrices) {
  write_stereo_yml(path, sample_calib());
  const std::string text = test::read_file(path);
  EXPECT_EQ(text.rfind("%YAML:1.0\n", 0), 0u) << text;
  for (const char* s : {"image_width: 1280\n", "rgb_height: 1080\n", "K1: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n",
                        "D2: !!opencv-matrix\n   rows: 1\n   cols: 8\n", "T: !!opencv-matrix\n   rows: 3\n   cols: 1\n",
                        "laser_plane: !!opencv-matrix\n   rows: 1\n   cols: 4\n"})
    EXPECT_NE(text.find(s), std::string::npos) << s << " not in\n" << text;
}

TEST_F(MetaCalibStereo, LaserPlaneIsOptional) {
  StereoCalib c = sample_calib();
  c.laser_plane.reset();
  write_stereo_yml(path, c);
  EXPECT_FALSE(read_stereo_yml(path).laser_plane.has_value());
  EXPECT_EQ(test::read_file(path).find("laser_plane"), std::string::npos);
}

TEST_F(MetaCalibStereo, ReadsFloatMatricesAndColumnDistortion) {
  write_file(path, stereo_text({{"K1", mat(3, 3, kK, "f")},
                                {"D1", mat(5, 1, "0.5, -0.25, 0., 0., 0.125", "f")},
                                {"T", mat(1, 3, "-60., 1., 2.")},
                                {"laser_plane", mat(1, 4, "0., 0., 1., -200.", "f")}}));
  StereoCalib c = read_stereo_yml(path);
  EXPECT_EQ(c.K1, cv::Matx33d(800, 0, 640, 0, 805, 360, 0, 0, 1));
  expect_mat_eq(c.D1, (cv::Mat_<double>(1, 5) << 0.5, -0.25, 0, 0, 0.125));
  EXPECT_EQ(c.D3.cols, 4);
  EXPECT_EQ(c.T, cv::Vec3d(-60, 1, 2));
  EXPECT_EQ(c.T3, cv::Vec3d(-30, 5, 0));
  ASSERT_TRUE(c.laser_plane.has_value());
  EXPECT_EQ(*c.laser_plane, cv::Vec4d(0, 0, 1, -200));
}

TEST_F(MetaCalibStereo, MissingAndEmptyFile) {
  EXPECT_EQ(data_error([&] { read_stereo_yml(path); }), path + ": cannot open: No such file or directory");
  EXPECT_EQ(error_for(""), path + ": not a valid OpenCV YAML file: empty file");
}

TEST_F(MetaCalibStereo, NotYaml) {
  EXPECT_EQ(error_for("%YAML:1.0\nK1: !!opencv-matrix\n   rows: 3\n  cols 3\n"),
            path + ": not a valid OpenCV YAML file: line 4: Incorrect indentation");
}

TEST_F(MetaCalibStereo, MissingKey) {
  EXPECT_EQ(error_for(stereo_text({{"T3", ""}})), path + ": missing key 'T3'");
  EXPECT_EQ(error_for(stereo_text({{"image_width", ""}})), path + ": missing key 'image_width'");
}

TEST_F(MetaCalibStereo, ImageSizes) {
  EXPECT_EQ(error_for(stereo_text({{"image_height", " 0\n"}})),
            path + ": key 'image_height': expected a positive integer, got 0");
  EXPECT_EQ(error_for(stereo_text({{"rgb_width", " \"1280\"\n"}})),
            path + ": key 'rgb_width': expected an integer, got a string '1280'");
  EXPECT_EQ(error_for(stereo_text({{"image_width", " 1280.5\n"}})),
            path + ": key 'image_width': expected an integer, got a real number");
}

TEST_F(MetaCalibStereo, WrongShape) {
  EXPECT_EQ(error_for(stereo_text({{"K1", mat(3, 2, "800., 0., 0., 805., 0., 0.")}})),
            path + ": key 'K1': expected a 3x3 matrix, got 3x2");
  EXPECT_EQ(error_for(stereo_text({{"R3", mat(2, 2, "1., 0., 0., 1.")}})),
            path + ": key 'R3': expected a 3x3 matrix, got 2x2");
  EXPECT_EQ(error_for(stereo_text({{"T", mat(2, 1, "1., 2.")}})),
            path + ": key 'T': expected a 3x1 or 1x3 matrix, got 2x1");
  EXPECT_EQ(error_for(stereo_text({{"K2", " 800.\n"}})),
            path + ": key 'K2': expected a 3x3 matrix, got a real number");
  EXPECT_EQ(error_for(stereo_text({{"K2", " [ 1, 2, 3 ]\n"}})),
            path + ": key 'K2': expected a 3x3 matrix, got a sequence");
}

TEST_F(MetaCalibStereo, MalformedMatrix) {
  EXPECT_EQ(error_for(stereo_text({{"K1", mat(3, 3, "1., 2.")}})),
            path + ": key 'K1': matrix is 3x3 but has 2 values");
  EXPECT_EQ(error_for(stereo_text({{"K1", mat(3, 3, kK, "i")}})),
            path + ": key 'K1': expected a matrix of real numbers (dt: f or d), got dt: i");
  EXPECT_EQ(error_for(stereo_text({{"K1", " { rows: 3, cols: 3 }\n"}})),
            path + ": key 'K1': expected a 3x3 matrix (!!opencv-matrix with rows, cols, dt, data), got a map");
}

TEST_F(MetaCalibStereo, SingularCameraMatrix) {
  EXPECT_EQ(error_for(stereo_text({{"K1", mat(3, 3, "0., 0., 640., 0., 805., 360., 0., 0., 1.")}})),
            path + ": key 'K1': not a camera matrix: fx and fy must be positive, got fx=0, fy=805");
  EXPECT_EQ(error_for(stereo_text({{"K3", mat(3, 3, "0., 0., 0., 0., 0., 0., 0., 0., 0.")}})),
            path + ": key 'K3': not a camera matrix: fx and fy must be positive, got fx=0, fy=0");
}

TEST_F(MetaCalibStereo, ZeroBaseline) {
  // The one singular stereo geometry K and R checks leave: no baseline (stereoRectify gives NaN).
  EXPECT_EQ(error_for(stereo_text({{"T", mat(3, 1, "0., 0., 0.")}})),
            path + ": key 'T': the baseline between the IR cameras must not be zero, got T = 0");
  StereoCalib c = sample_calib();
  c.T = cv::Vec3d(0, 0, 0);
  EXPECT_EQ(data_error([&] { write_stereo_yml(path, c); }),
            path + ": refusing to write: key 'T': the baseline between the IR cameras must not be zero, got T = 0");
  // T3 = 0 stays valid (calibrate --no-rgb copies the left camera).
  c = sample_calib();
  c.T3 = cv::Vec3d(0, 0, 0);
  EXPECT_NO_THROW(write_stereo_yml(path, c));
}

TEST_F(MetaCalibStereo, CameraMatrixForm) {
  EXPECT_EQ(error_for(stereo_text({{"K2", mat(3, 3, "800., 0., 640., 0., 805., 360., 0., 0., 2.")}})),
            path + ": key 'K2': not a camera matrix: the last row must be [0 0 1] and K(1,0) must be 0");
  EXPECT_EQ(error_for(stereo_text({{"K2", mat(3, 3, "800., 0., 640., 3., 805., 360., 0., 0., 1.")}})),
            path + ": key 'K2': not a camera matrix: the last row must be [0 0 1] and K(1,0) must be 0");
}

TEST_F(MetaCalibStereo, NotARotation) {
  EXPECT_EQ(error_for(stereo_text({{"R", mat(3, 3, "1., 0., 0., 0., 1., 0., 0., 0., 1.001")}})),
            path + ": key 'R': expected a rotation matrix (orthonormal, det +1)");
  // A reflection is orthonormal but has det -1.
  EXPECT_EQ(error_for(stereo_text({{"R3", mat(3, 3, "1., 0., 0., 0., 1., 0., 0., 0., -1.")}})),
            path + ": key 'R3': expected a rotation matrix (orthonormal, det +1)");
}

TEST_F(MetaCalibStereo, DistortionCount) {
  EXPECT_EQ(error_for(stereo_text({{"D2", mat(1, 6, "0., 0., 0., 0., 0., 0.")}})),
            path + ": key 'D2': expected 1xN or Nx1 distortion coefficients with N in {4, 5, 8, 12, 14}, got 1x6");
  EXPECT_EQ(error_for(stereo_text({{"D1", mat(2, 4, "0., 0., 0., 0., 0., 0., 0., 0.")}})),
            path + ": key 'D1': expected 1xN or Nx1 distortion coefficients with N in {4, 5, 8, 12, 14}, got 2x4");
}

TEST_F(MetaCalibStereo, NonFiniteValues) {
  EXPECT_EQ(error_for(stereo_text({{"K2", mat(3, 3, "800., 0., .Nan, 0., 805., 360., 0., 0., 1.")}})),
            path + ": key 'K2': element (0,2) is not finite (nan)");
  EXPECT_EQ(error_for(stereo_text({{"D3", mat(1, 4, "0., .Inf, 0., 0.")}})),
            path + ": key 'D3': element (0,1) is not finite (inf)");
  EXPECT_EQ(error_for(stereo_text({{"T3", mat(3, 1, "1., 2., -.Inf")}})),
            path + ": key 'T3': element (2,0) is not finite (-inf)");
}

TEST_F(MetaCalibStereo, LaserPlane) {
  EXPECT_EQ(error_for(stereo_text({{"laser_plane", mat(1, 4, "0., 0., 0., -200.")}})),
            path + ": key 'laser_plane': the plane normal (a, b, c) must not be zero");
  EXPECT_EQ(error_for(stereo_text({{"laser_plane", mat(1, 3, "0., 0., 1.")}})),
            path + ": key 'laser_plane': expected a 1x4 (or 4x1) matrix, got 1x3");
  EXPECT_EQ(error_for(stereo_text({{"laser_plane", mat(1, 4, "0., .Nan, 1., -200.")}})),
            path + ": key 'laser_plane': element (0,1) is not finite (nan)");
}

TEST_F(MetaCalibStereo, WriterRefusesInvalidCalibration) {
  StereoCalib c = sample_calib();
  c.D2 = cv::Mat();
  EXPECT_EQ(data_error([&] { write_stereo_yml(path, c); }),
            path + ": refusing to write: key 'D2': expected 1xN or Nx1 distortion coefficients with N in {4, 5, 8, 12, "
                   "14}, got 0x0");
  c = sample_calib();
  c.K1(0, 0) = 0;
  EXPECT_EQ(data_error([&] { write_stereo_yml(path, c); }),
            path + ": refusing to write: key 'K1': not a camera matrix: fx and fy must be positive, got fx=0, fy=802.987654321");
  EXPECT_FALSE(std::ifstream(path).good());
}

TEST_F(MetaCalibStereo, WriterStoresColumnDistortionAsRow) {
  StereoCalib c = sample_calib();
  c.D1 = (cv::Mat_<float>(5, 1) << 0.5f, -0.25f, 0.f, 0.f, 0.125f);
  write_stereo_yml(path, c);
  expect_mat_eq(read_stereo_yml(path).D1, (cv::Mat_<double>(1, 5) << 0.5, -0.25, 0, 0, 0.125));
}

}}  // namespace PIPESCAN_TEST_UNIT
}  // namespace pipescan::deploy
