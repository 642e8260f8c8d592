// PNG charts (plot/chart.hpp): OpenCV drawing with anti-aliased lines and Hershey text; no
// clock, no randomness, so the bytes depend on the data only.
#include "pipescan/plot/chart.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "pipescan/core/error.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/image_write.hpp"

namespace pipescan::plot {

namespace {

// Okabe-Ito (colour-blind safe), BGR; the last is a neutral grey for reference lines.
const cv::Scalar kPalette[8] = {{178, 114, 0},  {0, 159, 230},  {115, 158, 0}, {66, 228, 240},
                                {167, 121, 204}, {0, 94, 213},  {233, 180, 86}, {140, 140, 140}};
const cv::Scalar kText(30, 30, 30), kAxis(60, 60, 60), kGrid(225, 225, 225), kWhite(255, 255, 255);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

cv::Scalar colour_of(int index) { return kPalette[((index % 8) + 8) % 8]; }

void put(cv::Mat& img, const std::string& s, cv::Point p, double scale, int align = -1, int thick = 1,
         const cv::Scalar& c = kText) {
  int base = 0;
  const cv::Size sz = cv::getTextSize(s, kFont, scale, thick, &base);
  if (align == 0) p.x -= sz.width / 2;
  if (align == 1) p.x -= sz.width;
  cv::putText(img, s, p, kFont, scale, c, thick, cv::LINE_AA);
}

// 1, 2 or 5 x 10^k giving at most `max_ticks` intervals.
double tick_step(double span, int max_ticks) {
  if (!(span > 0)) return 1;
  const double raw = span / max_ticks;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw * (1 - 1e-9)) return m * p;
  return 10 * p;
}

std::string tick_text(double v, double step) {
  if (std::abs(v) < step * 1e-6) v = 0;
  const int dec = std::max(0, int(std::ceil(-std::log10(step) - 1e-9)));
  char b[48];
  if (std::abs(v) >= 1e6 || (v != 0 && std::abs(v) < 1e-4))
    std::snprintf(b, sizeof b, "%.1e", v);
  else
    std::snprintf(b, sizeof b, "%.*f", std::min(dec, 6), v);
  return b;
}

struct Range {
  double lo = INFINITY, hi = -INFINITY;
  void add(double v) {
    if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  }
  bool ok() const { return lo <= hi; }
};

// Finishes a data range into an axis range: explicit limits win; a degenerate span widens.
void settle(Range& r, double want_lo, double want_hi, bool log_axis) {
  if (log_axis) {
    r.lo = std::log10(r.lo), r.hi = std::log10(r.hi);
    r.lo = std::floor(r.lo + 1e-9), r.hi = std::ceil(r.hi - 1e-9);
    if (r.hi <= r.lo) r.hi = r.lo + 1;
    if (std::isfinite(want_lo) && want_lo > 0) r.lo = std::log10(want_lo);
    if (std::isfinite(want_hi) && want_hi > 0) r.hi = std::log10(want_hi);
    return;
  }
  if (r.hi - r.lo < 1e-12) {
    const double pad = std::max(1e-9, std::abs(r.lo) * 0.05 + (r.lo == 0 ? 1 : 0));
    r.lo -= pad, r.hi += pad;
  } else {
    const double pad = 0.04 * (r.hi - r.lo);
    r.lo -= pad, r.hi += pad;
  }
  if (std::isfinite(want_lo)) r.lo = want_lo;
  if (std::isfinite(want_hi)) r.hi = want_hi;
  if (r.hi <= r.lo) r.hi = r.lo + 1;
}

// The plotting frame: margins, data-to-pixel mapping and the axes, grid and labels.
class Frame {
 public:
  Frame(const ChartSpec& spec, Range x, Range y, bool x_ticks)
      : spec_(spec), img_(std::max(200, spec.height_px), std::max(300, spec.width_px), CV_8UC3, kWhite), x_(x), y_(y) {
    left_ = 78, right_ = img_.cols - 20, top_ = spec.title.empty() ? 16 : 40, bottom_ = img_.rows - 52;
    draw_axes(x_ticks);
  }
  cv::Mat& img() { return img_; }
  double px(double x) const { return left_ + (x - x_.lo) / (x_.hi - x_.lo) * (right_ - left_); }
  double py(double y) const {
    const double v = spec_.log_y ? std::log10(y) : y;
    return bottom_ - (v - y_.lo) / (y_.hi - y_.lo) * (bottom_ - top_);
  }
  bool y_ok(double y) const { return std::isfinite(y) && (!spec_.log_y || y > 0); }
  cv::Point pt(double x, double y) const {
    return {int(std::lround(std::clamp(px(x), -1e4, 1e4) * 16)), int(std::lround(std::clamp(py(y), -1e4, 1e4) * 16))};
  }
  int left() const { return left_; }
  int right() const { return right_; }
  int top() const { return top_; }
  int bottom() const { return bottom_; }
  // Clips drawing to the plot area.
  cv::Mat plot_area() { return img_(cv::Rect(left_, top_, right_ - left_ + 1, bottom_ - top_ + 1)); }

  void ref_lines() {
    for (const RefLine& r : spec_.ref_lines) {
      if (!y_ok(r.y)) continue;
      const int y = int(std::lround(py(r.y)));
      if (y < top_ || y > bottom_) continue;
      cv::line(img_, {left_, y}, {right_, y}, colour_of(r.colour), 1, cv::LINE_AA);
      if (!r.label.empty()) put(img_, r.label, {right_ - 4, y - 4}, 0.42, 1, 1, colour_of(r.colour));
    }
  }

 private:
  void draw_axes(bool x_ticks) {
    if (!spec_.title.empty()) put(img_, spec_.title, {img_.cols / 2, 26}, 0.6, 0, 1);
    // y grid and ticks
    if (spec_.log_y) {
      for (int e = int(std::floor(y_.lo)); e <= int(std::ceil(y_.hi)); ++e) {
        for (int m = 1; m <= 9; ++m) {
          const double v = std::log10(m) + e;
          if (v < y_.lo - 1e-9 || v > y_.hi + 1e-9) continue;
          const int y = int(std::lround(bottom_ - (v - y_.lo) / (y_.hi - y_.lo) * (bottom_ - top_)));
          cv::line(img_, {left_, y}, {right_, y}, m == 1 ? kGrid : cv::Scalar(242, 242, 242), 1);
          if (m == 1) {
            char b[32];
            std::snprintf(b, sizeof b, "%g", std::pow(10.0, e));
            put(img_, b, {left_ - 6, y + 5}, 0.42, 1);
          }
        }
      }
    } else {
      const double step = tick_step(y_.hi - y_.lo, 8);
      for (double v = std::ceil(y_.lo / step) * step; v <= y_.hi + step * 1e-9; v += step) {
        const int y = int(std::lround(py(v)));
        cv::line(img_, {left_, y}, {right_, y}, kGrid, 1);
        put(img_, tick_text(v, step), {left_ - 6, y + 5}, 0.42, 1);
      }
    }
    if (x_ticks) {
      const double step = tick_step(x_.hi - x_.lo, 10);
      for (double v = std::ceil(x_.lo / step) * step; v <= x_.hi + step * 1e-9; v += step) {
        const int x = int(std::lround(px(v)));
        cv::line(img_, {x, top_}, {x, bottom_}, kGrid, 1);
        cv::line(img_, {x, bottom_}, {x, bottom_ + 5}, kAxis, 1);
        put(img_, tick_text(v, step), {x, bottom_ + 20}, 0.42, 0);
      }
    }
    cv::rectangle(img_, {left_, top_}, {right_, bottom_}, kAxis, 1);
    if (!spec_.x_label.empty()) put(img_, spec_.x_label, {(left_ + right_) / 2, img_.rows - 10}, 0.5, 0);
    if (!spec_.y_label.empty()) {
      // Rotated y label: draw on a strip and rotate it into the left margin.
      int base = 0;
      const cv::Size sz = cv::getTextSize(spec_.y_label, kFont, 0.5, 1, &base);
      cv::Mat strip(sz.height + base + 6, sz.width + 6, CV_8UC3, kWhite);
      cv::putText(strip, spec_.y_label, {3, sz.height + 3}, kFont, 0.5, kText, 1, cv::LINE_AA);
      cv::Mat rot;
      cv::rotate(strip, rot, cv::ROTATE_90_COUNTERCLOCKWISE);
      const int x0 = 4, y0 = std::max(0, (top_ + bottom_) / 2 - rot.rows / 2);
      const int h = std::min(rot.rows, img_.rows - y0), w = std::min(rot.cols, left_ - 40);
      if (h > 0 && w > 0) rot(cv::Rect(0, 0, w, h)).copyTo(img_(cv::Rect(x0, y0, w, h)));
    }
  }

  const ChartSpec& spec_;
  cv::Mat img_;
  Range x_, y_;
  int left_, right_, top_, bottom_;
};

void write_bytes(const std::string& path, const std::vector<unsigned char>& png) {
  io::ensure_parent_dir(path);
  io::write_atomically(path, [&](const std::string& tmp) {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) throw DataError(path, "cannot write the PNG");
    const bool ok = std::fwrite(png.data(), 1, png.size(), f) == png.size();
    if (std::fclose(f) != 0 || !ok) throw DataError(path, "cannot write the PNG");
  });
}

struct LegendItem {
  std::string label;
  cv::Scalar colour;
  bool points;
};

void legend(cv::Mat& img, int x_right, int y_top, const std::vector<LegendItem>& items) {
  if (items.empty()) return;
  int w = 0;
  for (const LegendItem& it : items) {
    int base = 0;
    w = std::max(w, cv::getTextSize(it.label, kFont, 0.42, 1, &base).width);
  }
  const int row = 18, x0 = x_right - w - 40, y0 = y_top + 6;
  cv::rectangle(img, {x0 - 6, y0 - 4}, {x_right - 4, y0 + row * int(items.size()) + 2}, kWhite, cv::FILLED);
  cv::rectangle(img, {x0 - 6, y0 - 4}, {x_right - 4, y0 + row * int(items.size()) + 2}, kGrid, 1);
  for (size_t i = 0; i < items.size(); ++i) {
    const int y = y0 + row * int(i) + row / 2;
    if (items[i].points)
      cv::circle(img, {x0 + 11, y}, 3, items[i].colour, cv::FILLED, cv::LINE_AA);
    else
      cv::line(img, {x0, y}, {x0 + 22, y}, items[i].colour, 2, cv::LINE_AA);
    put(img, items[i].label, {x0 + 28, y + 5}, 0.42);
  }
}

double quantile(const std::vector<double>& sorted, double q) {  // linear, as numpy's default
  const double pos = q * double(sorted.size() - 1);
  const size_t i = size_t(std::floor(pos));
  const double f = pos - double(i);
  return i + 1 < sorted.size() ? sorted[i] + f * (sorted[i + 1] - sorted[i]) : sorted[i];
}

}  // namespace

BoxStats box_stats(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  BoxStats b;
  b.n = v.size();
  if (v.empty()) return b;
  std::sort(v.begin(), v.end());
  b.q1 = quantile(v, 0.25), b.median = quantile(v, 0.5), b.q3 = quantile(v, 0.75);
  const double iqr = b.q3 - b.q1, lo = b.q1 - 1.5 * iqr, hi = b.q3 + 1.5 * iqr;
  b.whisker_lo = b.q1, b.whisker_hi = b.q3;
  double sum = 0;
  for (double x : v) {
    sum += x;
    if (x < lo || x > hi) {
      b.outliers.push_back(x);
      continue;
    }
    b.whisker_lo = std::min(b.whisker_lo, x), b.whisker_hi = std::max(b.whisker_hi, x);
  }
  b.mean = sum / double(v.size());
  return b;
}

std::vector<unsigned char> line_chart_png(const ChartSpec& spec, const std::vector<Series>& series) {
  Range xr, yr;
  for (const Series& s : series)
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i)
      if (std::isfinite(s.x[i]) && std::isfinite(s.y[i]) && (!spec.log_y || s.y[i] > 0)) xr.add(s.x[i]), yr.add(s.y[i]);
  for (const RefLine& r : spec.ref_lines)
    if (yr.ok() && std::isfinite(r.y) && (!spec.log_y || r.y > 0)) yr.add(r.y);
  if (!xr.ok()) throw DataError("line chart '" + spec.title + "': no finite point to draw");
  settle(xr, spec.x_min, spec.x_max, false);
  settle(yr, spec.y_min, spec.y_max, spec.log_y);
  Frame f(spec, xr, yr, true);
  f.ref_lines();
  cv::Mat area = f.plot_area();
  const cv::Point off(f.left() * 16, f.top() * 16);
  std::vector<LegendItem> items;
  for (size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    const cv::Scalar c = colour_of(s.colour >= 0 ? s.colour : int(k));
    const size_t n = std::min(s.x.size(), s.y.size());
    cv::Point prev;
    bool have_prev = false;
    for (size_t i = 0; i < n; ++i) {
      if (!std::isfinite(s.x[i]) || !f.y_ok(s.y[i])) {
        have_prev = false;  // a gap in the data is a gap in the line
        continue;
      }
      const cv::Point p = f.pt(s.x[i], s.y[i]) - off;
      if (s.style != SeriesStyle::Points && have_prev) cv::line(area, prev, p, c, s.thickness, cv::LINE_AA, 4);
      if (s.style != SeriesStyle::Line) cv::circle(area, p, std::max(1, s.thickness) * 16, c, cv::FILLED, cv::LINE_AA, 4);
      prev = p, have_prev = true;
    }
    if (!s.label.empty()) items.push_back({s.label, c, s.style == SeriesStyle::Points});
  }
  legend(f.img(), f.right(), f.top(), items);
  return io::encode_png(f.img(), 6);
}

std::vector<unsigned char> box_plot_png(const ChartSpec& spec, const std::vector<BoxGroup>& groups) {
  Range yr;
  std::vector<BoxStats> stats;
  for (const BoxGroup& g : groups) {
    std::vector<double> v;
    for (double x : g.values)
      if (std::isfinite(x) && (!spec.log_y || x > 0)) v.push_back(x);
    stats.push_back(box_stats(v));
    for (double x : v) yr.add(x);
  }
  if (!yr.ok()) throw DataError("box plot '" + spec.title + "': no finite value to draw");
  for (const RefLine& r : spec.ref_lines)
    if (std::isfinite(r.y) && (!spec.log_y || r.y > 0)) yr.add(r.y);
  Range xr;
  xr.lo = 0.5, xr.hi = double(groups.size()) + 0.5;
  settle(yr, spec.y_min, spec.y_max, spec.log_y);
  Frame f(spec, xr, yr, false);
  f.ref_lines();
  cv::Mat& img = f.img();
  const double slot = (f.right() - f.left()) / double(groups.size());
  const int half = int(std::max(4.0, std::min(40.0, slot * 0.28)));
  for (size_t k = 0; k < groups.size(); ++k) {
    const BoxStats& b = stats[k];
    const int x = int(std::lround(f.px(double(k) + 1)));
    put(img, groups[k].label, {x, f.bottom() + 20}, 0.42, 0);
    if (b.n == 0) continue;
    const cv::Scalar c = colour_of(0);
    auto Y = [&](double v) { return int(std::lround(f.py(v))); };
    cv::line(img, {x, Y(b.whisker_lo)}, {x, Y(b.q1)}, kAxis, 1, cv::LINE_AA);
    cv::line(img, {x, Y(b.q3)}, {x, Y(b.whisker_hi)}, kAxis, 1, cv::LINE_AA);
    cv::line(img, {x - half / 2, Y(b.whisker_lo)}, {x + half / 2, Y(b.whisker_lo)}, kAxis, 1, cv::LINE_AA);
    cv::line(img, {x - half / 2, Y(b.whisker_hi)}, {x + half / 2, Y(b.whisker_hi)}, kAxis, 1, cv::LINE_AA);
    cv::rectangle(img, {x - half, Y(b.q3)}, {x + half, Y(b.q1)}, c * 0.35 + kWhite * 0.65, cv::FILLED);
    cv::rectangle(img, {x - half, Y(b.q3)}, {x + half, Y(b.q1)}, c, 1, cv::LINE_AA);
    cv::line(img, {x - half, Y(b.median)}, {x + half, Y(b.median)}, colour_of(5), 2, cv::LINE_AA);
    cv::drawMarker(img, {x, Y(b.mean)}, kAxis, cv::MARKER_DIAMOND, 8, 1, cv::LINE_AA);
    for (double o : b.outliers) cv::circle(img, {x, Y(o)}, 3, kAxis, 1, cv::LINE_AA);
    char nb[32];
    std::snprintf(nb, sizeof nb, "n=%zu", b.n);
    put(img, nb, {x, f.bottom() + 36}, 0.36, 0, 1, cv::Scalar(110, 110, 110));
  }
  return io::encode_png(img, 6);
}

void write_line_chart(const std::string& path, const ChartSpec& spec, const std::vector<Series>& series) {
  write_bytes(path, line_chart_png(spec, series));
}
void write_box_plot(const std::string& path, const ChartSpec& spec, const std::vector<BoxGroup>& groups) {
  write_bytes(path, box_plot_png(spec, groups));
}

}  // namespace pipescan::plot
