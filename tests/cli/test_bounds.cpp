// Bounds and plausibility through the executables (docs/layout.md#limits): deeply nested YAML,
// a calibrated size of 10^9 pixels, a read at 1e308 s, an encoder that jumps or stops early, a
// wrong calibration's pipe size, non-integer frames in points.ply. Each ends in exit 1 with the
// file (and line) named, quickly, and leaves no output.
#include <gtest/gtest.h>

#include <opencv2/core.hpp>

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
#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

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

// ---------- item 6: unbounded work from one value ----------

TEST(BoundsCli, UndistortRefusesACalibratedSizeOfABillionPixels) {
  test::TempDir d;
  const std::string dep = d.file("dep");
  deploy::write_stereo_yml(dep + "/calib/stereo.yml", sim::default_rig(60, 100, 320, 180));
  std::string text = test::read_file(dep + "/calib/stereo.yml");
  text.replace(text.find("image_width: 320"), 16, "image_width: 1000000000");
  test::write_file(dep + "/calib/stereo.yml", text);
  auto r = test::run_tool("undistort", q(dep) + " " + q(d.file("out")));  // hung building its tables
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(last_line(r.err), "undistort: error: " + dep + "/calib/stereo.yml: key 'image_width': an image size of at "
                              "most 16384 pixels a side and 67108864 pixels in all, got 1000000000x180");
  EXPECT_FALSE(fs::exists(d.file("out/rectification.yml")));
}

TEST(BoundsCli, PflocaliseRefusesReadsFarFromTheRun) {
  const std::string scene = test::read_file(test::source_dir() + "/samples/scenes/lab-rfid-5m.yml");
  const std::string run = test::cached_simulation("pf-lab5", scene, "--seed 3");  // shared with test_pflocalise
  ASSERT_FALSE(run.empty());
  test::TempDir tmp;
  const std::string dep = tmp.file("dep");
  fs::copy(run, dep, fs::copy_options::recursive);
  const std::string reads = dep + "/rfid/reads.csv";
  const std::string good = test::read_file(reads);
  const long rows = long(std::count(good.begin(), good.end(), '\n'));
  // One read at 1e308 s: made the filter emit a row every 0.1 s up to it.
  test::write_file(reads, good + "1e308,E2801160600002054E3A8F1C,1,-60,1\n");
  auto r = test::run_tool("pflocalise", q(dep) + " " + q(run) + " " + q(tmp.file("pf.csv")));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(last_line(r.err).find(reads + ":" + std::to_string(rows + 1) + ":t_s: a time within 86400 s (one day)"),
            std::string::npos)
      << r.err;
  // Within a day but far past the encoder's span.
  test::write_file(reads, good + "500,E2801160600002054E3A8F1C,1,-60,1\n");
  r = test::run_tool("pflocalise", q(dep) + " " + q(run) + " " + q(tmp.file("pf.csv")));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(last_line(r.err).find(reads + ":" + std::to_string(rows + 1) + ":t_s: a time within " + dep +
                                  "/odometry/encoder.csv's span 0..47.46 s (+-60 s), got 500 s"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(tmp.file("pf.csv")));
  // checkdeploy says the same.
  auto c = test::run_tool("checkdeploy", q(dep));
  EXPECT_EQ(c.exit_code, 1);
  EXPECT_NE(c.out.find("FAIL  time spans: " + reads + ":" + std::to_string(rows + 1) + ":t_s:"), std::string::npos)
      << c.out;
}

// ---------- item 7: silent wrong results ----------

TEST(BoundsCli, RaycastRefusesAPipeOfAnotherSizeAndTheReportFlagsIt) {
  test::TempDir d;
  const std::string dep = d.file("dep"), ply = make_raycast_run(dep, 62.15);  // a 124 mm "pipe" in DN 445
  const std::string rings = dep + "/derived/rings";
  auto r = test::run_tool("raycast", "--min-points 100 " + q(dep) + " " + q(ply) + " " + q(rings));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(last_line(r.err),
            "raycast: error: " + ply + ": rings of the deployment's pipe (nominal_diameter_mm 445 in " + dep +
                "/deployment.yml, +-10 %), got a median diameter of 124.3 mm over 12 rings (-72.1 %): a wrong calibration (" +
                dep + "/calib/stereo.yml) or nominal diameter; --max-diameter-deviation-pct widens the tolerance");
  EXPECT_FALSE(fs::exists(rings + "/rings.csv"));
  EXPECT_FALSE(fs::exists(rings + "/profiles.csv"));
  // Widened, the run goes through; the report then shows the banner.
  r = test::run_tool("raycast", "--min-points 100 --max-diameter-deviation-pct 80 " + q(dep) + " " + q(ply) + " " + q(rings));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto rep = test::run_tool("report", q(dep) + " " + q(dep + "/derived") + " " + q(d.file("report.html")));
  ASSERT_EQ(rep.exit_code, 0) << rep.err;
  const std::string html = test::read_file(d.file("report.html"));
  EXPECT_NE(html.find("<div class=\"banner\" role=\"alert\""), std::string::npos);
  EXPECT_NE(html.find("median ring diameter is 124.3 mm over 12 rings, -72.1 % from the nominal 445 mm"), std::string::npos);
  // The right size passes with the default tolerance, and the report has no banner.
  const std::string ok = d.file("ok"), ok_ply = make_raycast_run(ok, 222.5);
  r = test::run_tool("raycast", "--min-points 100 " + q(ok) + " " + q(ok_ply) + " " + q(ok + "/derived/rings"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  rep = test::run_tool("report", q(ok) + " " + q(ok + "/derived") + " " + q(d.file("ok.html")));
  ASSERT_EQ(rep.exit_code, 0) << rep.err;
  EXPECT_EQ(test::read_file(d.file("ok.html")).find("banner"), std::string::npos);
}

TEST(BoundsCli, ReportBannerOnSyntheticRingsOfAnotherSize) {
  test::TempDir d;
  map::SyntheticRings s;
  s.rays = 90;
  s.radius_mm = [](double, double) { return 347.0; };  // 694 mm in DN 445: fx halved
  map::write_synthetic_rings(d.file("dep"), d.file("dep/derived/rings"), s);
  auto rep = test::run_tool("report", q(d.file("dep")) + " " + q(d.file("dep/derived")) + " " + q(d.file("r.html")));
  ASSERT_EQ(rep.exit_code, 0) << rep.err;
  EXPECT_NE(test::read_file(d.file("r.html")).find("median ring diameter is 694.0 mm"), std::string::npos);
}

TEST(BoundsCli, RaycastRefusesAnEncoderThatStopsEarlyJumpsOrIsEmpty) {
  test::TempDir d;
  const std::string dep = d.file("dep"), ply = make_raycast_run(dep, 222.5, 30, 1.5);  // frames to 2.9 s
  const std::string frames = dep + "/frames/frames.csv", enc = dep + "/odometry/encoder.csv";
  const std::string args = "--min-points 100 " + q(dep) + " " + q(ply) + " " + q(d.file("rings"));
  auto r = test::run_tool("raycast", args);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(last_line(r.err), "raycast: error: " + frames + ":28:t_s: a time within " + enc +
                                  "'s span 0..1.5 s (+-1 s), got 2.6 s: the logs do not cover the same run (" + enc +
                                  " stops early?)");
  make_raycast_run(dep, 222.5, 30, 3.0);
  std::string text = test::read_file(enc);
  const std::string row = "\n1.000000,0.200000\n";
  ASSERT_NE(text.find(row), std::string::npos) << text;
  text.replace(text.find(row), row.size(), "\n1.000000,100000.2\n");  // a 100 km jump
  test::write_file(enc, text);
  r = test::run_tool("raycast", args);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(last_line(r.err).find(enc + ":22:distance_m: a travel of at most 2 m/s between rows"), std::string::npos)
      << r.err;
  test::write_file(enc, "t_s,distance_m\n");
  r = test::run_tool("raycast", args);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(last_line(r.err), "raycast: error: " + enc +
                                  ": at least one encoder row (t_s,distance_m), got only the header: no chainage for any "
                                  "frame");
  // checkdeploy sees the jump too.
  test::write_file(enc, text);
  auto c = test::run_tool("checkdeploy", q(dep));
  EXPECT_EQ(c.exit_code, 1);
  EXPECT_NE(c.out.find("FAIL  odometry/encoder.csv: " + enc + ":22:distance_m:"), std::string::npos) << c.out;
  EXPECT_FALSE(fs::exists(d.file("rings/rings.csv")));
}

TEST(BoundsCli, RaycastRefusesNonIntegerFramesAndTruncatedPoints) {
  test::TempDir d;
  const std::string dep = d.file("dep");
  std::string ply = make_raycast_run(dep, 222.5, 12, 2.0, [](int f) { return f == 5 ? 5.5 : double(f); });
  const std::string args = "--min-points 100 " + q(dep) + " " + q(ply) + " " + q(d.file("rings"));
  auto r = test::run_tool("raycast", args);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(last_line(r.err), "raycast: error: " + ply + ": an integer frame number 0..999999 (vertex 3601), got 5.5");
  ply = make_raycast_run(dep, 222.5);
  fs::resize_file(ply, fs::file_size(ply) - 23 * 100);  // 100 of 8640 vertices (x y z, rgb, 2 scalars) gone
  r = test::run_tool("raycast", args);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(last_line(r.err), "raycast: error: " + ply + ": vertex 8540 of 8640: file truncated");
  EXPECT_FALSE(fs::exists(d.file("rings/rings.csv")));
}

// ---------- item 7: frames that are not what they claim ----------

namespace {
// A small lab run: 320x180 frames, ~6 of them (a couple of seconds to render, cached).
std::string tiny_run() {
  const std::string scene =
      "%YAML:1.0\n"
      "deployment: { pipe_id: \"TINY-445\", stage: \"lab\", date: \"2026-11-03\" }\n"
      "pipe: { nominal_diameter_mm: 445, length_m: 1.0, geometry_seed: 4 }\n"
      "robot: { start_chainage_m: 0.1, speed_mps: 0.5, travel_m: 0.1, accel_mps2: 1.0, idle_start_s: 0.02,\n"
      "         idle_end_s: 0.02 }\n"
      "cameras: { baseline_mm: 60, hfov_deg: 100, width: 320, height: 180, fps: 30, laser: { distance_mm: 300 } }\n"
      "rfid: { enabled: 0 }\n";
  return test::cached_simulation("bounds-tiny", scene, "--seed 1");
}

std::string png_bytes(const cv::Mat& m) {
  std::vector<uint8_t> b;
  test::imencode(".png", m, b);
  return std::string(b.begin(), b.end());
}
}  // namespace

TEST(BoundsCli, TriangulateSkipsNonPngAndNoiseFramesAndCountsColourlessOnes) {
  const std::string run = tiny_run();
  ASSERT_FALSE(run.empty());
  test::TempDir tmp;
  const std::string dep = tmp.file("dep");
  fs::create_directories(dep);
  for (const char* part : {"deployment.yml", "calib", "frames"})
    fs::copy(run + "/" + part, dep + "/" + part, fs::copy_options::recursive);
  const auto frames = deploy::read_frames_csv(dep + "/frames/frames.csv");
  ASSERT_GE(frames.size(), 5u);
  // A JPEG renamed .png (OpenCV would decode it), a frame of random bytes, a zero-byte RGB frame.
  cv::Mat left = test::imread(dep + "/frames/left/000001.png", cv::IMREAD_UNCHANGED);
  std::vector<uint8_t> jpg;
  test::imencode(".jpg", left, jpg);
  test::write_file(dep + "/frames/left/000001.png", std::string(jpg.begin(), jpg.end()));
  cv::Mat noise(left.rows, left.cols, CV_8UC1);
  cv::randu(noise, 0, 256);
  test::write_file(dep + "/frames/right/000002.png", png_bytes(noise));
  test::write_file(dep + "/frames/rgb/000003.png", "");
  const std::string out = tmp.file("points.ply");
  auto r = test::run_tool("triangulate", q(dep) + " " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("triangulate: " + std::to_string(frames.size()) +
                       " frames, 2 skipped: JPEG data, not a PNG (1), noise-like IR image (1); RGB empty image file: "
                       "grey points (1) in "),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("2 frame(s) skipped: 000001 (JPEG data, not a PNG), 000002 (noise-like IR image)"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("1 frame(s) without colour (an RGB image unusable: points grey 128): 000003 (empty image file)"),
            std::string::npos)
      << r.err;
  const auto side = nlohmann::json::parse(test::read_file(out + ".meta.json"));
  EXPECT_EQ(side["summary"]["rgb_unusable"], nlohmann::json::array({"000003 (empty image file)"}));
  EXPECT_EQ(side["summary"]["frames_ok"].get<long>(), long(frames.size()) - 2);
  // checkdeploy fails the JPEG when it probes it (--all-images), without decoding.
  auto c = test::run_tool("checkdeploy", "--all-images " + q(dep));
  EXPECT_EQ(c.exit_code, 1);
  EXPECT_NE(c.out.find("FAIL  " + dep + "/frames/left/000001.png: JPEG data, not a PNG"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("FAIL  " + dep + "/frames/rgb/000003.png: empty image file"), std::string::npos) << c.out;
}

TEST(BoundsCli, CheckdeployRefusesAPngHeaderOfAnotherSizeBeforeDecoding) {
  const std::string run = tiny_run();
  ASSERT_FALSE(run.empty());
  test::TempDir tmp;
  const std::string dep = tmp.file("dep");
  fs::create_directories(dep);
  for (const char* part : {"deployment.yml", "calib", "frames"})
    fs::copy(run + "/" + part, dep + "/" + part, fs::copy_options::recursive);
  // A header claiming 60000x60000 (decoding it was 3.5 GB).
  std::string png = png_bytes(cv::Mat(4, 4, CV_8UC1, cv::Scalar(9)));
  for (int i = 0; i < 4; ++i) png[size_t(16 + i)] = png[size_t(20 + i)] = char(uint32_t(60000) >> (24 - 8 * i));
  test::write_file(dep + "/frames/left/000000.png", png);
  auto c = test::run_tool("checkdeploy", q(dep));
  EXPECT_EQ(c.exit_code, 1);
  EXPECT_NE(c.out.find("FAIL  " + dep + "/frames/left/000000.png: image is 60000x60000, calibration expects 320x180"),
            std::string::npos)
      << c.out;
  auto t = test::run_tool("triangulate", q(dep) + " " + q(tmp.file("p.ply")));
  EXPECT_EQ(t.exit_code, 1);
  EXPECT_EQ(last_line(t.err), "triangulate: error: " + dep +
                                  "/frames/left/000000.png: an image of 320x180 (the calibration's size), got 60000x60000");
}

}}  // namespace PIPESCAN_TEST_UNIT
