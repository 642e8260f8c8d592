#pragma once
// The camera frames of a run: decoded and written as PNGs by a pool of workers while the bag
// is read (a bounded queue: memory stays flat), then paired by stamp and renumbered.
#include <opencv2/core.hpp>

#include <array>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "pipescan/ingest/decode.hpp"

namespace pipescan::ingest {

constexpr int kCameras = 3;  // left, right, rgb
const char* camera_dir(int camera);  // "left", "right", "rgb"

struct FrameJob {
  int camera = 0;
  long seq = 0;       // arrival order within the camera
  ImageData image;
  std::string what;   // "run.bag: /left/image_raw message 12", for errors
};

class FrameWriter {
 public:
  // Writes under `frames_dir` (<folder>/frames), each image as <camera>/in_<seq>.png.
  FrameWriter(std::string frames_dir, int threads, int png_compression);
  ~FrameWriter();
  // Queues one image; blocks while the queue is full. Rethrows a worker's error.
  void submit(FrameJob job);
  // Waits for every queued image; rethrows the first worker error.
  void finish();
  std::string temp_path(int camera, long seq) const;
  // The decoded size of every image, by camera and seq (after finish()).
  const std::map<long, cv::Size>& sizes(int camera) const { return sizes_[size_t(camera)]; }
  const std::map<long, std::string>& names(int camera) const { return whats_[size_t(camera)]; }

 private:
  void work();
  std::string dir_;
  int compression_;
  std::deque<FrameJob> queue_;
  size_t max_queue_;
  bool closing_ = false;
  std::exception_ptr error_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::thread> pool_;
  std::array<std::map<long, cv::Size>, kCameras> sizes_;
  std::array<std::map<long, std::string>, kCameras> whats_;
};

// Left and right images paired by stamp, each pair the nearest within `tolerance_ns` in time
// order, and the RGB image nearest the left one within the same tolerance.
struct FrameMatch {
  struct Frame {
    long left = -1, right = -1, rgb = -1;  // seq per camera (rgb -1: none)
    int64_t stamp_ns = 0;                  // the left image's
  };
  std::vector<Frame> frames;
  long left_unmatched = 0, right_unmatched = 0, rgb_unmatched = 0, without_rgb = 0;
};
FrameMatch match_frames(const std::array<std::vector<int64_t>, kCameras>& stamps_by_seq, int64_t tolerance_ns);

}  // namespace pipescan::ingest
