#include "pipescan/core/log.hpp"

#include <unistd.h>

#include <cstdio>
#include <sstream>

namespace pipescan::log {

namespace {
Level g_level = Level::Normal;
std::string g_tool = "pipescan";
std::mutex g_out_mu;  // one line at a time, whatever the thread

void emit(const std::string& line) {
  std::lock_guard<std::mutex> lock(g_out_mu);
  std::fputs(line.c_str(), stderr);
  std::fputc('\n', stderr);
  std::fflush(stderr);
}

std::string fmt_seconds(double s) {
  char buf[32];
  if (s < 60) std::snprintf(buf, sizeof buf, "%.0fs", s);
  else if (s < 3600) std::snprintf(buf, sizeof buf, "%dm%02ds", int(s) / 60, int(s) % 60);
  else std::snprintf(buf, sizeof buf, "%dh%02dm", int(s) / 3600, (int(s) / 60) % 60);
  return buf;
}
}  // namespace

void set_level(Level level) { g_level = level; }
Level level() { return g_level; }
void set_tool_name(const std::string& name) { g_tool = name; }
const std::string& tool_name() { return g_tool; }

void debug(const std::string& msg) {
  if (g_level >= Level::Verbose) emit(g_tool + ": " + msg);
}
void info(const std::string& msg) {
  if (g_level >= Level::Normal) emit(g_tool + ": " + msg);
}
void warn(const std::string& msg) { emit(g_tool + ": warning: " + msg); }
void error(const std::string& msg) { emit(g_tool + ": error: " + msg); }

Progress::Progress(std::string label, size_t total, std::string unit)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total),
      start_(std::chrono::steady_clock::now()), last_(start_),
      tty_(::isatty(STDERR_FILENO) == 1) {}

Progress::~Progress() {
  if (!finished_) {
    std::lock_guard<std::mutex> lock(mu_);
    if (live_line_) emit("");  // leave the terminal on a fresh line
  }
}

void Progress::tick(size_t n) {
  std::lock_guard<std::mutex> lock(mu_);
  done_ += n;
  render(false);
}

void Progress::skip(const std::string& reason) {
  std::lock_guard<std::mutex> lock(mu_);
  ++done_;
  ++skips_[reason];
  render(false);
}

void Progress::note(const std::string& what) {
  std::lock_guard<std::mutex> lock(mu_);
  ++notes_[what];
}

size_t Progress::skipped() const {
  std::lock_guard<std::mutex> lock(mu_);
  size_t s = 0;
  for (auto& [k, v] : skips_) s += v;
  return s;
}

void Progress::render(bool force) {
  if (g_level < Level::Normal) return;
  auto now = std::chrono::steady_clock::now();
  double since_last = std::chrono::duration<double>(now - last_).count();
  double elapsed = std::chrono::duration<double>(now - start_).count();
  double fraction = total_ ? double(done_) / double(total_) : 0.0;
  // TTY: redraw at most 10 times a second. Otherwise: a line per 10% and at most one per 5 s,
  // so nightly logs stay readable.
  if (!force) {
    if (tty_ && since_last < 0.1) return;
    if (!tty_ && (fraction - last_fraction_ < 0.1 || since_last < 5.0)) return;
  }
  last_ = now;
  last_fraction_ = fraction;
  std::ostringstream s;
  s << g_tool << ": " << label_ << " " << done_;
  if (total_) s << "/" << total_;
  s << " " << unit_;
  if (total_) s << " (" << int(100.0 * fraction) << "%)";
  if (elapsed > 0.5 && done_ > 0) {
    double rate = done_ / elapsed;
    char buf[32];
    std::snprintf(buf, sizeof buf, ", %.1f/s", rate);
    s << buf;
    if (total_ && done_ < total_) s << ", ETA " << fmt_seconds((total_ - done_) / rate);
  }
  std::lock_guard<std::mutex> lock(g_out_mu);
  if (tty_) {
    std::fprintf(stderr, "\r\033[K%s", s.str().c_str());
    live_line_ = true;
  } else {
    std::fprintf(stderr, "%s\n", s.str().c_str());
  }
  std::fflush(stderr);
}

std::string Progress::finish() {
  std::lock_guard<std::mutex> lock(mu_);
  finished_ = true;
  size_t skipped = 0;
  for (auto& [k, v] : skips_) skipped += v;
  std::ostringstream s;
  s << done_ << " " << unit_;
  if (skipped) {
    s << ", " << skipped << " skipped: ";
    bool first = true;
    for (auto& [reason, count] : skips_) {
      s << (first ? "" : ", ") << reason << " (" << count << ")";
      first = false;
    }
  }
  for (auto it = notes_.begin(); it != notes_.end(); ++it)
    s << (it == notes_.begin() ? "; " : ", ") << it->first << " (" << it->second << ")";
  double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  char buf[48];
  std::snprintf(buf, sizeof buf, " in %.1f s", elapsed);
  std::string summary = label_ + ": " + s.str() + buf;
  if (g_level >= Level::Normal) {
    std::lock_guard<std::mutex> out(g_out_mu);
    if (live_line_) std::fputs("\r\033[K", stderr);
    std::fprintf(stderr, "%s: %s\n", g_tool.c_str(), summary.c_str());
    std::fflush(stderr);
  }
  live_line_ = false;
  return summary;
}

}  // namespace pipescan::log
