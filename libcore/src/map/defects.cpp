// The `defects` tool: grid -> defects -> ovality -> four atomic outputs (docs/defects.md), and
// the defect table's two formats.
#include "pipescan/map/defects.hpp"

#include <cmath>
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

namespace pipescan::map {

namespace {

std::string fixed(double v, int d) { return io::format_fixed(v, d); }
double rounded(double v, int d) {
  const double s = std::pow(10.0, d);
  return std::round(v * s) / s;
}

nlohmann::json extent_json(const CellExtent& e) {
  return {{"chainage_start_m", rounded(e.chainage_start_m, 4)},
          {"chainage_end_m", rounded(e.chainage_end_m, 4)},
          {"clock_start_deg", rounded(e.clock_start_deg, 2)},
          {"clock_end_deg", rounded(e.clock_end_deg, 2)},
          {"clock_start", oclock(e.clock_start_deg)},
          {"clock_end", oclock(e.clock_end_deg)},
          {"length_mm", rounded(e.length_mm, 1)},
          {"arc_mm", rounded(e.arc_mm, 1)},
          {"coverage_pct", rounded(100 * e.coverage, 1)}};
}

}  // namespace

void write_defects_csv(const std::string& path, const DefectResult& res, const DefectPoses* poses) {
  std::vector<std::string> header = {"id", "type", "direction", "severity", "chainage_start_m", "chainage_end_m", "clock_start_deg",
                         "clock_end_deg", "clock_start", "clock_end", "length_mm", "arc_mm", "area_mm2",
                         "footprint_length_mm", "footprint_width_mm", "footprint_mm2", "peak_mm", "height_mm",
                         "height_pct_dn", "peak_chainage_m", "peak_clock_deg", "peak_clock", "centre_chainage_m",
                         "centre_clock_deg", "volume_mm3", "cells", "parts",
                         "coverage_pct", "touches_unmeasured"};
  const bool has_std = poses && poses->has_std, has_enc = poses && poses->has_encoder;
  if (has_std) header.push_back("chainage_std_m");
  if (has_enc) header.push_back("encoder_chainage_m");
  io::CsvWriter w(path, header);
  for (size_t i = 0; i < res.defects.size(); ++i) {
    const Defect& d = res.defects[i];
    const CellExtent& e = d.extent;
    std::vector<std::string> row = {std::to_string(d.id), d.type, d.direction, d.severity, fixed(e.chainage_start_m, 4), fixed(e.chainage_end_m, 4),
           fixed(e.clock_start_deg, 2), fixed(e.clock_end_deg, 2), oclock(e.clock_start_deg), oclock(e.clock_end_deg),
           fixed(e.length_mm, 1), fixed(e.arc_mm, 1), fixed(d.area_mm2, 1), fixed(d.footprint_length_mm, 1),
           fixed(d.footprint_width_mm, 1), fixed(d.footprint_mm2, 1), fixed(d.peak_mm, 3), fixed(d.height_mm, 3),
           fixed(d.height_pct, 3), fixed(d.peak_chainage_m, 4), fixed(d.peak_clock_deg, 2), oclock(d.peak_clock_deg),
           fixed(d.centre_chainage_m, 4), fixed(d.centre_clock_deg, 2), fixed(d.volume_mm3, 0), std::to_string(d.cells), std::to_string(d.parts), fixed(100 * e.coverage, 1),
           d.touches_unmeasured ? "1" : "0"};
    if (has_std) row.push_back(fixed(poses->rows[i].chainage_std_m, 4));
    if (has_enc) row.push_back(fixed(poses->rows[i].encoder_chainage_m, 4));
    w.row(row);
  }
  w.commit();
}

nlohmann::json defects_json(const Grid& g, const DefectOptions& o, const DefectResult& res, const DefectPoses* poses) {
  nlohmann::json defects = nlohmann::json::array(), unmeasured = nlohmann::json::array();
  size_t severe = 0;
  for (size_t i = 0; i < res.defects.size(); ++i) {
    const Defect& d = res.defects[i];
    if (d.severity == "severe") ++severe;
    defects.push_back({{"id", d.id},
                       {"type", d.type},
                       {"direction", d.direction},
                       {"severity", d.severity},
                       {"extent", extent_json(d.extent)},
                       {"area_mm2", rounded(d.area_mm2, 1)},
                       {"footprint_length_mm", rounded(d.footprint_length_mm, 1)},
                       {"footprint_width_mm", rounded(d.footprint_width_mm, 1)},
                       {"footprint_mm2", rounded(d.footprint_mm2, 1)},
                       {"peak_mm", rounded(d.peak_mm, 3)},
                       {"measured_peak_mm", rounded(d.measured_peak_mm, 3)},
                       {"model_peak_mm", std::isfinite(d.model_peak_mm) ? nlohmann::json(rounded(d.model_peak_mm, 3)) : nlohmann::json()},
                       {"peak_source", d.peak_source},
                       {"height_mm", rounded(d.height_mm, 3)},
                       {"height_pct_dn", rounded(d.height_pct, 3)},
                       {"peak_chainage_m", rounded(d.peak_chainage_m, 4)},
                       {"peak_clock_deg", rounded(d.peak_clock_deg, 2)},
                       {"peak_clock", oclock(d.peak_clock_deg)},
                       {"centre_chainage_m", rounded(d.centre_chainage_m, 4)},
                       {"centre_clock_deg", rounded(d.centre_clock_deg, 2)},
                       {"volume_mm3", rounded(d.volume_mm3, 0)},
                       {"cells", d.cells},
                       {"parts", d.parts},
                       {"ridges", d.ridges},
                       {"shadow_mm", rounded(d.shadow_mm, 1)},
                       {"touches_unmeasured", d.touches_unmeasured}});
    if (poses && poses->has_std) defects.back()["chainage_std_m"] = rounded(poses->rows[i].chainage_std_m, 4);
    if (poses && poses->has_encoder) defects.back()["encoder_chainage_m"] = rounded(poses->rows[i].encoder_chainage_m, 4);
  }
  for (const UnmeasuredArea& a : res.unmeasured) {
    unmeasured.push_back({{"id", a.id}, {"extent", extent_json(a.extent)}, {"area_mm2", rounded(a.area_mm2, 1)}, {"cells", a.cells},
                          {"cells_with_data", a.cells_with_data}});
    if (a.cells_with_data > 0)
      unmeasured.back()["read"] = {{"deviation_min_mm", rounded(a.read_min_mm, 3)},
                                   {"deviation_median_mm", rounded(a.read_median_mm, 3)},
                                   {"deviation_max_mm", rounded(a.read_max_mm, 3)},
                                   {"confidence_median", rounded(a.confidence_median, 3)}};
  }
  const size_t cells = res.measured_cells + res.unmeasured_cells;
  return {{"pipe_id", g.pipe_id},
          {"date", g.date},
          {"stage", g.stage},
          {"nominal_diameter_mm", rounded(2 * g.nominal_radius_mm, 3)},
          {"reference_radius_mm", rounded(g.reference_radius_mm, 3)},
          {"grid",
           {{"chainage0_m", rounded(g.chainage0_m, 6)},
            {"step_mm", g.step_mm},
            {"rows", g.rows()},
            {"rays", g.rays},
            {"arc_step_mm", rounded(g.arc_step_mm(), 4)}}},
          {"sign_convention", "deviation = radius - baseline: negative = inward (into the bore), positive = outward"},
          {"baseline", o.baseline},
          {"noise_sigma_mm", rounded(res.noise_sigma_mm, 4)},
          {"threshold_mm", rounded(res.threshold_mm, 4)},
          {"low_threshold_mm", rounded(res.low_threshold_mm, 4)},
          {"noise_model", o.noise_model},
          {"max_threshold_mm", rounded(res.max_threshold_mm, 4)},
          {"min_area_mm2", o.min_area_mm2},
          {"severity_limits_pct_dn", {{"moderate", o.moderate_pct}, {"severe", o.severe_pct}}},
          {"rejected_spike_cells", res.rejected_cells},
          {"measured_fraction", rounded(cells ? double(res.measured_cells) / double(cells) : 0.0, 5)},
          {"coverage_pct", rounded(100 * coverage_fraction(g, o.min_confidence), 3)},
          {"coverage_definition", coverage_definition(o.min_confidence)},
          {"min_confidence", o.min_confidence},
          {"unmeasured_total_mm2", rounded(res.unmeasured_total_mm2, 1)},
          {"summary", {{"defects", res.defects.size()}, {"severe", severe}, {"unmeasured_areas", res.unmeasured.size()}}},
          {"defects", defects},
          {"unmeasured", unmeasured}};
}

void DefectsToolOptions::register_options(cli::OptionSet& set) {
  grid.register_options(set);
  defects.register_options(set);
  ovality.register_options(set);
}

namespace {

// The grid and, from the rings as load_grid streams them (one pass over profiles.csv), each
// ring's ovality.
struct GridWithRings {
  Grid grid;
  std::vector<RingOvality> rings;
};
GridWithRings load_grid_with_ovality(const std::string& deployment, const std::string& rings_dir,
                                     const GridOptions& grid_options, const OvalityOptions& ov) {
  const deploy::Deployment dep = deploy::Deployment::open(deployment);
  const double nominal_d = dep.meta().nominal_diameter_mm;
  GridWithRings out;
  std::vector<double> valid;
  out.grid = load_grid(deployment, rings_dir, grid_options,
                       [&](long frame, double chainage_m, const std::vector<double>& radius,
                           const std::vector<double>& confidence) {
                         valid = radius;
                         for (size_t i = 0; i < valid.size(); ++i)
                           if (confidence[i] < ov.min_confidence) valid[i] = std::numeric_limits<double>::quiet_NaN();
                         RingOvality r = ring_ovality(valid, nominal_d, ov);
                         r.frame = frame;
                         r.chainage_m = chainage_m;
                         out.rings.push_back(r);
                       });
  // The cameras sit half the stereo baseline off the rig's axis: the one farther from a wall sees
  // over a plate's top a little farther (the far-edge shadow's lower bound, docs/defects.md).
  if (dep.has(deploy::Part::Calib)) out.grid.camera_offset_mm = 0.5 * cv::norm(dep.calib().T);
  return out;
}

// Which defects each ring crosses ("1;3"): their ovality is the defect's as much as the pipe's.
std::vector<std::string> defects_per_ring(const std::vector<RingOvality>& rings, const std::vector<Defect>& defects) {
  std::vector<std::string> ids(rings.size());
  for (size_t i = 0; i < rings.size(); ++i)
    for (const Defect& d : defects)
      if (rings[i].chainage_m >= d.extent.chainage_start_m && rings[i].chainage_m <= d.extent.chainage_end_m)
        ids[i] += (ids[i].empty() ? "" : ";") + std::to_string(d.id);
  return ids;
}

// The sidecars' summary (and the log lines saying the same).
nlohmann::json tool_summary(const GridWithRings& in, const DefectResult& res, const nlohmann::json& j) {
  size_t rings_ok = 0;
  for (const RingOvality& r : in.rings) rings_ok += r.ok ? 1 : 0;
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
            " mm); " + std::to_string(rings_ok) + " of " + std::to_string(in.rings.size()) + " rings with ovality");
  log::info(std::to_string(res.defects.size()) + " defects (" + std::to_string(severe) + " severe)" +
            (types.empty() ? "" : ": " + types) + ", " + std::to_string(res.unmeasured.size()) + " unmeasured areas; " +
            std::to_string(res.below_noise) + " seeded regions dropped, their peak below k-sigma x the noise around them");
  nlohmann::json by_type_json = nlohmann::json::object();
  for (auto& [t, n] : by_type) by_type_json[t] = n;
  return {{"defects", res.defects.size()},
          {"severe", severe},
          {"by_type", by_type_json},
          {"unmeasured_areas", res.unmeasured.size()},
          {"noise_sigma_mm", j["noise_sigma_mm"]},
          {"threshold_mm", j["threshold_mm"]},
          {"rings", in.rings.size()},
          {"rings_with_ovality", rings_ok},
          {"grid_rows", in.grid.rows()},
          {"grid_rays", in.grid.rays}};
}

}  // namespace

DefectsToolResult run_defects(const std::string& deployment, const std::string& rings_dir, const std::string& out_dir,
                              const DefectsToolOptions& opt) {
  if (opt.defects.baseline != "local" && opt.defects.baseline != "grid")
    throw UsageError("--baseline: expected local or grid, got '" + opt.defects.baseline + "'");
  if (!(opt.defects.moderate_pct <= opt.defects.severe_pct))
    throw UsageError("--moderate-pct: expected at most --severe-pct (" + io::format_double(opt.defects.severe_pct) +
                     "), got " + io::format_double(opt.defects.moderate_pct));
  OvalityOptions ov = opt.ovality;
  ov.min_confidence = opt.defects.min_confidence;
  const GridWithRings in = load_grid_with_ovality(deployment, rings_dir, opt.grid, ov);
  const DefectResult res = detect_defects(in.grid, opt.defects);
  if (res.measured_cells == 0)
    throw DataError(rings_dir + "/profiles.csv", "at least one grid cell with confidence >= " +
                                                     io::format_double(opt.defects.min_confidence) + " (--min-confidence)");
  const std::vector<std::string> ids = defects_per_ring(in.rings, res.defects);
  const std::vector<OvalityBin> bins = ovality_per_bin(in.rings, ov.bin_m);
  // The pose columns raycast wrote when it ran on a pose file (docs/trajectory.md).
  const DefectPoses poses = defect_poses(read_ring_poses(rings_dir + "/rings.csv"), res.defects);
  const DefectPoses* pp = poses.has_std || poses.has_encoder ? &poses : nullptr;
  const nlohmann::json j = defects_json(in.grid, opt.defects, res, pp);

  std::filesystem::create_directories(out_dir);
  const std::string csv = out_dir + "/defects.csv", json = out_dir + "/defects.json", ovc = out_dir + "/ovality.csv",
                    ovm = out_dir + "/ovality_per_m.csv";
  write_defects_csv(csv, res, pp);
  write_ovality_csv(ovc, in.rings, ids);
  write_ovality_per_bin_csv(ovm, bins);
  io::write_atomically(json, [&](const std::string& tmp) {
    std::ofstream f(tmp, std::ios::binary);
    f << j.dump(2) << "\n";
    f.close();  // the buffered tail is written here: a full disk shows now
    if (!f) throw DataError(json, "could not write");
  });

  DefectsToolResult out;
  out.outputs = {csv, ovc, ovm, json};
  out.summary = tool_summary(in, res, j);
  return out;
}

}  // namespace pipescan::map
