#pragma once
// One map of an OpenCV FileStorage YAML document, read key by key with the file and the key
// path in every message ("key 'pipe.ovality.axis_deg': expected a value in [0, 360] deg, got
// 400"), and the key's line when the map was made with the text's YamlLines. The one reader
// behind deployment.yml, calib/stereo.yml, scene files, pipescan.yml and ingest's topic maps.
#include <opencv2/core.hpp>

#include <initializer_list>
#include <memory>
#include <string>
#include <vector>

#include "pipescan/io/yaml_lines.hpp"

namespace pipescan::io {

// "an integer", "a string 'abc'", "a map", ... for messages.
std::string yaml_node_kind(const cv::FileNode& n);

class YamlMap {
 public:
  // A closed map declares its keys: an undeclared key in the file is refused (with the nearest
  // declared one as a suggestion), and asking for an undeclared key is an internal error.
  static YamlMap closed(std::string file, cv::FileNode node, std::string path,
                        std::initializer_list<const char*> keys, std::shared_ptr<const YamlLines> lines = nullptr);
  // An open map takes any key (deployment.yml: the contract may grow optional keys).
  static YamlMap open(std::string file, cv::FileNode node, std::string path = "",
                      std::shared_ptr<const YamlLines> lines = nullptr);

  const std::string& file() const { return file_; }
  // The key's full path for messages ("pipe.ovality" + "major_mm").
  std::string key_path(const std::string& k) const { return path_.empty() ? k : path_ + "." + k; }
  [[noreturn]] void fail(const std::string& k, const std::string& what) const;
  [[noreturn]] void fail_here(const std::string& what) const;
  // The key's line in the text (0 without YamlLines or when it cannot be found).
  int line(const std::string& k) const;
  // The keys present, in the file's order.
  std::vector<std::string> keys() const;

  // A key with no value counts as absent.
  bool has(const std::string& k) const;
  bool is_map(const std::string& k) const;
  cv::FileNode required(const std::string& k) const;

  // Finite numbers only: inf and nan are refused with the value.
  double number(const std::string& k) const;
  double number(const std::string& k, double def) const { return has(k) ? number(k) : def; }
  int integer(const std::string& k) const;
  int integer(const std::string& k, int def) const { return has(k) ? integer(k) : def; }
  int positive_integer(const std::string& k) const;
  bool boolean(const std::string& k, bool def) const;
  // In a closed map, a string with " #" in it is refused: OpenCV keeps an end-of-line comment
  // after an unquoted string as part of the value (and cannot say whether it was quoted).
  // Open maps hold free text (deployment.yml's liner), written quoted by pipescan.
  std::string string(const std::string& k) const;
  std::string string(const std::string& k, const std::string& def) const { return has(k) ? string(k) : def; }
  // A sequence of numbers; absent = empty.
  std::vector<double> numbers(const std::string& k) const;
  // A single-channel !!opencv-matrix as CV_64F, its structure checked first (cv::read asserts
  // or reads garbage on a malformed node). `expected` names the shape for messages.
  cv::Mat matrix(const std::string& k, const std::string& expected) const;

  // A string as free text: an end-of-line comment OpenCV kept after an unquoted value ("a.json
  // # the model") cut off, as YAML reads it (a '#' after white space starts a comment).
  std::string text(const std::string& k) const;

  // A nested closed map (absent = an empty map) and a sequence of closed maps ("- key: value").
  YamlMap map(const std::string& k, std::initializer_list<const char*> keys) const;
  std::vector<YamlMap> list(const std::string& k, std::initializer_list<const char*> keys) const;
  // A nested open map (any key; absent = an empty map).
  YamlMap open_map(const std::string& k) const;

  // Range checks, with the key's unit for the message.
  void positive(const std::string& k, double v, const std::string& unit = "") const;
  void non_negative(const std::string& k, double v, const std::string& unit = "") const;
  void range(const std::string& k, double v, double lo, double hi, const std::string& unit = "") const;

  const cv::FileNode& node() const { return node_; }

 private:
  YamlMap(std::string file, cv::FileNode node, std::string path, std::vector<std::string> keys, bool closed,
          std::shared_ptr<const YamlLines> lines);
  void check_keys() const;
  void known(const std::string& k) const;

  std::string file_;
  cv::FileNode node_;
  std::string path_;
  std::vector<std::string> keys_;
  bool closed_ = false;
  std::shared_ptr<const YamlLines> lines_;
};

// The comment-free text of a string node (YamlMap::text's rule).
std::string yaml_free_text(const cv::FileNode& n);

}  // namespace pipescan::io
