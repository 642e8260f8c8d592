#include "pipescan/map/heatmap.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <regex>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/image_write.hpp"
#include "pipescan/io/text_bounds.hpp"
#include "pipescan/io/ply.hpp"

namespace fs = std::filesystem;

namespace pipescan::map {

namespace {

// ColorBrewer RdBu (11 classes), from -range (dark blue) through white to +range (dark red).
constexpr unsigned char kRdBu[11][3] = {{5, 48, 97},    {33, 102, 172}, {67, 147, 195},  {146, 197, 222},
                                        {209, 229, 240}, {247, 247, 247}, {253, 219, 199}, {244, 165, 130},
                                        {214, 96, 77},   {178, 24, 43},   {103, 0, 31}};

std::string sheet_name(int index) {  // 1-based
  char b[32];
  std::snprintf(b, sizeof b, "sheet_%03d.png", index);
  return b;
}

// Tick spacing 1, 2 or 5 x 10^k giving at most `max_ticks` intervals over `span`.
double tick_step(double span, int max_ticks) {
  double s = nice_ceil(span / max_ticks);
  return s > 0 ? s : 1;
}

int decimals_for(double step) { return std::max(0, int(std::ceil(-std::log10(step) - 1e-9))); }
// Fewest decimals (up to 4) that print v exactly: 2.5 -> 1, 0.25 -> 2, 3 -> 0.
int exact_decimals(double v) {
  for (int d = 0; d < 4; ++d) {
    const double s = v * std::pow(10.0, d);
    if (std::abs(s - std::round(s)) < 1e-6 * std::max(1.0, std::abs(s))) return d;
  }
  return 4;
}

const cv::Scalar kBlack(0, 0, 0), kText(30, 30, 30);
// Hatching of low-confidence cells: diagonal lines over the colour of what was read there, dark
// on a light colour and light on a dark one (the scale's dark blue and red ends).
const cv::Vec3b kHatchRgb(40, 40, 40), kHatchLightRgb(225, 225, 225);
cv::Vec3b hatch_on(const cv::Vec3b& c) {
  return 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2] < 110 ? kHatchLightRgb : kHatchRgb;
}
constexpr int kHatchPeriodPx = 7, kHatchWidthPx = 2;
// Cells a ring passed without seeing (Grid::occluded, the shadow behind a protrusion): the grey
// of no data crossed by the other diagonal, so they read as unmeasured, not as a measured comb.
const cv::Vec3b kOccludedLineRgb(90, 90, 90);
bool occluded_line(int x, int y) { return ((x - y) % kHatchPeriodPx + kHatchPeriodPx) % kHatchPeriodPx < kHatchWidthPx; }
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

void text(cv::Mat& img, const std::string& s, cv::Point p, double scale, int thick = 1, int align = -1,
          const cv::Scalar& colour = kText) {
  int base = 0;
  cv::Size sz = cv::getTextSize(s, kFont, scale, thick, &base);
  if (align == 0) p.x -= sz.width / 2;
  if (align == 1) p.x -= sz.width;
  cv::putText(img, s, p, kFont, scale, colour, thick, cv::LINE_AA);
}
// Vertical centring of a label on y.
int vmid(int y, double scale) {
  int base = 0;
  return y + cv::getTextSize("0", kFont, scale, 1, &base).height / 2;
}

// Each defect's extent as a black box on the plot (two where its clock range wraps past 12), its
// id above the box's top-left corner on a white halo; clipped to the plot.
void draw_outlines(cv::Mat3b& img, const cv::Rect& plot, double from_m, double to_m, const std::vector<SheetOutline>& outlines) {
  const double span = to_m - from_m;
  cv::Mat3b roi = img(plot);
  for (const SheetOutline& o : outlines) {
    if (o.chainage_end_m < from_m || o.chainage_start_m > to_m) continue;
    const int x0 = int(std::floor((o.chainage_start_m - from_m) / span * plot.width)),
              x1 = int(std::ceil((o.chainage_end_m - from_m) / span * plot.width));
    auto y_of = [&](double clock) { return int(std::lround(clock / 360.0 * plot.height)); };
    std::vector<std::pair<int, int>> ys;
    const double c0 = std::fmod(o.clock_start_deg + 360, 360), c1 = std::fmod(o.clock_end_deg + 360, 360);
    if (c1 >= c0) {
      ys.push_back({y_of(c0), y_of(c1)});
    } else {
      ys.push_back({y_of(c0), plot.height + 2});
      ys.push_back({-3, y_of(c1)});
    }
    for (const auto& [y0, y1] : ys) cv::rectangle(roi, cv::Point(x0 - 1, y0 - 1), cv::Point(x1 + 1, y1 + 1), kBlack, 2);
    const std::string id = std::to_string(o.id);
    const cv::Point at(std::clamp(x0, 2, plot.width - 30), std::clamp(ys[0].first - 5, 14, plot.height - 4));
    cv::putText(roi, id, at, kFont, 0.5, cv::Scalar(255, 255, 255), 4, cv::LINE_AA);
    cv::putText(roi, id, at, kFont, 0.5, kBlack, 1, cv::LINE_AA);
  }
}

std::string signed_mm(double v, int dec) {
  if (std::abs(v) < 1e-12) return "0";
  return (v > 0 ? "+" : "") + io::format_fixed(v, dec);
}
}  // namespace

void HeatmapOptions::register_options(cli::OptionSet& set) {
  grid.register_options(set);
  set.add("min-confidence", min_confidence, "",
          "cells with data below this confidence are low-confidence: hatched on the sheets, left out of the "
          "deviation extremes, the colour range and the coverage",
          0.0, 1.0);
  set.add("range-mm", range_mm, "mm", "colour scale -range .. +range (0: from the data, 99th percentile of |deviation| rounded up)",
          0.0, 10000.0);
  set.add("range-percentile", range_percentile, "%",
          "the automatic colour range's percentile of |deviation| (e.g. 90: a tighter scale on which 1-3 mm defects show)",
          50.0, 100.0);
  set.add("defects", defects_file, "FILE", "defects.json (the defects tool's): outline and number its defects on the sheets");
  set.add("mesh-colour", mesh_colour, "TEXT",
          "mesh.ply's vertex colour: camera, or deviation (the sheets' scale: inward blue, outward red)");
  set.add("sheet-length-m", sheet_length_m, "m", "chainage per heat-map sheet (PNG)", 0.1, 100000.0);
  set.add("sheet-width-px", sheet_width_px, "px", "plot width of a sheet (chainage axis)", 100, 20000);
  set.add("sheet-height-px", sheet_height_px, "px", "plot height of a sheet (clock axis, 360 deg)", 90, 10000);
  set.flag("no-png", no_png, "do not write the heatmap/sheet_NNN.png sheets");
  set.flag("no-exr", no_exr, "do not write heatmap/heatmap.exr");
  set.flag("no-ply", no_ply, "do not write cloud_heat.ply and mesh.ply");
  set.flag("no-vtk", no_vtk, "do not write pipe.vtk");
  set.add("section-m", section_m, "m",
          "a grid longer than two sections gets the cloud, mesh and VTK per section of this chainage (sections/, "
          "index.csv) plus an overview (mesh_overview.ply, pipe.vtk); 0: always one file each",
          0.0, 100000.0);
  set.add("overview-step-mm", overview_step_mm, "mm", "the sectioned run's overview: row spacing (whole grid rows)", 0.1,
          10000.0);
  set.add("overview-clock-deg", overview_clock_deg, "deg", "the sectioned run's overview: column width (whole grid columns)",
          0.01, 120.0);
}

namespace {
// m x 10^e, dividing for negative e so that 6 x 10^-1 is 0.6, not 0.6000000000000001.
double scaled(double m, int e) { return e >= 0 ? m * std::pow(10.0, e) : m / std::pow(10.0, -e); }
}  // namespace

double nice_ceil(double v) {
  if (!(v > 0)) return 0;
  const int e = int(std::floor(std::log10(v)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (scaled(m, e) >= v * (1 - 1e-9)) return scaled(m, e);
  return scaled(10, e);
}

double range_ceil(double v) {
  if (!(v > 0)) return 0;
  const int e = int(std::floor(std::log10(v)));
  for (double m : {1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0})
    if (scaled(m, e) >= v * (1 - 1e-9)) return scaled(m, e);
  return scaled(10, e);
}

cv::Vec3b deviation_rgb(float d, double range_mm) {
  if (!std::isfinite(d)) return kUnmeasuredRgb;
  double t = (double(d) / range_mm + 1) * 5;  // 0 .. 10
  t = std::clamp(t, 0.0, 10.0);
  const int k = std::min(9, int(std::floor(t)));
  const double f = t - k;
  cv::Vec3b c;
  for (int q = 0; q < 3; ++q) c[q] = cv::saturate_cast<uint8_t>(kRdBu[k][q] + f * (kRdBu[k + 1][q] - kRdBu[k][q]));
  return c;
}

double auto_range_mm(const Grid& g, double min_confidence, double percentile) {
  // A histogram of |deviation| at 0.01 mm (CellStats): constant memory however large the grid.
  CellStats st(min_confidence);
  for (int i = 0; i < g.rows(); ++i) st.add_row(g.radius_mm[i], g.deviation_mm[i], g.confidence[i], g.rays);
  return st.range_mm(percentile);
}

namespace {
// The grid rows [r0, r1) (whole-grid indices) each pixel column of a sheet's plot averages: the
// cells whose centres fall in the pixel, or the nearest cell when a pixel is smaller than a cell.
void pixel_rows(const Grid& g, double from_m, double to_m, int W, std::vector<int>& r0, std::vector<int>& r1) {
  const double span_m = to_m - from_m;
  r0.resize(size_t(W)), r1.resize(size_t(W));
  for (int x = 0; x < W; ++x) {
    const double ua = ((from_m + span_m * x / W) - g.chainage0_m) * 1000 / g.step_mm;
    const double ub = ((from_m + span_m * (x + 1) / W) - g.chainage0_m) * 1000 / g.step_mm;
    int a = int(std::ceil(ua - 0.5)), b = int(std::ceil(ub - 0.5));
    if (b <= a) { a = int(std::floor((ua + ub) / 2 + 0.5)); b = a + 1; }
    r0[size_t(x)] = a;
    r1[size_t(x)] = b;
  }
}
}  // namespace

cv::Mat3b render_sheet(const Grid& g, double from_m, double to_m, double range_mm, const HeatmapOptions& opt,
                       int index, int count) {
  const int W = opt.sheet_width_px, H = opt.sheet_height_px;
  const int ml = 90, mr = 190, mt = 74, mb = 70;
  cv::Mat3b img(H + mt + mb, W + ml + mr, cv::Vec3b(255, 255, 255));
  // ---- the plot: each pixel the mean deviation of the cells whose centres fall in it (the
  // nearest cell when a pixel is smaller than a cell), grey when none has data.
  const double span_m = to_m - from_m;
  const size_t nh = size_t(H);
  std::vector<int> r0, r1, c0(nh), c1(nh);
  pixel_rows(g, from_m, to_m, W, r0, r1);
  // A window of a longer grid (row0 > 0) holds the sheet's rows: its own indices.
  for (int x = 0; x < W; ++x) r0[size_t(x)] -= g.row0, r1[size_t(x)] -= g.row0;
  const double cols_per_px = double(g.rays) / H;
  for (int y = 0; y < H; ++y) {
    const double va = y * cols_per_px, vb = (y + 1) * cols_per_px;
    int a = int(std::ceil(va - 0.5)), b = int(std::ceil(vb - 0.5));
    if (b <= a) { a = int(std::floor((va + vb) / 2 + 0.5)); b = a + 1; }
    c0[size_t(y)] = a;
    c1[size_t(y)] = b;
  }
  // A pixel whose cells with data are mostly low-confidence shows their mean, hatched; one with
  // no data of which a cell is occluded is grey, hatched the other way.
  bool any_low = false, any_occluded = false;
  const bool has_occluded = !g.occluded.empty() && cv::countNonZero(g.occluded) > 0;
  for (int x = 0; x < W; ++x) {
    const int a = r0[size_t(x)], b = r1[size_t(x)];
    const bool in = b > 0 && a < g.rows();
    for (int y = 0; y < H; ++y) {
      cv::Vec3b c(255, 255, 255);  // beyond the grid: the page
      if (in) {
        double s = 0, s_low = 0;
        int n = 0, n_low = 0, n_occ = 0;
        for (int i = std::max(a, 0); i < std::min(b, g.rows()); ++i) {
          const float *d = g.deviation_mm[i], *q = g.confidence[i];
          const uint8_t* o = has_occluded ? g.occluded[i] : nullptr;
          for (int j = c0[size_t(y)]; j < c1[size_t(y)]; ++j) {
            const int k = ((j % g.rays) + g.rays) % g.rays;
            const float v = d[k];
            if (o && o[k]) ++n_occ;
            if (!std::isfinite(v)) continue;
            if (q[k] >= opt.min_confidence) { s += v; ++n; } else { s_low += v; ++n_low; }
          }
        }
        const bool low = n_low > n;
        c = n + n_low == 0 ? kUnmeasuredRgb
                           : deviation_rgb(float((low ? s_low / n_low : s / n) - opt.centre_mm), range_mm);
        if (low && (x + y) % kHatchPeriodPx < kHatchWidthPx) c = hatch_on(c);
        any_low = any_low || low;
        if (n + n_low == 0 && n_occ > 0) {
          any_occluded = true;
          if (occluded_line(x, y)) c = kOccludedLineRgb;
        }
      }
      img(mt + y, ml + x) = cv::Vec3b(c[2], c[1], c[0]);  // RGB -> BGR
    }
  }
  draw_outlines(img, cv::Rect(ml, mt, W, H), from_m, to_m, opt.outlines);
  cv::rectangle(img, cv::Rect(ml - 1, mt - 1, W + 2, H + 2), kBlack, 1);
  // ---- chainage axis (x), m.
  const double ts = tick_step(span_m, 10);
  const int tdec = decimals_for(ts);
  for (double t = std::ceil(from_m / ts - 1e-9) * ts; t <= to_m + 1e-9; t += ts) {
    const int x = ml + int(std::lround((t - from_m) / span_m * W));
    cv::line(img, {x, mt + H}, {x, mt + H + 6}, kBlack, 1);
    text(img, io::format_fixed(t, tdec), {x, mt + H + 24}, 0.5, 1, 0);
  }
  text(img, "chainage (m)", {ml + W / 2, mt + H + 52}, 0.55, 1, 0);
  // ---- clock axis (y): 12 at the crown, 3, 6 (invert), 9, 12; minor ticks every hour.
  for (int h = 0; h <= 12; ++h) {
    const int y = mt + int(std::lround(h / 12.0 * H));
    const bool major = h % 3 == 0;
    cv::line(img, {ml - (major ? 8 : 4), y}, {ml - 1, y}, kBlack, 1);
    if (major) text(img, std::to_string(h == 0 ? 12 : h), {ml - 12, vmid(y, 0.55)}, 0.55, 1, 1);
  }
  text(img, "clock", {ml - 12, mt - 10}, 0.5, 1, 1);
  // ---- title.
  const std::string ref = opt.grid.reference == "ring"      ? "each ring's circle"
                          : opt.grid.reference == "nominal" ? "nominal radius " + io::format_fixed(g.nominal_radius_mm, 1) + " mm"
                                                            : "median radius " + io::format_fixed(g.reference_radius_mm, 1) + " mm";
  const int cdec = std::max(3, tdec);
  text(img,
       g.pipe_id + "   " + g.date + "   stage " + g.stage + "   chainage " + io::format_fixed(from_m, cdec) + " - " +
           io::format_fixed(to_m, cdec) + " m   sheet " + std::to_string(index) + "/" + std::to_string(count),
       {ml, 28}, 0.7, 2);
  text(img,
       (opt.quantity.empty() ? "radial deviation from " + ref : opt.quantity) + " (mm), looking toward increasing chainage; " +
           io::format_double(g.step_mm) + " mm x " + io::format_fixed(g.clock_step_deg(), 2) + " deg cells",
       {ml, 54}, 0.5, 1);
  // ---- colour bar: +range at the top.
  const int bx = ml + W + 40, bw = 24;
  for (int y = 0; y < H; ++y) {
    const float d = float(range_mm * (1 - 2.0 * (y + 0.5) / H));
    const cv::Vec3b c = deviation_rgb(d, range_mm);
    cv::line(img, {bx, mt + y}, {bx + bw - 1, mt + y}, cv::Scalar(c[2], c[1], c[0]), 1);
  }
  cv::rectangle(img, cv::Rect(bx - 1, mt - 1, bw + 2, H + 2), kBlack, 1);
  const int rdec = exact_decimals(range_mm / 2);
  for (int k = 0; k <= 4; ++k) {
    const int y = mt + int(std::lround(k / 4.0 * H));
    const double v = range_mm * (1 - k / 2.0);
    cv::line(img, {bx + bw, y}, {bx + bw + 5, y}, kBlack, 1);
    text(img, opt.centre_mm == 0 ? signed_mm(v, rdec) : io::format_fixed(v + opt.centre_mm, std::max(rdec, 1)),
         {bx + bw + 9, vmid(y, 0.5)}, 0.5);
  }
  text(img, "mm", {bx + bw / 2, mt - 10}, 0.55, 1, 0);
  text(img, opt.high_label, {bx + bw + 9, vmid(mt + H / 8, 0.4)}, 0.4);
  text(img, opt.low_label, {bx + bw + 9, vmid(mt + 7 * H / 8, 0.4)}, 0.4);
  cv::rectangle(img, cv::Rect(bx, mt + H + 18, bw, 14),
                cv::Scalar(kUnmeasuredRgb[2], kUnmeasuredRgb[1], kUnmeasuredRgb[0]), cv::FILLED);
  cv::rectangle(img, cv::Rect(bx - 1, mt + H + 17, bw + 2, 16), kBlack, 1);
  text(img, "no data", {bx + bw + 9, mt + H + 30}, 0.45);
  if (any_low) {  // only on sheets that have some: the others keep their bytes
    const int sy = mt + H + 40;
    for (int y = 0; y < 14; ++y)
      for (int x = 0; x < bw; ++x)
        img(sy + y, bx + x) = (x + y) % kHatchPeriodPx < kHatchWidthPx
                                  ? cv::Vec3b(kHatchRgb[2], kHatchRgb[1], kHatchRgb[0])
                                  : cv::Vec3b(255, 255, 255);
    cv::rectangle(img, cv::Rect(bx - 1, sy - 1, bw + 2, 16), kBlack, 1);
    text(img, "conf. < " + io::format_double(opt.min_confidence), {bx + bw + 9, sy + 12}, 0.45);
  }
  if (any_occluded) {  // only on sheets that have some; under the plot's right end, below the ticks
    const int sx = std::max(ml, ml + W - 190), sy = mt + H + 36;
    for (int y = 0; y < 14; ++y)
      for (int x = 0; x < bw; ++x) {
        const cv::Vec3b c = occluded_line(x, y) ? kOccludedLineRgb : kUnmeasuredRgb;
        img(sy + y, sx + x) = cv::Vec3b(c[2], c[1], c[0]);
      }
    cv::rectangle(img, cv::Rect(sx - 1, sy - 1, bw + 2, 16), kBlack, 1);
    text(img, "not seen (shadow)", {sx + bw + 9, sy + 12}, 0.45);
  }
  return img;
}

std::vector<Sheet> write_sheets(const Grid& g, const std::string& dir, double range_mm, const HeatmapOptions& opt) {
  return write_sheets(WholeGrid(g), dir, range_mm, opt);
}

std::vector<Sheet> write_sheets(const GridRows& g, const std::string& dir, double range_mm, const HeatmapOptions& opt) {
  // Sheets at whole multiples of the sheet length, so sheet N of two scans of one pipe cover
  // the same chainage; a grid within one such window gets one sheet spanning its data.
  const double L = opt.sheet_length_m;
  // Windows by the rows' centres; a single sheet spans the cells' edges.
  const double first = g.chainage_m(0), last = g.chainage_m(g.rows() - 1);
  const long k0 = long(std::floor(first / L + 1e-9)), k1 = long(std::ceil(last / L - 1e-9)) - 1;
  std::vector<Sheet> sheets;
  if (k1 <= k0) {
    sheets.push_back({"", first - g.header().step_mm / 2000, last + g.header().step_mm / 2000});
  } else {
    for (long k = k0; k <= k1; ++k) sheets.push_back({"", double(k) * L, double(k + 1) * L});
  }
  fs::create_directories(dir);
  const int n = int(sheets.size());
  log::Progress progress("sheets", size_t(n), "sheets");
  for (int s = 0; s < n; ++s) {
    Sheet& sh = sheets[size_t(s)];
    sh.path = dir + "/" + sheet_name(s + 1);
    // The window of the rows the sheet's pixels read (those within the grid).
    std::vector<int> r0, r1;
    pixel_rows(g.header(), sh.chainage_from_m, sh.chainage_to_m, opt.sheet_width_px, r0, r1);
    const Grid w = g.window(*std::min_element(r0.begin(), r0.end()), *std::max_element(r1.begin(), r1.end()));
    const cv::Mat3b img = render_sheet(w, sh.chainage_from_m, sh.chainage_to_m, range_mm, opt, s + 1, n);
    io::write_png(sh.path, img, 6);
    progress.tick();
  }
  progress.finish();
  // Sheets left from an earlier, longer run would be mistaken for this one's.
  const std::regex re("sheet_([0-9]{3,})\\.png(\\.meta\\.json)?");
  std::smatch m;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (std::regex_match(name, m, re) && std::stol(m[1].str()) > n) fs::remove(e.path());
  }
  return sheets;
}

std::vector<SheetOutline> read_outlines(const std::string& path) {
  const nlohmann::json j = nlohmann::json::parse(io::read_json_text(path), nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw DataError(path, "a JSON object (the defects tool's defects.json)");
  auto list = j.find("defects");
  if (list == j.end() || !list->is_array()) throw DataError(path, "an array 'defects' (the defects tool's defects.json)");
  std::vector<SheetOutline> out;
  for (size_t i = 0; i < list->size(); ++i) {
    const nlohmann::json& d = (*list)[i];
    const std::string at = "defects[" + std::to_string(i) + "]";
    auto num = [&](const nlohmann::json& o, const char* key) {
      auto it = o.is_object() ? o.find(key) : o.end();
      if (!o.is_object() || it == o.end() || !it->is_number()) throw DataError(path, at + "." + key + ": expected a number");
      return it->get<double>();
    };
    if (!d.is_object() || !d.contains("extent")) throw DataError(path, at + ".extent: expected an object");
    const nlohmann::json& e = d["extent"];
    out.push_back({int(num(d, "id")), num(e, "chainage_start_m"), num(e, "chainage_end_m"), num(e, "clock_start_deg"),
                   num(e, "clock_end_deg")});
  }
  return out;
}

namespace {
// One cloud_heat.ply, mesh.ply and pipe.vtk over the whole grid (a run that is not sectioned),
// each with its progress over the grid's rows.
void write_single_exports(const GridRows& g, const std::string& out_dir, double range, const HeatmapOptions& opt,
                          HeatmapResult& res) {
  // Whole-pipe files, each written a block of rows at a time.
  const size_t rows = size_t(g.rows());
  if (!opt.no_ply) {
    log::Progress pc("cloud_heat.ply", rows, "rows");
    const size_t v = write_cloud_ply(g, out_dir + "/cloud_heat.ply", range, {0, -1, "", &pc});
    pc.finish();
    log::Progress pm("mesh.ply", rows, "rows");
    const size_t f = write_mesh_ply(g, out_dir + "/mesh.ply", opt.mesh_colour, range, {0, -1, "", &pm});
    pm.finish();
    res.outputs.push_back(out_dir + "/cloud_heat.ply");
    res.outputs.push_back(out_dir + "/mesh.ply");
    res.summary["vertices"] = v;
    res.summary["triangles"] = f;
    log::info("cloud_heat.ply " + std::to_string(v) + " vertices; mesh.ply " + std::to_string(f) + " triangles");
  }
  if (!opt.no_vtk) {
    log::Progress pv("pipe.vtk", rows, "rows");
    write_vtk(g, out_dir + "/pipe.vtk", opt.grid.reference, {0, -1, "", &pv});
    pv.finish();
    res.outputs.push_back(out_dir + "/pipe.vtk");
  }
  // A sectioned run's files left in the folder would be taken for this run's.
  fs::remove(out_dir + "/mesh_overview.ply");
  fs::remove(out_dir + "/mesh_overview.ply.meta.json");
  remove_section_files(out_dir);
}
}  // namespace

HeatmapResult run_heatmap(const std::string& deployment, const std::string& rings_dir, const std::string& out_dir,
                          const HeatmapOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  if (options.mesh_colour != "camera" && options.mesh_colour != "deviation")
    throw UsageError("--mesh-colour: expected camera or deviation, got '" + options.mesh_colour + "'");
  HeatmapOptions opt = options;
  if (!opt.defects_file.empty()) opt.outlines = read_outlines(opt.defects_file);
  // The grid streamed to a row file (memory: the rows being built), its figures gathered on the
  // way; every writer below reads it a window of rows at a time.
  GridRowFile file(out_dir, opt.min_confidence);
  file.finish(stream_grid(deployment, rings_dir, opt.grid, file));
  const GridRows& rows = file;
  const Grid& g = file.header();
  const CellStats& st = file.stats();
  const double range = opt.range_mm > 0 ? opt.range_mm : st.range_mm(opt.range_percentile);
  HeatmapResult res;
  nlohmann::json& s = res.summary;
  const long total_cells = long(rows.rows()) * g.rays;
  // The extremes over the confident cells; the low-confidence cells' apart (what was read there).
  s = {{"rows", rows.rows()},
       {"rays", g.rays},
       {"chainage0_m", g.chainage0_m},
       {"chainage_end_m", rows.chainage_m(rows.rows() - 1)},
       {"step_mm", g.step_mm},
       {"rings", g.rings},
       {"cells_measured", g.cells_measured},
       {"cells_interpolated", g.cells_interpolated},
       {"cells_total", total_cells},
       {"reference", opt.grid.reference},
       {"reference_radius_mm", g.reference_radius_mm},
       {"nominal_radius_mm", g.nominal_radius_mm},
       {"deviation_min_mm", st.dmin},
       {"deviation_max_mm", st.dmax},
       {"min_confidence", opt.min_confidence},
       {"low_confidence_cells", st.low_cells},
       {"coverage_pct", 100 * (total_cells > 0 ? double(st.covered) / double(total_cells) : 0)},
       {"coverage_definition", coverage_definition(opt.min_confidence)},
       {"range_mm", range},
       {"range_percentile", opt.range_percentile},
       {"outlined_defects", opt.outlines.size()}};
  if (!opt.outlines.empty()) {
    nlohmann::json ids = nlohmann::json::array();
    for (const SheetOutline& o : opt.outlines) ids.push_back(o.id);
    s["outlined_defect_ids"] = ids;
  }
  if (st.low_cells) {
    s["low_confidence_deviation_min_mm"] = st.lmin;
    s["low_confidence_deviation_max_mm"] = st.lmax;
  }
  log::info("colour range +-" + io::format_double(range) + " mm" + (opt.range_mm > 0 ? "" : " (" + io::format_double(opt.range_percentile) + "th percentile of |deviation|)") +
            "; deviation " + io::format_fixed(st.dmin, 2) + " .. " + io::format_fixed(st.dmax, 2) + " mm over cells of confidence >= " +
            io::format_double(opt.min_confidence) + "; " + std::to_string(st.low_cells) + " low-confidence cells (hatched)");
  const std::string hdir = out_dir + "/heatmap";
  if (!opt.no_png) {
    auto sheets = write_sheets(rows, hdir, range, opt);
    for (const auto& sh : sheets) res.outputs.push_back(sh.path);
    s["sheets"] = sheets.size();
    log::info(std::to_string(sheets.size()) + " sheet(s) in " + hdir);
  }
  if (!opt.no_exr) {
    write_exr(rows, hdir + "/heatmap.exr", opt.grid.reference);
    res.outputs.push_back(hdir + "/heatmap.exr");
    log::info("heatmap.exr written (" + std::to_string(rows.rows()) + " x " + std::to_string(g.rays) + " cells)");
  }
  const std::vector<Section> sections = plan_sections(rows, opt.section_m);
  if (sections.empty()) {
    write_single_exports(rows, out_dir, range, opt, res);
  } else {
    // A short run's single files left in the folder would be taken for this run's.
    for (const char* f : {"cloud_heat.ply", "mesh.ply"})
      for (const std::string ext : {"", ".meta.json"}) fs::remove(out_dir + "/" + f + ext);
    const SectionsResult sr = write_sections(rows, sections, out_dir, range, opt);
    res.outputs.insert(res.outputs.end(), sr.outputs.begin(), sr.outputs.end());
    s["sections"] = sections.size();
    s["section_m"] = opt.section_m;
    if (!opt.no_ply) {
      s["vertices"] = sr.vertices;
      s["triangles"] = sr.triangles;
      s["overview_triangles"] = sr.overview_triangles;
    }
    log::info(std::to_string(sections.size()) + " sections of " + io::format_double(opt.section_m) + " m in " + out_dir +
              "/sections (index.csv); overview mesh_overview.ply " + std::to_string(sr.overview_triangles) + " triangles" +
              (opt.no_vtk ? "" : ", pipe.vtk at the overview's resolution"));
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  log::info(std::to_string(res.outputs.size()) + " outputs in " + out_dir + " in " + io::format_fixed(secs, 1) + " s");
  return res;
}

}  // namespace pipescan::map
