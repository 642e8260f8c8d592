// align-scans end to end on pipesim: 1.3 m of the pipe-600 sample before and after lining (known
// liner thickness, truth/liner_thickness_map.csv), rendered without RGB at the robot's 30 fps
// (rings ~6.7 mm apart: at 13 fps, 15 mm, the rings alias the wall's 10 mm roughness and the
// truth-pose error was 2.8 mm, docs/align.md#sampling), aligned with truth poses, encoder poses,
// PF poses and a pose source 0.5 m off, and against a scan driven the other way from another
// start (13 fps: the opposite-direction case needs no denser rings, and it keeps the render cost).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <vector>
#include <nlohmann/json.hpp>

#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {
std::string q(const std::string& s) { return "'" + s + "'"; }

// The sample scene cut to 1.3 m of travel (bump at 1.9 m, thin spot at 2.2 m, dimple at 2.7 m).
std::string scene(const std::string& stage, const std::string& robot) {
  std::string s = test::read_file(test::source_dir() + "/samples/scenes/pipe-600-pre.yml");
  const std::string old = "robot:\n  start_chainage_m: 0.3\n  speed_mps: 0.2\n  travel_m: 9.4\n";
  const size_t at = s.find(old);
  if (at == std::string::npos) return "";
  s.replace(at, old.size(), "robot:\n" + robot);
  if (stage == "post") {
    s.replace(s.find("stage: \"pre\""), 12, "stage: \"post\"");
    s.replace(s.find("date: \"2026-03-10\""), 18, "date: \"2026-05-21\"");
  }
  return s;
}

std::string prepared(const std::string& tag, const std::string& stage, const std::string& robot, int seed, int fps) {
  const std::string text = scene(stage, robot);
  if (text.empty()) {
    ADD_FAILURE() << "samples/scenes/pipe-600-pre.yml changed: its robot section is not the expected one";
    return "";
  }
  return test::cached_simulation(
      "align-" + tag, text, "--seed " + std::to_string(seed) + " --fps " + std::to_string(fps) + " --no-rgb", {"pipesim", "triangulate", "raycast"},
      [](const std::string& dir) {
        auto t = test::run_tool("triangulate", "-q " + q(dir) + " " + q(dir + "/derived/points.ply"));
        if (t.exit_code != 0) ADD_FAILURE() << "triangulate failed: " << t.err;
        if (t.exit_code != 0) return false;
        auto r = test::run_tool("raycast", "-q " + q(dir) + " " + q(dir + "/derived/points.ply") + " " + q(dir + "/derived/rings"));
        if (r.exit_code != 0) ADD_FAILURE() << "raycast failed: " << r.err;
        return r.exit_code == 0;
      });
}
const char* kIdle = "  speed_mps: 0.2\n  travel_m: 1.3\n  idle_start_s: 0\n  idle_end_s: 0\n";
std::string pre() { return prepared("pre", "pre", std::string("  start_chainage_m: 1.5\n") + kIdle, 1, 30); }
std::string post() { return prepared("post", "post", std::string("  start_chainage_m: 1.55\n") + kIdle, 2, 30); }
std::string rev() { return prepared("rev", "post", std::string("  facing: -1\n  start_chainage_m: 3.45\n") + kIdle, 3, 13); }

nlohmann::json align(const std::string& a, const std::string& b, const std::string& out, const std::string& flags) {
  auto r = test::run_tool("align-scans", "--min-thickness-mm 1.5 " + flags + " " + q(a) + " " + q(b) + " " + q(out));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::ifstream f(out + "/align.json");
  return f ? nlohmann::json::parse(f) : nlohmann::json::object();
}

// RMS of the difference map against the post scan's true liner thickness (bilinear).
double thickness_rms(const std::string& out, const std::string& truth_dep, double& bias) {
  const test::CsvTable d = test::read_csv(out + "/difference.csv"), t = test::read_csv(truth_dep + "/truth/liner_thickness_map.csv");
  const size_t tc = t[0].size() - 1, dc = d[0].size() - 1;
  const double t0 = std::stod(t[1][0]), tstep = std::stod(t[2][0]) - t0;
  double s = 0, s2 = 0;
  long n = 0;
  for (size_t i = 1; i < d.size(); ++i) {
    const double ch = std::stod(d[i][0]);
    const double fi = (ch - t0) / tstep;
    const long i0 = long(std::floor(fi));
    if (i0 < 0 || size_t(i0) + 2 >= t.size()) continue;
    const double wi = fi - double(i0);
    for (size_t j = 0; j < dc; ++j) {
      if (d[i][j + 1].empty()) continue;
      const double fj = 360.0 * double(j) / double(dc) / (360.0 / double(tc));
      const size_t j0 = size_t(std::floor(fj)) % tc, j1 = (j0 + 1) % tc;
      const double wj = fj - std::floor(fj);
      auto T = [&](long r, size_t c) { return std::stod(t[size_t(r) + 1][c + 1]); };
      const double tv = (1 - wi) * ((1 - wj) * T(i0, j0) + wj * T(i0, j1)) + wi * ((1 - wj) * T(i0 + 1, j0) + wj * T(i0 + 1, j1));
      const double e = std::stod(d[i][j + 1]) - tv;
      s += e;
      s2 += e * e;
      ++n;
    }
  }
  bias = n ? s / double(n) : NAN;
  return n ? std::sqrt(s2 / double(n)) : INFINITY;
}

// The shift b needs when both scans are placed by their encoders: mean over the common chainage
// of (encoder error of a) - (encoder error of b), from truth/pose.csv (chainage, encoder_m).
double encoder_ideal_shift_mm(const std::string& a, const std::string& b) {
  auto err = [](const std::string& dep, std::vector<std::pair<double, double>>& out) {
    const test::CsvTable p = test::read_csv(dep + "/truth/pose.csv");
    const int cc = test::csv_col(p, "chainage_m"), ce = test::csv_col(p, "encoder_m"), cf = test::csv_col(p, "facing");
    const double start = std::stod(p[1][size_t(cc)]);
    for (size_t i = 1; i < p.size(); ++i) {
      const double ch = std::stod(p[i][size_t(cc)]), dir = std::stod(p[i][size_t(cf)]);
      out.emplace_back(ch, start + dir * std::stod(p[i][size_t(ce)]) - ch);
    }
    std::sort(out.begin(), out.end());
  };
  std::vector<std::pair<double, double>> ea, eb;
  err(a, ea);
  err(b, eb);
  auto at = [](const std::vector<std::pair<double, double>>& e, double z) {
    auto it = std::lower_bound(e.begin(), e.end(), std::make_pair(z, -1e9));
    if (it == e.end()) return e.back().second;
    return it->second;
  };
  // Rings are 0.3 m ahead of the camera: the common ring chainage 1.9 .. 3.05 m is camera 1.6 .. 2.75 m
  // for the forward scans; the error is taken at the camera chainage whose ring is at z.
  double s = 0;
  int n = 0;
  for (double z = 1.6; z <= 2.75; z += 0.01, ++n) s += at(ea, z) - at(eb, z);
  return 1000 * s / n;
}
}  // namespace

TEST(AlignE2E, PrePostWithTruthPoses) {
  const std::string a = pre(), b = post();
  ASSERT_FALSE(a.empty() || b.empty());
  test::TempDir t;
  const nlohmann::json j = align(a, b, t.file("out"), "--poses-a " + q(a + "/truth/pose.csv") + " --poses-b " + q(b + "/truth/pose.csv"));
  double bias = 0;
  const double rms = thickness_rms(t.file("out"), b, bias);
  const double shift = j["transform"]["axial_shift_mm"].get<double>();
  std::printf("truth poses: axial error %.2f mm (correlation %.2f, ICP step %.2f, %s), roll %.3f deg; thickness RMS "
              "error %.3f mm, bias %.3f mm\n",
              shift, j["correlation"]["shift_mm"].get<double>(), j["icp"]["step_mm"].get<double>(),
              j["icp"]["verdict"].get<std::string>().c_str(), j["transform"]["roll_deg"].get<double>(), rms, bias);
  EXPECT_LE(rms, 0.5);
  EXPECT_LT(std::abs(bias), 0.1);
  // The 2 mm; measured 0.52 mm at 30 fps (2.77 at 13 fps): docs/align.md#accuracy.
  EXPECT_LE(std::abs(shift), 2.0);
  EXPECT_LE(std::abs(shift), 2 * j["transform"]["axial_sigma_mm"].get<double>());
  // The 200 x 150 mm, 0.5 mm thin spot at 2.2 m, 12 o'clock (cosine edges: its core under 1.5 mm).
  bool found = false;
  for (const auto& s : j["thin_spots"]) {
    const double c = s["centre_clock_deg"].get<double>();
    if (std::abs(s["centre_chainage_m"].get<double>() - 2.2) < 0.05 && (c < 20 || c > 340) && s["length_mm"].get<double>() >= 20 &&
        s["arc_mm"].get<double>() >= 20 && s["min_mm"].get<double>() < 1.0)
      found = true;
  }
  EXPECT_TRUE(found) << j["thin_spots"].dump();
  auto r = test::run_tool("compare-report", q(t.file("out")) + " " + q(t.file("report.html")));
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

TEST(AlignE2E, PrePostWithEncoderPosesAndAPoseSourceOffByHalfAMetre) {
  const std::string a = pre(), b = post();
  ASSERT_FALSE(a.empty() || b.empty());
  const double ideal = encoder_ideal_shift_mm(a, b);
  test::TempDir t;
  const nlohmann::json j = align(a, b, t.file("enc"), "");
  EXPECT_EQ(j["b"]["pose_source"], "encoder");
  double bias = 0;
  const double rms = thickness_rms(t.file("enc"), b, bias);  // in a's encoder frame: a few mm off the truth map
  const double shift = j["transform"]["axial_shift_mm"].get<double>();
  // The two encoders stretch against each other by ~9 mm over the 1.3 m: the windows see it and
  // follow it; measured against truth/pose.csv along the whole common stretch of rings.
  const nlohmann::json& along = j["windows"]["chainage_error_along"];
  const double before = along["b_minus_a_pose_rms_mm"].get<double>(), after = along["b_minus_a_registered_rms_mm"].get<double>();
  std::printf("encoder poses: shift %.2f mm against the encoders' own %.2f mm: error %.2f mm; b - a chainage error %.2f mm "
              "RMS before registration, %.2f mm after (windows applied: %s); thickness RMS %.3f mm\n",
              shift, ideal, shift - ideal, before, after, j["transform"]["windows_applied"].get<bool>() ? "yes" : "no", rms);
  EXPECT_LE(std::abs(shift - ideal), 2.0);
  EXPECT_TRUE(j["transform"]["windows_applied"].get<bool>());
  EXPECT_LE(after, 2.0);  // measured 0.48 mm (9.0 before)
  EXPECT_LE(rms, 0.5);
  // b's pose source 0.5 m off (a start chainage measured wrong): registration repairs it.
  const test::CsvTable p = test::read_csv(b + "/truth/pose.csv");
  std::string off = "t_s,chainage_m,std_m\n";
  for (size_t i = 1; i < p.size(); ++i) {
    char line[96];
    std::snprintf(line, sizeof line, "%s,%.6f,0.5\n", p[i][0].c_str(), std::stod(p[i][1]) + 0.5);
    off += line;
  }
  test::write_file(t.file("off.csv"), off);
  const nlohmann::json k = align(a, b, t.file("off"), "--poses-a " + q(a + "/truth/pose.csv") + " --poses-b " + q(t.file("off.csv")));
  const double s2 = k["transform"]["axial_shift_mm"].get<double>();
  std::printf("pose source 500 mm off: shift %.2f mm (error %.2f mm), peak %.3f, verdict %s\n", s2, s2 + 500,
              k["correlation"]["peak"].get<double>(), k["correlation"]["verdict"].get<std::string>().c_str());
  EXPECT_LE(std::abs(s2 + 500), 2.0);
}

TEST(AlignE2E, OppositeDirectionAndOtherStart) {
  const std::string a = pre(), b = rev();
  ASSERT_FALSE(a.empty() || b.empty());
  test::TempDir t;
  const nlohmann::json j = align(a, b, t.file("out"), "--poses-a " + q(a + "/truth/pose.csv") + " --poses-b " + q(b + "/truth/pose.csv"));
  double bias = 0;
  const double rms = thickness_rms(t.file("out"), b, bias);
  const double shift = j["transform"]["axial_shift_mm"].get<double>();
  std::printf("opposite direction, truth poses: axial error %.2f mm, roll %.3f deg; thickness RMS %.3f mm\n", shift,
              j["transform"]["roll_deg"].get<double>(), rms);
  EXPECT_EQ(j["b"]["direction"], -1);
  EXPECT_LE(std::abs(shift), 2.0);
  EXPECT_LE(rms, 0.5);
}

// PF poses (issue 8): a gptrain model from two RFID-only training runs of the same stretch
// (other seeds: run-to-run variation), pflocalise on the pre and post scans' own reads, the pair
// aligned with those pf.csv files; the registered error measured against truth/pose.csv at each
// window (align.json's chainage_error: b registered minus a's own error, as a's frame is kept).
TEST(AlignE2E, PrePostWithPfPoses) {
  const std::string a = pre(), b = post();
  ASSERT_FALSE(a.empty() || b.empty());
  std::vector<std::string> train;
  for (int seed : {21, 22}) {
    const std::string text = scene("pre", std::string("  start_chainage_m: 1.5\n") + kIdle);
    train.push_back(test::cached_simulation("align-train" + std::to_string(seed), text,
                                            "--seed " + std::to_string(seed) + " --no-frames", {"pipesim"}, nullptr));
    ASSERT_FALSE(train.back().empty());
  }
  test::TempDir t;
  auto g = test::run_tool("gptrain", "-q " + q(train[0]) + " " + q(train[1]) + " " + q(t.file("model.json")));
  ASSERT_EQ(g.exit_code, 0) << g.err;
  for (const auto& [dep, name] : {std::make_pair(a, "a"), std::make_pair(b, "b")}) {
    auto p = test::run_tool("pflocalise", "-q --particles 3000 " + q(dep) + " " + q(t.file("model.json")) + " " +
                                              q(t.file(std::string(name) + "-pf.csv")) + " --encoder-out -");
    ASSERT_EQ(p.exit_code, 0) << p.err;
  }
  const nlohmann::json j = align(a, b, t.file("out"), "--icp off --poses-a " + q(t.file("a-pf.csv")) + " --poses-b " + q(t.file("b-pf.csv")));
  ASSERT_TRUE(j["windows"]["truth"].get<bool>());
  double s2 = 0, pf2 = 0;
  int n = 0;
  std::vector<double> abs_after;
  for (const auto& w : j["windows"]["list"]) {
    if (!w["ok"].get<bool>()) continue;
    const auto& e = w["chainage_error"];
    const double d = e["b_registered_mm"].get<double>() - e["a_pose_mm"].get<double>();
    abs_after.push_back(std::abs(d));
    s2 += d * d;
    pf2 += std::pow(e["b_pose_mm"].get<double>() - e["a_pose_mm"].get<double>(), 2);
    ++n;
  }
  ASSERT_GE(n, 3) << j["windows"].dump();
  const double rms = std::sqrt(s2 / n), before = std::sqrt(pf2 / n);
  std::sort(abs_after.begin(), abs_after.end());
  const double median = abs_after[abs_after.size() / 2];
  // The same along every 5 mm of the common rings: "inner" between the first and last accepted
  // window's centre, and the whole stretch (whose ends hold the last window's shift).
  const nlohmann::json& along = j["windows"]["chainage_error_along"];
  const double inner = along["inner_registered_rms_mm"].get<double>(), whole = along["b_minus_a_registered_rms_mm"].get<double>();
  const double whole_before = along["b_minus_a_pose_rms_mm"].get<double>();
  double bias = 0;
  const double th = thickness_rms(t.file("out"), b, bias);
  std::printf("PF poses: b - a chainage error at the %d windows %.2f mm RMS before registration, %.2f mm after (median "
              "%.2f mm; sigma %.2f mm); along the rings %.2f mm between the windows (%.3f .. %.3f m), %.2f mm over the whole "
              "%.3f .. %.3f m (%.2f before); thickness RMS %.3f mm\n",
              n, before, rms, median, j["transform"]["axial_sigma_mm"].get<double>(), inner, along["inner_from_m"].get<double>(),
              along["inner_to_m"].get<double>(), whole, along["from_m"].get<double>(), along["to_m"].get<double>(), whole_before,
              th);
  // Measured (30 fps, 0.2 m windows, pflocalise with the encoder motion and the RTS smoother):
  // at the 12 accepted windows 0.66 mm RMS after registration (5.30 before), median
  // 0.58 mm; 0.58 mm RMS between the first and last window, 0.55 mm over the whole common stretch
  // (5.57 before); thickness RMS 0.346 mm. With the earlier filter (cmd motion, no smoother) the
  // PF's start-up transient made the whole stretch 21 mm (docs/align.md: PF poses). Asserted: the
  // issue's 2 mm at the windows, between them and over the whole stretch, registration better
  // than the PF poses, the sigma covering the error, and the liner measured.
  EXPECT_LE(rms, 2.0);
  EXPECT_LE(median, 2.0);
  EXPECT_LE(inner, 2.0);
  EXPECT_LE(whole, 2.0);
  EXPECT_LT(rms, before);
  EXPECT_LE(inner, 2 * j["transform"]["axial_sigma_mm"].get<double>());
  EXPECT_LE(th, 0.5);
}

}}  // namespace PIPESCAN_TEST_UNIT
