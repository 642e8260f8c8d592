#pragma once
// Atomic outputs: everything is written to a temporary file beside the target and renamed
// over it only when complete (after fsync), so a killed run never leaves a half file that
// make would take for done. While a PublishScope is open (the CLI harness opens one around
// every tool run) the renames wait for the scope's commit: a run publishes all its outputs or
// none, and a failed run leaves the previous outputs as they were.
#include <cstdio>
#include <functional>
#include <string>

namespace pipescan::io {

// Temporary path in the same directory as `target`, keeping its extension so that
// extension-driven writers (cv::imwrite, OpenEXR) still pick the right format:
// `.<stem>.tmp<pid>_<n><ext>`.
std::string temp_path_for(const std::string& target);

// Throws UsageError when `target` exists and is not a regular file: a folder, a symbolic link,
// a FIFO, a device or a socket. Publishing renames a new file over the path, which would
// replace such an entry (as root, /dev/null itself) instead of writing through it; a symbolic
// link is refused rather than replaced or followed (give the path of the file it points to).
void check_output_file(const std::string& target);

// Throws UsageError when `dir` exists and is not a folder (a symbolic link to a folder is one).
void check_output_dir(const std::string& dir);

// Removes the temp files a killed earlier run left for `target`: names of temp_path_for's
// pattern for this target whose process (the pid in the name) no longer exists and that are
// older than this process. Each folder is listed once per process. Best effort, never throws.
void remove_stale_temps(const std::string& target);

// Atomically publishes `tmp` as `target`: fsync(tmp), rename, fsync(directory); inside a
// PublishScope the rename waits for the scope's commit. Throws DataError naming target on
// failure (tmp is removed), UsageError when target is not a regular file.
void publish(const std::string& tmp, const std::string& target, bool sync = true);

// Creates the parent directories of `path` (mkdir -p). Throws DataError on failure.
void ensure_parent_dir(const std::string& path);

// Runs writer(tmp_path) and publishes the result; the temp file is removed if writer throws.
void write_atomically(const std::string& target, const std::function<void(const std::string& tmp)>& writer,
                      bool sync = true);

// A FILE* opened on a temp file; commit() publishes it, destruction without commit removes it.
// Every write, the flush and the close are checked (DataError naming the target).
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

// All-or-nothing publication of every output committed while it is open (process-wide, any
// thread). commit() renames the staged temp files over their targets in the order they were
// committed (so the last file a tool writes, a pipeline's target, appears last); destruction
// without commit() removes them and publishes nothing. Scopes nest: an inner commit() hands
// its files to the outer scope; an inner scope destroyed without commit() discards every
// staged file and makes the outer commit() fail.
class PublishScope {
 public:
  PublishScope();
  ~PublishScope();
  PublishScope(const PublishScope&) = delete;
  PublishScope& operator=(const PublishScope&) = delete;
  void commit();

 private:
  bool done_ = false;
};

}  // namespace pipescan::io
