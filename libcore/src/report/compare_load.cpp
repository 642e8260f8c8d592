// compare-report, stage 1: what the page shows, read from an align-scans folder
// (report/compare_stages.hpp).
#include <filesystem>

#include "pipescan/core/error.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/report/compare_stages.hpp"

namespace fs = std::filesystem;

namespace pipescan::report {

namespace {

nlohmann::json read_align_json(const std::string& path) {
  const std::string what = "a JSON object (align-scans' align.json)";
  return read_json_object(path, what, what);
}

// A file named by align.json inside the folder: not empty, no "..", present.
bool in_folder(const std::string& align_dir, const std::string& rel) {
  return !rel.empty() && rel.find("..") == std::string::npos && fs::exists(align_dir + "/" + rel);
}

void load_sheets(const std::string& align_dir, CompareInputs& in) {
  const nlohmann::json& j = in.align;
  if (!j.contains("sheets") || !j["sheets"].is_array()) return;
  for (const auto& s : j["sheets"]) {
    if (!s.is_string()) continue;
    const std::string rel = s.get<std::string>();
    const std::string p = align_dir + "/" + rel;
    if (rel.find("..") != std::string::npos || !fs::exists(p)) continue;
    in.sheets.push_back({rel, read_file_bytes(p)});
    in.inputs.push_back(p);
  }
}

void load_along(const std::string& align_dir, CompareInputs& in) {
  const std::string along = align_dir + "/along.csv";
  if (!fs::exists(along)) return;
  in.have_along = true;
  in.inputs.push_back(along);
  io::CsvReader r(along, {"chainage_m", "cells", "mean_mm", "min_mm", "max_mm"});
  while (r.next()) in.along.push_back({r.number(0), r.number(2), r.number(3)});
}

void load_thumbnails(const std::string& align_dir, CompareInputs& in) {
  const nlohmann::json& j = in.align;
  if (!j.contains("defect_changes") || !j["defect_changes"].is_array()) return;
  for (const auto& c : j["defect_changes"]) {
    const std::string rel = c.value("thumbnail", "");
    if (!in_folder(align_dir, rel)) continue;
    const std::string p = align_dir + "/" + rel;
    in.thumbnails[rel] = read_file_bytes(p);
    in.inputs.push_back(p);
  }
}

// The folder's sidecars, then those of both scans' derived folders.
void load_sidecars(const std::string& align_dir, CompareInputs& in) {
  const nlohmann::json& j = in.align;
  in.sidecars = read_sidecars(align_dir);
  for (const char* k : {"a", "b"}) {
    const std::string dep = j[k].value("deployment", "");
    if (dep.empty()) continue;
    const std::string derived = j[k].value("derived", dep + "/derived");
    if (fs::is_directory(derived))
      for (Sidecar& s : read_sidecars(derived)) {
        s.output = std::string("scan ") + k + ": " + s.output;
        in.sidecars.push_back(s);
      }
  }
}

}  // namespace

CompareInputs load_compare_inputs(const std::string& align_dir) {
  CompareInputs in;
  const std::string jpath = align_dir + "/align.json";
  if (!fs::exists(jpath)) throw DataError(jpath, "align-scans' align.json (run align-scans first)");
  in.align = read_align_json(jpath);
  in.inputs.push_back(jpath);
  const nlohmann::json& j = in.align;
  for (const char* k : {"a", "b", "transform", "correlation", "difference", "spec"})
    if (!j.contains(k) || !j[k].is_object())
      throw DataError(jpath, std::string("an object '") + k + "' (align-scans' align.json)");
  load_sheets(align_dir, in);
  load_along(align_dir, in);
  load_thumbnails(align_dir, in);
  load_sidecars(align_dir, in);
  return in;
}

}  // namespace pipescan::report
