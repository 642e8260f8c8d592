// triangulate: laser-ring points of every frame, in 3-D with colour (docs/profiling.md).
#include "pipescan/cli/harness.hpp"
#include "pipescan/profile/triangulate.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  profile::TriangulateOptions opt;
  cli::ToolSpec spec{"triangulate",
                     "Laser-ring points of every frame in 3-D: sub-pixel ring extraction, stereo along the epipolar "
                     "rows, laser plane where stereo is ill-conditioned, colour from the RGB camera.",
                     {{"deployment", "deployment folder (input: calib/stereo.yml, frames/)", cli::PathRole::Deployment},
                      {"points.ply", "output binary PLY (x y z mm in each frame's left IR camera frame, rgb, scalars)",
                       cli::PathRole::Output}},
                     "Writes one binary PLY, streamed frame by frame (docs/layout.md), and its .meta.json sidecar. "
                     "Missing or unreadable frames are skipped and named; images of another size than the "
                     "calibration, or a frames/ folder that disagrees with frames.csv, stop the run before any output. "
                     "With --circles it also writes fitcircle's circles.csv (and its sidecar, written last) from the "
                     "left images it decodes anyway: one decode and one process for both.",
                     {{"circles", cli::PathRole::Output}}};
  return cli::run(
      argc, argv, spec, [&](cli::OptionSet& set) { opt.register_options(set); },
      [&](const cli::Invocation& inv) {
        const std::string& out = inv.arg("points.ply");
        nlohmann::json summary = profile::run_triangulate(inv.arg("deployment"), out, opt);
        inv.write_sidecar(out, {inv.arg("deployment")}, {{"summary", summary}});
        if (!opt.circles.empty()) inv.write_sidecar(opt.circles, {inv.arg("deployment")});
        return cli::kExitOk;
      });
}
