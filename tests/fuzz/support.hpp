#pragma once
// What the fuzz targets share (docs/reliability.md). All targets are one libFuzzer executable,
// pipescan_fuzz (one link instead of one per reader); the build makes a symlink fuzz_<name> to
// it for each target, and the name it is run under picks the target (or PIPESCAN_FUZZ_TARGET).
// A target feeds the bytes to one reader. A reader may refuse them with a pipescan::Error (a
// clean DataError / UsageError); anything else is a finding: a crash or sanitizer report, an
// exception of another type (its message would not name the file), a hang or a huge allocation
// (libFuzzer's -timeout and -rss_limit_mb).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "pipescan/core/error.hpp"

namespace pipescan::fuzz {

using Entry = void (*)(const uint8_t* data, size_t size);
// As LLVMFuzzerCustomMutator; nullptr: libFuzzer's own mutations.
using Mutator = size_t (*)(uint8_t* data, size_t size, size_t max_size, unsigned seed);
// Called once before the first input (a fixture folder, say); may be nullptr.
using Setup = void (*)();

struct Target {
  const char* name;
  Entry run;
  Mutator mutate = nullptr;
  Setup setup = nullptr;
};

// Registers a target (from a static initialiser in its fuzz_<name>.cpp).
bool add_target(const Target& target);

// This process's scratch folder (created on first use, removed at exit).
const std::string& scratch_dir();
// Writes the bytes to <scratch>/<name> (replacing it) and returns the path.
std::string write_input(const std::string& name, const uint8_t* data, size_t size);
std::string write_input(const std::string& name, const std::string& text);

[[noreturn]] void finding(const std::string& what);
bool verbose();

// Runs f; a pipescan::Error is a clean refusal. Any other exception is not caught: with no
// handler the C++ runtime calls std::terminate at the throw (support.cpp's handler reports the
// finding there, so the sanitizer's stack trace shows where it was thrown).
// With PIPESCAN_FUZZ_VERBOSE set, the refusals are printed (why a seed gets nowhere).
template <class F>
void expect_clean(F&& f) {
  try {
    f();
  } catch (const pipescan::Error& e) {
    if (verbose()) std::fprintf(stderr, "refused: %s\n", e.what());
  }
}

}  // namespace pipescan::fuzz

// Defines a target: PIPESCAN_FUZZ_TARGET(png, nullptr, nullptr) { ... data, size ... }
#define PIPESCAN_FUZZ_TARGET(NAME, MUTATOR, SETUP)                                                          \
  static void pipescan_fuzz_run_##NAME(const uint8_t* data, size_t size);                                   \
  static const bool pipescan_fuzz_reg_##NAME =                                                              \
      pipescan::fuzz::add_target({#NAME, pipescan_fuzz_run_##NAME, MUTATOR, SETUP});                        \
  static void pipescan_fuzz_run_##NAME(const uint8_t* data, size_t size)
