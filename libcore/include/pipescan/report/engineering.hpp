#pragma once
// The report's engineering figures (docs/tools.md#report, "Engineering"): X (3-9 o'clock) and Y
// (12-6) diameter, minimum bore, capacity loss and ovality along chainage from the defects tool's
// ovality.csv; a per-metre table graded against configurable limits; the measured cross-section
// at each major defect and at the survey's typical ring (ASTM F3080's "match to reference
// image"); the F3080 export of 1,080 radial measurements per ring. Computation only: the page
// (engineering_html.cpp) and the PDF (pdf_cairo.cpp) draw what this returns.
#include <cmath>
#include <functional>
#include <limits>
#include <string>
#include <opencv2/core.hpp>
#include <vector>

#include "pipescan/deploy/ring_frame.hpp"
#include "pipescan/report/summary.hpp"

namespace pipescan::report {

// Acceptance limits of the per-metre table. A figure above its limit fails; at or below passes.
// None is set by a standard: they are the asset owner's, from report options or pipescan.yml.
struct EngineeringLimits {
  double ovality_pct = 5;            // ASTM F1216 ovality (Dmean - Dmin) / Dmean
  double diameter_deviation_mm = 10;  // largest |D - DN| of the ring's smoothed diameters
  double capacity_loss_pct = 5;      // 100 (1 - A / A_nominal)
  double defect_height_mm = 10;      // a defect's height (either direction)
};

// One ring of ovality.csv: the figures the engineering plots and the table use (NaN when empty).
struct SectionRow {
  long frame = 0;
  double chainage_m = 0;
  double d_mean_mm = NAN, d_min_mm = NAN, d_max_mm = NAN, d_x_mm = NAN, d_y_mm = NAN;
  double ovality_pct = NAN, area_change_pct = NAN;
  bool unreliable = false;  // the ring crosses low-confidence or unseen areas of kBridgedGapDeg or more
  double capacity_loss_pct() const { return -area_change_pct; }
  // The smoothed diameter furthest from DN, signed (negative: smaller than DN).
  double diameter_deviation_mm(double nominal_mm) const;
};
struct SectionData {
  std::string source;  // "ovality.csv" or "" (absent)
  std::vector<SectionRow> rows;
};
// ovality.csv leaves rays of low confidence out and smooths its diameters over +-15 deg: a gap in
// the ring narrower than this is bridged inside that window (the thin unseen seams of a run);
// a ring whose crossing low-confidence and unseen areas span this much clock angle or more is
// left out of the engineering figures (the summary's ovality maximum leaves out every crossing).
constexpr double kBridgedGapDeg = 10;
// <derived>/ovality.csv (the defects tool); source empty when absent. Rings crossing `areas` by
// kBridgedGapDeg or more are marked unreliable. DataError naming file, line and column for a bad file.
SectionData read_sections(const std::string& derived_dir, const std::vector<UnmeasuredRow>& areas);

// A grade: pass, fail, or not measured (no reliable ring in the bin / no figure).
enum class Grade { Pass, Fail, NotMeasured };
const char* grade_text(Grade g);
Grade grade(double value, double limit);

struct MetreRow {
  double from_m = 0, to_m = 0;
  int rings = 0, rings_left_out = 0;  // reliable rings, rings crossing unmeasured areas
  double ovality_max_pct = NAN, diameter_deviation_mm = NAN, capacity_loss_max_pct = NAN, min_bore_mm = NAN;
  double d_x_mean_mm = NAN, d_y_mean_mm = NAN;  // over the reliable rings with the figure
  double defect_height_max_mm = NAN;  // the highest defect overlapping the bin (NaN: none)
  std::vector<int> defect_ids;
  Grade ovality = Grade::NotMeasured, diameter = Grade::NotMeasured, capacity = Grade::NotMeasured,
        defect = Grade::Pass, overall = Grade::NotMeasured;
};
// Bins of bin_m from floor(first chainage / bin_m) * bin_m: the extremes over the reliable rings,
// the defects overlapping each bin, the grades against `limits`. Overall: fail when any figure
// fails, else pass when the ring figures were measured, else not measured.
std::vector<MetreRow> per_metre_table(const SectionData& sections, const std::vector<DefectRow>& defects,
                                      double nominal_diameter_mm, const EngineeringLimits& limits, double bin_m);

// A line plot for both the page and the PDF.
struct EngineeringPlot {
  std::string id;  // HTML anchor
  std::string heading;
  std::vector<PlotSeries> series;
  PlotOptions options;
  std::string caption;
};
// Diameters (X, Y, mean, minimum bore, DN as a line), capacity loss (%, the limit as a line) and
// ovality (F1216, the limit as a line) along chainage, over the reliable rings.
std::vector<EngineeringPlot> engineering_plots(const SectionData& sections, double nominal_diameter_mm,
                                               const EngineeringLimits& limits);

// ---- cross-sections from rings/profiles.csv
struct RingProfile {
  long frame = -1;
  double chainage_m = NAN;
  std::vector<double> clock_deg, radius_mm;  // a ray per entry; radius NaN when invalid
  std::vector<unsigned char> rgb;            // 3 per ray (profiles.csv's red, green, blue)
};
struct CrossSection {
  std::string title;    // "defect 3: severe dimple, -25.00 mm at 1.320 m, 3:00"
  std::string purpose;  // "defect" or "reference"
  RingProfile ring;
  double nominal_radius_mm = 0;
  // Drawn radius R_nom + exaggeration (r - R_nom): 1 is true scale; more makes a few millimetres
  // of a large pipe visible (the page says the factor).
  double exaggeration = 1;
  double drawn_radius_mm(double r) const { return nominal_radius_mm + exaggeration * (r - nominal_radius_mm); }
  // Of the valid rays against the nominal circle: mean and largest |r - R_nom|, valid share.
  double mean_offset_mm = NAN, max_offset_mm = NAN, valid_pct = 0;
};

// The F3080 resampling: n angles at 360 k / n deg from the ring's rays (linear between the two
// rays either side; NaN when either is invalid or the ring has fewer than 3 valid rays).
std::vector<double> resample_ring(const RingProfile& ring, int n);
constexpr int kF3080Measurements = 1080;

struct ProfilesPass {
  std::vector<RingProfile> wanted;  // the asked frames found, in the asked order
  long rings = 0, f3080_rows = 0;
};
// One pass over <derived>/rings/profiles.csv: keeps the rays of `frames`; with f3080_csv not
// empty also writes there, per ring, kF3080Measurements rows `frame,chainage_m,index,clock_deg,
// radius_mm,deviation_from_nominal_mm,valid` (chainage from rings.csv). Rays below min_confidence
// are invalid. Returns wanted empty when profiles.csv is absent (and writes no CSV).
// on_ring, when given, sees every ring (with its chainage) as it is read.
ProfilesPass read_profiles(const std::string& derived_dir, const std::vector<long>& frames, double min_confidence,
                           double nominal_diameter_mm, const std::string& f3080_csv,
                           const std::function<void(const RingProfile&)>& on_ring = nullptr);

// ---- the unrolled true-colour sheets (colour_sheet.cpp): the rays' camera colour on a grid of
// kColourStepMm along chainage by 1 deg of clock, each cell the colour of the last ring in it,
// a column without a ring filled from its neighbour within two cells; PNG sheets of sheet_m with
// chainage along x and clock down y (12 at the top), the heat-map sheets' layout.
constexpr double kColourStepMm = 5;
class ColourSheets {
 public:
  ColourSheets(double from_m, double to_m);
  void add(const RingProfile& ring);
  bool has_colour() const { return coloured_ > 0; }  // a ray not grey 128 (an RGB camera)
  std::vector<HeatmapSheet> sheets(double sheet_m) const;

 private:
  double from_m_ = 0;
  long cols_ = 0;
  long coloured_ = 0;
  std::vector<unsigned char> rgb_, filled_;  // cols x 360
};

// The frames of the cross-sections: the ring nearest each major (severe, then moderate) defect's
// peak among `worst`, at most max_sections; and the reference ring (the reliable ring whose mean
// diameter is the median), -1 when there is no ovality data.
struct SectionPick {
  std::vector<long> defect_frames;
  std::vector<DefectRow> defects;  // the defect of each frame
  long reference_frame = -1;
};
SectionPick pick_sections(const SectionData& sections, const std::vector<DefectRow>& worst, int max_sections);
std::vector<CrossSection> cross_sections(const SectionPick& pick, const std::vector<RingProfile>& profiles,
                                         double nominal_diameter_mm, double exaggeration = 1);

// ---- the RGB still at each defect (defect_still.cpp)
struct DefectStill {
  int defect_id = 0;
  long frame = -1;
  std::string title;
  HeatmapSheet png;  // empty bytes when there is none
  std::string note;  // why there is none
  std::vector<cv::Point2d> outline_px;  // the extent's outline in the whole colour frame's pixels
};
// The outline of a defect's extent (clock start -> end at its near and far chainage, on the
// nominal wall) in the colour frame's pixels, from the ring's pipe frame (deploy/ring_frame.hpp:
// its centre, distance ahead, pitch, yaw and roll) and calib/stereo.yml's K3 D3 R3 T3; points
// behind the camera NaN.
std::vector<cv::Point2d> still_outline(const deploy::StereoCalib& calib, const deploy::RingFrame& ring,
                                       const DefectRow& defect, double nominal_diameter_mm);
// For each of `defects`: the colour frame (frames/rgb) of the ring nearest its peak, cropped
// around its outline (still_outline), the extent outlined, at most 320 px.
std::vector<DefectStill> defect_stills(const std::string& deployment_dir, const std::string& derived_dir,
                                       const SectionData& sections, const std::vector<DefectRow>& defects,
                                       double nominal_diameter_mm, int direction);

// <report.html> -> <report><suffix> beside it ("report_per_m.csv").
std::string sibling_path(const std::string& out_html, const std::string& suffix);
void write_per_metre_csv(const std::string& path, const std::vector<MetreRow>& rows, const EngineeringLimits& limits);

// The page's "Engineering" sections (engineering_html.cpp): the stated limits, the plots, the
// per-metre table, the cross-sections.
struct EngineeringView {
  EngineeringLimits limits;
  double bin_m = 1;
  bool f3080 = false;
  double exaggeration = 1;  // of the cross-sections
  std::string f3080_csv_name;  // shown on the page
  SectionData sections;
  std::vector<MetreRow> table;
  std::vector<EngineeringPlot> plots;
  std::vector<CrossSection> sections_at_defects;
  std::vector<CrossSection> reference;  // at most one
  std::vector<DefectStill> stills;          // one per listed defect
  std::vector<HeatmapSheet> colour_sheets;  // empty without colour
  std::string colour_note;                  // why there are none
};
std::string engineering_html(const EngineeringView& view, const ReportInputs& inputs);
// The limits as one sentence, for the page and the PDF.
std::string limits_text(const EngineeringLimits& limits, double bin_m);
// The caption of true-colour sheet i of n (the page's and the PDF's).
std::string colour_caption(size_t i, size_t n, const std::string& name);
// "true scale", or "deviation from the nominal circle drawn x5".
std::string scale_text(double exaggeration);
// An inline <svg> of a cross-section: the nominal circle dashed, the measured profile, clock labels.
std::string svg_cross_section(const CrossSection& section, int size_px);

}  // namespace pipescan::report
