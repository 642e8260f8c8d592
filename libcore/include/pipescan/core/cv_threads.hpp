#pragma once
// OpenCV's thread count for a scope, restored when it ends however it ends (undistort's frame
// pool sets it, triangulate turns OpenCV's own threads off while its workers run the frames).
#include <opencv2/core/utility.hpp>

namespace pipescan::core {

struct CvThreadScope {
  int old = cv::getNumThreads();
  explicit CvThreadScope(int n) { cv::setNumThreads(n); }
  ~CvThreadScope() { cv::setNumThreads(old); }
  CvThreadScope(const CvThreadScope&) = delete;
  CvThreadScope& operator=(const CvThreadScope&) = delete;
};

}  // namespace pipescan::core
