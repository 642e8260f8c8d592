// ingest end to end: a pipesim deployment written as bags by the real writers (python3-rosbag
// for ROS 1, @mcap/core for MCAP, sqlite3 for .db3; tests/ingest/), ingested back: the same
// deployment (CSVs byte for byte, images pixel for pixel) that checkdeploy passes. Bad input:
// clear messages, exit codes, nothing published.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "pipescan/deploy/deployment.hpp"
#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

// 20 frames of 320x180 with RGB, every odometry log, IMU and 50 RFID reads of 3 tags.
std::string source_run() {
  const std::string scene =
      "%YAML:1.0\n"
      "deployment: { pipe_id: \"ING-445\", stage: \"lab\", date: \"2026-11-03\" }\n"
      "pipe: { nominal_diameter_mm: 445, length_m: 2.0, geometry_seed: 4 }\n"
      "robot: { start_chainage_m: 0.1, speed_mps: 0.5, travel_m: 0.1, accel_mps2: 1.0, idle_start_s: 0.02,\n"
      "         idle_end_s: 0.02 }\n"
      "cameras: { baseline_mm: 60, hfov_deg: 100, width: 320, height: 180, fps: 30, laser: { distance_mm: 300 } }\n"
      "rfid: { tags: { first_chainage_m: 0.1, spacing_m: 0.1, count: 3, jitter_m: 0.02 } }\n";
  return test::cached_simulation("ingest-lab", scene, "--seed 1");
}

std::string q(const std::string& s) { return "'" + s + "'"; }
std::string writer(const std::string& name) { return test::source_dir() + "/tests/ingest/" + name; }

std::string last_line(const std::string& s) {
  std::string t = s;
  while (!t.empty() && t.back() == '\n') t.pop_back();
  const auto p = t.rfind('\n');
  return p == std::string::npos ? t : t.substr(p + 1);
}

// A CSV whose listed columns may differ by `tol` (the rest byte for byte): reads.csv's t_s (the
// containers hold ns) and imu.csv's angles (through a quaternion).
void expect_same_csv(const std::string& a, const std::string& b, const std::vector<std::string>& loose, double tol) {
  const test::CsvTable x = test::read_csv(a), y = test::read_csv(b);
  ASSERT_EQ(x.size(), y.size()) << b;
  ASSERT_FALSE(x.empty()) << a;
  EXPECT_EQ(x[0], y[0]) << b;
  std::vector<bool> is_loose(x[0].size(), false);
  for (const std::string& c : loose) is_loose[size_t(test::csv_col(x, c))] = true;
  for (size_t r = 1; r < x.size(); ++r) {
    ASSERT_EQ(x[r].size(), y[r].size()) << b << " row " << r;
    for (size_t c = 0; c < x[r].size(); ++c) {
      if (!is_loose[c]) {
        EXPECT_EQ(x[r][c], y[r][c]) << b << " row " << r << " column " << x[0][c];
      } else {
        EXPECT_NEAR(std::stod(x[r][c]), std::stod(y[r][c]), tol) << b << " row " << r << " column " << x[0][c];
      }
    }
  }
}

void expect_same_images(const std::string& a, const std::string& b) {
  for (const char* cam : {"left", "right", "rgb"}) {
    size_t n = 0;
    for (const auto& e : fs::directory_iterator(a + "/frames/" + cam)) {
      const std::string name = e.path().filename().string();
      const cv::Mat x = test::imread(e.path().string(), cv::IMREAD_UNCHANGED);
      const cv::Mat y = test::imread(b + "/frames/" + cam + "/" + name, cv::IMREAD_UNCHANGED);
      ASSERT_FALSE(y.empty()) << b << "/frames/" << cam << "/" << name;
      ASSERT_EQ(x.type(), y.type()) << cam << "/" << name;
      ASSERT_EQ(x.size(), y.size()) << cam << "/" << name;
      EXPECT_EQ(cv::norm(x, y, cv::NORM_INF), 0.0) << cam << "/" << name;
      ++n;
    }
    EXPECT_EQ(size_t(std::distance(fs::directory_iterator(b + "/frames/" + cam), fs::directory_iterator())), n) << cam;
  }
}

// `out` is the deployment `src` again: what docs/ingest.md promises of a lossless round trip.
void expect_same_deployment(const std::string& src, const std::string& out) {
  for (const char* f : {"deployment.yml", "calib/stereo.yml", "frames/frames.csv", "odometry/encoder.csv",
                        "odometry/laser.csv", "odometry/cmd.csv"})
    EXPECT_EQ(test::read_file(src + "/" + f), test::read_file(out + "/" + f)) << f;
  expect_same_csv(src + "/rfid/reads.csv", out + "/rfid/reads.csv", {"t_s"}, 0.6e-9);
  expect_same_csv(src + "/odometry/imu.csv", out + "/odometry/imu.csv", {"roll_deg", "pitch_deg"}, 1e-9);
  expect_same_images(src, out);
  const auto check = test::run_tool("checkdeploy", q(out));
  EXPECT_EQ(check.exit_code, 0) << check.err;
}

std::string ingest_args(const std::string& src, const std::string& bag, const std::string& out) {
  return q(bag) + " " + q(out) + " --template " + q(src + "/deployment.yml") + " --calib " + q(src + "/calib/stereo.yml");
}

// @mcap/core from the npm registry, installed once per build tree; "" when npm cannot get it.
std::string mcap_node_modules() {
  const std::string dir = test::render_cache_dir() + "/../npm";
  if (fs::exists(dir + "/node_modules/@mcap/core/package.json")) return dir + "/node_modules";
  fs::create_directories(dir);
  const auto r = test::run_shell("cd " + q(dir) + " && timeout 300 npm install --no-audit --no-fund --loglevel=error " +
                                 "@mcap/core@2.2.2 >npm.log 2>&1");
  return r.exit_code == 0 ? dir + "/node_modules" : "";
}

}  // namespace

TEST(IngestCli, Ros1BagRoundTripGivesTheSameDeployment) {
  const std::string python = test::python3_with({"rosbag", "sensor_msgs.msg", "geometry_msgs.msg", "numpy"});
  if (python.empty()) GTEST_SKIP() << "no python3 with rosbag: apt-get install python3-rosbag python3-sensor-msgs";
  const std::string src = source_run();
  ASSERT_FALSE(src.empty());
  test::TempDir d;
  const std::string bag = d.file("run.bag");
  // lz4 chunks: librosbag decompresses them.
  auto w = test::run_shell(q(python) + " " + q(writer("write_ros1.py")) + " " + q(src) + " " + q(bag) + " lz4");
  ASSERT_EQ(w.exit_code, 0) << w.err;
  auto r = test::run_tool("ingest", ingest_args(src, bag, d.file("out")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_same_deployment(src, d.file("out"));
  EXPECT_FALSE(fs::exists(d.file("out.partial")));
  EXPECT_NE(r.err.find("20 frames"), std::string::npos) << r.err;
  // The same pipeline output: the laser-ring points of the frames, byte for byte.
  for (const std::string& dep : {src, d.file("out")}) {
    const std::string ply = d.file(dep == src ? "src_points.ply" : "out_points.ply");
    const auto t = test::run_tool("triangulate", q(dep) + " " + q(ply));
    ASSERT_EQ(t.exit_code, 0) << t.err;
  }
  EXPECT_EQ(test::read_file(d.file("src_points.ply")), test::read_file(d.file("out_points.ply")));

  // The same bag as a killed recorder leaves it: no index (the header's index_pos 0, the index
  // records after the chunks gone). Read record by record, the same deployment.
  {
    std::string b = test::read_file(bag);
    uint32_t hl;
    std::memcpy(&hl, b.data() + 13, 4);
    const size_t at = b.substr(17, hl).find("index_pos=");
    ASSERT_NE(at, std::string::npos);
    uint64_t index_pos;
    std::memcpy(&index_pos, b.data() + 17 + at + 10, 8);
    ASSERT_LT(index_pos, b.size());
    std::memset(&b[17 + at + 10], 0, 8);
    test::write_file(d.file("unindexed.bag"), b.substr(0, index_pos));
  }
  r = test::run_tool("ingest", ingest_args(src, d.file("unindexed.bag"), d.file("unindexed")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("Bag unindexed"), std::string::npos) << r.err;
  expect_same_deployment(src, d.file("unindexed"));

  // A ROS 1 bag cut short has lost its index: scanned record by record, its last record cut.
  const std::string cut = d.file("cut.bag");
  fs::copy_file(bag, cut);
  fs::resize_file(cut, fs::file_size(bag) / 2);
  r = test::run_tool("ingest", ingest_args(src, cut, d.file("cut")));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("librosbag cannot open it"), std::string::npos) << r.err;
  EXPECT_NE(last_line(r.err).find(cut + ": ROS 1 bag truncated at byte "), std::string::npos) << r.err;
  EXPECT_NE(last_line(r.err).find("(--allow-truncated reads what precedes)"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d.file("cut")));
  r = test::run_tool("ingest", ingest_args(src, cut, d.file("cut")) + " --allow-truncated");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const auto frames = deploy::read_frames_csv(d.file("cut/frames/frames.csv"));
  EXPECT_GT(frames.size(), 2u);
  EXPECT_LT(frames.size(), 20u);

  // A split bag (bz2 chunks): two files, one run.
  w = test::run_shell(q(python) + " " + q(writer("write_ros1.py")) + " " + q(src) + " " + q(d.file("split.bag")) +
                      " bz2 2");
  ASSERT_EQ(w.exit_code, 0) << w.err;
  r = test::run_tool("ingest", q(d.file("split_0.bag")) + " " + ingest_args(src, d.file("split_1.bag"), d.file("split")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_same_deployment(src, d.file("split"));

  // Without --calib: calib/stereo.yml from the CameraInfo messages (the pair's extrinsics from
  // R and P) and /tf_static (the RGB camera's pose from the CameraInfo frame_ids).
  r = test::run_tool("ingest", q(bag) + " " + q(d.file("info")) + " --template " + q(src + "/deployment.yml"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const deploy::StereoCalib a = deploy::read_stereo_yml(src + "/calib/stereo.yml");
  const deploy::StereoCalib b = deploy::read_stereo_yml(d.file("info/calib/stereo.yml"));
  EXPECT_EQ(b.image_width, a.image_width);
  EXPECT_EQ(b.rgb_height, a.rgb_height);
  EXPECT_LT(cv::norm(cv::Mat(a.K1), cv::Mat(b.K1), cv::NORM_INF), 1e-12);
  EXPECT_LT(cv::norm(cv::Mat(a.K3), cv::Mat(b.K3), cv::NORM_INF), 1e-12);
  EXPECT_LT(cv::norm(a.D2, b.D2, cv::NORM_INF), 1e-15);
  EXPECT_LT(cv::norm(cv::Mat(a.R), cv::Mat(b.R), cv::NORM_INF), 1e-12);
  EXPECT_LT(cv::norm(cv::Mat(a.T), cv::Mat(b.T), cv::NORM_INF), 1e-9);
  EXPECT_LT(cv::norm(cv::Mat(a.R3), cv::Mat(b.R3), cv::NORM_INF), 1e-12);
  EXPECT_LT(cv::norm(cv::Mat(a.T3), cv::Mat(b.T3), cv::NORM_INF), 1e-9);
  EXPECT_FALSE(b.laser_plane.has_value());  // not in the bag: only with --calib
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
}

TEST(IngestCli, McapRoundTripWithZstdLz4AndCompressedImages) {
  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install nodejs npm zstd lz4", "node", "npm", "zstd", "lz4");
  const std::string python = test::python3_with({"numpy"});
  if (python.empty()) GTEST_SKIP() << "no python3 with numpy: apt-get install python3-numpy";
  const std::string modules = mcap_node_modules();
  if (modules.empty()) GTEST_SKIP() << "npm could not install @mcap/core (no registry?)";
  const std::string src = source_run();
  ASSERT_FALSE(src.empty());
  test::TempDir d;
  // RGB as CompressedImage (PNG): decoded to the same pixels.
  auto w = test::run_shell(q(python) + " " + q(writer("write_cdr_dump.py")) + " " + q(src) + " " + q(d.file("run.dump")) +
                           " compressed-rgb");
  ASSERT_EQ(w.exit_code, 0) << w.err;
  for (const char* comp : {"zstd", "lz4"}) {
    const std::string bag = d.file(std::string("run_") + comp + ".mcap");
    w = test::run_shell("PIPESCAN_NODE_MODULES=" + q(modules) + " node " + q(writer("write_mcap.mjs")) + " " +
                        q(d.file("run.dump")) + " " + q(bag) + " " + comp + " 200000");
    ASSERT_EQ(w.exit_code, 0) << w.err;
    const std::string out = d.file(std::string("out_") + comp);
    auto r = test::run_tool("ingest", ingest_args(src, bag, out));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    expect_same_deployment(src, out);
  }

  // ROS 1 data recorded to MCAP (ros1msg schemas, genpy's bytes), uncompressed chunks.
  if (const std::string py1 = test::python3_with({"rosbag", "sensor_msgs.msg", "geometry_msgs.msg", "numpy"});
      !py1.empty()) {
    w = test::run_shell(q(py1) + " " + q(writer("write_cdr_dump.py")) + " " + q(src) + " " + q(d.file("ros1.dump")) +
                        " ros1");
    ASSERT_EQ(w.exit_code, 0) << w.err;
    w = test::run_shell("PIPESCAN_NODE_MODULES=" + q(modules) + " node " + q(writer("write_mcap.mjs")) + " " +
                        q(d.file("ros1.dump")) + " " + q(d.file("ros1.mcap")) + " none");
    ASSERT_EQ(w.exit_code, 0) << w.err;
    auto r = test::run_tool("ingest", ingest_args(src, d.file("ros1.mcap"), d.file("out_ros1")));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    expect_same_deployment(src, d.file("out_ros1"));
  } else {
    std::cout << "no python3 with rosbag: the ros1msg MCAP is not checked (apt-get install python3-rosbag)\n";
  }

  // Cut short: refused, nothing published; --allow-truncated reads what precedes the cut.
  const std::string bag = d.file("run_zstd.mcap");
  const std::string cut = d.file("cut.mcap");
  fs::copy_file(bag, cut);
  fs::resize_file(cut, fs::file_size(bag) / 2);
  auto r = test::run_tool("ingest", ingest_args(src, cut, d.file("cut")));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(last_line(r.err).find("ingest: error: " + cut + ": MCAP file truncated at byte"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d.file("cut")));
  EXPECT_FALSE(fs::exists(d.file("cut.partial")));
  r = test::run_tool("ingest", ingest_args(src, cut, d.file("cut")) + " --allow-truncated");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const auto frames = deploy::read_frames_csv(d.file("cut/frames/frames.csv"));
  EXPECT_GT(frames.size(), 2u);
  EXPECT_LT(frames.size(), 20u);

  // One byte changed inside a chunk's compressed records: its CRC or zstd says so.
  const std::string bad = d.file("bad.mcap");
  fs::copy_file(bag, bad);
  {
    std::fstream f(bad, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(std::streamoff(fs::file_size(bad) / 3));
    f.put('\x5a');
  }
  r = test::run_tool("ingest", ingest_args(src, bad, d.file("bad")));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(last_line(r.err).find("corrupt"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d.file("bad")));
}

TEST(IngestCli, Db3RoundTripWithBuiltInDefinitionsAndAReaderCsvExport) {
  const std::string python = test::python3_with({"sqlite3", "numpy"});
  if (python.empty()) GTEST_SKIP() << "no python3 with sqlite3 and numpy: apt-get install python3-numpy";
  const std::string src = source_run();
  ASSERT_FALSE(src.empty());
  test::TempDir d;
  const std::string bag = d.file("run.db3");
  auto w = test::run_shell(q(python) + " " + q(writer("write_db3.py")) + " " + q(src) + " " + q(bag));
  ASSERT_EQ(w.exit_code, 0) << w.err;
  auto r = test::run_tool("ingest", ingest_args(src, bag, d.file("out")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_same_deployment(src, d.file("out"));
  // CameraInfo and TFMessage by their built-in definitions: the rig's calibration again.
  r = test::run_tool("ingest", q(bag) + " " + q(d.file("info")) + " --template " + q(src + "/deployment.yml"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const deploy::StereoCalib a = deploy::read_stereo_yml(src + "/calib/stereo.yml");
  const deploy::StereoCalib b = deploy::read_stereo_yml(d.file("info/calib/stereo.yml"));
  EXPECT_LT(cv::norm(cv::Mat(a.K2), cv::Mat(b.K2), cv::NORM_INF), 1e-12);
  EXPECT_LT(cv::norm(cv::Mat(a.T), cv::Mat(b.T), cv::NORM_INF), 1e-9);
  EXPECT_LT(cv::norm(cv::Mat(a.T3), cv::Mat(b.T3), cv::NORM_INF), 1e-9);

  // The reader's own CSV export instead of the RFID topic: columns by name (a topic map), Unix
  // ns stamps on the bags' clock (08:00 UTC of the date, as the writers), a quoted comma.
  const test::CsvTable reads = test::read_csv(src + "/rfid/reads.csv");
  std::string csv = "Timestamp_ns,Reader,EPC,Antenna,PeakRSSI,Phase,ChannelKHz\n";
  for (size_t i = 1; i < reads.size(); ++i)
    csv += std::to_string(1793692800000000000LL + std::llround(std::stod(reads[i][0]) * 1e9)) + ",\"reader, 1\"," +
           reads[i][1] + "," + reads[i][2] + "," + reads[i][3] + "," + reads[i][4] + "," + reads[i][5] + "\n";
  test::write_file(d.file("export.csv"), csv);
  test::write_file(d.file("map.yml"), "%YAML:1.0\nrfid_csv_time: Timestamp_ns\nrfid_csv_time_unit: ns\n"
                                      "rfid_fields: { rssi: PeakRSSI, frequency: ChannelKHz }\n");
  r = test::run_tool("ingest", ingest_args(src, bag, d.file("csv")) + " --rfid-csv " + q(d.file("export.csv")) +
                                   " --topic-map " + q(d.file("map.yml")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  expect_same_csv(src + "/rfid/reads.csv", d.file("csv/rfid/reads.csv"), {"t_s"}, 0.6e-9);
  test::write_file(d.file("export.csv"), "Timestamp_ns,EPC\n1,E2\n");
  r = test::run_tool("ingest", ingest_args(src, bag, d.file("csv2")) + " --rfid-csv " + q(d.file("export.csv")) +
                                   " --topic-map " + q(d.file("map.yml")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(last_line(r.err), "ingest: error: " + d.file("export.csv") +
                                  ":1:antenna: a column antenna in the header (rfid_fields / rfid_csv_time of the "
                                  "topic map)");
}

TEST(IngestCli, BadInputIsRefusedWithoutPublishing) {
  const std::string python = test::python3_with({"rosbag", "sensor_msgs.msg", "geometry_msgs.msg", "numpy"});
  if (python.empty()) GTEST_SKIP() << "no python3 with rosbag: apt-get install python3-rosbag python3-sensor-msgs";
  const std::string src = source_run();
  ASSERT_FALSE(src.empty());
  test::TempDir d;
  // A right image of another size in an otherwise good run.
  const std::string dep = d.file("dep");
  fs::copy(src, dep, fs::copy_options::recursive);
  test::imwrite(dep + "/frames/right/000003.png", cv::Mat(90, 160, CV_8UC1, cv::Scalar(7)));
  const std::string bag = d.file("run.bag");
  auto w = test::run_shell(q(python) + " " + q(writer("write_ros1.py")) + " " + q(dep) + " " + q(bag));
  ASSERT_EQ(w.exit_code, 0) << w.err;
  auto r = test::run_tool("ingest", ingest_args(src, bag, d.file("out")));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(last_line(r.err), "ingest: error: " + bag +
                                  ": /stereo/right/image_raw message 4: an image of 320x180 like " + bag +
                                  ": /stereo/right/image_raw message 1, got 160x90");
  EXPECT_FALSE(fs::exists(d.file("out")));
  EXPECT_FALSE(fs::exists(d.file("out.partial")));

  // A topic the map names that the bag does not have: the bag's topics are listed.
  test::write_file(d.file("map.yml"), "%YAML:1.0\nleft: /cam0/image\n");
  r = test::run_tool("ingest", ingest_args(src, bag, d.file("out")) + " --topic-map " + q(d.file("map.yml")));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(last_line(r.err).find("ingest: error: " + d.file("map.yml") + ":left: topic /cam0/image in " + bag +
                                  "; the bags have: /cmd_vel (geometry_msgs/Twist), /imu/data (sensor_msgs/Imu), "),
            std::string::npos)
      << r.err;

  // Not a bag; an empty file; no diameter without a template.
  test::write_file(d.file("notes.bag"), "just text\n");
  r = test::run_tool("ingest", q(d.file("notes.bag")) + " " + q(d.file("out")) + " --nominal-diameter-mm 445");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(last_line(r.err), "ingest: error: " + d.file("notes.bag") +
                                  ": a ROS 1 bag (#ROSBAG V2.0), an MCAP file or a ROS 2 .db3 bag; its first bytes "
                                  "are none of them");
  r = test::run_tool("ingest", q(bag) + " " + q(d.file("out")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--nominal-diameter-mm is required"), std::string::npos) << r.err;

  EXPECT_FALSE(fs::exists(d.file("out")));
}

}}  // namespace PIPESCAN_TEST_UNIT
