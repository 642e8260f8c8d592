#pragma once
// Whole-file reads for small text inputs (YAML, JSON, HTML parts) with the project's error
// messages: a missing, unreadable or directory path is a DataError naming it and saying why
// (errno text), never a parser's internal message about empty input.
#include <cstddef>
#include <string>

namespace pipescan::io {

// The bytes of `path`. Throws DataError(path, "cannot open: <reason>") or "cannot read: <reason>".
std::string read_file(const std::string& path);
// As read_file, refusing (before reading them, or as soon as a pipe or device passes it) more
// than `max_bytes`: DataError(path, "a file of at most <max_bytes> bytes (<what>), got ...").
std::string read_file(const std::string& path, size_t max_bytes, const std::string& what);

}  // namespace pipescan::io
