// compare-report: the self-contained HTML page of an align-scans result (docs/align.md#report).
#include "pipescan/cli/harness.hpp"
#include "pipescan/report/compare_report.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  report::CompareOptions opt;
  cli::ToolSpec spec{"compare-report",
                     "Writes one self-contained HTML page from an align-scans folder: scans, alignment quality, "
                     "thickness heat map and plot, per-metre pass/fail, thin spots, defect evolution, tool versions.",
                     {{"align-dir", "align-scans' output folder (input: align.json, along.csv, difference/, thumbs/)",
                       cli::PathRole::DerivedInput},
                      {"out-html", "the page to write (+ .meta.json sidecar)", cli::PathRole::Output}},
                     "No external resource: images are base64 data: URIs, plots inline SVG; every input string is "
                     "HTML-escaped. docs/align.md#report."};
  return cli::run(
      argc, argv, spec, [&](cli::OptionSet& set) { opt.register_options(set); },
      [&](const cli::Invocation& inv) {
        report::CompareResult r = report::run_compare_report(inv.arg("align-dir"), inv.arg("out-html"), opt);
        inv.write_sidecar(inv.arg("out-html"), r.inputs, {{"summary", r.summary}});
        return cli::kExitOk;
      });
}
