#pragma once
// The renderer's randomness (docs/rendering.md): counter-based hashes, so that a value
// depends only on (seed, stream, index) and never on the thread split; Gaussian variates by
// table; the laser's speckle field. Private to libcore/src/sim.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "pipescan/core/math.hpp"

namespace pipescan::sim::detail {

constexpr double kSpeckleCellMm = 0.5;  // speckle grain on the wall, ~ one pixel footprint (docs/rendering.md)

// Counter-based randomness: a value depends only on (seed, stream, index).
inline uint64_t hash3(uint64_t seed, uint64_t a, uint64_t b) {
  return splitmix64(splitmix64(splitmix64(seed) ^ a) ^ (b * 0xD1B54A32D192ED03ull));
}
// Per image: key = stream_key(seed, stream) once, then one mix per pixel.
inline uint64_t stream_key(uint64_t seed, uint64_t stream) { return splitmix64(splitmix64(seed) ^ stream); }
inline uint64_t pixel_hash(uint64_t key, uint64_t idx) { return splitmix64(key ^ (idx * 0xD1B54A32D192ED03ull)); }
enum Stream : uint64_t { kStreamLeft = 1, kStreamRight = 2, kStreamRgb = 3, kStreamSpeckle = 0x5bec };

// Standard normal quantiles at 2^16 equiprobable midpoints: one table lookup per Gaussian
// variate (tails reach 4.3 sigma), far cheaper than Box-Muller for ~3M pixels a frame.
const std::vector<float>& normal_table();

// The speckle multiplier of a wall cell: mean 1, relative std `rel_std`, a gamma variate by
// the Wilson-Hilferty cube of a normal. Keyed by the wall cell, so both IR cameras see the
// same grains (one objective speckle field per frame).
class Speckle {
 public:
  Speckle(uint64_t seed, double rel_std, double rmin)
      : key_(splitmix64(seed ^ kStreamSpeckle)), on_(rel_std > 0),
        cells_around_(std::max<int64_t>(1, int64_t(std::llround(2 * kPi * rmin / kSpeckleCellMm)))),
        table_(normal_table()) {
    const double k = on_ ? 1.0 / (rel_std * rel_std) : 1.0;  // gamma shape
    a_ = 1 - 1 / (9 * k);
    b_ = 1 / (3 * std::sqrt(k));
  }
  // Multiplier at wall position z (mm) and clock angle theta (rad, any turn).
  double at(double z_mm, double theta_rad) const {
    if (!on_) return 1;
    const int64_t iz = int64_t(std::floor(z_mm / kSpeckleCellMm));
    int64_t it = int64_t(std::floor(theta_rad / (2 * kPi) * double(cells_around_)));
    it = ((it % cells_around_) + cells_around_) % cells_around_;
    const double z = table_[hash3(key_, uint64_t(iz), uint64_t(it)) >> 48];
    const double c = std::max(0.0, a_ + b_ * z);
    return c * c * c;
  }

 private:
  uint64_t key_;
  bool on_;
  int64_t cells_around_;
  const std::vector<float>& table_;
  double a_ = 1, b_ = 0;
};

}  // namespace pipescan::sim::detail
