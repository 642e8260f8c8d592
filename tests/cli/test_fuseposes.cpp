// fuseposes through the executable: the trajectory and its sidecar on a hand-made deployment
// (encoder 2 % short, a pf track over part of the run), and bad input (docs/tools.md#fuseposes).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/poses.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

// 0.2 m/s for 60 s from chainage 10 m; frames at 10 Hz; the encoder reads 2 % short.
std::string make_deployment(const test::TempDir& tmp) {
  const std::string d = tmp.file("dep");
  fs::create_directories(d + "/odometry");
  fs::create_directories(d + "/frames");
  deploy::DeploymentMeta meta;
  meta.pipe_id = "T-1";
  meta.date = "2026-12-01";
  meta.nominal_diameter_mm = 445;
  meta.start_chainage_m = 10;
  deploy::write_deployment_yml(d + "/deployment.yml", meta);
  std::vector<deploy::OdomSample> enc;
  for (int k = 0; k <= 600; ++k) enc.push_back({0.1 * k, 0.98 * 0.02 * k});
  deploy::write_odometry_csv(d + "/odometry/encoder.csv", enc);
  std::vector<deploy::FrameStamp> frames;
  for (int k = 0; k < 600; ++k) frames.push_back({k, 0.1 * k});
  deploy::write_frames_csv(d + "/frames/frames.csv", frames);
  return d;
}

// Truth as an absolute source over [from_s, to_s] with 1 mm std, shifted in time by `dt_s`.
std::string write_pf(const test::TempDir& tmp, double from_s, double to_s, double dt_s = 0) {
  std::vector<deploy::PoseSample> rows;
  for (int k = 0; k <= 600; ++k) {
    const double t = 0.1 * k;
    if (t >= from_s && t <= to_s) rows.push_back({t + dt_s, 10 + 0.2 * t, 0.001});
  }
  const std::string p = tmp.file("pf.csv");
  deploy::write_poses_csv(p, rows);
  return p;
}

}  // namespace

TEST(FuseposesCli, TrajectoryFollowsPfAndLabelsTheRest) {
  test::TempDir tmp;
  const std::string d = make_deployment(tmp);
  const std::string pf = write_pf(tmp, 0, 40);
  const std::string out = tmp.file("out/trajectory.csv");
  const test::RunResult r = test::run_tool("fuseposes", "--pf '" + pf + "' '" + d + "' '" + out + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.out.empty());
  EXPECT_NE(r.err.find("pf covers 70.2 % of the frames"), std::string::npos) << r.err;
  const test::CsvTable t = test::read_csv(out);
  ASSERT_EQ(t.size(), 602u);
  EXPECT_EQ(t[0], (std::vector<std::string>{"t_s", "chainage_m", "std_m", "source", "encoder_chainage_m"}));
  const int ch = test::csv_col(t, "chainage_m"), src = test::csv_col(t, "source"), enc = test::csv_col(t, "encoder_chainage_m");
  // Row 301: t = 30 s, truth 16 m, encoder 15.88 m.
  EXPECT_NEAR(std::stod(t[301][size_t(ch)]), 16.0, 0.002);
  EXPECT_NEAR(std::stod(t[301][size_t(enc)]), 15.88, 1e-9);
  EXPECT_EQ(t[301][size_t(src)], "pf");
  EXPECT_EQ(t[601][size_t(src)], "encoder");
  // Beyond the pf track the encoder's estimated scale carries on: within 1 cm at 60 s.
  EXPECT_NEAR(std::stod(t[601][size_t(ch)]), 22.0, 0.01);
  const nlohmann::json side = nlohmann::json::parse(test::read_file(out + ".meta.json"));
  EXPECT_EQ(side["tool"], "fuseposes");
  EXPECT_EQ(side["summary"]["pose_source"], "pf");
  EXPECT_NEAR(side["summary"]["sources"][0]["frames_covered_fraction"].get<double>(), 0.7, 0.04);
  EXPECT_NEAR(side["summary"]["max_encoder_offset_m"].get<double>(), 0.24, 0.01);
  // Same input, same bytes.
  const std::string out2 = tmp.file("out2/trajectory.csv");
  ASSERT_EQ(test::run_tool("fuseposes", "-q --pf '" + pf + "' '" + d + "' '" + out2 + "'").exit_code, 0);
  EXPECT_EQ(test::read_file(out), test::read_file(out2));
}

TEST(FuseposesCli, EncoderOnlyWhenNoSourceIsGiven) {
  test::TempDir tmp;
  const std::string d = make_deployment(tmp);
  const std::string out = tmp.file("trajectory.csv");
  ASSERT_EQ(test::run_tool("fuseposes", "-q '" + d + "' '" + out + "'").exit_code, 0);
  const nlohmann::json side = nlohmann::json::parse(test::read_file(out + ".meta.json"));
  EXPECT_EQ(side["summary"]["pose_source"], "encoder");
  EXPECT_LT(side["summary"]["max_encoder_offset_m"].get<double>(), 1e-9);
}

TEST(FuseposesCli, BadInputIsAClearErrorAndNoOutput) {
  test::TempDir tmp;
  const std::string d = make_deployment(tmp);
  const std::string out = tmp.file("trajectory.csv");
  // Poses of another run: times that never overlap the encoder's.
  const std::string foreign = write_pf(tmp, 0, 60, 1e5);
  test::RunResult r = test::run_tool("fuseposes", "--pf '" + foreign + "' '" + d + "' '" + out + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("poses of another run"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  // A time value far beyond the run in the encoder log.
  test::write_file(d + "/odometry/encoder.csv", "t_s,distance_m\n0,0\n1,0.2\n1e12,0.4\n");
  r = test::run_tool("fuseposes", "'" + d + "' '" + out + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("encoder.csv:4:t_s"), std::string::npos) << r.err;  // the reader's span bound
  EXPECT_FALSE(fs::exists(out));
  // No encoder at all.
  fs::remove(d + "/odometry/encoder.csv");
  r = test::run_tool("fuseposes", "'" + d + "' '" + out + "'");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("fuseposes (the motion source)"), std::string::npos) << r.err;
  // Usage.
  EXPECT_EQ(test::run_tool("fuseposes", "--dt-s 0 '" + d + "' '" + out + "'").exit_code, 2);
  EXPECT_EQ(test::run_tool("fuseposes", "'" + d + "'").exit_code, 2);
}

}}  // namespace PIPESCAN_TEST_UNIT
