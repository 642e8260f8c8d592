// report: one self-contained HTML page summarising a deployment (docs/tools.md#report).
#include "pipescan/cli/harness.hpp"
#include "pipescan/report/report.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  report::ReportOptions opt;
  cli::ToolSpec spec{"report",
                     "Writes a one-page, self-contained HTML summary of a deployment: metadata, summary numbers, "
                     "heat-map sheets, worst defects, ovality along chainage and the tools' versions.",
                     {{"deployment", "deployment folder (input: deployment.yml)", cli::PathRole::Deployment},
                      {"derived-dir", "the derived outputs (input: heatmap/sheet_*.png, defects.json or defects.csv, "
                                      "ovality.csv or rings/rings.csv, every *.meta.json)",
                       cli::PathRole::DerivedInput},
                      {"report.html", "output page (+ .meta.json sidecar; <report>_per_m.csv, with --pdf also <report>.pdf, with "
                                      "--f3080 <report>_f3080.csv, each with its sidecar)",
                       cli::PathRole::Output}},
                     "Missing parts (no defect table, no heat map) are said so on the page, not errors. Images are "
                     "embedded as data: URIs; the page loads nothing from elsewhere. Same inputs, same bytes."};
  return cli::run(
      argc, argv, spec, [&](cli::OptionSet& set) { opt.register_options(set); },
      [&](const cli::Invocation& inv) {
        const std::string& out = inv.arg("report.html");
        report::ReportResult r = report::run_report(inv.arg("deployment"), inv.arg("derived-dir"), out, opt);
        inv.write_sidecar(out, r.inputs, {{"summary", r.summary}});
        if (!r.pdf.empty()) inv.write_sidecar(r.pdf, r.inputs, {{"summary", r.summary}});
        for (const std::string& t : r.tables) inv.write_sidecar(t, r.inputs, {{"summary", r.summary}});
        return cli::kExitOk;
      });
}
