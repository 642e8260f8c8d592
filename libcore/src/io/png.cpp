#include "pipescan/io/png.hpp"

#include <libdeflate.h>
#include <opencv2/imgcodecs.hpp>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>

#include "pipescan/core/error.hpp"
#include "pipescan/io/codecs.hpp"

namespace pipescan::io {

namespace {

constexpr uint8_t kSignature[8] = {137, 80, 78, 71, 13, 10, 26, 10};

uint32_t be32(const uint8_t* p) { return uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | p[3]; }

struct DecompressorDeleter {
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};

// A growable byte buffer that is never zero-filled (a std::vector would clear the growth each
// time a 1.5 MB RGB file follows a 0.4 MB IR one).
class Buffer {
 public:
  uint8_t* get(size_t n) {
    if (n > cap_) {
      p_.reset(new uint8_t[n]);
      cap_ = n;
    }
    return p_.get();
  }

 private:
  std::unique_ptr<uint8_t[]> p_;
  size_t cap_ = 0;
};

// Per-thread scratch, reused frame after frame (the frame loops decode on a few threads).
struct Scratch {
  std::unique_ptr<libdeflate_decompressor, DecompressorDeleter> inflater{libdeflate_alloc_decompressor()};
  Buffer file;                // the PNG file's bytes
  Buffer idat;                // concatenated IDAT data when there is more than one chunk
  Buffer raw;                 // inflated rows, each a filter byte and the row's bytes
  std::vector<uint8_t> zero;  // the row "above" the first one
};
Scratch& scratch() {
  thread_local Scratch s;
  return s;
}

// What the chunk walk found.
struct Header {
  uint32_t width = 0, height = 0;
  int depth = 0, color = 0, interlace = 0;
  bool trns = false, unknown_critical = false;
  std::vector<std::pair<const uint8_t*, size_t>> idat;
};

std::string chunk_name(const uint8_t* t) {
  std::string s;
  for (int i = 0; i < 4; ++i) s += (t[i] >= 32 && t[i] < 127) ? char(t[i]) : '?';
  return s;
}

// Walks the chunks: lengths within the file, IHDR first and valid, IDAT present. Throws
// DataError for anything a decoder could not read.
Header parse(const uint8_t* data, size_t size, const std::string& name) {
  if (size < 8 || std::memcmp(data, kSignature, 8) != 0) throw DataError(name, "a PNG image (no PNG signature)");
  Header h;
  size_t pos = 8;
  bool have_ihdr = false, have_iend = false;
  while (pos < size) {
    if (size - pos < 12)
      throw DataError(name, "a complete PNG: truncated at byte " + std::to_string(pos) + " of " + std::to_string(size) +
                                " (a chunk header needs 12 bytes)");
    const uint32_t len = be32(data + pos);
    const uint8_t* type = data + pos + 4;
    if (len > 0x7fffffffu || len > size - pos - 12)
      throw DataError(name, "a complete PNG: chunk " + chunk_name(type) + " at byte " + std::to_string(pos) +
                                " has length " + std::to_string(len) + ", past the end of the file (" +
                                std::to_string(size) + " bytes): truncated or corrupt");
    const uint8_t* body = data + pos + 8;
    const bool is_ihdr = std::memcmp(type, "IHDR", 4) == 0;
    if (!have_ihdr && !is_ihdr) throw DataError(name, "a PNG whose first chunk is IHDR, got " + chunk_name(type));
    if (is_ihdr) {
      if (have_ihdr) throw DataError(name, "a PNG with one IHDR chunk, got a second at byte " + std::to_string(pos));
      if (len != 13) throw DataError(name, "an IHDR chunk of 13 bytes, got " + std::to_string(len));
      h.width = be32(body);
      h.height = be32(body + 4);
      h.depth = body[8];
      h.color = body[9];
      h.interlace = body[12];
      if (h.width == 0 || h.height == 0 || h.width > 0x7fffffffu || h.height > 0x7fffffffu)
        throw DataError(name, "a PNG of positive size, got " + std::to_string(h.width) + "x" + std::to_string(h.height));
      const int d = h.depth, c = h.color;
      const bool ok = (c == 0 && (d == 1 || d == 2 || d == 4 || d == 8 || d == 16)) ||
                      (c == 3 && (d == 1 || d == 2 || d == 4 || d == 8)) ||
                      ((c == 2 || c == 4 || c == 6) && (d == 8 || d == 16));
      if (!ok)
        throw DataError(name, "a valid PNG colour type and bit depth, got colour type " + std::to_string(c) +
                                  " with bit depth " + std::to_string(d));
      if (body[10] != 0 || body[11] != 0 || h.interlace > 1)
        throw DataError(name, "PNG compression, filter and interlace methods 0, 0 and 0/1");
      if (h.width > kMaxImageSide || h.height > kMaxImageSide || uint64_t(h.width) * h.height > kMaxImagePixels)
        throw DataError(name, "a PNG of at most " + std::to_string(kMaxImageSide) + " pixels a side and " +
                                  std::to_string(kMaxImagePixels) + " in all, got " + std::to_string(h.width) + "x" +
                                  std::to_string(h.height) + " (refused before decoding)");
      have_ihdr = true;
    } else if (std::memcmp(type, "IDAT", 4) == 0) {
      if (len) h.idat.emplace_back(body, len);
    } else if (std::memcmp(type, "IEND", 4) == 0) {
      have_iend = true;
      break;
    } else if (std::memcmp(type, "tRNS", 4) == 0) {
      h.trns = true;
    } else if (std::memcmp(type, "PLTE", 4) != 0 && !(type[0] & 0x20)) {
      h.unknown_critical = true;  // a critical chunk we do not know: let libpng judge it
    }
    pos += 12 + size_t(len);
  }
  if (!have_ihdr) throw DataError(name, "a PNG with an IHDR chunk (the file is empty after the signature)");
  if (h.idat.empty())
    throw DataError(name, std::string("a PNG with image data (no IDAT chunk") + (have_iend ? ")" : ": truncated)"));
  // libpng (cv::imread) rejects a file without IEND too: it is truncated, whatever came before.
  if (!have_iend) throw DataError(name, "a complete PNG: no IEND chunk (truncated)");
  return h;
}

bool fast_path(const Header& h) {
  return h.interlace == 0 && !h.trns && !h.unknown_critical && (h.depth == 8 || h.depth == 16) &&
         (h.color == 0 || h.color == 2 || h.color == 6);
}

int paeth(int a, int b, int c) {
  const int p = b - c, q = a - c;
  const int pa = std::abs(p), pb = std::abs(q), pc = std::abs(p + q);
  return (pa <= pb && pa <= pc) ? a : (pb <= pc ? b : c);
}

// Undoes one row's filter from `src` into `dst` (the same row or another buffer); `prev` is the
// previous row, already unfiltered. The left pixel is carried in registers: reloading the byte
// just stored would chain every byte through store forwarding (the Average filter, most rows of
// pipesim's images, is serial along the row).
template <int BPP>
void unfilter_row(int filter, const uint8_t* src, uint8_t* dst, const uint8_t* prev, size_t n) {
  uint8_t a[BPP] = {}, c[BPP] = {};  // left and upper-left, zero before the first pixel
  switch (filter) {
    case 0:
      if (src != dst) std::memcpy(dst, src, n);
      return;
    case 1:
      for (size_t i = 0; i < n; i += BPP)
        for (int k = 0; k < BPP; ++k) dst[i + k] = a[k] = uint8_t(src[i + k] + a[k]);
      return;
    case 2:
      for (size_t i = 0; i < n; ++i) dst[i] = uint8_t(src[i] + prev[i]);
      return;
    case 3:
      for (size_t i = 0; i < n; i += BPP)
        for (int k = 0; k < BPP; ++k) dst[i + k] = a[k] = uint8_t(src[i + k] + ((int(a[k]) + int(prev[i + k])) >> 1));
      return;
    case 4:
      for (size_t i = 0; i < n; i += BPP)
        for (int k = 0; k < BPP; ++k) {
          const uint8_t b = prev[i + k];
          dst[i + k] = a[k] = uint8_t(src[i + k] + paeth(a[k], b, c[k]));
          c[k] = b;
        }
      return;
  }
}

// PNG bytes (RGB[A], big-endian 16-bit) to OpenCV's layout (BGR[A], native 16-bit).
void convert_row(const uint8_t* src, uint8_t* dst, size_t width, int channels, int depth) {
  if (depth == 8) {
    if (channels == 1) {
      std::memcpy(dst, src, width);
    } else if (channels == 3) {
      for (size_t x = 0; x < width; ++x, src += 3, dst += 3) {
        dst[0] = src[2];
        dst[1] = src[1];
        dst[2] = src[0];
      }
    } else {
      for (size_t x = 0; x < width; ++x, src += 4, dst += 4) {
        dst[0] = src[2];
        dst[1] = src[1];
        dst[2] = src[0];
        dst[3] = src[3];
      }
    }
    return;
  }
  auto* d16 = reinterpret_cast<uint16_t*>(dst);
  auto v = [&](size_t i) { return uint16_t(src[2 * i] << 8 | src[2 * i + 1]); };
  if (channels == 1) {
    for (size_t x = 0; x < width; ++x) d16[x] = v(x);
  } else {
    const size_t c = size_t(channels);
    for (size_t x = 0; x < width; ++x) {
      d16[x * c + 0] = v(x * c + 2);
      d16[x * c + 1] = v(x * c + 1);
      d16[x * c + 2] = v(x * c + 0);
      if (c == 4) d16[x * c + 3] = v(x * c + 3);
    }
  }
}

// Unfilters the inflated rows in place and converts each into `img` while it is in cache.
template <int BPP>
void unfilter_into(uint8_t* raw, size_t rowbytes, const uint8_t* zero, cv::Mat& img, int channels, int depth,
                   const std::string& name) {
  // 8-bit grey is OpenCV's layout already: unfiltered straight into the image.
  const bool direct = depth == 8 && channels == 1;
  const uint8_t* prev = zero;
  for (int y = 0; y < img.rows; ++y) {
    uint8_t* line = raw + size_t(y) * (rowbytes + 1);
    if (line[0] > 4)
      throw DataError(name, "PNG row filters 0-4, got " + std::to_string(line[0]) + " on row " + std::to_string(y) +
                                " (corrupt image data)");
    uint8_t* out = direct ? img.ptr<uint8_t>(y) : line + 1;
    unfilter_row<BPP>(line[0], line + 1, out, prev, rowbytes);
    if (!direct) convert_row(line + 1, img.ptr<uint8_t>(y), size_t(img.cols), channels, depth);
    prev = out;
  }
}

cv::Mat imdecode_or_throw(const uint8_t* data, size_t size, const std::string& name) {
  // OpenCV's codecs, loaded only now (io/codecs.hpp): plain PNGs never get here.
  cv::Mat img = opencv_imdecode(cv::Mat(1, int(std::min<size_t>(size, 0x7fffffff)), CV_8U, const_cast<uint8_t*>(data)),
                                cv::IMREAD_UNCHANGED, name);
  if (img.empty()) throw DataError(name, "an image OpenCV can decode (corrupt or unsupported PNG)");
  return img;
}

}  // namespace

bool png_fast_path(const uint8_t* data, size_t size) {
  try {
    return fast_path(parse(data, size, ""));
  } catch (const DataError&) {
    return false;
  }
}

cv::Mat decode_png(const uint8_t* data, size_t size, const std::string& name) {
  const Header h = parse(data, size, name);
  if (!fast_path(h)) return imdecode_or_throw(data, size, name);
  const int channels = h.color == 0 ? 1 : h.color == 2 ? 3 : 4;
  const size_t bpp = size_t(channels * h.depth / 8);
  const uint64_t rowbytes = uint64_t(h.width) * bpp, total = uint64_t(h.height) * (rowbytes + 1);
  if (total > (uint64_t(1) << 32)) return imdecode_or_throw(data, size, name);  // beyond any frame: libpng's limits
  // Deflate expands at most ~1032:1; more claimed pixels than that is a corrupt header, not a
  // reason to allocate gigabytes.
  size_t idat_bytes = 0;
  for (const auto& c : h.idat) idat_bytes += c.second;
  if (total / 1032 > idat_bytes + 64)
    throw DataError(name, "PNG image data for " + std::to_string(h.width) + "x" + std::to_string(h.height) +
                              " pixels, got only " + std::to_string(idat_bytes) + " compressed bytes (corrupt or truncated)");
  Scratch& s = scratch();
  if (!s.inflater) throw std::bad_alloc();
  const uint8_t* in = h.idat[0].first;
  size_t in_n = h.idat[0].second;
  if (h.idat.size() > 1) {
    in_n = idat_bytes;
    uint8_t* buf = s.idat.get(in_n);
    size_t o = 0;
    for (const auto& c : h.idat) {
      std::memcpy(buf + o, c.first, c.second);
      o += c.second;
    }
    in = buf;
  }
  uint8_t* raw = s.raw.get(size_t(total));
  size_t got = 0;
  const libdeflate_result r = libdeflate_zlib_decompress(s.inflater.get(), in, in_n, raw, size_t(total), &got);
  if (r == LIBDEFLATE_INSUFFICIENT_SPACE) return imdecode_or_throw(data, size, name);  // extra data: libpng tolerates it
  if (r != LIBDEFLATE_SUCCESS)
    throw DataError(name, "PNG image data that inflates (zlib stream corrupt or truncated)");
  if (got != total)
    throw DataError(name, "PNG image data of " + std::to_string(total) + " bytes, got " + std::to_string(got) +
                              " (truncated image data)");
  if (s.zero.size() < rowbytes) s.zero.assign(size_t(rowbytes), 0);
  cv::Mat img(int(h.height), int(h.width), CV_MAKETYPE(h.depth == 8 ? CV_8U : CV_16U, channels));
  const uint8_t* z = s.zero.data();
  switch (bpp) {
    case 1: unfilter_into<1>(raw, rowbytes, z, img, channels, h.depth, name); break;
    case 2: unfilter_into<2>(raw, rowbytes, z, img, channels, h.depth, name); break;
    case 3: unfilter_into<3>(raw, rowbytes, z, img, channels, h.depth, name); break;
    case 4: unfilter_into<4>(raw, rowbytes, z, img, channels, h.depth, name); break;
    case 6: unfilter_into<6>(raw, rowbytes, z, img, channels, h.depth, name); break;
    default: unfilter_into<8>(raw, rowbytes, z, img, channels, h.depth, name); break;
  }
  return img;
}

cv::Mat read_image(const std::string& path) {
  Scratch& s = scratch();
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw DataError(path, "a readable image file (" + std::string(std::strerror(errno)) + ")");
  struct stat st {};
  size_t n = 0;
  uint8_t* buf = nullptr;
  bool ok = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode);
  if (ok) {
    const size_t want = size_t(st.st_size);
    buf = s.file.get(want);
    while (n < want) {
      const ssize_t k = ::read(fd, buf + n, want - n);
      if (k < 0 && errno == EINTR) continue;
      if (k <= 0) break;
      n += size_t(k);
    }
    ok = n == want;
  }
  ::close(fd);
  if (!ok) throw DataError(path, "a readable image file (read failed)");
  if (n >= 8 && std::memcmp(buf, kSignature, 8) == 0) return decode_png(buf, n, path);
  // Not a PNG: OpenCV decodes the bytes already read (no second read of the file).
  cv::Mat img;
  if (n > 0) img = opencv_imdecode(cv::Mat(1, int(std::min<size_t>(n, 0x7fffffff)), CV_8U, buf), cv::IMREAD_UNCHANGED, path);
  if (img.empty()) throw DataError(path, "an image OpenCV can read (unreadable or unknown format)");
  return img;
}

}  // namespace pipescan::io
