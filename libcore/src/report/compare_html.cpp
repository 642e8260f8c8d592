// compare-report, stage 3: the page, section by section (report/compare_stages.hpp).
#include <filesystem>
#include <map>
#include <sstream>
#include <utility>

#include "compare_util.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/report/compare_stages.hpp"
#include "pipescan/report/html_style.hpp"

namespace fs = std::filesystem;

namespace pipescan::report {

using compare::jt;

namespace {

using nlohmann::json;

std::string img(const std::string& bytes, const std::string& cls, const std::string& alt) {
  return "<img class=\"" + cls + "\" alt=\"" + html_escape(alt) + "\" src=\"data:image/png;base64," + base64(bytes) + "\">";
}
std::string td(const std::string& s) { return "<td class=\"num\">" + s + "</td>"; }

std::string quantity_of(const json& j) { return j.value("quantity", std::string("difference")); }

void head_and_verdict(std::ostringstream& h, const json& j) {
  const json &A = j["a"], &B = j["b"], &D = j["difference"], &S = j["spec"];
  const std::string quantity = quantity_of(j);
  h << page_head("pipescan comparison: " + jt(A, "pipe_id") + " " + jt(A, "date") + " / " + jt(B, "date"),
                 page_style("tr.fail td{background:#fbe3e1}tr.new td{background:#fdf1dc}tr.grown td{background:#fbe3e1}"
                            ".verdict{display:inline-block;padding:6px 14px;font-weight:bold;font-size:1.2em;"
                            "border-radius:4px}.pass{background:#d8f0d8;color:#135213}.failv{background:#f7d4d0;"
                            "color:#7a1410}",
                            "img.thumb{height:90px;border:1px solid #ccc}"));
  h << "<h1>Scan comparison: " << jt(A, "pipe_id") << "</h1>\n<p class=\"sub\">" << jt(A, "stage") << " " << jt(A, "date")
    << " &rarr; " << jt(B, "stage") << " " << jt(B, "date") << " &middot; " << html_escape(quantity) << "</p>\n";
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
}

void scans(std::ostringstream& h, const json& j) {
  const json &A = j["a"], &B = j["b"];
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
}

void alignment(std::ostringstream& h, const json& j, const ComparePlots& plots) {
  const json &T = j["transform"], &C = j["correlation"];
  const json I = j.value("icp", json::object());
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
  if (!plots.correlation.empty())
    h << "<figure>" << plots.correlation
      << "<figcaption>Correlation of the two scans' high-passed deviation maps against the axial shift of scan b: one "
         "sharp peak means the wall has features to register on; a flat or repeated profile means the pose sources "
         "decide (band: the applied shift).</figcaption></figure>\n";
}

void chainage(std::ostringstream& h, const json& j, const ComparePlots& plots) {
  if (!plots.windows) return;
  const json& W = j["windows"];
  h << "<h2 id=\"chainage\">Chainage along the pipe</h2>\n";
  if (plots.truth)
    h << "<figure>" << plots.chainage_error
      << "<figcaption>Chainage error (pose minus truth, the simulator's truth/pose.csv) at each registration window, as "
         "the thesis's Fig. 3.33: each scan's encoder alone, its pose source, and scan b after registration onto scan "
         "a (which then carries a's error).</figcaption></figure>\n";
  h << "<figure>" << plots.shift
    << "<figcaption>The axial shift found for scan b in each window along the pipe (&plusmn; 1 sigma): b's pose error "
       "relative to a's. A slope is a stretch between the pose sources (an encoder's scale error), which one global "
       "shift cannot repair; windows applied: "
    << (W.contains("applied") && W["applied"].is_boolean() && W["applied"].get<bool>() ? "yes" : "no (one shift fits)")
    << ".</figcaption></figure>\n";
}

void heat_map_and_along(std::ostringstream& h, const CompareInputs& in, const ComparePlots& plots) {
  const std::string quantity = quantity_of(in.align);
  h << "<h2 id=\"heatmap\">" << html_escape(quantity) << ": heat map</h2>\n";
  for (const CompareImage& s : in.sheets)
    h << "<figure>" << img(s.bytes, "sheet", s.rel) << "<figcaption>" << html_escape(s.rel) << "</figcaption></figure>\n";
  if (in.sheets.empty()) h << "<p class=\"none\">no heat-map sheets (align-scans --no-png)</p>\n";
  if (in.have_along)
    h << "<h2 id=\"along\">" << html_escape(quantity) << " along chainage</h2>\n<figure>" << plots.along
      << "<figcaption>Per grid row: mean and minimum around the circumference; bands: thin spots.</figcaption></figure>\n";
}

void per_metre_and_thin_spots(std::ostringstream& h, const json& j) {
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
}

void defect_evolution(std::ostringstream& h, const CompareInputs& in) {
  const json& j = in.align;
  h << "<h2 id=\"defects\">Defect evolution</h2>\n";
  if (!(j.contains("defect_changes") && j["defect_changes"].is_array() && !j["defect_changes"].empty())) {
    h << "<p class=\"none\">no defects in either scan</p>\n";
    return;
  }
  h << "<p>Thumbnails: scan a's deviation | scan b's deviation | " << html_escape(quantity_of(j))
    << ", &plusmn;150 mm along and &plusmn;40 deg around the defect.</p>\n<table class=\"list\">\n<tr><th>id</th><th>status</th>"
       "<th>type</th><th>chainage m</th><th>clock</th><th>area a mm&sup2;</th><th>area b mm&sup2;</th><th>height a "
       "mm</th><th>height b mm</th><th>height change mm</th><th>min difference mm</th><th>thumbnail</th></tr>\n";
  for (const auto& c : j["defect_changes"]) {
    const std::string st = c.value("status", "");
    std::string thumb = "<span class=\"none\">none</span>";
    const std::string rel = c.value("thumbnail", "");
    auto it = in.thumbnails.find(rel);
    if (it != in.thumbnails.end()) thumb = img(it->second, "thumb", rel);
    h << "<tr class=\"" << html_escape(st) << "\"><td>" << jt(c, "id") << "</td><td>" << html_escape(st) << "</td><td>"
      << jt(c, "type") << " (" << jt(c, "direction") << ")</td>" << td(jt(c, "centre_chainage_m", 3)) << "<td>"
      << jt(c, "centre_clock") << "</td>" << td(jt(c, "a_area_mm2", 0)) << td(jt(c, "b_area_mm2", 0))
      << td(jt(c, "a_height_mm", 2)) << td(jt(c, "b_height_mm", 2)) << td(jt(c, "height_change_mm", 2))
      << td(jt(c, "min_difference_mm", 2)) << "<td>" << thumb << "</td></tr>\n";
  }
  h << "</table>\n";
}

// Every tool's version, with the outputs it wrote (at most 12 named).
void versions_and_footer(std::ostringstream& h, const CompareInputs& in) {
  h << "<h2 id=\"versions\">Tool versions and inputs</h2>\n";
  std::map<std::pair<std::string, std::string>, std::vector<std::string>> groups;
  for (const Sidecar& s : in.sidecars) {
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
  h << page_foot("compare-report");
}

}  // namespace

std::string render_compare_html(const CompareInputs& in, const ComparePlots& plots) {
  const json& j = in.align;
  std::ostringstream h;
  head_and_verdict(h, j);
  scans(h, j);
  alignment(h, j, plots);
  chainage(h, j, plots);
  heat_map_and_along(h, in, plots);
  per_metre_and_thin_spots(h, j);
  defect_evolution(h, in);
  versions_and_footer(h, in);
  return h.str();
}

}  // namespace pipescan::report
