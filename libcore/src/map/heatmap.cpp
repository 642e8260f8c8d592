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

std::string signed_mm(double v, int dec) {
  if (std::abs(v) < 1e-12) return "0";
  return (v > 0 ? "+" : "") + io::format_fixed(v, dec);
}
}  // namespace

void HeatmapOptions::register_options(cli::OptionSet& set) {
  grid.register_options(set);
  set.add("range-mm", range_mm, "mm", "colour scale -range .. +range (0: from the data, 99th percentile of |deviation| rounded up)",
          0.0, 10000.0);
  set.add("sheet-length-m", sheet_length_m, "m", "chainage per heat-map sheet (PNG)", 0.1, 100000.0);
  set.add("sheet-width-px", sheet_width_px, "px", "plot width of a sheet (chainage axis)", 100, 20000);
  set.add("sheet-height-px", sheet_height_px, "px", "plot height of a sheet (clock axis, 360 deg)", 90, 10000);
  set.flag("no-png", no_png, "do not write the heatmap/sheet_NNN.png sheets");
  set.flag("no-exr", no_exr, "do not write heatmap/heatmap.exr");
  set.flag("no-ply", no_ply, "do not write cloud_heat.ply and mesh.ply");
  set.flag("no-vtk", no_vtk, "do not write pipe.vtk");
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

double auto_range_mm(const Grid& g) {
  // A histogram of |deviation| at 0.01 mm: constant memory however large the grid.
  constexpr double kBin = 0.01;
  constexpr size_t kBins = 1000000;  // up to 10 m
  std::vector<uint64_t> hist(kBins, 0);
  uint64_t n = 0;
  for (int i = 0; i < g.rows(); ++i) {
    const float* d = g.deviation_mm[i];
    for (int j = 0; j < g.rays; ++j)
      if (std::isfinite(d[j])) {
        hist[std::min(kBins - 1, size_t(std::abs(double(d[j])) / kBin))]++;
        ++n;
      }
  }
  if (!n) return 1;
  const uint64_t want = uint64_t(std::ceil(0.99 * double(n)));
  uint64_t acc = 0;
  size_t b = 0;
  for (; b < kBins; ++b) {
    acc += hist[b];
    if (acc >= want) break;
  }
  // The bin's lower edge: an exact 20 mm stays 20, not 20.01 -> 30.
  return std::max(0.1, range_ceil(double(b) * kBin));
}

cv::Mat3b render_sheet(const Grid& g, double from_m, double to_m, double range_mm, const HeatmapOptions& opt,
                       int index, int count) {
  const int W = opt.sheet_width_px, H = opt.sheet_height_px;
  const int ml = 90, mr = 190, mt = 74, mb = 70;
  cv::Mat3b img(H + mt + mb, W + ml + mr, cv::Vec3b(255, 255, 255));
  // ---- the plot: each pixel the mean deviation of the cells whose centres fall in it (the
  // nearest cell when a pixel is smaller than a cell), grey when none has data.
  const double span_m = to_m - from_m;
  const size_t nw = size_t(W), nh = size_t(H);
  std::vector<int> r0(nw), r1(nw), c0(nh), c1(nh);
  for (int x = 0; x < W; ++x) {
    const double ua = ((from_m + span_m * x / W) - g.chainage0_m) * 1000 / g.step_mm;
    const double ub = ((from_m + span_m * (x + 1) / W) - g.chainage0_m) * 1000 / g.step_mm;
    int a = int(std::ceil(ua - 0.5)), b = int(std::ceil(ub - 0.5));
    if (b <= a) { a = int(std::floor((ua + ub) / 2 + 0.5)); b = a + 1; }
    r0[size_t(x)] = a;
    r1[size_t(x)] = b;
  }
  const double cols_per_px = double(g.rays) / H;
  for (int y = 0; y < H; ++y) {
    const double va = y * cols_per_px, vb = (y + 1) * cols_per_px;
    int a = int(std::ceil(va - 0.5)), b = int(std::ceil(vb - 0.5));
    if (b <= a) { a = int(std::floor((va + vb) / 2 + 0.5)); b = a + 1; }
    c0[size_t(y)] = a;
    c1[size_t(y)] = b;
  }
  for (int x = 0; x < W; ++x) {
    const int a = r0[size_t(x)], b = r1[size_t(x)];
    const bool in = b > 0 && a < g.rows();
    for (int y = 0; y < H; ++y) {
      cv::Vec3b c(255, 255, 255);  // beyond the grid: the page
      if (in) {
        double s = 0;
        int n = 0;
        for (int i = std::max(a, 0); i < std::min(b, g.rows()); ++i) {
          const float* d = g.deviation_mm[i];
          for (int j = c0[size_t(y)]; j < c1[size_t(y)]; ++j) {
            const float v = d[((j % g.rays) + g.rays) % g.rays];
            if (std::isfinite(v)) { s += v; ++n; }
          }
        }
        c = n ? deviation_rgb(float(s / n - opt.centre_mm), range_mm) : kUnmeasuredRgb;
      }
      img(mt + y, ml + x) = cv::Vec3b(c[2], c[1], c[0]);  // RGB -> BGR
    }
  }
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
  return img;
}

std::vector<Sheet> write_sheets(const Grid& g, const std::string& dir, double range_mm, const HeatmapOptions& opt) {
  // Sheets at whole multiples of the sheet length, so sheet N of two scans of one pipe cover
  // the same chainage; a grid within one such window gets one sheet spanning its data.
  const double L = opt.sheet_length_m;
  // Windows by the rows' centres; a single sheet spans the cells' edges.
  const double first = g.chainage_m(0), last = g.chainage_m(g.rows() - 1);
  const long k0 = long(std::floor(first / L + 1e-9)), k1 = long(std::ceil(last / L - 1e-9)) - 1;
  std::vector<Sheet> sheets;
  if (k1 <= k0) {
    sheets.push_back({"", first - g.step_mm / 2000, last + g.step_mm / 2000});
  } else {
    for (long k = k0; k <= k1; ++k) sheets.push_back({"", double(k) * L, double(k + 1) * L});
  }
  fs::create_directories(dir);
  const int n = int(sheets.size());
  for (int s = 0; s < n; ++s) {
    Sheet& sh = sheets[size_t(s)];
    sh.path = dir + "/" + sheet_name(s + 1);
    const cv::Mat3b img = render_sheet(g, sh.chainage_from_m, sh.chainage_to_m, range_mm, opt, s + 1, n);
    io::write_png(sh.path, img, 6);
  }
  // Sheets left from an earlier, longer run would be mistaken for this one's.
  const std::regex re("sheet_([0-9]{3,})\\.png(\\.meta\\.json)?");
  std::smatch m;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (std::regex_match(name, m, re) && std::stol(m[1].str()) > n) fs::remove(e.path());
  }
  return sheets;
}

size_t write_cloud_ply(const Grid& g, const std::string& path, double range_mm) {
  io::ensure_parent_dir(path);
  io::PlyStreamWriter w(path, true, {"quality", "deviation_mm", "radius_mm", "confidence"}, io::PlyFormat::BinaryLE,
                        {"pipescan heatmap: one vertex per grid cell with data, PIPE frame, mm: x to 3 o'clock, y to 6 "
                         "o'clock, z chainage",
                         "rgb: deviation colour, -" + io::format_double(range_mm) + " (blue) .. +" +
                             io::format_double(range_mm) + " mm (red); quality = deviation_mm",
                         "pipe " + g.pipe_id + ", " + g.date + ", stage " + g.stage});
  std::vector<double> s, c;
  g.clock_sin_cos(s, c);
  for (int i = 0; i < g.rows(); ++i) {
    const float z = float(g.chainage_m(i) * 1000.0);
    const float *r = g.radius_mm[i], *d = g.deviation_mm[i], *q = g.confidence[i];
    for (int j = 0; j < g.rays; ++j) {
      if (!std::isfinite(r[j])) continue;
      const cv::Vec3b col = deviation_rgb(d[j], range_mm);
      const float sc[4] = {d[j], d[j], r[j], q[j]};
      w.add(float(r[j] * s[size_t(j)]), float(-r[j] * c[size_t(j)]), z, &col[0], sc);
    }
  }
  const size_t n = w.count();
  w.finish();
  return n;
}

size_t write_mesh_ply(const Grid& g, const std::string& path) {
  io::ensure_parent_dir(path);
  io::PlyStreamWriter w(path, true, {"deviation_mm", "quality"}, io::PlyFormat::BinaryLE,
                        {"pipescan heatmap: the grid as a triangle mesh, PIPE frame, mm: x to 3 o'clock, y to 6 "
                         "o'clock, z chainage",
                         "rgb: camera colour; quality = deviation_mm; normals face outward",
                         "pipe " + g.pipe_id + ", " + g.date + ", stage " + g.stage},
                        true);
  std::vector<double> s, c;
  g.clock_sin_cos(s, c);
  for (int i = 0; i < g.rows(); ++i) {
    const float z = float(g.chainage_m(i) * 1000.0);
    const float *r = g.radius_mm[i], *d = g.deviation_mm[i];
    for (int j = 0; j < g.rays; ++j) {
      if (!std::isfinite(r[j])) continue;
      const cv::Vec3b col = g.rgb(i, j);
      const float sc[2] = {d[j], d[j]};
      w.add(float(r[j] * s[size_t(j)]), float(-r[j] * c[size_t(j)]), z, &col[0], sc);
    }
  }
  if (w.count() > size_t(INT32_MAX)) throw DataError(path, "at most 2^31 vertices (PLY int indices); raise --step-mm");
  // Vertex indices of two rows at a time (vertices were written in row order): memory is two rows.
  const int N = g.rays;
  const size_t nn = size_t(N);
  std::vector<int32_t> a(nn), b(nn);
  int32_t next = 0;
  auto index_row = [&](int i, std::vector<int32_t>& out) {
    const float* r = g.radius_mm[i];
    for (int j = 0; j < N; ++j) out[size_t(j)] = std::isfinite(r[j]) ? next++ : -1;
  };
  if (g.rows() > 0) index_row(0, a);
  for (int i = 0; i + 1 < g.rows(); ++i) {
    index_row(i + 1, b);
    for (int j = 0; j < N; ++j) {
      const int k = (j + 1) % N;  // wraps around the clock seam
      const int32_t p = a[size_t(j)], q = a[size_t(k)], u = b[size_t(j)], v = b[size_t(k)];
      if (p < 0 || q < 0 || u < 0 || v < 0) continue;
      // (row i, j) (row i, j+1) (row i+1, j): counter-clockwise seen from outside the pipe.
      w.add_face(p, q, u);
      w.add_face(q, v, u);
    }
    std::swap(a, b);
  }
  const size_t faces = w.face_count();
  w.finish();
  return faces;
}

HeatmapResult run_heatmap(const std::string& deployment, const std::string& rings_dir, const std::string& out_dir,
                          const HeatmapOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  const Grid g = load_grid(deployment, rings_dir, opt.grid);
  const double range = opt.range_mm > 0 ? opt.range_mm : auto_range_mm(g);
  HeatmapResult res;
  nlohmann::json& s = res.summary;
  double dmin = INFINITY, dmax = -INFINITY;
  for (int i = 0; i < g.rows(); ++i)
    for (int j = 0; j < g.rays; ++j) {
      const float d = g.deviation_mm(i, j);
      if (std::isfinite(d)) { dmin = std::min(dmin, double(d)); dmax = std::max(dmax, double(d)); }
    }
  s = {{"rows", g.rows()},
       {"rays", g.rays},
       {"chainage0_m", g.chainage0_m},
       {"chainage_end_m", g.chainage_m(g.rows() - 1)},
       {"step_mm", g.step_mm},
       {"rings", g.rings},
       {"cells_measured", g.cells_measured},
       {"cells_interpolated", g.cells_interpolated},
       {"cells_total", long(g.rows()) * g.rays},
       {"reference", opt.grid.reference},
       {"reference_radius_mm", g.reference_radius_mm},
       {"nominal_radius_mm", g.nominal_radius_mm},
       {"deviation_min_mm", dmin},
       {"deviation_max_mm", dmax},
       {"range_mm", range}};
  log::info("colour range +-" + io::format_double(range) + " mm" + (opt.range_mm > 0 ? "" : " (99th percentile of |deviation|)") +
            "; deviation " + io::format_fixed(dmin, 2) + " .. " + io::format_fixed(dmax, 2) + " mm");
  const std::string hdir = out_dir + "/heatmap";
  if (!opt.no_png) {
    auto sheets = write_sheets(g, hdir, range, opt);
    for (const auto& sh : sheets) res.outputs.push_back(sh.path);
    s["sheets"] = sheets.size();
    log::info(std::to_string(sheets.size()) + " sheet(s) in " + hdir);
  }
  if (!opt.no_exr) {
    write_exr(g, hdir + "/heatmap.exr", opt.grid.reference);
    res.outputs.push_back(hdir + "/heatmap.exr");
  }
  if (!opt.no_ply) {
    const size_t v = write_cloud_ply(g, out_dir + "/cloud_heat.ply", range);
    const size_t f = write_mesh_ply(g, out_dir + "/mesh.ply");
    res.outputs.push_back(out_dir + "/cloud_heat.ply");
    res.outputs.push_back(out_dir + "/mesh.ply");
    s["vertices"] = v;
    s["triangles"] = f;
    log::info("cloud_heat.ply " + std::to_string(v) + " vertices; mesh.ply " + std::to_string(f) + " triangles");
  }
  if (!opt.no_vtk) {
    write_vtk(g, out_dir + "/pipe.vtk", opt.grid.reference);
    res.outputs.push_back(out_dir + "/pipe.vtk");
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  log::info(std::to_string(res.outputs.size()) + " outputs in " + out_dir + " in " + io::format_fixed(secs, 1) + " s");
  return res;
}

}  // namespace pipescan::map
