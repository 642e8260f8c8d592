#pragma once
// Internal to the defect detector (defect_*.cpp): the stages of map::detect_defects, each with
// its result, and the helpers they share. detect_defects (defect_detection.cpp) runs them in order:
//   local_deviation (defect_baseline.cpp) -> despike -> noise_model -> unmeasured_areas ->
//   edge_guard -> per sign: hysteresis_parts -> group_parts -> per region: measure_defect
//   (defect_measure.cpp, over the 1-D profile measures of defect_profile.cpp) -> order_defects.
#include <opencv2/core.hpp>
#include <limits>
#include <vector>

#include "pipescan/map/defect_detection.hpp"

namespace pipescan::map::detail {

struct Cell {
  int r, c;
};

double median_of(std::vector<double> v);  // NaN when empty
double mad_sigma(const std::vector<double>& v, double centre);
double wrap360(double d);

// Dilation by a (2 kr + 1) x (2 kc + 1) rectangle, wrapping round the clock seam.
cv::Mat1b dilate_wrapped(const cv::Mat1b& mask, int kr, int kc);
// Chainage/clock extent of a set of cells, to the cells' edges.
CellExtent extent_of(const Grid& g, const std::vector<Cell>& cells);

// Cells that stand out of their clock neighbours' median (5 columns) by more than
// max(k sigma, fraction x |median|) become unmeasured (NaN). Returns the count.
size_t despike(cv::Mat1f& dev, double k, double fraction);

// ---- noise: the thresholds.
struct NoiseModel {
  cv::Mat1b measured;  // 1 where the deviation is finite
  size_t measured_cells = 0;
  double sigma_mm = 0;          // 1.4826 MAD over the measured cells
  double threshold_mm = 0;      // global seed threshold
  double low_threshold_mm = 0;  // growth threshold
  double max_threshold_mm = 0;  // the highest per-column seed threshold
  std::vector<double> clock_sigma_mm;     // per column (clock model: >= sigma_mm)
  std::vector<double> seed_threshold_mm;  // per column: max(threshold_mm, k_sigma x its clock sigma)
};
NoiseModel noise_model(const Grid& g, const cv::Mat1f& dev, const DefectOptions& o);

// ---- unmeasured areas and the guard band around the listed ones.
struct UnmeasuredAreas {
  std::vector<UnmeasuredArea> listed;  // >= min_unmeasured_area_mm2, by chainage then clock, ids from 1
  cv::Mat1b listed_mask;               // their cells
  double listed_mm2 = 0, total_mm2 = 0;
};
UnmeasuredAreas unmeasured_areas(const Grid& g, const cv::Mat1b& measured, const DefectOptions& o);
// Where no defect may be seeded: within edge_guard_mm of a listed unmeasured area.
cv::Mat1b edge_guard(const Grid& g, const cv::Mat1b& listed_mask, const DefectOptions& o);

// ---- region growing: hysteresis parts of one sign, then parts grouped into defect regions.
struct Parts {
  cv::Mat1i labels;           // part id per cell (1..count), 0 none
  int count = 0;
  std::vector<char> seeded;   // per id: reaches the global threshold outside the guard
  std::vector<char> strong;   // per id: reaches its column's seed threshold outside the guard
  std::vector<int> cells;     // per id: its cell count
};
Parts hysteresis_parts(const cv::Mat1f& dev, const NoiseModel& noise, const cv::Mat1b& guard, int sign);

struct Region {
  Defect d;  // cells, area, parts and direction set; peak_mm carries the sign until measured
  std::vector<Cell> cells;
  int parts_along = 1;       // of its parts, how many lie one after another along the axis, each across
                             // most of the region's width (a wrinkle's waves; fragments of a weak plate do not)
  bool below_noise = false;  // its peak is below k_sigma x the local noise: dropped, counted
};
// The seeded parts merged within merge_gap_mm, in group order; the clock model keeps only groups
// with a strong part of at least min_area_mm2. Regions below min_area_mm2 are dropped.
std::vector<Region> group_parts(const Grid& g, const Parts& parts, int sign, const DefectOptions& o);

// ---- measuring one region (defect_measure.cpp).
struct MeasureInputs {
  const Grid& grid;
  const cv::Mat1f& deviation_mm;
  const cv::Mat1b& measured;
  const cv::Mat1i& owner;  // region index + 1 per cell, 0 none: a size fit leaves out other regions' cells
  double noise_sigma_mm = 0, low_threshold_mm = 0;
  const DefectOptions& options;
  const std::vector<double>& clock_sigma_mm;  // per column (NoiseModel::clock_sigma_mm)
};
// Extent, peak, footprint, shadow, ridges, severity, type (empty: a streak, to be dropped) and
// touches_unmeasured of region `index` of the owner map.
void measure_defect(const MeasureInputs& in, int index, Region& region);

// The typed regions, by chainage start, clock start and peak: ids from 1 and the label map;
// res.below_noise counts the regions dropped for a peak below the noise.
void order_defects(std::vector<Region> regions, DefectResult& res);

// ---- 1-D profile measures (defect_profile.cpp).
constexpr double kFlatRatio = 1.5;       // 25 % band / 75 % band up to which a profile is flat: plate ~1, cosine 2, triangle 3
constexpr double kFlatRatioSharp = 1.8;  // ... when its edges rise within one sample (or one ring spacing)
constexpr double kShadowSlackMm = 2;     // occluded_far_edge_mm: the visibility bounds' tolerance
constexpr double kRidgeDropSigma = 3;    // ridges_of: the dip between two ridges, in noise sigmas

// Sub-cell peak of a parabola through (-1, fm), (0, f0), (1, fp): offset (clamped to
// +-0.5 cell) and value. Without both neighbours, the cell itself.
void parabola_peak(double fm, double f0, double fp, double& offset, double& value);
// Positions (in samples) where the 1-D profile p falls below `level`, walking out from i0.
void band_at(const std::vector<double>& p, long i0, double level, double& left, double& right);

// A defect's peak from the cells of its top (the square root of the height fitted by a quadric).
struct Peak {
  double value = 0, x_mm = 0, y_mm = 0;
  bool fitted = false;
};
bool peak_of(const Grid& g, const cv::Mat1f& dev, const cv::Mat1b& member, Cell pk, int sign, double level, Peak& out);

// Support of a 1-D profile of peak height pk (samples), and the middle of its half-peak span.
double support_of(const std::vector<double>& p, double pk, double& centre, double sharp_samples = 1.0);
// Separate ridges of a 1-D profile (a wrinkle's waves).
int ridges_of(const std::vector<double>& p, double min_drop);
// Median of the finite values (0 when none); drops the others from v.
double finite_median(std::vector<double>& v);

// A recessed step's near edge (mm of chainage) from the rings that saw its lip and its floor;
// NaN when they do not bound it.
double occluded_near_edge_mm(const std::vector<double>& p, double row0_mm, double step_mm,
                             const std::vector<double>& rings_mm, int near, double depth, double radius_mm,
                             double ahead_mm);
// A protrusion's far edge (mm of chainage) from the rings that saw its top and the wall behind;
// NaN when they do not bound it. `hidden`: a ring between saw nothing.
double occluded_far_edge_mm(const std::vector<double>& p, double row0_mm, double step_mm,
                            const std::vector<double>& rings_mm, int far, double height, double shadow,
                            bool* hidden);

}  // namespace pipescan::map::detail
