#include "pipescan/io/image_write.hpp"

#include <opencv2/imgcodecs.hpp>

#include "pipescan/core/error.hpp"
#include "pipescan/io/atomic_file.hpp"

namespace pipescan::io {

void write_png(const std::string& target, const cv::Mat& img, int compression, bool sync) {
  write_atomically(
      target,
      [&](const std::string& tmp) {
        if (!cv::imwrite(tmp, img, {cv::IMWRITE_PNG_COMPRESSION, compression}))
          throw DataError(target, "cannot write the PNG");
      },
      sync);
}

std::vector<unsigned char> encode_png(const cv::Mat& img, int compression) {
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", img, png, {cv::IMWRITE_PNG_COMPRESSION, compression}))
    throw Error("cannot encode a PNG");
  return png;
}

}  // namespace pipescan::io
