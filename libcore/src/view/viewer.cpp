// The `viewer` tool (docs/viewer.md): load the scan (and the compare folder), reduce the frames,
// build the page, write it; the page's size per part and per metre in the summary.
#include "pipescan/view/viewer.hpp"

#include <algorithm>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/io/csv.hpp"
#include "pipescan/view/view_data.hpp"

namespace pipescan::view {

void ViewerOptions::register_options(cli::OptionSet& set) {
  set.add("derived-dir", derived_dir, "", "the deployment's derived outputs (default <deployment>/derived)");
  set.add("profile-rays", profile_rays, "", "rays per ring in the cross-section and heat map (the ring's rays binned)",
          36, 4096);
  set.add("mesh-step-mm", mesh_step_mm, "mm", "3-D mesh section length along the pipe", 1.0, 10000.0);
  set.add("mesh-columns", mesh_columns, "", "3-D mesh vertices around the pipe", 8, 1024);
  set.add("still-spacing-m", still_spacing_m, "m",
          "one frame pair embedded per this much chainage, plus the frames at every defect (0: every frame)", 0.0, 1000.0);
  set.add("still-width-px", still_width_px, "px", "width of the embedded frames", 32, 4096);
  set.add("still-quality", still_quality, "", "JPEG quality of the embedded frames", 10, 100);
  set.add("thickness-step-mm", thickness_step_mm, "mm", "liner-thickness map row spacing (compare mode)", 1.0, 10000.0);
  set.add("thickness-columns", thickness_columns, "", "liner-thickness map columns around the pipe", 8, 4096);
  set.add("range-mm", range_mm, "mm", "heat-map colour range +-; 0: the 99th percentile of |deviation|", 0.0, 1000.0);
  set.add("three-js", three_js, "", "three.js to inline (Debian's libjs-three)");
}

namespace {

// The size budget: the parts that grow with the pipe per metre of this run (rings, profiles,
// mesh, trajectory, defects, the compare parts), the frames per embedded pair at the spacing
// asked for plus one pair per defect at this run's defect density; three.js and the page's
// code are fixed. Extrapolated to 100 m of the same pipe at the same speed.
nlohmann::json size_budget(const Page& page, const ScanData& scan, size_t stills, size_t defects, const ViewerOptions& o) {
  const nlohmann::json& parts = page.sizes;
  const double span_m = scan.rings.size() ? scan.rings.chainage_m.back() - scan.rings.chainage_m.front() : 0.0;
  const double fixed = double(parts.value("three_js", 0)) + double(parts.value("page_code", 0));
  const double stills_bytes = double(parts.value("stills", 0));
  const double growing = double(page.html.size()) - fixed - stills_bytes;
  nlohmann::json b = {{"bytes", page.html.size()}, {"fixed_bytes", fixed}, {"span_m", span_m}, {"parts", parts}};
  if (span_m > 0.01) {
    const double per_pair = stills ? stills_bytes / double(stills) : 0.0;
    const double rings_per_m = double(scan.rings.size()) / span_m;
    const double pairs_per_m = (o.still_spacing_m > 0 ? std::min(rings_per_m, 1 / o.still_spacing_m) : rings_per_m) +
                               double(defects) / span_m;
    const double per_m = growing / span_m + per_pair * pairs_per_m;
    b["bytes_per_m"] = std::lround(per_m);
    b["bytes_per_frame_pair"] = std::lround(per_pair);
    b["frame_pairs_per_m"] = std::round(pairs_per_m * 100) / 100;
    b["extrapolated_100m_mb"] = std::round((fixed + 100 * per_m) / 1e4) / 100;
  }
  return b;
}

}  // namespace

ViewerResult run_viewer(const std::string& deployment, const std::string& compare_dir, const std::string& out_html,
                        const ViewerOptions& o) {
  const std::string derived = o.derived_dir.empty() ? deployment + "/derived" : o.derived_dir;
  const std::string three = read_three_js(o.three_js);
  const CompareData compare =
      load_compare(compare_dir, deployment, deploy::read_deployment_yml(deployment + "/deployment.yml"), o);
  ScanData scan = load_scan(deployment, derived, o);
  const Trajectory traj = load_trajectory(derived);
  const nlohmann::json defects = load_defects(derived);
  std::vector<double> peaks;
  for (const nlohmann::json& d : defects["defects"])
    if (d.contains("peak_chainage_m") && d["peak_chainage_m"].is_number()) peaks.push_back(d["peak_chainage_m"].get<double>());
  const Stills stills = make_stills(deployment, scan, pick_still_rings(scan.rings, o.still_spacing_m, peaks), o);
  const Page page = build_page(scan, traj, defects, stills, compare, three);
  io::AtomicFile f(out_html);
  f.write(page.html);
  f.commit();
  ViewerResult r;
  r.inputs = scan.files;
  r.inputs.push_back(o.three_js);
  if (!traj.file.empty()) r.inputs.push_back(traj.file);
  if (!defects.value("source", std::string()).empty()) r.inputs.push_back(derived + "/" + defects["source"].get<std::string>());
  r.inputs.insert(r.inputs.end(), compare.files.begin(), compare.files.end());
  const nlohmann::json budget = size_budget(page, scan, stills.stills.size(), defects["defects"].size(), o);
  r.summary = {{"rings", scan.rings.size()},
               {"profile_rays", scan.profiles.rays},
               {"mesh_rows", scan.mesh.rows},
               {"stills", stills.stills.size()},
               {"frames_skipped", stills.frames_skipped},
               {"defects", defects["defects"].size()},
               {"trajectory", !traj.file.empty()},
               {"compare", compare.present},
               {"size", budget}};
  log::info(std::to_string(scan.rings.size()) + " rings, " + std::to_string(stills.stills.size()) + " frame pairs, " +
            std::to_string(defects["defects"].size()) + " defects" + (compare.present ? ", pre/post" : "") + "; " +
            io::format_fixed(double(page.html.size()) / 1e6, 2) + " MB" +
            (budget.contains("extrapolated_100m_mb")
                 ? " (" + io::format_fixed(double(budget["bytes_per_m"].get<long>()) / 1e6, 3) + " MB/m, 100 m: " +
                       io::format_fixed(budget["extrapolated_100m_mb"].get<double>(), 1) + " MB)"
                 : std::string()) +
            " -> " + out_html);
  return r;
}

}  // namespace pipescan::view
