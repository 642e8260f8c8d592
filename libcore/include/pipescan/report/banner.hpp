#pragma once
// Banners at the top of the report for results that look wrong whatever the tools said: the
// measured bore far from deployment.yml's nominal diameter (a wrong calibration gives a clean
// report of a 124 mm pipe in a DN 445 deployment). docs/tools.md#report.
#include <cstddef>
#include <string>

namespace pipescan::report {

// Median of rings.csv's d_mean_mm; NaN when the column is absent or holds no value. Throws
// DataError (file, line, column) for a bad cell.
double median_ring_diameter_mm(const std::string& rings_csv);

// The banner's HTML when the median is further than deploy::kMaxDiameterDeviationPct from the
// nominal diameter, else "".
std::string diameter_banner_html(double median_mm, double nominal_mm, size_t rings);

}  // namespace pipescan::report
