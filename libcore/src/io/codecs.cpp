#include "pipescan/io/codecs.hpp"

#include <dlfcn.h>
#include <unistd.h>

#include <filesystem>
#include <mutex>
#include <vector>

#include "pipescan/core/error.hpp"

#ifndef PIPESCAN_IMGCODECS_MODULE
#define PIPESCAN_IMGCODECS_MODULE ""
#endif

namespace pipescan::io {

namespace {

using ImreadFn = int (*)(const char*, int, cv::Mat*, char*, size_t);
using ImdecodeFn = int (*)(const cv::Mat*, int, cv::Mat*, char*, size_t);

struct Module {
  ImreadFn imread = nullptr;
  ImdecodeFn imdecode = nullptr;
  std::string error;
};

const Module& module() {
  static Module m;
  static std::once_flag once;
  std::call_once(once, [] {
    const std::string name = "libpipescan_imgcodecs.so";
    // Beside the executable's folder (build/bin -> build/lib), then where the build put it,
    // then the loader's search path (LD_LIBRARY_PATH, an installed copy).
    std::vector<std::string> candidates;
    std::error_code ec;
    const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec) {
      candidates.push_back((exe.parent_path().parent_path() / "lib" / name).string());
      candidates.push_back((exe.parent_path() / name).string());
    }
    if (*PIPESCAN_IMGCODECS_MODULE) candidates.push_back(PIPESCAN_IMGCODECS_MODULE);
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
      m.imread = reinterpret_cast<ImreadFn>(dlsym(h, "pipescan_imread"));
      m.imdecode = reinterpret_cast<ImdecodeFn>(dlsym(h, "pipescan_imdecode"));
      if (m.imread && m.imdecode) return;
      tried += (tried.empty() ? "" : ", ") + c + " (no pipescan_imread/pipescan_imdecode)";
      m.imread = nullptr;
      m.imdecode = nullptr;
    }
    m.error = "OpenCV image codecs module " + name + " not found or not loadable (tried " + tried + ")";
  });
  return m;
}

}  // namespace

cv::Mat opencv_imread(const std::string& path, int flags) {
  const Module& m = module();
  if (!m.imread) throw Error(m.error + ": needed to read " + path);
  cv::Mat out;
  char err[512] = {0};
  if (m.imread(path.c_str(), flags, &out, err, sizeof err) != 0)
    throw DataError(path, std::string("an image OpenCV can read (") + err + ")");
  return out;
}

cv::Mat opencv_imdecode(const cv::Mat& buf, int flags, const std::string& name) {
  const Module& m = module();
  if (!m.imdecode) throw Error(m.error + ": needed to decode " + name);
  cv::Mat out;
  char err[512] = {0};
  if (m.imdecode(&buf, flags, &out, err, sizeof err) != 0)
    throw DataError(name, std::string("an image OpenCV can decode (") + err + ")");
  return out;
}

}  // namespace pipescan::io
