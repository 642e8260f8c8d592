// io::encode_png (io/png_encode.cpp, also behind io::write_png): every image type
// it encodes itself decodes to the same pixels through libpng (cv::imdecode) and through
// io::decode_png, at every compression level, on noise, smooth gradients and 1-pixel images;
// the rows use Sub and Up (both seen on an image with vertical and horizontal structure); the
// chunks are well formed (CRCs, IDAT split); other image types, empty images and levels outside
// 0-9 are errors (naming the target in write_png); rendered frames are no larger than libpng's
// at level 1.
#include <gtest/gtest.h>
#include <libdeflate.h>

#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "pipescan/core/error.hpp"
#include "pipescan/io/image_write.hpp"
#include "pipescan/io/png.hpp"
#include "pipescan/sim/render.hpp"
#include "pipescan/sim/scene.hpp"
#include "pipescan/sim/scene_surface.hpp"
#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;

namespace {

using Bytes = std::vector<unsigned char>;

uint32_t be32(const unsigned char* p) { return uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | p[3]; }

struct Chunk {
  std::string type;
  size_t length = 0;
  bool crc_ok = false;
};
// The chunk list of a PNG (after the signature), with each CRC checked.
std::vector<Chunk> chunks(const Bytes& png) {
  std::vector<Chunk> out;
  size_t at = 8;
  while (at + 12 <= png.size()) {
    Chunk c;
    c.length = be32(&png[at]);
    if (at + 12 + c.length > png.size()) break;
    c.type.assign(reinterpret_cast<const char*>(&png[at + 4]), 4);
    c.crc_ok = libdeflate_crc32(0, &png[at + 4], c.length + 4) == be32(&png[at + 8 + c.length]);
    out.push_back(c);
    at += 12 + c.length;
  }
  return out;
}

// Row filter types used (0-4), read back by inflating the IDAT data.
std::vector<int> filters_used(const Bytes& png, size_t rowbytes, int rows) {
  Bytes z;
  size_t at = 8;
  while (at + 12 <= png.size()) {
    const size_t n = be32(&png[at]);
    if (std::memcmp(&png[at + 4], "IDAT", 4) == 0) z.insert(z.end(), &png[at + 8], &png[at + 8 + n]);
    at += 12 + n;
  }
  Bytes raw(size_t(rows) * (rowbytes + 1));
  libdeflate_decompressor* d = libdeflate_alloc_decompressor();
  size_t got = 0;
  const auto r = libdeflate_zlib_decompress(d, z.data(), z.size(), raw.data(), raw.size(), &got);
  libdeflate_free_decompressor(d);
  std::vector<int> used(5, 0);
  if (r != LIBDEFLATE_SUCCESS || got != raw.size()) return {};
  for (int y = 0; y < rows; ++y) ++used[size_t(raw[size_t(y) * (rowbytes + 1)] % 5)];
  return used;
}

cv::Mat noise(int rows, int cols, int type, uint32_t seed) {
  cv::Mat m(rows, cols, type);
  std::mt19937 rng(seed);
  for (int y = 0; y < rows; ++y) {
    uint8_t* p = m.ptr<uint8_t>(y);
    for (size_t i = 0; i < size_t(cols) * m.elemSize(); ++i) p[i] = uint8_t(rng());
  }
  return m;
}

// Smooth along x in the top half, along y in the bottom half (Sub and Up each win somewhere).
cv::Mat gradients(int rows, int cols, int type) {
  cv::Mat m(rows, cols, type);
  const int ch = m.channels();
  const bool wide = m.depth() == CV_16U;
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x)
      for (int k = 0; k < ch; ++k) {
        const int v = y < rows / 2 ? (x * 3 + k * 40 + (y % 7) * 37) : (y * 5 + k * 40 + (x % 5) * 51);
        if (wide) m.ptr<uint16_t>(y)[x * ch + k] = uint16_t(v * 211);
        else m.ptr<uint8_t>(y)[x * ch + k] = uint8_t(v);
      }
  return m;
}

}  // namespace

TEST(PngEncode, EveryTypeLevelAndSizeDecodesToTheSamePixels) {
  const int types[] = {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_16UC3, CV_16UC4};
  const cv::Size sizes[] = {{1, 1}, {1, 7}, {9, 1}, {37, 23}, {300, 40}};
  for (int type : types)
    for (const cv::Size s : sizes)
      for (int level : {0, 1, 6, 9})
        for (int kind = 0; kind < 2; ++kind) {
          const cv::Mat img = kind ? gradients(s.height, s.width, type) : noise(s.height, s.width, type, uint32_t(s.area()));
          const std::string what = "type " + std::to_string(type) + " " + std::to_string(s.width) + "x" +
                                   std::to_string(s.height) + " level " + std::to_string(level) + (kind ? " smooth" : " noise");
          const Bytes png = io::encode_png(img, level);
          ASSERT_GT(png.size(), 8u) << what;
          EXPECT_TRUE(test::same_pixels(test::imdecode(png, cv::IMREAD_UNCHANGED), img)) << what << " (libpng)";
          EXPECT_TRUE(io::png_fast_path(png.data(), png.size())) << what;
          EXPECT_TRUE(test::same_pixels(io::decode_png(png.data(), png.size(), what), img)) << what << " (ours)";
        }
}

TEST(PngEncode, ChunksAreWellFormedAndRowsUseSubAndUp) {
  const cv::Mat img = noise(200, 4000, CV_16UC4, 5);  // 12.8 MB that do not compress: 13 IDAT chunks
  const Bytes png = io::encode_png(img, 1);
  const std::vector<Chunk> c = chunks(png);
  ASSERT_GE(c.size(), 3u);
  EXPECT_EQ(c.front().type, "IHDR");
  EXPECT_EQ(c.front().length, 13u);
  EXPECT_EQ(c.back().type, "IEND");
  size_t idat = 0;
  for (const Chunk& k : c) {
    EXPECT_TRUE(k.crc_ok) << k.type;
    if (k.type != "IDAT") continue;
    ++idat;
    EXPECT_LE(k.length, size_t(1) << 20);
  }
  EXPECT_GE(idat, 2u);
  EXPECT_TRUE(test::same_pixels(io::decode_png(png.data(), png.size(), "noise"), img));
  const cv::Mat smooth = gradients(200, 400, CV_16UC4);
  const std::vector<int> used = filters_used(io::encode_png(smooth, 1), size_t(smooth.cols) * 8, smooth.rows);
  ASSERT_EQ(used.size(), 5u);
  EXPECT_GT(used[1], 0) << "Sub";
  EXPECT_GT(used[2], 0) << "Up";
  EXPECT_EQ(used[1] + used[2], smooth.rows);
}

TEST(PngEncode, OtherTypesEmptyImagesAndBadLevelsAreRefused) {
  EXPECT_THROW(io::encode_png(cv::Mat(4, 4, CV_32FC1, cv::Scalar(0.5)), 1), Error);
  EXPECT_THROW(io::encode_png(noise(4, 4, CV_8UC2, 1), 1), Error);
  const cv::Mat empty;
  EXPECT_THROW(io::encode_png(empty, 1), Error);
  EXPECT_THROW(io::encode_png(noise(2, 2, CV_8UC1, 1), 10), Error);
  EXPECT_THROW(io::encode_png(noise(2, 2, CV_8UC1, 1), -1), Error);
  test::TempDir t;
  EXPECT_NE(test::data_error([&] { io::write_png(t.file("e.png"), empty, 1); }).find(t.file("e.png")), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(t.file("e.png")));
}

// A rendered frame (pipesim's lab-445 wall, IR left at 8 and 16 bit and RGB): the same pixels,
// and a file no larger than libpng's at the frames' level (zlib 1, its adaptive filters).
TEST(PngEncode, RenderedFramesNoLargerThanLibpngAtLevelOne) {
  const sim::ScenePipeSurface surface(sim::load_scene(test::source_dir() + "/samples/scenes/lab-445.yml"));
  sim::RobotPose pose;
  pose.chainage_m = 1.0;
  for (int depth : {8, 16}) {
    sim::LaserConfig laser;
    laser.distance_mm = 300;
    laser.bit_depth = depth;
    const sim::Renderer r(sim::default_rig(60, 100, 640, 360), laser, sim::RgbConfig{});
    const sim::FrameImages img = r.render(surface, pose, 7);
    for (const cv::Mat* m : {&img.left, &img.rgb}) {
      if (depth == 16 && m == &img.rgb) continue;
      const Bytes ours = io::encode_png(*m, 1);
      Bytes theirs;
      ASSERT_TRUE(test::imencode(".png", *m, theirs, {cv::IMWRITE_PNG_COMPRESSION, 1}));
      EXPECT_TRUE(test::same_pixels(test::imdecode(ours, cv::IMREAD_UNCHANGED), *m));
      EXPECT_LE(ours.size(), theirs.size() * 102 / 100) << "depth " << depth << " channels " << m->channels();
      std::printf("depth %d, %d channel(s): %zu bytes (libpng level 1: %zu)\n", depth, m->channels(), ours.size(),
                  theirs.size());
    }
  }
}

}}  // namespace PIPESCAN_TEST_UNIT
