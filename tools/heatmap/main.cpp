// heatmap: the unrolled pipe wall as deviation sheets, EXR, coloured cloud, mesh and VTK (docs/heatmap.md).
#include "pipescan/cli/harness.hpp"
#include "pipescan/map/heatmap.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  map::HeatmapOptions opt;
  cli::ToolSpec spec{"heatmap",
                     "Resamples raycast's ring profiles onto a chainage x clock grid and writes deviation heat maps "
                     "(PNG sheets), heatmap.exr, cloud_heat.ply, mesh.ply and pipe.vtk.",
                     {{"deployment", "deployment folder (input: deployment.yml)", cli::PathRole::Deployment},
                      {"rings-dir", "raycast's output folder (input: rings.csv, profiles.csv)",
                       cli::PathRole::DerivedInput},
                      {"out-dir", "output folder (usually <deployment>/derived): heatmap/sheet_NNN.png, "
                                  "heatmap/heatmap.exr, cloud_heat.ply, mesh.ply, pipe.vtk (+ .meta.json sidecars); a long pipe: "
                                  "sections/ (index.csv) and mesh_overview.ply instead of the whole-pipe cloud and mesh",
                       cli::PathRole::OutputDir}},
                     "profiles.csv is streamed and the grid goes through a temporary row file in out-dir: memory does not "
                     "grow with the pipe's length. Every output is published atomically. Grid, "
                     "colour scale and how to open the files in MeshLab and ParaView: docs/heatmap.md."};
  return cli::run(
      argc, argv, spec, [&](cli::OptionSet& set) { opt.register_options(set); },
      [&](const cli::Invocation& inv) {
        const std::string& rings = inv.arg("rings-dir");
        map::HeatmapResult r = map::run_heatmap(inv.arg("deployment"), rings, inv.arg("out-dir"), opt);
        const std::vector<std::string> inputs = {inv.arg("deployment"), rings + "/rings.csv", rings + "/profiles.csv"};
        for (const std::string& out : r.outputs) inv.write_sidecar(out, inputs, {{"summary", r.summary}});
        return cli::kExitOk;
      });
}
