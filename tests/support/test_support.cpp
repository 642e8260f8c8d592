#include "test_support.hpp"

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "pipescan/core/error.hpp"

namespace fs = std::filesystem;

namespace pipescan::test {

namespace {
std::atomic<int> g_counter{0};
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

std::string missing_programs(const std::vector<std::string>& programs) {
  std::string missing;
  for (const auto& p : programs)
    if (!have_program(p)) missing += (missing.empty() ? "" : " ") + p;
  return missing;
}

std::string cached_simulation(const std::string& tag, const std::string& scene_text, const std::string& args,
                              const std::vector<std::string>& tools,
                              const std::function<bool(const std::string&)>& after) {
  long long stamp = 0;
  for (const auto& t : tools) stamp ^= fs::last_write_time(bin_dir() + "/" + t).time_since_epoch().count();
  size_t key = std::hash<std::string>()(scene_text + "|" + args + "|" + std::to_string(stamp));
  fs::path base = fs::temp_directory_path() / "pipescan-tests";
  fs::create_directories(base);
  fs::path dir = base / (tag + "-cache-" + std::to_string(key));
  if (fs::is_directory(dir)) return dir.string();  // published only when complete
  fs::path mine = base / (tag + "-sim-" + std::to_string(::getpid()));
  fs::remove_all(mine);
  fs::path scene = base / (tag + "-scene-" + std::to_string(::getpid()) + ".yml");
  write_file(scene.string(), scene_text);
  auto r = run_tool("pipesim", args + " '" + scene.string() + "' '" + mine.string() + "'");
  fs::remove(scene);
  if (r.exit_code != 0) {
    ADD_FAILURE() << "pipesim failed (exit " << r.exit_code << "): " << r.err;
    fs::remove_all(mine.string() + ".partial");
    return "";
  }
  if (after && !after(mine.string())) {
    fs::remove_all(mine);
    return "";
  }
  std::error_code ec;
  fs::rename(mine, dir, ec);
  if (ec) fs::remove_all(mine);  // another process won the race
  return dir.string();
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
