#pragma once
// OpenCV's imgcodecs (cv::imread, cv::imdecode) loaded on first use: libpipescan_imgcodecs.so,
// a module next to the tools (build/lib) that links libopencv_imgcodecs, is dlopen'ed the first
// time one of these is called. Processes that never need it (every frame a plain PNG that
// io::read_image decodes itself) start ~100-160 ms faster (docs/benchmarks.md, profiling chain).
// Same results as cv::imread / cv::imdecode. Throws pipescan::Error (not DataError: the
// installation, not the data, is at fault) when the module cannot be loaded, and DataError
// naming `name` when OpenCV throws while decoding.
#include <opencv2/core.hpp>
#include <string>

namespace pipescan::io {

cv::Mat opencv_imread(const std::string& path, int flags);
cv::Mat opencv_imdecode(const cv::Mat& buf, int flags, const std::string& name);

}  // namespace pipescan::io
