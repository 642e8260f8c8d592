// align-scans on synthetic ring profiles (map/synthetic.hpp): exact walls, known shift, roll and
// liner thickness; the guard on a featureless pipe; refused inputs.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <nlohmann/json.hpp>

#include "pipescan/align/align.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/deploy/poses.hpp"
#include "pipescan/map/synthetic.hpp"
#include "test_support.hpp"

using namespace pipescan;

namespace {
constexpr double kPi = 3.14159265358979323846;

// Seeded uniform value in [-1, 1] at an integer lattice point.
double lattice(long i, long j, unsigned seed) {
  uint64_t h = uint64_t(i) * 0x9E3779B97F4A7C15ull ^ (uint64_t(j) + 0x632BE59BD9B4E019ull) * 0xC2B2AE3D27D4EB4Full ^ seed;
  h ^= h >> 31;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 29;
  return double(h % 2000001) / 1000000.0 - 1;
}
// Value noise on a 12 mm x 3 deg lattice, bilinear: a stand-in for the wall's roughness.
double value_noise(double z, double c, unsigned seed) {
  const double u = z * 1000 / 12, v = std::fmod(c + 360, 360) / 3;
  const long i = long(std::floor(u)), j = long(std::floor(v));
  const double fu = u - i, fv = v - j;
  auto L = [&](long a, long b) { return lattice(a, ((b % 120) + 120) % 120, seed); };
  return (1 - fu) * ((1 - fv) * L(i, j) + fv * L(i, j + 1)) + fu * ((1 - fv) * L(i + 1, j) + fv * L(i + 1, j + 1));
}
// A textured host wall (mm) at chainage z (m) and clock c (deg): ovality, a bump at 1.6 m and
// roughness; without texture only the ovality (a featureless pipe).
double host(double z, double c, bool texture = true) {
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
double liner(double z, double c) {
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
void make_scan(const std::string& dep, const std::string& poses, double first, double pose_error_m, double roll_deg,
               bool lined, bool texture, const std::string& pipe_id = "SYN-A", int direction = 1) {
  map::SyntheticRings s;
  s.pipe_id = pipe_id;
  s.stage = lined ? "post" : "pre";
  s.nominal_diameter_mm = 600;
  s.rays = 360;
  s.direction = direction;
  s.fps = 10;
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
    rows.push_back({double(i) / s.fps, s.ring_chainage_m[i] - direction * 0.3 + pose_error_m, 0.001});
  deploy::write_poses_csv(poses, rows);
}

nlohmann::json read_json(const std::string& p) {
  std::ifstream f(p);
  return nlohmann::json::parse(f);
}

align::AlignOptions base_options(const Pair& p) {
  align::AlignOptions o;
  o.poses_a = p.poses_a;
  o.poses_b = p.poses_b;
  o.no_png = o.no_exr = o.no_ply = o.no_vtk = true;
  return o;
}
}  // namespace

TEST(Align, RecoversShiftRollAndLinerThickness) {
  Pair p;
  p.a = p.dir.file("a");
  p.b = p.dir.file("b");
  p.poses_a = p.dir.file("pa.csv");
  p.poses_b = p.dir.file("pb.csv");
  make_scan(p.a, p.poses_a, 1.0, 0, 0, false, true);
  make_scan(p.b, p.poses_b, 1.053, 0.037, 2.0, true, true);
  align::AlignOptions o = base_options(p);
  const std::string out = p.dir.file("out");
  align::run_align(p.a, p.b, out, o);
  const nlohmann::json j = read_json(out + "/align.json");
  // b's poses read 37 mm too far: it must move back by 37 mm; its clock by +2 deg.
  EXPECT_NEAR(j["transform"]["axial_shift_mm"].get<double>(), -37.0, 1.3) << j["correlation"].dump();
  EXPECT_NEAR(j["transform"]["roll_deg"].get<double>(), 2.0, 0.2);
  EXPECT_EQ(j["correlation"]["verdict"], "sharp");
  EXPECT_GT(j["correlation"]["peak"].get<double>(), 0.7);
  EXPECT_EQ(j["a"]["pose_source"], "file");
  EXPECT_NEAR(j["difference"]["median_mm"].get<double>(), 3.0, 0.15);
  // One thin spot at 2.0 m, 6 o'clock, about 100 mm x 105 mm, minimum ~0.5 mm.
  ASSERT_EQ(j["thin_spots"].size(), 1u) << j["thin_spots"].dump();
  const auto& s = j["thin_spots"][0];
  EXPECT_NEAR(s["centre_chainage_m"].get<double>(), 2.0, 0.01);
  EXPECT_NEAR(s["centre_clock_deg"].get<double>(), 180, 3);
  EXPECT_NEAR(s["length_mm"].get<double>(), 100, 15);
  EXPECT_LT(s["min_mm"].get<double>(), 1.0);
  EXPECT_FALSE(j["spec"]["pass"].get<bool>());
  // The bump is in both scans: matched, unchanged.
  bool bump = false;
  for (const auto& c : j["defect_changes"])
    if (std::abs(c["centre_chainage_m"].get<double>() - 1.6) < 0.03 && c["status"] == "unchanged") bump = true;
  EXPECT_TRUE(bump) << j["defect_changes"].dump();
  EXPECT_TRUE(test::read_file(out + "/per_metre.csv").find("from_m,to_m,cells") == 0);
}

TEST(Align, OppositeDirectionsAlign) {
  Pair p;
  p.a = p.dir.file("a");
  p.b = p.dir.file("b");
  p.poses_a = p.dir.file("pa.csv");
  p.poses_b = p.dir.file("pb.csv");
  make_scan(p.a, p.poses_a, 1.0, 0, 0, false, true);
  make_scan(p.b, p.poses_b, 2.52, -0.021, 0, true, true, "SYN-A", -1);
  align::AlignOptions o = base_options(p);
  const std::string out = p.dir.file("out");
  align::run_align(p.a, p.b, out, o);
  const nlohmann::json j = read_json(out + "/align.json");
  EXPECT_NEAR(j["transform"]["axial_shift_mm"].get<double>(), 21.0, 1.3) << j["correlation"].dump();
  EXPECT_NEAR(j["transform"]["roll_deg"].get<double>(), 0.0, 0.2);
  EXPECT_NEAR(j["difference"]["median_mm"].get<double>(), 3.0, 0.15);
}

TEST(Align, FeaturelessPipeIsNotSlid) {
  Pair p;
  p.a = p.dir.file("a");
  p.b = p.dir.file("b");
  p.poses_a = p.dir.file("pa.csv");
  p.poses_b = p.dir.file("pb.csv");
  make_scan(p.a, p.poses_a, 1.0, 0, 0, false, false);
  make_scan(p.b, p.poses_b, 1.05, 0.04, 0, false, false);
  align::AlignOptions o = base_options(p);
  const std::string out = p.dir.file("out");
  align::run_align(p.a, p.b, out, o);
  const nlohmann::json j = read_json(out + "/align.json");
  EXPECT_FALSE(j["transform"]["axial_refined"].get<bool>()) << j["correlation"].dump();
  EXPECT_EQ(j["transform"]["axial_shift_mm"].get<double>(), 0.0);
  EXPECT_NE(j["correlation"]["verdict"].get<std::string>().find("flat"), std::string::npos);
}

TEST(Align, RefusesOtherPipeAndDisjointRanges) {
  Pair p;
  p.a = p.dir.file("a");
  p.b = p.dir.file("b");
  p.poses_a = p.dir.file("pa.csv");
  p.poses_b = p.dir.file("pb.csv");
  make_scan(p.a, p.poses_a, 1.0, 0, 0, false, true);
  make_scan(p.b, p.poses_b, 1.05, 0, 0, true, true, "SYN-OTHER");
  align::AlignOptions o = base_options(p);
  try {
    align::run_align(p.a, p.b, p.dir.file("out"), o);
    FAIL() << "different pipe_id accepted";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("--force"), std::string::npos) << e.what();
  }
  o.force = true;
  EXPECT_NO_THROW(align::run_align(p.a, p.b, p.dir.file("out"), o));

  Pair q;
  q.a = q.dir.file("a");
  q.b = q.dir.file("b");
  q.poses_a = q.dir.file("pa.csv");
  q.poses_b = q.dir.file("pb.csv");
  make_scan(q.a, q.poses_a, 1.0, 0, 0, false, true);
  make_scan(q.b, q.poses_b, 5.0, 0, 0, true, true);
  try {
    align::run_align(q.a, q.b, q.dir.file("out"), base_options(q));
    FAIL() << "disjoint ranges accepted";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("disjoint"), std::string::npos) << e.what();
  }
}
