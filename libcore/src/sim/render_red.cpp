// A visible red laser seen by a colour camera (mono CCTV rigs, docs/rendering.md): the
// wall's colour image and the ring's grey signal from the IR model, the ring added to the
// channels by a red laser's response on a Bayer sensor (most in red, a little in green).
#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>

#include "render_detail.hpp"

namespace pipescan::sim::detail {

namespace {
// Channel responses to a 650 nm line, BGR: the green filter passes a few per cent of it.
constexpr double kRedResponse[3] = {0.02, 0.06, 1.0};
}  // namespace

cv::Mat render_red_laser(const IrJob& job, const Wall& wall, const Wall& wall_rgb, const Sheet& sheet,
                         const Speckle& speckle, const LaserConfig& laser, const RgbConfig& rgb, uint64_t seed,
                         int threads) {
  LaserConfig signal_only = laser;
  signal_only.ambient = 0;
  signal_only.read_noise = 0;  // the colour image carries the sensor's noise
  signal_only.bit_depth = 8;
  const cv::Mat ring = render_ir(job, wall, sheet, speckle, signal_only, seed, threads);
  cv::Mat img = render_rgb(*job.table, job.cam, wall_rgb, rgb, seed, threads);
  for (int v = 0; v < img.rows; ++v) {
    const uint8_t* s = ring.ptr<uint8_t>(v);
    cv::Vec3b* p = img.ptr<cv::Vec3b>(v);
    for (int u = 0; u < img.cols; ++u) {
      if (!s[u]) continue;
      for (int c = 0; c < 3; ++c)
        p[u][c] = uint8_t(std::clamp(std::lround(p[u][c] + kRedResponse[c] * s[u]), 0L, 255L));
    }
  }
  return img;
}

}  // namespace pipescan::sim::detail
