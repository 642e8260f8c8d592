#pragma once
// Ovality per ring and per metre of chainage (docs/defects.md#ovality), from raycast's rings
// directly (rings.csv + profiles.csv): each ring is one measured cross-section, not a
// resampled grid row.
//   diameters: opposite rays, D(theta) = r(theta) + r(theta + 180), smoothed by a local quadratic over +-smooth_deg
//   ovality_astm_f1216_pct  = 100 (Dmean - Dmin) / Dmean        (ASTM F1216 appendix X1)
//   ovality_dmax_dmin_dn_pct = 100 (Dmax - Dmin) / Dnominal
//   ellipse_*: a centred ellipse fitted to the diameters (robust): the shape alone, noise averaged
//   area_change_pct = 100 (area of the rays' sectors - pi R_nom^2) / (pi R_nom^2)
#include <string>
#include <vector>

namespace pipescan::cli {
class OptionSet;
}

namespace pipescan::map {

struct OvalityOptions {
  double min_confidence = 0.3;      // rays below are invalid (the defects tool sets it from --min-confidence)
  double smooth_deg = 15;           // diameters smoothed (local quadratic) over +-this clock angle before min/max
  double min_valid_fraction = 0.5;  // rings with fewer valid opposite pairs get empty figures
  double bin_m = 1;                 // per-metre table: chainage bin
  void register_options(cli::OptionSet& set);  // all but min_confidence
};

struct RingOvality {
  long frame = 0;
  double chainage_m = 0;
  int rays = 0, valid_rays = 0, valid_pairs = 0;
  bool ok = false;  // enough valid pairs: the figures below are set (else NaN)
  double d_mean_mm, d_min_mm, d_max_mm, clock_d_min_deg, clock_d_max_deg;  // clock of the pair's first ray, [0, 180)
  double d_x_mm, d_y_mm;               // 3-9 o'clock and 12-6 o'clock diameters (NaN when not measured)
  double ovality_astm_pct, ovality_dn_pct;
  double ellipse_major_mm, ellipse_minor_mm, ellipse_major_clock_deg, ellipse_ovality_astm_pct;
  double area_mm2, area_change_pct;    // 1/2 sum r^2 dtheta over the rays (gaps bridged linearly)
};

// One ring: radius per ray (ray j at clock 360 j / n, NaN invalid), the nominal diameter.
RingOvality ring_ovality(const std::vector<double>& radius_mm, double nominal_diameter_mm, const OvalityOptions& options);

// Every ring of <rings_dir>/rings.csv and profiles.csv (streamed). Throws DataError naming
// file and line for malformed input or rays out of order.
std::vector<RingOvality> read_ring_ovality(const std::string& rings_dir, double nominal_diameter_mm,
                                           const OvalityOptions& options);

// One row per chainage bin [from, to): count and min/max/mean of each per-ring figure.
struct OvalityBin {
  double from_m = 0, to_m = 0;
  int rings = 0;
  // For each figure of kOvalityFigures: min, max, mean over the bin's ok rings.
  std::vector<double> min, max, mean;
};
extern const std::vector<std::string> kOvalityFigures;  // column stems: d_mean_mm, d_min_mm, ...
double ovality_figure(const RingOvality& r, size_t k);   // value of kOvalityFigures[k]
std::vector<OvalityBin> ovality_per_bin(const std::vector<RingOvality>& rings, double bin_m);

// ovality.csv (one row per ring; `defect_ids[i]` ';'-joined ids of defects at that chainage)
// and ovality_per_m.csv.
void write_ovality_csv(const std::string& path, const std::vector<RingOvality>& rings,
                       const std::vector<std::string>& defect_ids);
void write_ovality_per_bin_csv(const std::string& path, const std::vector<OvalityBin>& bins);

}  // namespace pipescan::map
