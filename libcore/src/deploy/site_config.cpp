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
#include "pipescan/io/yaml_map.hpp"
#include "pipescan/io/yaml_text.hpp"

namespace pipescan::deploy {

namespace fs = std::filesystem;

namespace {

// Options whose value is a path, or a file the pipeline itself names: a path reaches the
// pipeline only through model/train/lab/tag_map, which it checks and depends on.
const std::set<std::string>& refused_options() {
  static const std::set<std::string> k = {"help", "version", "poses", "poses-a", "poses-b", "derived-a",
                                          "derived-b", "tag-map", "tag-prior", "encoder-out", "holdout", "plot",
                                          "handover-model", "matches", "circles", "pf", "slam", "file", "points",
                                          "images"};
  return k;
}

using io::YamlMap;

// A path value, made absolute against the pipescan.yml's folder, refused when the pipelines
// cannot carry it. `m` and `key` name it in messages; `n` is the value (a list's item for train).
std::string path_value(const YamlMap& m, const std::string& key, const cv::FileNode& n) {
  if (!n.isString() || io::yaml_free_text(n).empty())
    m.fail(key, "expected a path (text), got " + io::yaml_node_kind(n));
  fs::path p(io::yaml_free_text(n));
  if (p.is_relative()) p = fs::absolute(fs::path(m.file()).parent_path() / p);
  std::string s = p.lexically_normal().string();
  if (s.size() > 1 && s.back() == '/') s.pop_back();
  const std::string bad = unsafe_path_chars(s);
  if (!bad.empty())
    m.fail(key, "'" + s + "': the pipeline cannot carry this path safely (" + bad +
                    "): a path may hold only letters, digits, . _ - + , @ / and non-ASCII characters "
                    "(docs/pipeline.md, section Paths)");
  return s;
}

std::string path_value(const YamlMap& m, const std::string& key) { return path_value(m, key, m.required(key)); }

// An option's value as one word of the tool's command line.
std::string option_value(const YamlMap& m, const std::string& key) {
  const cv::FileNode n = m.node()[key];
  if (n.isInt()) return std::to_string(int(n));
  if (n.isReal()) {
    const double v = double(n);
    if (!std::isfinite(v)) m.fail(key, "expected a finite number");
    return io::format_double(v);
  }
  if (n.isString()) {
    const std::string s = io::yaml_free_text(n);
    if (s == "true") return "";
    const bool word = !s.empty() && s[0] != '-' && std::all_of(s.begin(), s.end(), [](unsigned char c) {
      return std::isalnum(c) || c == '.' || c == '_' || c == '-' || c == '+';
    });
    if (!word)
      m.fail(key, "expected a number, a word of letters, digits and . _ - + (not starting with -), true or false, got '" +
                      s + "'");
    return s;
  }
  m.fail(key, "expected a number, a word, true or false, got " + io::yaml_node_kind(n));
}

std::vector<ToolOption> tool_options(const YamlMap& opts, const std::string& tool) {
  if (!opts.is_map(tool)) opts.fail(tool, "expected a map of option: value, got " + io::yaml_node_kind(opts.node()[tool]));
  const YamlMap m = opts.open_map(tool);
  std::vector<ToolOption> out;
  for (const std::string& key : m.keys()) {
    std::string name = key;
    std::replace(name.begin(), name.end(), '_', '-');
    const bool ok = !name.empty() && std::islower(static_cast<unsigned char>(name[0])) &&
                    std::all_of(name.begin(), name.end(), [](unsigned char c) { return std::islower(c) || std::isdigit(c) || c == '-'; });
    if (!ok) m.fail(key, "expected an option name of lower-case letters, digits, _ and -");
    if (refused_options().count(name))
      m.fail(key, "--" + name +
                      " takes a path or is set by the pipeline itself; paths come only through model, train, lab and "
                      "tag_map");
    out.push_back({name, option_value(m, key)});
  }
  return out;
}

void read_model(const YamlMap& e, PipeConfig& c) {
  if (e.has("model")) c.model = path_value(e, "model");
  if (e.has("train")) {
    const cv::FileNode train = e.required("train");
    if (train.isSeq()) {
      for (const cv::FileNode& r : train) c.train.push_back(path_value(e, "train", r));
      if (c.train.empty()) e.fail("train", "at least one training run folder");
    } else {
      c.train.push_back(path_value(e, "train"));
    }
  }
  if (!c.model.empty() && !c.train.empty())
    e.fail("train", "either model (a gptrain model file) or train (the runs to train it from), not both");
  if (!c.model.empty() || !c.train.empty()) {
    c.model_file = e.file();
    c.model_line = e.line(c.model.empty() ? "train" : "model");
  }
  if (e.has("lab")) {
    c.lab = path_value(e, "lab");
    c.lab_file = e.file();
    c.lab_line = e.line("lab");
  }
  if (e.has("tag_map")) c.tag_map = path_value(e, "tag_map");
  if (!c.tag_map.empty() && c.lab.empty()) e.fail("tag_map", "tag_map is rfidslam's tag prior: it needs lab");
}

PipeConfig parse_entry(const YamlMap& e) {
  PipeConfig c;
  c.file = e.file();
  c.line = e.line("");
  if (!e.has("pipe_id")) e.fail_here("every entry names its pipe (pipe_id, as in deployment.yml)");
  const cv::FileNode id = e.required("pipe_id");
  if (!id.isString() || io::yaml_free_text(id).empty())
    e.fail("pipe_id", "expected text (quote a numeric id: \"1187\"), got " + io::yaml_node_kind(id));
  c.pipe_id = e.text("pipe_id");
  read_model(e, c);
  if (e.has("options") && !e.is_map("options"))
    e.fail("options", "expected a map of tool: { option: value }, got " + io::yaml_node_kind(e.required("options")));
  const YamlMap opts = e.open_map("options");
  for (const std::string& key : opts.keys()) {
    std::string tool = key;
    std::replace(tool.begin(), tool.end(), '_', '-');
    const auto& tools = configurable_tools();
    if (std::find(tools.begin(), tools.end(), tool) == tools.end()) {
      std::string list;
      for (const std::string& t : tools) list += (list.empty() ? "" : ", ") + t;
      opts.fail(key, "a tool the pipelines run (" + list + "), got '" + key + "'");
    }
    c.options[tool] = tool_options(opts, key);
  }
  return c;
}

// `compare:` - a list of { pre: <folder>, post: <folder> }, paths as the entries' (relative to
// the file's folder, the pipelines' safe characters).
std::vector<ComparePair> parse_compare(const YamlMap& root) {
  std::vector<ComparePair> out;
  for (const YamlMap& item : root.list("compare", {"pre", "post"})) {
    if (!item.has("pre") || !item.has("post")) item.fail_here("every item names pre and post");
    ComparePair c{path_value(item, "pre"), path_value(item, "post"), item.line("")};
    if (c.pre == c.post) item.fail("post", "pre and post are the same folder '" + c.pre + "'");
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
  const YamlMap root = YamlMap::closed(path, fs.root(), "", {"pipes", "compare"}, std::make_shared<io::YamlLines>(text));
  SiteConfig cfg;
  cfg.path = path;
  if (!root.has("pipes") || !root.required("pipes").isSeq() || root.required("pipes").empty())
    root.fail("pipes", "expected a list of entries (- pipe_id: ...), got " + io::yaml_node_kind(root.node()["pipes"]));
  for (const YamlMap& e : root.list("pipes", {"pipe_id", "model", "train", "lab", "tag_map", "options"})) {
    PipeConfig c = parse_entry(e);
    if (const PipeConfig* before = cfg.find(c.pipe_id))
      e.fail("pipe_id", "'" + c.pipe_id + "' once per file, got it again (first at line " + std::to_string(before->line) +
                            ")");
    cfg.pipes.push_back(std::move(c));
  }
  cfg.compare = parse_compare(root);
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
