// The `defects` tool's body: grid -> defects -> ovality -> four atomic outputs (docs/defects.md).
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/map/defects.hpp"

namespace pipescan::map {

void DefectsToolOptions::register_options(cli::OptionSet& set) {
  grid.register_options(set);
  defects.register_options(set);
  ovality.register_options(set);
}

DefectsToolResult run_defects(const std::string& deployment, const std::string& rings_dir, const std::string& out_dir,
                              const DefectsToolOptions& opt) {
  if (opt.defects.baseline != "local" && opt.defects.baseline != "grid")
    throw UsageError("--baseline: expected local or grid, got '" + opt.defects.baseline + "'");
  if (!(opt.defects.moderate_pct <= opt.defects.severe_pct))
    throw UsageError("--moderate-pct: expected at most --severe-pct (" + io::format_double(opt.defects.severe_pct) +
                     "), got " + io::format_double(opt.defects.moderate_pct));
  OvalityOptions ov = opt.ovality;
  ov.min_confidence = opt.defects.min_confidence;
  // Ovality per ring from the rings as load_grid streams them: one pass over profiles.csv.
  const deploy::Deployment dep = deploy::Deployment::open(deployment);
  const double nominal_d = dep.meta().nominal_diameter_mm;
  std::vector<RingOvality> rings;
  std::vector<double> valid;
  Grid grid = load_grid(deployment, rings_dir, opt.grid,
                              [&](long frame, double chainage_m, const std::vector<double>& radius,
                                  const std::vector<double>& confidence) {
                                valid = radius;
                                for (size_t i = 0; i < valid.size(); ++i)
                                  if (confidence[i] < ov.min_confidence) valid[i] = std::numeric_limits<double>::quiet_NaN();
                                RingOvality r = ring_ovality(valid, nominal_d, ov);
                                r.frame = frame;
                                r.chainage_m = chainage_m;
                                rings.push_back(r);
                              });
  // The cameras sit half the stereo baseline off the rig's axis: the one farther from a wall sees
  // over a plate's top a little farther (the far-edge shadow's lower bound, docs/defects.md).
  if (dep.has(deploy::Part::Calib)) grid.camera_offset_mm = 0.5 * cv::norm(dep.calib().T);
  const DefectResult res = detect_defects(grid, opt.defects);
  if (res.measured_cells == 0)
    throw DataError(rings_dir + "/profiles.csv", "at least one grid cell with confidence >= " +
                                                     io::format_double(opt.defects.min_confidence) + " (--min-confidence)");
  // Which defects each ring crosses: their ovality is the defect's as much as the pipe's.
  std::vector<std::string> ids(rings.size());
  size_t rings_ok = 0;
  for (size_t i = 0; i < rings.size(); ++i) {
    rings_ok += rings[i].ok ? 1 : 0;
    for (const Defect& d : res.defects)
      if (rings[i].chainage_m >= d.extent.chainage_start_m && rings[i].chainage_m <= d.extent.chainage_end_m)
        ids[i] += (ids[i].empty() ? "" : ";") + std::to_string(d.id);
  }
  const std::vector<OvalityBin> bins = ovality_per_bin(rings, ov.bin_m);

  std::filesystem::create_directories(out_dir);
  const std::string csv = out_dir + "/defects.csv", json = out_dir + "/defects.json", ovc = out_dir + "/ovality.csv",
                    ovm = out_dir + "/ovality_per_m.csv";
  write_defects_csv(csv, res);
  write_ovality_csv(ovc, rings, ids);
  write_ovality_per_bin_csv(ovm, bins);
  const nlohmann::json j = defects_json(grid, opt.defects, res);
  io::write_atomically(json, [&](const std::string& tmp) {
    std::ofstream f(tmp, std::ios::binary);
    f << j.dump(2) << "\n";
    f.close();  // the buffered tail is written here: a full disk shows now
    if (!f) throw DataError(json, "could not write");
  });

  size_t severe = 0;
  std::map<std::string, size_t> by_type;
  for (const Defect& d : res.defects) {
    severe += d.severity == "severe" ? 1 : 0;
    ++by_type[d.type];
  }
  std::string types;
  for (auto& [t, n] : by_type) types += (types.empty() ? "" : ", ") + std::to_string(n) + " " + t;
  log::info("noise sigma " + io::format_fixed(res.noise_sigma_mm, 3) + " mm, threshold " +
            io::format_fixed(res.threshold_mm, 3) + " mm (grow to " + io::format_fixed(res.low_threshold_mm, 3) +
            " mm); " + std::to_string(rings_ok) + " of " + std::to_string(rings.size()) + " rings with ovality");
  log::info(std::to_string(res.defects.size()) + " defects (" + std::to_string(severe) + " severe)" +
            (types.empty() ? "" : ": " + types) + ", " + std::to_string(res.unmeasured.size()) + " unmeasured areas");
  DefectsToolResult out;
  out.outputs = {csv, ovc, ovm, json};
  nlohmann::json by_type_json = nlohmann::json::object();
  for (auto& [t, n] : by_type) by_type_json[t] = n;
  out.summary = {{"defects", res.defects.size()},
                 {"severe", severe},
                 {"by_type", by_type_json},
                 {"unmeasured_areas", res.unmeasured.size()},
                 {"noise_sigma_mm", j["noise_sigma_mm"]},
                 {"threshold_mm", j["threshold_mm"]},
                 {"rings", rings.size()},
                 {"rings_with_ovality", rings_ok},
                 {"grid_rows", grid.rows()},
                 {"grid_rays", grid.rays}};
  return out;
}

}  // namespace pipescan::map
