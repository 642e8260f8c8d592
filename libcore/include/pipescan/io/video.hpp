#pragma once
// Video files through libpipescan_video.so (io/video_module.cpp), dlopen'ed on first use like
// the imgcodecs module: reading MP4/AVI/MKV and writing through FFmpeg (libavformat, libavcodec),
// H.264 (libx264) or MPEG-4 part 2 at a set bit rate. Throws
// pipescan::Error when the module cannot be loaded, DataError naming the file otherwise.
#include <opencv2/core.hpp>
#include <string>

namespace pipescan::io {

class VideoReader {
 public:
  explicit VideoReader(const std::string& path);
  ~VideoReader();
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;
  // The next frame (BGR) and its presentation time in s from the file's start; false at the end.
  bool read(cv::Mat& bgr, double& t_s);
  double fps() const { return fps_; }
  long frame_count() const { return frames_; }  // the container's count (0 when unknown)

 private:
  std::string path_;
  void* handle_ = nullptr;
  double fps_ = 0;
  long frames_ = 0;
  long read_ = 0;
};

struct VideoEncoding {
  std::string codec = "h264";  // "h264" (libx264) or "mpeg4" (MPEG-4 part 2, the fallback)
  double bit_rate_mbps = 5;
  double fps = 15;
};

class VideoWriter {
 public:
  // The container from the file name (.mp4, .mkv, .avi). FFmpeg writes the file in place: use it
  // inside a folder that is published as a whole (pipesim's <out>.partial), not on a final path.
  VideoWriter(const std::string& path, cv::Size size, const VideoEncoding& enc);
  ~VideoWriter();
  VideoWriter(const VideoWriter&) = delete;
  VideoWriter& operator=(const VideoWriter&) = delete;
  void write(const cv::Mat& bgr);  // 8-bit BGR (grey is expanded) of the writer's size
  void finish();                   // flushes the encoder and closes the file
  const std::string& codec() const { return codec_; }  // what was used: "h264" or "mpeg4"

 private:
  std::string path_, codec_;
  cv::Size size_;
  void* handle_ = nullptr;
  long written_ = 0;
};

}  // namespace pipescan::io
