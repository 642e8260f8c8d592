#include "pipescan/cli/harness.hpp"

#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <new>
#include <optional>

#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/io/atomic_file.hpp"

namespace po = boost::program_options;

namespace pipescan::cli {

std::string format_option_value(double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

OptionSet& OptionSet::flag(const std::string& name, bool& value, const std::string& help) {
  Entry e;
  e.name = name;
  e.help = help;
  e.default_text = value ? "on" : "off";
  const bool* p = &value;
  e.value = [p]() { return nlohmann::json(*p); };
  desc_.add_options()(name.c_str(), po::bool_switch(&value), help.c_str());
  entries_.push_back(std::move(e));
  return *this;
}

nlohmann::json OptionSet::effective() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& e : entries_) j[e.name] = e.value();
  return j;
}

void OptionSet::check_ranges() const {
  for (const auto& e : entries_)
    if (e.check) e.check();
}

std::string OptionSet::help_text() const {
  std::string out;
  for (const auto& e : entries_) {
    std::string left = "  --" + e.name;
    if (!e.value_name.empty()) left += " " + e.value_name;
    if (left.size() < 28) left.resize(28, ' ');
    else left += "\n" + std::string(28, ' ');
    std::string right = e.help;
    if (!e.value_name.empty()) {
      right += " [default: " + e.default_text + (e.unit.empty() ? "" : " " + e.unit) + "]";
    }
    out += left + right + "\n";
  }
  return out;
}

const std::string& Invocation::arg(const std::string& name) const {
  for (const auto& [n, v] : values_)
    if (n == name && !v.empty()) return v.front();
  throw UsageError("internal: no positional argument '" + name + "'");
}

const std::vector<std::string>& Invocation::args(const std::string& name) const {
  for (const auto& [n, v] : values_)
    if (n == name) return v;
  throw UsageError("internal: no positional argument '" + name + "'");
}

void Invocation::write_sidecar(const std::string& output, const std::vector<std::string>& inputs,
                               const nlohmann::json& extra) const {
  nlohmann::json j;
  j["tool"] = spec_->name;
  j["version"] = version_string();
  j["argv"] = argv_;
  j["options"] = options_->effective();
  j["inputs"] = inputs;
  j["output"] = output;
  for (auto it = extra.begin(); it != extra.end(); ++it) j[it.key()] = it.value();
  io::AtomicFile f(output + ".meta.json", false);
  f.write(j.dump(2) + "\n");
  f.commit();
}

namespace {

std::string usage_line(const ToolSpec& spec) {
  std::string s = "usage: " + spec.name + " [options]";
  for (const auto& p : spec.positionals) s += " <" + p.name + ">" + (p.many ? "..." : "");
  return s;
}

std::string full_help(const ToolSpec& spec, const OptionSet& opts) {
  std::string s = usage_line(spec) + "\n" + spec.summary + "\n";
  if (!spec.details.empty()) s += "\n" + spec.details + "\n";
  if (!spec.positionals.empty()) {
    s += "\narguments:\n";
    for (const auto& p : spec.positionals) {
      std::string left = "  " + p.name + (p.many ? "..." : "");
      if (left.size() < 28) left.resize(28, ' ');
      s += left + p.help + "\n";
    }
  }
  std::string body = opts.help_text();
  if (!body.empty()) s += "\noptions:\n" + body;
  s += "\ncommon:\n"
       "  -h, --help                show this help and exit\n"
       "  --version                 print the version and exit\n"
       "  -q, --quiet               only warnings and errors on stderr\n"
       "  -v, --verbose             more detail on stderr\n"
       "\nexit codes: 0 ok, 1 data or runtime failure, 2 usage error\n";
  return s;
}

std::vector<PathArg> path_args(const ToolSpec& spec,
                               const std::vector<std::pair<std::string, std::vector<std::string>>>& values,
                               const OptionSet& opts) {
  std::vector<PathArg> out;
  for (size_t i = 0; i < spec.positionals.size() && i < values.size(); ++i)
    if (spec.positionals[i].role != PathRole::None)
      for (const std::string& v : values[i].second) out.push_back({spec.positionals[i].name, v, spec.positionals[i].role});
  const nlohmann::json given = opts.effective();
  for (const PathOption& o : spec.path_options) {
    auto it = given.find(o.name);
    if (it == given.end() || !it->is_string()) throw UsageError("internal: no string option --" + o.name);
    const std::string v = it->get<std::string>();
    if (v.empty() || std::find(o.keywords.begin(), o.keywords.end(), v) != o.keywords.end()) continue;
    out.push_back({"--" + o.name, v, o.role});
  }
  return out;
}

}  // namespace

int run(int argc, char** argv, const ToolSpec& spec, const std::function<void(OptionSet&)>& register_options,
        const std::function<int(const Invocation&)>& body) {
  log::set_tool_name(spec.name);
  // OpenCV's own warnings (e.g. imread on a bad file) would interleave with ours; the tools
  // report every such case themselves, naming the file.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_ERROR);
  OptionSet opts;
  Invocation inv;
  inv.spec_ = &spec;
  inv.options_ = &opts;
  for (int i = 0; i < argc; ++i) inv.argv_.push_back(argv[i]);

  try {
    if (register_options) register_options(opts);
    bool help = false, version = false, quiet = false, verbose = false;
    po::options_description common("common");
    common.add_options()("help,h", po::bool_switch(&help), "")("version", po::bool_switch(&version), "")(
        "quiet,q", po::bool_switch(&quiet), "")("verbose,v", po::bool_switch(&verbose), "")(
        "positional__", po::value<std::vector<std::string>>(), "");
    po::options_description all;
    all.add(opts.description()).add(common);
    po::positional_options_description pos;
    pos.add("positional__", -1);

    po::variables_map vm;
    try {
      po::store(po::command_line_parser(argc, argv).options(all).positional(pos).run(), vm);
      po::notify(vm);
    } catch (const po::error& e) {
      throw UsageError(e.what());
    }
    if (help) {
      std::fputs(full_help(spec, opts).c_str(), stdout);
      flush_stdout();
      return kExitOk;
    }
    if (version) {
      std::printf("%s %s\n", spec.name.c_str(), version_string());
      flush_stdout();
      return kExitOk;
    }
    if (quiet && verbose) throw UsageError("-q and -v exclude each other");
    log::set_level(quiet ? log::Level::Quiet : verbose ? log::Level::Verbose : log::Level::Normal);
    opts.check_ranges();

    std::vector<std::string> given;
    if (vm.count("positional__")) given = vm["positional__"].as<std::vector<std::string>>();
    size_t need = spec.positionals.size();
    // One positional may be `many` (usually the last; gptrain's comes before its output): it takes
    // every value the fixed ones leave over.
    size_t many_at = need;
    for (size_t i = 0; i < need; ++i)
      if (spec.positionals[i].many) many_at = i;
    if (given.size() < need) {
      throw UsageError("missing argument <" + spec.positionals[given.size()].name + "> (" +
                       spec.positionals[given.size()].help + ")");
    }
    if (given.size() > need && many_at == need) throw UsageError("unexpected argument '" + given[need] + "'");
    const size_t extra = given.size() - need;
    for (size_t i = 0, g = 0; i < need; ++i) {
      if (i == many_at) {
        inv.values_.push_back({spec.positionals[i].name, {given.begin() + long(g), given.begin() + long(g + 1 + extra)}});
        g += 1 + extra;
      } else {
        inv.values_.push_back({spec.positionals[i].name, {given[g]}});
        ++g;
      }
    }
    check_paths(path_args(spec, inv.values_, opts));
    // Every output is staged and published together once the body succeeded and its stdout
    // reached its destination: a failed run publishes nothing.
    std::optional<io::PublishScope> scope;
    if (spec.publish_at_end) scope.emplace();
    const int code = body(inv);
    flush_stdout();
    if (code == kExitOk && scope) scope->commit();
    return code;
  } catch (const UsageError& e) {
    log::error(e.what());
    std::fprintf(stderr, "%s\n(see %s --help)\n", usage_line(spec).c_str(), spec.name.c_str());
    return kExitUsage;
  } catch (const cv::Exception& e) {
    // OpenCV's what() is multi-line with source locations; the short message is what helps.
    log::error("OpenCV: " + (e.err.empty() ? std::string(e.what()) : e.err));
    return kExitData;
  } catch (const std::bad_alloc&) {
    log::error("out of memory");
    return kExitData;
  } catch (const std::exception& e) {
    log::error(e.what());
    return kExitData;
  } catch (...) {
    log::error("unknown failure");
    return kExitData;
  }
}

}  // namespace pipescan::cli
