// The report's unrolled true-colour (CCTV-style) sheets (report/engineering.hpp, ColourSheets):
// the rays' camera colour from rings/profiles.csv on a chainage x clock grid, drawn as PNG
// sheets with chainage and clock labels. OpenCV draws and encodes (io/image_write.hpp).
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "pipescan/io/csv.hpp"
#include "pipescan/io/image_write.hpp"
#include "pipescan/report/engineering.hpp"

namespace pipescan::report {

namespace {
constexpr int kRows = 360;       // 1 deg of clock per row
constexpr int kPxPerRow = 2;     // 720 px of clock
constexpr int kLeft = 44, kBottom = 34, kTop = 8, kRight = 12;
constexpr long kMaxCols = 200000;  // 1 km at 5 mm: the grid stays under 72 MB
}  // namespace

ColourSheets::ColourSheets(double from_m, double to_m) : from_m_(from_m) {
  if (!(to_m >= from_m) || !std::isfinite(from_m) || !std::isfinite(to_m)) return;
  cols_ = std::min(kMaxCols, long(std::floor((to_m - from_m) * 1000 / kColourStepMm)) + 1);
  rgb_.assign(size_t(cols_) * kRows * 3, 128);
  filled_.assign(size_t(cols_) * kRows, 0);
}

void ColourSheets::add(const RingProfile& ring) {
  if (cols_ == 0 || !std::isfinite(ring.chainage_m)) return;
  const long col = long(std::floor((ring.chainage_m - from_m_) * 1000 / kColourStepMm + 0.5));
  if (col < 0 || col >= cols_) return;
  // Each 1-deg row takes the ray nearest its centre (raycast's ray j sits at 360 j / N), so rings
  // of fewer than 360 rays leave no empty rows.
  const size_t n = std::min(ring.clock_deg.size(), ring.rgb.size() / 3);
  if (n == 0) return;
  for (int row = 0; row < kRows; ++row) {
    const size_t i = size_t(std::llround((row + 0.5) * double(n) / 360.0)) % n;
    if (!std::isfinite(ring.radius_mm[i])) continue;  // an invalid ray has no colour of its own
    const size_t cell = size_t(col) * kRows + size_t(row);
    for (size_t k = 0; k < 3; ++k) rgb_[cell * 3 + k] = ring.rgb[3 * i + k];
    filled_[cell] = 1;
    coloured_ += ring.rgb[3 * i] != 128 || ring.rgb[3 * i + 1] != 128 || ring.rgb[3 * i + 2] != 128;
  }
}

std::vector<HeatmapSheet> ColourSheets::sheets(double sheet_m) const {
  std::vector<HeatmapSheet> out;
  if (cols_ == 0 || !(sheet_m > 0)) return out;
  // A cell without a ray takes the nearest filled cell of its row within two columns (rings come
  // every 5-8 mm at 0.2 m/s and 30 fps, the grid's step is 5 mm); else it stays grey.
  auto colour_at = [&](long col, int row, cv::Vec3b& bgr) {
    for (long d : {0L, -1L, 1L, -2L, 2L}) {
      const long c = col + d;
      if (c < 0 || c >= cols_) continue;
      const size_t cell = size_t(c) * kRows + size_t(row);
      if (!filled_[cell]) continue;
      bgr = cv::Vec3b(rgb_[cell * 3 + 2], rgb_[cell * 3 + 1], rgb_[cell * 3]);
      return true;
    }
    return false;
  };
  const long per_sheet = std::max(1L, long(std::llround(sheet_m * 1000 / kColourStepMm)));
  for (long first = 0; first < cols_; first += per_sheet) {
    const long n = std::min(per_sheet, cols_ - first);
    // A short stretch is widened (up to 8 px per 5 mm) so it is not a sliver on the page.
    const int ppc = int(std::clamp(600L / std::max(n, 1L), 1L, 8L));
    cv::Mat3b img(kTop + kRows * kPxPerRow + kBottom, kLeft + int(n) * ppc + kRight, cv::Vec3b(255, 255, 255));
    for (long c = 0; c < n; ++c)
      for (int row = 0; row < kRows; ++row) {
        cv::Vec3b bgr(160, 160, 160);
        colour_at(first + c, row, bgr);
        for (int k = 0; k < kPxPerRow; ++k)
          for (int j = 0; j < ppc; ++j) img(kTop + row * kPxPerRow + k, kLeft + int(c) * ppc + j) = bgr;
      }
    const cv::Scalar ink(40, 40, 40);
    for (const auto& [label, clock] : {std::pair<const char*, int>{"12", 0}, {"3", 90}, {"6", 180}, {"9", 270}, {"12", 359}}) {
      const int y = kTop + clock * kPxPerRow;
      cv::line(img, {kLeft - 5, y}, {kLeft - 1, y}, ink, 1);
      cv::putText(img, label, {4, y + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45, ink, 1, cv::LINE_AA);
    }
    const double c0_m = from_m_ + double(first) * kColourStepMm / 1000, c1_m = c0_m + double(n) * kColourStepMm / 1000;
    const double step = nice_step((c1_m - c0_m) / std::max(2.0, double(n * ppc) / 120));
    for (long k = long(std::ceil(c0_m / step - 1e-9)); double(k) * step <= c1_m + 1e-9; ++k) {
      const int x = kLeft + int(std::lround((double(k) * step - c0_m) * 1000 / kColourStepMm * ppc));
      const int y = kTop + kRows * kPxPerRow;
      cv::line(img, {x, y}, {x, y + 5}, ink, 1);
      cv::putText(img, fixed_text(double(k) * step, tick_decimals(step)), {x - 12, y + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                  ink, 1, cv::LINE_AA);
    }
    const std::vector<unsigned char> png = io::encode_png(img);
    char name[32];
    std::snprintf(name, sizeof name, "colour_%03ld.png", first / per_sheet + 1);
    out.push_back({name, std::string(png.begin(), png.end())});
  }
  return out;
}

}  // namespace pipescan::report
