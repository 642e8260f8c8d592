// Each defect's chainage 1-sigma and encoder-only chainage from rings.csv's pose columns.
#include <gtest/gtest.h>

#include <cmath>

#include "pipescan/map/defect_pose.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {
map::Defect at(double chainage_m) {
  map::Defect d;
  d.centre_chainage_m = chainage_m;
  return d;
}
}  // namespace

TEST(DefectPose, EncoderChainageTakenAtTheTimeTheRingsWereThere) {
  test::TempDir tmp;
  // Rings 10 mm apart at 0.1 m/s; the encoder reads 2 % short of the chainage since t = 0.
  std::string csv = "frame,t_s,distance_m,chainage_m,x,chainage_std_m,encoder_chainage_m\n";
  for (int i = 0; i <= 100; ++i) {
    const double t = 0.1 * i, c = 10 + 0.01 * i;
    csv += std::to_string(i) + "," + std::to_string(t) + ",," + std::to_string(c) + ",0," +
           std::to_string(0.001 + 0.0001 * i) + "," + std::to_string(10 + 0.98 * 0.01 * i) + "\n";
  }
  test::write_file(tmp.file("rings.csv"), csv);
  const map::RingPoses rings = map::read_ring_poses(tmp.file("rings.csv"));
  ASSERT_TRUE(rings.has_std && rings.has_encoder);
  const map::DefectPoses p = map::defect_poses(rings, {at(10.505), at(9.0)});
  ASSERT_EQ(p.rows.size(), 2u);
  // At 10.505 m (t = 50.5 s): the encoder is 2 % of 0.505 m short, the sigma 1 + 5.05 tenths of a mm.
  EXPECT_NEAR(p.rows[0].encoder_chainage_m, 10.505 - 0.02 * 0.505, 1e-6);
  EXPECT_NEAR(p.rows[0].chainage_std_m, 0.001 + 0.0001 * 50.5, 1e-6);
  // Before the first ring: the first ring's.
  EXPECT_NEAR(p.rows[1].encoder_chainage_m, 9.0, 1e-9);
  EXPECT_NEAR(p.rows[1].chainage_std_m, 0.001, 1e-9);
}

TEST(DefectPose, NoPoseColumnsNothingToAdd) {
  test::TempDir tmp;
  test::write_file(tmp.file("rings.csv"), "frame,t_s,distance_m,chainage_m\n0,0,0,1\n");
  const map::RingPoses rings = map::read_ring_poses(tmp.file("rings.csv"));
  EXPECT_FALSE(rings.any());
  const map::DefectPoses p = map::defect_poses(rings, {at(1)});
  EXPECT_FALSE(p.has_std || p.has_encoder);
  EXPECT_TRUE(std::isnan(p.rows[0].encoder_chainage_m));
}

}}  // namespace PIPESCAN_TEST_UNIT
