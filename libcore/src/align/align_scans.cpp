// align-scans: two scans of one pipe in one frame and their difference (align/align_scans.hpp,
// docs/align.md). The stages in order (align/stages.hpp), then the outputs (align/outputs.hpp).
#include "pipescan/align/align_scans.hpp"

#include <filesystem>

#include "pipescan/align/outputs.hpp"
#include "pipescan/align/stages.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"

namespace fs = std::filesystem;

namespace pipescan::align {

namespace {

AlignStages run_stages(const std::string& deployment_a, const std::string& deployment_b, const AlignOptions& o) {
  AlignStages st;
  st.scans = load_scans(deployment_a, deployment_b, o);
  st.coarse = coarse_correlation(st.scans, o);
  st.scans.grid_b = map::Grid();  // from here on only b at its shift
  st.grid_b = load_scan_grid(st.scans.b, o, st.coarse.shift_mm / 1000);
  st.icp = check_icp(st.scans, st.grid_b, st.coarse, o);
  if (st.icp.applied) st.grid_b = load_scan_grid(st.scans.b, o, st.icp.shift_mm / 1000);
  st.windows = refine_windows(st.scans.grid_a, st.grid_b, st.coarse, st.icp, o);
  st.difference = difference_map(st.scans.grid_a, st.grid_b, st.icp.roll_deg, st.windows, o, deployment_b);
  st.statistics = statistics(st.difference.grid, o);
  st.spots = thin_spots(st.difference.grid, o);
  st.defects = defect_changes(st.scans, st.difference, o);
  st.truth = truth_check(st.scans, st.grid_b, st.windows, st.icp.shift_mm, o);
  return st;
}

AlignResult write_outputs(const std::string& out_dir, const AlignStages& st, const AlignOptions& o) {
  AlignResult res;
  res.inputs = st.scans.inputs;
  fs::create_directories(out_dir);
  res.outputs.push_back(write_per_metre_csv(out_dir, st.statistics));
  res.outputs.push_back(write_along_csv(out_dir, st.statistics));
  res.outputs.push_back(write_thin_spots_csv(out_dir, st.spots));
  for (const std::string& p : write_defect_changes(out_dir, st, o)) res.outputs.push_back(p);
  const MapOutputs maps = write_difference_maps(out_dir, st, o);
  res.outputs.insert(res.outputs.end(), maps.outputs.begin(), maps.outputs.end());
  res.summary = align_summary(st, maps, out_dir, o);
  const std::string jpath = out_dir + "/align.json";
  {
    io::AtomicFile f(jpath, false);
    f.write(res.summary.dump(2) + "\n");
    f.commit();
  }
  res.outputs.push_back(jpath);
  return res;
}

}  // namespace

AlignResult run_align_scans(const std::string& deployment_a, const std::string& deployment_b, const std::string& out_dir,
                            const AlignOptions& o) {
  if (o.icp != "apply" && o.icp != "check" && o.icp != "off")
    throw UsageError("--icp: expected apply, check or off, got '" + o.icp + "'");
  const AlignStages st = run_stages(deployment_a, deployment_b, o);
  AlignResult res = write_outputs(out_dir, st, o);
  const Stats& tot = st.difference.total;
  log::info("align-scans: b moved " + io::format_fixed(st.windows.axis_mean_mm, 2) + " mm, rolled " +
            io::format_fixed(st.icp.roll_deg, 2) + " deg; " + compared_quantity(st.scans) + " median " +
            io::format_fixed(tot.median, 3) + " mm, min " + io::format_fixed(tot.min, 3) + " mm, " +
            io::format_fixed(tot.under_pct, 2) + " % under " + io::format_double(o.min_thickness_mm) + " mm; " +
            std::to_string(st.spots.size()) + " thin spots, " + std::to_string(st.defects.list.size()) +
            " defect changes");
  return res;
}

}  // namespace pipescan::align
