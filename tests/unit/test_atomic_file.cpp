#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <functional>

#include "pipescan/core/error.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {
size_t count_files(const std::string& dir) {
  size_t n = 0;
  for (auto& e : fs::recursive_directory_iterator(dir)) n += e.is_regular_file();
  return n;
}
}  // namespace

TEST(AtomicFile, CommitPublishesAndCreatesParents) {
  test::TempDir tmp;
  std::string target = tmp.file("a/b/out.csv");
  {
    io::AtomicFile f(target, false);
    f.write("x,y\n");
    EXPECT_FALSE(fs::exists(target));  // nothing visible until commit
    f.commit();
  }
  EXPECT_EQ(test::read_file(target), "x,y\n");
  EXPECT_EQ(count_files(tmp.path()), 1u);
}

TEST(AtomicFile, NoCommitLeavesNothing) {
  test::TempDir tmp;
  std::string target = tmp.file("out.ply");
  {
    io::AtomicFile f(target);
    f.write("partial");
  }
  EXPECT_FALSE(fs::exists(target));
  EXPECT_EQ(count_files(tmp.path()), 0u);
}

TEST(AtomicFile, KeepsOldFileUntilCommit) {
  test::TempDir tmp;
  std::string target = tmp.file("out.txt");
  test::write_file(target, "old");
  {
    io::AtomicFile f(target);
    f.write("new");
  }
  EXPECT_EQ(test::read_file(target), "old");
}

TEST(AtomicFile, WriteAtomicallyRemovesTempOnThrow) {
  test::TempDir tmp;
  std::string target = tmp.file("img.png");
  EXPECT_THROW(io::write_atomically(target,
                                    [](const std::string& t) {
                                      test::write_file(t, "half");
                                      throw DataError("encoder failed");
                                    }),
               DataError);
  EXPECT_EQ(count_files(tmp.path()), 0u);
  io::write_atomically(target, [](const std::string& t) {
    EXPECT_EQ(fs::path(t).extension(), ".png");  // extension kept for format-by-extension writers
    test::write_file(t, "png");
  });
  EXPECT_EQ(test::read_file(target), "png");
}

TEST(AtomicFile, UnwritableDirectoryIsDataError) {
  test::TempDir tmp;
  test::write_file(tmp.file("file"), "x");
  try {
    io::AtomicFile f(tmp.file("file/sub/out.csv"));
    FAIL() << "expected DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot create directory"), std::string::npos) << e.what();
  }
}

// ---- outputs that are not regular files ----

namespace {
bool is_fifo(const std::string& p) { return fs::is_fifo(fs::symlink_status(p)); }

// The UsageError message of f(), or a text no expected message contains.
std::string usage_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const UsageError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not a UsageError: ") + e.what();
  }
  return "no exception";
}

size_t count_entries(const std::string& dir) {
  size_t n = 0;
  for (auto it = fs::directory_iterator(dir); it != fs::directory_iterator(); ++it) ++n;
  return n;
}
}  // namespace

TEST(AtomicFile, RefusesAFifoAFolderAndASymlinkAsOutput) {
  test::TempDir tmp;
  const std::string fifo = tmp.file("pipe.csv"), dir = tmp.file("folder.csv"), link = tmp.file("link.csv"),
                    real = tmp.file("real.csv");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  fs::create_directories(dir);
  test::write_file(real, "keep");
  fs::create_symlink(real, link);
  for (const std::string& target : {fifo, dir, link}) {
    const std::string e1 = usage_error([&] { io::AtomicFile f(target); });
    EXPECT_EQ(e1.rfind(target + ": cannot be an output: it is a", 0), 0u) << e1;
    const std::string e2 = usage_error([&] { io::write_atomically(target, [](const std::string& t) { test::write_file(t, "x"); }); });
    EXPECT_EQ(e2, e1);
  }
  EXPECT_NE(usage_error([&] { io::AtomicFile f(fifo); }).find("a FIFO (named pipe)"), std::string::npos);
  EXPECT_NE(usage_error([&] { io::AtomicFile f(link); }).find("a symbolic link"), std::string::npos);
  EXPECT_NE(usage_error([&] { io::AtomicFile f(dir); }).find("a folder"), std::string::npos);
  // Nothing was replaced, and no temp file is left.
  EXPECT_TRUE(is_fifo(fifo));
  EXPECT_TRUE(fs::is_directory(dir));
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(test::read_file(real), "keep");
  EXPECT_EQ(count_entries(tmp.path()), 4u);
}

TEST(AtomicFile, RefusesACharacterDevice) {
  if (::geteuid() != 0) GTEST_SKIP() << "mknod needs root (the real /dev/null is never used as an output here)";
  test::TempDir tmp;
  const std::string dev = tmp.file("null");
  if (::mknod(dev.c_str(), S_IFCHR | 0666, makedev(1, 3)) != 0) GTEST_SKIP() << "mknod refused: " << std::strerror(errno);
  EXPECT_NE(usage_error([&] { io::AtomicFile f(dev); }).find(dev + ": cannot be an output: it is a character device"),
            std::string::npos);
  EXPECT_TRUE(fs::is_character_file(fs::symlink_status(dev)));
  EXPECT_EQ(count_entries(tmp.path()), 1u);
}

TEST(AtomicFile, OutputFolderMustBeAFolder) {
  test::TempDir tmp;
  test::write_file(tmp.file("file"), "x");
  fs::create_directories(tmp.file("real"));
  fs::create_symlink(tmp.file("real"), tmp.file("to-folder"));
  fs::create_symlink(tmp.file("gone"), tmp.file("dangling"));
  EXPECT_EQ(usage_error([&] { io::check_output_dir(tmp.file("file")); }),
            tmp.file("file") + ": cannot be an output folder: it is a file");
  EXPECT_EQ(usage_error([&] { io::check_output_dir(tmp.file("dangling")); }),
            tmp.file("dangling") + ": cannot be an output folder: it is a dangling symbolic link");
  EXPECT_NO_THROW(io::check_output_dir(tmp.file("to-folder")));
  EXPECT_NO_THROW(io::check_output_dir(tmp.file("absent/sub")));
}

// ---- publication scopes ----

TEST(PublishScope, PublishesEverythingAtCommitInOrder) {
  test::TempDir tmp;
  const std::string a = tmp.file("a.csv"), b = tmp.file("sub/b.png");
  test::write_file(a, "old a");
  {
    io::PublishScope scope;
    io::AtomicFile f(a, false);
    f.write("new a");
    f.commit();
    io::write_atomically(b, [](const std::string& t) { test::write_file(t, "new b"); });
    EXPECT_EQ(test::read_file(a), "old a");  // staged, not published
    EXPECT_FALSE(fs::exists(b));
    scope.commit();
  }
  EXPECT_EQ(test::read_file(a), "new a");
  EXPECT_EQ(test::read_file(b), "new b");
  EXPECT_EQ(count_files(tmp.path()), 2u);
}

TEST(PublishScope, WithoutCommitNothingIsPublishedAndTempFilesGo) {
  test::TempDir tmp;
  const std::string a = tmp.file("a.csv"), b = tmp.file("b.csv");
  test::write_file(a, "old a");
  {
    io::PublishScope scope;
    io::AtomicFile f(a, false);
    f.write("new a");
    f.commit();
    io::AtomicFile g(b, false);
    g.write("new b");
    g.commit();
  }
  EXPECT_EQ(test::read_file(a), "old a");
  EXPECT_FALSE(fs::exists(b));
  EXPECT_EQ(count_files(tmp.path()), 1u);
}

TEST(PublishScope, NestedScopesPublishAtTheOuterCommit) {
  test::TempDir tmp;
  const std::string a = tmp.file("a.csv");
  {
    io::PublishScope outer;
    {
      io::PublishScope inner;
      io::write_atomically(a, [](const std::string& t) { test::write_file(t, "a"); });
      inner.commit();
    }
    EXPECT_FALSE(fs::exists(a));
    outer.commit();
  }
  EXPECT_EQ(test::read_file(a), "a");
  // An inner scope abandoned (its run failed) discards everything and fails the outer commit.
  const std::string b = tmp.file("b.csv");
  {
    io::PublishScope outer;
    io::write_atomically(b, [](const std::string& t) { test::write_file(t, "b"); });
    { io::PublishScope inner; }
    EXPECT_THROW(outer.commit(), DataError);
  }
  EXPECT_FALSE(fs::exists(b));
  EXPECT_EQ(count_files(tmp.path()), 1u);
  // Outside any scope, a commit publishes at once again.
  io::write_atomically(b, [](const std::string& t) { test::write_file(t, "b"); });
  EXPECT_EQ(test::read_file(b), "b");
}

TEST(PublishScope, ATargetTurnedIntoAFifoStopsThePublicationThere) {
  test::TempDir tmp;
  const std::string a = tmp.file("a.csv"), b = tmp.file("b.csv"), c = tmp.file("c.csv");
  {
    io::PublishScope scope;
    for (const std::string& p : {a, b, c}) io::write_atomically(p, [](const std::string& t) { test::write_file(t, "x"); });
    ASSERT_EQ(::mkfifo(b.c_str(), 0600), 0);
    EXPECT_THROW(scope.commit(), UsageError);
  }
  EXPECT_TRUE(fs::exists(a));
  EXPECT_TRUE(is_fifo(b));
  EXPECT_FALSE(fs::exists(c));
  EXPECT_EQ(count_entries(tmp.path()), 2u);  // a and the FIFO: no temp file left
}

// ---- temp files a killed run left ----

namespace {
pid_t dead_pid() {
  const pid_t pid = fork();
  if (pid == 0) _exit(0);
  int status = 0;
  waitpid(pid, &status, 0);
  return pid;
}
}  // namespace

TEST(AtomicFile, RemovesTheStaleTempFilesOfItsTarget) {
  test::TempDir tmp;
  const pid_t dead = dead_pid();
  const auto past = fs::file_time_type::clock::now() - std::chrono::hours(1);
  auto temp = [&](const std::string& name) {
    test::write_file(tmp.file(name), "");
    fs::last_write_time(tmp.file(name), past);
    return tmp.file(name);
  };
  const std::string stale1 = temp(".out.tmp" + std::to_string(dead) + "_0.csv");
  const std::string stale2 = temp(".out.tmp" + std::to_string(dead) + "_17.csv");
  const std::string live = temp(".out.tmp" + std::to_string(::getppid()) + "_0.csv");  // a running process
  const std::string own = temp(".out.tmp" + std::to_string(::getpid()) + "_999.csv");  // this process's
  const std::string other = temp(".other.tmp" + std::to_string(dead) + "_0.csv");   // another target's
  const std::string not_ours = temp(".out.tmpx" + std::to_string(dead) + "_0.csv");
  const std::string fresh = tmp.file(".out.tmp" + std::to_string(dead) + "_5.csv");  // newer than this process
  test::write_file(fresh, "");
  fs::last_write_time(fresh, fs::file_time_type::clock::now() + std::chrono::hours(1));
  {
    io::AtomicFile f(tmp.file("out.csv"), false);
    f.write("x");
    f.commit();
  }
  EXPECT_FALSE(fs::exists(stale1));
  EXPECT_FALSE(fs::exists(stale2));
  for (const std::string& kept : {live, own, other, not_ours, fresh}) EXPECT_TRUE(fs::exists(kept)) << kept;
  EXPECT_EQ(test::read_file(tmp.file("out.csv")), "x");
  // The other target's leftover goes when that target is written (write_atomically too).
  io::write_atomically(tmp.file("other.csv"), [](const std::string& t) { test::write_file(t, "y"); });
  EXPECT_FALSE(fs::exists(other));
}

}}  // namespace PIPESCAN_TEST_UNIT
