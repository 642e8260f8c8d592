// raycast: ring profiles (radius per clock angle), orientation and the pipe-frame cloud (docs/profiling.md).
#include "pipescan/cli/harness.hpp"
#include "pipescan/profile/raycast.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  profile::RaycastOptions opt;
  cli::ToolSpec spec{"raycast",
                     "Ring profiles from triangulate's points: pipe axis (pitch/yaw) by cylinder fits over a window of "
                     "rings, each ring re-cut perpendicular to it, N rays at equal clock angles, ovality, pipe-frame cloud.",
                     {{"deployment", "deployment folder (input: deployment.yml, frames/frames.csv, odometry/encoder.csv)",
                       cli::PathRole::Deployment},
                      {"points.ply", "triangulate's output (input)", cli::PathRole::Input},
                      {"rings-dir", "output folder: rings.csv, profiles.csv, cloud.ply (+ .meta.json sidecars)",
                       cli::PathRole::OutputDir}},
                     "Streams ring by ring (memory flat in the pipe length); outputs are published atomically at the "
                     "end. Columns in docs/layout.md, method and accuracy in docs/profiling.md.",
                     {{"poses", cli::PathRole::Input}, {"vo-poses", cli::PathRole::Output}}};
  return cli::run(
      argc, argv, spec, [&](cli::OptionSet& set) { opt.register_options(set); },
      [&](const cli::Invocation& inv) {
        const std::string& out = inv.arg("rings-dir");
        nlohmann::json summary = profile::run_raycast(inv.arg("deployment"), inv.arg("points.ply"), out, opt);
        std::vector<std::string> inputs = {inv.arg("deployment"), inv.arg("points.ply")};
        if (!opt.poses.empty()) inputs.push_back(opt.poses);
        // Looked up only where --vo-poses was given: operator[] would add a null key to the summary.
        auto write_vo_sidecar = [&] {
          inv.write_sidecar(opt.vo_poses, inputs,
                            {{"summary", {{"pose_source", "visual odometry"}, {"vo", summary.value("vo_poses", nlohmann::json())}}}});
        };
        if (opt.vo_only) {
          write_vo_sidecar();
          return cli::kExitOk;
        }
        inv.write_sidecar(out + "/profiles.csv", inputs, {{"summary", summary}});
        if (!opt.no_cloud) inv.write_sidecar(out + "/cloud.ply", inputs, {{"summary", summary}});
        if (!opt.vo_poses.empty()) write_vo_sidecar();
        inv.write_sidecar(out + "/rings.csv", inputs, {{"summary", summary}});
        return cli::kExitOk;
      });
}
