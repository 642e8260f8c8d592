// pipescan-config's tool side (deploy/pipescan_config.hpp): the entry of a deployment's pipe,
// what it names checked, then the make fragment and the per-tool stamps.
#include "pipescan/deploy/pipescan_config.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/atomic_file.hpp"

namespace pipescan::deploy {

namespace fs = std::filesystem;

namespace {

bool same_folder(const std::string& a, const std::string& b) {
  std::error_code ea, eb;
  const fs::path ca = fs::canonical(a, ea), cb = fs::canonical(b, eb);
  return !ea && !eb && ca == cb;
}

// Stage 1: the entry of the deployment's pipe, from the root's file and the folder's.
struct Lookup {
  std::string pipe_id;
  std::optional<PipeConfig> entry;
  std::vector<std::string> inputs;
};
Lookup find_entry(const std::string& deployment, const std::string& site_yml) {
  Lookup l;
  const Deployment d = Deployment::open(deployment);
  l.pipe_id = d.meta().pipe_id;
  std::optional<SiteConfig> root, folder;
  if (!site_yml.empty()) {
    if (!fs::is_regular_file(site_yml)) throw DataError(site_yml, "no such pipescan.yml (a file)");
    root = read_site_config(site_yml);
    l.inputs.push_back(site_yml);
  }
  const std::string own = (fs::path(deployment) / "pipescan.yml").string();
  if (fs::is_regular_file(own) && !(root && same_folder(own, site_yml))) {
    folder = read_site_config(own);
    l.inputs.push_back(own);
  }
  l.entry = merged_pipe_config(root ? &*root : nullptr, folder ? &*folder : nullptr, l.pipe_id);
  return l;
}

// Stage 2: what the entry names exists and fits the pipe; a training run is not localised by
// the model trained on it. Returns the note when the entry gives no model for this deployment.
std::string check_entry(PipeConfig& c, const std::string& deployment) {
  if (!c.model.empty() && !fs::is_regular_file(c.model))
    throw DataError(c.model_file, c.model_line,
                    "model: " + c.model + ": no such file (the RFID measurement model of pipe_id '" + c.pipe_id +
                        "': a gptrain model file); the pipeline does not fall back to the encoder");
  for (const std::string& run : c.train) {
    const std::string yml = (fs::path(run) / "deployment.yml").string();
    if (!fs::is_regular_file(yml))
      throw DataError(c.model_file, c.model_line, "train: " + run + ": not a deployment folder (no deployment.yml)");
    const std::string pipe = Deployment::open(run).meta().pipe_id;
    if (pipe != c.pipe_id)
      throw DataError(c.model_file, c.model_line,
                      "train: " + run + ": a training run of pipe_id '" + c.pipe_id + "', got one of '" + pipe + "'");
  }
  if (!c.lab.empty() && !fs::exists(c.lab))
    throw DataError(c.lab_file, c.lab_line, "lab: " + c.lab + ": no such file or folder (rfidslam's lab model)");
  if (!c.tag_map.empty() && !fs::is_regular_file(c.tag_map))
    throw DataError(c.lab_file, c.lab_line, "tag_map: " + c.tag_map + ": no such file (rfidslam's tag prior)");
  for (const std::string& run : c.train)
    if (same_folder(run, deployment)) {
      c.train.clear();
      return "this deployment is a training run of the entry's model: not localised by it";
    }
  return "";
}

std::string flags_of(const std::vector<ToolOption>& opts) {
  std::string s;
  for (const ToolOption& o : opts) {
    if (o.value == "false") continue;  // a switch turned off (e.g. over the root's)
    s += (s.empty() ? "--" : " --") + o.name + (o.value.empty() ? "" : " " + o.value);
  }
  return s;
}

// The pipe id in a comment: make reads no more than the line, so only printable ASCII is kept.
std::string comment_text(const std::string& s) {
  std::string out;
  for (unsigned char c : s) out += (c >= 0x20 && c < 0x7f) ? char(c) : '?';
  return out;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : " ") + x;
  return s;
}

// Stage 3: the fragment's text and the stamps. Every value is a checked path or a checked word
// (site_config.cpp), so nothing in it expands or ends a make assignment.
void render(ConfigFragment& f) {
  std::string& mk = f.mk;
  mk = "# pipescan-config: the pipescan.yml entry of this deployment's pipe as make variables\n"
       "# (docs/layout.md, section pipescan.yml). Generated: edit pipescan.yml, not this file.\n";
  mk += "# pipe_id: " + comment_text(f.pipe_id) + "\n";
  for (const std::string& in : f.inputs) mk += "# read: " + in + "\n";
  const PipeConfig* c = f.entry ? &*f.entry : nullptr;
  if (!c) mk += "# no entry for this pipe_id: the pipeline runs as without pipescan.yml\n";
  if (c) mk += "# entry: " + c->file + ":" + std::to_string(c->line) + "\n";
  if (!f.note.empty()) mk += "# " + f.note + "\n";
  mk += "CFG_ENTRY := " + std::string(c ? "1" : "") + "\n";
  mk += "CFG_MODEL := " + (c ? c->model : "") + "\n";
  mk += "CFG_TRAIN := " + (c ? join(c->train) : "") + "\n";
  mk += "CFG_MODEL_WHERE := " + (c && c->model_line ? c->model_file + " line " + std::to_string(c->model_line) : "") + "\n";
  mk += "CFG_LAB := " + (c ? c->lab : "") + "\n";
  mk += "CFG_TAG_MAP := " + (c ? c->tag_map : "") + "\n";
  for (const std::string& tool : configurable_tools()) {
    std::string flags;
    if (c) {
      const auto it = c->options.find(tool);
      if (it != c->options.end()) flags = flags_of(it->second);
    }
    mk += flags_variable(tool) + " := " + flags + "\n";
    std::string stamp = "flags " + flags + "\n";
    if (tool == "pflocalise" && c) stamp += "model " + c->model + "\n";
    if (tool == "gptrain" && c) stamp += "train " + join(c->train) + "\n";
    if (tool == "rfidslam" && c) stamp += "lab " + c->lab + "\ntag_map " + c->tag_map + "\n";
    f.stamps[tool] = stamp;
  }
}

bool same_bytes(const std::string& path, const std::string& text) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  const std::string have((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return have == text;
}

void write_text(const std::string& path, const std::string& text) {
  io::ensure_parent_dir(path);
  io::AtomicFile out(path, true);
  out.write(text);
  out.commit();
}

}  // namespace

std::string flags_variable(const std::string& tool) {
  std::string v = "CFG_";
  for (char c : tool) v += c == '-' ? '_' : char(std::toupper(static_cast<unsigned char>(c)));
  return v + "_FLAGS";
}

ConfigFragment config_fragment(const std::string& deployment, const std::string& site_yml) {
  Lookup l = find_entry(deployment, site_yml);
  ConfigFragment f;
  f.pipe_id = l.pipe_id;
  f.inputs = l.inputs;
  f.entry = std::move(l.entry);
  if (f.entry) f.note = check_entry(*f.entry, deployment);
  render(f);
  return f;
}

ConfigFragment run_pipescan_config(const std::string& deployment, const std::string& fragment_out,
                                   const std::string& site_yml) {
  ConfigFragment f = config_fragment(deployment, site_yml);
  // A stamp is rewritten only when its bytes change: its time is when the tool's configuration
  // last changed, which is what the tool's step depends on. The fragment (make's target) last.
  const fs::path dir = fs::path(fragment_out).parent_path() / "config";
  for (const auto& [tool, text] : f.stamps) {
    const std::string path = (dir / (tool + ".flags")).string();
    if (!same_bytes(path, text)) write_text(path, text);
  }
  write_text(fragment_out, f.mk);
  if (!f.entry)
    log::info("pipe_id '" + f.pipe_id + "' has no entry in " + (f.inputs.empty() ? std::string("(no pipescan.yml)") : join(f.inputs)));
  else
    log::info("pipe_id '" + f.pipe_id + "': entry " + f.entry->file + ":" + std::to_string(f.entry->line) +
              (f.entry->model.empty() ? "" : ", model " + f.entry->model) +
              (f.entry->train.empty() ? "" : ", trained from " + join(f.entry->train)) +
              (f.entry->lab.empty() ? "" : ", lab " + f.entry->lab) + (f.note.empty() ? "" : "; " + f.note));
  return f;
}

}  // namespace pipescan::deploy
