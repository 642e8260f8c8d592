// calibrate --laser-of: pipesim's laser views of a mono rig (calib/laser/{on,off}/) back to the
// laser plane pipesim wrote, within a fraction of a millimetre (docs/calibration.md#laser-surface).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/calib/laser_calib.hpp"
#include "test_support.hpp"

using namespace pipescan;
namespace fs = std::filesystem;

namespace {
std::string q(const std::string& s) { return "'" + s + "'"; }
}  // namespace

TEST(LaserCalibrateCli, MonoRigLaserViewsGiveTheRenderedPlane) {
  const std::string text = test::read_file(test::source_dir() + "/tests/data/scenes/mono-300-ir.yml");
  const std::string dep = test::cached_simulation("laser-views", text, "--seed 1 --frames-max 1 --checkerboard 6 --no-truth-maps");
  ASSERT_FALSE(dep.empty());
  ASSERT_TRUE(fs::exists(dep + "/calib/laser/on/000.png"));
  ASSERT_TRUE(fs::exists(dep + "/calib/laser/off/005.png"));
  test::TempDir tmp;
  const std::string out = tmp.file("laser.yml");
  auto r = test::run_tool("calibrate", "--square-mm 30 --laser-of " + q(dep + "/calib/stereo.yml") + " " +
                                           q(dep + "/calib/laser") + " " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const deploy::StereoCalib given = deploy::read_stereo_yml(dep + "/calib/stereo.yml"), got = deploy::read_stereo_yml(out);
  ASSERT_TRUE(got.laser_plane && given.laser_plane);
  EXPECT_TRUE(got.mono);
  const cv::Vec4d p = *got.laser_plane;
  const double offset_mm = -p[3] / p[2] - 250, dd = calib::diameter_change_mm(*given.laser_plane, p, 300);
  const nlohmann::json side = nlohmann::json::parse(test::read_file(out + ".meta.json"));
  const nlohmann::json& s = side["summary"];
  std::printf("laser plane from pipesim's views: %d views, %d points, RMS %.3f mm, on-axis offset %+.3f mm, "
              "diameter effect %+.3f mm (std %.3f mm)\n",
              s["views_used"].get<int>(), s["points"].get<int>(), s["rms_mm"].get<double>(), offset_mm, dd,
              s["diameter_std_mm"].get<double>());
  EXPECT_EQ(s["views_used"].get<int>(), 6);
  EXPECT_LT(s["rms_mm"].get<double>(), 0.3);
  EXPECT_LT(std::abs(offset_mm), 0.3);
  EXPECT_LT(std::abs(dd), 0.1);
  EXPECT_NEAR(s["diameter_change_from_given_mm"].get<double>(), dd, 1e-9);
  // A folder without on/: exit 1 naming what is expected, nothing written.
  auto bad = test::run_tool("calibrate", "--laser-of " + q(dep + "/calib/stereo.yml") + " " + q(dep + "/calib") + " " +
                                             q(tmp.file("bad.yml")));
  EXPECT_EQ(bad.exit_code, 1) << bad.err;
  EXPECT_NE(bad.err.find("a folder on/ of laser-on chessboard views"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(tmp.file("bad.yml")));
}
