#include "pipescan/io/text_bounds.hpp"

#include <vector>

#include "pipescan/core/error.hpp"
#include "pipescan/io/read_file.hpp"

namespace pipescan::io {

namespace {

[[noreturn]] void too_deep(const std::string& path, long line, int max_depth, const char* kinds) {
  throw DataError(path, line,
                  "at most " + std::to_string(max_depth) + " levels of nesting (" + kinds +
                      "), got deeper: not a document pipescan reads (its own files need fewer than 10)");
}

// One line of YAML: where each node starts (block levels) and the brackets outside quoted
// text and comments. `flow` carries open brackets over to the next line.
class YamlNesting {
 public:
  YamlNesting(const std::string& path, int max_depth) : path_(path), max_(max_depth) {}

  void line(std::string_view l, long line_no) {
    line_ = line_no;
    size_t p = l.find_first_not_of(' ');
    if (p == std::string_view::npos || l[p] == '#' || l[p] == '\r') return;
    if (flow_ == 0) {
      if (p == 0 && l[0] == '%') return;                                   // a directive (%YAML:1.0)
      if (l.compare(p, 3, "---") == 0 || l.compare(p, 3, "...") == 0) return;  // document markers
      while (!levels_.empty() && levels_.back() > p) levels_.pop_back();
      p = block_nodes(l, p);
    }
    brackets(l, p);
  }

 private:
  // A node starting at column p is one level unless it continues the level open at p.
  void node_at(size_t p) {
    if (levels_.empty() || levels_.back() < p) levels_.push_back(p);
    check();
  }
  static bool blank(char c) { return c == ' ' || c == '\t' || c == '\r'; }
  static bool item_marker(std::string_view l, size_t p) { return l[p] == '-' && (p + 1 == l.size() || blank(l[p + 1])); }
  // The line's first node, item markers ("- - x", each opening a sequence inside the item before
  // it), keys and a sequence opening on a key's line ("a: - x"); returns where the bracket scan
  // goes on.
  size_t block_nodes(std::string_view l, size_t p) {
    node_at(p);
    for (;;) {
      if (item_marker(l, p)) {
        p = l.find_first_not_of(" \t\r", p + 1);
        if (p == std::string_view::npos || l[p] == '#') return l.size();
        node_at(p);
        continue;
      }
      if (l[p] == '[' || l[p] == '{') return p;
      size_t colon = p;
      if (l[p] == '"' || l[p] == '\'') {  // a quoted key, or a quoted value alone
        colon = l.find_first_not_of(" \t", quoted_end(l, p) + 1);
        if (colon == std::string_view::npos || l[colon] != ':') return p;
      } else {
        while ((colon = l.find(':', colon)) != std::string_view::npos && colon + 1 < l.size() && !blank(l[colon + 1]))
          ++colon;
        if (colon == std::string_view::npos) return p;
        // A '#' before the colon starts a comment: the colon is inside it.
        for (size_t k = p; k < colon; ++k)
          if (l[k] == '#' && blank(l[k - 1])) return p;
      }
      node_at(p);  // a key: on the key's line ("a: b: c") each one is a map inside the one before
      const size_t v = l.find_first_not_of(" \t\r", colon + 1);
      if (v == std::string_view::npos || l[v] == '#') return l.size();
      p = v;
      if (item_marker(l, p)) node_at(p);
    }
  }
  void brackets(std::string_view l, size_t p) {
    for (size_t k = p; k < l.size(); ++k) {
      const char c = l[k];
      const bool token_start = k == 0 || blank(l[k - 1]) || l[k - 1] == '[' || l[k - 1] == '{' || l[k - 1] == ',' ||
                               l[k - 1] == ':';
      if (c == '#' && (k == 0 || blank(l[k - 1]))) return;
      if ((c == '"' || c == '\'') && token_start) {
        k = quoted_end(l, k);
      } else if (c == '[' || c == '{') {
        ++flow_;
        check();
      } else if ((c == ']' || c == '}') && flow_ > 0) {
        --flow_;
      }
    }
  }
  // Index of the closing quote of the string opening at k (or the end of the line).
  static size_t quoted_end(std::string_view l, size_t k) {
    const char q = l[k];
    for (size_t j = k + 1; j < l.size(); ++j) {
      if (q == '"' && l[j] == '\\') {
        ++j;
      } else if (l[j] == q) {
        if (q == '\'' && j + 1 < l.size() && l[j + 1] == '\'') {
          ++j;  // '' inside single quotes
          continue;
        }
        return j;
      }
    }
    return l.size();
  }
  void check() const {
    if (int(levels_.size()) + flow_ > max_) too_deep(path_, line_, max_, "indentation, keys, '- ' items, '[' and '{'");
  }

  const std::string& path_;
  const int max_;
  std::vector<size_t> levels_;  // columns of the open block nodes
  int flow_ = 0;                // open '[' and '{'
  long line_ = 0;
};

}  // namespace

void check_yaml_nesting(const std::string& path, std::string_view text, int max_depth) {
  YamlNesting scan(path, max_depth);
  long line = 0;
  for (size_t i = 0; i <= text.size();) {
    size_t eol = text.find('\n', i);
    if (eol == std::string_view::npos) eol = text.size();
    scan.line(text.substr(i, eol - i), ++line);
    i = eol + 1;
  }
}

void check_json_nesting(const std::string& path, std::string_view text, int max_depth) {
  int depth = 0;
  long line = 1;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n') ++line;
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > max_depth) too_deep(path, line, max_depth, "'[' and '{'");
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
  }
}

std::string read_yaml_text(const std::string& path) { return read_file(path, kMaxYamlBytes, "a YAML document"); }

std::string read_json_text(const std::string& path) {
  std::string text = read_file(path, kMaxJsonBytes, "a JSON document");
  check_json_nesting(path, text);
  return text;
}

}  // namespace pipescan::io
