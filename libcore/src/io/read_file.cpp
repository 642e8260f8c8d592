#include "pipescan/io/read_file.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>

#include "pipescan/core/error.hpp"

namespace pipescan::io {

namespace {
DataError too_large(const std::string& path, size_t max_bytes, const std::string& what) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(path, ec);
  return DataError(path, "a file of at most " + std::to_string(max_bytes) + " bytes" +
                             (what.empty() ? "" : " (" + what + ")") + ", got " +
                             (ec ? std::string("more") : std::to_string(size) + " bytes"));
}
}  // namespace

std::string read_file(const std::string& path) {
  return read_file(path, std::numeric_limits<size_t>::max(), "");
}

std::string read_file(const std::string& path, size_t max_bytes, const std::string& what) {
  // fopen succeeds on a directory on Linux and fread then fails with EISDIR; say it up front.
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw DataError(path, std::string("cannot open: ") + std::strerror(EISDIR));
  // A regular file's size is known before any byte is read.
  if (std::filesystem::is_regular_file(path, ec) && std::filesystem::file_size(path, ec) > max_bytes && !ec)
    throw too_large(path, max_bytes, what);
  std::FILE* fp = std::fopen(path.c_str(), "rb");
  if (!fp) throw DataError(path, std::string("cannot open: ") + std::strerror(errno));
  std::string text;
  char buf[65536];
  size_t got;
  while ((got = std::fread(buf, 1, sizeof buf, fp)) > 0) {
    if (got > max_bytes - text.size()) {
      std::fclose(fp);
      throw too_large(path, max_bytes, what);
    }
    text.append(buf, got);
  }
  const bool read_error = std::ferror(fp);
  const int err = errno;
  std::fclose(fp);
  if (read_error) throw DataError(path, std::string("cannot read: ") + std::strerror(err));
  return text;
}

}  // namespace pipescan::io
