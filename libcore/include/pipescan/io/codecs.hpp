#pragma once
// OpenCV's imgcodecs (cv::imread, cv::imdecode, cv::imwrite, cv::imencode) loaded on first use: libpipescan_imgcodecs.so,
// a module next to the tools (build/lib) that links libopencv_imgcodecs, is dlopen'ed the first
// time one of these is called. Processes that never need it (every frame a plain PNG that
// io::read_image decodes itself) start ~100-160 ms faster (docs/benchmarks.md, profiling chain).
// Same results as OpenCV's functions. Throws pipescan::Error (not DataError: the installation,
// not the data, is at fault) when the module cannot be loaded, and DataError naming the file
// (or `name`) when OpenCV throws.
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace pipescan::io {

cv::Mat opencv_imread(const std::string& path, int flags);
cv::Mat opencv_imdecode(const cv::Mat& buf, int flags, const std::string& name);
// cv::imwrite and cv::imencode (`ext`: ".png", ".jpg", ...): false where OpenCV returns false.
bool opencv_imwrite(const std::string& path, const cv::Mat& img, const std::vector<int>& params = {});
bool opencv_imencode(const std::string& ext, const cv::Mat& img, std::vector<unsigned char>& buf,
                     const std::vector<int>& params = {});

}  // namespace pipescan::io
