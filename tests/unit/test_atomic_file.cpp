#include <gtest/gtest.h>

#include <filesystem>

#include "pipescan/core/error.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "test_support.hpp"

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
