#include "pipescan/io/video.hpp"

#include <dlfcn.h>

#include <mutex>
#include <opencv2/imgproc.hpp>

#include "pipescan/core/error.hpp"
#include "pipescan/io/plugin.hpp"

#ifndef PIPESCAN_VIDEO_MODULE
#define PIPESCAN_VIDEO_MODULE ""
#endif

namespace pipescan::io {

namespace {

struct Module {
  int (*open)(const char*, void**, double*, long*, char*, size_t) = nullptr;
  int (*read)(void*, cv::Mat*, double*, char*, size_t) = nullptr;
  void (*close)(void*) = nullptr;
  int (*create)(const char*, const char*, double, int, int, double, void**, char*, size_t, char*, size_t) = nullptr;
  int (*write)(void*, const cv::Mat*, char*, size_t) = nullptr;
  int (*finish)(void*, char*, size_t) = nullptr;
  void (*abandon)(void*) = nullptr;
  std::string error;
};

template <class F>
bool bind(void* h, const char* name, F& f) {
  f = reinterpret_cast<F>(dlsym(h, name));
  return f != nullptr;
}

const Module& module() {
  static Module m;
  static std::once_flag once;
  std::call_once(once, [] {
    const std::string name = "libpipescan_video.so";
    std::string error;
    void* h = open_plugin(name, PIPESCAN_VIDEO_MODULE, "pipescan_video_open", &error);
    if (h && bind(h, "pipescan_video_open", m.open) && bind(h, "pipescan_video_read", m.read) &&
        bind(h, "pipescan_video_close", m.close) && bind(h, "pipescan_video_create", m.create) &&
        bind(h, "pipescan_video_write", m.write) && bind(h, "pipescan_video_finish", m.finish) &&
        bind(h, "pipescan_video_abandon", m.abandon))
      return;
    m.open = nullptr;
    m.error = "video module " + (h ? name + " lacks an entry point" : error);
  });
  return m;
}

const Module& loaded(const std::string& path) {
  const Module& m = module();
  if (!m.open) throw Error(m.error + ": needed for " + path);
  return m;
}

}  // namespace

VideoReader::VideoReader(const std::string& path) : path_(path) {
  const Module& m = loaded(path);
  char err[512] = {0};
  if (m.open(path.c_str(), &handle_, &fps_, &frames_, err, sizeof err) != 0)
    throw DataError(path, std::string("a video FFmpeg can read (MP4, AVI, MKV): ") + err);
}

VideoReader::~VideoReader() {
  if (handle_) module().close(handle_);
}

bool VideoReader::read(cv::Mat& bgr, double& t_s) {
  char err[512] = {0};
  double t_ms = 0;
  const int rc = module().read(handle_, &bgr, &t_ms, err, sizeof err);
  if (rc < 0) throw DataError(path_, "frame " + std::to_string(read_) + ": cannot decode it: " + err);
  if (rc == 0) return false;
  ++read_;
  t_s = t_ms / 1000.0;
  return true;
}

VideoWriter::VideoWriter(const std::string& path, cv::Size size, const VideoEncoding& enc) : path_(path), size_(size) {
  const Module& m = loaded(path);
  if (enc.codec != "h264" && enc.codec != "mpeg4") throw UsageError("video codec: h264 or mpeg4, got '" + enc.codec + "'");
  if (size.width % 2 || size.height % 2)
    throw DataError(path, "frames of even width and height for YUV 4:2:0, got " + std::to_string(size.width) + "x" +
                              std::to_string(size.height));
  char err[512] = {0}, used[16] = {0};
  if (m.create(path.c_str(), enc.codec.c_str(), enc.fps, size.width, size.height, enc.bit_rate_mbps * 1e6, &handle_, used,
               sizeof used, err, sizeof err) != 0)
    throw DataError(path, std::string("cannot write the video: ") + err);
  codec_ = used;
}

VideoWriter::~VideoWriter() {
  if (handle_) module().abandon(handle_);
}

void VideoWriter::write(const cv::Mat& img) {
  if (img.size() != size_ || img.depth() != CV_8U || (img.channels() != 1 && img.channels() != 3))
    throw DataError(path_, "frame " + std::to_string(written_) + ": an 8-bit image of the video's size");
  cv::Mat bgr;
  if (img.channels() == 1) cv::cvtColor(img, bgr, cv::COLOR_GRAY2BGR);
  else bgr = img.isContinuous() ? img : img.clone();
  char err[512] = {0};
  if (module().write(handle_, &bgr, err, sizeof err) != 0)
    throw DataError(path_, "frame " + std::to_string(written_) + ": " + err);
  ++written_;
}

void VideoWriter::finish() {
  char err[512] = {0};
  void* h = handle_;
  handle_ = nullptr;
  if (module().finish(h, err, sizeof err) != 0) throw DataError(path_, err);
}

}  // namespace pipescan::io
