#include "pipescan/io/yaml_lines.hpp"

#include <cstdlib>

namespace pipescan::io {

namespace {

// The line without its comment: a '#' outside quotes (YAML wants white space before it; a '#'
// glued to a word is rare in these files and only shortens what is searched).
std::string strip_comment(const std::string& s) {
  char quote = 0;
  std::string out;
  for (char c : s) {
    if (quote) {
      out += c;
      if (c == quote) quote = 0;
      continue;
    }
    if (c == '"' || c == '\'') quote = c;
    if (c == '#') break;
    out += c;
  }
  return out;
}

bool blank(const std::string& s) { return s.find_first_not_of(" \t\r") == std::string::npos; }

}  // namespace

YamlLines::YamlLines(const std::string& text) {
  size_t start = 0;
  while (start <= text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    lines_.push_back(strip_comment(text.substr(start, end - start)));
    start = end + 1;
  }
}

int YamlLines::indent(int line) const {
  const std::string& s = lines_[size_t(line - 1)];
  const size_t at = s.find_first_not_of(' ');
  return at == std::string::npos || blank(s) ? -1 : int(at);
}

// The shallowest `key:` right of the block's column; its block is the lines under it (a list
// may sit at the key's own indent, as YAML allows).
bool YamlLines::find_key(const std::string& key, Block& b) const {
  int best_line = 0, best_at = 1 << 30;
  for (int l = b.from; l < b.to; ++l) {
    const std::string& s = lines_[size_t(l - 1)];
    for (size_t at = s.find(key); at != std::string::npos; at = s.find(key, at + 1)) {
      if (int(at) <= b.column || int(at) >= best_at) continue;
      const bool starts = at == 0 || std::string(" \t{,-").find(s[at - 1]) != std::string::npos;
      size_t after = at + key.size();
      while (after < s.size() && s[after] == ' ') ++after;
      if (starts && after < s.size() && s[after] == ':') best_line = l, best_at = int(at);
    }
  }
  if (best_line == 0) return false;
  int end = best_line + 1;
  for (; end < b.to; ++end) {
    const int in = indent(end);
    if (in < 0) continue;
    if (in < best_at || (in == best_at && lines_[size_t(end - 1)][size_t(in)] != '-')) break;
  }
  b = Block{best_line, end, best_at, best_line};
  return true;
}

// The index-th "- " item of the block, at the shallowest item indent under the block's line.
bool YamlLines::find_item(size_t index, Block& b) const {
  auto item_at = [&](int l) {
    const int in = indent(l);
    if (in < 0 || in < b.column) return -1;
    const std::string& s = lines_[size_t(l - 1)];
    const bool dash = s[size_t(in)] == '-' && (size_t(in) + 1 == s.size() || s[size_t(in) + 1] == ' ');
    return dash ? in : -1;
  };
  const int first = b.line > 0 ? b.line + 1 : b.from;
  int item_indent = 1 << 30;
  for (int l = first; l < b.to; ++l)
    if (const int in = item_at(l); in >= 0 && in < item_indent) item_indent = in;
  size_t seen = 0;
  for (int l = first; l < b.to; ++l) {
    if (item_at(l) != item_indent) continue;
    if (seen++ < index) continue;
    int end = l + 1;
    while (end < b.to && item_at(end) != item_indent && (indent(end) < 0 || indent(end) > item_indent)) ++end;
    b = Block{l, end, item_indent, l};
    return true;
  }
  return false;
}

int YamlLines::line_of(const std::string& key_path) const {
  Block b{1, int(lines_.size()) + 1, -1, 0};
  size_t start = 0;
  while (start <= key_path.size()) {
    size_t dot = key_path.find('.', start);
    if (dot == std::string::npos) dot = key_path.size();
    std::string part = key_path.substr(start, dot - start);
    std::vector<size_t> indices;
    // "name[2]" (and "name[2][0]"): the key, then its items.
    for (size_t open = part.find('['); open != std::string::npos; open = part.find('[')) {
      const size_t close = part.find(']', open);
      if (close == std::string::npos) break;
      indices.push_back(size_t(std::strtoul(part.c_str() + open + 1, nullptr, 10)));
      part = part.substr(0, open) + part.substr(close + 1);
    }
    if (!part.empty() && !find_key(part, b)) return b.line;
    for (size_t i : indices)
      if (!find_item(i, b)) return b.line;
    start = dot + 1;
  }
  return b.line;
}

}  // namespace pipescan::io
