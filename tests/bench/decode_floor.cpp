// pipescan_decode_floor <deployment> [threads] [--imread]: the floor of the profiling chain's speed, i.e.
// only reading and decoding the PNGs triangulate reads (left, right and rgb of every frame of
// frames.csv), with the same decoder (io::read_image: libdeflate, the fastest we have; cv::imread
// with --imread, for comparison) and the same scheduling (core::ordered_parallel: frames to
// free workers, at most 4 x threads ahead).
// Prints "decode floor: N frames in S s = F frames/s (T threads)". Used by pipeline_profiling.sh.
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include "pipescan/core/memory.hpp"
#include "pipescan/core/ordered_parallel.hpp"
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
    cv::setNumThreads(1);  // as triangulate: the frames are the parallelism
    const auto t0 = std::chrono::steady_clock::now();
    size_t bytes = 0;
    core::ordered_parallel<size_t>(
        frames.size(), threads, size_t(4 * threads),
        [&](size_t i) {
          size_t sz = 0;
          for (deploy::Camera cam : {deploy::Camera::Left, deploy::Camera::Right, deploy::Camera::Rgb}) {
            const std::string p = d.frame_path(cam, frames[i].frame);
            if (!std::filesystem::exists(p)) continue;
            cv::Mat m = imread ? io::opencv_imread(p, cv::IMREAD_UNCHANGED) : io::read_image(p);
            sz += m.total() * m.elemSize();
          }
          return sz;
        },
        [&](size_t, size_t& sz) { bytes += sz; });
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("decode floor: %zu frames in %.3f s = %.2f frames/s (%d threads, %.0f MB decoded, %s)\n", frames.size(),
                s, double(frames.size()) / s, threads, double(bytes) / 1e6, imread ? "cv::imread" : "io::read_image");
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pipescan_decode_floor: error: %s\n", e.what());
    return 1;
  }
}
