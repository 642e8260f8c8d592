#include <gtest/gtest.h>
#include <sys/stat.h>

#include <opencv2/core.hpp>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

struct DemoOptions {
  double max_range_m = 2.5;
  int rays = 1000;
  std::string mode = "fast";
  bool dry = false;
  void register_options(cli::OptionSet& set) {
    set.add("max-range-m", max_range_m, "m", "largest distance considered", 0.1, 100.0);
    set.add("rays", rays, "", "rays per ring");
    set.add("mode", mode, "", "fast or exact");
    set.flag("dry-run", dry, "parse only");
  }
};

struct Result {
  int code;
  std::string out, err;
};

Result run_demo(std::vector<std::string> args, const std::function<int(const cli::Invocation&)>& body,
                DemoOptions* out_opts = nullptr) {
  DemoOptions opt;
  std::vector<std::string> storage = {"demo"};
  storage.insert(storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& s : storage) argv.push_back(s.data());
  cli::ToolSpec spec{"demo", "A demo tool.", {{"input", "input file"}, {"output", "output file"}}};
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  int code = cli::run(int(argv.size()), argv.data(), spec, [&](cli::OptionSet& s) { opt.register_options(s); }, body);
  Result r{code, testing::internal::GetCapturedStdout(), testing::internal::GetCapturedStderr()};
  if (out_opts) *out_opts = opt;
  log::set_level(log::Level::Normal);
  return r;
}

int ok_body(const cli::Invocation&) { return 0; }

}  // namespace

TEST(Harness, HelpListsEveryOptionWithUnitAndDefault) {
  auto r = run_demo({"--help"}, ok_body);
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.out.find("usage: demo [options] <input> <output>"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--max-range-m m"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[default: 2.5 m]"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[default: 1000]"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--dry-run"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--version"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("exit codes"), std::string::npos) << r.out;
}

TEST(Harness, VersionPrintsBakedInVersion) {
  auto r = run_demo({"--version"}, ok_body);
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(r.out, std::string("demo ") + version_string() + "\n");
  EXPECT_NE(std::string(version_string()).find("0.1.0+"), std::string::npos);
}

TEST(Harness, UnknownOptionIsUsageError) {
  auto r = run_demo({"--frobnicate", "a", "b"}, ok_body);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("demo: error: unrecognised option '--frobnicate'"), std::string::npos) << r.err;
}

TEST(Harness, MissingPositionalIsUsageError) {
  auto r = run_demo({"in.csv"}, ok_body);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("demo: error: missing argument <output> (output file)"), std::string::npos) << r.err;
}

TEST(Harness, ExtraPositionalIsUsageError) {
  auto r = run_demo({"a", "b", "c"}, ok_body);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("unexpected argument 'c'"), std::string::npos) << r.err;
}

TEST(Harness, BadNumberIsUsageError) {
  auto r = run_demo({"--rays", "many", "a", "b"}, ok_body);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--rays"), std::string::npos) << r.err;
}

TEST(Harness, OutOfRangeIsUsageError) {
  auto r = run_demo({"--max-range-m", "0", "a", "b"}, ok_body);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("demo: error: --max-range-m: expected a value in [0.1, 100] m, got 0"), std::string::npos)
      << r.err;
}

TEST(Harness, OptionsAndPositionalsReachTheBody) {
  DemoOptions opt;
  std::string in, out;
  auto r = run_demo({"--rays", "360", "--dry-run", "x.csv", "y.ply"},
                    [&](const cli::Invocation& inv) {
                      in = inv.arg("input");
                      out = inv.arg("output");
                      return 0;
                    },
                    &opt);
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(opt.rays, 360);
  EXPECT_TRUE(opt.dry);
  EXPECT_EQ(in, "x.csv");
  EXPECT_EQ(out, "y.ply");
}

TEST(Harness, DataErrorIsExitOneWithOneLine) {
  auto r = run_demo({"a", "b"}, [](const cli::Invocation&) -> int {
    throw DataError("odometry/encoder.csv", 3, "t_s", "expected a finite number, got 'nan'");
  });
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, "demo: error: odometry/encoder.csv:3:t_s: expected a finite number, got 'nan'\n");
}

TEST(Harness, AnyExceptionIsCaught) {
  auto r1 = run_demo({"a", "b"}, [](const cli::Invocation&) -> int { throw std::runtime_error("boom"); });
  EXPECT_EQ(r1.code, 1);
  EXPECT_EQ(r1.err, "demo: error: boom\n");
  auto r2 = run_demo({"a", "b"}, [](const cli::Invocation&) -> int {
    cv::Mat a(2, 2, CV_64F), b(3, 3, CV_64F);
    cv::Mat c = a * b;  // size mismatch throws cv::Exception
    return int(c.rows);
  });
  EXPECT_EQ(r2.code, 1);
  EXPECT_EQ(r2.err.rfind("demo: error: OpenCV: ", 0), 0u) << r2.err;
  EXPECT_EQ(std::count(r2.err.begin(), r2.err.end(), '\n'), 1) << r2.err;
  auto r3 = run_demo({"a", "b"}, [](const cli::Invocation&) -> int { throw 42; });
  EXPECT_EQ(r3.code, 1);
}

TEST(Harness, QuietAndVerbose) {
  auto r = run_demo({"-q", "a", "b"}, [](const cli::Invocation&) {
    log::info("hello");
    log::warn("careful");
    return 0;
  });
  EXPECT_EQ(r.err, "demo: warning: careful\n");
  auto v = run_demo({"-v", "a", "b"}, [](const cli::Invocation&) {
    log::debug("detail");
    return 0;
  });
  EXPECT_EQ(v.err, "demo: detail\n");
  auto both = run_demo({"-q", "-v", "a", "b"}, ok_body);
  EXPECT_EQ(both.code, 2);
}

TEST(Harness, SidecarHoldsToolVersionArgvOptionsInputs) {
  test::TempDir tmp;
  std::string output = tmp.file("cloud.ply");
  auto r = run_demo({"--rays", "90", "in.csv", output}, [&](const cli::Invocation& inv) {
    inv.write_sidecar(inv.arg("output"), {inv.arg("input")});
    return 0;
  });
  ASSERT_EQ(r.code, 0) << r.err;
  auto j = nlohmann::json::parse(test::read_file(output + ".meta.json"));
  EXPECT_EQ(j["tool"], "demo");
  EXPECT_EQ(j["version"], version_string());
  EXPECT_EQ(j["options"]["rays"], 90);
  EXPECT_EQ(j["options"]["max-range-m"], 2.5);
  EXPECT_EQ(j["options"]["mode"], "fast");
  EXPECT_EQ(j["inputs"][0], "in.csv");
  EXPECT_EQ(j["argv"].size(), 5u);
  // nothing but the sidecar: no temp files left behind
  size_t n = 0;
  for (auto& e : fs::directory_iterator(tmp.path())) n += e.is_regular_file();
  EXPECT_EQ(n, 1u);
}

// ---- path roles: outputs over inputs, outputs that are not files ----

namespace {
std::string paths_error(const std::vector<cli::PathArg>& args) {
  try {
    cli::check_paths(args);
  } catch (const UsageError& e) {
    return e.what();
  }
  return "accepted";
}

// A deployment folder with (placeholder) input files: the checks never read them.
std::string fake_deployment(const test::TempDir& t, const std::string& name = "dep") {
  const std::string d = t.file(name);
  for (const char* f : {"deployment.yml", "calib/stereo.yml", "frames/frames.csv", "frames/left/000000.png",
                        "odometry/encoder.csv", "rfid/reads.csv", "rfid/tags.csv", "truth/pose.csv"})
    test::write_file(d + "/" + f, "x");
  return d;
}
}  // namespace

TEST(HarnessPaths, NoOutputInsideADeploymentsInputs) {
  test::TempDir t;
  const std::string d = fake_deployment(t);
  using R = cli::PathRole;
  for (const char* inside : {"deployment.yml", "frames/frames.csv", "frames", "calib/stereo.yml", "calib/new.yml",
                             "odometry/x.csv", "rfid/reads.csv", "rfid/tags.csv", "truth/pose.csv", "frames/left/new"}) {
    const std::string out = d + "/" + inside;
    const std::string e = paths_error({{"deployment", d, R::Deployment}, {"out", out, R::Output}});
    EXPECT_NE(e.find("output " + out), std::string::npos) << e;
    EXPECT_NE(e.find("an input of the deployment " + d), std::string::npos) << e;
  }
  EXPECT_EQ(paths_error({{"deployment", d, R::Deployment}, {"out", d + "/derived/x.csv", R::Output}}), "accepted");
  EXPECT_EQ(paths_error({{"deployment", d, R::Deployment}, {"out", d, R::OutputDir}}), "accepted");
  EXPECT_EQ(paths_error({{"deployment", d, R::Deployment}, {"out", d + "/frames.csv", R::Output}}), "accepted");
  EXPECT_NE(paths_error({{"deployment", d, R::Deployment}, {"out", d + "/rfid", R::OutputDir}}), "accepted");
  // `..` is resolved.
  const std::string e = paths_error({{"deployment", d, R::Deployment}, {"out", d + "/derived/../frames/frames.csv", R::Output}});
  EXPECT_EQ(e.rfind("output " + d + "/derived/../frames/frames.csv lies inside " + d + "/frames, an input of the deployment " + d, 0), 0u) << e;
  // Every value of a `many` deployment and of an input option counts.
  const std::string d2 = fake_deployment(t, "dep2");
  EXPECT_NE(paths_error({{"run", d, R::Deployment}, {"run", d2, R::Deployment}, {"out", d2 + "/rfid/tags.csv", R::Output}}),
            "accepted");
}

TEST(HarnessPaths, SymlinkedParentsAreResolved) {
  test::TempDir t;
  const std::string d = fake_deployment(t);
  fs::create_symlink(d + "/rfid", t.file("rfid-link"));
  const std::string out = t.file("rfid-link/tags.csv");
  const std::string e = paths_error({{"deployment", d, cli::PathRole::Deployment}, {"out", out, cli::PathRole::Output}});
  EXPECT_EQ(e.rfind("output " + out + " lies inside " + d + "/rfid", 0), 0u) << e;
  EXPECT_NE(e.find("(" + out + " resolves to " + fs::canonical(d).string() + "/rfid/tags.csv)"), std::string::npos) << e;
  // The deployment reached through a symlink too.
  fs::create_symlink(d, t.file("dep-link"));
  EXPECT_NE(paths_error({{"deployment", t.file("dep-link"), cli::PathRole::Deployment},
                         {"out", d + "/frames/frames.csv", cli::PathRole::Output}}),
            "accepted");
}

TEST(HarnessPaths, InputFilesFoldersAndDerivedFolders) {
  test::TempDir t;
  using R = cli::PathRole;
  test::write_file(t.file("in.csv"), "x");
  test::write_file(t.file("boards/left/01.png"), "x");
  fs::create_directories(t.file("derived/rings"));
  EXPECT_EQ(paths_error({{"input", t.file("in.csv"), R::Input}, {"out", t.file("in.csv"), R::Output}}),
            "output " + t.file("in.csv") + " is " + t.file("in.csv") + ", an input of this run (input); no tool writes over "
            "its inputs or into a deployment's raw data (docs/layout.md): give another output");
  EXPECT_NE(paths_error({{"--poses", t.file("in.csv"), R::Input}, {"out", t.file("in.csv"), R::Output}}).find("(--poses)"),
            std::string::npos);
  EXPECT_NE(paths_error({{"boards", t.file("boards"), R::Input}, {"out", t.file("boards/left/x.yml"), R::Output}}),
            "accepted");
  EXPECT_EQ(paths_error({{"boards", t.file("boards"), R::Input}, {"out", t.file("stereo.yml"), R::Output}}), "accepted");
  // A derived folder may receive outputs, not be one.
  EXPECT_EQ(paths_error({{"derived", t.file("derived"), R::DerivedInput}, {"out", t.file("derived/report.html"), R::Output}}),
            "accepted");
  EXPECT_NE(paths_error({{"rings", t.file("derived/rings"), R::DerivedInput}, {"out", t.file("derived/rings"), R::OutputDir}}),
            "accepted");
  // An input folder holding deployment.yml is a deployment: its derived/ may be written.
  const std::string d = fake_deployment(t);
  EXPECT_EQ(paths_error({{"model", d, R::Input}, {"out", d + "/derived/pf.csv", R::Output}}), "accepted");
  EXPECT_NE(paths_error({{"model", d, R::Input}, {"out", d + "/rfid/reads.csv", R::Output}}), "accepted");
}

TEST(HarnessPaths, OutputsThatAreNotFilesAreRefused) {
  test::TempDir t;
  using R = cli::PathRole;
  const std::string fifo = t.file("fifo.csv");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  test::write_file(t.file("file"), "x");
  EXPECT_EQ(paths_error({{"out", fifo, R::Output}}).rfind(fifo + ": cannot be an output: it is a FIFO", 0), 0u);
  EXPECT_EQ(paths_error({{"out", t.file("file"), R::OutputDir}}), t.file("file") + ": cannot be an output folder: it is a file");
  EXPECT_EQ(paths_error({{"out", t.path(), R::Output}}).rfind(t.path() + ": cannot be an output: it is a folder", 0), 0u);
}

TEST(HarnessPaths, RunChecksRolesBeforeTheBody) {
  test::TempDir t;
  const std::string d = fake_deployment(t);
  std::string plot = "auto";
  cli::ToolSpec spec{"demo", "A demo tool.",
                     {{"deployment", "deployment", cli::PathRole::Deployment}, {"output", "output", cli::PathRole::Output}},
                     "",
                     {{"plot", cli::PathRole::Output, {"auto"}}}};
  auto run = [&](std::vector<std::string> args, bool& called) {
    std::vector<std::string> storage = {"demo"};
    storage.insert(storage.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& s : storage) argv.push_back(s.data());
    called = false;
    plot = "auto";  // the option's default is the variable's value
    testing::internal::CaptureStderr();
    const int code = cli::run(
        int(argv.size()), argv.data(), spec, [&](cli::OptionSet& s) { s.add("plot", plot, "", "plot file"); },
        [&](const cli::Invocation&) {
          called = true;
          return 0;
        });
    testing::internal::GetCapturedStderr();
    return code;
  };
  bool called = false;
  EXPECT_EQ(run({d, d + "/frames/frames.csv"}, called), 2);
  EXPECT_FALSE(called);
  EXPECT_EQ(run({"--plot", d + "/calib/x.png", d, t.file("out.csv")}, called), 2);
  EXPECT_FALSE(called);
  EXPECT_EQ(run({d, t.file("out.csv")}, called), 0);  // --plot auto: a keyword, not a path
  EXPECT_TRUE(called);
  EXPECT_EQ(test::read_file(d + "/frames/frames.csv"), "x");
}

TEST(HarnessPaths, AFailedRunPublishesNothing) {
  test::TempDir t;
  const std::string out = t.file("out.csv");
  test::write_file(out, "previous");
  test::write_file(out + ".meta.json", "previous sidecar");
  auto write_then = [&](int code, bool fail_sidecar) {
    return [=](const cli::Invocation& inv) -> int {
      io::AtomicFile f(out, false);
      f.write("new");
      f.commit();
      if (fail_sidecar) throw DataError(out + ".meta.json", "write failed: No space left on device");
      inv.write_sidecar(out, {});
      return code;
    };
  };
  // The output was committed, then its sidecar failed: neither is published.
  auto r = run_demo({"in", out}, write_then(0, true));
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(test::read_file(out), "previous");
  EXPECT_EQ(test::read_file(out + ".meta.json"), "previous sidecar");
  r = run_demo({"in", out}, write_then(1, false));  // the body says it failed
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(test::read_file(out), "previous");
  size_t n = 0;
  for (auto& e : fs::directory_iterator(t.path())) n += e.is_regular_file();
  EXPECT_EQ(n, 2u);  // no temp file left
  r = run_demo({"in", out}, write_then(0, false));
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(test::read_file(out), "new");
  EXPECT_NE(test::read_file(out + ".meta.json"), "previous sidecar");
}

TEST(Progress, SummaryCountsSkipsByReason) {
  testing::internal::CaptureStderr();
  log::Progress p("render", 5, "frames");
  p.tick();
  p.tick(2);
  p.skip("unreadable image");
  p.skip("size mismatch");
  std::string s = p.finish();
  testing::internal::GetCapturedStderr();
  EXPECT_EQ(s.rfind("render: 5 frames, 2 skipped: size mismatch (1), unreadable image (1) in ", 0), 0u) << s;
  EXPECT_EQ(p.skipped(), 2u);
}

}}  // namespace PIPESCAN_TEST_UNIT
