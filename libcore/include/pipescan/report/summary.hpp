#pragma once
// The pieces of the `report` page (the tool: report/report.hpp; docs/tools.md#report): the HTML
// text helpers every page of the module uses, the inline SVG plot, the readers of the derived
// outputs (heat-map sheets, defects, ovality, sidecars) and the gathered inputs of a page.
// Every string taken from an input is HTML-escaped.
#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "pipescan/deploy/deployment.hpp"

namespace pipescan::report {

// Text for HTML element content and attribute values: & < > " ' become entities. The one
// escaper every input string goes through.
std::string html_escape(std::string_view text);

// RFC 4648 base64 (standard alphabet, '=' padding), for data: URIs.
std::string base64(std::string_view bytes);

// Fixed decimals without "-0.0": the bytes of a page must not depend on a rounding sign.
std::string fixed_text(double v, int decimals);
// Axis ticks: 1, 2, 5 x 10^k at or above v (1 for v <= 0), and the decimals a tick of `step` needs.
double nice_step(double v);
int tick_decimals(double step);
// A whole file's bytes; DataError naming the file when it cannot be read.
std::string read_file_bytes(const std::string& path);
// A JSON object from a file; DataError naming the file with `not_json` when it does not parse and
// `not_object` when it is not an object.
nlohmann::json read_json_object(const std::string& path, const std::string& not_json = "valid JSON (the file does not parse)",
                                const std::string& not_object = "a JSON object at the top level");
// A member of a JSON object as the page shows it: a number (nullopt when absent or not a
// number); a string or an integer as text ("" otherwise).
std::optional<double> json_number(const nlohmann::json& j, const std::string& key);
std::string json_text(const nlohmann::json& j, const std::string& key);

// ---- the ovality plot
struct PlotSeries {
  std::string label;   // legend text (escaped when drawn)
  std::string colour;  // SVG colour, e.g. "#1f77b4" (pipescan's own constants, not input)
  std::vector<double> x, y;  // same length; a NaN y breaks the line (a ring without a figure)
};
struct PlotBand {  // a shaded x interval behind the lines, e.g. a defect's chainage extent
  double from = 0, to = 0;
  std::string label;  // tooltip (escaped)
};
struct PlotRefLine {  // a horizontal line across the plot: a limit, the nominal diameter
  double y = 0;
  std::string label;   // drawn at its right end (escaped)
  std::string colour;  // SVG colour (pipescan's own constants)
};
struct PlotOptions {
  int width_px = 960, height_px = 300;
  std::string x_label = "chainage (m)", y_label = "ovality (%)";
  std::string title;  // accessible name of the plot (escaped)
  std::vector<PlotRefLine> ref_lines;  // inside the y range
  bool y_from_zero = true;  // y starts at 0 when nothing is negative (false: diameters near DN)
};
// The y range and tick step a plot draws (the SVG and the PDF alike): the finite values of the
// series and the reference lines, from 0 when all are >= 0 and y_from_zero, widened to ticks.
struct PlotRange {
  double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY, xstep = 1, ystep = 1;
  bool empty() const { return !std::isfinite(xmin); }
};
PlotRange plot_range(const std::vector<PlotSeries>& series, const PlotOptions& options);
// An inline <svg> line plot: axes with 1-2-5 ticks over plot_range, one polyline per run of
// finite points of each series, dashed reference lines, a legend, bands.
// Coordinates are printed with fixed decimals, so the bytes depend only on the data.
std::string svg_line_plot(const std::vector<PlotSeries>& series, const std::vector<PlotBand>& bands,
                          const PlotOptions& options);

// Ovality per ring from <derived>/ovality.csv (the defects tool: ovality_astm_f1216_pct,
// ovality_dmax_dmin_dn_pct) or, when that is absent, <derived>/rings/rings.csv (raycast:
// ovality_astm_pct, ovality_pct). Empty cells are NaN. Throws DataError naming file, line and
// column for a bad file; `source` is empty when neither file exists.
struct OvalityData {
  std::string source;  // "ovality.csv", "rings/rings.csv" or ""
  std::vector<PlotSeries> series;
};
OvalityData read_ovality(const std::string& derived_dir);

// ---- defects
struct DefectRow {
  int id = 0;
  std::string type, direction, severity, peak_clock;
  std::string clock_start, clock_end;  // the clock extent (defects.json's extent, defects.csv's columns; may be empty)
  double clock_start_deg = NAN, clock_end_deg = NAN, peak_clock_deg = NAN;  // NaN when the file has none
  double chainage_start_m = 0, chainage_end_m = 0, peak_chainage_m = 0;
  double peak_mm = 0, height_mm = 0, height_pct_dn = 0, length_mm = 0, arc_mm = 0, area_mm2 = 0;
  bool touches_unmeasured = false;
  // When raycast ran on a pose file (docs/trajectory.md), else NaN: the centre's chainage, its
  // 1-sigma and where the encoder alone would have put it.
  double centre_chainage_m = std::numeric_limits<double>::quiet_NaN();
  double chainage_std_m = std::numeric_limits<double>::quiet_NaN();
  double encoder_chainage_m = std::numeric_limits<double>::quiet_NaN();
};
// A listed unmeasured area of defects.json: unseen cells and cells of low confidence.
struct UnmeasuredRow {
  int id = 0;
  double chainage_start_m = 0, chainage_end_m = 0, clock_start_deg = 0, clock_end_deg = 0;
  std::string clock_start, clock_end;
  double length_mm = 0, arc_mm = 0, area_mm2 = 0;
  int cells = 0, cells_with_data = -1;  // -1: not stated (older defects.json)
  double read_min_mm = NAN, read_median_mm = NAN, read_max_mm = NAN, confidence_median = NAN;
};
struct DefectTable {
  std::string source;  // "defects.json", "defects.csv" or "" (no defect table)
  std::vector<DefectRow> defects;
  std::vector<UnmeasuredRow> unmeasured;  // defects.json's `unmeasured` (none from defects.csv)
  nlohmann::json info = nlohmann::json::object();  // defects.json's top-level numbers (threshold, sigma ...)
};
// <derived>/defects.json, else defects.csv (the defects tool). Throws DataError for a file that
// is there but unreadable.
DefectTable read_defects(const std::string& derived_dir);
// Most severe first (severe, moderate, minor, other), then height, then id; at most n.
std::vector<DefectRow> worst_defects(std::vector<DefectRow> defects, size_t n);

// ---- sidecars
struct Sidecar {
  std::string output;  // the output it describes, relative to the derived folder ("rings/rings.csv")
  nlohmann::json json;
};
// Every *.meta.json under the derived folder (any depth, hidden files and logs/ skipped), sorted
// by path, without the report's own (so a rerun does not see the previous report). Throws
// DataError for a sidecar that is not a JSON object.
std::vector<Sidecar> read_sidecars(const std::string& derived_dir);

// ---- the page's inputs
struct HeatmapSheet {
  std::string name;   // "sheet_001.png"
  std::string bytes;  // the PNG file
};

// Everything the page shows, read from the deployment and the derived folder.
struct ReportInputs {
  deploy::DeploymentMeta meta;
  std::vector<HeatmapSheet> sheets;
  DefectTable defects;
  OvalityData ovality;
  std::vector<Sidecar> sidecars;
  size_t ring_rows = 0;  // rows of rings/rings.csv (0 when absent)
  double median_diameter_mm = std::nan("");  // median d_mean_mm of rings.csv (NaN when absent)
  std::optional<double> chainage_min_m, chainage_max_m;  // over rings.csv (else the ovality rows)
  std::vector<std::string> files;  // the files read, for the sidecar's inputs
  // Canonical paths of the two folders: paths inside them that sidecars quote (raycast's roll
  // source, a pose file) are shown relative to them, so the page holds no absolute path.
  std::string deployment_dir, derived_dir;
};
// `text` relative to the deployment ("odometry/imu.csv") or derived folder ("derived/poses/x.csv")
// when it names a file inside one of them; else unchanged.
std::string display_path(const std::string& text, const ReportInputs& inputs);
ReportInputs gather_inputs(const std::string& deployment, const std::string& derived_dir);

}  // namespace pipescan::report
