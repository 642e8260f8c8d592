#include "pipescan/io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "pipescan/core/error.hpp"

namespace fs = std::filesystem;

namespace pipescan::io {

namespace {
std::atomic<unsigned> g_counter{0};

void fsync_path(const std::string& path, bool directory) {
  int fd = ::open(path.c_str(), directory ? (O_RDONLY | O_DIRECTORY) : O_RDONLY);
  if (fd < 0) return;  // best effort: some filesystems refuse directory fds
  ::fsync(fd);
  ::close(fd);
}
}  // namespace

std::string temp_path_for(const std::string& target) {
  fs::path p(target);
  std::string name = "." + p.stem().string() + ".tmp" + std::to_string(::getpid()) + "_" +
                     std::to_string(g_counter++) + p.extension().string();
  return (p.parent_path() / name).string();
}

void ensure_parent_dir(const std::string& path) {
  fs::path parent = fs::path(path).parent_path();
  if (parent.empty()) return;
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw DataError(parent.string(), "cannot create directory: " + ec.message());
}

void publish(const std::string& tmp, const std::string& target, bool sync) {
  if (sync) fsync_path(tmp, false);
  if (std::rename(tmp.c_str(), target.c_str()) != 0) {
    int e = errno;
    std::remove(tmp.c_str());
    throw DataError(target, std::string("cannot write output: ") + std::strerror(e));
  }
  if (sync) {
    fs::path parent = fs::path(target).parent_path();
    fsync_path(parent.empty() ? "." : parent.string(), true);
  }
}

void write_atomically(const std::string& target, const std::function<void(const std::string&)>& writer,
                      bool sync) {
  ensure_parent_dir(target);
  const std::string tmp = temp_path_for(target);
  try {
    writer(tmp);
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  if (!fs::exists(tmp)) throw DataError(target, "writer produced no file");
  publish(tmp, target, sync);
}

AtomicFile::AtomicFile(std::string target, bool binary, bool sync) : target_(std::move(target)), sync_(sync) {
  ensure_parent_dir(target_);
  tmp_ = temp_path_for(target_);
  fp_ = std::fopen(tmp_.c_str(), binary ? "wb" : "w");
  if (!fp_) throw DataError(target_, std::string("cannot open for writing: ") + std::strerror(errno));
}

AtomicFile::~AtomicFile() {
  if (fp_) {
    std::fclose(fp_);
    std::remove(tmp_.c_str());
  }
}

void AtomicFile::write(const void* data, size_t bytes) {
  if (!fp_) throw DataError(target_, "write after commit");
  if (bytes && std::fwrite(data, 1, bytes, fp_) != bytes)
    throw DataError(target_, std::string("write failed: ") + std::strerror(errno));
}

void AtomicFile::commit() {
  if (!fp_) return;
  bool ok = std::fflush(fp_) == 0;
  ok = (std::fclose(fp_) == 0) && ok;
  fp_ = nullptr;
  if (!ok) {
    std::remove(tmp_.c_str());
    throw DataError(target_, "write failed (disk full?)");
  }
  publish(tmp_, target_, sync_);
}

}  // namespace pipescan::io
