#pragma once
// The viewer's stages (the tool: view/viewer.hpp; docs/viewer.md): each derived output read
// into the compact arrays the page embeds, the frames reduced, the compare folder checked and
// read, the page assembled. Every stage returns a struct; only run_viewer writes a file.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipescan/align/correlate.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/deploy/ring_frame.hpp"
#include "pipescan/view/viewer.hpp"

namespace pipescan::view {

// Deviation cells of the embedded profiles: 0.01 mm steps; kNoRay for an invalid ray.
constexpr int16_t kNoRay = INT16_MIN;
constexpr double kDeviationStepMm = 0.01;
// A deviation (mm) as a profile cell: kDeviationStepMm steps, clamped above kNoRay.
int16_t quantise(double mm);

// Per ring, sorted by chainage (rings/rings.csv): what the cursor shows.
struct RingTable {
  std::vector<long> frame;
  std::vector<double> t_s, chainage_m, fit_radius_mm, centre_x_mm, centre_y_mm, d_min_mm, d_max_mm, ovality_pct,
      ahead_mm, roll_deg, pitch_deg, yaw_deg;
  std::vector<double> chainage_std_m;  // raycast --poses' column, NaN without it
  bool has_std = false;
  size_t size() const { return frame.size(); }
  deploy::RingFrame frame_of(size_t ring, int direction) const {
    return {chainage_m[ring], centre_x_mm[ring], centre_y_mm[ring], ahead_mm[ring], pitch_deg[ring], yaw_deg[ring],
            roll_deg[ring], direction < 0 ? -1 : 1};
  }
};

// Each ring's rays binned to `rays` clock bins (the mean of the valid rays in a bin), as
// deviation from the ring's fit radius: rows in RingTable order.
struct Profiles {
  int rays = 0;
  std::vector<float> clock_deg;    // bin centres (the mean clock of the rays in each bin)
  std::vector<int16_t> deviation;  // rings x rays, kDeviationStepMm steps, kNoRay = unmeasured
};

// The wall for the 3-D pane: the heat-map grid (map::load_grid) averaged over sections of
// mesh_step_mm and mesh_columns sectors; NaN = no measured cell in the block.
struct Mesh {
  int rows = 0, columns = 0;
  std::vector<float> chainage_m;                // per row
  std::vector<float> radius_mm, deviation_mm;  // rows x columns
};

struct ScanData {
  deploy::DeploymentMeta meta;
  RingTable rings;
  Profiles profiles;
  Mesh mesh;
  double range_mm = 0;  // the colour range (+-)
  std::string pose_source;  // raycast's sidecar summary: pf, slam, encoder, a pose file ("" unknown)
  std::vector<std::string> files;
};

// Bins one ring's rays (radius NaN or confidence 0 = invalid) into `bins` clock sectors:
// the mean deviation from fit_radius_mm per sector, kNoRay where no valid ray fell.
std::vector<int16_t> bin_ring(const std::vector<double>& radius_mm, const std::vector<double>& confidence,
                              double fit_radius_mm, int bins);
// The mean clock of the rays of each bin (rays at 360 j / n).
std::vector<float> bin_clocks(int rays, int bins);

// rings/rings.csv and profiles.csv of <derived>/rings (DataError naming the missing file when
// there are none), sorted by chainage; the mesh from the same pass.
// with_mesh false: no 3-D mesh (the other scan of a pair is not drawn in 3-D).
ScanData load_scan(const std::string& deployment, const std::string& derived_dir, const ViewerOptions& options,
                   bool with_mesh = true);

// The colour range: the 99th percentile of |deviation| over the profiles (at least 1 mm).
double colour_range_mm(const Profiles& profiles);

// derived/poses/trajectory.csv (fuseposes) when present: thinned to at most max_rows rows.
struct Trajectory {
  std::vector<double> t_s, chainage_m, std_m;
  std::vector<uint8_t> source;            // index into source_names
  std::vector<std::string> source_names;  // "pf+slam", "encoder", ...
  std::string file;                       // "" when absent
};
Trajectory load_trajectory(const std::string& derived_dir, size_t max_rows = 20000);

// defects.json (its defects and unmeasured areas) or, without it, defects.csv's rows as
// objects; {"source": ""} when neither exists.
nlohmann::json load_defects(const std::string& derived_dir);

// The rings whose frames the page embeds: the first ring, then each ring at least spacing_m
// past the previous pick, plus the ring nearest each chainage of `must` (the defects' peaks);
// indices into the sorted RingTable, ascending. spacing_m 0 takes every ring.
std::vector<size_t> pick_still_rings(const RingTable& rings, double spacing_m, const std::vector<double>& must);

// One embedded frame pair (view/stills_imgcodecs.cpp): JPEG bytes reduced to width_px, and the
// laser ring's outline projected into each image (pixel pairs of the reduced image).
struct Still {
  long frame = 0;
  double chainage_m = 0;
  std::string ir_jpeg, rgb_jpeg;  // "" when the image is absent or unreadable
  int ir_w = 0, ir_h = 0, rgb_w = 0, rgb_h = 0;
  std::vector<float> ir_ring, rgb_ring;
};
struct Stills {
  std::vector<Still> stills;
  size_t frames_skipped = 0;  // frames whose IR and RGB images were both unusable
  bool have_calib = false;
};
Stills make_stills(const std::string& deployment, const ScanData& scan, const std::vector<size_t>& rings,
                   const ViewerOptions& options);

// The compare folder (align-scans): which scan this deployment is, the other one's rings and
// profiles moved into this scan's chainage, the liner-thickness map and the changes.
struct CompareData {
  bool present = false;
  bool this_is_a = true;
  double shift_mm = 0, roll_deg = 0;  // align.json's transform: b moves onto a
  double offset_m = 0;                // a's chainage to this scan's: 0 for a, -shift for b
  // align-scans' accepted per-window axial shifts when it applied them (align.json
  // windows.applied; no windows: the one shift above). shift_at_mm: b's total shift (mm) at a's
  // chainage, as align-scans interpolates it (align::ShiftField::axis_at).
  align::ShiftField windows;
  double shift_at_mm(double a_chainage_m) const { return windows.axis_at(a_chainage_m); }
  bool have_other = false;
  ScanData other;                     // its chainage and clock in this scan's frame
  int thickness_rows = 0, thickness_columns = 0;
  double thickness_chainage0_m = 0, thickness_step_mm = 0;  // in this scan's chainage
  std::vector<int16_t> thickness;     // rows x columns, kDeviationStepMm steps, kNoRay = not compared
  nlohmann::json summary = nlohmann::json::object();  // spec, thin spots, defect changes, transform
  std::vector<std::string> files;
};
// Checked before anything heavy is read: a folder of another pipe, or of two other scans, fails first.
CompareData load_compare(const std::string& compare_dir, const std::string& deployment,
                         const deploy::DeploymentMeta& meta, const ViewerOptions& options);

// The page: sizes of its parts (bytes of embedded text) beside the HTML.
struct Page {
  std::string html;
  nlohmann::json sizes = nlohmann::json::object();
};
// three_js: the library's text (with its licence comment); assets are embedded at build time.
Page build_page(const ScanData& scan, const Trajectory& trajectory, const nlohmann::json& defects, const Stills& stills,
                const CompareData& compare, const std::string& three_js);

// Debian's three.js (libjs-three): its text with the licence comment first; DataError naming
// the path and the package when absent.
std::string read_three_js(const std::string& path);

}  // namespace pipescan::view
