// CCTV video in and out end to end: pipesim renders the mono-445-red stretch of test_mono.cpp
// and encodes it as H.264 at 2, 5 and 10 Mbit/s with a counter log and the counter burnt in;
// ingest reads each video back (the counter log, and the overlay through tesseract) into a
// mono deployment; triangulate and raycast measure the pipe. Against the PNG frames and the
// truth: the diameter loss from compression (docs/ingest.md#video). And the bad inputs: a
// video without a distance source, an overlay box without a counter in it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

using Table = test::CsvTable;
using test::read_csv;
const auto col = test::csv_col;

std::string q(const std::string& s) { return "'" + s + "'"; }
double num(const Table& t, size_t row, const char* name) { return std::stod(t[row][size_t(col(t, name))]); }

const char* kRates[] = {"2", "5", "10"};

std::string simulated() {
  const std::string text = test::read_file(test::source_dir() + "/tests/data/scenes/mono-445-red.yml");
  return test::cached_simulation("video", text,
                                 "--seed 1 --frames-from-m 0.40 --frames-to-m 0.56 --video-mbps 2,5,10 --video-overlay");
}

double truth_mean_radius(const Table& m, double ch) {
  size_t best = 1;
  for (size_t i = 1; i < m.size(); ++i)
    if (std::abs(std::stod(m[i][0]) - ch) < std::abs(std::stod(m[best][0]) - ch)) best = i;
  double s = 0;
  for (size_t k = 1; k < m[best].size(); ++k) s += std::stod(m[best][k]);
  return s / double(m[best].size() - 1);
}

struct Measured {
  double worst_d = 0, mean_d = 0, mean_valid = 0;
  size_t rings = 0;
};

// triangulate + raycast into dir/derived; each ring's diameter against the truth (rings near
// the plate's edges left out, as test_mono.cpp does).
Measured measure(const std::string& dir, const std::string& truth_dir) {
  Measured m;
  const std::string d = dir + "/derived";
  auto t = test::run_tool("triangulate", q(dir) + " " + q(d + "/points.ply"));
  EXPECT_EQ(t.exit_code, 0) << t.err;
  auto r = test::run_tool("raycast", q(dir) + " " + q(d + "/points.ply") + " " + q(d + "/rings"));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  if (t.exit_code || r.exit_code) return m;
  const Table rings = read_csv(d + "/rings/rings.csv"), map = read_csv(truth_dir + "/truth/radius_map.csv");
  const Table truth = read_csv(truth_dir + "/truth/defects.csv");
  const double plate_ch = num(truth, 1, "chainage_m"), plate_len = num(truth, 1, "length_mm");
  for (size_t i = 1; i < rings.size(); ++i) {
    const double ch = num(rings, i, "chainage_m");
    if (std::abs(std::abs(ch - plate_ch) * 1000 - plate_len / 2) < 10) continue;
    const double err = 2 * num(rings, i, "mean_radius_mm") - 2 * truth_mean_radius(map, ch);
    m.worst_d = std::max(m.worst_d, std::abs(err));
    m.mean_d += err;
    m.mean_valid += num(rings, i, "valid_rays") / 10;
    ++m.rings;
  }
  if (m.rings) m.mean_d /= double(m.rings), m.mean_valid /= double(m.rings);
  return m;
}

// The frame's rank in the run: pipesim numbers the rendered frames by their time in the whole
// run, ingest from 0.
std::map<std::string, long> frame_ranks(const Table& p, int f) {
  std::map<long, long> by_number;
  for (size_t i = 1; i < p.size(); ++i) by_number[std::stol(p[i][size_t(f)])] = 0;
  long k = 0;
  for (auto& [n, rank] : by_number) rank = k++;
  std::map<std::string, long> out;
  for (size_t i = 1; i < p.size(); ++i) out[p[i][size_t(f)]] = by_number[std::stol(p[i][size_t(f)])];
  return out;
}

struct Scatter {
  size_t compared = 0, over_5mm = 0;
  double median_mm = NAN, p90_mm = NAN;
};

// |ray radius - the PNG run's| over the rays valid in both (profiles.csv: frame, ray,
// radius_mm): the scatter compression adds to the ring points; its median, 90th percentile and
// the rays off by more than 5 mm (a peak lost to a block edge: raycast's robust fits drop them).
Scatter scatter_against(const std::string& a, const std::string& b) {
  std::map<std::pair<long, std::string>, double> ref;
  const Table pa = read_csv(a + "/derived/rings/profiles.csv"), pb = read_csv(b + "/derived/rings/profiles.csv");
  const int fa = col(pa, "frame"), ra = col(pa, "ray"), va = col(pa, "radius_mm");
  const auto rank_a = frame_ranks(pa, fa);
  for (size_t i = 1; i < pa.size(); ++i)
    if (!pa[i][size_t(va)].empty()) ref[{rank_a.at(pa[i][size_t(fa)]), pa[i][size_t(ra)]}] = std::stod(pa[i][size_t(va)]);
  std::vector<double> d;
  const int fb = col(pb, "frame"), rb = col(pb, "ray"), vb = col(pb, "radius_mm");
  const auto rank_b = frame_ranks(pb, fb);
  for (size_t i = 1; i < pb.size(); ++i) {
    if (pb[i][size_t(vb)].empty()) continue;
    auto it = ref.find({rank_b.at(pb[i][size_t(fb)]), pb[i][size_t(rb)]});
    if (it != ref.end()) d.push_back(std::abs(std::stod(pb[i][size_t(vb)]) - it->second));
  }
  Scatter s;
  s.compared = d.size();
  if (d.empty()) return s;
  std::sort(d.begin(), d.end());
  s.median_mm = d[d.size() / 2];
  s.p90_mm = d[d.size() * 9 / 10];
  for (double x : d) s.over_5mm += x > 5;
  return s;
}

}  // namespace

TEST(VideoE2E, H264At2_5_10MbpsThroughIngestKeepsTheDiameterWithinOneMillimetre) {
  const std::string dep = simulated();
  ASSERT_FALSE(dep.empty());
  for (const char* r : kRates) ASSERT_TRUE(fs::exists(dep + "/video/left_" + std::string(r) + "mbps.mp4")) << r;
  test::TempDir tmp;
  // The PNG frames as rendered (a copy: the render is shared).
  const std::string png = tmp.file("png");
  fs::copy(dep, png, fs::copy_options::recursive);
  const Measured base = measure(png, dep);
  std::printf("PNG: %zu rings, worst mean-diameter error %.3f mm (mean %+.3f), valid rays %.1f %%\n", base.rings,
              base.worst_d, base.mean_d, base.mean_valid);
  EXPECT_LT(base.worst_d, 1.0);
  for (const char* r : kRates) {
    const std::string v = tmp.file(std::string("v") + r);
    auto in = test::run_tool("ingest", q(dep + "/video/left_" + std::string(r) + "mbps.mp4") + " " + q(v) + " --calib " +
                                           q(dep + "/calib/stereo.yml") + " --counter " +
                                           q(dep + "/video/counter.csv") + " --mask-box 0,0,198,33 --template " +
                                           q(dep + "/deployment.yml"));
    ASSERT_EQ(in.exit_code, 0) << in.err;
    EXPECT_EQ(read_csv(v + "/frames/frames.csv").size(), read_csv(dep + "/frames/frames.csv").size());
    const Measured m = measure(v, dep);
    const Scatter sc = scatter_against(png, v);
    std::printf("H.264 %s Mbit/s: %zu rings, worst mean-diameter error %.3f mm (mean %+.3f), valid rays %.1f %%; "
                "ray radius against PNG over %zu rays: median %.3f mm, 90 %% %.3f mm, %zu over 5 mm\n",
                r, m.rings, m.worst_d, m.mean_d, m.mean_valid, sc.compared, sc.median_mm, sc.p90_mm, sc.over_5mm);
    EXPECT_EQ(m.rings, base.rings) << r;
    EXPECT_LT(m.worst_d, 1.0) << r;
    EXPECT_GT(sc.compared, 5000u) << r;
    EXPECT_LT(sc.median_mm, 0.5) << r;
    EXPECT_LT(double(sc.over_5mm), 0.01 * double(sc.compared)) << r;
  }
}

TEST(VideoE2E, OverlayCounterReadByTesseract) {
  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install tesseract-ocr", "tesseract");
  const std::string dep = simulated();
  ASSERT_FALSE(dep.empty());
  test::TempDir tmp;
  const std::string v = tmp.file("v");
  // pipesim's overlay box for 960x540 frames (sim/video_out.hpp overlay_box).
  auto in = test::run_tool("ingest", q(dep + "/video/left_2mbps.mp4") + " " + q(v) + " --calib " +
                                         q(dep + "/calib/stereo.yml") + " --overlay-box 0,0,198,33 --template " +
                                         q(dep + "/deployment.yml"));
  ASSERT_EQ(in.exit_code, 0) << in.err;
  // Every accepted reading is the counter's (to its 1 mm display), and most frames are read.
  const Table enc = read_csv(v + "/odometry/encoder.csv"), counter = read_csv(dep + "/video/counter.csv");
  ASSERT_GE(2 * (enc.size() - 1), counter.size() - 1) << in.err;
  for (size_t i = 1; i < enc.size(); ++i) {
    size_t k = 1;
    while (k < counter.size() && std::abs(num(counter, k, "t_s") - num(enc, i, "t_s")) > 1e-3) ++k;
    ASSERT_LT(k, counter.size()) << "no counter row at t = " << enc[i][0];
    EXPECT_NEAR(num(enc, i, "distance_m"), num(counter, k, "distance_m"), 0.0006) << "t = " << enc[i][0];
  }
  std::printf("overlay: %zu of %zu frames read plausibly\n%s", enc.size() - 1, counter.size() - 1, in.err.c_str());
}

TEST(VideoE2E, VideoWithoutDistanceSourceOrWithoutReadableOverlayIsRefused) {
  const std::string dep = simulated();
  ASSERT_FALSE(dep.empty());
  test::TempDir tmp;
  const std::string video = dep + "/video/left_5mbps.mp4", base = " --calib " + q(dep + "/calib/stereo.yml") +
                                                                  " --template " + q(dep + "/deployment.yml");
  auto none = test::run_tool("ingest", q(video) + " " + q(tmp.file("a")) + base);
  EXPECT_EQ(none.exit_code, 1) << none.err;
  EXPECT_NE(none.err.find(video + ": no distance source for the video: --counter"), std::string::npos) << none.err;
  EXPECT_FALSE(fs::exists(tmp.file("a")));
  auto nocalib = test::run_tool("ingest", q(video) + " " + q(tmp.file("c")) + " --counter " +
                                              q(dep + "/video/counter.csv") + " --nominal-diameter-mm 445");
  EXPECT_EQ(nocalib.exit_code, 2) << nocalib.err;
  EXPECT_NE(nocalib.err.find("a video input needs --calib"), std::string::npos) << nocalib.err;
  if (!test::have_program("tesseract")) GTEST_SKIP() << "tesseract not on PATH: apt-get install tesseract-ocr";
  // A box on the pipe wall, not on the counter: frame 0 named, nothing published.
  auto wall = test::run_tool("ingest", q(video) + " " + q(tmp.file("b")) + base + " --overlay-box 400,200,120,40");
  EXPECT_EQ(wall.exit_code, 1) << wall.err;
  EXPECT_NE(wall.err.find(video + ": frame 0: the overlay box 400,200,120,40 reads '"), std::string::npos) << wall.err;
  EXPECT_NE(wall.err.find("frames read a plausible distance (at least half needed"), std::string::npos) << wall.err;
  EXPECT_FALSE(fs::exists(tmp.file("b")));
}

}}  // namespace PIPESCAN_TEST_UNIT
