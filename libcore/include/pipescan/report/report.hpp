#pragma once
// `report`: a one-page, self-contained HTML summary of one deployment (docs/tools.md#report):
// deployment metadata, summary numbers from the sidecars, the heat-map sheets embedded as
// data: URIs, the worst defects, an inline SVG ovality plot along chainage, and the version
// of every tool that made the derived outputs. No network, no external resource, no clock:
// the same inputs give the same bytes. Its inputs: report/summary.hpp.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipescan/report/summary.hpp"

namespace pipescan::cli {
class OptionSet;
}

namespace pipescan::report {

struct ReportOptions {
  int top = 10;              // worst defects listed
  int plot_width_px = 960;   // ovality plot size
  int plot_height_px = 300;
  void register_options(cli::OptionSet& set);
};

// The page (report_html.cpp): head, deployment, summary, heat map, worst defects, ovality,
// tool versions, footer.
std::string render_html(const ReportInputs& inputs, const ReportOptions& options);

struct ReportResult {
  std::vector<std::string> inputs;
  nlohmann::json summary;
};
// gather_inputs + render_html, written atomically to out_html.
ReportResult run_report(const std::string& deployment, const std::string& derived_dir, const std::string& out_html,
                        const ReportOptions& options);

}  // namespace pipescan::report
