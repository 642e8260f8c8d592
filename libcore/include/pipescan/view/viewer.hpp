#pragma once
// `viewer`: one self-contained HTML page to inspect a deployment in a browser, offline
// (docs/viewer.md): the wall in 3-D (three.js, inlined), the unrolled heat map with a chainage
// cursor, the cross-section at the cursor, the RGB and IR frames nearest it, the defect list,
// the pose source and its 1-sigma, unmeasured areas; with a compare folder (align-scans) the
// second scan synced and the liner-thickness map. Its stages: view/view_data.hpp.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace pipescan::cli {
class OptionSet;
}

namespace pipescan::view {

struct ViewerOptions {
  int profile_rays = 360;          // cross-section and heat-map rays per ring (ring rays binned)
  double mesh_step_mm = 20;        // 3-D mesh section length along the pipe
  int mesh_columns = 72;           // 3-D mesh vertices around the pipe
  double still_spacing_m = 0.2;    // one frame pair embedded per this much chainage (0: every frame)
  int still_width_px = 320;        // embedded frames' width (height by aspect)
  int still_quality = 70;          // JPEG quality of the embedded frames
  double thickness_step_mm = 10;   // liner-thickness map rows (compare mode), resampled
  int thickness_columns = 180;     // liner-thickness map columns around the pipe
  double range_mm = 0;             // heat-map colour range +-; 0: the 99th percentile of |deviation|
  std::string three_js = "/usr/share/javascript/three/three.min.js";  // Debian's libjs-three
  std::string derived_dir;         // the deployment's derived outputs; "" = <deployment>/derived
  void register_options(cli::OptionSet& set);
};

struct ViewerResult {
  std::vector<std::string> inputs;
  nlohmann::json summary;  // sizes per part, per metre, the 100 m extrapolation
};

// Loads the deployment's derived outputs (and the compare folder when not empty), builds the
// page and writes it atomically to out_html. DataError (no page) for a derived folder without
// rings, a compare folder of another pipe, a missing three.js.
ViewerResult run_viewer(const std::string& deployment, const std::string& compare_dir, const std::string& out_html,
                        const ViewerOptions& options);

}  // namespace pipescan::view
