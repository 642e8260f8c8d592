// The viewer tool on synthetic raycast output (map::write_synthetic_rings): the page is one
// self-contained file (the no-network policy, no URL, a hostile pipe_id escaped, the same bytes
// on a rerun), states its size per metre; pre/post mode with a compare folder; bad input (no
// rings, a compare folder of another pipe or of two other scans, no three.js) is a clear error
// and leaves no page; the pre/post page renders in headless Chromium without an error.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>

#include "pipescan/map/synthetic.hpp"
#include "test_support.hpp"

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
