#pragma once
// The rfidslam tool: reads the deployment and the lab model, solves (rfid/slam.hpp), writes the
// poses, the tag map, the matches chart and on request the matches CSV and the hand-over model.
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipescan/rfid/signal_model.hpp"
#include "pipescan/rfid/slam.hpp"

namespace pipescan::rfid {

struct RfidSlamRun {
  nlohmann::json summary;            // for the sidecars
  std::vector<std::string> inputs;   // deployment, lab model, the tag prior file when one was read
  std::vector<std::string> outputs;  // every file written: poses, tags, [chart], [hand-over model]
};

// Writes poses_out (deploy::write_poses_csv at the keyframes), tags_out (epc,chainage_m,std_m),
// the matches chart (opt.plot), opt.matches_csv and opt.handover_model when set.
RfidSlamRun run_rfidslam(const std::string& deployment, const std::string& lab_model, const std::string& poses_out,
                         const std::string& tags_out, const SlamOptions& opt);

// Loads <lab-model>: a lab deployment folder (LabSignalModel) or a model file.
std::unique_ptr<SignalModel> load_lab_model(const std::string& path);

// The hand-over to known terrain: a gptrain model file (lab) with each channel's chainages moved by
// (map chainage - the model's tag chainage) of its EPC; channels of EPCs not in the map are left
// out. pflocalise localises with it on later runs of the pipe, whose `pipe_id` (the mapped
// deployment's) the model file names. Returns the channel count kept.
size_t write_handover_model(const std::string& lab_model_file, const std::vector<SlamTag>& map, const std::string& out,
                            const std::string& pipe_id);

// Reads epc,chainage_m[,std_m] (rfid/tags.csv or rfidslam's tags output); std_m 0 -> `default_std_m`.
std::vector<SlamTagPrior> read_tag_priors(const std::string& path, double default_std_m);

}  // namespace pipescan::rfid
