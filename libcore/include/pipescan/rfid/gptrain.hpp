#pragma once
// The gptrain tool: trains the measurement model (rfid/gp_model.hpp: train_gp_model) on the
// training runs, saves it, plots the fits on request and logs the per-channel table.
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipescan/rfid/gp_model.hpp"

namespace pipescan::rfid {

// Trains, evaluates opt.holdout, saves the model atomically to model_out, writes the charts
// (opt.plot_dir) and logs the per-channel table (info: not with -q). Returns the summary for the sidecar (without
// the per-channel fits, which the model file holds).
nlohmann::json run_gptrain(const std::vector<std::string>& deployments, const std::string& model_out,
                           const GpTrainOptions& opt);

}  // namespace pipescan::rfid
