#include "test_support.hpp"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/file.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include "pipescan/core/error.hpp"

namespace fs = std::filesystem;

namespace pipescan::test {

namespace {
std::atomic<int> g_counter{0};
}

::testing::AssertionResult same_pixels(const cv::Mat& a, const cv::Mat& b) {
  if (a.type() != b.type() || a.size() != b.size())
    return ::testing::AssertionFailure() << "type/size " << a.type() << " " << a.cols << "x" << a.rows << " vs "
                                         << b.type() << " " << b.cols << "x" << b.rows;
  for (int y = 0; y < a.rows; ++y)
    if (std::memcmp(a.ptr(y), b.ptr(y), a.cols * a.elemSize()) != 0)
      return ::testing::AssertionFailure() << "row " << y << " differs";
  return ::testing::AssertionSuccess();
}

std::string data_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const DataError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not a DataError: ") + e.what();
  }
  return "no exception";
}

TempDir::TempDir() {
  fs::path base = fs::temp_directory_path() / "pipescan-tests";
  fs::create_directories(base);
  path_ = (base / ("t" + std::to_string(::getpid()) + "_" + std::to_string(g_counter++))).string();
  fs::remove_all(path_);
  fs::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  if (!std::getenv("PIPESCAN_KEEP_TEST_DIRS")) fs::remove_all(path_, ec);
}

void write_file(const std::string& path, const std::string& content) {
  fs::path p(path);
  if (!p.parent_path().empty()) fs::create_directories(p.parent_path());
  std::ofstream f(path, std::ios::binary);
  f << content;
  if (!f) throw std::runtime_error("cannot write " + path);
}

std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + path);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

RunResult run_shell(const std::string& command) {
  TempDir tmp;
  std::string out = tmp.file("out"), err = tmp.file("err");
  std::string cmd = "(" + command + ") </dev/null >'" + out + "' 2>'" + err + "'";
  int status = std::system(cmd.c_str());
  RunResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = fs::exists(out) ? read_file(out) : "";
  r.err = fs::exists(err) ? read_file(err) : "";
  return r;
}

RunResult run_tool(const std::string& tool, const std::string& args) {
  return run_shell("'" + bin_dir() + "/" + tool + "' " + args);
}

bool have_program(const std::string& program) {
  return std::system(("command -v '" + program + "' >/dev/null 2>&1").c_str()) == 0;
}

std::string python3_with(const std::vector<std::string>& modules) {
  std::string imports = "import sys";
  for (const auto& m : modules) imports += ", " + m;
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const std::string py = (dir.empty() ? "." : dir) + "/python3";
    if (::access(py.c_str(), X_OK) != 0) continue;
    if (run_shell("'" + py + "' -c '" + imports + "'").exit_code == 0) return py;
  }
  return "";
}

std::string missing_programs(const std::vector<std::string>& programs) {
  std::string missing;
  for (const auto& p : programs)
    if (!have_program(p)) missing += (missing.empty() ? "" : " ") + p;
  return missing;
}

namespace {

// FNV-1a, 64 bits: a cache key that is the same in every process and build (std::hash is not
// specified to be).
struct Fnv {
  uint64_t h = 14695981039346656037ull;
  void add(const char* p, size_t n) {
    for (size_t i = 0; i < n; ++i) h = (h ^ uint8_t(p[i])) * 1099511628211ull;
  }
  void add(const std::string& s) { add(s.data(), s.size() + 1); }  // with the NUL: "ab","c" != "a","bc"
  void add(uint64_t v) { add(reinterpret_cast<const char*>(&v), sizeof v); }
};

std::string hex(uint64_t v) {
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(v));
  return b;
}

// Content hash of a built file (a tool or a plugin), memoised per process by size and mtime.
uint64_t file_hash(const fs::path& p) {
  static std::mutex m;
  static std::map<std::string, std::pair<std::string, uint64_t>> memo;
  const std::string stamp = std::to_string(fs::file_size(p)) + "@" +
                            std::to_string(fs::last_write_time(p).time_since_epoch().count());
  std::lock_guard<std::mutex> lock(m);
  auto& e = memo[p.string()];
  if (e.first != stamp) {
    Fnv f;
    f.add(read_file(p.string()));
    e = {stamp, f.h};
  }
  return e.second;
}

// The bytes of `tools` (bin/) and of every plugin in lib/ (loaded at run time) in one key.
void add_binaries(Fnv& key, const std::vector<std::string>& tools) {
  for (const auto& t : tools) {
    key.add(t);
    key.add(file_hash(bin_dir() + "/" + t));
  }
  const fs::path lib = fs::path(bin_dir()).parent_path() / "lib";
  std::vector<fs::path> plugins;
  if (fs::is_directory(lib))
    for (const auto& e : fs::directory_iterator(lib))
      if (e.is_regular_file()) plugins.push_back(e.path());
  std::sort(plugins.begin(), plugins.end());
  for (const auto& p : plugins) {
    key.add(p.filename().string());
    key.add(file_hash(p));
  }
}

// An exclusive flock(2) on `path`, held until destruction; released by the kernel if the
// process dies, so a killed render only delays the next process, which renders again.
class FileLock {
 public:
  explicit FileLock(const fs::path& path) : fd_(::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644)) {
    if (fd_ < 0 || ::flock(fd_, LOCK_EX) != 0) throw std::runtime_error("cannot lock " + path.string());
  }
  ~FileLock() { ::close(fd_); }
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_;
};

// Every entry under `dir` with its size and modification time, one per line, sorted.
std::string tree_manifest(const fs::path& dir) {
  std::vector<std::string> lines;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    const std::string rel = fs::relative(e.path(), dir).string();
    if (e.is_directory()) {
      lines.push_back(rel + "/");
      continue;
    }
    lines.push_back(rel + " " + std::to_string(e.file_size()) + " " +
                    std::to_string(e.last_write_time().time_since_epoch().count()));
  }
  std::sort(lines.begin(), lines.end());
  std::string out;
  for (const auto& l : lines) out += l + "\n";
  return out;
}

// A published cache entry, checked against the manifest written when it was published: a test
// that wrote into the shared folder (instead of into a copy) fails here, in every later test
// that uses it, rather than silently changing what they see.
std::string checked(const fs::path& dir) {
  std::istringstream want(read_file(dir.string() + ".manifest")), have(tree_manifest(dir));
  std::string w, h;
  while (std::getline(want, w) && std::getline(have, h) && w == h) {
  }
  if (!want && !std::getline(have, h)) return dir.string();
  ADD_FAILURE() << "the shared render " << dir.string() << " was changed after it was published (copy it before "
                << "writing into it): published '" << w << "', now '" << h << "'";
  return "";
}

// User + system CPU seconds of the finished child processes (the tools run by std::system).
double children_cpu_s() {
  rusage u{};
  ::getrusage(RUSAGE_CHILDREN, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// Builds `name` under the cache once: under the entry's lock, a finished entry is reused;
// otherwise `make(tmp)` fills tmp (a fresh path beside the entry) and the folder is published by
// an atomic rename, its manifest first. Parallel processes asking for the same entry wait for
// the one that builds it instead of building it too.
std::string cache_entry(const std::string& name, const std::function<bool(const fs::path& tmp)>& make) {
  const fs::path root = render_cache_dir();
  fs::create_directories(root);
  const fs::path dir = root / name, manifest = root / (name + ".manifest");
  FileLock lock(root / (name + ".lock"));
  if (fs::is_directory(dir) && fs::exists(manifest)) return checked(dir);
  fs::remove_all(dir);  // a half-published entry of a killed process
  const fs::path tmp = root / (name + ".tmp");
  fs::remove_all(tmp);
  fs::remove_all(tmp.string() + ".partial");  // pipesim's own working folder
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = children_cpu_s();
  if (!make(tmp)) {
    fs::remove_all(tmp);
    fs::remove_all(tmp.string() + ".partial");
    return "";
  }
  write_file(manifest.string(), tree_manifest(tmp));
  fs::rename(tmp, dir);
  std::printf("render cache: built %s in %.1f s (%.1f s CPU)\n", dir.c_str(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), children_cpu_s() - cpu0);
  return dir.string();
}

}  // namespace

std::string render_cache_dir() {
  const char* env = std::getenv("PIPESCAN_RENDER_CACHE_DIR");
  return env && *env ? env : PIPESCAN_RENDER_CACHE_DIR;
}

std::string cached_simulation(const std::string& tag, const std::string& scene_text, const std::string& args,
                              const std::vector<std::string>& tools,
                              const std::function<bool(const std::string&)>& after) {
  // The render: pipesim's bytes depend on the scene text, the arguments and the binary only.
  Fnv render_key;
  render_key.add(scene_text);
  render_key.add(args);
  add_binaries(render_key, {"pipesim"});
  const std::string render = cache_entry("render-" + hex(render_key.h), [&](const fs::path& tmp) {
    const std::string scene = tmp.string() + ".yml";
    write_file(scene, scene_text);
    auto r = run_tool("pipesim", args + " '" + scene + "' '" + tmp.string() + "'");
    fs::remove(scene);
    if (r.exit_code != 0) ADD_FAILURE() << "pipesim failed (exit " << r.exit_code << "): " << r.err;
    return r.exit_code == 0;
  });
  if (render.empty() || !after) return render;
  // The render with `after`'s outputs: a tree of hard links to the render (the tools write new
  // files through io::AtomicFile, never into an existing one), keyed by the render, the tag
  // naming the step and the other tools' bytes.
  Fnv key;
  key.add(render);
  key.add(tag);
  add_binaries(key, tools);
  return cache_entry(tag + "-" + hex(key.h), [&](const fs::path& tmp) {
    fs::copy(render, tmp, fs::copy_options::recursive | fs::copy_options::create_hard_links);
    return after(tmp.string());
  });
}

std::string trained_run(const std::string& tag, const std::string& scene_text, const std::string& args,
                        const std::string& gptrain_args, const std::string& model) {
  return cached_simulation(tag, scene_text, args, {"pipesim", "gptrain"}, [&](const std::string& dir) {
    fs::create_directories(dir + "/derived");
    auto r = run_tool("gptrain", "-q " + gptrain_args + " '" + dir + "' '" + dir + "/derived/" + model + "'");
    if (r.exit_code != 0) ADD_FAILURE() << "gptrain: " << r.err;
    return r.exit_code == 0;
  });
}

std::string field_tags_lab_model() {
  return trained_run("field-tags-lab", read_file(source_dir() + "/samples/scenes/lab-rfid-field-tags.yml"),
                     "--no-frames --seed 1", "--max-points 120", "lab-gp.json");
}

std::string field_training_run() {
  return trained_run("field-600-train", read_file(source_dir() + "/samples/scenes/field-600-50m-rfid.yml"), "--seed 101");
}

std::string source_dir() { return PIPESCAN_SOURCE_DIR; }
std::string bin_dir() { return PIPESCAN_BIN_DIR; }

CsvTable read_csv(const std::string& path) {
  std::ifstream f(path);
  CsvTable rows;
  std::string line;
  while (std::getline(f, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::vector<std::string> cells;
    std::stringstream s(line);
    std::string c;
    while (std::getline(s, c, ',')) cells.push_back(c);
    if (!line.empty() && line.back() == ',') cells.push_back("");
    rows.push_back(cells);
  }
  return rows;
}

int csv_col(const CsvTable& t, const std::string& name) {
  if (!t.empty())
    for (size_t i = 0; i < t[0].size(); ++i)
      if (t[0][i] == name) return int(i);
  ADD_FAILURE() << "no column " << name;
  return 0;
}

}  // namespace pipescan::test
