#pragma once
// align-scans' outputs (docs/align.md#outputs) from the stages' results (align/stages.hpp): each
// writer writes its files atomically and returns their paths.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipescan/align/stages.hpp"

namespace pipescan::align {

std::string write_per_metre_csv(const std::string& out_dir, const Statistics& statistics);
std::string write_along_csv(const std::string& out_dir, const Statistics& statistics);
std::string write_thin_spots_csv(const std::string& out_dir, const std::vector<ThinSpot>& spots);
// thumbs/change_NNN.png (the folder emptied first), then defect_changes.csv.
std::vector<std::string> write_defect_changes(const std::string& out_dir, const AlignStages& stages,
                                              const AlignOptions& options);
// difference.csv, .exr, difference/sheet_NNN.png, .ply, .vtk (as the --no-* options leave them).
struct MapOutputs {
  std::vector<std::string> outputs, sheets;
};
MapOutputs write_difference_maps(const std::string& out_dir, const AlignStages& stages, const AlignOptions& options);

// align.json's content (the sheets named relative to out_dir).
nlohmann::json align_summary(const AlignStages& stages, const MapOutputs& maps, const std::string& out_dir,
                             const AlignOptions& options);

}  // namespace pipescan::align
