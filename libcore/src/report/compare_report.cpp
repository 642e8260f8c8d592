// compare-report: the self-contained HTML page of an align-scans result (report/compare_report.hpp):
// the folder read, the plots built, the page rendered (report/compare_stages.hpp), then written.
#include "pipescan/report/compare_report.hpp"

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/report/compare_stages.hpp"

namespace pipescan::report {

void CompareOptions::register_options(cli::OptionSet& set) {
  set.add("plot-width-px", plot_width_px, "px", "width of the plots", 200, 5000);
  set.add("plot-height-px", plot_height_px, "px", "height of the plots", 100, 3000);
}

CompareResult run_compare_report(const std::string& align_dir, const std::string& out_html, const CompareOptions& opt) {
  const CompareInputs in = load_compare_inputs(align_dir);
  const ComparePlots plots = build_compare_plots(in, opt);
  const std::string html = render_compare_html(in, plots);
  io::AtomicFile f(out_html, false);
  f.write(html);
  f.commit();
  const bool pass = in.align["spec"].value("pass", false);
  CompareResult res;
  res.inputs = in.inputs;
  res.summary = {{"pass", pass}, {"sheets", in.sheets.size()}, {"bytes", html.size()}};
  log::info("compare-report: " + out_html + " (" + fixed_text(double(html.size()) / 1e6, 2) + " MB, " +
            (pass ? "PASS" : "FAIL") + ")");
  return res;
}

}  // namespace pipescan::report
