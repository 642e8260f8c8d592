#include "pipescan/report/banner.hpp"

#include <cmath>
#include <vector>

#include "pipescan/deploy/plausibility.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/report/summary.hpp"

namespace pipescan::report {

double median_ring_diameter_mm(const std::string& rings_csv) {
  io::CsvReader r(rings_csv, {"frame"});
  const int col = r.column_index("d_mean_mm");
  if (col < 0) return std::nan("");
  std::vector<double> d;
  while (r.next())
    if (!r.empty_cell(size_t(col))) d.push_back(r.number(size_t(col)));
  return deploy::median_of_finite(d);
}

std::string diameter_banner_html(double median_mm, double nominal_mm, size_t rings) {
  if (!std::isfinite(median_mm) || !(nominal_mm > 0)) return "";
  const double dev = deploy::diameter_deviation_pct(median_mm, nominal_mm);
  if (std::abs(dev) <= deploy::kMaxDiameterDeviationPct) return "";
  return "<div class=\"banner\" role=\"alert\" style=\"border:2px solid #b00;background:#fbe3e1;padding:8px 12px;"
         "margin:12px 0;font-weight:bold\">Implausible measurement: the median ring diameter is " +
         fixed_text(median_mm, 1) + " mm over " + std::to_string(rings) + " rings, " + (dev > 0 ? "+" : "") +
         fixed_text(dev, 1) + " % from the nominal " + html_escape(io::format_double(nominal_mm)) +
         " mm (more than " + html_escape(io::format_double(deploy::kMaxDiameterDeviationPct)) +
         " %). Check the calibration (calib/stereo.yml) and deployment.yml before using these results.</div>\n";
}

}  // namespace pipescan::report
