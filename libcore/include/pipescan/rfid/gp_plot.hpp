#pragma once
// gptrain --plot: one PNG per channel, measured reads vs the fitted GP (mean +- 2 sigma), RSSI and phase.
#include <string>
#include <vector>

#include "pipescan/rfid/gp_model.hpp"

namespace pipescan::rfid {

void plot_gp_model(const GpModel& model, const std::vector<std::string>& deployments, const std::string& dir);

}  // namespace pipescan::rfid
