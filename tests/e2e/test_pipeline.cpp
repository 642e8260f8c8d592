// The deployment pipeline (pipelines/deployment.mk) and pipelines/nightly on a short pipesim run
// (lab-445, 8 frames): make -n plans without running, a second make does nothing, -j2 gives the
// bytes of -j1, a make process group SIGKILLed mid-step and re-run gives every output of a clean
// run byte for byte (sidecars after the OUT prefix is normalised: they hold OUT in argv, inputs
// and output) with the kill's temp files removed, and nightly processes the good folders, reports the broken one and exits non-zero.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <regex>
#include <nlohmann/json.hpp>
#include <thread>

#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;
using test::read_file;
using test::run_shell;
using test::TempDir;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

std::string simulated() {
  const std::string scene = test::read_file(test::source_dir() + "/samples/scenes/lab-445.yml");
  return test::cached_simulation("pipeline", scene, "--seed 1 --frames-max 8");
}

std::string make_cmd(const std::string& dep, const std::string& out, const std::string& extra = "") {
  return "make -f " + q(test::source_dir() + "/pipelines/deployment.mk") + " DEPLOY=" + q(dep) + " OUT=" + q(out) +
         " BIN=" + q(test::bin_dir()) + " " + extra;
}

// Every file under `dir` but the logs (timings) and hidden files (temp files a kill leaves behind).
std::map<std::string, std::string> tree(const std::string& dir, size_t* hidden = nullptr) {
  std::map<std::string, std::string> files;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator(); ++it) {
    const std::string rel = fs::relative(it->path(), dir).generic_string();
    if (rel == "logs" && it->is_directory()) {
      it.disable_recursion_pending();
      continue;
    }
    if (!it->is_regular_file()) continue;
    if (it->path().filename().string()[0] == '.') {
      if (hidden) ++*hidden;
      continue;
    }
    std::string bytes = read_file(it->path().string());
    if (rel.size() > 10 && rel.compare(rel.size() - 10, 10, ".meta.json") == 0)
      bytes = std::regex_replace(bytes, std::regex(std::regex_replace(dir, std::regex(R"([.^$|()\[\]{}*+?\\])"), R"(\$&)")),
                                 "<OUT>");
    files[rel] = bytes;
  }
  return files;
}

void expect_same_tree(const std::string& a, const std::string& b, const std::string& what) {
  const auto ta = tree(a), tb = tree(b);
  std::vector<std::string> na, nb;
  for (auto& [k, v] : ta) na.push_back(k);
  for (auto& [k, v] : tb) nb.push_back(k);
  ASSERT_EQ(na, nb) << what;
  size_t differing = 0;
  for (auto& [k, v] : ta)
    if (tb.at(k) != v) {
      ++differing;
      ADD_FAILURE() << what << ": " << k << " differs";
    }
  EXPECT_EQ(differing, 0u) << what;
}

}  // namespace

TEST(Pipeline, DryRunThenFullRunThenNothingToDo) {
  const std::string dep = simulated();
  ASSERT_FALSE(dep.empty());
  TempDir t;
  const std::string out = t.file("out");

  // make -n: the plan, every step, and nothing run.
  auto plan = run_shell(make_cmd(dep, out, "-n"));
  ASSERT_EQ(plan.exit_code, 0) << plan.err;
  for (const char* tool : {"/checkdeploy' ", "/triangulate' ", "/raycast' ", "/heatmap' ", "/defects' ", "/report' "})
    EXPECT_NE(plan.out.find(tool), std::string::npos) << tool << "\n" << plan.out;
  // circles.csv comes from triangulate's pass (--circles), not from a second decode by fitcircle.
  EXPECT_NE(plan.out.find("--circles "), std::string::npos) << plan.out;
  EXPECT_EQ(plan.out.find("/fitcircle"), std::string::npos) << plan.out;
  EXPECT_FALSE(fs::exists(out));

  auto r = run_shell(make_cmd(dep, out, "-j2"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  for (const char* f : {"checkdeploy.txt", "points.ply", "circles.csv", "rings/rings.csv", "heatmap/sheet_001.png",
                        "pipe.vtk.meta.json", "defects.json", "ovality.csv", "report.html", "report.html.meta.json"})
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  for (const char* step : {"checkdeploy", "triangulate", "raycast", "heatmap", "defects", "report"}) {
    EXPECT_NE(r.out.find(std::string("pipeline: ") + step + " -> "), std::string::npos) << step;
    EXPECT_TRUE(fs::exists(out + "/logs/" + step + ".log")) << step;
  }
  const std::string html = read_file(out + "/report.html");
  EXPECT_NE(html.find("LAB-SW445"), std::string::npos);
  EXPECT_NE(html.find("data:image/png;base64,"), std::string::npos);
  // The report waited for circles.csv's sidecar too (listed under triangulate), and the
  // pipeline's circles.csv is the standalone fitcircle's, byte for byte.
  const size_t tri_row = html.find("<td>triangulate</td>");
  ASSERT_NE(tri_row, std::string::npos);
  EXPECT_NE(html.substr(tri_row, html.find("</tr>", tri_row) - tri_row).find("circles.csv"), std::string::npos);
  ASSERT_EQ(test::run_tool("fitcircle", "-q " + q(dep) + " " + q(t.file("fitcircle.csv"))).exit_code, 0);
  EXPECT_EQ(read_file(out + "/circles.csv"), read_file(t.file("fitcircle.csv")));

  // Up to date: make -q says so, make runs nothing.
  EXPECT_EQ(run_shell(make_cmd(dep, out, "-q")).exit_code, 0);
  auto again = run_shell(make_cmd(dep, out, "-j2"));
  EXPECT_EQ(again.exit_code, 0);
  EXPECT_NE(again.out.find("Nothing to be done"), std::string::npos) << again.out;
  EXPECT_EQ(again.out.find("pipeline:"), std::string::npos) << again.out;

  // A missing sidecar is redone with its output, and only what depends on it.
  fs::remove(out + "/report.html.meta.json");
  EXPECT_EQ(run_shell(make_cmd(dep, out, "-q")).exit_code, 1);
  auto one = run_shell(make_cmd(dep, out));
  EXPECT_EQ(one.exit_code, 0);
  EXPECT_NE(one.out.find("pipeline: report"), std::string::npos) << one.out;
  EXPECT_EQ(one.out.find("pipeline: defects"), std::string::npos) << one.out;
  EXPECT_TRUE(fs::exists(out + "/report.html.meta.json"));
  fs::remove(out + "/rings/rings.csv.meta.json");
  auto ray = run_shell(make_cmd(dep, out));
  EXPECT_EQ(ray.exit_code, 0);
  for (const char* step : {"raycast", "heatmap", "defects", "report"})
    EXPECT_NE(ray.out.find(std::string("pipeline: ") + step), std::string::npos) << step << "\n" << ray.out;
  EXPECT_EQ(ray.out.find("pipeline: triangulate"), std::string::npos) << ray.out;
  EXPECT_EQ(read_file(out + "/report.html"), html);
}

TEST(Pipeline, KilledRunRestartsToTheBytesOfACleanRun) {
  const std::string dep = simulated();
  ASSERT_FALSE(dep.empty());
  TempDir t;
  const std::string clean = t.file("clean"), serial = t.file("serial");
  auto r = run_shell(make_cmd(dep, clean, "-j2"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  // -j2 and -j1 give the same bytes.
  r = run_shell(make_cmd(dep, serial, "-j1"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  expect_same_tree(clean, serial, "-j1 vs -j2");

  // Sidecars: no clock time, and no path of the OUT folder once it is normalised.
  for (auto& [rel, bytes] : tree(clean))
    if (rel.find(".meta.json") != std::string::npos) {
      EXPECT_FALSE(std::regex_search(bytes, std::regex(R"(\d{4}-\d\d-\d\d[T ]\d\d:\d\d)"))) << rel;
      EXPECT_EQ(bytes.find(t.path()), std::string::npos) << rel;
    }

  // Kill the whole make process group (make and the running tool) as each step's log appears,
  // i.e. while that step runs, then re-run.
  size_t killed = 0;
  for (const char* step : {"triangulate", "raycast", "heatmap", "defects", "report"}) {
    const std::string out = t.file(std::string("killed-") + step);
    const std::string log = out + "/logs/" + step + ".log";
    const std::string cmd = make_cmd(dep, out, "-j2") + " > " + q(t.file(std::string(step) + ".make.out")) + " 2>&1";
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      setpgid(0, 0);
      execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    setpgid(pid, pid);  // both sides: no race with the kill below
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    int status = 0;
    bool done = false;
    while (!fs::exists(log) && std::chrono::steady_clock::now() < deadline) {
      if (waitpid(pid, &status, WNOHANG) == pid) {
        done = true;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (!done) {
      kill(-pid, SIGKILL);
      waitpid(pid, &status, 0);
      if (WIFSIGNALED(status)) ++killed;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the group's last members die
    size_t hidden = 0;
    if (fs::exists(out)) tree(out, &hidden);
    auto again = run_shell(make_cmd(dep, out, "-j2"));
    ASSERT_EQ(again.exit_code, 0) << step << ": " << again.out << again.err;
    std::cout << "killed at " << step << ": " << hidden << " temp file(s) left by the kill; re-run: "
              << std::count(again.out.begin(), again.out.end(), '\n') << " line(s)\n";
    expect_same_tree(clean, out, std::string("killed at ") + step);
    size_t left = 0;
    tree(out, &left);
    EXPECT_EQ(left, 0u) << "killed at " << step << ": the re-run left the kill's temp files";
  }
  EXPECT_GE(killed, 4u) << "make finished before most kills: the kill points were not reached";
}

TEST(Pipeline, NightlyProcessesGoodFoldersAndReportsTheBrokenOne) {
  const std::string dep = simulated();
  ASSERT_FALSE(dep.empty());
  TempDir t;
  const std::string root = t.file("root");
  fs::create_directories(root + "/a");
  fs::create_directories(root + "/b/c");
  fs::copy(dep, root + "/a/dep1", fs::copy_options::recursive);
  fs::copy(dep, root + "/b/c/dep2", fs::copy_options::recursive);  // depth 3
  fs::copy(dep, root + "/broken", fs::copy_options::recursive);
  const std::string frames = root + "/broken/frames/frames.csv", good_frames = read_file(frames);
  test::write_file(frames, std::regex_replace(good_frames, std::regex("\n3,[^\n]*"), "\n3,abc"));
  const std::string nightly = q(test::source_dir() + "/pipelines/nightly") + " " + q(root) + " --bin " +
                              q(test::bin_dir()) + " -j 2";

  auto r = run_shell(nightly);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("a/dep1: ok"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("b/c/dep2: ok"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("broken: FAILED"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("nightly: 2 ok, 0 up to date, 1 failed"), std::string::npos) << r.out;
  const std::string log = root + "/broken/derived/logs/nightly.log";
  EXPECT_NE(r.out.find("failed: broken (log: " + log + ")"), std::string::npos) << r.out;
  EXPECT_NE(read_file(log).find("frames.csv:"), std::string::npos);
  for (const char* d : {"/a/dep1", "/b/c/dep2"}) {
    EXPECT_TRUE(fs::exists(root + d + "/derived/report.html")) << d;
    EXPECT_TRUE(fs::exists(root + d + "/derived/logs/nightly.log")) << d;
  }
  EXPECT_FALSE(fs::exists(root + "/broken/derived/report.html"));
  EXPECT_EQ(read_file(root + "/a/dep1/derived/report.html"), read_file(root + "/b/c/dep2/derived/report.html"));

  // Second night: nothing to redo for the good ones; the broken one still fails.
  r = run_shell(nightly);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("a/dep1: up to date"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("b/c/dep2: up to date"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("nightly: 0 ok, 2 up to date, 1 failed"), std::string::npos) << r.out;

  // Repaired: processed, and the run succeeds.
  test::write_file(frames, good_frames);
  r = run_shell(nightly);
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("nightly: 1 ok, 2 up to date, 0 failed"), std::string::npos) << r.out;

  // Usage and empty roots.
  EXPECT_EQ(run_shell(q(test::source_dir() + "/pipelines/nightly")).exit_code, 2);
  EXPECT_EQ(run_shell(q(test::source_dir() + "/pipelines/nightly") + " " + q(t.file("nowhere"))).exit_code, 2);
  EXPECT_EQ(run_shell(nightly + " -j x").exit_code, 2);
  fs::create_directories(t.file("empty"));
  auto e = run_shell(q(test::source_dir() + "/pipelines/nightly") + " " + q(t.file("empty")) + " --bin " +
                     q(test::bin_dir()));
  EXPECT_EQ(e.exit_code, 1);
  EXPECT_NE(e.err.find("no deployment folder"), std::string::npos) << e.err;
}

// The pipeline's sheets carry the defects' outlines and ids: heatmap runs after defects with
// --defects. On the tilted run with a red bump (tests/data/scenes/still-tilted.yml, the RGB
// still test's render): the sheet's sidecar lists defects.json's ids, and the first defect's
// box (its left edge at its near chainage) is black on the pipeline's sheet and not on a sheet
// drawn without --defects. About 5 s CPU (the pipeline without the PDF) beside the shared
// render (about 6 s CPU, which the first of the two tests carries).
TEST(Pipeline, SheetsOutlineTheDefects) {
  const std::string scene = test::read_file(test::source_dir() + "/tests/data/scenes/still-tilted.yml");
  const std::string dep = test::cached_simulation("pipeline-tilted", scene, "--seed 1 --frames-from-m 0.40 --frames-to-m 0.52");
  ASSERT_FALSE(dep.empty());
  TempDir t;
  const std::string out = t.file("out");
  auto plan = run_shell(make_cmd(dep, out, "-n PDF=0"));
  ASSERT_EQ(plan.exit_code, 0) << plan.err;
  // defects before heatmap, and heatmap given its table.
  const size_t at_defects = plan.out.find("/defects' "), at_heatmap = plan.out.find("/heatmap' ");
  ASSERT_NE(at_heatmap, std::string::npos) << plan.out;
  EXPECT_LT(at_defects, at_heatmap) << plan.out;
  EXPECT_NE(plan.out.find("--defects '" + out + "/defects.json'"), std::string::npos) << plan.out;
  auto r = run_shell(make_cmd(dep, out, "-j2 PDF=0"));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;

  const nlohmann::json defects = nlohmann::json::parse(read_file(out + "/defects.json"));
  std::vector<int> ids;
  for (const auto& d : defects["defects"]) ids.push_back(d["id"].get<int>());
  ASSERT_FALSE(ids.empty()) << "the bump was not found";
  const nlohmann::json heat = nlohmann::json::parse(read_file(out + "/heatmap/sheet_001.png.meta.json"))["summary"];
  ASSERT_TRUE(heat.contains("outlined_defect_ids")) << heat.dump();
  EXPECT_EQ(heat["outlined_defect_ids"].get<std::vector<int>>(), ids);
  EXPECT_EQ(heat["outlined_defects"].get<size_t>(), ids.size());

  // The same sheet without --defects.
  const std::string plain = t.file("plain");
  auto h = test::run_tool("heatmap", "-q --no-exr --no-ply --no-vtk " + q(dep) + " " + q(out + "/rings") + " " + q(plain));
  ASSERT_EQ(h.exit_code, 0) << h.err;
  const cv::Mat3b with = test::imread(out + "/heatmap/sheet_001.png"), without = test::imread(plain + "/heatmap/sheet_001.png");
  ASSERT_FALSE(with.empty());
  ASSERT_EQ(with.size(), without.size());
  // One sheet spans the grid's rows (the cells' edges); the plot at (90, 74), 2000 x 720 px.
  const double step_m = heat["step_mm"].get<double>() / 1000;
  const double from = heat["chainage0_m"].get<double>() - step_m / 2, to = heat["chainage_end_m"].get<double>() + step_m / 2;
  const auto& e = defects["defects"][0]["extent"];
  const int x = 90 + int(std::floor((e["chainage_start_m"].get<double>() - from) / (to - from) * 2000)) - 1;
  const double c0 = e["clock_start_deg"].get<double>(), c1 = e["clock_end_deg"].get<double>();
  const int y = 74 + int(std::lround((c1 >= c0 ? (c0 + c1) / 2 : std::fmod(c0 + 360, 360)) / 360 * 720));
  auto black = [](const cv::Vec3b& c) { return c[0] < 40 && c[1] < 40 && c[2] < 40; };
  EXPECT_TRUE(black(with(y, x))) << "no outline at x " << x << ", y " << y;
  EXPECT_FALSE(black(without(y, x)));
  size_t differing = 0;
  for (int i = 0; i < with.rows; ++i)
    for (int j = 0; j < with.cols; ++j) differing += with(i, j) != without(i, j);
  EXPECT_GT(differing, 100u);
  std::cout << ids.size() << " defect(s) outlined; " << differing << " pixels differ from the sheet without them\n";
}

}}  // namespace PIPESCAN_TEST_UNIT
