// pipesim: simulate a deployment (frames, odometry, RFID) with ground truth from a scene file.
#include "pipescan/cli/harness.hpp"
#include "pipescan/sim/pipesim.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  sim::PipesimOptions opt;
  cli::ToolSpec spec{"pipesim",
                     "Simulate a robot run in a pipe: a complete deployment folder plus truth/ from a scene file.",
                     {{"scene", "scene file (OpenCV YAML, see docs/pipesim.md and samples/scenes/)",
                       cli::PathRole::Input},
                      {"deployment", "output deployment folder (must be empty or absent unless --force)",
                       cli::PathRole::OutputDir}},
                     "Writes deployment.yml, calib/stereo.yml, frames/, odometry/, rfid/ per the deployment "
                     "contract (docs/layout.md) and truth/ (docs/pipesim.md); deterministic for a given --seed "
                     "whatever --threads. The folder is assembled as <deployment>.partial and renamed when complete.",
                     {},
                     /*publish_at_end=*/false};
  return cli::run(
      argc, argv, spec, [&](cli::OptionSet& set) { opt.register_options(set); },
      [&](const cli::Invocation& inv) {
        const std::string& out = inv.arg("deployment");
        nlohmann::json summary = sim::run_pipesim(inv.arg("scene"), out, opt);
        inv.write_sidecar(out + "/deployment.yml", {inv.arg("scene")}, {{"summary", summary}});
        return cli::kExitOk;
      });
}
