// The report's engineering figures against truth on pipesim's clean oval pipe
// (tests/data/scenes/clean-oval-445.yml: an ellipse of 453 x 437 mm, major axis at 120 deg, DN
// 445): the F3080 export's 1080 radii per ring give the X (3-9) and Y (12-6) diameters and the
// area of the ellipse; the per-metre table's capacity loss and minimum bore are the ellipse's.
// The render is the defects end-to-end test's (same cache entry): about 1 s of its own once that
// render is cached (the 25-frame render itself about 8 s).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <opencv2/imgproc.hpp>
#include <string>

#include "pipescan/deploy/ring_frame.hpp"
#include "pipescan/report/engineering.hpp"
#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {

using test::CsvTable;

// pipesim + triangulate + raycast, cached across test processes: the same tag, scene and
// arguments as tests/e2e/test_defects.cpp, so both use one render.
std::string prepared_oval() {
  const std::string scene = "clean-oval-445";
  const std::string text = test::read_file(test::source_dir() + "/tests/data/scenes/" + scene + ".yml");
  return test::cached_simulation("defects-" + scene, text, "--seed 1 --no-rgb", {"pipesim", "triangulate", "raycast"},
                                 [](const std::string& dir) {
                                   auto t = test::run_tool("triangulate", "-q '" + dir + "' '" + dir + "/derived/points.ply'");
                                   if (t.exit_code != 0) ADD_FAILURE() << "triangulate failed: " << t.err;
                                   if (t.exit_code != 0) return false;
                                   auto r = test::run_tool("raycast", "-q '" + dir + "' '" + dir + "/derived/points.ply' '" +
                                                                          dir + "/derived/rings'");
                                   if (r.exit_code != 0) ADD_FAILURE() << "raycast failed: " << r.err;
                                   return r.exit_code == 0;
                                 });
}

// The ellipse's diameter through its centre at clock angle `clock_deg`.
double ellipse_diameter(double a, double b, double axis_deg, double clock_deg) {
  const double p = (clock_deg - axis_deg) * M_PI / 180;
  return 2 * a * b / std::sqrt(b * b * std::cos(p) * std::cos(p) + a * a * std::sin(p) * std::sin(p));
}

double cell(const CsvTable& t, size_t row, const std::string& col) { return std::stod(t[row][size_t(test::csv_col(t, col))]); }

}  // namespace

TEST(ReportEngineeringE2E, OvalPipeDiametersAndAreaLossAgainstTruth) {
  const std::string dep = prepared_oval();
  ASSERT_FALSE(dep.empty());
  test::TempDir tmp;
  const std::string out = tmp.file("out");
  auto d = test::run_tool("defects", "'" + dep + "' '" + dep + "/derived/rings' '" + out + "'");
  ASSERT_EQ(d.exit_code, 0) << d.err;
  // The rings stay where raycast wrote them: the report reads rings/ under its derived folder.
  std::filesystem::create_directories(out + "/rings");
  for (const char* f : {"rings.csv", "profiles.csv"})
    std::filesystem::copy_file(dep + "/derived/rings/" + f, out + "/rings/" + f);
  auto r = test::run_tool("report", "--f3080 '" + dep + "' '" + out + "' '" + out + "/report.html'");
  ASSERT_EQ(r.exit_code, 0) << r.err;

  const double major = 453, minor = 437, axis = 120, dn = 445, a = major / 2, b = minor / 2;
  const double truth_x = ellipse_diameter(a, b, axis, 90), truth_y = ellipse_diameter(a, b, axis, 0);
  const double truth_loss = 100 * (1 - a * b / (dn * dn / 4));

  // F3080: 1080 rows per ring; X and Y from the opposite radii, the area from the 1080 radii.
  const CsvTable f = test::read_csv(out + "/report_f3080.csv");
  std::map<long, std::vector<double>> rings;
  for (size_t i = 1; i < f.size(); ++i) {
    auto& v = rings[std::stol(f[i][0])];
    v.push_back(f[i][size_t(test::csv_col(f, "radius_mm"))].empty() ? NAN : cell(f, i, "radius_mm"));
  }
  ASSERT_GT(rings.size(), 10u);
  double w_x = 0, w_y = 0, w_area = 0, sum_x = 0, sum_y = 0;
  for (const auto& [frame, v] : rings) {
    ASSERT_EQ(v.size(), 1080u) << "frame " << frame;
    // A few measurements are blank (the thin unseen seams): the nearest valid one within 2 deg,
    // and the area over the valid ones with the gaps bridged linearly.
    auto near = [&](int k) {
      for (int d = 0; d <= 6; ++d)
        for (int s : {k + d, k - d})
          if (std::isfinite(v[size_t((s + 1080) % 1080)])) return v[size_t((s + 1080) % 1080)];
      return double(NAN);
    };
    const double dx = near(270) + near(810), dy = near(0) + near(540);  // 90 + 270 deg, 0 + 180 deg
    double area = 0;
    for (int k = 0; k < 1080; ++k) {
      double r = v[size_t(k)];
      if (!std::isfinite(r)) {
        int lo = k, hi = k;
        while (!std::isfinite(v[size_t((lo + 1080) % 1080)]) && k - lo < 1080) --lo;
        while (!std::isfinite(v[size_t(hi % 1080)]) && hi - k < 1080) ++hi;
        const double a0 = v[size_t((lo + 1080) % 1080)], a1 = v[size_t(hi % 1080)];
        r = a0 + (a1 - a0) * double(k - lo) / double(hi - lo);
      }
      area += 0.5 * r * r * (2 * M_PI / 1080);
    }
    ASSERT_TRUE(std::isfinite(dx) && std::isfinite(dy) && std::isfinite(area)) << "frame " << frame;
    sum_x += dx, sum_y += dy;
    w_x = std::max(w_x, std::abs(dx - truth_x));
    w_y = std::max(w_y, std::abs(dy - truth_y));
    w_area = std::max(w_area, std::abs(100 * (1 - area / (M_PI * dn * dn / 4)) - truth_loss));
  }
  // Per-metre: the bin's capacity loss and minimum bore against the ellipse's.
  const CsvTable pm = test::read_csv(out + "/report_per_m.csv");
  ASSERT_EQ(pm.size(), 2u);  // one metre
  const double loss = cell(pm, 1, "capacity_loss_max_pct"), bore = cell(pm, 1, "min_bore_mm");
  const double tx = cell(pm, 1, "d_x_mean_mm"), ty = cell(pm, 1, "d_y_mean_mm");
  const double n = double(rings.size()), fx = sum_x / n, fy = sum_y / n;
  std::printf("%zu rings: F3080 X mean %.3f worst %.3f mm off (truth %.2f), Y mean %.3f worst %.3f mm off (truth %.2f), "
              "area loss worst %.3f pp off (truth %.3f %%); per-metre X %.3f, Y %.3f mm, capacity loss %.3f %%, "
              "minimum bore %.2f mm (truth %.1f)\n",
              rings.size(), fx, w_x, truth_x, fy, w_y, truth_y, w_area, truth_loss, tx, ty, loss, bore, minor);
  EXPECT_NEAR(tx, truth_x, 0.5);  // the table's (ovality.csv's smoothed diameters)
  EXPECT_NEAR(ty, truth_y, 0.5);
  EXPECT_NEAR(fx, truth_x, 0.5);  // the F3080 radii, raw per ring: their mean
  EXPECT_NEAR(fy, truth_y, 0.5);
  EXPECT_LT(w_x, 1.5);  // one ring's two raw rays: the 0.25 mm RMS wall and the ray noise
  EXPECT_LT(w_y, 1.5);
  EXPECT_LT(w_area, 0.2);
  EXPECT_NEAR(loss, truth_loss, 0.2);
  EXPECT_NEAR(bore, minor, 0.5);
  EXPECT_EQ(pm[1][size_t(test::csv_col(pm, "ovality"))], "pass");  // 1.8 % against the 5 % default
  const std::string html = test::read_file(out + "/report.html");
  EXPECT_NE(html.find("ASTM F3080: match to reference image"), std::string::npos);
}

// The RGB still of a tilted run (tests/data/scenes/still-tilted.yml: the robot at yaw 8, pitch
// -6 deg to the axis): a 10 mm bump painted red, 18 frames at 640 x 360. The
// still's outline, projected through the ring's pose (deploy/ring_frame.hpp), lies on the red
// paint the colour camera saw; the same outline with the tilt left out (the axis along the
// optical axis) misses it by more. About 5 s CPU (the render, triangulate and raycast) + 2 s.
TEST(ReportStillE2E, TiltedRunsStillOutlinesThePaintedDefect) {
  const std::string scene = test::read_file(test::source_dir() + "/tests/data/scenes/still-tilted.yml");
  const std::string dep = test::cached_simulation(
      "still-tilted", scene, "--seed 1 --frames-from-m 0.40 --frames-to-m 0.52", {"pipesim", "triangulate", "raycast"},
      [](const std::string& dir) {
        auto t = test::run_tool("triangulate", "-q '" + dir + "' '" + dir + "/derived/points.ply'");
        if (t.exit_code != 0) ADD_FAILURE() << "triangulate failed: " << t.err;
        if (t.exit_code != 0) return false;
        auto r = test::run_tool("raycast", "-q '" + dir + "' '" + dir + "/derived/points.ply' '" + dir + "/derived/rings'");
        if (r.exit_code != 0) ADD_FAILURE() << "raycast failed: " << r.err;
        return r.exit_code == 0;
      });
  ASSERT_FALSE(dep.empty());
  test::TempDir tmp;
  const std::string out = tmp.file("out");
  auto d = test::run_tool("defects", "'" + dep + "' '" + dep + "/derived/rings' '" + out + "'");
  ASSERT_EQ(d.exit_code, 0) << d.err;
  std::filesystem::create_directories(out + "/rings");
  for (const char* f : {"rings.csv", "profiles.csv"}) std::filesystem::copy_file(dep + "/derived/rings/" + f, out + "/rings/" + f);

  const report::DefectTable table = report::read_defects(out);
  ASSERT_FALSE(table.defects.empty()) << "the bump was not found";
  const report::DefectRow* bump = &table.defects.front();
  for (const report::DefectRow& r : table.defects)
    if (std::fabs(r.peak_mm) > std::fabs(bump->peak_mm)) bump = &r;
  const auto stills = report::defect_stills(dep, out, report::read_sections(out, table.unmeasured), {*bump}, 445, 1);
  ASSERT_EQ(stills.size(), 1u);
  const report::DefectStill& st = stills[0];
  ASSERT_FALSE(st.png.bytes.empty()) << st.note;
  const cv::Mat3b frame = test::imread(dep + "/frames/rgb/" + deploy::frame_file_name(st.frame), cv::IMREAD_COLOR);
  ASSERT_FALSE(frame.empty());

  // The red paint in the colour frame.
  std::vector<cv::Point> red;
  for (int y = 0; y < frame.rows; ++y)
    for (int x = 0; x < frame.cols; ++x) {
      const cv::Vec3b c = frame(y, x);
      if (c[2] > 80 && c[2] > 2 * c[1] && c[2] > 2 * c[0]) red.emplace_back(x, y);
    }
  ASSERT_GT(red.size(), 50u) << "no red paint in frame " << st.frame;
  // How much of the paint the outline holds, and how far its centre is from the paint's.
  auto judge = [&](const std::vector<cv::Point2d>& outline, double& inside, double& offset_px) {
    std::vector<cv::Point2f> poly;
    for (const cv::Point2d& p : outline)
      if (std::isfinite(p.x)) poly.emplace_back(float(p.x), float(p.y));
    size_t in = 0;
    cv::Point2d rc(0, 0), oc(0, 0);
    for (const cv::Point& p : red) {
      in += cv::pointPolygonTest(poly, cv::Point2f(float(p.x), float(p.y)), false) >= 0;
      rc += cv::Point2d(p);
    }
    for (const cv::Point2f& p : poly) oc += cv::Point2d(p);
    rc *= 1.0 / double(red.size());
    oc *= 1.0 / double(poly.size());
    inside = double(in) / double(red.size());
    offset_px = cv::norm(rc - oc);
  };
  double inside = 0, offset = 0;
  judge(st.outline_px, inside, offset);
  std::map<long, deploy::RingFrame> frames = deploy::read_ring_frames(out + "/rings/rings.csv", 1);
  deploy::RingFrame flat = frames.at(st.frame);
  std::printf("frame %ld: pitch %.2f yaw %.2f deg; defect %d %.1f mm\n", st.frame, flat.pitch_deg, flat.yaw_deg, bump->id,
              bump->peak_mm);
  flat.pitch_deg = flat.yaw_deg = 0;
  double inside_flat = 0, offset_flat = 0;
  judge(report::still_outline(deploy::read_stereo_yml(dep + "/calib/stereo.yml"), flat, *bump, 445), inside_flat, offset_flat);
  std::printf("red paint %zu px: inside the outline %.0f %% (centre %.1f px off); without the tilt %.0f %% (%.1f px off)\n",
              red.size(), 100 * inside, offset, 100 * inside_flat, offset_flat);
  // The outline is the thresholded extent on the nominal wall: smaller than the painted cosine
  // footprint, whose low edges stay outside it (measured: 49 % inside, centres 1.7 px apart;
  // without the tilt 0 % and 29.3 px).
  EXPECT_GT(inside, 0.35);
  EXPECT_LT(offset, 6);
  EXPECT_LT(inside_flat, inside / 2);
  EXPECT_GT(offset_flat, 3 * offset);
}

}}  // namespace PIPESCAN_TEST_UNIT
