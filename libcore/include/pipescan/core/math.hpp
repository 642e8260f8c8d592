#pragma once
// Constants and small pure functions used across modules (one definition each).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace pipescan {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2 * kPi;
constexpr double kLog2Pi = 1.8378770664093454836;  // log(2 pi)
constexpr double kDeg = kPi / 180.0;  // radians per degree
constexpr double kSpeedOfLight_mps = 299792458.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// An angle in rad wrapped to [-pi, pi].
inline double wrap_pi(double a) { return std::remainder(a, 2 * kPi); }

// The upper median (the element at size/2 once sorted); 0 for an empty vector.
inline double median_upper(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// SplitMix64 finaliser: the project's counter-based randomness hashes (seed, item, purpose)
// through it, so results do not depend on how work is split over threads.
inline uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

}  // namespace pipescan
