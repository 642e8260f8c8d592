// The harness's path checks: outputs that cannot be replaced by a file, and outputs that would
// write over an input (cli/harness.hpp, PathRole).
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/io/atomic_file.hpp"

namespace fs = std::filesystem;

namespace pipescan::cli {

const std::vector<std::string>& deployment_input_parts() {
  static const std::vector<std::string> parts = {"deployment.yml", "pipescan.yml", "calib", "frames", "odometry", "rfid", "truth"};
  return parts;
}

namespace {

// Absolute, `..` removed, symbolic links of the existing leading part resolved.
fs::path resolved(const std::string& path) {
  std::error_code ec;
  fs::path abs = fs::absolute(path, ec);
  if (ec) abs = fs::path(path);
  fs::path r = fs::weakly_canonical(abs, ec);
  return ec ? abs.lexically_normal() : r;
}

// a == b, or a lies inside b (component by component).
bool within(const fs::path& a, const fs::path& b) {
  auto ia = a.begin(), ib = b.begin();
  for (; ib != b.end(); ++ia, ++ib) {
    if (ib->empty() && std::next(ib) == b.end()) break;  // b's trailing separator
    if (ia == a.end() || *ia != *ib) return false;
  }
  return true;
}

// Something no output may touch: `path` itself (and, when `tree`, everything inside it).
struct Protected {
  fs::path path;
  std::string shown;  // the path as the user gave it
  std::string what;   // "raw data of the deployment D", "an input of this run"
  bool tree;
};

void add_deployment(std::vector<Protected>& out, const std::string& dir) {
  const std::string base = (!dir.empty() && dir.back() == '/') ? dir : dir + "/";
  for (const std::string& part : deployment_input_parts())
    out.push_back({resolved(base + part), base + part, "an input of the deployment " + dir, true});
}

bool is_deployment_folder(const std::string& path) {
  std::error_code ec;
  return fs::is_directory(path, ec) && fs::exists(fs::path(path) / "deployment.yml", ec);
}

std::vector<Protected> protected_paths(const std::vector<PathArg>& args) {
  std::vector<Protected> out;
  for (const PathArg& a : args) {
    switch (a.role) {
      case PathRole::Deployment:
        add_deployment(out, a.value);
        break;
      case PathRole::Input:
        if (is_deployment_folder(a.value)) add_deployment(out, a.value);
        else out.push_back({resolved(a.value), a.value, "an input of this run (" + a.name + ")", true});
        break;
      case PathRole::DerivedInput:
        out.push_back({resolved(a.value), a.value, "an input folder of this run (" + a.name + ")", false});
        break;
      default:
        break;
    }
  }
  return out;
}

}  // namespace

void check_paths(const std::vector<PathArg>& args) {
  const std::vector<Protected> inputs = protected_paths(args);
  for (const PathArg& a : args) {
    if (a.role != PathRole::Output && a.role != PathRole::OutputDir) continue;
    const fs::path out = resolved(a.value);
    for (const Protected& in : inputs) {
      const bool hit = in.tree ? within(out, in.path) : out == in.path;
      if (!hit) continue;
      std::string msg = "output " + a.value + (out == in.path ? " is " : " lies inside ") + in.shown + ", " + in.what;
      std::error_code ec;
      if (out != fs::absolute(a.value, ec).lexically_normal())  // through a symbolic link
        msg += " (" + a.value + " resolves to " + out.string() + ")";
      msg += "; no tool writes over its inputs or into a deployment's raw data (docs/layout.md): give another output";
      throw UsageError(msg);
    }
    if (a.role == PathRole::Output) io::check_output_file(a.value);
    else io::check_output_dir(a.value);
  }
}

void flush_stdout() {
  errno = 0;
  std::cout.flush();  // synced with stdio: flushes stdout, errno says why it failed
  int e = errno;
  if (std::fflush(stdout) != 0 && !e) e = errno;
  if (std::ferror(stdout) || !std::cout)
    throw DataError("standard output", std::string("write failed: ") + (e ? std::strerror(e) : "stream error"));
}

}  // namespace pipescan::cli
