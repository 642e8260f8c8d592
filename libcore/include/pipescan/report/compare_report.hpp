#pragma once
// `compare-report`: the self-contained HTML page of an align-scans result (docs/align.md#report):
// pipe and scan metadata, alignment method and quality (with the correlation profile), the
// difference (liner thickness) heat map, thickness along chainage, per-metre pass/fail, thin
// spots, the defect evolution table with thumbnails, and every tool's version and inputs.
// No external resource (images as base64 data: URIs, plots as inline SVG), no absolute path,
// no clock time; every string from the inputs is HTML-escaped (report::html_escape).
// The stages (load, plots, HTML) are in report/compare_stages.hpp.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace pipescan::cli {
class OptionSet;
}

namespace pipescan::report {

struct CompareOptions {
  int plot_width_px = 960, plot_height_px = 300;
  void register_options(cli::OptionSet& set);
};

struct CompareResult {
  std::vector<std::string> inputs;
  nlohmann::json summary;
};
// Reads <align_dir>/align.json, along.csv, difference/sheet_NNN.png, thumbs/, the sidecars there
// and those of both scans' derived folders; writes out_html atomically.
CompareResult run_compare_report(const std::string& align_dir, const std::string& out_html, const CompareOptions& options);

}  // namespace pipescan::report
