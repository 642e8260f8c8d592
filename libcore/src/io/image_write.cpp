#include "pipescan/io/image_write.hpp"

#include "pipescan/core/error.hpp"
#include "pipescan/io/atomic_file.hpp"

#include <string>

namespace pipescan::io {

void write_png(const std::string& target, const cv::Mat& img, int compression, bool sync) {
  // Encoded in memory and written through AtomicFile, which checks every write and the close.
  std::vector<unsigned char> png;
  try {
    png = encode_png(img, compression);
  } catch (const Error& e) {
    throw DataError(target, std::string("cannot write the PNG: ") + e.what());
  }
  AtomicFile f(target, true, sync);
  f.write(png.data(), png.size());
  f.commit();
}

}  // namespace pipescan::io
