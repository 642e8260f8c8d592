#pragma once
// PNG reading for the frame loops (triangulate, fitcircle, undistort, checks): the same pixels
// as cv::imread(path, cv::IMREAD_UNCHANGED), faster. Decoding the three PNGs of a frame was
// ~55 % of triangulate's CPU, almost all of it zlib's inflate; this decoder inflates the
// concatenated IDAT data in one libdeflate call (about 2-3x zlib's speed) into a per-thread
// buffer and unfilters it itself. Covered: non-interlaced 8/16-bit grey, 8/16-bit RGB and
// RGBA, without tRNS (the images pipesim, undistort and cameras write); anything else
// (palette, interlaced, 1/2/4-bit, grey+alpha, tRNS) goes to cv::imdecode, so the pixels are
// always cv::imread's. Chunk CRCs are not checked (zlib's Adler-32 over the pixels is).
#include <opencv2/core.hpp>

#include <cstddef>
#include <cstdint>
#include <string>

namespace pipescan::io {

// The largest image pipescan decodes (camera frames are ~1-2 Mpx): a PNG whose header claims
// more is refused before anything is allocated, and stereo.yml's sizes are held to the same.
constexpr uint32_t kMaxImageSide = 16384;
constexpr uint64_t kMaxImagePixels = uint64_t(64) << 20;  // 64 Mpx, e.g. 8192 x 8192

// Decodes a PNG held in memory. `name` (a path) is only for messages. Throws DataError naming
// it when the data is not a PNG, is larger than the limits above, or is truncated or corrupt
// (never a partial image).
cv::Mat decode_png(const uint8_t* data, size_t size, const std::string& name);

// Reads an image file: PNGs through decode_png, other formats through cv::imread
// (IMREAD_UNCHANGED). Throws DataError when the file cannot be read or decoded.
cv::Mat read_image(const std::string& path);

// True when decode_png takes its own fast path for this PNG (not cv::imdecode); for tests.
bool png_fast_path(const uint8_t* data, size_t size);

}  // namespace pipescan::io
