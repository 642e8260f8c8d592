#pragma once
// Atomic outputs: everything is written to a temporary file beside the target and renamed
// over it only when complete (after fsync), so a killed run never leaves a half file that
// make would take for done.
#include <cstdio>
#include <functional>
#include <string>

namespace pipescan::io {

// Temporary path in the same directory as `target`, keeping its extension so that
// extension-driven writers (cv::imwrite, OpenEXR) still pick the right format.
std::string temp_path_for(const std::string& target);

// Atomically publishes `tmp` as `target`: fsync(tmp), rename, fsync(directory).
// Throws DataError naming target on failure.
void publish(const std::string& tmp, const std::string& target, bool sync = true);

// Creates the parent directories of `path` (mkdir -p). Throws DataError on failure.
void ensure_parent_dir(const std::string& path);

// Runs writer(tmp_path) and publishes the result; the temp file is removed if writer throws.
void write_atomically(const std::string& target, const std::function<void(const std::string& tmp)>& writer,
                      bool sync = true);

// A FILE* opened on a temp file; commit() publishes it, destruction without commit removes it.
class AtomicFile {
 public:
  explicit AtomicFile(std::string target, bool binary = true, bool sync = true);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::FILE* get() { return fp_; }
  void write(const void* data, size_t bytes);
  void write(const std::string& s) { write(s.data(), s.size()); }
  void commit();
  const std::string& target() const { return target_; }
  const std::string& tmp_path() const { return tmp_; }

 private:
  std::string target_, tmp_;
  std::FILE* fp_ = nullptr;
  bool sync_ = true;
};

}  // namespace pipescan::io
