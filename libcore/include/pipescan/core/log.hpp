#pragma once
// Logs and progress go to stderr, never stdout (data goes to files). -q silences info and
// progress, -v adds debug lines. Progress is a live line on a TTY and sparse lines otherwise.
#include <chrono>
#include <map>
#include <mutex>
#include <string>

namespace pipescan::log {

enum class Level { Quiet = 0, Normal = 1, Verbose = 2 };

void set_level(Level level);
Level level();
void set_tool_name(const std::string& name);  // prefix of every line
const std::string& tool_name();

void debug(const std::string& msg);  // -v only
void info(const std::string& msg);   // not with -q
void warn(const std::string& msg);   // always
void error(const std::string& msg);  // always, "<tool>: error: msg"

// Counts work items of a long loop. Thread-safe. finish() prints the closing summary,
// e.g. "triangulate: 412 frames, 3 skipped: unreadable image (2), size mismatch (1)".
class Progress {
 public:
  Progress(std::string label, size_t total, std::string unit = "frames");
  ~Progress();
  void tick(size_t n = 1);
  void skip(const std::string& reason);  // counts as done, but skipped for `reason`
  void note(const std::string& what);    // a done item's flaw, counted in the summary ("; what (n)")
  std::string finish();                  // prints and returns the summary line
  size_t done() const { return done_; }
  size_t skipped() const;

 private:
  void render(bool force);
  std::string label_, unit_;
  size_t total_, done_ = 0;
  std::map<std::string, size_t> skips_, notes_;
  std::chrono::steady_clock::time_point start_, last_;
  double last_fraction_ = 0;
  bool tty_, finished_ = false, live_line_ = false;
  mutable std::mutex mu_;
};

}  // namespace pipescan::log
