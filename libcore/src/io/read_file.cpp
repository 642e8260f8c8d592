#include "pipescan/io/read_file.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "pipescan/core/error.hpp"

namespace pipescan::io {

std::string read_file(const std::string& path) {
  // fopen succeeds on a directory on Linux and fread then fails with EISDIR; say it up front.
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw DataError(path, std::string("cannot open: ") + std::strerror(EISDIR));
  std::FILE* fp = std::fopen(path.c_str(), "rb");
  if (!fp) throw DataError(path, std::string("cannot open: ") + std::strerror(errno));
  std::string text;
  char buf[65536];
  size_t got;
  while ((got = std::fread(buf, 1, sizeof buf, fp)) > 0) text.append(buf, got);
  const bool read_error = std::ferror(fp);
  const int err = errno;
  std::fclose(fp);
  if (read_error) throw DataError(path, std::string("cannot read: ") + std::strerror(err));
  return text;
}

}  // namespace pipescan::io
