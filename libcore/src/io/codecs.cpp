#include "pipescan/io/codecs.hpp"

#include <dlfcn.h>
#include <mutex>
#include <string>

#include "pipescan/core/error.hpp"
#include "pipescan/io/plugin.hpp"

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
    std::string error;
    void* h = open_plugin(name, PIPESCAN_IMGCODECS_MODULE, "pipescan_imread", &error);
    if (h) {
      m.imread = reinterpret_cast<ImreadFn>(dlsym(h, "pipescan_imread"));
      m.imdecode = reinterpret_cast<ImdecodeFn>(dlsym(h, "pipescan_imdecode"));
      if (m.imread && m.imdecode) return;
      m.imread = nullptr;
      error = name + " has no pipescan_imdecode";
    }
    m.error = "OpenCV image codecs module " + error;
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
