// Rendered chessboards (sim/checkerboard) through the calibrate entry point: the recovered
// calibration must match the rig that rendered them.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include <cstdio>
#include <filesystem>

#include "pipescan/calib/stereo_calib.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/sim/checkerboard.hpp"
#include "pipescan/sim/render.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

double rot_angle_deg(const cv::Matx33d& A, const cv::Matx33d& B) {
  cv::Vec3d r;
  cv::Rodrigues(cv::Mat(A * B.t()), r);
  return cv::norm(r) * 180 / CV_PI;
}

}  // namespace

TEST(CheckerboardSim, PosesAreVariedAndVisible) {
  const auto rig = sim::default_rig();
  sim::ChessboardSpec board;
  const auto poses = sim::checkerboard_poses(rig, board, 15);
  ASSERT_EQ(poses.size(), 15u);
  double zmin = 1e9, zmax = 0, tilt_max = 0;
  for (const auto& p : poses) {
    zmin = std::min(zmin, p.t[2]);
    zmax = std::max(zmax, p.t[2]);
    tilt_max = std::max(tilt_max, std::acos(std::abs(p.R(2, 2))) * 180 / CV_PI);
  }
  EXPECT_GT(tilt_max, 30);
  EXPECT_GT(zmax - zmin, 50);
  // Deterministic.
  const auto again = sim::checkerboard_poses(rig, board, 15);
  for (size_t i = 0; i < poses.size(); ++i) EXPECT_EQ(cv::norm(poses[i].t - again[i].t), 0.0);
  // More views than the base layout: jittered, still placeable.
  EXPECT_EQ(sim::checkerboard_poses(rig, board, 20).size(), 20u);
}

TEST(CheckerboardSim, RenderIsDeterministicAndShowsTheBoard) {
  auto rig = sim::default_rig(60, 100, 320, 180);
  sim::ChessboardSpec board;
  board.square_mm = 30;
  sim::ChessboardRenderer r(rig, board);
  sim::BoardPose pose;
  pose.t = cv::Vec3d(-135, -75, 600);
  const cv::Mat a = r.render(deploy::Camera::Left, pose, 7), b = r.render(deploy::Camera::Left, pose, 7);
  const cv::Mat c = r.render(deploy::Camera::Left, pose, 8);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_INF), 0.0);
  double lo, hi;
  cv::minMaxLoc(a, &lo, &hi);
  EXPECT_LT(lo, 30);
  EXPECT_GT(hi, 150);
  const cv::Mat rgb = r.render(deploy::Camera::Rgb, pose, 7);
  EXPECT_EQ(rgb.type(), CV_8UC3);
}

TEST(CheckerboardSim, CalibrateRecoversTheRenderingRig) {
  const auto rig = sim::default_rig();
  sim::ChessboardSpec board;
  test::TempDir d;
  sim::write_checkerboard_set(d.file("cb"), rig, board, 15, 1);
  ASSERT_TRUE(fs::exists(d.file("cb/left/000.png")));
  ASSERT_TRUE(fs::exists(d.file("cb/rgb/014.png")));

  calib::CalibrateOptions opt;
  opt.board_cols = board.inner_cols;
  opt.board_rows = board.inner_rows;
  opt.square_mm = board.square_mm;
  const calib::CalibrationResult res = calib::calibrate_dir(d.file("cb"), opt);
  const auto& c = res.calib;
  std::printf("rendered (15 views, 1280x720, default_rig): used %d/%zu, rms left %.4f right %.4f stereo %.4f "
              "rgb %.4f rgb-stereo %.4f px\n",
              res.used_views, res.views.size(), res.left_rms_px, res.right_rms_px, res.stereo_rms_px, res.rgb_rms_px,
              res.rgb_stereo_rms_px);
  std::printf("K1 fx %.3f (%.3f) fy %.3f (%.3f) cx %.3f (%.3f) cy %.3f (%.3f); |T| %.4f mm (%.4f); R err %.4f deg; "
              "T3 (%.3f %.3f %.3f) vs (%.3f %.3f %.3f)\n",
              c.K1(0, 0), rig.K1(0, 0), c.K1(1, 1), rig.K1(1, 1), c.K1(0, 2), rig.K1(0, 2), c.K1(1, 2), rig.K1(1, 2),
              cv::norm(c.T), cv::norm(rig.T), rot_angle_deg(c.R, rig.R), c.T3[0], c.T3[1], c.T3[2], rig.T3[0],
              rig.T3[1], rig.T3[2]);
  for (const auto& v : res.views)
    if (!v.note.empty()) std::printf("view %s: %s\n", v.key.c_str(), v.note.c_str());
  EXPECT_EQ(res.used_views, 15);
  EXPECT_NEAR(c.K1(0, 0), rig.K1(0, 0), 0.005 * rig.K1(0, 0));
  EXPECT_NEAR(c.K1(1, 1), rig.K1(1, 1), 0.005 * rig.K1(1, 1));
  EXPECT_NEAR(c.K1(0, 2), rig.K1(0, 2), 1.0);
  EXPECT_NEAR(c.K1(1, 2), rig.K1(1, 2), 1.0);
  EXPECT_NEAR(cv::norm(c.T), cv::norm(rig.T), 0.5);
  EXPECT_LT(res.left_rms_px, 0.3);
  EXPECT_LT(res.right_rms_px, 0.3);
  EXPECT_LT(res.stereo_rms_px, 0.3);
  EXPECT_LT(res.rgb_rms_px, 0.3);
  EXPECT_LT(res.rgb_stereo_rms_px, 0.3);
  EXPECT_LT(rot_angle_deg(c.R, rig.R), 0.1);
  EXPECT_LT(cv::norm(c.T3 - rig.T3), 1.0);
  EXPECT_EQ(c.rgb_width, rig.rgb_width);
}

}}  // namespace PIPESCAN_TEST_UNIT
