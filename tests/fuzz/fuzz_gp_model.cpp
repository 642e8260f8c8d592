// gptrain's model file (rfid/gp_model.cpp, what pflocalise and rfidslam load).
#include <cmath>

#include "pipescan/rfid/gp_model.hpp"
#include "support.hpp"

using namespace pipescan;

namespace {
volatile double g_sink;
}

PIPESCAN_FUZZ_TARGET(gp_model, nullptr, nullptr) {
  const std::string path = fuzz::write_input("model.json", data, size);
  fuzz::expect_clean([&] {
    const rfid::GpModel m = rfid::GpModel::load(path);
    // What the particle filter asks of a loaded model: predictions across and beyond each support.
    for (int c = 0; c < m.channel_count(); ++c) {
      const auto [lo, hi] = m.support_m(c);
      for (double f : {-0.25, 0.0, 0.5, 1.0, 1.25}) {
        const double x = lo + f * (hi - lo);
        if (std::isfinite(x)) g_sink = m.predict(c, x, 915250).rssi_mean_dbm;
      }
    }
  });
}
