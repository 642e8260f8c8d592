#pragma once
// gptrain --plot: per channel, measured vs fitted. <dir>/<epc>_a<antenna>_rssi.png: the training
// reads, the GP mean and mean +- 2 predictive sigma against chainage; <dir>/<epc>_a<antenna>_phase.png
// (channels with a phase map): measured phase and the map's prediction at each read's carrier.
#include <string>
#include <vector>

#include "pipescan/rfid/gp_model.hpp"

namespace pipescan::rfid {

// Returns the number of PNG files written.
int plot_gp_model(const GpModel& model, const std::vector<std::string>& deployments, const std::string& dir);

}  // namespace pipescan::rfid
