// triangulate end to end on pipesim deployments: accuracy of the triangulated ring against the
// simulator's truth (pose, radius map), coverage of the ring angles, low confidence on a dark
// patch, and the bad-input rules (missing frame, wrong image size, frames.csv disagreeing).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <unistd.h>
#include <string>
#include <vector>

#include "pipescan/io/ply.hpp"
#include "pipescan/sim/world.hpp"
#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

// A small lab scene: 445 mm pipe, a dark low-IR patch and a 16-bit camera.
const char* kDarkScene = R"(%YAML:1.0
deployment:
  pipe_id: "E2E-TRI"
  stage: "lab"
  date: "2026-11-03"
pipe:
  nominal_diameter_mm: 445
  length_m: 1.0
colour:
  ir_reflectance: 0.75
  patches:
    - { chainage_m: 0.41, clock_deg: 135, length_mm: 200, width_mm: 90, rgb: [ 0.04, 0.04, 0.04 ], ir_reflectance: 0.04 }
robot:
  start_chainage_m: 0.10
  speed_mps: 0.2
  travel_m: 0.05
  idle_start_s: 0.05
  idle_end_s: 0.05
cameras:
  laser: { distance_mm: 300, bit_depth: 16 }
)";

using test::read_csv;

std::string simulated(const std::string& scene_text, const std::string& args) {
  return test::cached_simulation("triangulate", scene_text, args);
}

std::string lab10() {
  const std::string scene = test::read_file(test::source_dir() + "/samples/scenes/lab-445.yml");
  return simulated(scene, "--frames-max 10");
}

struct Truth {
  std::map<long, sim::RobotPose> pose_of_frame;
  std::vector<double> map_chainage;
  std::vector<std::vector<double>> map_r;  // [row][clock deg]
  double step_deg = 1;
  struct Box { double ch, clock, len, wid; bool full; };
  std::vector<Box> exclude;  // defects and dark patches

  explicit Truth(const std::string& d) {
    auto frames = read_csv(d + "/frames/frames.csv");
    auto poses = read_csv(d + "/truth/pose.csv");
    for (size_t i = 1; i < frames.size(); ++i) {
      double t = std::stod(frames[i][1]);
      size_t best = 1;
      for (size_t j = 1; j < poses.size(); ++j)
        if (std::abs(std::stod(poses[j][0]) - t) < std::abs(std::stod(poses[best][0]) - t)) best = j;
      const auto& p = poses[best];
      sim::RobotPose rp;
      rp.t_s = std::stod(p[0]);
      rp.chainage_m = std::stod(p[1]);
      rp.lateral_x_mm = std::stod(p[2]);
      rp.lateral_y_mm = std::stod(p[3]);
      rp.yaw_deg = std::stod(p[4]);
      rp.pitch_deg = std::stod(p[5]);
      rp.roll_deg = std::stod(p[6]);
      rp.facing = std::stoi(p[7]);
      pose_of_frame[std::stol(frames[i][0])] = rp;
    }
    auto map = read_csv(d + "/truth/radius_map.csv");
    step_deg = 360.0 / double(map[0].size() - 1);
    for (size_t i = 1; i < map.size(); ++i) {
      map_chainage.push_back(std::stod(map[i][0]));
      std::vector<double> r;
      for (size_t k = 1; k < map[i].size(); ++k) r.push_back(std::stod(map[i][k]));
      map_r.push_back(r);
    }
    auto defects = read_csv(d + "/truth/defects.csv");
    for (size_t i = 1; i < defects.size(); ++i)
      exclude.push_back({std::stod(defects[i][3]), std::stod(defects[i][4]), std::stod(defects[i][5]),
                         std::stod(defects[i][6]), defects[i][1] == "joint"});
    auto patches = read_csv(d + "/truth/patches.csv");
    for (size_t i = 1; i < patches.size(); ++i)
      if (std::stod(patches[i][8]) < 0.3)
        exclude.push_back({std::stod(patches[i][1]), std::stod(patches[i][2]), std::stod(patches[i][3]),
                           std::stod(patches[i][4]), false});
  }
  double radius(double ch, double clock) const {
    double s = (map_chainage.size() - 1) / (map_chainage.back() - map_chainage.front());
    double fi = std::clamp((ch - map_chainage.front()) * s, 0.0, double(map_chainage.size() - 1.001));
    size_t i = size_t(fi);
    double fc = clock / step_deg;
    size_t c0 = size_t(fc) % map_r[0].size(), c1 = (c0 + 1) % map_r[0].size();
    double a = fi - i, b = fc - std::floor(fc);
    auto at = [&](size_t r, size_t c) { return map_r[r][c]; };
    return (1 - a) * ((1 - b) * at(i, c0) + b * at(i, c1)) + a * ((1 - b) * at(i + 1, c0) + b * at(i + 1, c1));
  }
  // Inside a defect or dark patch footprint, widened by `margin_mm`.
  bool near_feature(double ch, double clock, double margin_mm, double radius_mm = 222.5) const {
    for (const auto& b : exclude) {
      double dz = std::abs(ch - b.ch) * 1000;
      double dc = std::abs(std::remainder(clock - b.clock, 360.0)) * M_PI / 180 * radius_mm;
      if (dz < b.len / 2 + margin_mm && (b.full || dc < b.wid / 2 + margin_mm)) return true;
    }
    return false;
  }
};

struct Point {
  long frame;
  double r, r_true, ch, clock, conf, angle;
  int method;
};

std::vector<Point> evaluate(const std::string& ply, const Truth& truth) {
  io::PlyData d = io::read_ply(ply);
  const auto *fr = d.scalar("frame"), *me = d.scalar("method"), *co = d.scalar("confidence"), *an = d.scalar("angle_deg");
  EXPECT_TRUE(fr && me && co && an && d.scalar("u") && d.scalar("v"));
  std::vector<Point> out;
  if (!(fr && me && co && an)) return out;
  for (size_t i = 0; i < d.xyz.size(); ++i) {
    long f = long(fr->values[i]);
    auto it = truth.pose_of_frame.find(f);
    if (it == truth.pose_of_frame.end()) { ADD_FAILURE() << "frame " << f << " not in frames.csv"; continue; }
    Eigen::Vector3d x(d.xyz[i][0], d.xyz[i][1], d.xyz[i][2]);
    Eigen::Vector3d p = sim::pipe_from_camera(it->second) * x;
    Point q;
    q.frame = f;
    q.r = std::hypot(p.x(), p.y());
    q.ch = p.z() / 1000;
    q.clock = sim::clock_deg_of(p);
    q.r_true = truth.radius(q.ch, q.clock);
    q.conf = co->values[i];
    q.method = int(me->values[i]);
    q.angle = an->values[i];
    out.push_back(q);
  }
  return out;
}

struct Stats { size_t n = 0; double median_abs = 0, p95_abs = 0, mean = 0; };
Stats stats(std::vector<double> e) {
  Stats s;
  s.n = e.size();
  if (e.empty()) return s;
  for (double v : e) s.mean += v;
  s.mean /= double(e.size());
  for (auto& v : e) v = std::abs(v);
  std::sort(e.begin(), e.end());
  s.median_abs = e[e.size() / 2];
  s.p95_abs = e[size_t(0.95 * double(e.size() - 1))];
  return s;
}

test::RunResult triangulate(const std::string& dep, const std::string& out, const std::string& args = "") {
  return test::run_tool("triangulate", args + " '" + dep + "' '" + out + "'");
}

void report_accuracy(const std::string& label, const std::vector<Point>& pts, const Truth& truth, double& stereo_med,
                     double& plane_med, double& worst_diam) {
  std::vector<double> es, ep;
  std::map<long, std::pair<double, size_t>> per_frame;
  for (const auto& p : pts) {
    if (truth.near_feature(p.ch, p.clock, 15) || p.conf < 0.5) continue;
    (p.method == 0 ? es : ep).push_back(p.r - p.r_true);
    auto& f = per_frame[p.frame];
    f.first += p.r - p.r_true;
    f.second += 1;
  }
  Stats s = stats(es), q = stats(ep);
  worst_diam = 0;
  for (auto& [f, v] : per_frame) worst_diam = std::max(worst_diam, std::abs(2 * v.first / double(v.second)));
  std::printf("[%s] stereo: %zu points, radius error median |e| %.3f mm, p95 %.3f mm, bias %+.3f mm\n", label.c_str(),
              s.n, s.median_abs, s.p95_abs, s.mean);
  std::printf("[%s] plane:  %zu points, radius error median |e| %.3f mm, p95 %.3f mm, bias %+.3f mm\n", label.c_str(),
              q.n, q.median_abs, q.p95_abs, q.mean);
  std::printf("[%s] diameter (mean over each ring) worst error over %zu frames: %.3f mm\n", label.c_str(),
              per_frame.size(), worst_diam);
  stereo_med = s.median_abs;
  plane_med = q.median_abs;
  EXPECT_GT(s.n, 5000u);
  EXPECT_GT(q.n, 1000u);
}

}  // namespace

TEST(Triangulate, RadiusMatchesTruthForStereoAndPlanePoints) {
  const std::string dep = lab10();
  ASSERT_FALSE(dep.empty()) << "no simulated deployment";
  Truth truth(dep);
  test::TempDir tmp;
  for (const std::string plane : {"fit", "calib"}) {
    const std::string out = tmp.file("points-" + plane + ".ply");
    auto r = triangulate(dep, out, "--plane " + plane);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::printf("%s", r.err.c_str());
    EXPECT_TRUE(fs::exists(out + ".meta.json"));
    auto pts = evaluate(out, truth);
    double sm = 0, pm = 0, wd = 0;
    report_accuracy("lab-445, --plane " + plane, pts, truth, sm, pm, wd);
    EXPECT_LT(sm, 0.25);
    EXPECT_LT(pm, 0.25);
    EXPECT_LT(wd, 0.5);
  }
  // Why the plane near 12 and 6 o'clock: stereo forced everywhere, errors by ring position.
  const std::string forced = tmp.file("points-forced.ply");
  auto r = triangulate(dep, forced, "--min-tangent-deg 0 --max-depth-std-mm 100");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<double> near, side;
  size_t near_plane = 0;
  for (const auto& p : evaluate(forced, truth)) {
    if (truth.near_feature(p.ch, p.clock, 15)) continue;
    const bool is_near = std::abs(p.angle - 90) < 15 || std::abs(p.angle - 270) < 15;
    if (p.method == 1) { near_plane += is_near; continue; }
    (is_near ? near : side).push_back(p.r - p.r_true);
  }
  Stats n = stats(near), s = stats(side);
  std::printf("[stereo forced everywhere] within 15 deg of 12/6 o'clock: %zu stereo points (%zu had no row crossing), "
              "median |e| %.3f mm, p95 %.3f mm; elsewhere median |e| %.3f mm, p95 %.3f mm\n",
              n.n, near_plane, n.median_abs, n.p95_abs, s.median_abs, s.p95_abs);
  EXPECT_GT(n.p95_abs, 1.5 * s.p95_abs);
}

TEST(Triangulate, AtLeast99PercentOfAnglesValidIncludingTwelveAndSixOClock) {
  const std::string dep = lab10();
  ASSERT_FALSE(dep.empty()) << "no simulated deployment";
  test::TempDir tmp;
  const std::string out = tmp.file("p.ply");
  const int angles = 1000;
  auto r = triangulate(dep, out, "--angles " + std::to_string(angles));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Truth truth(dep);
  auto pts = evaluate(out, truth);
  std::map<long, std::array<size_t, 4>> count;  // all, image top (12 o'clock), image bottom (6), plane
  for (const auto& p : pts) {
    auto& c = count[p.frame];
    c[0]++;
    if (std::abs(p.angle - 270) < 15) c[1]++;
    if (std::abs(p.angle - 90) < 15) c[2]++;
    if (p.method == 1) c[3]++;
  }
  ASSERT_EQ(count.size(), 10u);
  const double window = angles * 30.0 / 360.0;
  double worst = 1, worst_top = 1, worst_bottom = 1;
  for (auto& [f, c] : count) {
    worst = std::min(worst, c[0] / double(angles));
    worst_top = std::min(worst_top, c[1] / window);
    worst_bottom = std::min(worst_bottom, c[2] / window);
  }
  std::printf("valid angles, worst frame: %.2f %% of %d; within 15 deg of 12 o'clock %.2f %%, of 6 o'clock %.2f %%\n",
              100 * worst, angles, 100 * worst_top, 100 * worst_bottom);
  EXPECT_GE(worst, 0.99);
  EXPECT_GE(worst_top, 0.99);
  EXPECT_GE(worst_bottom, 0.99);
}

TEST(Triangulate, DarkPatchGivesLowConfidence16Bit) {
  const std::string dep = simulated(kDarkScene, "--frames-max 3");
  ASSERT_FALSE(dep.empty()) << "no simulated deployment";
  test::TempDir tmp;
  const std::string out = tmp.file("p.ply");
  auto r = triangulate(dep, out);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Truth truth(dep);
  auto pts = evaluate(out, truth);
  std::vector<double> on, off;
  size_t on_high = 0;
  for (const auto& p : pts) {
    bool in = std::abs(p.ch - 0.41) < 0.09 && std::abs(std::remainder(p.clock - 135, 360.0)) * M_PI / 180 * 222.5 < 35;
    bool out_far = !truth.near_feature(p.ch, p.clock, 20);
    if (in) { on.push_back(p.conf); if (p.conf >= 0.3) ++on_high; }
    else if (out_far) off.push_back(p.conf);
  }
  ASSERT_FALSE(on.empty());
  ASSERT_FALSE(off.empty());
  std::sort(on.begin(), on.end());
  std::sort(off.begin(), off.end());
  std::printf("dark patch (IR reflectance 0.04): %zu points, median confidence %.3f, %zu >= 0.3; clean wall: %zu points, "
              "median confidence %.3f\n", on.size(), on[on.size() / 2], on_high, off.size(), off[off.size() / 2]);
  EXPECT_LT(on[on.size() / 2], 0.3);
  EXPECT_LT(double(on_high), 0.05 * double(on.size()));
  EXPECT_GT(off[off.size() / 2], 0.9);
}

TEST(Triangulate, BadInputIsRefusedOrSkippedClearly) {
  const std::string src = lab10();
  ASSERT_FALSE(src.empty()) << "no simulated deployment";
  test::TempDir tmp;
  auto copy = [&](const std::string& name) {
    const std::string d = tmp.file(name);
    fs::create_directories(d);
    for (const char* part : {"deployment.yml", "calib", "frames"})
      fs::copy(src + "/" + part, d + "/" + part, fs::copy_options::recursive);
    return d;
  };
  {  // a missing and an unreadable frame: skipped, counted, named
    const std::string d = copy("missing");
    fs::remove(d + "/frames/left/000003.png");
    test::write_file(d + "/frames/right/000005.png", "not a png");
    const std::string out = tmp.file("missing.ply"), circles = tmp.file("missing-tri.csv");
    auto r = triangulate(d, out, "--frames-max 8 --circles '" + circles + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.err.find("000003 (missing image)"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("000005 (unreadable image)"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("2 skipped"), std::string::npos) << r.err;
    io::PlyData p = io::read_ply(out);
    std::set<float> frames(p.scalar("frame")->values.begin(), p.scalar("frame")->values.end());
    EXPECT_EQ(frames.size(), 6u);
    auto meta = nlohmann::json::parse(test::read_file(out + ".meta.json"));
    EXPECT_EQ(meta["summary"]["skipped"].size(), 2u);
    // fitcircle skips and names them alike (it reads the left images only: 000003 is missing
    // there; 000005's right image is bad, its left one fine).
    auto fc = test::run_tool("fitcircle", "--frames-max 8 '" + d + "' '" + tmp.file("missing.csv") + "'");
    ASSERT_EQ(fc.exit_code, 0) << fc.err;
    EXPECT_NE(fc.err.find("000003 (missing image)"), std::string::npos) << fc.err;
    EXPECT_NE(fc.err.find("1 skipped"), std::string::npos) << fc.err;
    EXPECT_EQ(fc.err.find("WARN"), std::string::npos) << "OpenCV's own warnings leak: " << fc.err;
    // triangulate --circles (the pipeline's way) writes fitcircle's bytes: 000005's circles
    // too, though triangulate skips the frame; its sidecar names triangulate.
    const std::string tri_csv = test::read_file(circles);
    EXPECT_EQ(tri_csv, test::read_file(tmp.file("missing.csv")));
    EXPECT_NE(tri_csv.find("\n5,"), std::string::npos);
    EXPECT_EQ(tri_csv.find("\n3,"), std::string::npos);
    EXPECT_EQ(nlohmann::json::parse(test::read_file(circles + ".meta.json"))["tool"], "triangulate");
  }
  {  // an image of another size: exit 1 before any output
    const std::string d = copy("size");
    cv::Mat small(360, 640, CV_8U, cv::Scalar(0));
    test::imwrite(d + "/frames/left/000007.png", small);
    const std::string out = tmp.file("size.ply");
    auto r = triangulate(d, out, "--circles '" + tmp.file("size-tri.csv") + "'");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_FALSE(fs::exists(tmp.file("size-tri.csv")));
    EXPECT_NE(r.err.find("000007.png"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("1280x720"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("640x360"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
    EXPECT_FALSE(fs::exists(out + ".meta.json"));
    auto fc = test::run_tool("fitcircle", "'" + d + "' '" + tmp.file("size.csv") + "'");
    EXPECT_EQ(fc.exit_code, 1) << fc.err;
    EXPECT_NE(fc.err.find("000007.png"), std::string::npos) << fc.err;
    EXPECT_FALSE(fs::exists(tmp.file("size.csv")));
  }
  {  // images that frames.csv does not list
    const std::string d = copy("extra");
    fs::copy_file(d + "/frames/left/000001.png", d + "/frames/left/000042.png");
    const std::string out = tmp.file("extra.ply");
    auto r = triangulate(d, out);
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("000042.png"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("disagree"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
  {  // frames.csv listing frames the folder does not hold
    const std::string d = copy("listed");
    std::string csv = "frame,t_s\n";
    for (int k = 0; k < 10; ++k) csv += std::to_string(k) + "," + std::to_string(k / 30.0) + "\n";
    for (int k = 10; k < 40; ++k) csv += std::to_string(k) + "," + std::to_string(k / 30.0) + "\n";
    test::write_file(d + "/frames/frames.csv", csv);
    const std::string out = tmp.file("listed.ply");
    auto r = triangulate(d, out);
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("disagree"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
  {  // a calibration with a singular camera matrix / a zero baseline: exit 1, no output
    for (const auto& [key, bad] : std::vector<std::pair<std::string, std::string>>{
             {"K2", "data: [ 0., 0., 640., 0., 0., 360., 0., 0., 1. ]"}, {"T", "data: [ 0., 0., 0. ]"}}) {
      const std::string d = copy("singular" + key);
      std::string yml = test::read_file(d + "/calib/stereo.yml");
      size_t k = yml.find("\n" + key + ":");
      ASSERT_NE(k, std::string::npos) << key;
      size_t data = yml.find("data:", k), end = yml.find("]", data);
      yml.replace(data, end - data + 1, bad);
      test::write_file(d + "/calib/stereo.yml", yml);
      const std::string out = tmp.file("singular" + key + ".ply");
      auto r = triangulate(d, out);
      EXPECT_EQ(r.exit_code, 1) << key;
      EXPECT_NE(r.err.find("stereo.yml"), std::string::npos) << r.err;
      EXPECT_NE(r.err.find("key '" + key + "'"), std::string::npos) << r.err;
      EXPECT_FALSE(fs::exists(out));
    }
  }
  {  // no calibration
    const std::string d = copy("nocalib");
    fs::remove_all(d + "/calib");
    auto r = triangulate(d, tmp.file("nocalib.ply"));
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("calib/stereo.yml"), std::string::npos) << r.err;
  }
}

}}  // namespace PIPESCAN_TEST_UNIT
