// compare-report: the self-contained HTML page of an align-scans result (report/compare.hpp).
#include "pipescan/report/compare.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/report/summary.hpp"

namespace fs = std::filesystem;

namespace pipescan::report {

namespace {
std::string fixed(double v, int d) { return fixed_text(v, d); }
std::string read_bytes(const std::string& path) { return read_file_bytes(path); }
nlohmann::json read_json(const std::string& path) {
  const std::string what = "a JSON object (align-scans' align.json)";
  return read_json_object(path, what, what);
}
// Escaped text of a JSON value: strings as they are, numbers with `d` decimals, else "n/a".
std::string jt(const nlohmann::json& j, const std::string& key, int d = -1) {
  if (!j.is_object()) return "n/a";
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return "n/a";
  if (it->is_string()) return html_escape(it->get<std::string>());
  if (it->is_boolean()) return it->get<bool>() ? "yes" : "no";
  if (it->is_number_integer() && d < 0) return std::to_string(it->get<long long>());
  if (it->is_number()) return fixed(it->get<double>(), d < 0 ? 3 : d);
  return "n/a";
}
double jd(const nlohmann::json& j, const std::string& key, double dflt = 0) {
  if (!j.is_object()) return dflt;
  auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : dflt;
}
std::string img(const std::string& bytes, const std::string& cls, const std::string& alt) {
  return "<img class=\"" + cls + "\" alt=\"" + html_escape(alt) + "\" src=\"data:image/png;base64," + base64(bytes) + "\">";
}
const char* kStyle =
    "body{font-family:sans-serif;margin:24px;color:#222;max-width:1400px}"
    "h1{font-size:1.5em;margin-bottom:0.2em}h2{font-size:1.15em;border-bottom:1px solid #ccc;padding-bottom:2px;"
    "margin-top:1.6em}p.sub{color:#555;margin-top:0}"
    "table{border-collapse:collapse;font-size:0.9em}th,td{border:1px solid #ccc;padding:3px 8px;text-align:left}"
    "table.kv th{background:#f3f3f3;font-weight:normal;width:14em}table.list th{background:#f3f3f3}"
    "td.num{text-align:right;font-variant-numeric:tabular-nums}tr.fail td{background:#fbe3e1}"
    "tr.new td{background:#fdf1dc}tr.grown td{background:#fbe3e1}"
    ".verdict{display:inline-block;padding:6px 14px;font-weight:bold;font-size:1.2em;border-radius:4px}"
    ".pass{background:#d8f0d8;color:#135213}.failv{background:#f7d4d0;color:#7a1410}"
    "figure{margin:0.6em 0}figcaption{color:#555;font-size:0.85em}img.sheet{max-width:100%;height:auto;"
    "border:1px solid #ccc}img.thumb{height:90px;border:1px solid #ccc}"
    "svg.plot{max-width:100%;height:auto;font-size:12px;font-family:sans-serif}"
    ".none{color:#777;font-style:italic}footer{margin-top:2em;color:#777;font-size:0.8em}";
std::string td(const std::string& s) { return "<td class=\"num\">" + s + "</td>"; }
}  // namespace

void CompareOptions::register_options(cli::OptionSet& set) {
  set.add("plot-width-px", plot_width_px, "px", "width of the plots", 200, 5000);
  set.add("plot-height-px", plot_height_px, "px", "height of the plots", 100, 3000);
}

CompareResult run_compare_report(const std::string& align_dir, const std::string& out_html, const CompareOptions& opt) {
  CompareResult res;
  const std::string jpath = align_dir + "/align.json";
  if (!fs::exists(jpath)) throw DataError(jpath, "align-scans' align.json (run align-scans first)");
  const nlohmann::json j = read_json(jpath);
  res.inputs.push_back(jpath);
  for (const char* k : {"a", "b", "transform", "correlation", "difference", "spec"})
    if (!j.contains(k) || !j[k].is_object()) throw DataError(jpath, std::string("an object '") + k + "' (align-scans' align.json)");
  const nlohmann::json &A = j["a"], &B = j["b"], &T = j["transform"], &C = j["correlation"], &D = j["difference"],
                       &S = j["spec"];
  const nlohmann::json I = j.value("icp", nlohmann::json::object());
  const std::string quantity = j.value("quantity", std::string("difference"));
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
    << "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; "
       "style-src 'unsafe-inline'\">\n"
    << "<title>pipescan comparison: " << jt(A, "pipe_id") << " " << jt(A, "date") << " / " << jt(B, "date") << "</title>\n"
    << "<style>" << kStyle << "</style>\n</head>\n<body>\n";
  h << "<h1>Scan comparison: " << jt(A, "pipe_id") << "</h1>\n<p class=\"sub\">" << jt(A, "stage") << " " << jt(A, "date")
    << " &rarr; " << jt(B, "stage") << " " << jt(B, "date") << " &middot; " << html_escape(quantity) << "</p>\n";

  // ---- verdict
  const bool pass = S.value("pass", false);
  h << "<h2 id=\"verdict\">Result against the specification</h2>\n<p><span class=\"verdict "
    << (pass ? "pass\">PASS" : "failv\">FAIL") << "</span></p>\n<table class=\"kv\">\n";
  h << "<tr><th>Minimum thickness (spec)</th><td>" << jt(S, "min_thickness_mm", 2) << " mm</td></tr>\n";
  h << "<tr><th>Area under spec</th><td>" << jt(D, "under_spec_pct", 3) << " % (allowed " << jt(S, "max_under_pct", 2)
    << " %): " << (S.value("pass_area", false) ? "pass" : "fail") << "</td></tr>\n";
  h << "<tr><th>Thin spots</th><td>" << jt(S, "thin_spots") << " of at least " << jt(S, "min_spot_mm", 0) << " x "
    << jt(S, "min_spot_mm", 0) << " mm</td></tr>\n";
  h << "<tr><th>" << html_escape(quantity) << "</th><td>median " << jt(D, "median_mm", 2) << " mm, mean "
    << jt(D, "mean_mm", 2) << " mm, 5th percentile " << jt(D, "p05_mm", 2) << " mm, min " << jt(D, "min_mm", 2)
    << " mm, max " << jt(D, "max_mm", 2) << " mm over " << jt(D, "area_m2", 2) << " m&sup2; (chainage "
    << jt(D, "chainage_from_m", 3) << " &ndash; " << jt(D, "chainage_to_m", 3) << " m)</td></tr>\n</table>\n";

  // ---- scans
  h << "<h2 id=\"scans\">Pipe and scans</h2>\n<table class=\"list\">\n<tr><th></th><th>scan a</th><th>scan b</th></tr>\n";
  auto both = [&](const std::string& label, const std::string& key, int d = -1, const std::string& unit = "") {
    h << "<tr><th>" << html_escape(label) << "</th><td>" << jt(A, key, d) << unit << "</td><td>" << jt(B, key, d) << unit
      << "</td></tr>\n";
  };
  h << "<tr><th>folder</th><td>" << html_escape(fs::path(A.value("deployment", "")).filename().string()) << "</td><td>"
    << html_escape(fs::path(B.value("deployment", "")).filename().string()) << "</td></tr>\n";
  both("pipe ID", "pipe_id");
  both("stage", "stage");
  both("date", "date");
  both("liner", "liner");
  both("nominal diameter", "nominal_diameter_mm", 1, " mm");
  both("direction", "direction");
  both("start chainage", "start_chainage_m", 3, " m");
  both("rings", "rings");
  both("chainage from", "chainage_from_m", 3, " m");
  both("chainage to", "chainage_to_m", 3, " m");
  both("pose source", "pose_source");
  h << "<tr><th>pose file</th><td>" << html_escape(fs::path(A.value("pose_file", "")).filename().string()) << "</td><td>"
    << html_escape(fs::path(B.value("pose_file", "")).filename().string()) << "</td></tr>\n";
  both("pose 1-sigma (max)", "pose_std_max_m", 3, " m");
  h << "</table>\n";

  // ---- alignment
  h << "<h2 id=\"alignment\">Alignment</h2>\n<p>" << jt(j, "method") << "</p>\n<table class=\"kv\">\n";
  h << "<tr><th>Applied to scan b</th><td>axial " << jt(T, "axial_shift_mm", 2) << " &plusmn; " << jt(T, "axial_sigma_mm", 2)
    << " mm, roll " << jt(T, "roll_deg", 3) << " &plusmn; " << jt(T, "roll_sigma_deg", 3) << " deg</td></tr>\n";
  h << "<tr><th>Pose sources alone</th><td>1-sigma " << jt(T, "pose_sigma_mm", 1) << " mm between the scans</td></tr>\n";
  h << "<tr><th>Correlation</th><td>" << jt(C, "verdict") << "; shift " << jt(C, "shift_mm", 2) << " mm, roll "
    << jt(C, "roll_deg", 3) << " deg, peak " << jt(C, "peak", 3) << ", next peak " << jt(C, "second", 3) << " at "
    << jt(C, "second_shift_mm", 1) << " mm; overlap " << jt(C, "overlap_m", 3) << " m; searched &plusmn;"
    << jt(C, "search_shift_m", 2) << " m, &plusmn;" << jt(C, "search_roll_deg", 1) << " deg</td></tr>\n";
  h << "<tr><th>ICP</th><td>" << jt(I, "mode") << ": " << jt(I, "verdict") << "; step " << jt(I, "step_mm", 2)
    << " mm, roll " << jt(I, "roll_step_deg", 3) << " deg, RMS " << jt(I, "rms_before_mm", 3) << " &rarr; "
    << jt(I, "rms_after_mm", 3) << " mm (" << jt(I, "points_a") << " / " << jt(I, "points_b") << " points)</td></tr>\n";
  h << "</table>\n";
  if (C.contains("profile") && C["profile"].is_array() && !C["profile"].empty()) {
    PlotSeries s{"NCC at the peak's roll", "#1f77b4", {}, {}};
    for (const auto& p : C["profile"])
      if (p.is_array() && p.size() == 2 && p[0].is_number() && p[1].is_number()) {
        s.x.push_back(p[0].get<double>());
        s.y.push_back(p[1].get<double>());
      }
    PlotOptions po;
    po.width_px = opt.plot_width_px;
    po.height_px = opt.plot_height_px;
    po.x_label = "axial shift of scan b (mm)";
    po.y_label = "normalised cross-correlation";
    po.title = "correlation against axial shift";
    const double shift = jd(T, "axial_shift_mm");
    h << "<figure>" << svg_line_plot({s}, {PlotBand{shift - 1, shift + 1, "applied shift"}}, po)
      << "<figcaption>Correlation of the two scans' high-passed deviation maps against the axial shift of scan b: one "
         "sharp peak means the wall has features to register on; a flat or repeated profile means the pose sources "
         "decide (band: the applied shift).</figcaption></figure>\n";
  }

  // ---- chainage along the pipe (thesis Fig. 3.33): per window, the pose sources' errors against
  // the simulator's truth when align-scans had it, else the shift applied to b.
  if (j.contains("windows") && j["windows"].is_object() && j["windows"].contains("list") &&
      j["windows"]["list"].is_array() && !j["windows"]["list"].empty()) {
    const nlohmann::json& W = j["windows"];
    const bool truth = W.contains("truth") && W["truth"].is_boolean() && W["truth"].get<bool>();
    const std::string src_a = j.contains("a") ? jt(j["a"], "pose_source") : "", src_b = j.contains("b") ? jt(j["b"], "pose_source") : "";
    struct Col {
      const char* key;
      std::string label;
      const char* colour;
    };
    std::vector<Col> cols;
    if (truth)
      cols = {{"a_encoder_mm", "scan a, encoder only", "#ff7f0e"},
              {"b_encoder_mm", "scan b, encoder only", "#d62728"},
              {"a_pose_mm", "scan a, " + src_a, "#1f77b4"},
              {"b_pose_mm", "scan b, " + src_b, "#9467bd"},
              {"b_registered_mm", "scan b, registered onto a", "#2ca02c"}};
    std::vector<PlotSeries> series;
    for (const Col& c : cols) series.push_back({c.label, c.colour, {}, {}});
    PlotSeries shift{"shift applied to b", "#2ca02c", {}, {}}, lo{"- 1 sigma", "#999999", {}, {}}, hi{"+ 1 sigma", "#999999", {}, {}};
    for (const auto& w : W["list"]) {
      if (!w.is_object() || !w.contains("ok") || !w["ok"].is_boolean() || !w["ok"].get<bool>()) continue;
      const double z = jd(w, "chainage_m");
      if (truth && w.contains("chainage_error") && w["chainage_error"].is_object()) {
        for (size_t k = 0; k < cols.size(); ++k) {
          const auto& e = w["chainage_error"];
          if (!e.contains(cols[k].key) || !e[cols[k].key].is_number()) continue;
          series[k].x.push_back(z);
          series[k].y.push_back(e[cols[k].key].get<double>());
        }
      }
      shift.x.push_back(z), lo.x.push_back(z), hi.x.push_back(z);
      shift.y.push_back(jd(w, "shift_mm"));
      lo.y.push_back(jd(w, "shift_mm") - jd(w, "sigma_mm"));
      hi.y.push_back(jd(w, "shift_mm") + jd(w, "sigma_mm"));
    }
    PlotOptions po;
    po.width_px = opt.plot_width_px;
    po.height_px = opt.plot_height_px;
    h << "<h2 id=\"chainage\">Chainage along the pipe</h2>\n";
    if (truth) {
      po.y_label = "chainage error (mm)";
      po.title = "chainage error along the pipe";
      h << "<figure>" << svg_line_plot(series, {}, po)
        << "<figcaption>Chainage error (pose minus truth, the simulator's truth/pose.csv) at each registration window, as "
           "the thesis's Fig. 3.33: each scan's encoder alone, its pose source, and scan b after registration onto scan "
           "a (which then carries a's error).</figcaption></figure>\n";
    }
    po.y_label = "axial shift of scan b (mm)";
    po.title = "registration shift along the pipe";
    h << "<figure>" << svg_line_plot({shift, lo, hi}, {}, po)
      << "<figcaption>The axial shift found for scan b in each window along the pipe (&plusmn; 1 sigma): b's pose error "
         "relative to a's. A slope is a stretch between the pose sources (an encoder's scale error), which one global "
         "shift cannot repair; windows applied: "
      << (W.contains("applied") && W["applied"].is_boolean() && W["applied"].get<bool>() ? "yes" : "no (one shift fits)")
      << ".</figcaption></figure>\n";
  }

  // ---- heat map
  h << "<h2 id=\"heatmap\">" << html_escape(quantity) << ": heat map</h2>\n";
  int sheets = 0;
  if (j.contains("sheets") && j["sheets"].is_array())
    for (const auto& s : j["sheets"]) {
      if (!s.is_string()) continue;
      const std::string rel = s.get<std::string>();
      const std::string p = align_dir + "/" + rel;
      if (rel.find("..") != std::string::npos || !fs::exists(p)) continue;
      h << "<figure>" << img(read_bytes(p), "sheet", rel) << "<figcaption>" << html_escape(rel) << "</figcaption></figure>\n";
      res.inputs.push_back(p);
      ++sheets;
    }
  if (!sheets) h << "<p class=\"none\">no heat-map sheets (align-scans --no-png)</p>\n";

  // ---- along chainage
  const std::string along = align_dir + "/along.csv";
  if (fs::exists(along)) {
    res.inputs.push_back(along);
    io::CsvReader r(along, {"chainage_m", "cells", "mean_mm", "min_mm", "max_mm"});
    PlotSeries mean{"mean around the pipe", "#1f77b4", {}, {}}, mn{"minimum around the pipe", "#d62728", {}, {}},
        spec{"spec minimum", "#555555", {}, {}};
    const double sp = jd(S, "min_thickness_mm");
    while (r.next()) {
      const double ch = r.number(0);
      mean.x.push_back(ch);
      mean.y.push_back(r.number(2));
      mn.x.push_back(ch);
      mn.y.push_back(r.number(3));
    }
    if (!mean.x.empty()) {
      spec.x = {mean.x.front(), mean.x.back()};
      spec.y = {sp, sp};
    }
    PlotOptions po;
    po.width_px = opt.plot_width_px;
    po.height_px = opt.plot_height_px;
    po.y_label = quantity + " (mm)";
    po.title = quantity + " along chainage";
    std::vector<PlotBand> bands;
    if (j.contains("thin_spots") && j["thin_spots"].is_array())
      for (const auto& t : j["thin_spots"])
        bands.push_back({jd(t, "chainage_start_m"), jd(t, "chainage_end_m"), "thin spot " + jt(t, "id")});
    h << "<h2 id=\"along\">" << html_escape(quantity) << " along chainage</h2>\n<figure>"
      << svg_line_plot({mean, mn, spec}, bands, po)
      << "<figcaption>Per grid row: mean and minimum around the circumference; bands: thin spots.</figcaption></figure>\n";
  }

  // ---- per metre
  h << "<h2 id=\"per-metre\">Per metre</h2>\n";
  if (j.contains("per_metre") && j["per_metre"].is_array() && !j["per_metre"].empty()) {
    h << "<table class=\"list\">\n<tr><th>chainage (m)</th><th>coverage %</th><th>mean mm</th><th>min mm</th><th>5th pct "
         "mm</th><th>under spec %</th><th>result</th></tr>\n";
    for (const auto& m : j["per_metre"]) {
      const bool ok = m.value("pass", false);
      h << "<tr" << (ok ? "" : " class=\"fail\"") << "><td>" << jt(m, "from_m", 0) << " &ndash; " << jt(m, "to_m", 0) << "</td>"
        << td(jt(m, "coverage_pct", 1)) << td(jt(m, "mean_mm", 2)) << td(jt(m, "min_mm", 2)) << td(jt(m, "p05_mm", 2))
        << td(jt(m, "under_spec_pct", 2)) << "<td>" << (ok ? "pass" : "fail") << "</td></tr>\n";
    }
    h << "</table>\n";
  } else {
    h << "<p class=\"none\">no compared metre</p>\n";
  }

  // ---- thin spots
  h << "<h2 id=\"thin-spots\">Thin spots</h2>\n";
  if (j.contains("thin_spots") && j["thin_spots"].is_array() && !j["thin_spots"].empty()) {
    h << "<table class=\"list\">\n<tr><th>id</th><th>chainage (m)</th><th>clock</th><th>length mm</th><th>arc mm</th><th>area "
         "mm&sup2;</th><th>min mm</th><th>mean mm</th></tr>\n";
    for (const auto& t : j["thin_spots"])
      h << "<tr class=\"fail\"><td>" << jt(t, "id") << "</td><td>" << jt(t, "chainage_start_m", 3) << " &ndash; "
        << jt(t, "chainage_end_m", 3) << "</td><td>" << jt(t, "centre_clock") << "</td>" << td(jt(t, "length_mm", 0))
        << td(jt(t, "arc_mm", 0)) << td(jt(t, "area_mm2", 0)) << td(jt(t, "min_mm", 2)) << td(jt(t, "mean_mm", 2)) << "</tr>\n";
    h << "</table>\n";
  } else {
    h << "<p class=\"none\">none under the spec</p>\n";
  }

  // ---- defect evolution
  h << "<h2 id=\"defects\">Defect evolution</h2>\n";
  if (j.contains("defect_changes") && j["defect_changes"].is_array() && !j["defect_changes"].empty()) {
    h << "<p>Thumbnails: scan a's deviation | scan b's deviation | " << html_escape(quantity)
      << ", &plusmn;150 mm along and &plusmn;40 deg around the defect.</p>\n<table class=\"list\">\n<tr><th>id</th><th>status</th>"
         "<th>type</th><th>chainage m</th><th>clock</th><th>area a mm&sup2;</th><th>area b mm&sup2;</th><th>height a "
         "mm</th><th>height b mm</th><th>height change mm</th><th>min difference mm</th><th>thumbnail</th></tr>\n";
    for (const auto& c : j["defect_changes"]) {
      const std::string st = c.value("status", "");
      std::string thumb = "<span class=\"none\">none</span>";
      const std::string rel = c.value("thumbnail", "");
      const std::string p = align_dir + "/" + rel;
      if (!rel.empty() && rel.find("..") == std::string::npos && fs::exists(p)) {
        thumb = img(read_bytes(p), "thumb", rel);
        res.inputs.push_back(p);
      }
      h << "<tr class=\"" << html_escape(st) << "\"><td>" << jt(c, "id") << "</td><td>" << html_escape(st) << "</td><td>"
        << jt(c, "type") << " (" << jt(c, "direction") << ")</td>" << td(jt(c, "centre_chainage_m", 3)) << "<td>"
        << jt(c, "centre_clock") << "</td>" << td(jt(c, "a_area_mm2", 0)) << td(jt(c, "b_area_mm2", 0))
        << td(jt(c, "a_height_mm", 2)) << td(jt(c, "b_height_mm", 2)) << td(jt(c, "height_change_mm", 2))
        << td(jt(c, "min_difference_mm", 2)) << "<td>" << thumb << "</td></tr>\n";
    }
    h << "</table>\n";
  } else {
    h << "<p class=\"none\">no defects in either scan</p>\n";
  }

  // ---- tool versions and inputs
  h << "<h2 id=\"versions\">Tool versions and inputs</h2>\n";
  std::vector<Sidecar> cars = read_sidecars(align_dir);
  for (const char* k : {"a", "b"}) {
    const std::string dep = j[k].value("deployment", "");
    if (dep.empty()) continue;
    const std::string derived = j[k].value("derived", dep + "/derived");
    if (fs::is_directory(derived))
      for (Sidecar& s : read_sidecars(derived)) {
        s.output = std::string("scan ") + k + ": " + s.output;
        cars.push_back(s);
      }
  }
  std::map<std::pair<std::string, std::string>, std::vector<std::string>> groups;
  for (const Sidecar& s : cars) {
    auto it = s.json.find("tool");
    auto iv = s.json.find("version");
    groups[{it != s.json.end() && it->is_string() ? it->get<std::string>() : "",
            iv != s.json.end() && iv->is_string() ? iv->get<std::string>() : ""}]
        .push_back(s.output);
  }
  if (groups.empty()) {
    h << "<p class=\"none\">no sidecars</p>\n";
  } else {
    h << "<table class=\"list\">\n<tr><th>tool</th><th>version</th><th>outputs</th></tr>\n";
    for (const auto& [k, outs] : groups) {
      std::string o;
      for (size_t i = 0; i < outs.size() && i < 12; ++i) o += (i ? ", " : "") + html_escape(outs[i]);
      if (outs.size() > 12) o += ", ... (" + std::to_string(outs.size()) + " in all)";
      h << "<tr><td>" << html_escape(k.first) << "</td><td>" << html_escape(k.second) << "</td><td>" << o << "</td></tr>\n";
    }
    h << "</table>\n";
  }
  h << "<footer>pipescan compare-report " << html_escape(version_string())
    << "; self-contained: every image is embedded, nothing is loaded from elsewhere.</footer>\n</body>\n</html>\n";
  const std::string html = h.str();
  io::AtomicFile f(out_html, false);
  f.write(html);
  f.commit();
  res.summary = {{"pass", pass}, {"sheets", sheets}, {"bytes", html.size()}};
  log::info("compare-report: " + out_html + " (" + fixed(double(html.size()) / 1e6, 2) + " MB, " + (pass ? "PASS" : "FAIL") + ")");
  return res;
}

}  // namespace pipescan::report
