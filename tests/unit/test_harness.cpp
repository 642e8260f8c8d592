#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "test_support.hpp"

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
