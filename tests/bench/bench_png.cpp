// PNG decoding of the frames the tools read (docs/benchmarks.md, "PNG decoding: ours vs
// libspng"): io::decode_png (libdeflate's inflate, our unfilter) against libspng (Debian's
// libspng, on zlib) and libpng (cv::imdecode, what cv::imread uses), each producing the cv::Mat
// the tools use (BGR order, native 16-bit); and their encoding ("PNG encoding"): io::encode_png
// against cv::imencode. The frames: one pipesim render of lab-445's wall at the robot's
// 1280x720, IR left in 8 and 16 bit and RGB, PNGs from libpng at zlib level 1 (the decoders'
// fixed input). items_per_second is images per second; bytes_per_second counts pixel bytes.
#include <benchmark/benchmark.h>

#include <opencv2/imgcodecs.hpp>

#include <cstring>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "pipescan/io/image_write.hpp"
#include "pipescan/io/png.hpp"
#include "pipescan/sim/render.hpp"
#include "pipescan/sim/scene.hpp"
#include "pipescan/sim/scene_surface.hpp"

#ifdef PIPESCAN_BENCH_SPNG
#include <spng.h>
#endif

namespace {

using namespace pipescan;
using Bytes = std::vector<uchar>;

// ir8, ir16, rgb8: the PNG bytes and the image they hold.
struct Frame {
  Bytes png;
  cv::Mat img;
};
const std::map<std::string, Frame>& frames() {
  static const std::map<std::string, Frame> f = [] {
    std::map<std::string, Frame> out;
    const sim::ScenePipeSurface surface(sim::load_scene(std::string(PIPESCAN_SOURCE_DIR) + "/samples/scenes/lab-445.yml"));
    sim::RobotPose pose;
    pose.chainage_m = 1.0;
    for (int depth : {8, 16}) {
      sim::LaserConfig laser;
      laser.distance_mm = 300;  // lab-445's rig: the whole ring in the frame
      laser.bit_depth = depth;
      const sim::Renderer r(sim::default_rig(60, 100, 1280, 720), laser, sim::RgbConfig{});
      const sim::FrameImages img = r.render(surface, pose, 7);
      auto add = [&](const std::string& name, const cv::Mat& m) {
        Frame& fr = out[name];
        cv::imencode(".png", m, fr.png, {cv::IMWRITE_PNG_COMPRESSION, 1});
        fr.img = m;
      };
      add(depth == 8 ? "ir8" : "ir16", img.left);
      if (depth == 8) add("rgb8", img.rgb);
    }
    return out;
  }();
  return f;
}

bool same(const cv::Mat& a, const cv::Mat& b) {
  if (a.type() != b.type() || a.size() != b.size()) return false;
  for (int y = 0; y < a.rows; ++y)
    if (std::memcmp(a.ptr(y), b.ptr(y), size_t(a.cols) * a.elemSize()) != 0) return false;
  return true;
}

cv::Mat ours(const Bytes& png) { return io::decode_png(png.data(), png.size(), "bench.png"); }
cv::Mat libpng(const Bytes& png) { return cv::imdecode(png, cv::IMREAD_UNCHANGED); }

#ifdef PIPESCAN_BENCH_SPNG
// libspng into the tools' layout: SPNG_FMT_PNG keeps the file's channels and depth (16-bit in
// host order), then RGB -> BGR in place. CRCs checked (libspng's default).
cv::Mat spng(const Bytes& png) {
  spng_ctx* ctx = spng_ctx_new(0);
  if (!ctx) throw std::bad_alloc();
  struct Free {
    spng_ctx* c;
    ~Free() { spng_ctx_free(c); }
  } free_ctx{ctx};
  spng_ihdr h{};
  size_t n = 0;
  if (spng_set_png_buffer(ctx, png.data(), png.size()) || spng_get_ihdr(ctx, &h) ||
      spng_decoded_image_size(ctx, SPNG_FMT_PNG, &n))
    throw std::runtime_error("libspng: bad header");
  const int ch = h.color_type == SPNG_COLOR_TYPE_GRAYSCALE ? 1 : h.color_type == SPNG_COLOR_TYPE_TRUECOLOR ? 3 : 4;
  cv::Mat img(int(h.height), int(h.width), CV_MAKETYPE(h.bit_depth == 16 ? CV_16U : CV_8U, ch));
  if (n != img.total() * img.elemSize()) throw std::runtime_error("libspng: unexpected size");
  if (spng_decode_image(ctx, img.data, n, SPNG_FMT_PNG, 0)) throw std::runtime_error("libspng: decode failed");
  if (ch >= 3) {
    for (int y = 0; y < img.rows; ++y) {
      uchar* p = img.ptr(y);
      if (img.depth() == CV_8U) {
        for (int x = 0; x < img.cols; ++x, p += ch) std::swap(p[0], p[2]);
      } else {
        auto* q = reinterpret_cast<uint16_t*>(p);
        for (int x = 0; x < img.cols; ++x, q += ch) std::swap(q[0], q[2]);
      }
    }
  }
  return img;
}
#endif

template <cv::Mat (*Decode)(const Bytes&)>
void BM_Decode(benchmark::State& state, const std::string& name) {
  const Frame& f = frames().at(name);
  if (!same(Decode(f.png), f.img)) {
    state.SkipWithError("decoded pixels differ from the rendered image");
    return;
  }
  for (auto _ : state) {
    cv::Mat m = Decode(f.png);
    benchmark::DoNotOptimize(m.data);
  }
  state.SetItemsProcessed(state.iterations());
  state.SetBytesProcessed(int64_t(state.iterations()) * int64_t(f.img.total() * f.img.elemSize()));
  state.counters["png_kB"] = double(f.png.size()) / 1024;
}

// Encoding the same images: io::encode_png (ours: Sub/Up rows, libdeflate) against
// cv::imencode (libpng's adaptive filters + zlib), both at level 1 as pipesim writes frames.
Bytes encode_ours(const cv::Mat& m) { return io::encode_png(m, 1); }
Bytes encode_libpng(const cv::Mat& m) {
  Bytes b;
  cv::imencode(".png", m, b, {cv::IMWRITE_PNG_COMPRESSION, 1});
  return b;
}
template <Bytes (*Encode)(const cv::Mat&)>
void BM_Encode(benchmark::State& state, const std::string& name) {
  const Frame& f = frames().at(name);
  const Bytes once = Encode(f.img);
  if (!same(libpng(once), f.img)) {
    state.SkipWithError("encoded pixels differ from the rendered image");
    return;
  }
  for (auto _ : state) {
    Bytes b = Encode(f.img);
    benchmark::DoNotOptimize(b.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.SetBytesProcessed(int64_t(state.iterations()) * int64_t(f.img.total() * f.img.elemSize()));
  state.counters["png_kB"] = double(once.size()) / 1024;
}

void register_png_benchmarks() {
  for (const char* name : {"ir8", "ir16", "rgb8"}) {
    benchmark::RegisterBenchmark((std::string("BM_PngDecode/ours/") + name).c_str(), BM_Decode<ours>, name)
        ->Unit(benchmark::kMillisecond);
#ifdef PIPESCAN_BENCH_SPNG
    benchmark::RegisterBenchmark((std::string("BM_PngDecode/libspng/") + name).c_str(), BM_Decode<spng>, name)
        ->Unit(benchmark::kMillisecond);
#endif
    benchmark::RegisterBenchmark((std::string("BM_PngDecode/libpng/") + name).c_str(), BM_Decode<libpng>, name)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((std::string("BM_PngEncode/ours/") + name).c_str(), BM_Encode<encode_ours>, name)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((std::string("BM_PngEncode/libpng/") + name).c_str(), BM_Encode<encode_libpng>, name)
        ->Unit(benchmark::kMillisecond);
  }
}
const bool registered = (register_png_benchmarks(), true);

}  // namespace
