#include "pipescan/io/yaml_text.hpp"

#include <stdexcept>

#include "pipescan/core/error.hpp"
#include "pipescan/io/text_bounds.hpp"

namespace pipescan::io {

std::string yaml_parse_reason(const cv::Exception& e) {
  const std::string& f = e.func;
  if (e.code == cv::Error::StsParseError && !f.empty() && f[0] == '(') {
    size_t close = f.find("): ");
    if (close != std::string::npos) return "line " + f.substr(1, close - 1) + ": " + f.substr(close + 3);
  }
  return e.err.empty() ? std::string("parse error") : e.err;
}

// FileStorage recurses once per nesting level: bound the depth before it parses.
void check_yaml_bounds(const std::string& path, const std::string& text) {
  if (text.size() > kMaxYamlBytes)
    throw DataError(path, "a YAML document of at most " + std::to_string(kMaxYamlBytes) + " bytes, got " +
                              std::to_string(text.size()));
  check_yaml_nesting(path, text);
}

namespace {

// OpenCV's YAML parser loops for ever on a document marker with content after it on its line
// ("--- t: t", then a plain scalar line and a "-"; found by fuzzing): pipescan's files never
// need one, so such a line is refused before parsing (YAML itself allows it).
void check_document_markers(const std::string& path, const std::string& text, const std::string& bad) {
  long line = 1;
  for (size_t at = 0; at < text.size(); ++line) {
    size_t end = text.find('\n', at);
    if (end == std::string::npos) end = text.size();
    const size_t first = text.find_first_not_of(" \t", at);
    if (first < end && text.compare(first, 3, "---") == 0) {
      size_t rest = first + 3;
      while (rest < end && text[rest] == '-') ++rest;
      rest = text.find_first_not_of(" \t\r", rest);
      if (rest < end && text[rest] != '#')
        throw DataError(path, line, bad + "text after the document marker '---': put it on the next line");
    }
    at = end + 1;
  }
}

}  // namespace

cv::FileStorage open_yaml_text(const std::string& path, const std::string& text, const std::string& bad) {
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) throw DataError(path, bad + "empty file");
  const size_t start = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;
  if (text.compare(start, 5, "%YAML") != 0) throw DataError(path, bad + "no %YAML:1.0 header on the first line");
  check_yaml_bounds(path, text);
  check_document_markers(path, text, bad);
  cv::FileStorage storage;
  try {
    storage.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    throw DataError(path, bad + yaml_parse_reason(e));
  } catch (const std::length_error& e) {
    // OpenCV's YAML parser can compute a negative string length on malformed keys (an
    // indented "s:3" followed by a bare ":"): std::string's length_error, not a parse error.
    throw DataError(path, bad + "malformed key or value (OpenCV's parser: " + e.what() + ")");
  }
  if (!storage.isOpened()) throw DataError(path, bad + "FileStorage could not parse it");
  return storage;
}

}  // namespace pipescan::io
