#pragma once
// The one CLI harness every tool uses (Boost.ProgramOptions underneath):
//   --help (every option with unit and default), --version, -q/-v, unknown options rejected,
//   exit codes 0 ok, 1 data/runtime failure, 2 usage; every exception becomes one line
//   "<tool>: error: <file>:<line>: <what was expected>".
// Options structs register their own flags:  void register_options(cli::OptionSet& set).
#include <boost/program_options.hpp>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace pipescan::cli {

class OptionSet {
 public:
  // Registers --name bound to `value`; its current value is the default shown in --help.
  // `unit` is printed with the value ("mm", "m/s", "" for none); `help` says what it does.
  template <class T>
  OptionSet& add(const std::string& name, T& value, const std::string& unit, const std::string& help);
  // Same, with an inclusive range checked after parsing (usage error, exit 2, when outside).
  template <class T>
  OptionSet& add(const std::string& name, T& value, const std::string& unit, const std::string& help,
                 T lo, T hi);
  // A switch: present -> true.
  OptionSet& flag(const std::string& name, bool& value, const std::string& help);

  boost::program_options::options_description& description() { return desc_; }
  nlohmann::json effective() const;  // {"name": value, ...} after parsing
  void check_ranges() const;         // throws UsageError
  std::string help_text() const;

 private:
  struct Entry {
    std::string name, unit, help, default_text, value_name;
    std::function<nlohmann::json()> value;
    std::function<void()> check;
  };
  template <class T>
  static std::string text_of(const T& v);
  boost::program_options::options_description desc_{"options"};
  std::vector<Entry> entries_;
};

// What a path argument is. Before the tool runs, the harness refuses (usage error) an output
// that exists as something a file cannot replace (a folder, FIFO, device or symbolic link), an
// output folder that is not a folder, and any output that would write over an input: a
// deployment's raw data above all. Paths are compared after resolving `..` and symbolic links.
enum class PathRole {
  None,          // not a path (or not checked)
  Input,         // a file or folder the tool reads: no output may be it or lie inside it; a
                 // folder holding deployment.yml (a model given as a deployment) is a Deployment
  Deployment,    // a deployment folder: no output may be or lie inside its input parts
                 // (deployment_input_parts(): deployment.yml, calib/, frames/, ...)
  DerivedInput,  // a folder of derived files the tool reads (rings/, derived/): outputs may be
                 // written inside it, not over it
  Output,        // a file the tool writes (its sidecar and siblings beside it)
  OutputDir,     // a folder the tool writes into
};

// The names, relative to a deployment folder, that no tool writes: docs/layout.md's input files
// and folders.
const std::vector<std::string>& deployment_input_parts();

struct Positional {
  std::string name;   // "deployment"
  std::string help;   // "deployment folder (input)"
  PathRole role = PathRole::None;
  bool many = false;  // one positional (usually the last) may take one or more values
};

// An option whose value is a path (empty, or one of `keywords` such as "auto", "none", "-": no path).
struct PathOption {
  std::string name;  // without the leading --
  PathRole role = PathRole::None;
  std::vector<std::string> keywords = {};
};

struct ToolSpec {
  std::string name;                    // executable name
  std::string summary;                 // one line: what it does
  std::vector<Positional> positionals; // inputs first, outputs last
  std::string details;                 // optional paragraph for --help
  std::vector<PathOption> path_options = {};
  // Outputs are published together when the body returns 0 (io::PublishScope): a failed run
  // publishes nothing and leaves the previous outputs. False for a tool that assembles and
  // renames a whole folder itself (pipesim).
  bool publish_at_end = true;
};

// One path argument of a run, as given.
struct PathArg {
  std::string name;  // "deployment", "--circles"
  std::string value;
  PathRole role = PathRole::None;
};
// The checks described at PathRole; throws UsageError naming the output and the input.
void check_paths(const std::vector<PathArg>& args);

// Flushes stdout; throws DataError when anything written to it was lost (a full disk, /dev/full,
// a closed pipe), so a tool whose data went nowhere does not exit 0.
void flush_stdout();

// What a tool's body receives after parsing.
class Invocation {
 public:
  const std::string& arg(const std::string& name) const;            // a single positional
  const std::vector<std::string>& args(const std::string& name) const;  // a `many` positional
  const std::vector<std::string>& argv() const { return argv_; }
  const ToolSpec& spec() const { return *spec_; }
  nlohmann::json options_json() const { return options_->effective(); }

  // Writes "<output>.meta.json" (atomically): tool, version, argv, effective options,
  // inputs and outputs, so every result says how it was made.
  void write_sidecar(const std::string& output, const std::vector<std::string>& inputs,
                     const nlohmann::json& extra = nlohmann::json::object()) const;

 private:
  friend int run(int, char**, const ToolSpec&, const std::function<void(OptionSet&)>&,
                 const std::function<int(const Invocation&)>&);
  const ToolSpec* spec_ = nullptr;
  const OptionSet* options_ = nullptr;
  std::vector<std::string> argv_;
  std::vector<std::pair<std::string, std::vector<std::string>>> values_;
};

// The common main: parse, run `body`, map exceptions to exit codes. Use from tools/<name>/main.cpp.
int run(int argc, char** argv, const ToolSpec& spec, const std::function<void(OptionSet&)>& register_options,
        const std::function<int(const Invocation&)>& body);

// Exit codes.
constexpr int kExitOk = 0, kExitData = 1, kExitUsage = 2;

}  // namespace pipescan::cli

#include "pipescan/cli/harness_impl.hpp"
