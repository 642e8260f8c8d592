// PNG: io::decode_png (the chunk walk, the inflate, the unfilter, the fallback to OpenCV) and
// io::png_fast_path, checked against libpng (cv::imdecode, what cv::imread uses): when both
// decode an image, the pixels must be the same.
// A structure-aware mutator does most of the work: it parses the chunks and mutates the
// inflated image data (filter bytes and pixels, recompressed and split over IDAT chunks), the
// IHDR fields (with new image data of the right size), the chunk list (chunks inserted from a
// list of PNG chunk types, dropped, repeated, moved) or one chunk body, fixing lengths and CRCs
// so that libpng gets past them too; a fifth of the mutations are libFuzzer's own on raw bytes.
#include <libdeflate.h>
#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <random>
#include <vector>

#include "pipescan/io/png.hpp"
#include "support.hpp"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);

using namespace pipescan;

namespace {

using Bytes = std::vector<uint8_t>;
constexpr uint8_t kSignature[8] = {137, 80, 78, 71, 13, 10, 26, 10};

uint32_t be32(const uint8_t* p) { return uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | p[3]; }
void put32(Bytes& b, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) b.push_back(uint8_t(v >> s));
}

struct Chunk {
  char type[4];
  Bytes body;
};

// The chunk list of a PNG whose chunk lengths fit the file (CRCs not checked); false otherwise.
bool parse_chunks(const uint8_t* d, size_t n, std::vector<Chunk>& out) {
  if (n < 8 || std::memcmp(d, kSignature, 8) != 0) return false;
  size_t pos = 8;
  while (pos < n) {
    if (n - pos < 12) return false;
    const uint32_t len = be32(d + pos);
    if (len > n - pos - 12) return false;
    Chunk c;
    std::memcpy(c.type, d + pos + 4, 4);
    c.body.assign(d + pos + 8, d + pos + 8 + len);
    out.push_back(std::move(c));
    pos += 12 + size_t(len);
  }
  return !out.empty();
}

Bytes serialise(const std::vector<Chunk>& chunks) {
  Bytes out(kSignature, kSignature + 8);
  for (const Chunk& c : chunks) {
    put32(out, uint32_t(c.body.size()));
    const size_t at = out.size();
    out.insert(out.end(), c.type, c.type + 4);
    out.insert(out.end(), c.body.begin(), c.body.end());
    put32(out, libdeflate_crc32(0, out.data() + at, out.size() - at));
  }
  return out;
}

bool is(const Chunk& c, const char* t) { return std::memcmp(c.type, t, 4) == 0; }

struct Ihdr {
  uint32_t width = 0, height = 0;
  int depth = 8, color = 0, interlace = 0;
};

bool read_ihdr(const std::vector<Chunk>& chunks, Ihdr& h) {
  for (const Chunk& c : chunks)
    if (is(c, "IHDR") && c.body.size() == 13) {
      h.width = be32(c.body.data());
      h.height = be32(c.body.data() + 4);
      h.depth = c.body[8];
      h.color = c.body[9];
      h.interlace = c.body[12];
      return true;
    }
  return false;
}

Bytes ihdr_body(const Ihdr& h) {
  Bytes b;
  put32(b, h.width);
  put32(b, h.height);
  b.insert(b.end(), {uint8_t(h.depth), uint8_t(h.color), 0, 0, uint8_t(h.interlace)});
  return b;
}

int channels(int color) { return color == 0 || color == 3 ? 1 : color == 2 ? 3 : color == 4 ? 2 : 4; }

// Bytes of the filtered (uncompressed) image data, interlace passes included.
size_t raw_size(const Ihdr& h) {
  auto rows = [&](uint64_t w, uint64_t n) { return w && n ? n * (1 + (w * uint64_t(channels(h.color)) * h.depth + 7) / 8) : 0; };
  if (!h.interlace) return size_t(rows(h.width, h.height));
  const int P[7][4] = {{0, 0, 8, 8}, {4, 0, 8, 8}, {0, 4, 4, 8}, {2, 0, 4, 4}, {0, 2, 2, 4}, {1, 0, 2, 2}, {0, 1, 1, 2}};
  uint64_t total = 0;
  for (const auto& p : P)
    total += rows((h.width + uint64_t(p[2] - p[0] - 1)) / uint64_t(p[2]), (h.height + uint64_t(p[3] - p[1] - 1)) / uint64_t(p[3]));
  return size_t(total);
}

Bytes zlib(const Bytes& raw, int level) {
  libdeflate_compressor* c = libdeflate_alloc_compressor(level);
  Bytes out(libdeflate_zlib_compress_bound(c, raw.size()));
  out.resize(libdeflate_zlib_compress(c, raw.data(), raw.size(), out.data(), out.size()));
  libdeflate_free_compressor(c);
  return out;
}

// Replaces the IDAT chunks (at the first one's place) by `z` split into `parts` chunks.
void put_idat(std::vector<Chunk>& chunks, const Bytes& z, int parts) {
  size_t at = chunks.size();
  for (size_t i = 0; i < chunks.size(); ++i)
    if (is(chunks[i], "IDAT")) {
      at = std::min(at, i);
      chunks.erase(chunks.begin() + long(i--));
    }
  if (at == chunks.size()) {  // none: before IEND, or at the end
    for (size_t i = 0; i < chunks.size(); ++i)
      if (is(chunks[i], "IEND")) at = std::min(at, i);
  }
  std::vector<Chunk> idat;
  const size_t step = z.size() / size_t(std::max(1, parts)) + 1;
  for (size_t o = 0; o < z.size() || idat.empty(); o += step) {
    Chunk c{{'I', 'D', 'A', 'T'}, {}};
    c.body.assign(z.begin() + long(std::min(o, z.size())), z.begin() + long(std::min(o + step, z.size())));
    idat.push_back(std::move(c));
    if (o >= z.size()) break;
  }
  chunks.insert(chunks.begin() + long(at), idat.begin(), idat.end());
}

// A random image of header h (filter bytes 0-4 mostly, now and then any byte).
Bytes random_raw(const Ihdr& h, std::minstd_rand& rng) {
  Bytes raw(raw_size(h));
  for (auto& b : raw) b = uint8_t(rng() >> 7);
  if (!h.interlace) {
    const size_t row = raw.size() / std::max<uint32_t>(1, h.height);
    for (size_t y = 0; y * row < raw.size(); ++y) raw[y * row] = rng() % 23 ? uint8_t(rng() % 5) : uint8_t(rng());
  }
  return raw;
}

const char* const kChunkTypes[] = {"IHDR", "PLTE", "IDAT", "IEND", "tRNS", "cHRM", "gAMA", "iCCP", "sBIT", "sRGB",
                                   "tEXt", "zTXt", "iTXt", "bKGD", "hIST", "pHYs", "sPLT", "tIME", "eXIf", "acTL",
                                   "fcTL", "fdAT", "abCD", "idat", "IDAt"};

size_t mutate_png(uint8_t* data, size_t size, size_t max_size, unsigned seed) {
  std::minstd_rand rng(seed | 1);
  std::vector<Chunk> chunks;
  const unsigned what = rng() % 100;
  if (what < 20 || !parse_chunks(data, size, chunks)) return LLVMFuzzerMutate(data, size, max_size);
  Ihdr h;
  const bool have_ihdr = read_ihdr(chunks, h);
  if (what < 45 && have_ihdr) {
    // The image data inflated, mutated as bytes, compressed again.
    Bytes z;
    for (const Chunk& c : chunks)
      if (is(c, "IDAT")) z.insert(z.end(), c.body.begin(), c.body.end());
    Bytes raw(std::min<size_t>(raw_size(h) + 64, size_t(1) << 22));
    libdeflate_decompressor* d = libdeflate_alloc_decompressor();
    size_t got = 0;
    const bool ok = !raw.empty() && libdeflate_zlib_decompress(d, z.data(), z.size(), raw.data(), raw.size(), &got) ==
                                        LIBDEFLATE_SUCCESS;
    libdeflate_free_decompressor(d);
    if (!ok) return LLVMFuzzerMutate(data, size, max_size);
    raw.resize(got);
    const size_t cap = std::max<size_t>(raw.size() + 16, 64);
    raw.resize(cap);
    raw.resize(LLVMFuzzerMutate(raw.data(), got, cap));
    put_idat(chunks, zlib(raw, int(rng() % 13)), 1 + int(rng() % 3));
  } else if (what < 60 && have_ihdr) {
    // New header fields, mostly valid combinations of small sizes, with image data to match.
    static const int kTypes[][2] = {{0, 8}, {0, 16}, {2, 8}, {2, 16}, {6, 8}, {6, 16}, {0, 1}, {0, 2}, {0, 4},
                                    {3, 1}, {3, 2},  {3, 4}, {3, 8},  {4, 8}, {4, 16}, {2, 4}, {5, 8}, {0, 7}};
    const auto& t = kTypes[rng() % (sizeof kTypes / sizeof kTypes[0])];
    h.color = t[0];
    h.depth = t[1];
    if (rng() % 4 == 0) h.width = 1 + rng() % 40;
    if (rng() % 4 == 0) h.height = 1 + rng() % 40;
    if (rng() % 8 == 0) h.width = uint32_t(rng()) << (rng() % 8);
    if (rng() % 8 == 0) h.height = uint32_t(rng()) << (rng() % 8);
    h.interlace = rng() % 6 == 0 ? 1 : rng() % 40 == 0 ? int(rng() % 256) : 0;
    for (Chunk& c : chunks)
      if (is(c, "IHDR") && c.body.size() == 13) c.body = ihdr_body(h);
    if (raw_size(h) <= 64 * 1024 && rng() % 4) put_idat(chunks, zlib(random_raw(h, rng), int(rng() % 13)), 1 + int(rng() % 2));
  } else if (what < 80) {
    // The chunk list.
    const size_t i = rng() % chunks.size();
    switch (rng() % 4) {
      case 0: {
        Chunk c;
        std::memcpy(c.type, kChunkTypes[rng() % (sizeof kChunkTypes / sizeof kChunkTypes[0])], 4);
        c.body.resize(rng() % 3 == 0 ? 0 : rng() % 48);
        for (auto& b : c.body) b = uint8_t(rng());
        if (is(c, "PLTE")) c.body.resize(3 * (1 + rng() % 16));
        chunks.insert(chunks.begin() + long(rng() % (chunks.size() + 1)), std::move(c));
        break;
      }
      case 1:
        if (chunks.size() > 1) chunks.erase(chunks.begin() + long(i));
        break;
      case 2:
        chunks.insert(chunks.begin() + long(rng() % (chunks.size() + 1)), chunks[i]);
        break;
      default:
        std::swap(chunks[i], chunks[rng() % chunks.size()]);
    }
  } else {
    // One chunk's body (or its type) as bytes.
    Chunk& c = chunks[rng() % chunks.size()];
    if (rng() % 8 == 0) {
      c.type[rng() % 4] ^= uint8_t(1u << (rng() % 8));
    } else {
      const size_t n = c.body.size();
      c.body.resize(n + 32);
      c.body.resize(LLVMFuzzerMutate(c.body.data(), n, n + 32));
    }
  }
  const Bytes out = serialise(chunks);
  if (out.size() > max_size) return LLVMFuzzerMutate(data, size, max_size);
  std::memcpy(data, out.data(), out.size());
  return out.size();
}

// How often each side refused what the other decoded, printed at exit: a fuzz run's record of
// where the two decoders disagree on validity (ours checks no CRC, and leaves tRNS, palette,
// interlace and low bit depths to libpng).
std::atomic<long> g_runs{0}, g_fast{0}, g_both{0}, g_ours_only{0}, g_libpng_only{0};
void print_counts() {
  std::fprintf(stderr,
               "fuzz_png: %ld inputs: %ld on the fast path; decoded by both %ld (same pixels), by ours only %ld, by "
               "libpng only %ld\n",
               g_runs.load(), g_fast.load(), g_both.load(), g_ours_only.load(), g_libpng_only.load());
}
void setup() { std::atexit(print_counts); }

bool same_pixels(const cv::Mat& a, const cv::Mat& b) {
  if (a.type() != b.type() || a.size() != b.size()) return false;
  for (int y = 0; y < a.rows; ++y)
    if (std::memcmp(a.ptr(y), b.ptr(y), size_t(a.cols) * a.elemSize()) != 0) return false;
  return true;
}

}  // namespace

PIPESCAN_FUZZ_TARGET(png, mutate_png, setup) {
  ++g_runs;
  const bool fast = io::png_fast_path(data, size);
  if (fast) ++g_fast;
  cv::Mat ours;
  fuzz::expect_clean([&] { ours = io::decode_png(data, size, "fuzz.png"); });
  if (!fast) return;  // decode_png gave it to cv::imdecode: nothing to compare
  // libpng allocates the whole image before reading a row: what ours refused for claiming more
  // pixels than its data can hold (26652 x 26652 RGB16 in 2 KB) it would allocate, 4 GB.
  std::vector<Chunk> chunks;
  Ihdr h;
  const bool sane = parse_chunks(data, size, chunks) && read_ihdr(chunks, h) &&
                    uint64_t(h.width) * h.height * uint64_t(channels(h.color)) * uint64_t(h.depth) / 8 <= (uint64_t(256) << 20);
  if (ours.empty() && !sane) return;
  cv::Mat ref;
  try {
    ref = cv::imdecode(cv::Mat(1, int(size), CV_8U, const_cast<uint8_t*>(data)), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
  }
  if (!ours.empty() && !ref.empty()) {
    ++g_both;
    if (!same_pixels(ours, ref))
      fuzz::finding("decode_png and libpng decode different images (" + std::to_string(ours.cols) + "x" +
                    std::to_string(ours.rows) + " type " + std::to_string(ours.type()) + " vs " +
                    std::to_string(ref.cols) + "x" + std::to_string(ref.rows) + " type " + std::to_string(ref.type()) + ")");
  } else if (!ours.empty()) {
    ++g_ours_only;
    // PIPESCAN_FUZZ_PNG_KEEP=<folder>: keep these inputs, to see what libpng refuses that ours reads.
    if (const char* keep = std::getenv("PIPESCAN_FUZZ_PNG_KEEP")) {
      const std::string path = std::string(keep) + "/ours_only_" + std::to_string(g_ours_only.load()) + ".png";
      if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
        std::fwrite(data, 1, size, f);
        std::fclose(f);
      }
    }
  } else if (!ref.empty()) {
    ++g_libpng_only;
  }
}
