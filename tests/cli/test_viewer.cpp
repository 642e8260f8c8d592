// The viewer tool on synthetic raycast output (map::write_synthetic_rings): the page is one
// self-contained file (the no-network policy, no URL, a hostile pipe_id escaped, the same bytes
// on a rerun), states its size per metre; pre/post mode with a compare folder; bad input (no
// rings, a compare folder of another pipe or of two other scans, no three.js) is a clear error
// and leaves no page; the pre/post page renders in headless Chromium without an error; the
// other scan follows align-scans' per-window shifts along the pipe.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/map/synthetic.hpp"
#include "pipescan/view/view_data.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;
using test::read_file;
using test::run_shell;
using test::run_tool;
using test::TempDir;
using test::write_file;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }
const char* kThree = "/usr/share/javascript/three/three.min.js";

// A 445 mm pipe over 1.0-1.6 m, rings every 4 mm, 180 rays; `liner_mm` thinner all round (the
// post scan of a lined pipe) and a 6 mm inward cosine bump peaking at 1.30 m, 90 deg.
void synthetic(const std::string& dep, const std::string& stage, double liner_mm, const std::string& pipe = "VIEW-1") {
  map::SyntheticRings s;
  s.pipe_id = pipe;
  s.stage = stage;
  s.date = stage == "pre" ? "2026-05-01" : "2026-05-06";
  s.rays = 180;
  for (int i = 0; i <= 150; ++i) s.ring_chainage_m.push_back(1.0 + 0.004 * i);
  s.radius_mm = [liner_mm](double ch, double clock) {
    const double r = 222.5 - liner_mm, pi = 3.14159265358979323846;
    if (std::abs(ch - 1.30) >= 0.02 || std::abs(clock - 90) >= 20) return r;
    return r - 6 * std::pow(std::cos(pi * (ch - 1.30) / 0.04), 2) * std::pow(std::cos(pi * (clock - 90) / 40), 2);
  };
  map::write_synthetic_rings(dep, dep + "/derived/rings", s);
}

// A stand-in for three.js where the browser is not used: the viewer only checks it names THREE.
std::string fake_three(const TempDir& t) {
  write_file(t.file("three.js"), "/* stand-in */ var THREE = {};\n");
  return t.file("three.js");
}

// align-scans' folder for a (pre) and b (post): the transform, a 3 mm thickness map with a thin
// strip, one thin spot.
void compare_folder(const std::string& dir, const std::string& a, const std::string& b, const std::string& pipe_a = "VIEW-1") {
  nlohmann::json j = {
      {"a", {{"deployment", a}, {"derived", a + "/derived"}, {"pipe_id", pipe_a}, {"stage", "pre"}, {"date", "2026-05-01"}}},
      {"b", {{"deployment", b}, {"derived", b + "/derived"}, {"pipe_id", "VIEW-1"}, {"stage", "post"}, {"date", "2026-05-06"}}},
      {"quantity", "liner thickness"},
      {"transform", {{"axial_shift_mm", 0.0}, {"roll_deg", 0.0}}},
      {"correlation", {{"verdict", "sharp"}}},
      {"spec", {{"min_thickness_mm", 2.5}, {"pass", false}}},
      {"thin_spots", {{{"id", 1}, {"chainage_start_m", 1.40}, {"chainage_end_m", 1.44}, {"clock_start_deg", 170},
                       {"clock_end_deg", 200}, {"area_mm2", 2300}, {"min_mm", 1.9}, {"mean_mm", 2.2},
                       {"centre_chainage_m", 1.42}, {"centre_clock_deg", 185}}}},
      {"defect_changes", nlohmann::json::array()}};
  write_file(dir + "/align.json", j.dump(1));
  std::string csv = "chainage_m";
  for (int c = 0; c < 180; ++c) csv += ",d_" + std::to_string(2 * c);
  csv += "\n";
  for (int i = 0; i <= 120; ++i) {
    const double ch = 1.0 + 0.005 * i;
    csv += std::to_string(ch);
    for (int c = 0; c < 180; ++c) csv += (ch >= 1.40 && ch <= 1.44 && 2 * c >= 170 && 2 * c <= 200) ? ",2" : ",3";
    csv += "\n";
  }
  write_file(dir + "/difference.csv", csv);
}

}  // namespace

TEST(ViewerCli, SelfContainedEscapedSizedAndDeterministic) {
  TempDir t;
  const std::string dep = t.file("dep");
  synthetic(dep, "survey", 0);
  std::string yml = read_file(dep + "/deployment.yml");
  yml = std::regex_replace(yml, std::regex("pipe_id: [^\n]*"), "pipe_id: '</script><b>x</b>'");
  write_file(dep + "/deployment.yml", yml);
  ASSERT_EQ(run_tool("defects", "-q " + q(dep) + " " + q(dep + "/derived/rings") + " " + q(dep + "/derived")).exit_code, 0);
  const std::string three = fake_three(t), html = t.file("v.html");
  auto r = run_tool("viewer", "--three-js " + q(three) + " " + q(dep) + " " + q(html));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string page = read_file(html);
  EXPECT_NE(page.find("<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; script-src "
                      "'unsafe-inline'; style-src 'unsafe-inline'; img-src data: blob:\">"),
            std::string::npos);
  EXPECT_FALSE(std::regex_search(page, std::regex(R"re((src|href)\s*=\s*["']?(https?:|//))re")));
  // The hostile id: escaped in the title, and "</" in the data block cannot close its <script>.
  EXPECT_NE(page.find("&lt;/script&gt;&lt;b&gt;x&lt;/b&gt;"), std::string::npos);
  EXPECT_NE(page.find("\\u003c/script>\\u003cb>x\\u003c/b>"), std::string::npos);
  EXPECT_EQ(page.find("'</script><b>"), std::string::npos);
  // The defect is in the embedded table; the sidecar states the size budget.
  EXPECT_NE(page.find("\"peak_chainage_m\""), std::string::npos);
  const nlohmann::json side = nlohmann::json::parse(read_file(html + ".meta.json"));
  const nlohmann::json& size = side["summary"]["size"];
  EXPECT_EQ(size["bytes"].get<size_t>(), page.size());
  EXPECT_GT(size["bytes_per_m"].get<double>(), 1000);
  EXPECT_GT(size["extrapolated_100m_mb"].get<double>(), 0);
  EXPECT_EQ(side["summary"]["rings"].get<int>(), 151);
  EXPECT_GE(side["summary"]["defects"].get<int>(), 1);
  // Same inputs, same bytes.
  ASSERT_EQ(run_tool("viewer", "-q --three-js " + q(three) + " " + q(dep) + " " + q(t.file("again.html"))).exit_code, 0);
  EXPECT_EQ(read_file(t.file("again.html")), page);
}

TEST(ViewerCli, BadInputIsAClearErrorAndNoPage) {
  TempDir t;
  const std::string dep = t.file("dep"), three = fake_three(t);
  synthetic(dep, "post", 3);
  // No rings.
  const std::string empty = t.file("empty-derived");
  fs::create_directories(empty);
  auto r = run_tool("viewer", "--three-js " + q(three) + " --derived-dir " + q(empty) + " " + q(dep) + " " + q(t.file("a.html")));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("rings/rings.csv"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no rings"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t.file("a.html")));
  // A compare folder of another pipe.
  const std::string pre = t.file("pre");
  synthetic(pre, "pre", 0, "OTHER-7");
  compare_folder(t.file("cmp"), pre, dep, "OTHER-7");
  r = run_tool("viewer", "--three-js " + q(three) + " " + q(dep) + " " + q(t.file("cmp")) + " " + q(t.file("b.html")));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("another pipe"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("OTHER-7"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("align.json"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t.file("b.html")));
  // A compare folder of two other scans of this pipe.
  const std::string other = t.file("other");
  synthetic(other, "survey", 0);
  compare_folder(t.file("cmp2"), t.file("x"), t.file("y"));
  r = run_tool("viewer", "--three-js " + q(three) + " " + q(other) + " " + q(t.file("cmp2")) + " " + q(t.file("c.html")));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("neither of its scans"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t.file("c.html")));
  // No compare folder at all there, no three.js, too many arguments.
  r = run_tool("viewer", "--three-js " + q(three) + " " + q(dep) + " " + q(t.file("none")) + " " + q(t.file("d.html")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no align.json"), std::string::npos) << r.err;
  r = run_tool("viewer", "--three-js " + q(t.file("missing/three.min.js")) + " " + q(dep) + " " + q(t.file("e.html")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("libjs-three"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t.file("e.html")));
  r = run_tool("viewer", q(dep) + " a b c");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  // The page may not overwrite the deployment's own inputs.
  r = run_tool("viewer", "--three-js " + q(three) + " " + q(dep) + " " + q(dep + "/deployment.yml"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
}

TEST(ViewerCli, PrePostPageInChromium) {
  TempDir t;
  const std::string pre = t.file("pre"), post = t.file("post"), cmp = t.file("cmp");
  synthetic(pre, "pre", 0);
  synthetic(post, "post", 3);
  compare_folder(cmp, pre, post);
  // fuseposes' trajectory: the pose source and its 1-sigma at the cursor come from it.
  std::string traj = "t_s,chainage_m,std_m,source,encoder_chainage_m\n";
  for (int i = 0; i <= 2000; ++i) traj += std::to_string(0.1 * i) + "," + std::to_string(0.02 * i) + ",0.004,pf+slam,0\n";
  write_file(post + "/derived/poses/trajectory.csv", traj);
  if (!fs::exists(kThree)) GTEST_SKIP() << "libjs-three absent (apt-get install libjs-three)";
  const std::string html = t.file("v.html");
  auto r = run_tool("viewer", q(post) + " " + q(cmp) + " " + q(html));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json side = nlohmann::json::parse(read_file(html + ".meta.json"));
  EXPECT_TRUE(side["summary"]["compare"].get<bool>());
  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install chromium", "chromium");
  // One page load at the bump (1.30 m): the cross-section shows it 6 mm inward at 90 deg.
  auto c = run_shell("timeout 120 chromium --headless --no-sandbox --use-gl=swiftshader --use-angle=swiftshader "
                     "--enable-unsafe-swiftshader --ignore-gpu-blocklist --window-size=1280,1700 --virtual-time-budget=10000 "
                     "--user-data-dir=" + q(t.file("profile")) + " --dump-dom " + q("file://" + html + "#chainage=1.30") +
                     " 2>/dev/null");
  ASSERT_EQ(c.exit_code, 0);
  const size_t at = c.out.find("<div id=\"state\"");
  ASSERT_NE(at, std::string::npos) << c.out.substr(0, 2000);
  const std::string st = c.out.substr(at, c.out.find('>', at) - at);
  EXPECT_NE(c.out.find("data-errors=\"0\""), std::string::npos) << std::regex_replace(c.out.substr(0, 600), std::regex("\n"), " ");
  EXPECT_NE(c.out.find("data-csp-violations=\"0\""), std::string::npos);
  EXPECT_NE(st.find("data-ready=\"1\""), std::string::npos) << st;
  EXPECT_NE(st.find("data-compare=\"1\""), std::string::npos) << st;
  EXPECT_NE(st.find("data-thin-spots=\"1\""), std::string::npos) << st;
  EXPECT_NE(st.find("data-chainage=\"1.3000\""), std::string::npos) << st;
  EXPECT_NE(st.find("data-pose-source=\"pf+slam (fuseposes trajectory)\""), std::string::npos) << st;
  EXPECT_NE(st.find("data-pose-sigma-mm=\"4.00\""), std::string::npos) << st;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(st, m, std::regex(R"re(data-xs-peak-clock-deg="([-0-9.]+)" data-xs-peak-dev-mm="([-0-9.]+)")re"))) << st;
  EXPECT_NEAR(std::stod(m[1]), 90, 2);
  EXPECT_NEAR(std::stod(m[2]), -6, 0.3);
}

namespace {

// b's pose source stretched against a: b's wall at a's chainage z shows at b's chainage
// z - s(z) / 1000 with s(z) = 50 (z - 1) mm (0 at 1.0 m, 30 mm at 1.6 m). Both scans have 8 mm
// inward bumps at 90 deg at (a's) 1.15 and 1.45 m; rings every 2 mm.
double stretch_mm(double z) { return 50 * (z - 1.0); }
void stretched_pair(const std::string& a, const std::string& b) {
  for (const std::string& dep : {a, b}) {
    const bool is_b = dep == b;
    map::SyntheticRings s;
    s.pipe_id = "VIEW-1";
    s.stage = is_b ? "post" : "pre";
    s.date = is_b ? "2026-05-06" : "2026-05-01";
    s.rays = 180;
    for (int i = 0; i <= 300; ++i) s.ring_chainage_m.push_back(1.0 + 0.002 * i);
    s.radius_mm = [is_b](double ch, double clock) {
      const double z = is_b ? (ch - 0.05) / 0.95 : ch, pi = 3.14159265358979323846;  // a's chainage of b's ch
      double r = 222.5;
      for (double at : {1.15, 1.45})
        if (std::abs(z - at) < 0.01 && std::abs(clock - 90) < 20)
          r -= 8 * std::pow(std::cos(pi * (z - at) / 0.02), 2) * std::pow(std::cos(pi * (clock - 90) / 40), 2);
      return r;
    };
    map::write_synthetic_rings(dep, dep + "/derived/rings", s);
  }
}
// align.json with the one shift at the stretch's mean (15 mm) and, when `applied`, 0.1 m windows
// on the stretch (and one refused window far off, which must be ignored).
void windows_align(const std::string& dir, const std::string& a, const std::string& b, bool applied) {
  nlohmann::json list = nlohmann::json::array();
  for (int k = 0; k <= 5; ++k) {
    const double c = 1.05 + 0.1 * k;
    list.push_back({{"chainage_m", c}, {"ok", true}, {"shift_mm", stretch_mm(c)}, {"sigma_mm", 0.5}});
    if (k == 2) list.push_back({{"chainage_m", c + 0.05}, {"ok", false}, {"shift_mm", 400.0}});
  }
  nlohmann::json j = {
      {"a", {{"deployment", a}, {"derived", a + "/derived"}, {"pipe_id", "VIEW-1"}, {"stage", "pre"}, {"date", "2026-05-01"}}},
      {"b", {{"deployment", b}, {"derived", b + "/derived"}, {"pipe_id", "VIEW-1"}, {"stage", "post"}, {"date", "2026-05-06"}}},
      {"transform", {{"axial_shift_mm", 15.0}, {"roll_deg", 0.0}}},
      {"windows", {{"applied", applied}, {"list", list}}}};
  write_file(dir + "/align.json", j.dump(1));
}
// Chainages (in this scan's frame) of the other scan's rings deepest at 90 deg, one per half.
std::vector<double> other_bumps(const view::CompareData& c) {
  const view::Profiles& p = c.other.profiles;
  int bin = 0;
  for (int k = 0; k < p.rays; ++k)
    if (std::abs(p.clock_deg[size_t(k)] - 90) < std::abs(p.clock_deg[size_t(bin)] - 90)) bin = k;
  std::vector<double> at(2, NAN), low(2, 0);
  for (size_t i = 0; i < c.other.rings.size(); ++i) {
    const double z = c.other.rings.chainage_m[i];
    const int half = z < 1.3 ? 0 : 1, d = p.deviation[i * size_t(p.rays) + size_t(bin)];
    if (d < low[size_t(half)]) low[size_t(half)] = d, at[size_t(half)] = z;
  }
  return at;
}

}  // namespace

TEST(ViewerCli, PrePostOverlayFollowsTheWindowShifts) {
  TempDir t;
  const std::string pre = t.file("pre"), post = t.file("post"), cmp = t.file("cmp");
  stretched_pair(pre, post);
  const view::ViewerOptions o;
  const auto meta_a = deploy::read_deployment_yml(pre + "/deployment.yml"),
             meta_b = deploy::read_deployment_yml(post + "/deployment.yml");
  // The one shift only: b's bumps land 7.5 mm off a's (the stretch is 7.5 mm under and over the mean there).
  windows_align(cmp, pre, post, false);
  std::vector<double> z = other_bumps(view::load_compare(cmp, pre, meta_a, o));
  EXPECT_NEAR(z[0], 1.1575, 0.0025);
  EXPECT_NEAR(z[1], 1.4425, 0.0025);
  // Windows applied: on a's, within a ring spacing.
  windows_align(cmp, pre, post, true);
  const view::CompareData on_a = view::load_compare(cmp, pre, meta_a, o);
  z = other_bumps(on_a);
  EXPECT_NEAR(z[0], 1.15, 0.0025);
  EXPECT_NEAR(z[1], 1.45, 0.0025);
  EXPECT_EQ(on_a.summary["windows"]["accepted"].get<int>(), 6);
  EXPECT_NEAR(on_a.summary["windows"]["shift_max_mm"].get<double>(), 27.5, 1e-9);
  EXPECT_NEAR(on_a.shift_at_mm(1.0), 2.5, 1e-9);  // constant before the first window
  EXPECT_NEAR(on_a.shift_at_mm(1.30), 15, 1e-9);
  // From b's side: a's bumps where b saw them (1.1425, 1.4275).
  z = other_bumps(view::load_compare(cmp, post, meta_b, o));
  EXPECT_NEAR(z[0], 1.1425, 0.0025);
  EXPECT_NEAR(z[1], 1.4275, 0.0025);
  // A window without its shift is an error naming the file.
  nlohmann::json j = nlohmann::json::parse(read_file(cmp + "/align.json"));
  j["windows"]["list"][1]["shift_mm"] = nullptr;
  write_file(cmp + "/align.json", j.dump(1));
  try {
    view::load_compare(cmp, pre, meta_a, o);
    ADD_FAILURE() << "no error for a window without its shift";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("align.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("shift_mm"), std::string::npos) << e.what();
  }
}

namespace {

// #state of each `state` action of tests/viewer/cdp_keys.mjs (real keys through CDP).
std::vector<nlohmann::json> press_keys(const TempDir& t, const std::string& url, const std::string& actions) {
  auto r = run_shell("timeout 150 node " + q(test::source_dir() + "/tests/viewer/cdp_keys.mjs") + " " + q(t.file("cdp")) +
                     " " + q(url) + " " + actions);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::vector<nlohmann::json> out;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);)
    if (!line.empty()) out.push_back(nlohmann::json::parse(line));
  return out;
}
double attr(const nlohmann::json& s, const std::string& k) {
  return s.contains(k) ? std::atof(s[k].get<std::string>().c_str()) : NAN;
}
std::vector<double> camera(const nlohmann::json& s) {
  std::vector<double> v;
  std::istringstream in(s.value("camera", ""));
  for (std::string x; std::getline(in, x, ',');) v.push_back(std::atof(x.c_str()));
  return v;
}

}  // namespace

// Every documented key (docs/viewer.md#keys-and-deep-links) pressed as a real key in headless
// Chromium: the cursor's chainage and ring, the defect picked, the heat-map window, and the 3-D
// camera (inside: on the axis 2.2 radii behind the cursor; outside: beside it), fly and stop.
TEST(ViewerCli, KeysAndFlyModeInChromium) {
  TempDir t;
  const std::string dep = t.file("dep");
  map::SyntheticRings s;
  s.pipe_id = "KEYS-1";
  s.rays = 180;
  for (int i = 0; i <= 400; ++i) s.ring_chainage_m.push_back(0.01 * i);  // 0-4 m, rings 10 mm apart
  map::write_synthetic_rings(dep, dep + "/derived/rings", s);
  nlohmann::json defects = nlohmann::json::array();
  for (int id : {1, 2}) {
    const double at = id == 1 ? 1.5 : 3.0;
    defects.push_back({{"id", id}, {"type", "dent"}, {"direction", "inward"}, {"severity", "minor"}, {"peak_chainage_m", at},
                       {"peak_clock_deg", 90}, {"peak_mm", -2},
                       {"extent", {{"chainage_start_m", at - 0.01}, {"chainage_end_m", at + 0.01}, {"clock_start_deg", 80},
                                   {"clock_end_deg", 100}, {"length_mm", 20}, {"arc_mm", 40}}}});
  }
  write_file(dep + "/derived/defects.json", nlohmann::json({{"defects", defects}, {"unmeasured", nlohmann::json::array()}}).dump());
  if (!fs::exists(kThree)) GTEST_SKIP() << "libjs-three absent (apt-get install libjs-three)";
  const std::string html = t.file("v.html");
  auto v = run_tool("viewer", "-q " + q(dep) + " " + q(html));
  ASSERT_EQ(v.exit_code, 0) << v.err;
  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install chromium nodejs", "chromium", "node");
  const auto st = press_keys(t, "file://" + html + "#chainage=2",
                             "state key:ArrowRight state key:ArrowLeft key:Shift+ArrowRight state key:Shift+ArrowLeft "
                             "key:PageDown state key:PageUp state key:End state key:Home state key:n state key:n state "
                             "key:p state key:o state key:i state key:+ state key:- state "
                             "key:f wait:1500 key:f state wait:500 state");
  ASSERT_EQ(st.size(), 16u);
  const double R = 0.2225;  // the pipe's radius (m)
  struct Want {
    double chainage, ring;
    const char* what;
  };
  const Want want[] = {{2.00, 2.00, "deep link"}, {2.01, 2.01, "-> next ring"}, {2.10, 2.10, "<- then Shift+->: 0.1 m"},
                       {3.00, 3.00, "Shift+<- then PgDn: 1 m"}, {2.00, 2.00, "PgUp"}, {4.00, 4.00, "End"},
                       {0.00, 0.00, "Home"}, {1.50, 1.50, "n: defect 1"}, {3.00, 3.00, "n: defect 2"},
                       {1.50, 1.50, "p: defect 1"}};
  for (size_t k = 0; k < std::size(want); ++k) {
    EXPECT_NEAR(attr(st[k], "chainage"), want[k].chainage, 1e-4) << want[k].what;
    EXPECT_NEAR(attr(st[k], "ring-chainage"), want[k].ring, 1e-4) << want[k].what;
    EXPECT_EQ(st[k].value("errors", ""), "0") << want[k].what << ": " << st[k].value("error-text", "");
    // Inside view: on the axis, 2.2 radii behind the cursor (the scene's z is minus the chainage).
    const auto cam = camera(st[k]);
    ASSERT_EQ(cam.size(), 3u) << want[k].what;
    EXPECT_NEAR(cam[0], 0, 1e-3);
    EXPECT_NEAR(cam[1], 0, 1e-3);
    EXPECT_NEAR(cam[2], -(want[k].chainage - 2.2 * R), 2e-3) << want[k].what;
  }
  EXPECT_EQ(st[7].value("selected-defect", ""), "1");
  EXPECT_EQ(st[8].value("selected-defect", ""), "2");
  EXPECT_EQ(st[9].value("selected-defect", ""), "1");
  // o: outside, 5 radii from the cursor at azimuth 0.9 rad and elevation 0.35 rad; i: back inside.
  EXPECT_EQ(st[10].value("view", ""), "outside");
  auto cam = camera(st[10]);
  ASSERT_EQ(cam.size(), 3u);
  EXPECT_NEAR(cam[0], 5 * R * std::cos(0.35) * std::sin(0.9), 2e-3);
  EXPECT_NEAR(cam[1], 5 * R * std::sin(0.35), 2e-3);
  EXPECT_NEAR(cam[2], -1.5 + 5 * R * std::cos(0.35) * std::cos(0.9), 2e-3);
  EXPECT_EQ(st[11].value("view", ""), "inside");
  EXPECT_NEAR(camera(st[11]).at(2), -(1.5 - 2.2 * R), 2e-3);
  // +: the heat-map window halved (2 m -> 1 m, centred on the cursor), -: doubled back.
  EXPECT_EQ(st[11].value("heat-window", ""), "0.5000,2.0000");
  EXPECT_EQ(st[12].value("heat-window", ""), "1.0000,1.0000");
  EXPECT_EQ(st[13].value("heat-window", ""), "0.5000,2.0000");
  // f, 1.5 s, f: the cursor flew downstream (0.4 m/s on a 4 m pipe) with the camera, then stopped.
  const double flown = attr(st[14], "chainage");
  EXPECT_GT(flown, 1.52);
  EXPECT_LT(flown, 1.5 + 0.4 * 3);
  EXPECT_NEAR(camera(st[14]).at(2), -(flown - 2.2 * R), 2e-3);
  EXPECT_EQ(st[15].value("chainage", ""), st[14].value("chainage", ""));
  EXPECT_EQ(st[15].value("errors", ""), "0") << st[15].value("error-text", "");
}

}}  // namespace PIPESCAN_TEST_UNIT
