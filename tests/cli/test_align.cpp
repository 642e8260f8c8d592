// align-scans and compare-report as tools, on synthetic scans (as tests/unit/test_align.cpp):
// bad input (other pipe, disjoint chainage, no pose source) exits 1 with a clear message and no
// output; the report is self-contained, escapes a hostile pipe_id, and renders in headless Chromium.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <regex>

#include "pipescan/deploy/poses.hpp"
#include "pipescan/map/synthetic.hpp"
#include "align_scans_fixture.hpp"
#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

using namespace pipescan::test::align_scans;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }
}  // namespace

TEST(AlignCli, BadInputExitsOneWithAMessage) {
  test::TempDir t;
  make_scan(t.file("a"), t.file("pa.csv"), 1.0, 0, 0, false, true);
  make_scan(t.file("b"), t.file("pb.csv"), 1.05, 0, 0, true, true, "SYN-OTHER");
  make_scan(t.file("c"), t.file("pc.csv"), 6.0, 0, 0, true, true);
  const std::string poses = " --poses-a " + q(t.file("pa.csv"));
  auto r = test::run_tool("align-scans", poses + " --poses-b " + q(t.file("pb.csv")) + " " + q(t.file("a")) + " " +
                                             q(t.file("b")) + " " + q(t.file("o1")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("pipe_id 'SYN-A'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t.file("o1/align.json")));
  r = test::run_tool("align-scans", poses + " --poses-b " + q(t.file("pb.csv")) + " --force " + q(t.file("a")) + " " +
                                        q(t.file("b")) + " " + q(t.file("o1")));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(t.file("o1/align.json")));
  EXPECT_TRUE(fs::exists(t.file("o1/align.json.meta.json")));
  r = test::run_tool("align-scans", poses + " --poses-b " + q(t.file("pc.csv")) + " " + q(t.file("a")) + " " +
                                        q(t.file("c")) + " " + q(t.file("o2")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("disjoint chainage ranges"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t.file("o2/align.json")));
  // Scan c has no pose file, no derived/poses and no wheel encoder.
  r = test::run_tool("align-scans", poses + " " + q(t.file("a")) + " " + q(t.file("c")) + " " + q(t.file("o3")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("a pose source"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("odometry/encoder.csv"), std::string::npos) << r.err;
  // No rings at all.
  r = test::run_tool("align-scans", poses + " " + q(t.file("a")) + " " + q(t.file("nothing")) + " " + q(t.file("o4")));
  EXPECT_EQ(r.exit_code, 1);
  r = test::run_tool("compare-report", q(t.file("o3")) + " " + q(t.file("r.html")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("align.json"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t.file("r.html")));
}

TEST(AlignCli, ReportIsSelfContainedEscapedAndRenders) {
  test::TempDir t;
  const std::string hostile = "<b>\"x\"&</b>";
  make_scan(t.file("a"), t.file("pa.csv"), 1.0, 0, 0, false, true, hostile);
  make_scan(t.file("b"), t.file("pb.csv"), 1.053, 0.037, 2.0, true, true, hostile);
  auto r = test::run_tool("align-scans", "--poses-a " + q(t.file("pa.csv")) + " --poses-b " + q(t.file("pb.csv")) + " " +
                                             q(t.file("a")) + " " + q(t.file("b")) + " " + q(t.file("out")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"align.json", "difference.csv", "difference.exr", "difference.ply", "difference.vtk",
                        "difference/sheet_001.png", "per_metre.csv", "thin_spots.csv", "defect_changes.csv", "along.csv"})
    EXPECT_TRUE(fs::exists(t.file(std::string("out/") + f))) << f;
  const std::string html = t.file("report.html");
  r = test::run_tool("compare-report", q(t.file("out")) + " " + q(html));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string page = test::read_file(html);
  EXPECT_EQ(page.find(hostile), std::string::npos) << "unescaped pipe_id";
  EXPECT_NE(page.find("&lt;b&gt;&quot;x&quot;&amp;&lt;/b&gt;"), std::string::npos);
  EXPECT_FALSE(std::regex_search(page, std::regex("(src|href)=\"(?!data:)", std::regex::icase)));
  EXPECT_EQ(page.find("http://"), std::string::npos);
  EXPECT_EQ(page.find("https://"), std::string::npos);
  EXPECT_EQ(page.find(t.path()), std::string::npos) << "an absolute path on the page";
  EXPECT_NE(page.find("FAIL"), std::string::npos);  // the 0.5 mm thin spot is under the 2 mm spec
  EXPECT_NE(page.find("<svg"), std::string::npos);
  EXPECT_GE(std::count(page.begin(), page.end(), '\n'), 20);
  EXPECT_NE(page.find("data:image/png;base64,"), std::string::npos);
  // A rerun gives the same bytes.
  r = test::run_tool("compare-report", q(t.file("out")) + " " + q(t.file("report2.html")));
  ASSERT_EQ(r.exit_code, 0);
  EXPECT_EQ(test::read_file(t.file("report2.html")), page);

  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install chromium", "chromium");
  const std::string png = t.file("shot.png");
  auto c = test::run_shell("timeout 120 chromium --headless --disable-gpu --no-sandbox --hide-scrollbars "
                           "--user-data-dir=" + q(t.file("chromium-profile")) + " --screenshot=" + q(png) +
                           " --window-size=1280,2400 " + q("file://" + html));
  ASSERT_TRUE(fs::exists(png)) << c.err;
  const cv::Mat3b img = test::imread(png, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  cv::Scalar mean, stddev;
  cv::meanStdDev(img, mean, stddev);
  EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 30.0) << "a blank page";
  // Blue pixels: the thin spot under spec on the thickness sheet, and the colour bar.
  int blue = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img(y, x);
      blue += p[0] > 90 && p[2] < 60 && p[0] > p[2] + 50;
    }
  EXPECT_GT(blue, 300);
}

}}  // namespace PIPESCAN_TEST_UNIT
