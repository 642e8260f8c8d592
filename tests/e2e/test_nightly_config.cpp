// pipelines/nightly over a root whose pipescan.yml names the pipe's training runs, then its model
// (docs/layout.md#pipescanyml): the first night trains the model and runs pflocalise, fuseposes
// and raycast on the trajectory; the second does nothing; a changed training run retrains, a new
// model redoes what depends on it; a model of another pipe, one whose tags are not in the run, a
// missing model and poses that do not cover the frames are clear errors. The 5 m lab pipe with
// 15 frames at 2.00-2.05 m: a few seconds a night.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <algorithm>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

std::string lab_scene() { return test::read_file(test::source_dir() + "/samples/scenes/lab-rfid-5m.yml"); }

// The training run: the lab scene as tests/cli/test_pflocalise.cpp renders it (one render).
std::string training_run() { return test::cached_simulation("cfg-train", lab_scene(), "--seed 3"); }

// A survey of the same pipe with cameras (the field robot's: 125 deg lens, laser 300 mm ahead),
// frames only at 2.00-2.05 m.
std::string survey_run() {
  std::string text = lab_scene();
  const std::string off = "cameras:\n  frames: 0\n";
  const auto at = text.find(off);
  if (at == std::string::npos) return "";
  text.replace(at, off.size(), "cameras:\n  hfov_deg: 125\n  laser: { distance_mm: 300 }\n  fps: 30\n  frames: 1\n");
  return test::cached_simulation("cfg-survey", text,
                                 "--seed 4 --no-rgb --no-truth-maps --frames-from-m 2.0 --frames-to-m 2.05");
}

// The words of `s` sorted: the steps a night ran, whatever order -j2 ran them in.
std::string sorted(const std::string& s) {
  std::vector<std::string> w;
  std::istringstream in(s);
  for (std::string x; in >> x;) w.push_back(x);
  std::sort(w.begin(), w.end());
  std::string out;
  for (const std::string& x : w) out += (out.empty() ? "" : " ") + x;
  return out;
}

nlohmann::json read_json(const std::string& path) { return nlohmann::json::parse(test::read_file(path)); }

// The same bytes as a new file: a newer time, and the render cache's file (copied from) untouched.
void rewrite(const std::string& path) {
  const std::string bytes = test::read_file(path);
  fs::remove(path);
  test::write_file(path, bytes);
}

void write_config(const std::string& root, const std::string& entry) {
  test::write_file(root + "/pipescan.yml", "%YAML:1.0\n# the site's per-pipe configuration\npipes:\n"
                                           "  - pipe_id: \"LAB-RFID-5M\"\n" + entry +
                                           "    options:\n      report: { top: 5 }\n"
                                           "      align_scans: { min_thickness_mm: 1.5 }\n");
}

}  // namespace

TEST(NightlyConfig, RfidStepsRunOnceRedoOnANewModelAndRefuseBadModels) {
  const std::string train = training_run(), survey = survey_run();
  ASSERT_FALSE(train.empty());
  ASSERT_FALSE(survey.empty());
  test::TempDir t;
  const std::string root = t.file("root"), out = t.file("out");
  fs::create_directories(root + "/lab");
  fs::create_directories(root + "/survey");
  fs::copy(train, root + "/lab/train3", fs::copy_options::recursive);
  fs::copy(survey, root + "/survey/run4", fs::copy_options::recursive);
  write_config(root, "    train: [ lab/train3 ]\n");
  const std::string nightly = q(test::source_dir() + "/pipelines/nightly") + " " + q(root) + " --bin " +
                              q(test::bin_dir()) + " --out-root " + q(out);
  const std::string O = out + "/survey/run4", log = O + "/logs/nightly.log";
  auto steps = [&] {
    std::string s;
    const std::string text = test::read_file(log);
    const std::regex step("pipeline: ([a-z-]+) ->");
    for (auto it = std::sregex_iterator(text.begin(), text.end(), step);
         it != std::sregex_iterator(); ++it)
      s += (s.empty() ? "" : " ") + (*it)[1].str();
    return sorted(s);
  };

  // Night 1: the model trained from the training run, then the RFID steps.
  auto r = test::run_shell(nightly);
  ASSERT_EQ(r.exit_code, 0) << r.out << test::read_file(log);
  EXPECT_NE(r.out.find("nightly: 2 ok, 0 up to date, 0 failed"), std::string::npos) << r.out;
  for (const char* step : {"gptrain", "pflocalise", "fuseposes", "raycast", "report"})
    EXPECT_NE(steps().find(step), std::string::npos) << step << " not in: " << steps();
  const auto traj = test::read_csv(O + "/poses/trajectory.csv");
  ASSERT_GT(traj.size(), 10u);
  EXPECT_EQ(traj[traj.size() / 2][size_t(test::csv_col(traj, "source"))], "pf");
  const nlohmann::json pf = read_json(O + "/poses/pf.csv.meta.json");
  EXPECT_EQ(pf["summary"]["model_pipe_id"], "LAB-RFID-5M");
  EXPECT_EQ(pf["summary"]["model_pipe_check"], "match");
  EXPECT_EQ(read_json(O + "/rfid/gp_model.json")["pipe_id"], "LAB-RFID-5M");
  EXPECT_NE(read_json(O + "/rings/rings.csv.meta.json")["argv"].dump().find("trajectory.csv"), std::string::npos);
  EXPECT_NE(test::read_file(O + "/report.html").find("pflocalise (pf"), std::string::npos);
  EXPECT_EQ(read_json(O + "/report.html.meta.json")["options"]["top"], 5);
  // The training run is not localised by the model trained on it.
  EXPECT_NE(test::read_file(out + "/lab/train3/config.mk").find("a training run of the entry's model"), std::string::npos);
  EXPECT_FALSE(fs::exists(out + "/lab/train3/poses/pf.csv"));

  // Night 2: nothing to do.
  r = test::run_shell(nightly);
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("nightly: 0 ok, 2 up to date, 0 failed"), std::string::npos) << r.out;

  // A training run's reads changed: retrained, and everything on the poses redone.
  rewrite(root + "/lab/train3/rfid/reads.csv");
  r = test::run_shell(nightly);
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(steps(), sorted("gptrain pflocalise fuseposes raycast heatmap defects report"));

  // The pipe's model as a file: pflocalise and what follows are redone (not gptrain, not triangulate).
  fs::create_directories(root + "/models");
  fs::copy_file(O + "/rfid/gp_model.json", root + "/models/m.json");
  write_config(root, "    model: models/m.json\n");
  r = test::run_shell(nightly);
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(steps(), sorted("pflocalise fuseposes raycast heatmap defects report"));
  r = test::run_shell(nightly);
  EXPECT_NE(r.out.find("nightly: 0 ok, 2 up to date, 0 failed"), std::string::npos) << r.out;
  // A new model in its place.
  rewrite(root + "/models/m.json");
  r = test::run_shell(nightly);
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(steps(), sorted("pflocalise fuseposes raycast heatmap defects report"));

  // compare.mk with the same pipescan.yml (the survey against itself): the scans are up to date,
  // align-scans takes the entry's option; a second run does nothing.
  const std::string compare = "make -s -f " + q(test::source_dir() + "/pipelines/compare.mk") + " PRE=" +
                              q(root + "/survey/run4") + " POST=" + q(root + "/survey/run4") + " PRE_OUT=" + q(O) +
                              " POST_OUT=" + q(O) + " OUT=" + q(t.file("cmp")) + " BIN=" + q(test::bin_dir()) +
                              " CONFIG=" + q(root + "/pipescan.yml");
  r = test::run_shell(compare);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_EQ(r.out.find("pipeline: raycast"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("pipeline: align-scans"), std::string::npos) << r.out;
  EXPECT_EQ(read_json(t.file("cmp/align.json.meta.json"))["options"]["min-thickness-mm"], 1.5);
  r = test::run_shell(compare);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_EQ(r.out.find("pipeline:"), std::string::npos) << r.out;

  // Bad models: each a failed folder with the reason in its log, never an encoder fallback.
  const std::string good = test::read_file(root + "/models/m.json");
  test::write_file(root + "/models/m.json",
                   std::regex_replace(good, std::regex("\"pipe_id\": \"LAB-RFID-5M\""), "\"pipe_id\": \"WM-600-1187\""));
  r = test::run_shell(nightly);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("survey/run4: FAILED"), std::string::npos) << r.out;
  EXPECT_NE(test::read_file(log).find("trained on pipe_id 'WM-600-1187'"), std::string::npos) << test::read_file(log);
  test::write_file(root + "/models/m.json", std::regex_replace(good, std::regex("\"epc\": \"E2"), "\"epc\": \"AB"));
  r = test::run_shell(nightly);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(test::read_file(log).find("is of an (EPC, antenna) the model knows"), std::string::npos)
      << test::read_file(log);
  write_config(root, "    model: models/none.json\n");
  r = test::run_shell(nightly);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(test::read_file(log).find(root + "/models/none.json: no such file"), std::string::npos)
      << test::read_file(log);
  EXPECT_NE(test::read_file(log).find("pipescan.yml:5"), std::string::npos) << test::read_file(log);

  // Poses that stop before the last frame: raycast refuses them (a clamped track would stack rings).
  const auto frames = test::read_csv(root + "/survey/run4/frames/frames.csv");
  const double last_frame_s = std::stod(frames.back()[1]);
  std::string cut = "t_s,chainage_m,std_m\n";
  for (size_t i = 1; i < traj.size() && std::stod(traj[i][0]) < last_frame_s - 2.0; ++i)
    cut += traj[i][0] + "," + traj[i][1] + "," + traj[i][2] + "\n";
  test::write_file(t.file("cut.csv"), cut);
  r = test::run_tool("raycast", "--poses " + q(t.file("cut.csv")) + " " + q(root + "/survey/run4") + " " +
                                    q(O + "/points.ply") + " " + q(t.file("rings")));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("frames.csv:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("cut.csv's span"), std::string::npos) << r.err;
}

}}  // namespace PIPESCAN_TEST_UNIT
