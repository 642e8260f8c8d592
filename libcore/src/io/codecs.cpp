#include "pipescan/io/codecs.hpp"

#include <dlfcn.h>
#include <mutex>
#include <string>
#include <vector>

#include "pipescan/core/error.hpp"
#include "pipescan/io/plugin.hpp"

#ifndef PIPESCAN_IMGCODECS_MODULE
#define PIPESCAN_IMGCODECS_MODULE ""
#endif

namespace pipescan::io {

namespace {

using ImreadFn = int (*)(const char*, int, cv::Mat*, char*, size_t);
using ImdecodeFn = int (*)(const cv::Mat*, int, cv::Mat*, char*, size_t);
using ImwriteFn = int (*)(const char*, const cv::Mat*, const int*, size_t, char*, size_t);
using ImencodeFn = int (*)(const char*, const cv::Mat*, const int*, size_t, std::vector<unsigned char>*, char*, size_t);

struct Module {
  ImreadFn imread = nullptr;
  ImdecodeFn imdecode = nullptr;
  ImwriteFn imwrite = nullptr;
  ImencodeFn imencode = nullptr;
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
      m.imwrite = reinterpret_cast<ImwriteFn>(dlsym(h, "pipescan_imwrite"));
      m.imencode = reinterpret_cast<ImencodeFn>(dlsym(h, "pipescan_imencode"));
      if (m.imread && m.imdecode && m.imwrite && m.imencode) return;
      m = Module{};
      error = name + " lacks one of pipescan_imdecode, pipescan_imwrite, pipescan_imencode";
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

bool opencv_imwrite(const std::string& path, const cv::Mat& img, const std::vector<int>& params) {
  const Module& m = module();
  if (!m.imwrite) throw Error(m.error + ": needed to write " + path);
  char err[512] = {0};
  const int r = m.imwrite(path.c_str(), &img, params.data(), params.size(), err, sizeof err);
  if (r < 0) throw DataError(path, std::string("an image OpenCV can write (") + err + ")");
  return r == 1;
}

bool opencv_imencode(const std::string& ext, const cv::Mat& img, std::vector<unsigned char>& buf,
                     const std::vector<int>& params) {
  const Module& m = module();
  if (!m.imencode) throw Error(m.error + ": needed to encode a " + ext + " image");
  char err[512] = {0};
  const int r = m.imencode(ext.c_str(), &img, params.data(), params.size(), &buf, err, sizeof err);
  if (r < 0) throw DataError(ext + " image", std::string("an image OpenCV can encode (") + err + ")");
  return r == 1;
}

}  // namespace pipescan::io
