// The frame writer pool and the stereo pairing (ingest/frames.hpp).
#include "pipescan/ingest/frames.hpp"

#include <algorithm>
#include <numeric>

#include "pipescan/io/image_write.hpp"

namespace pipescan::ingest {

const char* camera_dir(int camera) {
  static const char* d[kCameras] = {"left", "right", "rgb"};
  return d[camera];
}

FrameWriter::FrameWriter(std::string frames_dir, int threads, int png_compression)
    : dir_(std::move(frames_dir)), compression_(png_compression), max_queue_(size_t(2 * std::max(1, threads))) {
  for (int i = 0; i < std::max(1, threads); ++i) pool_.emplace_back([this] { work(); });
}

FrameWriter::~FrameWriter() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    closing_ = true;
    queue_.clear();
  }
  cv_.notify_all();
  for (auto& t : pool_)
    if (t.joinable()) t.join();
}

std::string FrameWriter::temp_path(int camera, long seq) const {
  return dir_ + "/" + camera_dir(camera) + "/in_" + std::to_string(seq) + ".png";
}

void FrameWriter::submit(FrameJob job) {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [&] { return queue_.size() < max_queue_ || error_; });
  if (error_) std::rethrow_exception(error_);
  whats_[size_t(job.camera)][job.seq] = job.what;
  queue_.push_back(std::move(job));
  cv_.notify_all();
}

void FrameWriter::work() {
  for (;;) {
    FrameJob job;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return !queue_.empty() || closing_; });
      if (queue_.empty()) return;
      job = std::move(queue_.front());
      queue_.pop_front();
      cv_.notify_all();
    }
    try {
      const cv::Mat img = decode_image(job.image, job.camera != 2, job.what);
      // No fsync per image: the folder is published by one rename at the end, or removed.
      io::write_png(temp_path(job.camera, job.seq), img, compression_, /*sync=*/false);
      std::lock_guard<std::mutex> lock(mu_);
      sizes_[size_t(job.camera)][job.seq] = img.size();
    } catch (...) {
      std::lock_guard<std::mutex> lock(mu_);
      if (!error_) error_ = std::current_exception();
      queue_.clear();
      cv_.notify_all();
    }
  }
}

void FrameWriter::finish() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    closing_ = true;
  }
  cv_.notify_all();
  for (auto& t : pool_) t.join();
  pool_.clear();
  if (error_) std::rethrow_exception(error_);
}

namespace {
std::vector<long> by_stamp(const std::vector<int64_t>& stamps) {
  std::vector<long> idx(stamps.size());
  std::iota(idx.begin(), idx.end(), 0L);
  std::stable_sort(idx.begin(), idx.end(), [&](long a, long b) { return stamps[size_t(a)] < stamps[size_t(b)]; });
  return idx;
}
}  // namespace

FrameMatch match_frames(const std::array<std::vector<int64_t>, kCameras>& st, int64_t tol) {
  FrameMatch m;
  const std::vector<long> L = by_stamp(st[0]), R = by_stamp(st[1]), C = by_stamp(st[2]);
  size_t i = 0, j = 0;
  while (i < L.size() && j < R.size()) {
    const int64_t l = st[0][size_t(L[i])], r = st[1][size_t(R[j])];
    if (std::llabs(l - r) <= tol) {
      m.frames.push_back({L[i], R[j], -1, l});
      ++i, ++j;
    } else if (l < r) {
      ++m.left_unmatched, ++i;
    } else {
      ++m.right_unmatched, ++j;
    }
  }
  m.left_unmatched += long(L.size() - i);
  m.right_unmatched += long(R.size() - j);
  // RGB: the nearest unused image within the tolerance, in time order.
  size_t k = 0;
  long used = 0;
  for (FrameMatch::Frame& f : m.frames) {
    while (k < C.size() && st[2][size_t(C[k])] < f.stamp_ns - tol) ++k;
    if (k < C.size() && std::llabs(st[2][size_t(C[k])] - f.stamp_ns) <= tol) {
      // A later image nearer to this frame wins over this one.
      while (k + 1 < C.size() && std::llabs(st[2][size_t(C[k + 1])] - f.stamp_ns) < std::llabs(st[2][size_t(C[k])] - f.stamp_ns))
        ++k;
      f.rgb = C[k++];
      ++used;
    } else {
      ++m.without_rgb;
    }
  }
  m.rgb_unmatched = long(C.size()) - used;
  return m;
}

}  // namespace pipescan::ingest
