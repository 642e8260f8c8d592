#pragma once
// align-scans (docs/align.md): two scans of one pipe in one frame, and their difference.
//   1. each scan's rings in chainage from its best pose source: <derived>/poses/pf.csv >
//      slam.csv > the wheel encoder (or a file given with --poses-a / --poses-b);
//   2. scan b's axial shift and roll against scan a by masked normalised cross-correlation of
//      the two high-passed radius-deviation grids (FFT), refused where the peak is flat or
//      ambiguous (a featureless pipe lets a registration slide anywhere);
//   3. a PCL ICP refinement of the shift and roll on the wall clouds, bounded by the
//      correlation's own uncertainty;
//   4. the difference radius(a) - radius(b) on a's grid (pre/post: the liner thickness),
//      statistics per metre, thin spots under the spec, defects of both scans matched.
// The stages are in align/stages.hpp, the registration core in align/correlate.hpp, the writers
// in align/outputs.hpp.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipescan/align/options.hpp"

namespace pipescan::align {

struct AlignResult {
  std::vector<std::string> outputs;  // every file written, for the sidecars
  std::vector<std::string> inputs;
  nlohmann::json summary;            // align.json's content
};
// Writes into out_dir: align.json, difference.csv, difference.exr, difference/sheet_NNN.png,
// per_metre.csv, along.csv, thin_spots.csv, defect_changes.csv, thumbs/, difference.ply,
// difference.vtk.
AlignResult run_align_scans(const std::string& deployment_a, const std::string& deployment_b, const std::string& out_dir,
                            const AlignOptions& options);

}  // namespace pipescan::align
