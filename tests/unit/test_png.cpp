// io::decode_png against cv::imdecode (libpng, what cv::imread uses): the same pixels, type and
// channel order on pipesim's frame types, on cv::imwrite output at every compression level and
// strategy, on hand-made PNGs of each row filter, bit depth and colour type (fast path), on the
// PNGs it leaves to OpenCV (palette, interlaced, 1-bit, grey+alpha, tRNS), and DataError (never
// a crash or a partial image) on truncated and corrupted files.
#include <gtest/gtest.h>
#include <libdeflate.h>

#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/check.hpp"
#include "pipescan/io/png.hpp"
#include "pipescan/sim/render.hpp"
#include "pipescan/sim/scene.hpp"
#include "pipescan/sim/scene_surface.hpp"
#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {

using Bytes = std::vector<uint8_t>;

cv::Mat opencv_decode(const Bytes& png) { return test::imdecode(png, cv::IMREAD_UNCHANGED); }
cv::Mat ours(const Bytes& png) { return io::decode_png(png.data(), png.size(), "test.png"); }

Bytes encode(const cv::Mat& img, std::vector<int> params) {
  Bytes out;
  EXPECT_TRUE(test::imencode(".png", img, out, params));
  return out;
}

// Noise over gradients and flat areas, so the encoder's adaptive filter choice varies by row.
cv::Mat test_image(int rows, int cols, int type, uint32_t seed) {
  cv::Mat m(rows, cols, type);
  std::mt19937 rng(seed);
  const int ch = m.channels();
  const bool is16 = m.depth() == CV_16U;
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols * ch; ++x) {
      const int band = (y / 7) % 3;
      uint32_t v = band == 0 ? rng() : band == 1 ? uint32_t(x * 37 + y * 11) : uint32_t(200 + (x / 13) % 5);
      if (is16) m.ptr<uint16_t>(y)[x] = uint16_t(band == 0 ? v : v * 251);
      else m.ptr<uint8_t>(y)[x] = uint8_t(v);
    }
  return m;
}

void be32(Bytes& b, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) b.push_back(uint8_t(v >> s));
}
void chunk(Bytes& png, const char* type, const Bytes& body) {
  be32(png, uint32_t(body.size()));
  Bytes tb(type, type + 4);
  tb.insert(tb.end(), body.begin(), body.end());
  png.insert(png.end(), tb.begin(), tb.end());
  be32(png, libdeflate_crc32(0, tb.data(), tb.size()));
}

uint8_t paeth(int a, int b, int c) {
  int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  return uint8_t(pa <= pb && pa <= pc ? a : pb <= pc ? b : c);
}

// Filters `rows` (PNG byte order, `rowbytes` each) with filter filters[y % n], appending to out.
void filter_rows(const std::vector<Bytes>& rows, size_t bpp, const std::vector<int>& filters, Bytes& out) {
  Bytes zero(rows.empty() ? 0 : rows[0].size(), 0);
  for (size_t y = 0; y < rows.size(); ++y) {
    const Bytes& r = rows[y];
    const Bytes& p = y ? rows[y - 1] : zero;
    const int f = filters[y % filters.size()];
    out.push_back(uint8_t(f));
    for (size_t i = 0; i < r.size(); ++i) {
      const int a = i >= bpp ? r[i - bpp] : 0, b = p[i], c = i >= bpp ? p[i - bpp] : 0;
      const int pred = f == 0 ? 0 : f == 1 ? a : f == 2 ? b : f == 3 ? (a + b) / 2 : paeth(a, b, c);
      out.push_back(uint8_t(r[i] - pred));
    }
  }
}

struct HandPng {
  int width = 0, height = 0, depth = 8, color = 0;
  bool interlace = false;
  std::vector<int> filters{0};
  std::vector<std::pair<std::string, Bytes>> extra;  // chunks before IDAT
  int idat_chunks = 1;
  int level = 6;
};

// A PNG of `pix` (rows of PNG-order bytes, whole bytes per pixel: depth >= 8 unless 1 channel).
Bytes make_png(const HandPng& h, const std::vector<Bytes>& pix) {
  const int ch = h.color == 0 || h.color == 3 ? 1 : h.color == 2 ? 3 : h.color == 4 ? 2 : 4;
  const size_t bpp = std::max<size_t>(1, size_t(ch * h.depth / 8));
  Bytes raw;
  if (!h.interlace) {
    filter_rows(pix, bpp, h.filters, raw);
  } else {
    const int P[7][4] = {{0, 0, 8, 8}, {4, 0, 8, 8}, {0, 4, 4, 8}, {2, 0, 4, 4}, {0, 2, 2, 4}, {1, 0, 2, 2}, {0, 1, 1, 2}};
    for (const auto& p : P) {
      std::vector<Bytes> sub;
      for (int y = p[1]; y < h.height; y += p[3]) {
        Bytes r;
        for (int x = p[0]; x < h.width; x += p[2])
          r.insert(r.end(), pix[size_t(y)].begin() + long(size_t(x) * bpp), pix[size_t(y)].begin() + long(size_t(x + 1) * bpp));
        if (!r.empty()) sub.push_back(r);
      }
      filter_rows(sub, bpp, h.filters, raw);
    }
  }
  libdeflate_compressor* c = libdeflate_alloc_compressor(h.level);
  Bytes z(libdeflate_zlib_compress_bound(c, raw.size()));
  z.resize(libdeflate_zlib_compress(c, raw.data(), raw.size(), z.data(), z.size()));
  libdeflate_free_compressor(c);
  Bytes png = {137, 80, 78, 71, 13, 10, 26, 10};
  Bytes ihdr;
  be32(ihdr, uint32_t(h.width));
  be32(ihdr, uint32_t(h.height));
  ihdr.insert(ihdr.end(), {uint8_t(h.depth), uint8_t(h.color), 0, 0, uint8_t(h.interlace ? 1 : 0)});
  chunk(png, "IHDR", ihdr);
  for (const auto& e : h.extra) chunk(png, e.first.c_str(), e.second);
  const size_t per = (z.size() + size_t(h.idat_chunks) - 1) / size_t(h.idat_chunks);
  for (size_t o = 0; o < z.size(); o += per) chunk(png, "IDAT", Bytes(z.begin() + long(o), z.begin() + long(std::min(z.size(), o + per))));
  chunk(png, "IEND", {});
  return png;
}

std::vector<Bytes> random_rows(int w, int h, size_t bpp, uint32_t seed) {
  std::mt19937 rng(seed);
  std::vector<Bytes> rows(size_t(h), Bytes(size_t(w) * bpp));
  for (int y = 0; y < h; ++y)
    for (size_t i = 0; i < rows[size_t(y)].size(); ++i)
      rows[size_t(y)][i] = uint8_t((y % 4 == 0) ? rng() : (i * 7 + size_t(y) * 3 + (rng() & 3)));
  return rows;
}

}  // namespace

TEST(Png, PipesimFrameTypesMatchOpenCV) {
  // A small rig, a rendered frame in 8 and 16 bit, written as pipesim writes it (level 1) and
  // at other levels.
  const deploy::StereoCalib calib = sim::default_rig(60, 100, 320, 180);
  for (int depth : {8, 16}) {
    sim::LaserConfig laser;
    laser.bit_depth = depth;
    sim::Renderer r(calib, laser, sim::RgbConfig{});
    // lab-445's wall (stripes, plates, the dark patch's scene), where its defects are.
    const sim::ScenePipeSurface surface(sim::load_scene(std::string(PIPESCAN_SOURCE_DIR) + "/samples/scenes/lab-445.yml"));
    sim::RobotPose pose;
    pose.chainage_m = 1.0;
    const sim::FrameImages f = r.render(surface, pose, 7);
    ASSERT_EQ(f.left.depth(), depth == 8 ? CV_8U : CV_16U);
    for (const cv::Mat* m : {&f.left, &f.right, &f.rgb})
      for (int level : {1, 3, 9}) {
        const Bytes png = encode(*m, {cv::IMWRITE_PNG_COMPRESSION, level});
        EXPECT_TRUE(io::png_fast_path(png.data(), png.size()));
        const cv::Mat got = ours(png);
        EXPECT_TRUE(test::same_pixels(got, opencv_decode(png))) << "depth " << depth << " level " << level;
        EXPECT_TRUE(test::same_pixels(got, *m));
      }
  }
}

TEST(Png, ImwriteEveryTypeLevelAndStrategyMatchesOpenCV) {
  const int strategies[] = {cv::IMWRITE_PNG_STRATEGY_DEFAULT, cv::IMWRITE_PNG_STRATEGY_FILTERED,
                            cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY, cv::IMWRITE_PNG_STRATEGY_RLE,
                            cv::IMWRITE_PNG_STRATEGY_FIXED};
  uint32_t seed = 1;
  for (int type : {CV_8UC1, CV_16UC1, CV_8UC3, CV_8UC4, CV_16UC3, CV_16UC4})
    for (int level : {0, 1, 6, 9})
      for (int strategy : strategies) {
        const cv::Mat img = test_image(37 + int(seed % 5), 61 + int(seed % 7), type, seed);
        ++seed;
        const Bytes png = encode(img, {cv::IMWRITE_PNG_COMPRESSION, level, cv::IMWRITE_PNG_STRATEGY, strategy});
        EXPECT_TRUE(io::png_fast_path(png.data(), png.size()));
        const cv::Mat got = ours(png);
        EXPECT_TRUE(test::same_pixels(got, opencv_decode(png))) << "type " << type << " level " << level << " strategy " << strategy;
        EXPECT_TRUE(test::same_pixels(got, img));
      }
}

TEST(Png, EachRowFilterOnEveryFastPathFormat) {
  // colour type, depth -> bytes per pixel 1, 2, 3, 4, 6, 8.
  const int formats[][2] = {{0, 8}, {0, 16}, {2, 8}, {6, 8}, {2, 16}, {6, 16}};
  const std::vector<std::vector<int>> filter_sets = {{0}, {1}, {2}, {3}, {4}, {0, 1, 2, 3, 4}, {4, 3, 2, 1, 0, 4, 4}};
  uint32_t seed = 100;
  for (const auto& f : formats)
    for (const auto& filters : filter_sets)
      for (int chunks : {1, 3}) {
        HandPng h;
        h.width = 29;
        h.height = 17;
        h.color = f[0];
        h.depth = f[1];
        h.filters = filters;
        h.idat_chunks = chunks;
        const int ch = h.color == 0 ? 1 : h.color == 2 ? 3 : 4;
        const Bytes png = make_png(h, random_rows(h.width, h.height, size_t(ch * h.depth / 8), seed++));
        ASSERT_TRUE(io::png_fast_path(png.data(), png.size()));
        const cv::Mat want = opencv_decode(png);
        ASSERT_FALSE(want.empty());
        EXPECT_TRUE(test::same_pixels(ours(png), want)) << "colour " << f[0] << " depth " << f[1] << " filter " << filters[0];
      }
}

TEST(Png, AncillaryChunksAreSkipped) {
  HandPng h;
  h.width = 16;
  h.height = 9;
  h.color = 2;
  h.filters = {4, 1};
  h.extra = {{"tEXt", Bytes{'a', 0, 'b'}}, {"pHYs", Bytes(9, 1)}, {"PLTE", Bytes(6, 9)}};  // PLTE: a suggestion for RGB
  const Bytes png = make_png(h, random_rows(16, 9, 3, 5));
  EXPECT_TRUE(io::png_fast_path(png.data(), png.size()));
  EXPECT_TRUE(test::same_pixels(ours(png), opencv_decode(png)));
}

TEST(Png, OtherFormatsGoToOpenCV) {
  std::vector<Bytes> cases;
  {  // palette
    HandPng h;
    h.width = 11;
    h.height = 7;
    h.color = 3;
    Bytes plte;
    for (int i = 0; i < 256; ++i) plte.insert(plte.end(), {uint8_t(i), uint8_t(255 - i), uint8_t(i * 3)});
    h.extra = {{"PLTE", plte}};
    cases.push_back(make_png(h, random_rows(11, 7, 1, 9)));
  }
  for (int color : {0, 2, 6}) {  // Adam7 interlaced
    HandPng h;
    h.width = 13;
    h.height = 11;
    h.color = color;
    h.interlace = true;
    h.filters = {0, 1, 2, 3, 4};
    cases.push_back(make_png(h, random_rows(13, 11, size_t(color == 0 ? 1 : color == 2 ? 3 : 4), 10 + uint32_t(color))));
  }
  {  // grey + alpha
    HandPng h;
    h.width = 12;
    h.height = 5;
    h.color = 4;
    h.filters = {1, 4};
    cases.push_back(make_png(h, random_rows(12, 5, 2, 20)));
  }
  {  // RGB with a transparent colour
    HandPng h;
    h.width = 12;
    h.height = 5;
    h.color = 2;
    h.extra = {{"tRNS", Bytes{0, 1, 0, 2, 0, 3}}};
    cases.push_back(make_png(h, random_rows(12, 5, 3, 21)));
  }
  // 1-bit grey from cv::imwrite
  cv::Mat bilevel = test_image(20, 33, CV_8UC1, 3) > 128;
  cases.push_back(encode(bilevel, {cv::IMWRITE_PNG_BILEVEL, 1}));
  for (const Bytes& png : cases) {
    EXPECT_FALSE(io::png_fast_path(png.data(), png.size()));
    const cv::Mat want = opencv_decode(png);
    ASSERT_FALSE(want.empty());
    EXPECT_TRUE(test::same_pixels(ours(png), want));
  }
}

TEST(Png, TruncatedFilesThrowDataError) {
  const cv::Mat img = test_image(40, 50, CV_8UC3, 77);
  for (int chunks : {1, 4}) {
    HandPng h;
    h.width = 50;
    h.height = 40;
    h.color = 2;
    h.filters = {0, 1, 2, 3, 4};
    h.idat_chunks = chunks;
    std::vector<Bytes> rows(40);
    for (int y = 0; y < 40; ++y) rows[size_t(y)].assign(img.ptr(y), img.ptr(y) + 150);
    const Bytes png = make_png(h, rows);
    for (size_t n = 0; n < png.size(); ++n) {  // every length, down to the IEND chunk's last byte
      const Bytes cut(png.begin(), png.begin() + long(n));
      if (n) EXPECT_TRUE(opencv_decode(cut).empty());  // libpng rejects them all too
      try {
        cv::Mat m = ours(cut);
        ADD_FAILURE() << "decoded a PNG truncated to " << n << " of " << png.size() << " bytes";
      } catch (const DataError& e) {
        EXPECT_NE(std::string(e.what()).find("test.png"), std::string::npos) << e.what();
      }
    }
  }
  try {
    const Bytes png = encode(img, {});
    ours(Bytes(png.begin(), png.begin() + long(png.size() / 2)));
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
}

TEST(Png, CorruptBytesNeverCrash) {
  // Every byte of a small PNG flipped in turn, and random bytes overwritten: a DataError or
  // (when only a CRC or an ancillary chunk was hit) an image of the right size, nothing else.
  const cv::Mat img = test_image(24, 30, CV_8UC1, 5);
  const Bytes png = encode(img, {cv::IMWRITE_PNG_COMPRESSION, 9});
  size_t errors = 0, decoded = 0;
  std::mt19937 rng(3);
  for (size_t i = 0; i < png.size() + 400; ++i) {
    Bytes bad = png;
    if (i < png.size()) bad[i] ^= 0x5a;
    else
      for (int k = 0; k < 4; ++k) bad[rng() % bad.size()] = uint8_t(rng());
    try {
      const cv::Mat m = ours(bad);
      ++decoded;
      EXPECT_FALSE(m.empty());
    } catch (const DataError&) {
      ++errors;
    }
  }
  EXPECT_GT(errors, png.size() / 2);  // the IDAT bytes are most of the file; each flip is caught
  EXPECT_GT(decoded, 0u);              // CRC bytes are not checked
  try {
    ours(Bytes{1, 2, 3});
    FAIL();
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("signature"), std::string::npos) << e.what();
  }
}

TEST(Png, ReadImageFiles) {
  test::TempDir dir;
  const cv::Mat img = test_image(30, 40, CV_16UC1, 8);
  ASSERT_TRUE(test::imwrite(dir.file("a.png"), img));
  EXPECT_TRUE(test::same_pixels(io::read_image(dir.file("a.png")), img));
  ASSERT_TRUE(test::imwrite(dir.file("b.bmp"), test_image(10, 12, CV_8UC3, 2)));  // not a PNG: cv::imread
  EXPECT_TRUE(test::same_pixels(io::read_image(dir.file("b.bmp")), test::imread(dir.file("b.bmp"), cv::IMREAD_UNCHANGED)));
  test::write_file(dir.file("c.png"), "not an image");
  EXPECT_THROW(io::read_image(dir.file("c.png")), DataError);
  EXPECT_THROW(io::read_image(dir.file("missing.png")), DataError);
  EXPECT_THROW(io::read_image(dir.path()), DataError);  // a directory
}

TEST(Png, FrameLoopsSkipATruncatedFrame) {
  // deploy::read_frame_image (triangulate, fitcircle, undistort): a cut-off PNG is the frame's
  // "unreadable image" skip, a whole one reads as cv::imread reads it.
  test::TempDir dir;
  const cv::Mat img = test_image(36, 48, CV_8UC1, 4);
  const Bytes png = encode(img, {cv::IMWRITE_PNG_COMPRESSION, 1});
  test::write_file(dir.file("whole.png"), std::string(png.begin(), png.end()));
  test::write_file(dir.file("cut.png"), std::string(png.begin(), png.begin() + long(png.size() * 2 / 3)));
  std::string why;
  EXPECT_TRUE(test::same_pixels(deploy::read_frame_image(dir.file("whole.png"), 48, 36, why), img));
  EXPECT_EQ(why, "");
  EXPECT_TRUE(deploy::read_frame_image(dir.file("cut.png"), 48, 36, why).empty());
  EXPECT_EQ(why, "unreadable image");
  EXPECT_TRUE(deploy::read_frame_image(dir.file("none.png"), 48, 36, why).empty());
  EXPECT_EQ(why, "missing image");
  EXPECT_THROW(deploy::read_frame_image(dir.file("whole.png"), 40, 36, why), DataError);  // not the calibration's size
}

}}  // namespace PIPESCAN_TEST_UNIT
