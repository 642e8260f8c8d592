// pipescan_decode_floor <deployment> [threads] [--imread]: the floor of the profiling chain's speed, i.e.
// only reading and decoding the PNGs triangulate reads (left, right and rgb of every frame of
// frames.csv), with the same decoder (io::read_image: libdeflate, the fastest we have; cv::imread
// with --imread, for comparison) and the same batches of 2 x threads frames.
// Prints "decode floor: N frames in S s = F frames/s (T threads)". Used by pipeline_profiling.sh.
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include "pipescan/core/memory.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/codecs.hpp"
#include "pipescan/io/png.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  if (argc < 2) {
    std::fprintf(stderr, "usage: pipescan_decode_floor <deployment> [threads] [--imread]\n");
    return 2;
  }
  try {
    const int threads = argc > 2 ? std::max(1, std::atoi(argv[2])) : std::max(1, cv::getNumberOfCPUs());
    const bool imread = argc > 3 && std::string(argv[3]) == "--imread";
    core::reuse_frame_buffers();  // as triangulate does
    auto d = deploy::Deployment::open(argv[1]);
    const auto frames = d.frames();
    const size_t batch = size_t(2 * threads);
    cv::setNumThreads(threads);
    const auto t0 = std::chrono::steady_clock::now();
    size_t bytes = 0;
    for (size_t b0 = 0; b0 < frames.size(); b0 += batch) {
      const size_t n = std::min(batch, frames.size() - b0);
      std::vector<size_t> sizes(n, 0);
      cv::parallel_for_(
          cv::Range(0, int(n)),
          [&](const cv::Range& r) {
            for (int k = r.start; k < r.end; ++k)
              for (deploy::Camera cam : {deploy::Camera::Left, deploy::Camera::Right, deploy::Camera::Rgb}) {
                const std::string p = d.frame_path(cam, frames[b0 + size_t(k)].frame);
                if (!std::filesystem::exists(p)) continue;
                cv::Mat m = imread ? io::opencv_imread(p, cv::IMREAD_UNCHANGED) : io::read_image(p);
                sizes[size_t(k)] += m.total() * m.elemSize();
              }
          },
          double(n));
      for (size_t s : sizes) bytes += s;
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("decode floor: %zu frames in %.3f s = %.2f frames/s (%d threads, %.0f MB decoded, %s)\n", frames.size(),
                s, double(frames.size()) / s, threads, double(bytes) / 1e6, imread ? "cv::imread" : "io::read_image");
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pipescan_decode_floor: error: %s\n", e.what());
    return 1;
  }
}
