#pragma once
// OpenCV FileStorage YAML parsed from text already read into memory, with pipescan's checks:
// an empty text and a missing %YAML header (FileStorage would quietly read JSON or XML) are
// refused, and OpenCV's parse errors become "line N: what" instead of its internal text.
#include <opencv2/core.hpp>
#include <string>

namespace pipescan::io {

// The size (io::kMaxYamlBytes) and nesting depth (io::check_yaml_nesting) are checked first.
// `bad` prefixes every message, e.g. "not a valid OpenCV YAML file: ". Throws DataError(path, ...).
cv::FileStorage open_yaml_text(const std::string& path, const std::string& text, const std::string& bad);

// The size and nesting limits of io/text_bounds.hpp; throws DataError(path[, line], ...).
void check_yaml_bounds(const std::string& path, const std::string& text);

// "line 4: Incorrect indentation" from a FileStorage parse exception.
std::string yaml_parse_reason(const cv::Exception& e);

}  // namespace pipescan::io
