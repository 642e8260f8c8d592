// align-scans' align.json (what compare-report renders, report/compare.cpp).
#include <filesystem>

#include <nlohmann/json.hpp>

#include "pipescan/report/compare.hpp"
#include "support.hpp"

using namespace pipescan;

namespace {

// compare-report lists the sidecars under the scans' folders that align.json names: kept inside
// the scratch folder (the working directory), so that a fuzzed "/" does not walk the disk.
void enter_scratch() { std::filesystem::current_path(fuzz::scratch_dir()); }
bool names_outside(const nlohmann::json& j) {
  for (const char* scan : {"a", "b"}) {
    if (!j.contains(scan) || !j[scan].is_object()) continue;
    for (const char* key : {"deployment", "derived"}) {
      const auto it = j[scan].find(key);
      if (it == j[scan].end() || !it->is_string()) continue;
      const std::string p = it->get<std::string>();
      if (p.empty() || p[0] == '/' || p.find("..") != std::string::npos) return true;
    }
  }
  return false;
}

}  // namespace

PIPESCAN_FUZZ_TARGET(align_json, nullptr, enter_scratch) {
  const nlohmann::json parsed = nlohmann::json::parse(data, data + size, nullptr, false);
  if (!parsed.is_discarded() && parsed.is_object() && names_outside(parsed)) return;
  // A compare folder holding only align.json (the report's other inputs are optional).
  const std::string dir = fuzz::scratch_dir() + "/compare";
  std::filesystem::create_directories(dir);
  fuzz::write_input("compare/align.json", data, size);
  fuzz::expect_clean([&] { report::run_compare_report(dir, fuzz::scratch_dir() + "/report.html", report::CompareOptions{}); });
}
