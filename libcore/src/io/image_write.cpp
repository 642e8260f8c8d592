#include "pipescan/io/image_write.hpp"

#include <opencv2/imgcodecs.hpp>

#include "pipescan/core/error.hpp"
#include "pipescan/io/atomic_file.hpp"

namespace pipescan::io {

void write_png(const std::string& target, const cv::Mat& img, int compression, bool sync) {
  // Encoded in memory (the bytes cv::imwrite writes) and written through AtomicFile, which
  // checks every write and the close: cv::imwrite does not check its final flush.
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", img, png, {cv::IMWRITE_PNG_COMPRESSION, compression}))
    throw DataError(target, "cannot write the PNG");
  AtomicFile f(target, true, sync);
  f.write(png.data(), png.size());
  f.commit();
}

std::vector<unsigned char> encode_png(const cv::Mat& img, int compression) {
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", img, png, {cv::IMWRITE_PNG_COMPRESSION, compression}))
    throw Error("cannot encode a PNG");
  return png;
}

}  // namespace pipescan::io
