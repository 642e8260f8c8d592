// docs/tools.md must describe every tool and every option its --help lists, so the user
// documentation cannot silently fall behind the code.
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <set>

#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

TEST(Docs, ToolsMdCoversEveryToolAndOption) {
  const std::string doc = test::read_file(test::source_dir() + "/docs/tools.md");
  size_t tools = 0;
  for (auto& entry : fs::directory_iterator(test::source_dir() + "/tools")) {
    const std::string tool = entry.path().filename().string();
    if (!fs::exists(entry.path() / "main.cpp")) continue;
    ++tools;
    auto help = test::run_tool(tool, "--help");
    ASSERT_EQ(help.exit_code, 0) << tool << ": " << help.err;
    const std::string heading = "\n## " + tool + "\n";
    size_t start = doc.find(heading);
    ASSERT_NE(start, std::string::npos) << "docs/tools.md has no section '## " << tool << "'";
    size_t end = doc.find("\n## ", start + heading.size());
    const std::string section = doc.substr(start, end == std::string::npos ? std::string::npos : end - start);
    std::regex opt_re("--([a-z0-9][a-z0-9-]*)");
    std::set<std::string> common = {"help", "version", "quiet", "verbose"};
    for (std::sregex_iterator it(help.out.begin(), help.out.end(), opt_re), e; it != e; ++it) {
      std::string name = (*it)[1];
      if (common.count(name)) continue;
      EXPECT_NE(section.find("--" + name), std::string::npos)
          << "docs/tools.md section '" << tool << "' does not mention --" << name;
    }
  }
  EXPECT_GE(tools, 1u);
}

}}  // namespace PIPESCAN_TEST_UNIT
