#pragma once
// Constants and small pure functions used across modules (one definition each).
#include <cstdint>

namespace pipescan {

constexpr double kPi = 3.14159265358979323846;

// SplitMix64 finaliser: the project's counter-based randomness hashes (seed, item, purpose)
// through it, so results do not depend on how work is split over threads.
inline uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

}  // namespace pipescan
