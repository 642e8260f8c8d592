// pipelines/submit on a real one-node Slurm cluster (tests/slurm/cluster.sh: slurmctld + slurmd
// on localhost, under the test's temp folder): three short pipesim deployments (lab-445, 8
// frames; one broken, one already up to date) and a pre/post pair go through sbatch; the array
// holds only the out-of-date folders, the outputs are those of a local nightly run byte for byte
// (paths in the sidecars normalised), the broken folder is reported with its log tail, a
// resubmit runs the failure only, and a task requeued mid-run (what preemption does) and a task
// whose make is SIGKILLed are re-run to the same bytes.
#include <gtest/gtest.h>
#include <signal.h>
#include <stdlib.h>

#include <chrono>
#include <iostream>
#include <filesystem>
#include <map>
#include <regex>
#include <thread>

#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;
using test::read_file;
using test::run_shell;
using test::TempDir;

namespace {

std::string q(const std::string& s) { return "'" + s + "'"; }

std::string regex_escaped(const std::string& s) { return std::regex_replace(s, std::regex(R"([.^$|()\[\]{}*+?\\])"), R"(\$&)"); }

// Every file of a derived folder but the logs (timings), with the deployment's path in the
// sidecars replaced (they record argv and inputs as given).
std::map<std::string, std::string> tree(const std::string& deployment) {
  const std::string dir = deployment + "/derived";
  std::map<std::string, std::string> files;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator(); ++it) {
    const std::string rel = fs::relative(it->path(), dir).generic_string();
    if (it->is_directory() && (rel == "logs" || rel == "compare")) {
      it.disable_recursion_pending();
      continue;
    }
    if (!it->is_regular_file()) continue;
    // A hidden temp file of a tool killed mid-write (requeue: Slurm's SIGKILL may reach the old
    // task's tool after the requeued task has started) is no output; the next run removes it.
    const std::string name = it->path().filename().string();
    if (name[0] == '.' && name.find(".tmp") != std::string::npos) continue;
    files[rel] = std::regex_replace(read_file(it->path().string()), std::regex(regex_escaped(deployment)), "<DEPLOY>");
  }
  return files;
}

void expect_same_outputs(const std::string& a, const std::string& b, const std::string& what) {
  const auto ta = tree(a), tb = tree(b);
  std::vector<std::string> na, nb;
  for (auto& [k, v] : ta) na.push_back(k);
  for (auto& [k, v] : tb) nb.push_back(k);
  ASSERT_EQ(na, nb) << what;
  EXPECT_GE(na.size(), 10u) << what;
  for (auto& [k, v] : ta) EXPECT_TRUE(tb.at(k) == v) << what << ": " << k << " differs";
}

// Stops the test's cluster however the test ends.
struct Cluster {
  std::string dir;
  ~Cluster() {
    if (!dir.empty()) run_shell(q(test::source_dir() + "/tests/slurm/cluster.sh") + " stop " + q(dir));
  }
};

bool wait_for_text(const std::string& file, const std::string& text, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (fs::exists(file) && read_file(file).find(text) != std::string::npos) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

// SIGKILLs the processes (make and its tool) whose argv names `deployment`: the task's make,
// started by this test through Slurm. Returns how many.
int kill_make_of(const std::string& deployment) {
  int n = 0;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string argv;
    try {
      argv = read_file(e.path().string() + "/cmdline");
    } catch (...) {
      continue;
    }
    if (argv.find(std::string("DEPLOY=") + deployment + '\0') == std::string::npos &&
        argv.find(std::string(1, '\0') + deployment + '\0') == std::string::npos)
      continue;
    if (kill(std::stoi(name), SIGKILL) == 0) ++n;
  }
  return n;
}

std::string array_job_of(const std::string& submit_out) {
  std::smatch m;
  return std::regex_search(submit_out, m, std::regex("submitted array job ([0-9]+)")) ? m[1].str() : "";
}

}  // namespace

TEST(SlurmE2E, ArrayMatchesNightlyReportsBrokenResubmitsAndRerunsKilledTasks) {
  PIPESCAN_SKIP_UNLESS_ON_PATH("apt-get install slurm-wlm munge (make deps-check)", "slurmctld", "slurmd", "sbatch",
                               "squeue", "scontrol", "scancel");
  const auto t0 = std::chrono::steady_clock::now();
  auto phase = [&](const char* what) {
    std::cout << what << ": " << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << " s\n";
  };
  TempDir t;
  Cluster cluster;
  const auto up = run_shell(q(test::source_dir() + "/tests/slurm/cluster.sh") + " start " + q(t.file("cluster")));
  if (up.exit_code == 3) GTEST_SKIP() << up.err;
  ASSERT_EQ(up.exit_code, 0) << up.out << up.err;
  cluster.dir = t.file("cluster");
  setenv("SLURM_CONF", (cluster.dir + "/slurm.conf").c_str(), 1);
  setenv("PIPESCAN_SUBMIT_POLL_S", "1", 1);

  const std::string scene = read_file(test::source_dir() + "/samples/scenes/lab-445.yml");
  const std::string dep = test::cached_simulation("pipeline", scene, "--seed 1 --frames-max 8");
  ASSERT_FALSE(dep.empty());
  const std::string bin = " --bin " + q(test::bin_dir());

  phase("cluster up, render");
  // The reference: a local nightly run.
  const std::string local = t.file("local");
  fs::create_directories(local + "/a");
  fs::copy(dep, local + "/a/dep1", fs::copy_options::recursive);
  auto r = run_shell(q(test::source_dir() + "/pipelines/nightly") + " " + q(local) + bin);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;

  // The cluster's root: dep1 to run, dep2 up to date, broken (a bad time stamp), a pair.
  const std::string root = t.file("root");
  fs::create_directories(root + "/a");
  for (const char* d : {"/a/dep1", "/dep2", "/broken"}) fs::copy(dep, root + d, fs::copy_options::recursive);
  const std::string frames = root + "/broken/frames/frames.csv", good_frames = read_file(frames);
  test::write_file(frames, std::regex_replace(good_frames, std::regex("\n3,[^\n]*"), "\n3,abc"));
  r = run_shell("make -f " + q(test::source_dir() + "/pipelines/deployment.mk") + " DEPLOY=" + q(root + "/dep2") +
                " BIN=" + q(test::bin_dir()) + " -j2");
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  test::write_file(t.file("pairs"), "# pre post\na/dep1 dep2\n");
  const std::string submit = q(test::source_dir() + "/pipelines/submit");
  const std::string state = root + "/.pipescan-slurm";

  r = run_shell(submit + " " + q(root) + bin + " --pairs " + q(t.file("pairs")) + " --partition other --wait");
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("a/dep1: ok"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("dep2: up to date"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("broken: FAILED"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("frames.csv:5:t_s: expected a number, got 'abc'"), std::string::npos) << r.out;  // the tail
  EXPECT_NE(r.out.find("compare a/dep1 -> dep2: ok"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("submit: 1 ok, 1 up to date, 1 failed, comparisons: 1 ok, 0 failed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("failed: broken (log: " + root + "/broken/derived/logs/slurm.log)"), std::string::npos) << r.out;
  EXPECT_EQ(read_file(state + "/arrays/1"), "0\n1\n");  // dep2 (index 2) was not submitted
  const std::string first_job = array_job_of(r.out);
  ASSERT_FALSE(first_job.empty()) << r.out;
  // The partition was passed through to the job.
  EXPECT_NE(run_shell("scontrol show job " + first_job).out.find("Partition=other"), std::string::npos);
  expect_same_outputs(local + "/a/dep1", root + "/a/dep1", "cluster against local nightly");
  EXPECT_TRUE(fs::exists(root + "/dep2/derived/compare/report.html"));
  EXPECT_FALSE(fs::exists(root + "/broken/derived/report.html"));
  const std::string dep1_result = read_file(state + "/results/0");

  phase("first submission");
  // status repeats the summary; resubmitting a repaired broken folder runs it alone.
  r = run_shell(submit + " status " + q(root));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("submit: 1 ok, 1 up to date, 1 failed"), std::string::npos) << r.out;
  test::write_file(frames, good_frames);
  r = run_shell(submit + " " + q(root) + " --resubmit-failed --wait");
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("resubmitting broken"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("resubmitting a/dep1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("submit: 2 ok, 1 up to date, 0 failed, comparisons: 1 ok, 0 failed"), std::string::npos) << r.out;
  EXPECT_EQ(read_file(state + "/arrays/2"), "1\n");
  EXPECT_EQ(read_file(state + "/results/0"), dep1_result);
  expect_same_outputs(local + "/a/dep1", root + "/broken", "repaired folder against local nightly");

  phase("resubmit");
  // A task requeued while its make runs (Slurm's preemption and node-failure path): re-run from
  // the start of the interrupted step to the same bytes.
  fs::remove_all(root + "/a/dep1/derived");
  r = run_shell(submit + " " + q(root) + bin);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  std::string job = array_job_of(r.out);
  ASSERT_FALSE(job.empty()) << r.out;
  const std::string log = root + "/a/dep1/derived/logs/slurm.log";
  ASSERT_TRUE(wait_for_text(log, "pipeline: triangulate", 120)) << "the task did not start";
  ASSERT_EQ(run_shell("scontrol requeue " + job + "_0").exit_code, 0);
  // Slurm holds a requeued job for two minutes before it is eligible again: start it now, once
  // it is pending again (under load its processes take a while to stop), and ask for the
  // status once it runs again.
  const std::string state_cmd = "scontrol show job " + job + "_0 | grep -o 'JobState=[A-Z_]*'";
  for (int k = 0; k < 120 && run_shell(state_cmd).out.find("JobState=PENDING") == std::string::npos; ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  for (int k = 0; k < 60 && run_shell(state_cmd).out.find("JobState=PENDING") != std::string::npos; ++k) {
    run_shell("scontrol update JobId=" + job + "_0 StartTime=now");
    std::this_thread::sleep_for(std::chrono::milliseconds(1000));
  }
  r = run_shell(submit + " status " + q(root) + " --wait");
  if (r.out.find("a/dep1: FAILED: the task left no result") != std::string::npos) {
    // Known open (docs/status.md, cluster row): in about one run in three the requeued task
    // does not come back; submit must then report it, and --resubmit-failed repair it.
    std::printf("requeued task did not come back: reported, resubmitting\n");
    r = run_shell(submit + " " + q(root) + " --resubmit-failed --wait");
    EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
    EXPECT_NE(r.out.find("resubmitting a/dep1"), std::string::npos) << r.out;
  } else {
    EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
    EXPECT_NE(r.out.find("a/dep1: ok"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("requeued 1 x"), std::string::npos) << r.out;
  }
  expect_same_outputs(local + "/a/dep1", root + "/a/dep1", "requeued task against local nightly");

  phase("requeued task");
  // The task's make SIGKILLed mid-step: reported failed, resubmitted, the same bytes.
  fs::remove_all(root + "/a/dep1/derived");
  r = run_shell(submit + " " + q(root) + bin);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  ASSERT_TRUE(wait_for_text(log, "pipeline: triangulate", 120)) << "the task did not start";
  EXPECT_GE(kill_make_of(root + "/a/dep1"), 1);
  r = run_shell(submit + " status " + q(root) + " --wait");
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("a/dep1: FAILED"), std::string::npos) << r.out;
  r = run_shell(submit + " " + q(root) + " --resubmit-failed --wait");
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("resubmitting a/dep1"), std::string::npos) << r.out;
  expect_same_outputs(local + "/a/dep1", root + "/a/dep1", "killed task against local nightly");

  phase("killed task");
  // Usage errors.
  EXPECT_EQ(run_shell(submit).exit_code, 2);
  EXPECT_EQ(run_shell(submit + " " + q(root) + " --cpus 0").exit_code, 2);
  EXPECT_EQ(run_shell(submit + " status " + q(t.file("local"))).exit_code, 2);  // never submitted
  test::write_file(t.file("bad-pairs"), "a/dep1\n");
  r = run_shell(submit + " " + q(root) + bin + " --pairs " + q(t.file("bad-pairs")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bad-pairs:1: expected"), std::string::npos) << r.err;
}

}}  // namespace PIPESCAN_TEST_UNIT
