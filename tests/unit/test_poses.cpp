#include <gtest/gtest.h>

#include <fstream>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/poses.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {
std::string write_text(const test::TempDir& dir, const std::string& name, const std::string& text) {
  test::write_file(dir.file(name), text);
  return dir.file(name);
}
}  // namespace

TEST(Poses, RoundTripAndInterpolation) {
  test::TempDir dir;
  const std::string p = dir.file("pf.csv");
  std::vector<deploy::PoseSample> rows = {{0, 1.0, 0.001}, {1, 1.1, 0.002}, {3, 1.5, 0.004}};
  deploy::write_poses_csv(p, rows);
  deploy::PoseTrack t = deploy::read_poses_csv(p);
  ASSERT_EQ(t.samples.size(), 3u);
  EXPECT_TRUE(t.has_std);
  EXPECT_DOUBLE_EQ(t.chainage_at(0.5), 1.05);
  EXPECT_DOUBLE_EQ(t.chainage_at(2.0), 1.3);
  EXPECT_DOUBLE_EQ(t.chainage_at(-5), 1.0);  // clamped
  EXPECT_DOUBLE_EQ(t.chainage_at(9), 1.5);
  EXPECT_DOUBLE_EQ(t.std_at(2.0), 0.003);
}

TEST(Poses, WithoutStdColumn) {
  test::TempDir dir;
  deploy::PoseTrack t = deploy::read_poses_csv(write_text(dir, "nostd.csv", "t_s,chainage_m\n0,2\n1,3\n"));
  EXPECT_FALSE(t.has_std);
  EXPECT_DOUBLE_EQ(t.std_at(0.5), 0.0);
}

TEST(Poses, BadInputNamesLineAndColumn) {
  test::TempDir dir;
  const std::string back = write_text(dir, "back.csv", "t_s,chainage_m,std_m\n0,1,0\n2,1,0\n1,1,0\n");
  try {
    deploy::read_poses_csv(back);
    FAIL() << "no throw";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("back.csv:4"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("backwards"), std::string::npos) << e.what();
  }
  EXPECT_THROW(deploy::read_poses_csv(write_text(dir, "neg.csv", "t_s,chainage_m,std_m\n0,1,-1\n")), DataError);
  EXPECT_THROW(deploy::read_poses_csv(write_text(dir, "nan.csv", "t_s,chainage_m,std_m\n0,nan,0\n")), DataError);
  EXPECT_THROW(deploy::read_poses_csv(write_text(dir, "empty.csv", "t_s,chainage_m,std_m\n")), DataError);
  EXPECT_THROW(deploy::read_poses_csv(write_text(dir, "hdr.csv", "time,chainage_m\n0,1\n")), DataError);
  const std::string out = dir.file("never.csv");
  EXPECT_THROW(deploy::write_poses_csv(out, {{1, 0, 0}, {0, 0, 0}}), DataError);
  EXPECT_FALSE(std::ifstream(out).good());
}

TEST(Poses, FromEncoder) {
  std::vector<deploy::OdomSample> enc = {{0, 0}, {1, 0.5}, {2, 0.3}};
  auto p = deploy::poses_from_encoder(enc, 10.0, -1, 0.02);
  ASSERT_EQ(p.size(), 3u);
  EXPECT_DOUBLE_EQ(p[1].chainage_m, 9.5);
  EXPECT_DOUBLE_EQ(p[2].chainage_m, 9.7);
  EXPECT_NEAR(p[2].std_m, 0.02 * 0.7, 1e-12);
}

TEST(Poses, DistanceAtInterpolatesAndClamps) {
  std::vector<deploy::OdomSample> od = {{1, 0.0}, {2, 0.4}, {2, 0.5}, {4, 1.5}};
  EXPECT_DOUBLE_EQ(deploy::distance_at(od, 0), 0.0);    // before: first sample
  EXPECT_DOUBLE_EQ(deploy::distance_at(od, 1.5), 0.2);
  EXPECT_DOUBLE_EQ(deploy::distance_at(od, 3), 1.0);    // after the repeated stamp: its last value
  EXPECT_DOUBLE_EQ(deploy::distance_at(od, 9), 1.5);    // after: last sample
}

}}  // namespace PIPESCAN_TEST_UNIT
