#include "pipescan/io/plugin.hpp"

#include <dlfcn.h>

#include <filesystem>
#include <vector>

namespace pipescan::io {

void* open_plugin(const std::string& name, const char* build_path, const char* probe_symbol, std::string* error) {
  std::vector<std::string> candidates;
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back((exe.parent_path().parent_path() / "lib" / name).string());
    candidates.push_back((exe.parent_path() / name).string());
  }
  if (build_path && *build_path) candidates.push_back(build_path);
  candidates.push_back(name);
  std::string tried;
  for (const auto& c : candidates) {
    if (c.find('/') != std::string::npos && !std::filesystem::exists(c, ec)) {
      tried += (tried.empty() ? "" : ", ") + c;
      continue;
    }
    void* h = dlopen(c.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!h) {
      const char* e = dlerror();
      tried += (tried.empty() ? "" : ", ") + c + " (" + (e ? e : "?") + ")";
      continue;
    }
    if (dlsym(h, probe_symbol)) return h;
    tried += (tried.empty() ? "" : ", ") + c + " (no " + probe_symbol + ")";
  }
  if (error) *error = name + " not found or not loadable (tried " + tried + ")";
  return nullptr;
}

}  // namespace pipescan::io
