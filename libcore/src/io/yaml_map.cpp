#include "pipescan/io/yaml_map.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "pipescan/core/error.hpp"
#include "pipescan/io/csv.hpp"

namespace pipescan::io {

namespace {

std::string num(double v) { return format_double(v); }
std::string sp(const std::string& unit) { return unit.empty() ? "" : " " + unit; }

size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

}  // namespace

std::string yaml_node_kind(const cv::FileNode& n) {
  switch (n.type() & cv::FileNode::TYPE_MASK) {
    case cv::FileNode::INT: return "an integer";
    case cv::FileNode::REAL: return "a real number";
    case cv::FileNode::STR: return "a string '" + n.string() + "'";
    case cv::FileNode::SEQ: return "a sequence";
    case cv::FileNode::MAP: return "a map";
    default: return "nothing";
  }
}

YamlMap::YamlMap(std::string file, cv::FileNode node, std::string path, std::vector<std::string> keys, bool closed,
                 std::shared_ptr<const YamlLines> lines)
    : file_(std::move(file)),
      node_(node),
      path_(std::move(path)),
      keys_(std::move(keys)),
      closed_(closed),
      lines_(std::move(lines)) {
  check_keys();
}

YamlMap YamlMap::closed(std::string file, cv::FileNode node, std::string path, std::initializer_list<const char*> keys,
                        std::shared_ptr<const YamlLines> lines) {
  return YamlMap(std::move(file), node, std::move(path), std::vector<std::string>(keys.begin(), keys.end()), true,
                 std::move(lines));
}

YamlMap YamlMap::open(std::string file, cv::FileNode node, std::string path, std::shared_ptr<const YamlLines> lines) {
  return YamlMap(std::move(file), node, std::move(path), {}, false, std::move(lines));
}

int YamlMap::line(const std::string& k) const { return lines_ ? lines_->line_of(k.empty() ? path_ : key_path(k)) : 0; }

std::vector<std::string> YamlMap::keys() const {
  std::vector<std::string> out;
  if (node_.isMap())
    for (const auto& child : node_) out.push_back(child.name());
  return out;
}

// FileStorage keeps both copies of a repeated key (which one wins would be an accident), and
// a misspelt key is reported before the "missing key" it causes.
void YamlMap::check_keys() const {
  if (!node_.isMap()) return;
  std::set<std::string> seen;
  for (const auto& child : node_) {
    const std::string name = child.name();
    if (!seen.insert(name).second)
      throw DataError(file_, line(name), "key '" + key_path(name) + "' appears more than once");
    if (!closed_ || std::find(keys_.begin(), keys_.end(), name) != keys_.end()) continue;
    std::string best;
    size_t best_d = 1000;
    for (const auto& k : keys_) {
      const size_t d = edit_distance(name, k);
      if (d < best_d) best_d = d, best = k;
    }
    std::string hint;
    if (!best.empty() && best_d <= std::max<size_t>(2, name.size() / 4)) {
      hint = " (did you mean '" + key_path(best) + "'?)";
    } else {
      hint = " (expected one of:";
      for (size_t i = 0; i < keys_.size(); ++i) hint += (i ? ", " : " ") + keys_[i];
      hint += ")";
    }
    throw DataError(file_, line(name), "unknown key '" + key_path(name) + "'" + hint);
  }
}

void YamlMap::known(const std::string& k) const {
  if (closed_ && std::find(keys_.begin(), keys_.end(), k) == keys_.end())
    throw Error("internal: key '" + key_path(k) + "' not declared");
}

void YamlMap::fail(const std::string& k, const std::string& what) const {
  throw DataError(file_, line(k), "key '" + key_path(k) + "': " + what);
}

void YamlMap::fail_here(const std::string& what) const {
  throw DataError(file_, line(""), "key '" + path_ + "': " + what);
}

bool YamlMap::has(const std::string& k) const {
  known(k);
  if (!node_.isMap()) return false;
  cv::FileNode n = node_[k];
  return !n.empty() && !n.isNone();
}

bool YamlMap::is_map(const std::string& k) const { return has(k) && node_[k].isMap(); }

cv::FileNode YamlMap::required(const std::string& k) const {
  if (!has(k)) throw DataError(file_, line(""), "missing key '" + key_path(k) + "'");
  return node_[k];
}

double YamlMap::number(const std::string& k) const {
  cv::FileNode n = required(k);
  if (!n.isInt() && !n.isReal()) fail(k, "expected a number, got " + yaml_node_kind(n));
  const double v = n.real();
  if (!std::isfinite(v)) fail(k, "expected a finite number, got " + num(v));
  return v;
}

int YamlMap::integer(const std::string& k) const {
  cv::FileNode n = required(k);
  if (!n.isInt()) fail(k, "expected an integer, got " + yaml_node_kind(n));
  return int(n);
}

int YamlMap::positive_integer(const std::string& k) const {
  const int v = integer(k);
  if (v <= 0) fail(k, "expected a positive integer, got " + std::to_string(v));
  return v;
}

bool YamlMap::boolean(const std::string& k, bool def) const {
  if (!has(k)) return def;
  cv::FileNode n = node_[k];
  if (n.isInt() && (int(n) == 0 || int(n) == 1)) return int(n) == 1;
  if (n.isString()) {
    const std::string s = n.string();
    if (s == "true") return true;
    if (s == "false") return false;
  }
  fail(k, "expected true, false, 1 or 0, got " + yaml_node_kind(n));
}

std::string YamlMap::string(const std::string& k) const {
  cv::FileNode n = required(k);
  if (!n.isString()) fail(k, "expected a string, got " + yaml_node_kind(n));
  std::string s = n.string();
  if (closed_ && (s.find(" #") != std::string::npos || s.find("\t#") != std::string::npos))
    fail(k, "the value '" + s + "' has a comment in it: quote the string (\"...\") before a comment");
  return s;
}

std::string yaml_free_text(const cv::FileNode& n) {
  std::string s = n.string();
  for (size_t i = 1; i < s.size(); ++i)
    if (s[i] == '#' && (s[i - 1] == ' ' || s[i - 1] == '\t')) {
      s.resize(i);
      break;
    }
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.pop_back();
  return s;
}

std::string YamlMap::text(const std::string& k) const {
  cv::FileNode n = required(k);
  if (!n.isString()) fail(k, "expected text, got " + yaml_node_kind(n));
  return yaml_free_text(n);
}

std::vector<double> YamlMap::numbers(const std::string& k) const {
  std::vector<double> out;
  if (!has(k)) return out;
  cv::FileNode n = node_[k];
  if (!n.isSeq()) fail(k, "expected a sequence of numbers [a, b, ...], got " + yaml_node_kind(n));
  for (const auto& v : n) {
    if (!v.isInt() && !v.isReal()) fail(k, "expected a sequence of numbers, got " + yaml_node_kind(v) + " in it");
    out.push_back(v.real());
  }
  return out;
}

cv::Mat YamlMap::matrix(const std::string& k, const std::string& expected) const {
  cv::FileNode n = required(k);
  if (!n.isMap()) fail(k, "expected " + expected + ", got " + yaml_node_kind(n));
  cv::FileNode rows = n["rows"], cols = n["cols"], dt = n["dt"], data = n["data"];
  if (!rows.isInt() || !cols.isInt() || !dt.isString() || !data.isSeq())
    fail(k, "expected " + expected + " (!!opencv-matrix with rows, cols, dt, data), got a map");
  const std::string type = dt.string();
  if (type != "f" && type != "d") fail(k, "expected a matrix of real numbers (dt: f or d), got dt: " + type);
  const int r = static_cast<int>(rows), c = static_cast<int>(cols);
  if (r <= 0 || c <= 0) fail(k, "expected " + expected + ", got " + std::to_string(r) + "x" + std::to_string(c));
  if (data.size() != static_cast<size_t>(r) * static_cast<size_t>(c))
    fail(k, "matrix is " + std::to_string(r) + "x" + std::to_string(c) + " but has " + std::to_string(data.size()) +
                " values");
  for (const auto& v : data)
    if (!v.isInt() && !v.isReal()) fail(k, "matrix data must be numbers, got " + yaml_node_kind(v));
  cv::Mat m;
  try {
    n >> m;
  } catch (const cv::Exception& e) {
    fail(k, "not a valid matrix: " + e.err);
  }
  cv::Mat out;
  m.convertTo(out, CV_64F);
  return out;
}

YamlMap YamlMap::map(const std::string& k, std::initializer_list<const char*> keys) const {
  cv::FileNode n = has(k) ? node_[k] : cv::FileNode();
  if (!n.empty() && !n.isNone() && !n.isMap()) fail(k, "expected a map (keys below it), got " + yaml_node_kind(n));
  return closed(file_, n, key_path(k), keys, lines_);
}

YamlMap YamlMap::open_map(const std::string& k) const {
  cv::FileNode n = has(k) ? node_[k] : cv::FileNode();
  if (!n.empty() && !n.isNone() && !n.isMap()) fail(k, "expected a map (keys below it), got " + yaml_node_kind(n));
  return open(file_, n, key_path(k), lines_);
}

std::vector<YamlMap> YamlMap::list(const std::string& k, std::initializer_list<const char*> keys) const {
  std::vector<YamlMap> out;
  if (!has(k)) return out;
  cv::FileNode n = node_[k];
  if (!n.isSeq()) fail(k, "expected a sequence of maps (\"- key: value\" items), got " + yaml_node_kind(n));
  for (size_t i = 0; i < n.size(); ++i) {
    cv::FileNode item = n[int(i)];
    const std::string p = key_path(k) + "[" + std::to_string(i) + "]";
    if (!item.isMap())
      throw DataError(file_, lines_ ? lines_->line_of(p) : 0, "key '" + p + "': expected a map, got " + yaml_node_kind(item));
    out.push_back(closed(file_, item, p, keys, lines_));
  }
  return out;
}

void YamlMap::positive(const std::string& k, double v, const std::string& unit) const {
  if (!(v > 0)) fail(k, "expected a value > 0" + sp(unit) + ", got " + num(v));
}

void YamlMap::non_negative(const std::string& k, double v, const std::string& unit) const {
  if (!(v >= 0)) fail(k, "expected a value >= 0" + sp(unit) + ", got " + num(v));
}

void YamlMap::range(const std::string& k, double v, double lo, double hi, const std::string& unit) const {
  if (!(v >= lo && v <= hi))
    fail(k, "expected a value in [" + num(lo) + ", " + num(hi) + "]" + sp(unit) + ", got " + num(v));
}

}  // namespace pipescan::io
