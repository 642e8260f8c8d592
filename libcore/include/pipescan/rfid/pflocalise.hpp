#pragma once
// The pflocalise tool: loads the measurement model, localises the deployment's reads with the
// particle filter and the encoder smoother (rfid/pf.hpp: localise_deployment), writes the pose
// files.
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "pipescan/rfid/pf.hpp"
#include "pipescan/rfid/signal_model.hpp"

namespace pipescan::rfid {

// A model from a folder argument, e.g. the simulator's oracle of a pipesim deployment
// (sim::load_oracle_model): the tool's main supplies it, so localisation does not depend on the
// simulator.
using FolderModelLoader = std::function<std::unique_ptr<SignalModel>(const std::string& dir)>;

// The model a pflocalise command line names: a model file (gptrain's), or a folder given to
// `folder_model` (none: a folder is refused). Throws DataError naming the file otherwise.
// With `tag_map_csv` (columns epc, chainage_m: truth/tags.csv, rfidslam's tags.csv, a survey), a
// gptrain model is moved onto those tag positions (GpModel::moved_onto_tags): a lab model then
// localises in a pipe whose tags sit elsewhere; channels of unlisted EPCs are dropped.
std::unique_ptr<SignalModel> load_signal_model(const std::string& path, const std::string& tag_map_csv = "",
                                               const FolderModelLoader& folder_model = {});

// A tag map file (deploy::read_tags_csv: hex EPCs upper-cased, duplicates refused, extra columns
// such as rfidslam's std_m ignored): EPC -> chainage (m). Throws DataError naming file and line.
std::map<std::string, double> read_tag_map(const std::string& csv_path);

struct PflocaliseRun {
  nlohmann::json summary;          // poses_out's sidecar
  std::string encoder_poses;       // the encoder-only track written ("": none)
  nlohmann::json encoder_summary;  // its sidecar
};

// model_path (see load_signal_model) -> poses_out (common pose file; smoothed with the encoder per
// opt.smooth when the deployment has odometry/encoder.csv) and, when the deployment has
// odometry/encoder.csv, the encoder-only poses (opt.encoder_out).
PflocaliseRun run_pflocalise(const std::string& deployment_dir, const std::string& model_path,
                             const std::string& poses_out, const PfOptions& opt,
                             const FolderModelLoader& folder_model = {});

}  // namespace pipescan::rfid
