#pragma once
// Synthetic scan pairs for the align-scans tests (unit and cli): a textured host wall with a
// bump, a liner with a thin spot, scans with known pose error and roll (map/synthetic.hpp).
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "pipescan/deploy/poses.hpp"
#include "pipescan/map/synthetic.hpp"
#include "test_support.hpp"

namespace pipescan::test::align_scans {
constexpr double kPi = 3.14159265358979323846;

// Seeded uniform value in [-1, 1] at an integer lattice point.
inline double lattice(long i, long j, unsigned seed) {
  uint64_t h = uint64_t(i) * 0x9E3779B97F4A7C15ull ^ (uint64_t(j) + 0x632BE59BD9B4E019ull) * 0xC2B2AE3D27D4EB4Full ^ seed;
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 29;
  return double(h % 2000001) / 1000000.0 - 1;
}
// Value noise on a 12 mm x 3 deg lattice, bilinear: a stand-in for the wall's roughness.
inline double value_noise(double z, double c, unsigned seed) {
  const double u = z * 1000 / 12, v = std::fmod(c + 360, 360) / 3;
  const long i = long(std::floor(u)), j = long(std::floor(v));
  const double fu = u - i, fv = v - j;
  auto L = [&](long a, long b) { return lattice(a, ((b % 120) + 120) % 120, seed); };
  return (1 - fu) * ((1 - fv) * L(i, j) + fv * L(i, j + 1)) + fu * ((1 - fv) * L(i + 1, j) + fv * L(i + 1, j + 1));
}
// A textured host wall (mm) at chainage z (m) and clock c (deg): ovality, a bump at 1.6 m and
// roughness; without texture only the ovality (a featureless pipe).
inline double host(double z, double c, bool texture = true) {
  const double t = c * kPi / 180;
  double r = 300 + 1.5 * std::cos(2 * (t - 0.4));
  if (texture) {
    r += 0.4 * value_noise(z, c, 7);
    const double dz = (z - 1.6) / 0.06, dc = (c - 120) / 15;
    if (std::abs(dz) < 1 && std::abs(dc) < 1) r -= 4 * 0.25 * (1 + std::cos(kPi * dz)) * (1 + std::cos(kPi * dc));
  }
  return r;
}
// Liner thickness: 3 mm with a 0.5 mm thin spot of 100 mm x ~20 deg (105 mm of arc) at 2.0 m, 6 o'clock.
inline double liner(double z, double c) {
  if (std::abs(z - 2.0) < 0.05 && std::abs(c - 180) < 10) return 0.5;
  return 3.0 + 0.3 * std::sin(2 * kPi * z / 0.5);
}

struct Pair {
  test::TempDir dir;
  std::string a, b, poses_a, poses_b;
};

// Grid rows bin each ray to the nearest step_mm/2 (map/grid.hpp): with every ring of a scan at
// one phase against the rows, the shift is known to step/2 only (1.25 mm here).
// Scan a: rings every 10 mm from 1.0 m; scan b: from first_b, its poses off by pose_error_m and
// its camera rolled by roll_deg (b sees at clock c what is at c + roll).
inline void make_scan(const std::string& dep, const std::string& poses, double first, double pose_error_m, double roll_deg,
               bool lined, bool texture, const std::string& pipe_id = "SYN-A", int direction = 1,
               double ahead_m = 0.3, bool cloud = false) {
  map::SyntheticRings s;
  s.pipe_id = pipe_id;
  s.stage = lined ? "post" : "pre";
  s.nominal_diameter_mm = 600;
  s.rays = 360;
  s.direction = direction;
  s.fps = 10;
  s.ahead_mm = ahead_m * 1000;
  s.write_cloud = cloud;
  for (int i = 0; i < 150; ++i) s.ring_chainage_m.push_back(first + direction * 0.01 * i);
  s.radius_mm = [=](double z, double c) {
    const double cc = c + roll_deg;
    return host(z, cc, texture) - (lined ? liner(z, cc) : 0.0);
  };
  // Measurement noise, different in every scan.
  const unsigned seed = unsigned(first * 1000);
  s.radius_noise_mm = [seed](long ring, int ray) { return 0.1 * lattice(ring, ray, seed); };
  map::write_synthetic_rings(dep, dep + "/derived/rings", s);
  std::vector<deploy::PoseSample> rows;
  for (size_t i = 0; i < s.ring_chainage_m.size(); ++i)
    rows.push_back({double(i) / s.fps, s.ring_chainage_m[i] - direction * ahead_m + pose_error_m, 0.001});
  deploy::write_poses_csv(poses, rows);
}

}  // namespace pipescan::test::align_scans
