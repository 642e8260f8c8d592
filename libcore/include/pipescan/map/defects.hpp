#pragma once
// The `defects` tool (docs/defects.md): the grid (map::load_grid), the defects on it
// (map/defect_detection.hpp), ovality per ring and per metre (map/ovality.hpp), and their files.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipescan/map/defect_detection.hpp"
#include "pipescan/map/defect_pose.hpp"
#include "pipescan/map/grid.hpp"
#include "pipescan/map/ovality.hpp"

namespace pipescan::cli {
class OptionSet;
}

namespace pipescan::map {

// defects.csv (one row per defect) and defects.json (defects, unmeasured areas, threshold, sigma).
// With `poses` (rings.csv had pose columns): chainage_std_m and encoder_chainage_m per defect,
// appended after the other columns, each only when rings.csv had it.
void write_defects_csv(const std::string& path, const DefectResult& result, const DefectPoses* poses = nullptr);
nlohmann::json defects_json(const Grid& grid, const DefectOptions& options, const DefectResult& result,
                            const DefectPoses* poses = nullptr);

struct DefectsToolOptions {
  GridOptions grid = fine_grid();  // 2.5 mm rows: the grid bins each ray to its nearest row, so
                                   // half a row is a chainage error on every flank

  DefectOptions defects;
  OvalityOptions ovality;  // min_confidence follows defects.min_confidence
  void register_options(cli::OptionSet& set);
  static GridOptions fine_grid() {
    GridOptions g;
    g.step_mm = 2.5;
    return g;
  }
};
struct DefectsToolResult {
  std::vector<std::string> outputs;  // every file written, for the sidecars
  nlohmann::json summary;
};
// Writes <out_dir>/defects.csv, defects.json, ovality.csv, ovality_per_m.csv, each atomically
// (defects.json last: the pipeline's target). Throws DataError for unusable input.
DefectsToolResult run_defects(const std::string& deployment, const std::string& rings_dir, const std::string& out_dir,
                              const DefectsToolOptions& options);

}  // namespace pipescan::map
