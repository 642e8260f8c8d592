// The report's pieces (docs/tools.md#report): HTML text helpers, the inline SVG plot, the
// readers of the derived outputs and the gathering of a page's inputs. The page itself:
// report_html.cpp; the tool: report.cpp.
#include "pipescan/report/summary.hpp"
#include "pipescan/core/math.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <set>
#include <sstream>

#include "pipescan/core/error.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/read_file.hpp"
#include "pipescan/io/text_bounds.hpp"
#include "pipescan/report/banner.hpp"

namespace fs = std::filesystem;

namespace pipescan::report {

namespace {

std::string read_bytes(const std::string& path) { return read_file_bytes(path); }

nlohmann::json read_json(const std::string& path) { return read_json_object(path); }


int severity_rank(const std::string& s) {
  if (s == "severe") return 0;
  if (s == "moderate") return 1;
  if (s == "minor") return 2;
  return 3;
}
}  // namespace

// 1, 2, 5 x 10^k at or above v.
double nice_step(double v) {
  if (!(v > 0)) return 1;
  const double e = std::floor(std::log10(v));
  const double p = std::pow(10.0, e);
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= v * (1 - 1e-9)) return m * p;
  return 10 * p;
}
int tick_decimals(double step) { return std::max(0, int(-std::floor(std::log10(step) + 1e-9))); }

std::optional<double> json_number(const nlohmann::json& j, const std::string& key) {
  if (!j.is_object()) return std::nullopt;
  auto it = j.find(key);
  if (it == j.end() || !it->is_number()) return std::nullopt;
  return it->get<double>();
}

std::string json_text(const nlohmann::json& j, const std::string& key) {
  if (!j.is_object()) return "";
  auto it = j.find(key);
  if (it == j.end()) return "";
  if (it->is_string()) return it->get<std::string>();
  if (it->is_number_integer()) return std::to_string(it->get<long long>());
  return "";
}

std::string html_escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string fixed_text(double v, int decimals) {
  std::string s = io::format_fixed(v, decimals);
  if (s[0] == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

std::string read_file_bytes(const std::string& path) { return io::read_file(path); }

nlohmann::json read_json_object(const std::string& path, const std::string& not_json, const std::string& not_object) {
  nlohmann::json j = nlohmann::json::parse(io::read_json_text(path), nullptr, false);
  if (j.is_discarded()) throw DataError(path, not_json);
  if (!j.is_object()) throw DataError(path, not_object);
  return j;
}

std::string base64(std::string_view bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 3 <= bytes.size(); i += 3) {
    const unsigned v = unsigned((unsigned char)bytes[i]) << 16 | unsigned((unsigned char)bytes[i + 1]) << 8 |
                       unsigned((unsigned char)bytes[i + 2]);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  const size_t rest = bytes.size() - i;
  if (rest > 0) {
    unsigned v = unsigned((unsigned char)bytes[i]) << 16;
    if (rest == 2) v |= unsigned((unsigned char)bytes[i + 1]) << 8;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += rest == 2 ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

// ---------------------------------------------------------------- the plot

PlotRange plot_range(const std::vector<PlotSeries>& series, const PlotOptions& o) {
  PlotRange r;
  for (const PlotSeries& s : series)
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      r.xmin = std::min(r.xmin, s.x[i]);
      r.xmax = std::max(r.xmax, s.x[i]);
      r.ymin = std::min(r.ymin, s.y[i]);
      r.ymax = std::max(r.ymax, s.y[i]);
    }
  if (r.empty()) return r;
  for (const PlotRefLine& l : o.ref_lines)
    if (std::isfinite(l.y)) r.ymin = std::min(r.ymin, l.y), r.ymax = std::max(r.ymax, l.y);
  if (r.xmax - r.xmin < 1e-9) r.xmin -= 0.5, r.xmax += 0.5;
  // y from 0 when nothing is negative (ovality is a fraction of a diameter), ticks at the ends.
  if (r.ymin >= 0 && o.y_from_zero) r.ymin = 0;
  if (r.ymax - r.ymin < 1e-9) r.ymax = r.ymin + 1;
  r.ystep = nice_step((r.ymax - r.ymin) / 5);
  r.ymin = std::floor(r.ymin / r.ystep + 1e-9) * r.ystep;
  r.ymax = std::ceil(r.ymax / r.ystep - 1e-9) * r.ystep;
  r.xstep = nice_step((r.xmax - r.xmin) / 8);
  return r;
}

std::string svg_line_plot(const std::vector<PlotSeries>& series, const std::vector<PlotBand>& bands,
                          const PlotOptions& o) {
  const double left = 64, right = 16, top = 34, bottom = 46;
  const double pw = std::max(10.0, o.width_px - left - right), ph = std::max(10.0, o.height_px - top - bottom);
  const PlotRange range = plot_range(series, o);
  std::ostringstream svg;
  // Inline SVG in HTML needs no xmlns (and the page names no URL at all).
  svg << "<svg class=\"plot\" width=\"" << o.width_px << "\" height=\""
      << o.height_px << "\" viewBox=\"0 0 " << o.width_px << " " << o.height_px << "\" role=\"img\" aria-label=\""
      << html_escape(o.title) << "\">\n";
  svg << "<rect x=\"0\" y=\"0\" width=\"" << o.width_px << "\" height=\"" << o.height_px << "\" fill=\"#ffffff\"/>\n";
  if (range.empty()) {
    svg << "<text x=\"" << fixed_text(o.width_px / 2.0, 1) << "\" y=\"" << fixed_text(o.height_px / 2.0, 1)
        << "\" text-anchor=\"middle\" class=\"nodata\">no data</text>\n</svg>";
    return svg.str();
  }
  const double xmin = range.xmin, xmax = range.xmax, ymin = range.ymin, ymax = range.ymax;
  const double xstep = range.xstep, ystep = range.ystep;
  auto X = [&](double x) { return left + (x - xmin) / (xmax - xmin) * pw; };
  auto Y = [&](double y) { return top + (ymax - y) / (ymax - ymin) * ph; };

  // Bands behind everything else, clipped to the plot.
  for (const PlotBand& b : bands) {
    double a = std::clamp(std::min(b.from, b.to), xmin, xmax), z = std::clamp(std::max(b.from, b.to), xmin, xmax);
    if (std::max(b.from, b.to) < xmin || std::min(b.from, b.to) > xmax) continue;
    const double w = std::max(1.0, X(z) - X(a));
    svg << "<rect class=\"band\" x=\"" << fixed_text(X(a), 1) << "\" y=\"" << fixed_text(top, 1) << "\" width=\"" << fixed_text(w, 1)
        << "\" height=\"" << fixed_text(ph, 1) << "\" fill=\"#f4a582\" fill-opacity=\"0.35\"><title>"
        << html_escape(b.label) << "</title></rect>\n";
  }
  // Grid lines and tick labels.
  const int yd = tick_decimals(ystep), xd = tick_decimals(xstep);
  for (int k = 0;; ++k) {
    const double v = ymin + k * ystep;
    if (v > ymax + ystep * 1e-6) break;
    svg << "<line x1=\"" << fixed_text(left, 1) << "\" y1=\"" << fixed_text(Y(v), 1) << "\" x2=\"" << fixed_text(left + pw, 1)
        << "\" y2=\"" << fixed_text(Y(v), 1) << "\" stroke=\"#dddddd\"/>"
        << "<text x=\"" << fixed_text(left - 6, 1) << "\" y=\"" << fixed_text(Y(v) + 4, 1) << "\" text-anchor=\"end\">"
        << fixed_text(v, yd) << "</text>\n";
  }
  for (long k = long(std::ceil(xmin / xstep - 1e-9));; ++k) {
    const double v = k * xstep;
    if (v > xmax + xstep * 1e-6) break;
    svg << "<line x1=\"" << fixed_text(X(v), 1) << "\" y1=\"" << fixed_text(top, 1) << "\" x2=\"" << fixed_text(X(v), 1)
        << "\" y2=\"" << fixed_text(top + ph, 1) << "\" stroke=\"#eeeeee\"/>"
        << "<text x=\"" << fixed_text(X(v), 1) << "\" y=\"" << fixed_text(top + ph + 16, 1) << "\" text-anchor=\"middle\">"
        << fixed_text(v, xd) << "</text>\n";
  }
  svg << "<rect x=\"" << fixed_text(left, 1) << "\" y=\"" << fixed_text(top, 1) << "\" width=\"" << fixed_text(pw, 1)
      << "\" height=\"" << fixed_text(ph, 1) << "\" fill=\"none\" stroke=\"#444444\"/>\n";
  svg << "<text x=\"" << fixed_text(left + pw / 2, 1) << "\" y=\"" << fixed_text(o.height_px - 8.0, 1)
      << "\" text-anchor=\"middle\">" << html_escape(o.x_label) << "</text>\n";
  svg << "<text x=\"14\" y=\"" << fixed_text(top + ph / 2, 1) << "\" text-anchor=\"middle\" transform=\"rotate(-90 14 "
      << fixed_text(top + ph / 2, 1) << ")\">" << html_escape(o.y_label) << "</text>\n";

  for (const PlotRefLine& l : o.ref_lines) {
    if (!std::isfinite(l.y)) continue;
    svg << "<line class=\"ref\" x1=\"" << fixed_text(left, 1) << "\" y1=\"" << fixed_text(Y(l.y), 1) << "\" x2=\"" << fixed_text(left + pw, 1)
        << "\" y2=\"" << fixed_text(Y(l.y), 1) << "\" stroke=\"" << html_escape(l.colour) << "\" stroke-dasharray=\"6 4\"/>"
        << "<text x=\"" << fixed_text(left + pw - 4, 1) << "\" y=\"" << fixed_text(Y(l.y) - 4, 1) << "\" text-anchor=\"end\" fill=\""
        << html_escape(l.colour) << "\">" << html_escape(l.label) << "</text>\n";
  }
  // Lines: one polyline per run of finite points. Many more points than pixels are thinned to
  // each pixel column's first, minimum, maximum and last point, so spikes survive.
  for (const PlotSeries& s : series) {
    std::vector<std::vector<std::pair<double, double>>> runs(1);
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
        if (!runs.back().empty()) runs.emplace_back();
        continue;
      }
      runs.back().push_back({X(s.x[i]), Y(s.y[i])});
    }
    for (auto& run : runs) {
      if (run.empty()) continue;
      if (run.size() > 4 * size_t(pw)) {
        std::vector<std::pair<double, double>> thin;
        size_t i = 0;
        while (i < run.size()) {
          const long col = long(std::floor(run[i].first));
          size_t j = i, lo = i, hi = i;
          while (j < run.size() && long(std::floor(run[j].first)) == col) {
            if (run[j].second > run[lo].second) lo = j;  // SVG y grows downward
            if (run[j].second < run[hi].second) hi = j;
            ++j;
          }
          std::set<size_t> keep = {i, lo, hi, j - 1};
          for (size_t k : keep) thin.push_back(run[k]);
          i = j;
        }
        run.swap(thin);
      }
      svg << "<polyline fill=\"none\" stroke=\"" << html_escape(s.colour) << "\" stroke-width=\"1.5\" points=\"";
      for (size_t k = 0; k < run.size(); ++k)
        svg << (k ? " " : "") << fixed_text(run[k].first, 1) << "," << fixed_text(run[k].second, 1);
      svg << "\"/>\n";
      if (run.size() == 1)  // a lone point between gaps would be invisible as a line
        svg << "<circle cx=\"" << fixed_text(run[0].first, 1) << "\" cy=\"" << fixed_text(run[0].second, 1) << "\" r=\"2\" fill=\""
            << html_escape(s.colour) << "\"/>\n";
    }
  }
  // Legend, top left above the plot.
  double lx = left;
  for (const PlotSeries& s : series) {
    svg << "<rect x=\"" << fixed_text(lx, 1) << "\" y=\"12\" width=\"14\" height=\"4\" fill=\"" << html_escape(s.colour)
        << "\"/><text x=\"" << fixed_text(lx + 18, 1) << "\" y=\"18\">" << html_escape(s.label) << "</text>\n";
    lx += 30 + 7.0 * double(s.label.size());
  }
  if (!bands.empty())
    svg << "<rect x=\"" << fixed_text(lx, 1) << "\" y=\"8\" width=\"14\" height=\"12\" fill=\"#f4a582\" fill-opacity=\"0.35\"/>"
        << "<text x=\"" << fixed_text(lx + 18, 1) << "\" y=\"18\">defect extent</text>\n";
  svg << "</svg>";
  return svg.str();
}

// ---------------------------------------------------------------- readers

OvalityData read_ovality(const std::string& derived_dir) {
  OvalityData d;
  std::string path = derived_dir + "/ovality.csv";
  std::string a_col, b_col, a_label, b_label;
  if (fs::exists(path)) {
    d.source = "ovality.csv";
    a_col = "ovality_astm_f1216_pct", a_label = "ASTM F1216: (Dmean - Dmin) / Dmean";
    b_col = "ovality_dmax_dmin_dn_pct", b_label = "(Dmax - Dmin) / DN";
  } else {
    path = derived_dir + "/rings/rings.csv";
    if (!fs::exists(path)) return d;
    d.source = "rings/rings.csv";
    a_col = "ovality_astm_pct", a_label = "ASTM F1216: (Dmean - Dmin) / Dmean";
    b_col = "ovality_pct", b_label = "(Dmax - Dmin) / Dmean";
  }
  io::CsvReader r(path, {"frame"});
  const int ch = r.column_index("chainage_m"), a = r.column_index(a_col), b = r.column_index(b_col);
  const std::vector<std::pair<int, std::string>> need = {{ch, "chainage_m"}, {a, a_col}, {b, b_col}};
  for (const auto& [idx, name] : need)
    if (idx < 0) throw DataError(path, 1, "a column '" + name + "' in the header");
  PlotSeries sa{a_label, "#b2182b", {}, {}}, sb{b_label, "#2166ac", {}, {}};
  while (r.next()) {
    const double x = r.number(size_t(ch));
    sa.x.push_back(x);
    sb.x.push_back(x);
    sa.y.push_back(r.empty_cell(size_t(a)) ? kNaN : r.number(size_t(a)));
    sb.y.push_back(r.empty_cell(size_t(b)) ? kNaN : r.number(size_t(b)));
  }
  d.series = {sa, sb};
  return d;
}

namespace {
double jdefect_num(const nlohmann::json& j, const std::string& key, const std::string& path, size_t i) {
  auto it = j.find(key);
  if (it == j.end() || !it->is_number())
    throw DataError(path, "defects[" + std::to_string(i) + "]." + key + ": expected a number");
  return it->get<double>();
}
std::string jdefect_str(const nlohmann::json& j, const std::string& key, const std::string& path, size_t i) {
  auto it = j.find(key);
  if (it == j.end() || !it->is_string())
    throw DataError(path, "defects[" + std::to_string(i) + "]." + key + ": expected a string");
  return it->get<std::string>();
}

double opt_num(const nlohmann::json& j, const std::string& key) {
  const auto v = json_number(j, key);
  return v ? *v : kNaN;
}

// defects.json's `unmeasured` list (absent in older files: none).
std::vector<UnmeasuredRow> read_unmeasured(const nlohmann::json& j, const std::string& path) {
  std::vector<UnmeasuredRow> out;
  auto list = j.find("unmeasured");
  if (list == j.end()) return out;
  if (!list->is_array()) throw DataError(path, "'unmeasured': expected an array");
  for (size_t i = 0; i < list->size(); ++i) {
    const nlohmann::json& e = (*list)[i];
    const std::string at = "unmeasured[" + std::to_string(i) + "]";
    if (!e.is_object()) throw DataError(path, at + ": expected an object");
    auto ext = e.find("extent");
    if (ext == e.end() || !ext->is_object()) throw DataError(path, at + ".extent: expected an object");
    auto need = [&](const nlohmann::json& o, const std::string& key) {
      auto v = json_number(o, key);
      if (!v) throw DataError(path, at + "." + key + ": expected a number");
      return *v;
    };
    UnmeasuredRow u;
    u.id = int(need(e, "id"));
    u.chainage_start_m = need(*ext, "chainage_start_m");
    u.chainage_end_m = need(*ext, "chainage_end_m");
    u.clock_start_deg = need(*ext, "clock_start_deg");
    u.clock_end_deg = need(*ext, "clock_end_deg");
    u.clock_start = json_text(*ext, "clock_start");
    u.clock_end = json_text(*ext, "clock_end");
    u.length_mm = need(*ext, "length_mm");
    u.arc_mm = need(*ext, "arc_mm");
    u.area_mm2 = need(e, "area_mm2");
    u.cells = int(need(e, "cells"));
    if (auto c = json_number(e, "cells_with_data")) u.cells_with_data = int(*c);
    auto rd = e.find("read");
    if (rd != e.end() && rd->is_object()) {
      u.read_min_mm = opt_num(*rd, "deviation_min_mm");
      u.read_median_mm = opt_num(*rd, "deviation_median_mm");
      u.read_max_mm = opt_num(*rd, "deviation_max_mm");
      u.confidence_median = opt_num(*rd, "confidence_median");
    }
    out.push_back(u);
  }
  return out;
}
}  // namespace

DefectTable read_defects(const std::string& derived_dir) {
  DefectTable t;
  const std::string json_path = derived_dir + "/defects.json", csv_path = derived_dir + "/defects.csv";
  if (fs::exists(json_path)) {
    t.source = "defects.json";
    const nlohmann::json j = read_json(json_path);
    auto list = j.find("defects");
    if (list == j.end() || !list->is_array()) throw DataError(json_path, "an array 'defects'");
    for (size_t i = 0; i < list->size(); ++i) {
      const nlohmann::json& e = (*list)[i];
      if (!e.is_object()) throw DataError(json_path, "defects[" + std::to_string(i) + "]: expected an object");
      auto ext = e.find("extent");
      if (ext == e.end() || !ext->is_object())
        throw DataError(json_path, "defects[" + std::to_string(i) + "].extent: expected an object");
      DefectRow d;
      d.id = int(jdefect_num(e, "id", json_path, i));
      d.type = jdefect_str(e, "type", json_path, i);
      d.direction = jdefect_str(e, "direction", json_path, i);
      d.severity = jdefect_str(e, "severity", json_path, i);
      d.peak_clock = jdefect_str(e, "peak_clock", json_path, i);
      d.chainage_start_m = jdefect_num(*ext, "chainage_start_m", json_path, i);
      d.chainage_end_m = jdefect_num(*ext, "chainage_end_m", json_path, i);
      d.clock_start = json_text(*ext, "clock_start");
      d.clock_end = json_text(*ext, "clock_end");
      d.clock_start_deg = opt_num(*ext, "clock_start_deg");
      d.clock_end_deg = opt_num(*ext, "clock_end_deg");
      d.peak_clock_deg = opt_num(e, "peak_clock_deg");
      d.length_mm = jdefect_num(*ext, "length_mm", json_path, i);
      d.arc_mm = jdefect_num(*ext, "arc_mm", json_path, i);
      d.peak_chainage_m = jdefect_num(e, "peak_chainage_m", json_path, i);
      d.peak_mm = jdefect_num(e, "peak_mm", json_path, i);
      d.height_mm = jdefect_num(e, "height_mm", json_path, i);
      d.height_pct_dn = jdefect_num(e, "height_pct_dn", json_path, i);
      d.area_mm2 = jdefect_num(e, "area_mm2", json_path, i);
      auto tu = e.find("touches_unmeasured");
      d.touches_unmeasured = tu != e.end() && tu->is_boolean() && tu->get<bool>();
      if (e.contains("centre_chainage_m")) d.centre_chainage_m = jdefect_num(e, "centre_chainage_m", json_path, i);
      if (e.contains("chainage_std_m")) d.chainage_std_m = jdefect_num(e, "chainage_std_m", json_path, i);
      if (e.contains("encoder_chainage_m")) d.encoder_chainage_m = jdefect_num(e, "encoder_chainage_m", json_path, i);
      t.defects.push_back(d);
    }
    t.unmeasured = read_unmeasured(j, json_path);
    for (auto it = j.begin(); it != j.end(); ++it)
      if (it->is_number() || ((it.key() == "summary" || it.key() == "severity_limits_pct_dn") && it->is_object()) ||
          it.key() == "coverage_definition")
        t.info[it.key()] = *it;
    return t;
  }
  if (!fs::exists(csv_path)) return t;
  t.source = "defects.csv";
  io::CsvReader r(csv_path, {"id", "type", "direction", "severity", "chainage_start_m", "chainage_end_m"});
  auto col = [&](const char* name) {
    const int c = r.column_index(name);
    if (c < 0) throw DataError(csv_path, 1, std::string("a column '") + name + "' in the header");
    return size_t(c);
  };
  const size_t c_peak_clock = col("peak_clock"), c_len = col("length_mm"), c_arc = col("arc_mm"),
               c_area = col("area_mm2"), c_peak = col("peak_mm"), c_h = col("height_mm"), c_pct = col("height_pct_dn"),
               c_pch = col("peak_chainage_m"), c_tu = col("touches_unmeasured");
  const int c_cch = r.column_index("centre_chainage_m"), c_std = r.column_index("chainage_std_m"),
            c_enc = r.column_index("encoder_chainage_m");
  while (r.next()) {
    DefectRow d;
    d.id = int(r.integer(0));
    d.type = std::string(r.str(1));
    d.direction = std::string(r.str(2));
    d.severity = std::string(r.str(3));
    d.chainage_start_m = r.number(4);
    d.chainage_end_m = r.number(5);
    d.peak_clock = std::string(r.str(c_peak_clock));
    d.length_mm = r.number(c_len);
    d.arc_mm = r.number(c_arc);
    d.area_mm2 = r.number(c_area);
    d.peak_mm = r.number(c_peak);
    d.height_mm = r.number(c_h);
    d.height_pct_dn = r.number(c_pct);
    d.peak_chainage_m = r.number(c_pch);
    d.touches_unmeasured = r.integer(c_tu) != 0;
    if (c_cch >= 0) d.centre_chainage_m = r.number(size_t(c_cch));
    if (c_std >= 0) d.chainage_std_m = r.number(size_t(c_std));
    if (c_enc >= 0) d.encoder_chainage_m = r.number(size_t(c_enc));
    t.defects.push_back(d);
  }
  return t;
}

std::vector<DefectRow> worst_defects(std::vector<DefectRow> defects, size_t n) {
  std::stable_sort(defects.begin(), defects.end(), [](const DefectRow& a, const DefectRow& b) {
    const int ra = severity_rank(a.severity), rb = severity_rank(b.severity);
    if (ra != rb) return ra < rb;
    if (a.height_mm != b.height_mm) return a.height_mm > b.height_mm;
    return a.id < b.id;
  });
  if (defects.size() > n) defects.resize(n);
  return defects;
}

std::vector<Sidecar> read_sidecars(const std::string& derived_dir) {
  const std::string suffix = ".meta.json";
  std::vector<std::pair<std::string, std::string>> found;  // relative output, file
  const fs::path root(derived_dir);
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(root, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    // Hidden entries are temp files of an interrupted write; logs hold no sidecars.
    if (!name.empty() && name[0] == '.') {
      if (it->is_directory()) it.disable_recursion_pending();
      continue;
    }
    if (it->is_directory()) {
      if (it.depth() == 0 && name == "logs") it.disable_recursion_pending();
      continue;
    }
    if (name.size() <= suffix.size() || name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) continue;
    std::string rel = fs::relative(it->path(), root).generic_string();
    found.push_back({rel.substr(0, rel.size() - suffix.size()), it->path().string()});
  }
  if (ec) throw DataError(derived_dir, "cannot list the folder: " + ec.message());
  std::sort(found.begin(), found.end());
  std::vector<Sidecar> out;
  for (auto& [rel, file] : found) {
    nlohmann::json j = read_json(file);
    if (json_text(j, "tool") == "report") continue;
    out.push_back({rel, std::move(j)});
  }
  return out;
}


// ---------------------------------------------------------------- gathering

ReportInputs gather_inputs(const std::string& deployment, const std::string& derived_dir) {
  ReportInputs in;
  const deploy::Deployment dep = deploy::Deployment::open(deployment);
  in.meta = dep.meta();
  in.files.push_back(dep.path(deploy::Part::Meta));
  std::error_code ec;
  in.deployment_dir = fs::weakly_canonical(deployment, ec).string();
  in.derived_dir = fs::weakly_canonical(derived_dir, ec).string();
  if (!fs::is_directory(derived_dir))
    throw DataError(derived_dir, "a folder of derived outputs (run the deployment pipeline first)");

  const fs::path sheets_dir = fs::path(derived_dir) / "heatmap";
  if (fs::is_directory(sheets_dir)) {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(sheets_dir)) {
      const std::string n = e.path().filename().string();
      if (e.is_regular_file() && n.rfind("sheet_", 0) == 0 && e.path().extension() == ".png") names.push_back(n);
    }
    std::sort(names.begin(), names.end());
    for (const std::string& n : names) {
      const std::string path = (sheets_dir / n).string();
      HeatmapSheet s{n, read_bytes(path)};
      if (s.bytes.size() < 24 || s.bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0)
        throw DataError(path, "a PNG image (the file does not start with the PNG signature)");
      in.sheets.push_back(std::move(s));
      in.files.push_back(path);
    }
  }

  in.defects = read_defects(derived_dir);
  if (!in.defects.source.empty()) in.files.push_back(derived_dir + "/" + in.defects.source);
  in.ovality = read_ovality(derived_dir);
  if (!in.ovality.source.empty()) in.files.push_back(derived_dir + "/" + in.ovality.source);

  const std::string rings = derived_dir + "/rings/rings.csv";
  if (fs::exists(rings)) {
    io::CsvReader r(rings, {"frame", "t_s", "distance_m", "chainage_m"});
    while (r.next()) {
      const double c = r.number(3);
      ++in.ring_rows;
      in.chainage_min_m = std::min(in.chainage_min_m.value_or(c), c);
      in.chainage_max_m = std::max(in.chainage_max_m.value_or(c), c);
    }
    if (in.ovality.source != "rings/rings.csv") in.files.push_back(rings);
    in.median_diameter_mm = median_ring_diameter_mm(rings);
  } else if (!in.ovality.series.empty()) {
    for (double c : in.ovality.series[0].x) {
      in.chainage_min_m = std::min(in.chainage_min_m.value_or(c), c);
      in.chainage_max_m = std::max(in.chainage_max_m.value_or(c), c);
    }
  }
  in.sidecars = read_sidecars(derived_dir);
  return in;
}

// ---------------------------------------------------------------- shown paths

std::string display_path(const std::string& text, const ReportInputs& in) {
  if (text.find('/') == std::string::npos) return text;
  std::error_code ec;
  const std::string p = fs::weakly_canonical(text, ec).string();
  if (ec) return text;
  // The derived folder first: it is often inside the deployment.
  const std::vector<std::pair<std::string, std::string>> roots = {{in.derived_dir, "derived/"}, {in.deployment_dir, ""}};
  for (const auto& [root, prefix] : roots)
    if (!root.empty() && p.size() > root.size() + 1 && p.compare(0, root.size(), root) == 0 && p[root.size()] == '/')
      return prefix + p.substr(root.size() + 1);
  return text;
}

}  // namespace pipescan::report
