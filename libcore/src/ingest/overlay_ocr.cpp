// The on-screen counter read by tesseract, and the plausibility filter (ingest/overlay_ocr.hpp).
#include "pipescan/core/text.hpp"
#include "pipescan/ingest/overlay_ocr.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <regex>
#include <sstream>

#include "pipescan/core/error.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/image_write.hpp"

namespace pipescan::ingest {
namespace fs = std::filesystem;

cv::Rect parse_overlay_box(const std::string& spec, cv::Size frame, const std::string& option) {
  int v[4];
  char tail = 0;
  if (std::sscanf(spec.c_str(), "%d,%d,%d,%d%c", &v[0], &v[1], &v[2], &v[3], &tail) != 4)
    throw UsageError(option + ": x,y,w,h in pixels (e.g. 0,0,200,33), got '" + spec + "'");
  const cv::Rect box(v[0], v[1], v[2], v[3]);
  if (box.width < 8 || box.height < 8 || (box & cv::Rect(cv::Point(0, 0), frame)) != box)
    throw UsageError(option + ": a box of at least 8x8 pixels inside the " + std::to_string(frame.width) + "x" +
                     std::to_string(frame.height) + " frame, got '" + spec + "'");
  return box;
}

cv::Mat prepare_for_ocr(const cv::Mat& crop) {
  cv::Mat grey, big, bin;
  if (crop.channels() == 3) cv::cvtColor(crop, grey, cv::COLOR_BGR2GRAY);
  else grey = crop;
  cv::resize(grey, big, cv::Size(), 3, 3, cv::INTER_CUBIC);
  // Otsu's threshold, then the text made dark on white whichever way the overlay draws it.
  cv::threshold(big, bin, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
  if (cv::mean(bin)[0] < 128) bin = 255 - bin;
  cv::copyMakeBorder(bin, bin, 12, 12, 12, 12, cv::BORDER_CONSTANT, cv::Scalar(255));
  return bin;
}

namespace {

std::string shell_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

bool on_path(const std::string& prog) {
  const char* path = std::getenv("PATH");
  if (!path) return false;
  std::stringstream ss(path);
  std::string dir;
  std::error_code ec;
  while (std::getline(ss, dir, ':'))
    if (!dir.empty() && fs::exists(fs::path(dir) / prog, ec)) return true;
  return false;
}


}  // namespace

std::vector<std::string> ocr_texts(const std::vector<cv::Mat>& crops, const std::string& work_dir) {
  if (crops.empty()) return {};
  if (!on_path("tesseract"))
    throw Error("reading the video's distance overlay needs tesseract on PATH (apt-get install tesseract-ocr)");
  fs::create_directories(work_dir);
  std::string list;
  for (size_t i = 0; i < crops.size(); ++i) {
    const std::string p = work_dir + "/" + std::to_string(i) + ".png";
    io::write_png(p, prepare_for_ocr(crops[i]), 1, /*sync=*/false);
    list += p + "\n";
  }
  {
    io::AtomicFile f(work_dir + "/list.txt", /*binary=*/true, /*sync=*/false);
    f.write(list);
    f.commit();
  }
  // One process for every crop (tesseract reads a list of images; pages end with a form feed);
  // --psm 7: one line of text; the digits, the point and the unit only.
  const std::string cmd = "tesseract " + shell_quote(work_dir + "/list.txt") +
                          " stdout --psm 7 -c tessedit_char_whitelist=0123456789.,-m 2>" +
                          shell_quote(work_dir + "/stderr.txt");
  std::unique_ptr<FILE, int (*)(FILE*)> p(popen(cmd.c_str(), "r"), pclose);
  if (!p) throw Error("cannot run tesseract");
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p.get())) > 0) out.append(buf, n);
  const int rc = pclose(p.release());
  std::string err;
  {
    std::error_code ec;
    if (fs::exists(work_dir + "/stderr.txt", ec)) {
      FILE* f = std::fopen((work_dir + "/stderr.txt").c_str(), "r");
      if (f) {
        while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) err.append(buf, n);
        std::fclose(f);
      }
    }
    fs::remove_all(work_dir, ec);
  }
  if (rc != 0) throw Error("tesseract failed (exit " + std::to_string(rc) + "): " + trim_space(err));
  std::vector<std::string> texts;
  std::stringstream ss(out);
  std::string page;
  while (std::getline(ss, page, '\f')) texts.push_back(trim_space(page));
  texts.resize(crops.size());  // a last page without its form feed, or none for empty reads
  return texts;
}

bool parse_distance(const std::string& text, double* distance_m) {
  std::string t;
  for (char c : text) {
    switch (c) {
      case 'O': case 'o': t += '0'; break;
      case 'l': case 'I': case '|': t += '1'; break;
      case 'S': t += '5'; break;
      case ',': t += '.'; break;
      default: t += c;
    }
  }
  static const std::regex number(R"((-?\d+(\.\d+)?))");
  std::smatch m;
  if (!std::regex_search(t, m, number)) return false;
  *distance_m = std::stod(m[1].str());
  return std::isfinite(*distance_m);
}

namespace {

bool consistent(const OverlayReading& from, const OverlayReading& to, double v, double tol, bool reverse) {
  const double dd = to.distance_m - from.distance_m, dt = std::abs(to.t_s - from.t_s);
  if (std::abs(dd) > v * dt + tol) return false;
  if (reverse) return true;
  return (to.t_s >= from.t_s ? dd : -dd) >= -tol;  // later readings do not go back
}

}  // namespace

namespace {

// Drops, one at a time and worst first, the readings that depart from the line through their
// nearest kept neighbours by more than the slack plus what an acceleration of kMaxAccelMps2
// allows: a misread digit (3 read as 5) stays within any speed bound but not on the line.
constexpr double kMaxAccelMps2 = 2.0;
void drop_off_line(std::vector<OverlayReading>& r, std::vector<char>& kept, double tol) {
  for (;;) {
    double worst = 1.0;
    long worst_i = -1;
    long prev = -1;
    for (long i = 0; i < long(r.size()); ++i) {
      if (!kept[size_t(i)]) continue;
      long next = i + 1;
      while (next < long(r.size()) && !kept[size_t(next)]) ++next;
      if (prev >= 0 && next < long(r.size())) {
        const OverlayReading &p = r[size_t(prev)], &n = r[size_t(next)], &x = r[size_t(i)];
        const double span = n.t_s - p.t_s, a = span > 0 ? (x.t_s - p.t_s) / span : 0.5;
        const double line = p.distance_m + a * (n.distance_m - p.distance_m);
        const double allowed = tol + 0.5 * kMaxAccelMps2 * (x.t_s - p.t_s) * (n.t_s - x.t_s);
        const double ratio = std::abs(x.distance_m - line) / allowed;
        if (ratio > worst) worst = ratio, worst_i = i;
      }
      prev = i;
    }
    if (worst_i < 0) return;
    kept[size_t(worst_i)] = 0;
  }
}

}  // namespace

void filter_plausible(std::vector<OverlayReading>& r, double v, double tol, bool reverse) {
  for (auto& x : r) x.accepted = false;
  std::vector<char> kept(r.size());
  for (size_t i = 0; i < r.size(); ++i) kept[i] = r[i].parsed;
  drop_off_line(r, kept, tol);
  // The seed: the kept reading the most others are consistent with (a bad read agrees with few).
  long seed = -1, best = -1;
  for (size_t i = 0; i < r.size(); ++i) {
    if (!kept[i]) continue;
    long support = 0;
    for (size_t j = 0; j < r.size(); ++j)
      if (j != i && kept[j] && consistent(r[i], r[j], v, tol, reverse)) ++support;
    if (support > best) best = support, seed = long(i);
  }
  if (seed < 0) return;
  r[size_t(seed)].accepted = true;
  for (int dir : {1, -1}) {
    long last = seed;
    for (long i = seed + dir; i >= 0 && i < long(r.size()); i += dir) {
      if (!kept[size_t(i)] || !consistent(r[size_t(last)], r[size_t(i)], v, tol, reverse)) continue;
      r[size_t(i)].accepted = true;
      last = i;
    }
  }
}

}  // namespace pipescan::ingest
