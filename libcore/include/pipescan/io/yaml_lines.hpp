#pragma once
// Where a key is in a YAML text. OpenCV's FileStorage keeps no line numbers, so io::YamlMap's
// messages find a key's line by a scan of the text: a key path ("pipes[1].options.raycast")
// is resolved block by block (a key's block is the lines indented under it, a list item's the
// lines up to the next item), comments skipped; a quoted key is matched with its quotes, as
// FileStorage names it. Flow collections ({ a: 1 }, [a, b]) resolve to the line they are on.
#include <string>
#include <vector>

namespace pipescan::io {

class YamlLines {
 public:
  explicit YamlLines(const std::string& text);

  // The 1-based line of `key_path`, or of its deepest part that was found; 0 when not even the
  // first part is in the text.
  int line_of(const std::string& key_path) const;

 private:
  struct Block {
    int from, to;  // lines [from, to), 1-based
    int column;    // keys of the block start right of this column
    int line;      // the line that opened the block (0 for the document)
  };
  bool find_key(const std::string& key, Block& b) const;
  bool find_item(size_t index, Block& b) const;
  int indent(int line) const;

  std::vector<std::string> lines_;  // comments stripped
};

}  // namespace pipescan::io
