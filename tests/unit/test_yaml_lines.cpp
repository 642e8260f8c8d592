// io::YamlLines: a key path's line in the text, and io::YamlMap's messages carrying it.
#include <gtest/gtest.h>

#include <memory>

#include "pipescan/core/error.hpp"
#include "pipescan/io/yaml_lines.hpp"
#include "pipescan/io/yaml_map.hpp"
#include "pipescan/io/yaml_text.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using pipescan::DataError;
using pipescan::io::YamlLines;
using pipescan::io::YamlMap;

namespace {

const char* kText =
    "%YAML:1.0\n"                                // 1
    "# pipes: not this one\n"                    // 2
    "pipes:\n"                                   // 3
    "  - pipe_id: \"A\"   # model: no\n"         // 4
    "    model: a.json\n"                        // 5
    "    options:\n"                             // 6
    "      raycast: { window: 5, model: 2 }\n"   // 7
    "      defects:\n"                           // 8
    "        severe_pct: 4\n"                    // 9
    "  - pipe_id: \"B\"\n"                       // 10
    "    options:\n"                             // 11
    "      defects: { severe_pct: 3 }\n"         // 12
    "    model: b.json\n"                        // 13
    "compare:\n"                                 // 14
    "  - { pre: a, post: b }\n"                  // 15
    "  - pre: c\n"                               // 16
    "    post: d\n";                              // 17

}  // namespace

TEST(YamlLines, KeyPathsResolveBlockByBlock) {
  const YamlLines l(kText);
  EXPECT_EQ(l.line_of("pipes"), 3);
  EXPECT_EQ(l.line_of("pipes[0]"), 4);
  EXPECT_EQ(l.line_of("pipes[0].pipe_id"), 4);
  EXPECT_EQ(l.line_of("pipes[0].model"), 5);
  EXPECT_EQ(l.line_of("pipes[0].options.raycast.window"), 7);
  EXPECT_EQ(l.line_of("pipes[0].options.defects.severe_pct"), 9);
  EXPECT_EQ(l.line_of("pipes[1]"), 10);
  // Not the first entry's model, nor the one inside the flow map of line 7.
  EXPECT_EQ(l.line_of("pipes[1].model"), 13);
  EXPECT_EQ(l.line_of("pipes[1].options.defects.severe_pct"), 12);
  EXPECT_EQ(l.line_of("compare"), 14);
  EXPECT_EQ(l.line_of("compare[0].post"), 15);
  EXPECT_EQ(l.line_of("compare[1].post"), 17);
  // What is not there resolves to its deepest part that is; nothing at all to 0.
  EXPECT_EQ(l.line_of("pipes[1].lab"), 10);
  EXPECT_EQ(l.line_of("pipes[7].model"), 3);
  EXPECT_EQ(l.line_of("nowhere"), 0);
}

TEST(YamlLines, YamlMapMessagesNameTheLine) {
  const std::string text = kText;
  const cv::FileStorage fs = pipescan::io::open_yaml_text("p.yml", text, "bad: ");
  const auto lines = std::make_shared<YamlLines>(text);
  const YamlMap root = YamlMap::closed("p.yml", fs.root(), "", {"pipes", "compare"}, lines);
  const auto pipes = root.list("pipes", {"pipe_id", "model", "options"});
  ASSERT_EQ(pipes.size(), 2u);
  EXPECT_EQ(pipes[0].text("pipe_id"), "A");
  EXPECT_EQ(pipes[1].line("model"), 13);
  try {
    pipes[1].open_map("options").open_map("defects").fail("severe_pct", "too high");
    FAIL();
  } catch (const DataError& e) {
    EXPECT_STREQ(e.what(), "p.yml:12: key 'pipes[1].options.defects.severe_pct': too high");
  }
  try {
    YamlMap::closed("p.yml", fs.root(), "", {"pipes"}, lines);
    FAIL();
  } catch (const DataError& e) {
    EXPECT_STREQ(e.what(), "p.yml:14: unknown key 'compare' (expected one of: pipes)");
  }
  // Without lines, as before: the file and the key path.
  try {
    YamlMap::open("p.yml", fs.root()).fail("pipes", "x");
    FAIL();
  } catch (const DataError& e) {
    EXPECT_STREQ(e.what(), "p.yml: key 'pipes': x");
  }
}

}}  // namespace PIPESCAN_TEST_UNIT
