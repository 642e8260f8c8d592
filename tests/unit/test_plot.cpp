#include <gtest/gtest.h>

#include <cmath>

#include "pipescan/core/error.hpp"
#include "pipescan/plot/chart.hpp"
#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

TEST(Plot, BoxStatsMatchTukeyWithLinearQuantiles) {
  // numpy.percentile([1..9, 100], [25, 50, 75]) = 3.25, 5.5, 7.75; 100 is beyond q3 + 1.5 IQR.
  plot::BoxStats b = plot::box_stats({5, 1, 2, 3, 4, 6, 7, 8, 9, 100, NAN});
  EXPECT_EQ(b.n, 10u);
  EXPECT_DOUBLE_EQ(b.q1, 3.25);
  EXPECT_DOUBLE_EQ(b.median, 5.5);
  EXPECT_DOUBLE_EQ(b.q3, 7.75);
  EXPECT_DOUBLE_EQ(b.whisker_lo, 1);
  EXPECT_DOUBLE_EQ(b.whisker_hi, 9);
  ASSERT_EQ(b.outliers.size(), 1u);
  EXPECT_DOUBLE_EQ(b.outliers[0], 100);
  EXPECT_DOUBLE_EQ(b.mean, 14.5);
}

TEST(Plot, LineChartDrawsTheSeriesWhereItBelongs) {
  plot::ChartSpec spec;
  spec.title = "t";
  spec.x_label = "chainage (m)";
  spec.y_label = "RSSI (dBm)";
  spec.x_min = 0, spec.x_max = 10, spec.y_min = 0, spec.y_max = 10;
  plot::Series s;
  s.x = {0, 10};
  s.y = {5, 5};
  s.colour = 1;  // orange: BGR (0, 159, 230)
  s.thickness = 3;
  std::vector<unsigned char> png = plot::line_chart_png(spec, {s});
  cv::Mat img = test::imdecode(png, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 1000);
  EXPECT_EQ(img.rows, 500);
  // Count orange pixels per row: the line is horizontal, so they sit on a few rows only.
  int rows_with = 0, total = 0;
  for (int y = 0; y < img.rows; ++y) {
    int n = 0;
    for (int x = 0; x < img.cols; ++x) {
      cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      if (std::abs(p[0] - 0) < 30 && std::abs(p[1] - 159) < 30 && std::abs(p[2] - 230) < 30) ++n;
    }
    if (n > 500) ++rows_with;
    total += n;
  }
  EXPECT_GE(rows_with, 2);
  EXPECT_LE(rows_with, 5);
  // Same input, same bytes.
  EXPECT_EQ(png, plot::line_chart_png(spec, {s}));
}

TEST(Plot, NothingToDrawIsAnErrorAndWritesNothing) {
  test::TempDir dir;
  plot::ChartSpec spec;
  plot::Series s;
  s.x = {1, 2};
  s.y = {NAN, NAN};
  EXPECT_THROW(plot::write_line_chart(dir.file("x.png"), spec, {s}), DataError);
  EXPECT_THROW(plot::write_box_plot(dir.file("y.png"), spec, {{"a", {}}}), DataError);
  spec.log_y = true;
  EXPECT_THROW(plot::write_box_plot(dir.file("z.png"), spec, {{"a", {-1, 0}}}), DataError);
  EXPECT_TRUE(test::imread(dir.file("x.png")).empty());
}

TEST(Plot, BoxPlotLogAxisWritesAFile) {
  test::TempDir dir;
  plot::ChartSpec spec;
  spec.title = "localisation error";
  spec.y_label = "abs error (mm)";
  spec.log_y = true;
  spec.ref_lines.push_back({2.0, "target 2 mm"});
  plot::write_box_plot(dir.file("sub/box.png"), spec,
                         {{"twin", {1.1, 1.5, 1.9, 2.2, 1.3}}, {"single", {20, 35, 18, 60, 300}}});
  cv::Mat img = test::imread(dir.file("sub/box.png"));
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 1000);
}

}}  // namespace PIPESCAN_TEST_UNIT
