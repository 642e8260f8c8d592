#pragma once
// Limits on the structured text documents pipescan parses: YAML (OpenCV FileStorage:
// deployment.yml, calib/stereo.yml, scene files) and JSON (nlohmann::json: gptrain models,
// align.json, sidecars). The size is checked before the bytes are read, the nesting depth by a
// pre-scan before a parser sees the text: OpenCV's YAML parser recurses once per level, and a
// 100 KB file of 50 000 nested '[' overflows the stack. The limits are in docs/layout.md.
#include <cstddef>
#include <string>
#include <string_view>

namespace pipescan::io {

constexpr size_t kMaxYamlBytes = size_t(16) << 20;   // 16 MiB; a calibration is ~2 KB, a scene ~10 KB
constexpr size_t kMaxJsonBytes = size_t(512) << 20;  // 512 MiB; a 50 m gptrain model is ~4 MB
// Levels of nesting (maps, sequences, brackets) a document may have; pipescan's own files
// need fewer than 10.
constexpr int kMaxNestingDepth = 64;

// Throws DataError(path, line, "at most N levels of nesting ...") at the first line whose nesting
// passes `max_depth`. YAML levels are counted from the text, outside quotes and comments: each
// indentation step of the block structure, each further key or `- ` item marker on a line and
// each open '[' or '{' is one (a slight overcount of what the parser builds). JSON levels are the
// open '[' and '{' outside strings.
void check_yaml_nesting(const std::string& path, std::string_view text, int max_depth = kMaxNestingDepth);
void check_json_nesting(const std::string& path, std::string_view text, int max_depth = kMaxNestingDepth);

// The bytes of a YAML or JSON file, refused (DataError naming the file and the limit) when larger
// than kMaxYamlBytes / kMaxJsonBytes; the JSON text has also passed check_json_nesting (YAML's
// depth is checked by open_yaml_text, which also takes text from elsewhere).
std::string read_yaml_text(const std::string& path);
std::string read_json_text(const std::string& path);

}  // namespace pipescan::io
