#include "pipescan/io/atomic_file.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <vector>

#include "pipescan/core/error.hpp"

namespace fs = std::filesystem;

namespace pipescan::io {

namespace {
std::atomic<unsigned> g_counter{0};
// Temp files older than this process and whose process is gone are a killed run's leftovers.
const fs::file_time_type g_process_start = fs::file_time_type::clock::now();

std::string parent_of(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

void fsync_dir(const std::string& dir) {
  int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;  // best effort: some filesystems refuse directory fds
  ::fsync(fd);
  ::close(fd);
}

// The data must be on disk before the rename makes it the output; a failing fsync (EIO, ENOSPC
// on filesystems that allocate late) is a failed write. EINVAL: the filesystem cannot sync.
void fsync_file(const std::string& tmp, const std::string& target) {
  int fd = ::open(tmp.c_str(), O_RDONLY);
  if (fd < 0) throw DataError(target, std::string("cannot write output: ") + std::strerror(errno));
  const int rc = ::fsync(fd), e = errno;
  ::close(fd);
  if (rc != 0 && e != EINVAL) throw DataError(target, std::string("write failed: ") + std::strerror(e));
}

const char* kind_of(mode_t mode) {
  if (S_ISDIR(mode)) return "a folder";
  if (S_ISLNK(mode)) return "a symbolic link";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

void rename_now(const std::string& tmp, const std::string& target) {
  if (std::rename(tmp.c_str(), target.c_str()) != 0) {
    const int e = errno;
    std::remove(tmp.c_str());
    throw DataError(target, std::string("cannot write output: ") + std::strerror(e));
  }
}

// ---- publication scopes ----
struct Staged {
  std::string tmp, target;
  bool sync;
};
struct Batch {
  std::mutex m;
  int depth = 0;
  bool discarded = false;
  std::vector<Staged> staged;
};
Batch& batch() {
  static Batch b;
  return b;
}
void remove_staged(std::vector<Staged>& staged, size_t from = 0) {
  for (size_t i = from; i < staged.size(); ++i) std::remove(staged[i].tmp.c_str());
  staged.clear();
}

// ---- stale temp files ----
struct StaleTemps {
  std::mutex m;
  std::map<std::string, std::vector<std::string>> candidates;  // folder -> hidden "*.tmp*" names seen
};
StaleTemps& stale() {
  static StaleTemps s;
  return s;
}
bool all_digits(const std::string& s) {
  if (s.empty() || s.size() > 18) return false;
  for (char c : s)
    if (c < '0' || c > '9') return false;
  return true;
}
bool process_alive(long pid) {
  if (pid <= 0) return true;  // not a pid we could have written: leave it
  return ::kill(pid_t(pid), 0) == 0 || errno == EPERM;
}
}  // namespace

std::string temp_path_for(const std::string& target) {
  fs::path p(target);
  std::string name = "." + p.stem().string() + ".tmp" + std::to_string(::getpid()) + "_" +
                     std::to_string(g_counter++) + p.extension().string();
  return (p.parent_path() / name).string();
}

void check_output_file(const std::string& target) {
  struct stat st;
  if (::lstat(target.c_str(), &st) != 0) return;  // absent (or unreachable: the write will say why)
  if (S_ISREG(st.st_mode)) return;
  std::string what = std::string("cannot be an output: it is ") + kind_of(st.st_mode);
  if (S_ISLNK(st.st_mode))
    what += " (an output is replaced by renaming a new file over it, which would replace the link; give the path "
            "of the file it points to)";
  else if (!S_ISDIR(st.st_mode))
    what += " (outputs are regular files, replaced by renaming a new file over them)";
  throw UsageError(target + ": " + what);
}

void check_output_dir(const std::string& dir) {
  struct stat st;
  if (::stat(dir.c_str(), &st) != 0) {
    if (::lstat(dir.c_str(), &st) == 0) throw UsageError(dir + ": cannot be an output folder: it is a dangling symbolic link");
    return;
  }
  if (!S_ISDIR(st.st_mode))
    throw UsageError(dir + ": cannot be an output folder: it is " +
                     (S_ISREG(st.st_mode) ? std::string("a file") : std::string(kind_of(st.st_mode))));
}

void remove_stale_temps(const std::string& target) {
  const fs::path p(target);
  const std::string dir = parent_of(target);
  const std::string prefix = "." + p.stem().string() + ".tmp", ext = p.extension().string();
  StaleTemps& s = stale();
  std::lock_guard<std::mutex> lock(s.m);
  auto it = s.candidates.find(dir);
  if (it == s.candidates.end()) {
    std::vector<std::string> names;
    std::error_code ec;
    for (fs::directory_iterator d(dir, ec), end; !ec && d != end; d.increment(ec)) {
      const std::string name = d->path().filename().string();
      if (name.size() > 5 && name[0] == '.' && name.find(".tmp") != std::string::npos) names.push_back(name);
    }
    it = s.candidates.emplace(dir, std::move(names)).first;
  }
  std::vector<std::string>& names = it->second;
  for (size_t i = 0; i < names.size();) {
    const std::string& name = names[i];
    const bool ours = name.size() > prefix.size() + ext.size() && name.compare(0, prefix.size(), prefix) == 0 &&
                      name.compare(name.size() - ext.size(), ext.size(), ext) == 0;
    if (!ours) {
      ++i;
      continue;
    }
    const std::string middle = name.substr(prefix.size(), name.size() - prefix.size() - ext.size());
    const size_t us = middle.find('_');
    if (us != std::string::npos && all_digits(middle.substr(0, us)) && all_digits(middle.substr(us + 1))) {
      const long pid = std::stol(middle.substr(0, us));
      const std::string path = (fs::path(dir) / name).string();
      std::error_code ec;
      if (pid != long(::getpid()) && !process_alive(pid) && fs::is_regular_file(fs::symlink_status(path, ec)) &&
          fs::last_write_time(path, ec) < g_process_start && !ec)
        fs::remove(path, ec);
    }
    names.erase(names.begin() + long(i));  // looked at once per process
  }
}

void ensure_parent_dir(const std::string& path) {
  fs::path parent = fs::path(path).parent_path();
  if (parent.empty()) return;
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw DataError(parent.string(), "cannot create directory: " + ec.message());
}

void publish(const std::string& tmp, const std::string& target, bool sync) {
  try {
    check_output_file(target);
    if (sync) fsync_file(tmp, target);
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  {
    Batch& b = batch();
    std::lock_guard<std::mutex> lock(b.m);
    if (b.depth > 0) {
      b.staged.push_back({tmp, target, sync});
      return;
    }
  }
  rename_now(tmp, target);
  if (sync) fsync_dir(parent_of(target));
}

void write_atomically(const std::string& target, const std::function<void(const std::string&)>& writer,
                      bool sync) {
  check_output_file(target);
  ensure_parent_dir(target);
  remove_stale_temps(target);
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
  check_output_file(target_);
  ensure_parent_dir(target_);
  remove_stale_temps(target_);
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
  errno = 0;
  bool ok = std::fflush(fp_) == 0 && !std::ferror(fp_);
  int e = errno;
  if (std::fclose(fp_) != 0 && ok) {
    ok = false;
    e = errno;
  }
  fp_ = nullptr;
  if (!ok) {
    std::remove(tmp_.c_str());
    throw DataError(target_, std::string("write failed: ") + (e ? std::strerror(e) : "stream error"));
  }
  publish(tmp_, target_, sync_);
}

PublishScope::PublishScope() {
  Batch& b = batch();
  std::lock_guard<std::mutex> lock(b.m);
  if (b.depth++ == 0) b.discarded = false;
}

PublishScope::~PublishScope() {
  if (done_) return;
  Batch& b = batch();
  std::lock_guard<std::mutex> lock(b.m);
  --b.depth;
  remove_staged(b.staged);
  if (b.depth > 0) b.discarded = true;
}

void PublishScope::commit() {
  if (done_) return;
  done_ = true;
  Batch& b = batch();
  std::vector<Staged> staged;
  {
    std::lock_guard<std::mutex> lock(b.m);
    if (--b.depth > 0) return;  // the outer scope publishes
    staged.swap(b.staged);
    if (b.discarded) {
      b.discarded = false;
      remove_staged(staged);
      throw DataError("internal: outputs discarded by an inner publication scope");
    }
  }
  std::set<std::string> dirs;
  for (size_t i = 0; i < staged.size(); ++i) {
    try {
      check_output_file(staged[i].target);
      rename_now(staged[i].tmp, staged[i].target);
    } catch (...) {
      remove_staged(staged, i);  // this one and the rest: nothing after a failure is published
      throw;
    }
    if (staged[i].sync) dirs.insert(parent_of(staged[i].target));
  }
  for (const std::string& d : dirs) fsync_dir(d);
}

}  // namespace pipescan::io
