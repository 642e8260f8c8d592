// pipescan.yml (docs/layout.md#pipescanyml) through pipescan-config and deployment.mk: the
// fragment and its stamps, the folder's file over the site's, every hostile or wrong value refused
// with file and line before make reads anything of it, and a gptrain model's pipe id checked by
// pflocalise.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <string>

#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

const char* kMeta =
    "%YAML:1.0\npipe_id: \"WM-600-0042\"\nstage: \"survey\"\ndate: \"2026-11-03\"\nnominal_diameter_mm: 600\n"
    "start_chainage_m: 0\ndirection: 1\n";

// root/pipescan.yml, root/dep (a deployment.yml only), root/models/m.json.
struct Site {
  test::TempDir t;
  std::string root = t.file("root"), dep = root + "/dep", yml = root + "/pipescan.yml", out = t.file("out");
  Site() {
    test::write_file(dep + "/deployment.yml", kMeta);
    test::write_file(root + "/models/m.json", "{}\n");
  }
  test::RunResult config(const std::string& text) {
    test::write_file(yml, text);
    return test::run_tool("pipescan-config", "--site " + q(yml) + " " + q(dep) + " " + q(out + "/config.mk"));
  }
  std::string mk() const { return test::read_file(out + "/config.mk"); }
};

const std::string kHead = "%YAML:1.0\n# site\npipes:\n  - pipe_id: \"WM-600-0042\"\n";

}  // namespace

TEST(PipescanConfig, FragmentStampsAndTheFolderOverTheSite) {
  Site s;
  // A comment after an unquoted value is no part of it.
  auto r = s.config(kHead + "    model: models/m.json   # the pipe's model\n    options:\n      defects: { severe_pct: 4, moderate-pct: 1.5 }\n"
                            "      report:\n        top: 20\n      heatmap: { no_png: true, reference: nominal }\n"
                            "  - pipe_id: \"OTHER\"\n    train: [ a, b ]\n");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string mk = s.mk();
  EXPECT_NE(mk.find("CFG_MODEL := " + s.root + "/models/m.json\n"), std::string::npos) << mk;
  EXPECT_NE(mk.find("CFG_DEFECTS_FLAGS := --severe-pct 4 --moderate-pct 1.5\n"), std::string::npos) << mk;
  EXPECT_NE(mk.find("CFG_REPORT_FLAGS := --top 20\n"), std::string::npos) << mk;
  EXPECT_NE(mk.find("CFG_HEATMAP_FLAGS := --no-png --reference nominal\n"), std::string::npos) << mk;
  EXPECT_NE(mk.find("CFG_TRAIN := \n"), std::string::npos) << mk;
  EXPECT_NE(mk.find("CFG_MODEL_WHERE := " + s.yml + " line 5\n"), std::string::npos) << mk;
  EXPECT_NE(test::read_file(s.out + "/config/pflocalise.flags").find("model " + s.root + "/models/m.json"),
            std::string::npos);
  EXPECT_TRUE(fs::exists(s.out + "/config.mk.meta.json"));

  // Rewritten with other options of defects only: only defects' stamp changes.
  const auto stamp_time = [&](const std::string& tool) { return fs::last_write_time(s.out + "/config/" + tool + ".flags"); };
  const auto report_t = stamp_time("report"), defects_t = stamp_time("defects");
  fs::last_write_time(s.out + "/config/report.flags", report_t - std::chrono::seconds(10));
  fs::last_write_time(s.out + "/config/defects.flags", defects_t - std::chrono::seconds(10));
  r = s.config(kHead + "    model: models/m.json\n    options:\n      defects: { severe_pct: 5 }\n"
                       "      report: { top: 20 }\n      heatmap: { no_png: true, reference: nominal }\n");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(stamp_time("report"), report_t - std::chrono::seconds(10));
  EXPECT_GT(stamp_time("defects"), defects_t - std::chrono::seconds(10));

  // The deployment's own pipescan.yml: its options over the site's, its model source instead.
  test::write_file(s.root + "/models/n.json", "{}\n");
  test::write_file(s.dep + "/pipescan.yml", "%YAML:1.0\npipes:\n  - pipe_id: \"WM-600-0042\"\n    model: ../models/n.json\n"
                                            "    options:\n      defects: { severe_pct: 6 }\n      heatmap: { no_png: false }\n");
  r = test::run_tool("pipescan-config", "--site " + q(s.yml) + " " + q(s.dep) + " " + q(s.out + "/config.mk"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(s.mk().find("CFG_MODEL := " + s.root + "/models/n.json\n"), std::string::npos) << s.mk();
  EXPECT_NE(s.mk().find("CFG_DEFECTS_FLAGS := --severe-pct 6\n"), std::string::npos) << s.mk();
  EXPECT_NE(s.mk().find("CFG_HEATMAP_FLAGS := --reference nominal\n"), std::string::npos) << s.mk();
  EXPECT_NE(s.mk().find("CFG_REPORT_FLAGS := --top 20\n"), std::string::npos) << s.mk();
  fs::remove(s.dep + "/pipescan.yml");

  // No entry for the pipe: empty variables, said.
  r = s.config("%YAML:1.0\npipes:\n  - pipe_id: \"OTHER\"\n    model: models/m.json\n");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(s.mk().find("CFG_ENTRY := \n"), std::string::npos) << s.mk();
  EXPECT_NE(s.mk().find("CFG_MODEL := \n"), std::string::npos) << s.mk();
  EXPECT_NE(r.err.find("has no entry"), std::string::npos) << r.err;
}

// Every wrong or hostile value: exit 1 naming pipescan.yml and the line, no fragment written.
TEST(PipescanConfig, BadAndHostileValuesAreRefusedWithFileAndLine) {
  Site s;
  const struct {
    std::string entry;
    int line;
    std::string what;
  } cases[] = {
      {"    modle: models/m.json\n", 5, "unknown key 'pipes[0].modle' (did you mean 'pipes[0].model'?)"},
      {"    model: \"models/$(shell touch pwned).json\"\n", 5, "cannot carry this path safely ($ ( space )"},
      {"    model: \"models/a;b.json\"\n", 5, "cannot carry this path safely (;)"},
      {"    model: \"models/a b.json\"\n", 5, "cannot carry this path safely (space)"},
      {"    model: models/none.json\n", 5, "models/none.json: no such file"},
      {"    model: models/m.json\n    train: [ a ]\n", 6, "either model (a gptrain model file) or train"},
      {"    train: [ nowhere ]\n", 5, "nowhere: not a deployment folder"},
      {"    lab: models/none.json\n", 5, "no such file or folder (rfidslam's lab model)"},
      {"    tag_map: models/m.json\n", 5, "tag_map is rfidslam's tag prior: it needs lab"},
      {"    options:\n      defects: { severe_pct: \"$(shell id)\" }\n", 6, "expected a number, a word"},
      {"    options:\n      defects: { severe_pct: \"4 --top 1\" }\n", 6, "expected a number, a word"},
      {"    options:\n      defects: { severe_pct: \"-x\" }\n", 6, "not starting with -"},
      {"    options:\n      raycast: { poses: a.csv }\n", 6, "--poses takes a path or is set by the pipeline itself"},
      {"    options:\n      report: { \"a$b\": 1 }\n", 6, "expected an option name"},
      {"    options:\n      rm: { rf: 1 }\n", 6, "key 'pipes[0].options.rm': a tool the pipelines run"},
      {"    options: 3\n", 5, "key 'pipes[0].options': expected a map"},
  };
  for (const auto& c : cases) {
    auto r = s.config(kHead + c.entry);
    EXPECT_EQ(r.exit_code, 1) << c.entry << r.err;
    EXPECT_NE(r.err.find(s.yml + ":" + std::to_string(c.line) + ": "), std::string::npos) << c.entry << r.err;
    EXPECT_NE(r.err.find(c.what), std::string::npos) << c.entry << r.err;
    EXPECT_FALSE(fs::exists(s.out + "/config.mk")) << c.entry;
  }
  EXPECT_FALSE(fs::exists(s.root + "/pwned"));
  EXPECT_FALSE(fs::exists("pwned"));
  // Whole-file problems.
  auto r = s.config("pipes:\n  - pipe_id: \"WM-600-0042\"\n");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no %YAML:1.0 header"), std::string::npos) << r.err;
  r = s.config("%YAML:1.0\npipe: []\n");
  EXPECT_NE(r.err.find(s.yml + ":2: unknown key 'pipe' (did you mean 'pipes'?)"), std::string::npos) << r.err;
  r = s.config(kHead + "  - model: models/m.json\n");
  EXPECT_NE(r.err.find(s.yml + ":5: key 'pipes[1]': every entry names its pipe"), std::string::npos) << r.err;
  r = s.config(kHead + "  - pipe_id: \"WM-600-0042\"\n");
  EXPECT_NE(r.err.find(s.yml + ":5: key 'pipes[1].pipe_id': 'WM-600-0042' once per file"), std::string::npos) << r.err;
  r = s.config(kHead + "    model: [\n");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("not a valid pipescan.yml"), std::string::npos) << r.err;
  std::string deep = kHead + "    options:\n      report:\n";
  for (int i = 0; i < 80; ++i) deep += std::string(size_t(8 + 2 * i), ' ') + "k" + std::to_string(i) + ":\n";
  r = s.config(deep);
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("levels of nesting"), std::string::npos) << r.err;
  // A missing --site file.
  r = test::run_tool("pipescan-config", "--site " + q(s.root + "/none.yml") + " " + q(s.dep) + " " + q(s.out + "/c.mk"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("none.yml: no such pipescan.yml"), std::string::npos) << r.err;
}

// deployment.mk with CONFIG=: a hostile CONFIG path is refused before anything runs; a config
// whose entry trains the model plans gptrain, pflocalise, fuseposes and raycast on the trajectory.
TEST(PipescanConfig, DeploymentMakefilePlansTheRfidStepsOfTheEntry) {
  const std::string lab = test::cached_simulation(
      "pf-lab5", test::read_file(test::source_dir() + "/samples/scenes/lab-rfid-5m.yml"), "--seed 3");
  ASSERT_FALSE(lab.empty());
  test::TempDir t;
  const std::string dep = t.file("dep"), train = t.file("train");
  fs::copy(lab, dep, fs::copy_options::recursive);
  fs::copy(lab, train, fs::copy_options::recursive);
  test::write_file(t.file("pipescan.yml"), "%YAML:1.0\npipes:\n  - pipe_id: \"LAB-RFID-5M\"\n    train: [ train ]\n"
                                           "    options:\n      pflocalise: { particles: 500 }\n");
  const std::string make = "make -f " + q(test::source_dir() + "/pipelines/deployment.mk") + " DEPLOY=" + q(dep) +
                           " OUT=" + q(t.file("out")) + " BIN=" + q(test::bin_dir());
  auto r = test::run_shell(make + " CONFIG=" + q(t.file("pipescan.yml")) + " -n");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  r.out = std::regex_replace(r.out, std::regex(" +"), " ");
  EXPECT_NE(r.out.find("/gptrain' '" + train + "' '" + t.file("out") + "/rfid/gp_model.json'"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("/pflocalise' --particles 500 '" + dep + "' '" + t.file("out") + "/rfid/gp_model.json'"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("/fuseposes'"), std::string::npos) << r.out;
  // The command line's MODEL wins over the entry.
  r = test::run_shell(make + " CONFIG=" + q(t.file("pipescan.yml")) + " MODEL=" + q(lab) + " -n");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_EQ(r.out.find("/gptrain'"), std::string::npos) << r.out;
  // A lab model (the lab run's folder): rfidslam, and fuseposes on its poses.
  test::write_file(t.file("lab.yml"), "%YAML:1.0\npipes:\n  - pipe_id: \"LAB-RFID-5M\"\n    lab: train\n");
  r = test::run_shell(make + " CONFIG=" + q(t.file("lab.yml")) + " -n");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  r.out = std::regex_replace(r.out, std::regex(" +"), " ");
  EXPECT_NE(r.out.find("/rfidslam' --plot"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("'" + dep + "' '" + train + "' '" + t.file("out") + "/poses/slam.csv'"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--slam '" + t.file("out") + "/poses/slam.csv'"), std::string::npos) << r.out;
  // The lab model removed after config.mk was written: a make error naming it, no encoder fallback.
  fs::rename(train, t.file("moved"));
  r = test::run_shell(make + " CONFIG=" + q(t.file("lab.yml")));
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("LAB=" + train + ": no such file or folder"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t.file("out/poses/slam.csv")));
  fs::rename(t.file("moved"), train);
  // A CONFIG path make or a shell would act on: refused before anything runs.
  fs::create_directories(t.file("x$(shell touch pwned)"));
  r = test::run_shell(make + " CONFIG=" + q(t.file("x$(shell touch pwned)/pipescan.yml")) + " -n");
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("CONFIG="), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(t.file("pwned")));
  r = test::run_shell(make + " CONFIG=" + q(t.file("none.yml")) + " -n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("none.yml: no such file (the site's pipescan.yml)"), std::string::npos) << r.err;
}

// gptrain's model names its pipe; pflocalise refuses another pipe's, warns for a file without one.
TEST(PipescanConfig, PflocaliseChecksTheModelsPipeId) {
  const std::string lab = test::cached_simulation(
      "pf-lab5", test::read_file(test::source_dir() + "/samples/scenes/lab-rfid-5m.yml"), "--seed 3");
  ASSERT_FALSE(lab.empty());
  test::TempDir t;
  auto g = test::run_tool("gptrain", "-q --max-points 60 " + q(lab) + " " + q(t.file("m.json")));
  ASSERT_EQ(g.exit_code, 0) << g.err;
  const std::string model = test::read_file(t.file("m.json"));
  EXPECT_NE(model.find("\"pipe_id\": \"LAB-RFID-5M\""), std::string::npos);
  test::write_file(t.file("other.json"), std::regex_replace(model, std::regex("\"pipe_id\": \"LAB-RFID-5M\""),
                                                            "\"pipe_id\": \"WM-600-1187\""));
  auto r = test::run_tool("pflocalise", q(lab) + " " + q(t.file("other.json")) + " " + q(t.file("pf.csv")));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("other.json: a model of pipe_id 'LAB-RFID-5M' (" + lab + "/deployment.yml), got one trained "
                       "on pipe_id 'WM-600-1187'"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(t.file("pf.csv")));
  // Without a pipe id (a model written before gptrain recorded it): used, with a warning.
  test::write_file(t.file("old.json"),
                   std::regex_replace(model, std::regex("\"pipe_id\": \"LAB-RFID-5M\""), "\"pipe_id\": null"));
  r = test::run_tool("pflocalise", "--particles 200 " + q(lab) + " " + q(t.file("old.json")) + " " + q(t.file("pf.csv")));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("the model names no pipe_id"), std::string::npos) << r.err;
  const auto side = nlohmann::json::parse(test::read_file(t.file("pf.csv.meta.json")));
  EXPECT_TRUE(side["summary"]["model_pipe_id"].is_null());
  EXPECT_EQ(side["summary"]["model_pipe_check"], "unchecked: the model names no pipe_id");
  // Moved onto this run's tags (--tag-map): this pipe's model.
  r = test::run_tool("pflocalise", "--particles 200 --tag-map " + q(lab + "/rfid/tags.csv") + " " + q(lab) + " " +
                                       q(t.file("other.json")) + " " + q(t.file("pf2.csv")));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  // Training runs of two pipes: refused.
  fs::copy(lab, t.file("lab2"), fs::copy_options::recursive);
  fs::remove(t.file("lab2/deployment.yml"));
  test::write_file(t.file("lab2/deployment.yml"),
                   std::regex_replace(test::read_file(lab + "/deployment.yml"), std::regex("LAB-RFID-5M"), "LAB-OTHER"));
  g = test::run_tool("gptrain", "-q --max-points 60 " + q(lab) + " " + q(t.file("lab2")) + " " + q(t.file("x.json")));
  EXPECT_EQ(g.exit_code, 1);
  EXPECT_NE(g.err.find("lab2/deployment.yml: pipe_id 'LAB-RFID-5M' like the first training run"), std::string::npos)
      << g.err;
}

}}  // namespace PIPESCAN_TEST_UNIT
