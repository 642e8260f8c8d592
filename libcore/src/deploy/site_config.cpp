#include "pipescan/deploy/site_config.hpp"

#include <opencv2/core.hpp>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>

#include "pipescan/core/error.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/io/text_bounds.hpp"
#include "pipescan/io/yaml_text.hpp"

namespace pipescan::deploy {

namespace fs = std::filesystem;

namespace {

const std::set<std::string>& entry_keys() {
  static const std::set<std::string> k = {"pipe_id", "model", "train", "lab", "tag_map", "options"};
  return k;
}

// Options whose value is a path, or a file the pipeline itself names: a path reaches the
// pipeline only through model/train/lab/tag_map, which it checks and depends on.
const std::set<std::string>& refused_options() {
  static const std::set<std::string> k = {"help", "version", "poses", "poses-a", "poses-b", "derived-a",
                                          "derived-b", "tag-map", "tag-prior", "encoder-out", "holdout", "plot",
                                          "handover-model", "matches", "circles", "pf", "slam", "file", "points",
                                          "images"};
  return k;
}

// Where keys are in the text: FileStorage keeps no line numbers, so messages find them by a scan
// of the lines (comments skipped; a quoted key is found with its quotes, as FileStorage names it).
class LineIndex {
 public:
  explicit LineIndex(const std::string& text) {
    size_t start = 0;
    while (start <= text.size()) {
      size_t end = text.find('\n', start);
      if (end == std::string::npos) end = text.size();
      lines_.push_back(strip_comment(text.substr(start, end - start)));
      start = end + 1;
    }
    // The entries of `pipes`: its first-level "- " items (the least indented after `pipes:`).
    const int pipes = find_key("pipes", 1, int(lines_.size()));
    size_t indent = std::string::npos;
    for (int l = pipes + 1; pipes > 0 && l <= int(lines_.size()); ++l) {
      const std::string& s = lines_[size_t(l - 1)];
      const size_t at = s.find_first_not_of(' ');
      if (at == std::string::npos) continue;
      if (at == 0) break;  // the next top-level key
      if (s[at] != '-') continue;
      if (at < indent) {
        indent = at;
        items_.clear();
      }
      if (at == indent) items_.push_back(l);
    }
    pipes_line_ = pipes > 0 ? pipes : 1;
  }
  int pipes_line() const { return pipes_line_; }
  // First line of entry i, and the line after its last.
  int entry_begin(size_t i) const { return i < items_.size() ? items_[i] : pipes_line_; }
  int entry_end(size_t i) const { return i + 1 < items_.size() ? items_[i + 1] : int(lines_.size()) + 1; }
  // The line of `key` as a key within [from, to), else `from`.
  int find_key(const std::string& key, int from, int to) const {
    for (int l = std::max(1, from); l < to && l <= int(lines_.size()); ++l) {
      const std::string& s = lines_[size_t(l - 1)];
      for (size_t at = s.find(key); at != std::string::npos; at = s.find(key, at + 1)) {
        const bool starts = at == 0 || std::string(" \t{,-").find(s[at - 1]) != std::string::npos;
        size_t after = at + key.size();
        while (after < s.size() && s[after] == ' ') ++after;
        if (starts && after < s.size() && s[after] == ':') return l;
      }
    }
    return from;
  }

 private:
  static std::string strip_comment(const std::string& s) {
    char quote = 0;
    std::string out;
    for (char c : s) {
      if (quote) {
        out += c;
        if (c == quote) quote = 0;
        continue;
      }
      if (c == '"' || c == '\'') quote = c;
      if (c == '#') break;
      out += c;
    }
    return out;
  }
  std::vector<std::string> lines_;
  std::vector<int> items_;
  int pipes_line_ = 1;
};

// A string value without the end-of-line comment OpenCV keeps after an unquoted value ("a.json
// # the model"): a `#` after white space starts a comment, as in YAML.
std::string text_of(const cv::FileNode& n) {
  std::string s = n.string();
  for (size_t i = 1; i < s.size(); ++i)
    if (s[i] == '#' && (s[i - 1] == ' ' || s[i - 1] == '\t')) {
      s.resize(i);
      break;
    }
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.pop_back();
  return s;
}

std::string node_kind(const cv::FileNode& n) {
  if (n.isInt()) return "an integer";
  if (n.isReal()) return "a number";
  if (n.isString()) return "the text '" + text_of(n) + "'";
  if (n.isSeq()) return "a list";
  if (n.isMap()) return "a map";
  return "nothing";
}

struct EntryParser {
  const std::string& path;
  const LineIndex& lines;
  int begin, end;

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw DataError(path, key.empty() ? begin : lines.find_key(key, begin, end), what);
  }
  // A path value, made absolute against the pipescan.yml's folder, refused when the pipelines cannot carry it.
  std::string path_value(const cv::FileNode& n, const std::string& key) const {
    if (!n.isString() || text_of(n).empty())
      fail(key, key + ": expected a path (text), got " + node_kind(n));
    fs::path p(text_of(n));
    if (p.is_relative()) p = fs::absolute(fs::path(path).parent_path() / p);
    std::string s = p.lexically_normal().string();
    if (s.size() > 1 && s.back() == '/') s.pop_back();
    const std::string bad = unsafe_path_chars(s);
    if (!bad.empty())
      fail(key, key + ": '" + s + "': the pipeline cannot carry this path safely (" + bad +
                    "): a path may hold only letters, digits, . _ - + , @ / and non-ASCII characters "
                    "(docs/pipeline.md, section Paths)");
    return s;
  }
  // An option's value as one word of the tool's command line.
  std::string option_value(const cv::FileNode& n, const std::string& key) const {
    if (n.isInt()) return std::to_string(int(n));
    if (n.isReal()) {
      const double v = double(n);
      if (!std::isfinite(v)) fail(key, key + ": expected a finite number");
      return io::format_double(v);
    }
    if (n.isString()) {
      const std::string s = text_of(n);
      if (s == "true") return "";
      const bool word = !s.empty() && s[0] != '-' && std::all_of(s.begin(), s.end(), [](unsigned char c) {
        return std::isalnum(c) || c == '.' || c == '_' || c == '-' || c == '+';
      });
      if (!word)
        fail(key, key + ": expected a number, a word of letters, digits and . _ - + (not starting with -), true or "
                        "false, got '" + s + "'");
      return s;
    }
    fail(key, key + ": expected a number, a word, true or false, got " + node_kind(n));
  }
  std::vector<ToolOption> tool_options(const cv::FileNode& n, const std::string& tool) const {
    if (!n.isMap()) fail(tool, tool + ": expected a map of option: value, got " + node_kind(n));
    std::vector<ToolOption> out;
    for (const std::string& key : n.keys()) {
      std::string name = key;
      std::replace(name.begin(), name.end(), '_', '-');
      const bool ok = !name.empty() && std::islower(static_cast<unsigned char>(name[0])) &&
                      std::all_of(name.begin(), name.end(), [](unsigned char c) { return std::islower(c) || std::isdigit(c) || c == '-'; });
      if (!ok) fail(key, tool + "." + key + ": expected an option name of lower-case letters, digits, _ and -");
      if (refused_options().count(name))
        fail(key, tool + "." + key + ": --" + name +
                      " takes a path or is set by the pipeline itself; paths come only through model, train, lab and "
                      "tag_map");
      std::string value = option_value(n[key], key);
      out.push_back({name, value});
    }
    return out;
  }
  PipeConfig parse(const cv::FileNode& e) const {
    PipeConfig c;
    c.file = path;
    c.line = begin;
    if (!e.isMap()) fail("", "an entry (a map with pipe_id), got " + node_kind(e));
    for (const std::string& key : e.keys())
      if (!entry_keys().count(key))
        fail(key, "a key of an entry (pipe_id, model, train, lab, tag_map, options), got '" + key + "'");
    const cv::FileNode id = e["pipe_id"];
    if (id.empty() || id.isNone()) fail("", "pipe_id: every entry names its pipe (deployment.yml's pipe_id)");
    if (!id.isString() || text_of(id).empty())
      fail("pipe_id", "pipe_id: expected text (quote a numeric id: \"1187\"), got " + node_kind(id));
    c.pipe_id = text_of(id);
    if (!e["model"].empty()) c.model = path_value(e["model"], "model");
    const cv::FileNode train = e["train"];
    if (!train.empty()) {
      if (train.isSeq()) {
        for (const cv::FileNode& r : train) c.train.push_back(path_value(r, "train"));
        if (c.train.empty()) fail("train", "train: at least one training run folder");
      } else {
        c.train.push_back(path_value(train, "train"));
      }
    }
    if (!c.model.empty() && !c.train.empty())
      fail("train", "either model (a gptrain model file) or train (the runs to train it from), not both");
    if (!c.model.empty() || !c.train.empty()) {
      c.model_file = path;
      c.model_line = lines.find_key(c.model.empty() ? "train" : "model", begin, end);
    }
    if (!e["lab"].empty()) {
      c.lab = path_value(e["lab"], "lab");
      c.lab_file = path;
      c.lab_line = lines.find_key("lab", begin, end);
    }
    if (!e["tag_map"].empty()) c.tag_map = path_value(e["tag_map"], "tag_map");
    if (!c.tag_map.empty() && c.lab.empty()) fail("tag_map", "tag_map is rfidslam's tag prior: it needs lab");
    const cv::FileNode opts = e["options"];
    if (!opts.empty()) {
      if (!opts.isMap()) fail("options", "options: expected a map of tool: { option: value }, got " + node_kind(opts));
      for (const std::string& key : opts.keys()) {
        std::string tool = key;
        std::replace(tool.begin(), tool.end(), '_', '-');
        const auto& tools = configurable_tools();
        if (std::find(tools.begin(), tools.end(), tool) == tools.end()) {
          std::string list;
          for (const std::string& t : tools) list += (list.empty() ? "" : ", ") + t;
          fail(key, "options: a tool the pipelines run (" + list + "), got '" + key + "'");
        }
        c.options[tool] = tool_options(opts[key], key);
      }
    }
    return c;
  }
};

// `compare:` - a list of { pre: <folder>, post: <folder> }, paths as the entries' (relative to
// the file's folder, the pipelines' safe characters).
std::vector<ComparePair> parse_compare(const std::string& path, const LineIndex& lines, const cv::FileNode& n) {
  std::vector<ComparePair> out;
  if (n.empty() || n.isNone()) return out;
  const int at = lines.find_key("compare", 1, 1 << 30);
  if (!n.isSeq()) throw DataError(path, at, "compare: a list of pairs (- { pre: <folder>, post: <folder> }), got " + node_kind(n));
  int from = at + 1;
  for (const cv::FileNode& item : n) {
    // The item's line: the next `pre:` (or `post:`) after the previous item's.
    int line = std::min(lines.find_key("pre", from, 1 << 30), lines.find_key("post", from, 1 << 30));
    if (line < from) line = from;
    from = line + 1;
    const EntryParser p{path, lines, line, line + 1};
    if (!item.isMap()) p.fail("", "compare: each item a map { pre: <folder>, post: <folder> }, got " + node_kind(item));
    for (const std::string& key : item.keys())
      if (key != "pre" && key != "post") p.fail(key, "compare: an item's keys are pre and post, got '" + key + "'");
    if (item["pre"].empty() || item["post"].empty()) p.fail("", "compare: every item names pre and post");
    ComparePair c{p.path_value(item["pre"], "pre"), p.path_value(item["post"], "post"), line};
    if (c.pre == c.post) p.fail("post", "compare: pre and post are the same folder '" + c.pre + "'");
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace

const std::vector<std::string>& configurable_tools() {
  static const std::vector<std::string> t = {"checkdeploy", "triangulate", "raycast",   "heatmap",      "defects",
                                             "report",      "gptrain",     "pflocalise", "rfidslam",    "fuseposes",
                                             "align-scans", "compare-report"};
  return t;
}

const PipeConfig* SiteConfig::find(const std::string& pipe_id) const {
  for (const PipeConfig& p : pipes)
    if (p.pipe_id == pipe_id) return &p;
  return nullptr;
}

std::string unsafe_path_chars(const std::string& path) {
  std::string out;
  std::set<unsigned char> seen;
  for (unsigned char c : path) {
    if (c >= 0x80 || std::isalnum(c) || std::string("._-+,@/").find(char(c)) != std::string::npos) continue;
    if (!seen.insert(c).second) continue;
    std::string d = c == ' ' ? "space" : c == '\n' ? "newline" : c == '\t' ? "tab" : std::string(1, char(c));
    if (c < 0x20 || c == 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02x", c);
      d = hex;
    }
    out += (out.empty() ? "" : " ") + d;
  }
  return out;
}

SiteConfig parse_site_config(const std::string& path, const std::string& text) {
  const cv::FileStorage fs = io::open_yaml_text(path, text, "not a valid pipescan.yml (OpenCV YAML): ");
  const LineIndex lines(text);
  SiteConfig cfg;
  cfg.path = path;
  const cv::FileNode root = fs.root();
  for (const std::string& key : root.keys())
    if (key != "pipes" && key != "compare")
      throw DataError(path, lines.find_key(key, 1, 1 << 30), "a top-level key 'pipes' or 'compare', got '" + key + "'");
  const cv::FileNode pipes = root["pipes"];
  if (pipes.empty() || !pipes.isSeq())
    throw DataError(path, lines.pipes_line(), "pipes: a list of entries (- pipe_id: ...), got " + node_kind(pipes));
  size_t i = 0;
  for (const cv::FileNode& e : pipes) {
    const EntryParser p{path, lines, lines.entry_begin(i), lines.entry_end(i)};
    PipeConfig c = p.parse(e);
    if (const PipeConfig* before = cfg.find(c.pipe_id))
      p.fail("pipe_id", "pipe_id '" + c.pipe_id + "' once per file, got it again (first at line " +
                            std::to_string(before->line) + ")");
    cfg.pipes.push_back(std::move(c));
    ++i;
  }
  cfg.compare = parse_compare(path, lines, root["compare"]);
  return cfg;
}

SiteConfig read_site_config(const std::string& path) {
  return parse_site_config(path, io::read_yaml_text(path));
}

std::optional<PipeConfig> merged_pipe_config(const SiteConfig* root, const SiteConfig* folder,
                                             const std::string& pipe_id) {
  const PipeConfig* r = root ? root->find(pipe_id) : nullptr;
  const PipeConfig* f = folder ? folder->find(pipe_id) : nullptr;
  if (!r && !f) return std::nullopt;
  if (!r) return *f;
  if (!f) return *r;
  PipeConfig m = *r;
  m.file = f->file;
  m.line = f->line;
  if (!f->model.empty() || !f->train.empty()) {
    m.model = f->model;
    m.train = f->train;
    m.model_file = f->model_file;
    m.model_line = f->model_line;
  }
  if (!f->lab.empty()) {
    m.lab = f->lab;
    m.tag_map = f->tag_map;
    m.lab_file = f->lab_file;
    m.lab_line = f->lab_line;
  }
  for (const auto& [tool, opts] : f->options) {
    std::vector<ToolOption>& mine = m.options[tool];
    for (const ToolOption& o : opts) {
      auto it = std::find_if(mine.begin(), mine.end(), [&](const ToolOption& x) { return x.name == o.name; });
      if (it != mine.end()) *it = o;
      else mine.push_back(o);
    }
  }
  return m;
}

}  // namespace pipescan::deploy
