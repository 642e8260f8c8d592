// The render cache of tests/support (cached_simulation): parallel requests build an entry once,
// renders are shared across tags while their derived entries are not, and a shared entry that a
// test changed is reported. Each test uses its own cache folder (PIPESCAN_RENDER_CACHE_DIR).
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

// RFID only (--no-frames): a fraction of a second to simulate.
const char* kScene = R"(%YAML:1.0
deployment: { pipe_id: "CACHE-1", stage: "lab", date: "2026-12-01" }
pipe: { nominal_diameter_mm: 445, length_m: 2.0 }
robot: { start_chainage_m: 0.2, speed_mps: 0.2, travel_m: 1.0, idle_start_s: 0.1, idle_end_s: 0.1 }
rfid:
  enabled: 1
  tags: { first_chainage_m: 0.3, spacing_m: 0.5 }
)";

// Points the cache at a fresh folder for one test.
struct CacheDir {
  test::TempDir dir;
  CacheDir() { ::setenv("PIPESCAN_RENDER_CACHE_DIR", dir.path().c_str(), 1); }
  ~CacheDir() { ::unsetenv("PIPESCAN_RENDER_CACHE_DIR"); }
  std::vector<std::string> entries() const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir.path()))
      if (e.is_directory()) names.push_back(e.path().filename().string());
    return names;
  }
};

// `after` that counts its runs in `log` (O_APPEND: lines from several processes do not mix).
std::function<bool(const std::string&)> counting(const std::string& log) {
  return [log](const std::string& dir) {
    const bool ok = std::system(("echo " + dir + " >> '" + log + "'").c_str()) == 0;
    return ok && std::system(("mkdir -p '" + dir + "/derived' && echo x > '" + dir + "/derived/x.txt'").c_str()) == 0;
  };
}

size_t lines(const std::string& path) {
  if (!fs::exists(path)) return 0;
  const std::string s = test::read_file(path);
  return size_t(std::count(s.begin(), s.end(), '\n'));
}

}  // namespace

TEST(RenderCache, ParallelRequestsBuildOnceAndShare) {
  CacheDir cache;
  const std::string log = cache.dir.path() + "-after.log";
  std::vector<pid_t> children;
  for (int i = 0; i < 3; ++i) {
    const pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      const std::string d = test::cached_simulation("count", kScene, "--no-frames --seed 4", {"pipesim"}, counting(log));
      ::_exit(!d.empty() && fs::exists(d + "/derived/x.txt") && fs::exists(d + "/rfid/reads.csv") ? 0 : 1);
    }
    children.push_back(pid);
  }
  for (pid_t pid : children) {
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  }
  EXPECT_EQ(lines(log), 1u) << test::read_file(log);  // `after` ran once, for all three
  EXPECT_EQ(cache.entries().size(), 2u);               // the render and its derived entry
  fs::remove(log);
}

TEST(RenderCache, RendersAreSharedAcrossTagsAndDerivedEntriesAreNot) {
  CacheDir cache;
  const std::string log = cache.dir.path() + "-after.log";
  const std::string plain = test::cached_simulation("a", kScene, "--no-frames --seed 4");
  const std::string plain_b = test::cached_simulation("b", kScene, "--no-frames --seed 4");
  const std::string other_seed = test::cached_simulation("a", kScene, "--no-frames --seed 5");
  const std::string derived_a = test::cached_simulation("a", kScene, "--no-frames --seed 4", {"pipesim"}, counting(log));
  const std::string derived_b = test::cached_simulation("b", kScene, "--no-frames --seed 4", {"pipesim"}, counting(log));
  EXPECT_EQ(plain, plain_b);  // no `after`: the tag does not matter
  EXPECT_NE(plain, other_seed);
  EXPECT_NE(derived_a, derived_b);
  EXPECT_NE(derived_a, plain);
  EXPECT_EQ(lines(log), 2u);
  EXPECT_EQ(cache.entries().size(), 4u);
  // The derived entry shares the render's files (hard links) and adds its own.
  EXPECT_TRUE(fs::equivalent(plain + "/rfid/reads.csv", derived_a + "/rfid/reads.csv"));
  EXPECT_FALSE(fs::exists(plain + "/derived/x.txt"));
  EXPECT_EQ(test::cached_simulation("a", kScene, "--no-frames --seed 4", {"pipesim"}, counting(log)), derived_a);
  EXPECT_EQ(lines(log), 2u);  // reused, not rebuilt
  fs::remove(log);
}

TEST(RenderCache, ASharedEntryChangedByATestIsReported) {
  CacheDir cache;
  const std::string d = test::cached_simulation("a", kScene, "--no-frames --seed 4");
  ASSERT_FALSE(d.empty());
  test::write_file(d + "/rfid/reads.csv", "t_s,epc,antenna,rssi_dbm,phase_rad,freq_khz\n");
  std::string again = "unset";
  EXPECT_NONFATAL_FAILURE(again = test::cached_simulation("a", kScene, "--no-frames --seed 4"), "was changed after it was published");
  EXPECT_EQ(again, "");
  test::write_file(d + "/extra.txt", "");
  EXPECT_NONFATAL_FAILURE(test::cached_simulation("a", kScene, "--no-frames --seed 4"), "was changed after it was published");
}

}}  // namespace PIPESCAN_TEST_UNIT
