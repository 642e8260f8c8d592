// libpipescan_imgcodecs: OpenCV's image codecs behind four C entry points, loaded by
// io/codecs.cpp with dlopen only when an image needs them (io::read_image decodes plain PNGs
// itself). Linking libopencv_imgcodecs costs every process ~100-160 ms of start-up (its ~120
// shared libraries: gdal, gdcm, heif, ...), which triangulate and fitcircle no longer pay.
#include <opencv2/imgcodecs.hpp>

#include <cstdio>
#include <string>
#include <vector>

namespace {
void copy_error(const cv::Exception& e, char* err, size_t n) {
  if (err && n) std::snprintf(err, n, "%s", e.what());
}
}  // namespace

extern "C" {

// 0: ok (*out empty when OpenCV cannot read the file), -1: OpenCV threw (message in err).
__attribute__((visibility("default"))) int pipescan_imread(const char* path, int flags, cv::Mat* out, char* err,
                                                           size_t err_size) {
  try {
    *out = cv::imread(path, flags);
    return 0;
  } catch (const cv::Exception& e) {
    copy_error(e, err, err_size);
    return -1;
  }
}

__attribute__((visibility("default"))) int pipescan_imdecode(const cv::Mat* buf, int flags, cv::Mat* out, char* err,
                                                             size_t err_size) {
  try {
    *out = cv::imdecode(*buf, flags);
    return 0;
  } catch (const cv::Exception& e) {
    copy_error(e, err, err_size);
    return -1;
  }
}

// 1: written, 0: OpenCV cannot write this format or file, -1: OpenCV threw (message in err).
__attribute__((visibility("default"))) int pipescan_imwrite(const char* path, const cv::Mat* img, const int* params,
                                                            size_t n_params, char* err, size_t err_size) {
  try {
    return cv::imwrite(path, *img, std::vector<int>(params, params + n_params)) ? 1 : 0;
  } catch (const cv::Exception& e) {
    copy_error(e, err, err_size);
    return -1;
  }
}

// As pipescan_imwrite, into *out: `ext` names the format (".png", ".jpg").
__attribute__((visibility("default"))) int pipescan_imencode(const char* ext, const cv::Mat* img, const int* params,
                                                             size_t n_params, std::vector<unsigned char>* out,
                                                             char* err, size_t err_size) {
  try {
    return cv::imencode(ext, *img, *out, std::vector<int>(params, params + n_params)) ? 1 : 0;
  } catch (const cv::Exception& e) {
    copy_error(e, err, err_size);
    return -1;
  }
}

}  // extern "C"
