// checkdeploy: validate a deployment folder against the contract and say what it holds.
#include "pipescan/cli/harness.hpp"
#include "pipescan/deploy/checkdeploy.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  deploy::CheckOptions opt;
  cli::ToolSpec spec{"checkdeploy",
                     "Validate a deployment folder: which parts it holds, and that each one reads cleanly.",
                     {{"deployment", "deployment folder (input)", cli::PathRole::Deployment}},
                     "Prints one line per part and finding on stdout; exit 1 when any part is invalid."};
  return cli::run(
      argc, argv, spec,
      [&](cli::OptionSet& set) { set.flag("all-images", opt.all_images, "decode every image, not just the first and last"); },
      [&](const cli::Invocation& inv) {
        const deploy::CheckReport report = deploy::run_checkdeploy(inv.arg("deployment"), opt);
        return report.problems.empty() ? cli::kExitOk : cli::kExitData;
      });
}
