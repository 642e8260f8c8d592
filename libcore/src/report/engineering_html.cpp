// The report page's engineering sections (report/engineering.hpp): stated limits, the plots along
// chainage, the per-metre table with its grades, the cross-sections and the F3080 reference match.
#include <cmath>
#include <sstream>

#include "pipescan/io/csv.hpp"
#include "pipescan/report/html_style.hpp"
#include "pipescan/report/engineering.hpp"

namespace pipescan::report {

namespace {
std::string or_blank(double v, int d) { return std::isfinite(v) ? fixed_text(v, d) : ""; }
std::string grade_td(Grade g) {
  const char* cls = g == Grade::Fail ? "fail" : g == Grade::Pass ? "pass" : "unmeasured";
  return std::string("<td class=\"") + cls + "\">" + grade_text(g) + "</td>";
}

void table_html(std::ostringstream& h, const EngineeringView& v) {
  h << "<h3 id=\"per-metre\">Per-metre table</h3>\n";
  if (v.table.empty()) {
    h << "<p class=\"none\">no ovality data (no ovality.csv)</p>\n";
    return;
  }
  size_t fails = 0;
  for (const MetreRow& m : v.table) fails += m.overall == Grade::Fail;
  h << "<p>" << v.table.size() << " bins of " << html_escape(io::format_double(v.bin_m)) << " m, " << fails
    << " failing. Each figure is the bin's worst over its rings (rings crossing low-confidence or unseen areas left "
       "out and counted); a defect counts in every bin its extent overlaps.</p>\n";
  h << "<table class=\"list\">\n<tr><th>chainage (m)</th><th>rings</th><th>left out</th><th>ovality max (%)</th><th></th>"
       "<th>diameter deviation (mm)</th><th></th><th>capacity loss max (%)</th><th></th><th>minimum bore (mm)</th><th>X / Y mean (mm)</th>"
       "<th>defect height max (mm)</th><th>defects</th><th></th><th>overall</th></tr>\n";
  for (const MetreRow& m : v.table) {
    std::string ids;
    for (int id : m.defect_ids) ids += (ids.empty() ? "" : ", ") + std::to_string(id);
    h << "<tr>" << num_td(fixed_text(m.from_m, 3) + " &ndash; " + fixed_text(m.to_m, 3)) << num_td(std::to_string(m.rings))
      << num_td(m.rings_left_out ? std::to_string(m.rings_left_out) : "") << num_td(or_blank(m.ovality_max_pct, 2))
      << grade_td(m.ovality) << num_td(or_blank(m.diameter_deviation_mm, 2)) << grade_td(m.diameter)
      << num_td(or_blank(m.capacity_loss_max_pct, 2)) << grade_td(m.capacity) << num_td(or_blank(m.min_bore_mm, 1))
      << num_td(or_blank(m.d_x_mean_mm, 1) + " / " + or_blank(m.d_y_mean_mm, 1))
      << num_td(or_blank(m.defect_height_max_mm, 2)) << "<td>" << ids << "</td>" << grade_td(m.defect)
      << grade_td(m.overall) << "</tr>\n";
  }
  h << "</table>\n";
}

void section_figure(std::ostringstream& h, const CrossSection& c) {
  std::string where = "frame " + std::to_string(c.ring.frame);
  if (std::isfinite(c.ring.chainage_m)) where += " at " + fixed_text(c.ring.chainage_m, 3) + " m";
  h << "<figure class=\"section\">" << svg_cross_section(c, 320) << "\n<figcaption>" << html_escape(c.title) << "<br>"
    << html_escape(where) << ", " << fixed_text(c.valid_pct, 0) << " % of rays valid; against the nominal circle: mean "
    << or_blank(c.mean_offset_mm, 2) << " mm, largest " << or_blank(c.max_offset_mm, 2) << " mm</figcaption></figure>\n";
}
void stills_html(std::ostringstream& h, const EngineeringView& v) {
  if (v.stills.empty()) return;
  h << "<h3 id=\"stills\">RGB stills at the defects</h3>\n<p>the colour frame of the ring nearest each listed defect's "
       "peak, cropped around the defect's extent (projected onto the nominal wall), the extent outlined in yellow</p>\n";
  for (const DefectStill& s : v.stills) {
    if (s.png.bytes.empty()) {
      h << "<p class=\"none\">defect " << s.defect_id << ": " << html_escape(s.note) << "</p>\n";
      continue;
    }
    h << "<figure class=\"section\"><img alt=\"" << html_escape(s.png.name) << "\" src=\"data:image/png;base64,"
      << base64(s.png.bytes) << "\">\n<figcaption>" << html_escape(s.title) << "</figcaption></figure>\n";
  }
}

void colour_html(std::ostringstream& h, const EngineeringView& v) {
  h << "<h3 id=\"colour\">Unrolled true-colour sheets</h3>\n";
  if (v.colour_sheets.empty()) {
    h << "<p class=\"none\">" << html_escape(v.colour_note.empty() ? "not drawn (--colour-sheet-m 0)" : v.colour_note)
      << "</p>\n";
    return;
  }
  for (size_t i = 0; i < v.colour_sheets.size(); ++i) {
    const HeatmapSheet& s = v.colour_sheets[i];
    h << "<figure><img class=\"sheet\" alt=\"true-colour " << html_escape(s.name) << "\" src=\"data:image/png;base64,"
      << base64(s.bytes) << "\">\n<figcaption>" << html_escape(colour_caption(i, v.colour_sheets.size(), s.name))
      << "</figcaption></figure>\n";
  }
}
}  // namespace

std::string colour_caption(size_t i, size_t n, const std::string& name) {
  return "true-colour sheet " + std::to_string(i + 1) + " of " + std::to_string(n) + " (" + name +
         "): the rays' camera colour unrolled, chainage along, clock down (12 at the top), grey where no ray was valid";
}

std::string limits_text(const EngineeringLimits& l, double bin_m) {
  return "Limits of the per-metre table (a figure above its limit fails): ASTM F1216 ovality " +
         io::format_double(l.ovality_pct) + " %, diameter deviation from DN " + io::format_double(l.diameter_deviation_mm) +
         " mm, capacity loss " + io::format_double(l.capacity_loss_pct) + " %, defect height " +
         io::format_double(l.defect_height_mm) + " mm; bins of " + io::format_double(bin_m) +
         " m. These are the asset owner's acceptance values, not limits the standard sets (F1216 takes the ovality as a "
         "design input); set them with the report's --ovality-limit-pct, --diameter-tolerance-mm, "
         "--capacity-loss-limit-pct, --defect-height-limit-mm, --table-bin-m or pipescan.yml's options: report.";
}

std::string scale_text(double exaggeration) {
  if (exaggeration == 1) return "true scale";
  return "deviation from the nominal circle drawn x" + io::format_double(exaggeration);
}

std::string svg_cross_section(const CrossSection& c, int size_px) {
  std::ostringstream s;
  const double cx = size_px / 2.0, cy = size_px / 2.0;
  double rmax = c.nominal_radius_mm;
  for (double r : c.ring.radius_mm)
    if (std::isfinite(r)) rmax = std::max(rmax, c.drawn_radius_mm(r));
  const double k = (size_px / 2.0 - 28) / std::max(rmax, 1e-6);
  // Clock angle: 0 at the crown, clockwise looking toward increasing chainage (docs/layout.md).
  auto X = [&](double clock, double r) { return cx + k * r * std::sin(clock * M_PI / 180); };
  auto Y = [&](double clock, double r) { return cy - k * r * std::cos(clock * M_PI / 180); };
  s << "<svg class=\"plot\" width=\"" << size_px << "\" height=\"" << size_px << "\" viewBox=\"0 0 " << size_px << " "
    << size_px << "\" role=\"img\" aria-label=\"" << html_escape("cross-section: " + c.title) << "\">\n";
  s << "<rect x=\"0\" y=\"0\" width=\"" << size_px << "\" height=\"" << size_px << "\" fill=\"#ffffff\"/>\n";
  s << "<line x1=\"" << fixed_text(cx, 1) << "\" y1=\"14\" x2=\"" << fixed_text(cx, 1) << "\" y2=\"" << size_px - 14
    << "\" stroke=\"#eeeeee\"/><line x1=\"14\" y1=\"" << fixed_text(cy, 1) << "\" x2=\"" << size_px - 14 << "\" y2=\""
    << fixed_text(cy, 1) << "\" stroke=\"#eeeeee\"/>\n";
  s << "<circle cx=\"" << fixed_text(cx, 1) << "\" cy=\"" << fixed_text(cy, 1) << "\" r=\"" << fixed_text(k * c.nominal_radius_mm, 2)
    << "\" fill=\"none\" stroke=\"#555555\" stroke-dasharray=\"5 4\"/>\n";
  for (const auto& [label, clock] : {std::pair<const char*, double>{"12", 0}, {"3", 90}, {"6", 180}, {"9", 270}})
    s << "<text x=\"" << fixed_text(X(clock, rmax) + 14 * std::sin(clock * M_PI / 180), 1) << "\" y=\""
      << fixed_text(Y(clock, rmax) - 14 * std::cos(clock * M_PI / 180) + 4, 1) << "\" text-anchor=\"middle\">" << label
      << "</text>\n";
  // The measured profile: one polyline per run of valid rays, closed across the seam when whole.
  const auto& cl = c.ring.clock_deg;
  const auto& rr = c.ring.radius_mm;
  std::vector<std::string> runs(1);
  bool whole = !rr.empty();
  for (size_t i = 0; i < rr.size() && i < cl.size(); ++i) {
    if (!std::isfinite(rr[i])) {
      whole = false;
      if (!runs.back().empty()) runs.emplace_back();
      continue;
    }
    runs.back() += (runs.back().empty() ? "" : " ") + fixed_text(X(cl[i], c.drawn_radius_mm(rr[i])), 1) + "," +
                     fixed_text(Y(cl[i], c.drawn_radius_mm(rr[i])), 1);
  }
  for (const std::string& run : runs)
    if (!run.empty())
      s << "<" << (whole ? "polygon" : "polyline") << " fill=\"none\" stroke=\"#b2182b\" stroke-width=\"1.5\" points=\""
        << run << "\"/>\n";
  s << "<text x=\"6\" y=\"" << size_px - 6 << "\" fill=\"#555555\">dashed: nominal</text><text x=\"" << size_px - 6
    << "\" y=\"" << size_px - 6 << "\" text-anchor=\"end\" fill=\"#b2182b\">measured</text>\n</svg>";
  return s.str();
}

std::string engineering_html(const EngineeringView& v, const ReportInputs& in) {
  std::ostringstream h;
  h << "<h2 id=\"engineering\">Engineering</h2>\n";
  if (v.sections.source.empty()) {
    h << "<p class=\"none\">no ovality.csv (run the defects tool): no diameters, capacity loss or per-metre table</p>\n";
    return h.str();
  }
  h << "<p class=\"sub\">" << html_escape(limits_text(v.limits, v.bin_m)) << "</p>\n";
  for (const EngineeringPlot& p : v.plots) {
    h << "<h3 id=\"" << p.id << "\">" << html_escape(p.heading) << "</h3>\n<figure>" << svg_line_plot(p.series, {}, p.options)
      << "\n<figcaption>" << html_escape(p.caption) << "</figcaption></figure>\n";
  }
  table_html(h, v);
  h << "<h3 id=\"sections\">Cross-sections at the major defects</h3>\n";
  if (v.sections_at_defects.empty())
    h << "<p class=\"none\">no severe or moderate defect" << (in.defects.source.empty() ? " (no defect table)" : "")
      << "</p>\n";
  else
    h << "<p>the ring nearest each severe or moderate defect's peak, " << scale_text(v.exaggeration)
      << ", with the nominal circle (DN "
      << html_escape(io::format_double(in.meta.nominal_diameter_mm)) << " mm) on the pipe axis raycast fitted</p>\n";
  for (const CrossSection& c : v.sections_at_defects) section_figure(h, c);
  stills_html(h, v);
  colour_html(h, v);
  if (v.f3080) {
    h << "<h3 id=\"f3080\">ASTM F3080: match to reference image</h3>\n";
    h << "<p>The nominal shape drawn from the entered diameter (deployment.yml, DN "
      << html_escape(io::format_double(in.meta.nominal_diameter_mm))
      << " mm) over the survey's typical measured profile (the ring of median mean diameter, " << scale_text(v.exaggeration)
      << "). The "
      << kF3080Measurements << " radial measurements per ring (resampled from raycast's rays, linear between the two "
         "either side; blank where either is invalid) are in "
      << html_escape(v.f3080_csv_name) << ".</p>\n";
    if (v.reference.empty()) h << "<p class=\"none\">no profile (no rings/profiles.csv)</p>\n";
    for (const CrossSection& c : v.reference) section_figure(h, c);
  }
  return h.str();
}

}  // namespace pipescan::report
