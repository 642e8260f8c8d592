#pragma once
// Small PNG charts for tool diagnostics and reports (gptrain fits, localisation error box
// plots, SLAM matches, thickness along chainage): line/scatter charts and box plots drawn with
// OpenCV, deterministic bytes, written atomically. Not a plotting library: axes with nice
// ticks, a legend, reference lines, optional log y. OpenCV stays out of this header.
// A module of its own below the tools' modules (it depends on core and io only), so rfid and
// report can both draw.
#include <limits>
#include <string>
#include <vector>

namespace pipescan::plot {

enum class SeriesStyle { Line, Points, LinePoints };

struct Series {
  std::string label;  // legend text; empty: not in the legend
  std::vector<double> x, y;
  SeriesStyle style = SeriesStyle::Line;
  int colour = -1;  // palette index (0..7); -1: the series' position in the chart
  int thickness = 2;  // line width / point radius in px
};

struct RefLine {   // a horizontal line across the plot, e.g. a spec limit
  double y = 0;
  std::string label;
  int colour = 7;  // palette index; 7 = grey
};

struct ChartSpec {
  std::string title, x_label, y_label;
  int width_px = 1000, height_px = 500;
  bool log_y = false;            // decades; non-positive values are dropped
  // Axis limits; NaN (default): from the data with a small margin.
  double x_min = kAuto, x_max = kAuto, y_min = kAuto, y_max = kAuto;
  std::vector<RefLine> ref_lines;

  static constexpr double kAuto = std::numeric_limits<double>::quiet_NaN();
};

struct BoxGroup {
  std::string label;            // under the box
  std::vector<double> values;   // one sample per run; NaN entries are ignored
};

// Five-number summary as drawn: whiskers at the furthest values within 1.5 IQR of the box
// (Tukey), points beyond them drawn as outliers. Exposed for tests and for tables beside plots.
struct BoxStats {
  double q1 = 0, median = 0, q3 = 0, whisker_lo = 0, whisker_hi = 0, mean = 0;
  size_t n = 0;
  std::vector<double> outliers;
};
BoxStats box_stats(std::vector<double> values);

// PNG bytes (for embedding in HTML) and file writers. Throw DataError when there is nothing to
// draw (no finite point) or the file cannot be written; nothing is left behind on failure.
std::vector<unsigned char> line_chart_png(const ChartSpec& spec, const std::vector<Series>& series);
std::vector<unsigned char> box_plot_png(const ChartSpec& spec, const std::vector<BoxGroup>& groups);
void write_line_chart(const std::string& path, const ChartSpec& spec, const std::vector<Series>& series);
void write_box_plot(const std::string& path, const ChartSpec& spec, const std::vector<BoxGroup>& groups);

}  // namespace pipescan::plot
