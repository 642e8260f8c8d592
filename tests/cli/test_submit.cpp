// pipelines/submit without a cluster (--dry-run): which folders go into the array, the names it
// refuses (reported failed, never in the array, never run), the per-task resources sized from
// frames and metres (a smaller folder's task given a lower time limit), options passed through
// to sbatch, and the pairs file's errors. The real cluster runs in tests/e2e/test_slurm.cpp.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;
using test::run_shell;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

// A deployment folder as far as the search and the sizing look: deployment.yml, `frames` rows
// of frames.csv and an encoder travelling `metres`.
void fake_deployment(const std::string& dir, int frames, double metres) {
  test::write_file(dir + "/deployment.yml", "%YAML:1.0\ndeployment: { pipe_id: \"X\" }\n");
  std::string f = "frame,t_s\n";
  for (int i = 0; i < frames; ++i) f += std::to_string(i) + "," + std::to_string(i * 0.1) + "\n";
  test::write_file(dir + "/frames/frames.csv", f);
  test::write_file(dir + "/odometry/encoder.csv", "t_s,distance_m\n0,0.5\n1," + std::to_string(0.5 + metres) + "\n");
}

}  // namespace

TEST(SubmitCli, DryRunPlansTheArraySizesTasksAndRefusesUnsafeNames) {
  test::TempDir t;
  const std::string root = t.file("root");
  fake_deployment(root + "/a/small", 10, 1.0);
  fake_deployment(root + "/b/large", 100, 12.0);
  fake_deployment(root + "/$(touch PWNED)", 5, 1.0);
  const std::string submit = q(test::source_dir() + "/pipelines/submit") + " " + q(root) + " --bin " + q(test::bin_dir());

  auto r = run_shell("cd " + q(t.path()) + " && " + submit + " --dry-run --partition gpu --account acme --time 1:00:00");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("[1/3] \\$\\(touch\\ PWNED\\): failed: the path holds characters the pipeline cannot carry safely"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("a/small: to run (10 frames, 1 m)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("b/large: to run (100 frames, 12 m)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--array=0-1 "), std::string::npos) << r.out;  // the two safe folders only
  for (const char* arg : {"--partition=gpu", "--account=acme", "--time=1:00:00", "--requeue", "--cpus-per-task=2",
                          "--mem=1424 "})  // 1024 MB + 4 MB x 100 frames
    EXPECT_NE(r.out.find(arg), std::string::npos) << arg << "\n" << r.out;
  EXPECT_EQ(r.out.find("scontrol update"), std::string::npos) << "--time given: one limit for all\n" << r.out;
  EXPECT_FALSE(fs::exists(root + "/.pipescan-slurm")) << "a dry run writes no state";
  EXPECT_FALSE(fs::exists(t.file("PWNED")));

  // Without --time: 2 x (300 s + 6 s x 100 frames + 20 s x 12 m) = 38 min, + 1.
  r = run_shell(submit + " --dry-run --cpus 4 --max-running 3");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("--time=39 "), std::string::npos) << r.out;
  // ... and the small folder's task (task 0) gets its own, lower limit: 2 x (300 + 60 + 20) s.
  EXPECT_NE(r.out.find("would run: scontrol update JobId=DRY_0 TimeLimit=13\n"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("JobId=DRY_1 "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--array=0-1%3 "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--cpus-per-task=4"), std::string::npos) << r.out;

  // A pair: the comparison waits for both scans' tasks.
  test::write_file(t.file("pairs"), "a/small b/large  # pre post\n");
  r = run_shell(submit + " --dry-run --pairs " + q(t.file("pairs")));
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("--dependency=afterok:DRY_0:DRY_1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--kill-on-invalid-dep=yes"), std::string::npos) << r.out;

  // Errors: a pair naming no deployment, a malformed line, bad numbers, no root.
  test::write_file(t.file("pairs"), "a/small nowhere\n");
  r = run_shell(submit + " --dry-run --pairs " + q(t.file("pairs")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("pairs:1: nowhere: not a deployment folder"), std::string::npos) << r.err;
  test::write_file(t.file("pairs"), "\n# c\na/small b/large extra\n");
  r = run_shell(submit + " --dry-run --pairs " + q(t.file("pairs")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("pairs:3: expected '<pre folder> <post folder>'"), std::string::npos) << r.err;
  EXPECT_EQ(run_shell(submit + " --dry-run --mem 1G").exit_code, 2);
  EXPECT_EQ(run_shell(submit + " --dry-run --cpus x").exit_code, 2);
  EXPECT_EQ(run_shell(q(test::source_dir() + "/pipelines/submit")).exit_code, 2);
  EXPECT_EQ(run_shell(q(test::source_dir() + "/pipelines/submit") + " status " + q(root)).exit_code, 2);
  fs::create_directories(t.file("empty"));
  r = run_shell(q(test::source_dir() + "/pipelines/submit") + " " + q(t.file("empty")) + " --dry-run --bin " +
                q(test::bin_dir()));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("no deployment folder"), std::string::npos) << r.err;
}

namespace {

void write_meta(const std::string& dir, const std::string& pipe_id, const std::string& stage) {
  test::write_file(dir + "/deployment.yml", "%YAML:1.0\npipe_id: \"" + pipe_id + "\"\nstage: \"" + stage +
                                                "\"\ndate: \"2026-01-01\"\nnominal_diameter_mm: 445\n"
                                                "start_chainage_m: 0\ndirection: 1\nliner: \"\"\n");
}

}  // namespace

// Without --pairs, the comparisons are those pipescan.yml's `compare` list names (pipescan-pairs);
// a pair of two pipes, or naming a folder that is no deployment, is refused before anything runs.
TEST(SubmitCli, PairsFromThePipescanYmlCompareList) {
  test::TempDir t;
  const std::string root = t.file("root");
  fake_deployment(root + "/p1/pre", 10, 1.0);
  fake_deployment(root + "/p1/post", 10, 1.0);
  fake_deployment(root + "/p2/post", 10, 1.0);
  write_meta(root + "/p1/pre", "P1", "pre");
  write_meta(root + "/p1/post", "P1", "post");
  write_meta(root + "/p2/post", "P2", "post");
  const std::string site_head = "%YAML:1.0\npipes:\n  - pipe_id: \"P1\"\ncompare:\n";
  test::write_file(root + "/pipescan.yml", site_head + "  - { pre: \"p1/pre\", post: \"p1/post\" }\n");
  const std::string submit = q(test::source_dir() + "/pipelines/submit") + " " + q(root) + " --bin " + q(test::bin_dir());

  auto r = run_shell(submit + " --dry-run");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  // Folders in path order: p1/post is task 0, p1/pre task 1.
  EXPECT_NE(r.out.find("--dependency=afterok:DRY_1:DRY_0"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(root + "/.pipescan-slurm")) << "a dry run writes no state";

  // The tool alone: absolute folders, one pair a line.
  auto p = test::run_tool("pipescan-pairs", q(root + "/pipescan.yml") + " " + q(t.file("pairs.txt")));
  ASSERT_EQ(p.exit_code, 0) << p.err;
  EXPECT_EQ(test::read_file(t.file("pairs.txt")), root + "/p1/pre " + root + "/p1/post\n");

  test::write_file(root + "/pipescan.yml", site_head + "  - { pre: \"p1/pre\", post: \"p2/post\" }\n");
  r = run_shell(submit + " --dry-run");
  EXPECT_NE(r.exit_code, 0) << r.out;
  EXPECT_NE(r.err.find("pipescan.yml:5"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("a comparison is of two scans of one pipe"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("--array"), std::string::npos) << "nothing planned\n" << r.out;

  test::write_file(root + "/pipescan.yml", site_head + "  - { pre: \"p1/pre\", post: \"p1/nothing\" }\n");
  p = test::run_tool("pipescan-pairs", q(root + "/pipescan.yml") + " " + q(t.file("pairs2.txt")));
  EXPECT_EQ(p.exit_code, 1);
  EXPECT_NE(p.err.find("is not a deployment folder"), std::string::npos) << p.err;
  EXPECT_FALSE(fs::exists(t.file("pairs2.txt")));
  test::write_file(root + "/pipescan.yml", site_head + "  - { pre: \"p1/pre\", post: \"p1/pre\" }\n");
  p = test::run_tool("pipescan-pairs", q(root + "/pipescan.yml") + " " + q(t.file("pairs2.txt")));
  EXPECT_EQ(p.exit_code, 1);
  EXPECT_NE(p.err.find("pre and post are the same folder"), std::string::npos) << p.err;
  test::write_file(root + "/pipescan.yml", site_head + "  - { pre: \"p1/pre\", after: \"p1/post\" }\n");
  p = test::run_tool("pipescan-pairs", q(root + "/pipescan.yml") + " " + q(t.file("pairs2.txt")));
  EXPECT_EQ(p.exit_code, 1);
  EXPECT_NE(p.err.find("unknown key 'compare[0].after' (expected one of: pre, post)"), std::string::npos) << p.err;
}

}}  // namespace PIPESCAN_TEST_UNIT
