// align-scans benchmark helper (tests/bench/align_50m.sh): a synthetic pre/post pair of one pipe
// of the given length at the robot's rate (1000 rays x 30 fps x 0.2 m/s), textured wall (value
// noise, tests/support/align_scans_fixture.hpp), b lined; per scan truth/pose.csv and two pose
// files: enc.csv (an encoder's scale error: a +1.6 %, b -0.8 %, i.e. a 0.8 m off after 50 m as
// the thesis's Fig. 3.33) and pf.csv (truth + a smooth 10 mm error, a PF's).
//   gen_align_pair <out-dir> <length-m>   -> <out-dir>/a, <out-dir>/b
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "align_scans_fixture.hpp"
#include "pipescan/deploy/poses.hpp"
#include "pipescan/map/synthetic.hpp"

using namespace pipescan;
namespace fx = pipescan::test::align_scans;

namespace {
void scan(const std::string& dep, double first_camera_m, double length_m, bool lined, double scale_error, unsigned seed) {
  map::SyntheticRings s;
  s.pipe_id = "BENCH-600";
  s.stage = lined ? "post" : "pre";
  s.nominal_diameter_mm = 600;
  s.rays = 1000;
  s.fps = 30;
  s.start_chainage_m = first_camera_m;
  const long n = long(length_m / 0.2 * 30);
  for (long i = 0; i < n; ++i) s.ring_chainage_m.push_back(first_camera_m + 0.3 + 0.2 * double(i) / 30);
  s.radius_mm = [=](double z, double c) { return fx::host(z, c) - (lined ? fx::liner(z, c) : 0.0); };
  s.radius_noise_mm = [seed](long ring, int ray) { return 0.1 * fx::lattice(ring, ray, seed); };
  map::write_synthetic_rings(dep, dep + "/derived/rings", s);
  std::vector<deploy::PoseSample> truth, enc, pf;
  for (long i = 0; i < n; ++i) {
    const double t = double(i) / 30, z = first_camera_m + 0.2 * t;
    truth.push_back({t, z, 0});
    enc.push_back({t, first_camera_m + (1 + scale_error) * (z - first_camera_m), 0.017 * (z - first_camera_m)});
    pf.push_back({t, z + 0.01 * std::sin(2 * fx::kPi * z / 3 + seed), 0.01});
  }
  // truth/pose.csv in pipesim's column order (align-scans reads t_s and chainage_m).
  std::string text = "t_s,chainage_m,lateral_x_mm,lateral_y_mm,yaw_deg,pitch_deg,roll_deg,facing,travel_m,encoder_m,slip\n";
  char line[160];
  for (const auto& p : truth) {
    std::snprintf(line, sizeof line, "%.6f,%.6f,0,0,0,0,0,1,%.6f,0,0\n", p.t_s, p.chainage_m, p.chainage_m - first_camera_m);
    text += line;
  }
  std::filesystem::create_directories(dep + "/truth");
  std::ofstream(dep + "/truth/pose.csv") << text;
  deploy::write_poses_csv(dep + "/enc.csv", enc);
  deploy::write_poses_csv(dep + "/pf.csv", pf);
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: gen_align_pair <out-dir> <length-m>\n");
    return 2;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const std::string out = argv[1];
  const double len = std::stod(argv[2]);
  scan(out + "/a", 10.0, len, false, 0.016, 11);
  scan(out + "/b", 10.05, len, true, -0.008, 12);
  std::printf("pair of %.1f m in %.1f s\n", len, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}
