#pragma once
// Small helpers shared by align-scans' sources (libcore/src/align/).
#include <cmath>
#include <limits>
#include <string>

#include "pipescan/map/defects.hpp"

namespace pipescan::align {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// v rounded to `dec` decimals (align.json's numbers).
inline double rounded(double v, int dec) {
  const double s = std::pow(10.0, dec);
  return std::round(v * s) / s;
}

// The clock position ("3:30") of any angle in degrees.
inline std::string oclock(double deg) { return map::oclock(std::fmod(std::fmod(deg, 360) + 360, 360)); }

}  // namespace pipescan::align
