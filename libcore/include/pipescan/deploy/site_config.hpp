#pragma once
// pipescan.yml: the per-pipe configuration of unattended runs (docs/layout.md#pipescanyml). A
// utility keeps one at the nightly root and, optionally, one in a deployment folder, which
// overrides the root's for that folder. Each entry names a pipe (deployment.yml's pipe_id) and
// what the pipeline does for its deployments: the RFID model (a gptrain model file, or the
// training runs the pipeline trains it from), the lab model of rfidslam, and options of the
// tools the pipelines run. pipescan-config turns the entry of one deployment into a make
// fragment (deploy/pipescan_config.hpp).
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace pipescan::deploy {

// One tool option: `name` as the tool spells it without "--" ("severe-pct"), `value` its word
// ("" for a switch).
struct ToolOption {
  std::string name, value;
  bool operator==(const ToolOption& o) const { return name == o.name && value == o.value; }
};

struct PipeConfig {
  std::string pipe_id;
  std::string file;                 // the pipescan.yml of the entry (of its model source, of its lab)
  int line = 0;
  std::string model;                // gptrain model file ("": none); paths resolved against the file's folder
  std::vector<std::string> train;   // training run folders the pipeline trains the model from
  std::string model_file;           // where `model` or `train` was set
  int model_line = 0;
  std::string lab;                  // rfidslam's lab model: a gptrain model file or a lab deployment folder
  std::string tag_map;              // rfidslam's --tag-prior (an earlier run's slam_tags.csv)
  std::string lab_file;             // where `lab` was set
  int lab_line = 0;
  // Tool (as the pipelines name it: "defects", "align-scans") -> its options in file order.
  std::map<std::string, std::vector<ToolOption>> options;
};

// Two scans of one pipe that pipescan.yml's `compare` list pairs for pipelines/compare.mk (e.g.
// before and after lining): deployment folders, absolute.
struct ComparePair {
  std::string pre, post;
  int line = 0;
};

struct SiteConfig {
  std::string path;
  std::vector<PipeConfig> pipes;
  std::vector<ComparePair> compare;
  const PipeConfig* find(const std::string& pipe_id) const;
};

// The tools whose options a pipescan.yml may set: those pipelines/deployment.mk and compare.mk run.
const std::vector<std::string>& configurable_tools();

// Parses a pipescan.yml (OpenCV FileStorage YAML, io::open_yaml_text's size and depth bounds).
// Throws DataError(path, line, what) for an unknown key, a missing or repeated pipe_id, a value
// that is not of its key's kind, a path or option value the pipelines cannot carry safely
// (common.mk's rule), an option that takes a path or that the pipeline sets itself.
SiteConfig parse_site_config(const std::string& path, const std::string& text);
SiteConfig read_site_config(const std::string& path);

// The entry for `pipe_id`: the root's, with the folder's entry for the same pipe over it (its
// model source, when it names one, replaces the root's; its options replace the root's option of
// the same tool and name). nullopt when neither has one.
std::optional<PipeConfig> merged_pipe_config(const SiteConfig* root, const SiteConfig* folder,
                                             const std::string& pipe_id);

// "" when `path` holds only characters the pipelines carry (ASCII letters and digits,
// `. _ - + , @ /`, non-ASCII bytes), else those it does not, once each ("space ;").
std::string unsafe_path_chars(const std::string& path);

}  // namespace pipescan::deploy
