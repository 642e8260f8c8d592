#pragma once
// Image outputs: every PNG a tool writes goes through here, so it is atomic (temp file +
// rename, io/atomic_file.hpp) and a failed encode or write is an error naming the target.
#include <opencv2/core.hpp>

#include <string>
#include <vector>

namespace pipescan::io {

// Writes `img` (8/16-bit grey, BGR or BGRA, as cv::imwrite takes it) as a PNG at `target`
// with deflate level `compression` (0: stored, 1 fastest - 9 smallest). Throws DataError
// naming target on failure.
void write_png(const std::string& target, const cv::Mat& img, int compression = 6, bool sync = true);

// The PNG bytes of `img` in memory (for embedding in reports; write_png's encoder too):
// io/png_encode.cpp, ours on libdeflate. 8/16-bit grey, BGR and BGRA images (CV_8U/CV_16U with
// 1, 3 or 4 channels), non-interlaced, each row Sub- or Up-filtered, deflated at `compression`
// (0-9). The pixels decode to `img` exactly. Throws Error for an empty image, another type or
// level, or a failed deflate.
std::vector<unsigned char> encode_png(const cv::Mat& img, int compression = 6);

}  // namespace pipescan::io
