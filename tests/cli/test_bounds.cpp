// Bounds and plausibility through the executables (docs/layout.md#limits): deeply nested YAML,
// a calibrated size of 10^9 pixels, a read at 1e308 s, an encoder that jumps or stops early, a
// wrong calibration's pipe size, non-integer frames in points.ply. Each ends in exit 1 with the
// file (and line) named, quickly, and leaves no output.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/ply.hpp"
#include "pipescan/map/synthetic.hpp"
#include "pipescan/sim/render.hpp"
#include "test_support.hpp"

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

std::string last_line(const std::string& s) {
  std::string t = s;
  while (!t.empty() && t.back() == '\n') t.pop_back();
  auto p = t.rfind('\n');
  return p == std::string::npos ? t : t.substr(p + 1);
}

std::string repeat(const std::string& s, size_t n) {
  std::string out;
  for (size_t i = 0; i < n; ++i) out += s;
  return out;
}

void write_meta(const std::string& dir, double nominal_mm = 445) {
  deploy::DeploymentMeta m;
  m.pipe_id = "B-1";
  m.stage = "pre";
  m.date = "2026-11-03";
  m.nominal_diameter_mm = nominal_mm;
  deploy::write_deployment_yml(dir + "/deployment.yml", m);
}

// A raycast input: deployment.yml, frames.csv (frames 0..n-1 every 0.1 s), an encoder over
// 0..encoder_end_s at 0.2 m/s, and points.ply with a circular ring of radius_mm 300 mm ahead of
// the camera for each frame (`frame_of` maps the index to the PLY's frame value).
std::string make_raycast_run(const std::string& dir, double radius_mm, int n = 12, double encoder_end_s = 2.0,
                             double (*frame_of)(int) = nullptr) {
  write_meta(dir);
  std::string fc = "frame,t_s\n", enc = "t_s,distance_m\n";
  for (int f = 0; f < n; ++f) fc += std::to_string(f) + "," + std::to_string(0.1 * f) + "\n";
  for (int k = 0; 0.05 * k <= encoder_end_s + 1e-9; ++k) enc += std::to_string(0.05 * k) + "," + std::to_string(0.01 * k) + "\n";
  test::write_file(dir + "/frames/frames.csv", fc);
  test::write_file(dir + "/odometry/encoder.csv", enc);
  for (const char* cam : {"left", "right"}) fs::create_directories(dir + "/frames/" + cam);
  const std::string ply = dir + "/derived/points.ply";
  fs::create_directories(dir + "/derived");
  io::PlyStreamWriter w(ply, true, {"frame", "confidence"});
  const unsigned char grey[3] = {128, 128, 128};
  for (int f = 0; f < n; ++f)
    for (int i = 0; i < 720; ++i) {
      const double a = 2 * M_PI * (i + 0.5) / 720;
      const float s[2] = {float(frame_of ? frame_of(f) : f), 0.9f};
      w.add(float(radius_mm * std::cos(a) + 2), float(radius_mm * std::sin(a) - 1), 300.f, grey, s);
    }
  w.finish();
  return ply;
}

}  // namespace

// ---------- item 4: nesting depth ----------

TEST(BoundsCli, DeeplyNestedYamlIsAnErrorNotACrash) {
  test::TempDir d;
  const std::string dep = d.file("dep");
  make_raycast_run(dep, 222.5);
  const std::string meta = dep + "/deployment.yml";
  std::string text = test::read_file(meta);
  test::write_file(meta, text + "extra: " + repeat("[", 50000) + "\n");  // the 100 KB file of the issue
  const long line = long(std::count(text.begin(), text.end(), '\n')) + 1;
  const std::string msg = meta + ":" + std::to_string(line) + ": at most 64 levels of nesting";
  for (const std::string& run : {std::string("checkdeploy ") + q(dep),
                                 "raycast " + q(dep) + " " + q(dep + "/derived/points.ply") + " " + q(d.file("rings"))}) {
    const std::string tool = run.substr(0, run.find(' '));
    auto r = test::run_tool(tool, run.substr(run.find(' ') + 1));
    EXPECT_EQ(r.exit_code, 1) << tool << ": " << r.err;  // was 139 (SIGSEGV)
    EXPECT_NE(last_line(r.err).find(msg), std::string::npos) << tool << ": " << r.err;
  }
  EXPECT_FALSE(fs::exists(d.file("rings/rings.csv")));
  // A scene for pipesim, and a model for pflocalise: the same limit.
  test::write_file(d.file("scene.yml"), "%YAML:1.0\ndeployment: " + repeat("{a: ", 20000) + "\n");
  auto s = test::run_tool("pipesim", q(d.file("scene.yml")) + " " + q(d.file("sim")));
  EXPECT_EQ(s.exit_code, 1) << s.err;
  EXPECT_NE(last_line(s.err).find(d.file("scene.yml") + ":2: at most 64 levels of nesting"), std::string::npos) << s.err;
  deploy::write_reads_csv(dep + "/rfid/reads.csv", {{0.5, "E2", 1, -60, 1, std::nan("")}}, false);
  test::write_file(d.file("model.json"), repeat("[", 200000) + repeat("]", 200000));
  auto p = test::run_tool("pflocalise", q(dep) + " " + q(d.file("model.json")) + " " + q(d.file("pf.csv")));
  EXPECT_EQ(p.exit_code, 1) << p.err;
  EXPECT_NE(last_line(p.err).find(d.file("model.json") + ":1: at most 64 levels of nesting"), std::string::npos) << p.err;
}
