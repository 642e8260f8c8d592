// PNG writing (io/image_write.hpp, encode_png): our encoder for the images pipescan writes (8/16-bit grey,
// BGR, BGRA), libdeflate for the deflate stream. libpng + zlib spent ~20 % of an IR-only
// pipesim frame encoding it (five trial filters per row, then zlib); here each row takes the
// better of the Sub and Up filters (a sum of absolute residuals, both passes vectorised) and
// the image is deflated in one libdeflate call: 2.3-4x less CPU, files 1-3 % smaller
// (docs/benchmarks.md, "PNG encoding").
// Tools that write PNGs therefore do not link OpenCV's image codecs (~120 libraries at start-up).
#include <libdeflate.h>

#include <opencv2/core.hpp>

#include <algorithm>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "pipescan/core/error.hpp"
#include "pipescan/io/image_write.hpp"

namespace pipescan::io {

namespace {

void put32(std::vector<uint8_t>& out, uint32_t v) {
  const uint8_t b[4] = {uint8_t(v >> 24), uint8_t(v >> 16), uint8_t(v >> 8), uint8_t(v)};
  out.insert(out.end(), b, b + 4);
}

// One chunk: length, type, data, CRC-32 of type and data.
void chunk(std::vector<uint8_t>& out, const char* type, const uint8_t* data, size_t n) {
  put32(out, uint32_t(n));
  const size_t at = out.size();
  out.insert(out.end(), type, type + 4);
  if (n) out.insert(out.end(), data, data + n);
  put32(out, libdeflate_crc32(0, out.data() + at, n + 4));
}

// A row in PNG's sample order: RGB[A] for OpenCV's BGR[A], 16-bit samples big-endian.
void png_row(const uint8_t* src, uint8_t* dst, int width, int channels, int depth) {
  if (depth == 8) {
    if (channels == 1) {
      std::memcpy(dst, src, size_t(width));
      return;
    }
    for (int x = 0; x < width; ++x, src += channels, dst += channels) {
      dst[0] = src[2];
      dst[1] = src[1];
      dst[2] = src[0];
      if (channels == 4) dst[3] = src[3];
    }
    return;
  }
  const auto* s = reinterpret_cast<const uint16_t*>(src);
  static const int kBgr[4] = {2, 1, 0, 3};
  for (int x = 0; x < width; ++x)
    for (int k = 0; k < channels; ++k) {
      const uint16_t v = s[size_t(x) * channels + (channels == 1 ? 0 : kBgr[k])];
      dst[2 * (size_t(x) * channels + k)] = uint8_t(v >> 8);
      dst[2 * (size_t(x) * channels + k) + 1] = uint8_t(v);
    }
}

// |v| of a residual read as a signed byte, summed: the usual filter heuristic.
inline unsigned residual(uint8_t v) { return v < 128 ? v : 256u - v; }

// Filters row `cur` (n bytes, bpp bytes a pixel; `prev` the previous raw row, zeros for the
// first) into out[0] (the filter type) and out[1..n]: Sub or Up, whichever sums less (Up is
// written in place, Sub into the scratch `sub` and copied over when it wins).
void filter_row(const uint8_t* cur, const uint8_t* prev, size_t n, size_t bpp, uint8_t* sub, uint8_t* out) {
  unsigned sum_sub = 0, sum_up = 0;
  for (size_t i = 0; i < n; ++i) out[1 + i] = uint8_t(cur[i] - prev[i]);
  for (size_t i = 0; i < n; ++i) sum_up += residual(out[1 + i]);
  for (size_t i = 0; i < bpp && i < n; ++i) sub[i] = cur[i];
  for (size_t i = bpp; i < n; ++i) sub[i] = uint8_t(cur[i] - cur[i - bpp]);
  for (size_t i = 0; i < n; ++i) sum_sub += residual(sub[i]);
  out[0] = 2;
  if (sum_sub <= sum_up) {
    out[0] = 1;
    std::memcpy(out + 1, sub, n);
  }
}

struct CompressorFree {
  void operator()(libdeflate_compressor* c) const { libdeflate_free_compressor(c); }
};

}  // namespace

std::vector<unsigned char> encode_png(const cv::Mat& img, int compression) {
  const int depth = img.depth() == CV_8U ? 8 : img.depth() == CV_16U ? 16 : 0;
  const int channels = img.channels();
  if (img.empty() || img.dims != 2) throw Error("cannot encode an empty image as a PNG");
  if (depth == 0 || !(channels == 1 || channels == 3 || channels == 4))
    throw Error("cannot encode a PNG of OpenCV type " + std::to_string(img.type()) +
                ": expected 8- or 16-bit grey, BGR or BGRA");
  if (compression < 0 || compression > 9) throw Error("PNG compression " + std::to_string(compression) + ": expected 0-9");
  const size_t bpp = size_t(channels) * size_t(depth / 8);
  const size_t rowbytes = bpp * size_t(img.cols);
  // Scratch kept per thread (pipesim's writers encode frame after frame): fresh megabyte
  // buffers and compressors every image cost more in page faults and set-up than the filters.
  thread_local std::vector<uint8_t> filtered, z, rows, sub;
  thread_local std::unique_ptr<libdeflate_compressor, CompressorFree> compressors[10];
  filtered.resize(size_t(img.rows) * (rowbytes + 1));
  rows.assign(2 * rowbytes, 0);
  sub.resize(rowbytes);
  for (int y = 0; y < img.rows; ++y) {
    uint8_t* cur = rows.data() + (y & 1) * rowbytes;
    const uint8_t* prev = rows.data() + ((y + 1) & 1) * rowbytes;  // zeros before the first row
    png_row(img.ptr<uint8_t>(y), cur, img.cols, channels, depth);
    filter_row(cur, prev, rowbytes, bpp, sub.data(), filtered.data() + size_t(y) * (rowbytes + 1));
  }
  auto& c = compressors[compression];
  if (!c) c.reset(libdeflate_alloc_compressor(compression));
  if (!c) throw Error("cannot encode a PNG: out of memory");
  z.resize(libdeflate_zlib_compress_bound(c.get(), filtered.size()));
  const size_t zn = libdeflate_zlib_compress(c.get(), filtered.data(), filtered.size(), z.data(), z.size());
  if (zn == 0) throw Error("cannot encode a PNG: deflate failed");

  std::vector<unsigned char> png;
  png.reserve(zn + 64 + zn / (1u << 20) * 12);
  static const uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  png.insert(png.end(), kSignature, kSignature + 8);
  std::vector<uint8_t> ihdr;
  put32(ihdr, uint32_t(img.cols));
  put32(ihdr, uint32_t(img.rows));
  const uint8_t colour_type = channels == 1 ? 0 : channels == 3 ? 2 : 6;
  const uint8_t rest[5] = {uint8_t(depth), colour_type, 0, 0, 0};  // deflate, adaptive filters, no interlace
  ihdr.insert(ihdr.end(), rest, rest + 5);
  chunk(png, "IHDR", ihdr.data(), ihdr.size());
  constexpr size_t kIdat = size_t(1) << 20;  // IDAT chunks of 1 MiB, as encoders commonly cut them
  for (size_t at = 0; at < zn; at += kIdat) chunk(png, "IDAT", z.data() + at, std::min(kIdat, zn - at));
  chunk(png, "IEND", nullptr, 0);
  return png;
}

}  // namespace pipescan::io
