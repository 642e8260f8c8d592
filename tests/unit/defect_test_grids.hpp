#pragma once
// Synthetic defect grids shared by the defect unit tests (test_defects.cpp, test_defects_weak.cpp):
// a round measured grid with seeded white noise, its deviation, and pipesim's cosine bump.
#include <cmath>
#include <random>

#include "pipescan/map/grid.hpp"

namespace pipescan::test_grids {

using map::Grid;

constexpr double kR = 222.5;  // the lab pipe: 445 mm

// A round, measured grid: radius kR + white noise (seeded; 0.05 mm by default, a good ring's
// per-ray noise), confidence 0.9.
inline Grid make_grid(int rows, int rays = 1000, double step_mm = 5, double noise_mm = 0.05, unsigned seed = 1) {
  Grid g;
  g.chainage0_m = 1.0;
  g.step_mm = step_mm;
  g.rays = rays;
  g.nominal_radius_mm = kR;
  g.reference_radius_mm = kR;
  g.radius_mm = cv::Mat1f(rows, rays);
  g.deviation_mm = cv::Mat1f(rows, rays);
  g.confidence = cv::Mat1f(rows, rays, 0.9f);
  g.rgb = cv::Mat3b(rows, rays, cv::Vec3b(128, 128, 128));
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, noise_mm);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < rays; ++c) g.radius_mm(r, c) = float(kR + (noise_mm > 0 ? n(rng) : 0.0));
  return g;
}

inline void update_deviation(Grid& g) {
  for (int r = 0; r < g.rows(); ++r)
    for (int c = 0; c < g.rays; ++c) g.deviation_mm(r, c) = g.radius_mm(r, c) - float(g.reference_radius_mm);
}

inline double wrap180(double d) { return std::remainder(d, 360.0); }

// The simulator's cosine profile (libcore/src/sim/scene_surface.cpp): 0.5 (1 + cos pi x) * 0.5
// (1 + cos pi y) over a footprint of length_mm along the pipe by width_mm of arc.
inline double cosine_at(const Grid& g, int r, int c, double ch_m, double clock, double len, double wid) {
  const double x = (g.chainage_m(r) - ch_m) * 1000 / (len / 2);
  const double y = wrap180(g.clock_deg(c) - clock) * M_PI / 180 * g.nominal_radius_mm / (wid / 2);
  if (std::abs(x) >= 1 || std::abs(y) >= 1) return 0;
  return 0.25 * (1 + std::cos(M_PI * x)) * (1 + std::cos(M_PI * y));
}

inline void add_cosine(Grid& g, double ch_m, double clock, double len, double wid, double dev_mm) {
  for (int r = 0; r < g.rows(); ++r)
    for (int c = 0; c < g.rays; ++c) g.radius_mm(r, c) += float(dev_mm * cosine_at(g, r, c, ch_m, clock, len, wid));
  update_deviation(g);
}

}  // namespace pipescan::test_grids
