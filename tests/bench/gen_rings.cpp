// heatmap benchmark helper (tests/bench/pipeline_heatmap.sh), two modes:
//   gen_rings <out-dir> <length-m>   synthetic raycast output for a pipe of that length, at
//       the robot's rate (1000 rays x 30 fps x 0.2 m/s): 445 mm pipe, 0.75 mm ovality, 0.1 mm
//       noise, 0.5 deg ring tilt, a 10 mm plate every 5 m, 0.5 % invalid rays; <out-dir> is the
//       deployment (deployment.yml) and <out-dir>/derived/rings the rings folder.
//   gen_rings --parse <rings-dir>    the baseline: parse profiles.csv with the same strict
//       reader and the same cells as map::load_grid, and nothing else.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <string>

#include "pipescan/io/csv.hpp"
#include "pipescan/map/synthetic.hpp"

using namespace pipescan;

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: gen_rings <out-dir> <length-m> | gen_rings --parse <rings-dir>\n");
    return 2;
  }
  const auto t0 = std::chrono::steady_clock::now();
  if (std::string(argv[1]) == "--parse") {
    io::CsvReader p(std::string(argv[2]) + "/profiles.csv",
                    {"frame", "ray", "clock_deg", "radius_mm", "deviation_mm", "confidence", "axial_mm", "red", "green", "blue"});
    double sum = 0;
    long rows = 0;
    while (p.next()) {
      sum += double(p.integer(0) + p.integer(1)) + p.number(2) + p.number(5);
      if (!p.empty_cell(3)) sum += p.number(3) + p.number(4) + p.number(6);
      sum += double(p.integer(7) + p.integer(8) + p.integer(9));
      ++rows;
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("parsed %ld rows in %.2f s (checksum %.0f)\n", rows, s, sum);
    return 0;
  }
  const std::string out = argv[1];
  map::SyntheticRings spec;
  spec.pipe_id = "BENCH-445";
  spec.stage = "survey";
  spec.length_m = std::stod(argv[2]);
  spec.start_chainage_m = 10;
  spec.rays = 1000;
  spec.fps = 30;
  spec.speed_mps = 0.2;
  constexpr double kDeg = 3.14159265358979323846 / 180;
  spec.radius_mm = [](double ch, double clock) {
    double r = 222.5 + 0.375 * std::cos(2 * (clock - 80) * kDeg);
    const double c = std::fmod(ch, 5.0);
    if (c > 2.45 && c < 2.55 && std::abs(std::remainder(clock - 135, 360.0)) < 10) r -= 10;
    return r;
  };
  spec.axial_mm = [&](long, double clock) { return 222.5 * std::tan(0.5 * kDeg) * std::cos((clock - 30) * kDeg); };
  spec.valid = [](long ring, int ray) { return (uint32_t(ring * 2654435761u) ^ uint32_t(ray * 40503u)) % 200 != 0; };
  spec.confidence = [](long ring, int ray) { return 0.7 + 0.3 * double((ring * 31 + ray * 17) % 100) / 100; };
  spec.rgb = [](double ch, double clock, unsigned char c[3]) {
    c[0] = (unsigned char)(120 + 40 * std::sin(ch * 7)), c[1] = (unsigned char)(110 + 30 * std::cos(clock * kDeg)),
    c[2] = 100;
  };
  // ~N(0, 0.1 mm) from a hash of (ring, ray): deterministic, no generator state, cheap.
  spec.radius_noise_mm = [](long ring, int ray) {
    uint64_t x = uint64_t(ring) * 0x9E3779B97F4A7C15ull + uint64_t(ray) * 0xBF58476D1CE4E5B9ull;
    double sum = 0;
    for (int k = 0; k < 4; ++k) {
      x ^= x >> 31;
      x *= 0x94D049BB133111EBull;
      x ^= x >> 29;
      sum += double(x >> 11) / 9007199254740992.0;
    }
    return 0.1 * (sum - 2) * std::sqrt(3.0);  // 4 uniforms: variance 1/3, scaled to sigma 0.1
  };
  const long n = map::write_synthetic_rings(out, out + "/derived/rings", spec);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("%ld rings x %d rays over %.1f m in %.1f s\n", n, spec.rays, spec.length_m, s);
  return 0;
}
