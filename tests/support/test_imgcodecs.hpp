#pragma once
// cv::imread, cv::imwrite, cv::imencode and cv::imdecode for the tests, with OpenCV's
// signatures, through libcore's codecs module (io/codecs.hpp, loaded on first use): the test
// binaries then do not link libopencv_imgcodecs and its ~110 libraries, whose loading was most
// of every test process's start-up. The flag and parameter enums are imgcodecs.hpp's.
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <string>
#include <vector>

#include "pipescan/io/codecs.hpp"

namespace pipescan::test {

inline cv::Mat imread(const std::string& path, int flags = cv::IMREAD_COLOR) { return io::opencv_imread(path, flags); }
inline bool imwrite(const std::string& path, cv::InputArray img, const std::vector<int>& params = {}) {
  return io::opencv_imwrite(path, img.getMat(), params);
}
inline bool imencode(const std::string& ext, cv::InputArray img, std::vector<unsigned char>& buf,
                     const std::vector<int>& params = {}) {
  return io::opencv_imencode(ext, img.getMat(), buf, params);
}
inline cv::Mat imdecode(cv::InputArray buf, int flags) { return io::opencv_imdecode(buf.getMat(), flags, "test image"); }

}  // namespace pipescan::test
