#pragma once
// compare-report's stages, in the order run_compare_report (report/compare_report.hpp) runs them:
// the align-scans folder read, the plots built, the page rendered (docs/align.md#report).
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipescan/report/compare_report.hpp"
#include "pipescan/report/summary.hpp"

namespace pipescan::report {

// ---- 1. the align-scans folder.
struct CompareImage {
  std::string rel;    // path in the folder, as align.json names it
  std::string bytes;  // the PNG
};
struct CompareAlongRow {
  double chainage_m = 0, mean_mm = 0, min_mm = 0;
};
struct CompareInputs {
  nlohmann::json align;              // align.json (its a, b, transform, correlation, difference and spec objects checked)
  std::vector<CompareImage> sheets;  // align.json's sheets that exist in the folder
  bool have_along = false;           // along.csv exists
  std::vector<CompareAlongRow> along;
  std::map<std::string, std::string> thumbnails;  // defect changes' thumbnails that exist: rel -> PNG
  std::vector<Sidecar> sidecars;     // the folder's, then each scan's derived folder's ("scan a: <output>")
  std::vector<std::string> inputs;   // every file read, in the order read
};
// Throws DataError naming the file when align.json is missing or lacks an object it needs.
CompareInputs load_compare_inputs(const std::string& align_dir);

// ---- 2. the plots, inline SVG (empty: nothing to plot).
struct ComparePlots {
  std::string correlation;     // NCC against b's axial shift
  bool windows = false;        // align.json lists windows
  bool truth = false;          // ... with chainage errors against the simulator's truth
  std::string chainage_error;  // per window (truth only)
  std::string shift;           // the shift applied to b per window
  std::string along;           // the difference along chainage (along.csv)
};
ComparePlots build_compare_plots(const CompareInputs& inputs, const CompareOptions& options);

// ---- 3. the page.
std::string render_compare_html(const CompareInputs& inputs, const ComparePlots& plots);

}  // namespace pipescan::report
