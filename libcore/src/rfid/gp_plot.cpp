#include "pipescan/rfid/gp_plot.hpp"

#include "pipescan/core/error.hpp"

namespace pipescan::rfid {

void plot_gp_model(const GpModel&, const std::vector<std::string>&, const std::string& dir) {
  throw DataError(dir, "--plot is not implemented yet");
}

}  // namespace pipescan::rfid
