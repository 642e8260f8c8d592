// libpipescan_test_imgcodecs: OpenCV's image codecs for the test binaries, loaded with dlopen
// the first time a test reads or writes an image through test_imgcodecs.hpp. Linking
// libopencv_imgcodecs costs every test process ~100 ms of start-up (its ~120 shared libraries:
// gdal, gdcm, heif, ...), and CTest starts ~190 of them; most never touch an image.
#include <opencv2/imgcodecs.hpp>

#include <string>
#include <vector>

#define PIPESCAN_TEST_EXPORT extern "C" __attribute__((visibility("default")))

// OpenCV's exceptions pass through to the calling test (same compiler and C++ runtime).
PIPESCAN_TEST_EXPORT void pipescan_test_imread(const std::string* path, int flags, cv::Mat* out) {
  *out = cv::imread(*path, flags);
}
PIPESCAN_TEST_EXPORT bool pipescan_test_imwrite(const std::string* path, const cv::Mat* img,
                                                const std::vector<int>* params) {
  return cv::imwrite(*path, *img, *params);
}
PIPESCAN_TEST_EXPORT bool pipescan_test_imencode(const std::string* ext, const cv::Mat* img,
                                                 std::vector<unsigned char>* buf, const std::vector<int>* params) {
  return cv::imencode(*ext, *img, *buf, *params);
}
PIPESCAN_TEST_EXPORT void pipescan_test_imdecode(const cv::Mat* buf, int flags, cv::Mat* out) {
  *out = cv::imdecode(*buf, flags);
}
