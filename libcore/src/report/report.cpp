// The `report` tool (docs/tools.md#report): the page's inputs gathered, rendered and written.
#include "pipescan/report/report.hpp"

#include <algorithm>
#include <fstream>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"

namespace pipescan::report {

void ReportOptions::register_options(cli::OptionSet& set) {
  set.add("top", top, "", "worst defects listed (most severe first, then by height)", 0, 100000);
  set.add("plot-width-px", plot_width_px, "px", "width of the ovality plot", 300, 8000);
  set.add("plot-height-px", plot_height_px, "px", "height of the ovality plot", 150, 4000);
  set.flag("pdf", pdf, "also write a printable A4 PDF beside the page (<report>.pdf: report.html -> report.pdf)");
}

ReportResult run_report(const std::string& deployment, const std::string& derived_dir, const std::string& out_html,
                        const ReportOptions& opt) {
  const ReportInputs in = gather_inputs(deployment, derived_dir);
  const std::string html = render_html(in, opt);
  io::write_atomically(out_html, [&](const std::string& tmp) {
    std::ofstream f(tmp, std::ios::binary);
    f << html;
    f.close();  // the buffered tail is written here: a full disk shows now
    if (!f) throw DataError(out_html, "could not write");
  });
  const size_t listed = std::min(in.defects.defects.size(), size_t(opt.top));
  log::info(std::to_string(in.sheets.size()) + " heat-map sheet(s), " +
            (in.defects.source.empty() ? std::string("no defect table")
                                       : std::to_string(listed) + " of " + std::to_string(in.defects.defects.size()) +
                                             " defects listed") +
            ", ovality from " + (in.ovality.source.empty() ? std::string("nothing") : in.ovality.source) + ", " +
            std::to_string(in.sidecars.size()) + " sidecars; " + io::format_fixed(double(html.size()) / 1e6, 2) +
            " MB -> " + out_html);
  ReportResult r;
  if (opt.pdf) {
    r.pdf = pdf_path_for(out_html);
    const int pages = write_pdf(in, opt, r.pdf);
    log::info(std::to_string(pages) + " PDF pages -> " + r.pdf);
  }
  r.inputs = in.files;
  r.summary = {{"sheets", in.sheets.size()},
               {"defects_source", in.defects.source},
               {"defects", in.defects.defects.size()},
               {"defects_listed", listed},
               {"ovality_source", in.ovality.source},
               {"rings", in.ring_rows},
               {"sidecars", in.sidecars.size()},
               {"bytes", html.size()}};
  return r;
}

}  // namespace pipescan::report
