#pragma once
// cv::imread, cv::imwrite, cv::imencode and cv::imdecode for the tests, the same calls made
// through libpipescan_test_imgcodecs (imgcodecs_module.cpp), which is loaded on first use: the
// test binaries then do not link libopencv_imgcodecs and its ~120 libraries, whose loading was
// most of every test process's start-up. The flag and parameter enums are imgcodecs.hpp's.
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <string>
#include <vector>

namespace pipescan::test {

cv::Mat imread(const std::string& path, int flags = cv::IMREAD_COLOR);
bool imwrite(const std::string& path, cv::InputArray img, const std::vector<int>& params = {});
bool imencode(const std::string& ext, cv::InputArray img, std::vector<unsigned char>& buf,
              const std::vector<int>& params = {});
cv::Mat imdecode(cv::InputArray buf, int flags);

}  // namespace pipescan::test
