// The viewer page in a real browser (Debian's headless Chromium, WebGL through SwiftShader), driven
// by its deep links: on the defects-445 scene (the render DefectsE2E shares) the 3-D pane is not
// blank, a defect's deep link (the defect list's own click handler) puts the cursor at the
// defect and the cross-section shows it at its clock and height, the frames shown are those of the
// ring nearest the cursor, no script error, no blocked or network request; pre/post mode on
// align-scans' real output; through the pipeline (`make ... viewer` on the lab-445 8-frame render
// the Pipeline tests share) with RGB frames and a key pressed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <regex>

#include <opencv2/imgproc.hpp>

#include <nlohmann/json.hpp>

#include "pipescan/io/png.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;
using test::read_csv;
using test::run_shell;
using test::TempDir;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }
const auto col = test::csv_col;

// The defects scene with triangulate and raycast, exactly as DefectsE2E prepares it (one render).
std::string defects_scene() {
  const std::string text = test::read_file(test::source_dir() + "/tests/data/scenes/defects-445.yml");
  return test::cached_simulation("defects-defects-445", text, "--seed 1 --no-rgb", {"pipesim", "triangulate", "raycast"},
                                 [](const std::string& dir) {
                                   auto t = test::run_tool("triangulate", "-q '" + dir + "' '" + dir + "/derived/points.ply'");
                                   if (t.exit_code != 0) ADD_FAILURE() << "triangulate failed: " << t.err;
                                   if (t.exit_code != 0) return false;
                                   auto r = test::run_tool("raycast", "-q '" + dir + "' '" + dir + "/derived/points.ply' '" +
                                                                          dir + "/derived/rings'");
                                   if (r.exit_code != 0) ADD_FAILURE() << "raycast failed: " << r.err;
                                   return r.exit_code == 0;
                                 });
}

std::string chromium(const TempDir& t, const std::string& what, const std::string& extra, const std::string& url) {
  return "timeout 120 chromium --headless --no-sandbox --use-gl=swiftshader --use-angle=swiftshader --enable-unsafe-swiftshader "
         "--ignore-gpu-blocklist --hide-scrollbars --window-size=1280,1700 --virtual-time-budget=10000 "
         "--user-data-dir=" + q(t.file("chromium-" + what)) + " " + extra + " " + q(url) + " 2>" + q(t.file(what + ".err"));
}

// The data-* attributes of the page's #state element and of <html> (errors) in a --dump-dom.
std::map<std::string, std::string> page_state(const std::string& dom) {
  std::map<std::string, std::string> out;
  std::regex attr(R"re(data-([a-z0-9-]+)="([^"]*)")re");
  for (const std::string tag : {"<html", "<div id=\"state\""}) {
    const size_t at = dom.find(tag);
    if (at == std::string::npos) continue;
    const std::string open = dom.substr(at, dom.find('>', at) - at);
    for (std::sregex_iterator it(open.begin(), open.end(), attr), e; it != e; ++it) out[(*it)[1]] = (*it)[2];
  }
  return out;
}

struct Browsed {
  std::map<std::string, std::string> state;
  std::string dom, netlog;
};
// --dump-dom of the page at `hash`, with Chromium's network log.
Browsed browse(const TempDir& t, const std::string& html, const std::string& hash, const std::string& what) {
  Browsed b;
  const std::string net = t.file(what + ".netlog.json");
  auto r = run_shell(chromium(t, what, "--log-net-log=" + q(net) + " --dump-dom", "file://" + html + hash));
  EXPECT_EQ(r.exit_code, 0) << test::read_file(t.file(what + ".err"));
  b.dom = r.out;
  b.state = page_state(r.out);
  if (fs::exists(net)) b.netlog = test::read_file(net);
  return b;
}

double num(const std::map<std::string, std::string>& s, const std::string& k) {
  auto it = s.find(k);
  if (it == s.end()) {
    ADD_FAILURE() << "no data-" << k;
    return NAN;
  }
  return std::atof(it->second.c_str());
}

// Every request the page made: Chromium's net log has each request's start with its initiator;
// the browser's own background requests (update checks, ...) have none ("not an origin").
std::vector<std::string> network_requests(const std::string& netlog) {
  std::vector<std::string> out;
  const std::string key = "\"initiator\":\"";
  for (size_t at = netlog.find(key); at != std::string::npos; at = netlog.find(key, at + 1)) {
    const size_t from = at + key.size();
    const std::string initiator = netlog.substr(from, netlog.find('"', from) - from);
    if (initiator == "not an origin") continue;
    const size_t u = netlog.find("\"url\":\"", from);  // the same event's params, after the initiator
    out.push_back(initiator + " -> " + (u == std::string::npos ? std::string("?") : netlog.substr(u + 7, 120)));
  }
  return out;
}

// The ring nearest chainage c, in the page's order (by chainage, stable; ties: the lower).
long nearest_frame(const test::CsvTable& rings, double c) {
  std::vector<std::pair<double, long>> v;
  for (size_t i = 1; i < rings.size(); ++i)
    v.push_back({std::stod(rings[i][size_t(col(rings, "chainage_m"))]), std::stol(rings[i][0])});
  std::stable_sort(v.begin(), v.end(), [](auto& a, auto& b) { return a.first < b.first; });
  size_t best = 0;
  for (size_t i = 1; i < v.size(); ++i)
    if (std::abs(v[i].first - c) < std::abs(v[best].first - c)) best = i;
  return v.empty() ? -1 : v[best].second;
}

void expect_clean(const Browsed& b, const std::string& what) {
  EXPECT_EQ(b.state.count("ready") ? b.state.at("ready") : "", "1") << what << ": the page did not finish";
  EXPECT_EQ(num(b.state, "errors"), 0) << what << ": " << (b.state.count("error-text") ? b.state.at("error-text") : "");
  EXPECT_EQ(num(b.state, "csp-violations"), 0) << what;
  EXPECT_FALSE(b.netlog.empty()) << what << ": no network log to check";
  const auto req = network_requests(b.netlog);
  EXPECT_TRUE(req.empty()) << what << ": " << req.size() << " network request(s), first " << (req.empty() ? "" : req[0]);
}

}  // namespace

TEST(ViewerE2E, DefectSceneInChromium) {
  const std::string dep = defects_scene();
  ASSERT_FALSE(dep.empty());
  TempDir t;
  const std::string derived = t.file("derived");
  fs::create_directories(derived);
  fs::copy(dep + "/derived/rings", derived + "/rings", fs::copy_options::recursive);
  ASSERT_EQ(test::run_tool("defects", "-q " + q(dep) + " " + q(derived + "/rings") + " " + q(derived)).exit_code, 0);
  const std::string html = t.file("viewer.html");
  auto v = test::run_tool("viewer", "--still-spacing-m 0 --derived-dir " + q(derived) + " " + q(dep) + " " + q(html));
  if (v.exit_code != 0 && !fs::exists("/usr/share/javascript/three/three.min.js"))
    GTEST_SKIP() << "libjs-three absent (apt-get install libjs-three): " << v.err;
  ASSERT_EQ(v.exit_code, 0) << v.err;
  std::printf("%s", v.err.c_str());
  const std::string page = test::read_file(html);
  EXPECT_NE(page.find("default-src 'none'; script-src 'unsafe-inline'"), std::string::npos);
  EXPECT_FALSE(std::regex_search(page, std::regex(R"re((src|href)\s*=\s*["']?(https?:|//))re")));
  EXPECT_TRUE(fs::exists(html + ".meta.json"));

  // The largest defect (the scene's 15 mm bump at 0.600 m, 110 deg).
  const test::CsvTable defects = read_csv(derived + "/defects.csv"), rings = read_csv(dep + "/derived/rings/rings.csv");
  ASSERT_GT(defects.size(), 1u);
  size_t big = 1;
  for (size_t i = 2; i < defects.size(); ++i)
    if (std::abs(std::stod(defects[i][size_t(col(defects, "peak_mm"))])) >
        std::abs(std::stod(defects[big][size_t(col(defects, "peak_mm"))])))
      big = i;
  const std::string id = defects[big][0];
  const double peak_ch = std::stod(defects[big][size_t(col(defects, "peak_chainage_m"))]);
  const double peak_clock = std::stod(defects[big][size_t(col(defects, "peak_clock_deg"))]);
  const double peak_mm = std::stod(defects[big][size_t(col(defects, "peak_mm"))]);
  ASSERT_NEAR(peak_ch, 0.600, 0.03);
  ASSERT_NEAR(peak_clock, 110, 10);

  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install chromium", "chromium");
  // The defect's deep link runs the list's click handler: the cursor moves to the defect.
  const Browsed b = browse(t, html, "#defect=" + id, "defect");
  expect_clean(b, "#defect=" + id);
  EXPECT_EQ(b.state.count("selected-defect") ? b.state.at("selected-defect") : "", id);
  EXPECT_NEAR(num(b.state, "chainage"), peak_ch, 1e-3);
  // The cross-section there: its largest deviation at the defect's clock and height.
  EXPECT_NEAR(std::remainder(num(b.state, "xs-peak-clock-deg") - peak_clock, 360.0), 0, 6);
  EXPECT_NEAR(num(b.state, "xs-peak-dev-mm"), peak_mm, 2.0);
  EXPECT_NEAR(std::abs(num(b.state, "xs-peak-dev-mm")), 15, 3.0);  // the scene's 15 mm bump
  // The IR frame shown is the one of the ring nearest the cursor (every frame embedded).
  EXPECT_EQ(long(num(b.state, "still-ir-frame")), nearest_frame(rings, num(b.state, "chainage")));
  EXPECT_EQ(long(num(b.state, "ring-frame")), nearest_frame(rings, num(b.state, "chainage")));
  EXPECT_EQ(b.state.count("still-rgb-frame") ? b.state.at("still-rgb-frame") : "", "none");  // --no-rgb render
  EXPECT_GT(num(b.state, "gl-variance"), 20) << "the 3-D pane drew nothing";

  // The defect's own measure in the cross-section: the largest deviation inside its clock extent.
  EXPECT_NEAR(std::remainder(num(b.state, "xs-defect-clock-deg") - peak_clock, 360.0), 0, 6);
  EXPECT_NEAR(num(b.state, "xs-defect-dev-mm"), peak_mm, 2.0);

  // The 8 mm bump across 12 o'clock (truth 0.550 m, 358 deg): its extent wraps; outside view.
  size_t seam = 0;
  for (size_t i = 1; i < defects.size(); ++i)
    if (std::abs(std::stod(defects[i][size_t(col(defects, "peak_chainage_m"))]) - 0.55) < 0.02 &&
        std::abs(std::remainder(std::stod(defects[i][size_t(col(defects, "peak_clock_deg"))]) - 358, 360.0)) < 10)
      seam = i;
  ASSERT_GT(seam, 0u) << "no defect found at the seam bump";
  const double seam_ch = std::stod(defects[seam][size_t(col(defects, "peak_chainage_m"))]);
  const Browsed c = browse(t, html, "#defect=" + defects[seam][0] + "&view=outside", "seam");
  expect_clean(c, "#defect (seam)");
  EXPECT_NEAR(num(c.state, "chainage"), seam_ch, 1e-3);
  EXPECT_NEAR(std::remainder(num(c.state, "xs-defect-clock-deg") -
                                 std::stod(defects[seam][size_t(col(defects, "peak_clock_deg"))]), 360.0), 0, 6);
  EXPECT_NEAR(num(c.state, "xs-defect-dev-mm"), std::stod(defects[seam][size_t(col(defects, "peak_mm"))]), 2.0);
  EXPECT_NEAR(std::abs(num(c.state, "xs-defect-dev-mm")), 8, 2.0);  // the scene's 8 mm bump
  EXPECT_EQ(long(num(c.state, "still-ir-frame")), nearest_frame(rings, seam_ch));
  EXPECT_EQ(c.state.count("view") ? c.state.at("view") : "", "outside");
  // A chainage deep link between rings: the screenshot's 3-D area is not blank.
  const double mid = 0.5 * (peak_ch + 0.55);
  const std::string png = t.file("shot.png");
  auto shot = run_shell(chromium(t, "shot", "--screenshot=" + q(png), "file://" + html + "#chainage=" + std::to_string(mid)));
  ASSERT_EQ(shot.exit_code, 0) << test::read_file(t.file("shot.err"));
  const cv::Mat img = io::read_image(png);
  int x = 0, y = 0, w = 0, h = 0;
  ASSERT_EQ(std::sscanf(c.state.count("canvas-rect") ? c.state.at("canvas-rect").c_str() : "", "%d,%d,%d,%d", &x, &y, &w, &h), 4);
  ASSERT_TRUE(w > 50 && h > 50 && x + w <= img.cols && y + h <= img.rows) << x << "," << y << " " << w << "x" << h;
  cv::Mat grey;
  cv::cvtColor(img(cv::Rect(x, y, w, h)), grey, img.channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
  cv::Scalar mean, sd;
  cv::meanStdDev(grey, mean, sd);
  std::printf("3-D pane in the screenshot: %dx%d at %d,%d, grey mean %.1f, sd %.1f\n", w, h, x, y, mean[0], sd[0]);
  EXPECT_GT(sd[0], 10) << "the screenshot's 3-D pane is blank";
}

// Pre/post mode on align-scans' real output: the defects scan against itself (thickness 0, so
// the whole wall is one thin spot under the default spec).
TEST(ViewerE2E, PrePostOnAlignScansOutput) {
  const std::string dep = defects_scene();
  ASSERT_FALSE(dep.empty());
  if (!fs::exists("/usr/share/javascript/three/three.min.js")) GTEST_SKIP() << "libjs-three absent (apt-get install libjs-three)";
  TempDir t;
  const std::string cmp = t.file("cmp");
  auto a = test::run_tool("align-scans", "-q " + q(dep) + " " + q(dep) + " " + q(cmp));
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const std::string html = t.file("viewer.html");
  auto v = test::run_tool("viewer", q(dep) + " " + q(cmp) + " " + q(html));
  ASSERT_EQ(v.exit_code, 0) << v.err;
  std::printf("%s", v.err.c_str());
  const size_t spots = nlohmann::json::parse(test::read_file(cmp + "/align.json"))["thin_spots"].size();
  ASSERT_GE(spots, 1u);
  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install chromium", "chromium");
  const Browsed b = browse(t, html, "#chainage=0.6", "prepost");
  expect_clean(b, "pre/post");
  EXPECT_EQ(b.state.count("compare") ? b.state.at("compare") : "", "1");
  EXPECT_EQ(long(num(b.state, "thin-spots")), long(spots));
  EXPECT_GT(num(b.state, "gl-variance"), 20);
}

TEST(ViewerE2E, PipelineTargetWithRgbAndIrFrames) {
  const std::string scene = test::read_file(test::source_dir() + "/samples/scenes/lab-445.yml");
  const std::string dep = test::cached_simulation("pipeline", scene, "--seed 1 --frames-max 8");
  ASSERT_FALSE(dep.empty());
  if (!fs::exists("/usr/share/javascript/three/three.min.js")) GTEST_SKIP() << "libjs-three absent (apt-get install libjs-three)";
  TempDir t;
  const std::string out = t.file("out");
  auto r = run_shell("make -f " + q(test::source_dir() + "/pipelines/deployment.mk") + " DEPLOY=" + q(dep) + " OUT=" + q(out) +
                     " BIN=" + q(test::bin_dir()) + " VIEWER_FLAGS='--still-spacing-m 0' viewer");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("pipeline: viewer -> "), std::string::npos) << r.out;
  const std::string html = out + "/viewer.html";
  ASSERT_TRUE(fs::exists(html));
  ASSERT_TRUE(fs::exists(html + ".meta.json"));
  EXPECT_NE(test::read_file(html + ".meta.json").find("\"fixed_bytes\""), std::string::npos);
  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install chromium", "chromium");
  const test::CsvTable rings = read_csv(out + "/rings/rings.csv");
  ASSERT_GT(rings.size(), 3u);
  const double c = std::stod(rings[rings.size() / 2][size_t(col(rings, "chainage_m"))]) + 0.0004;
  // The keyboard: one ring on from the ring nearest c (by chainage order).
  const Browsed b = browse(t, html, "#chainage=" + std::to_string(c) + "&keys=ArrowRight", "lab");
  expect_clean(b, "lab #chainage");
  std::vector<std::pair<double, long>> order;
  for (size_t i = 1; i < rings.size(); ++i) order.push_back({std::stod(rings[i][size_t(col(rings, "chainage_m"))]), std::stol(rings[i][0])});
  std::stable_sort(order.begin(), order.end(), [](auto& x, auto& y) { return x.first < y.first; });
  const long near = nearest_frame(rings, c);
  size_t k = 0;
  while (k < order.size() && order[k].second != near) ++k;
  ASSERT_LT(k + 1, order.size());
  const long frame = order[k + 1].second;
  EXPECT_EQ(long(num(b.state, "ring-frame")), frame);
  EXPECT_EQ(long(num(b.state, "still-ir-frame")), frame);
  EXPECT_EQ(long(num(b.state, "still-rgb-frame")), frame);
  // With colour frames the pipeline's vo step runs fuseposes: the rings are placed on its
  // trajectory, whose main source is the encoder.
  EXPECT_EQ(b.state.count("pose-source") ? b.state.at("pose-source") : "", "encoder (fuseposes trajectory)");
  EXPECT_GT(num(b.state, "gl-variance"), 20);
}

}}  // namespace PIPESCAN_TEST_UNIT
