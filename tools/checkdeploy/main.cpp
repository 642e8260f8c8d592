// checkdeploy: validate a deployment folder against the contract and say what it holds.
#include <cstdio>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/deploy/check.hpp"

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
        auto report = deploy::check_deployment(inv.arg("deployment"), opt);
        for (const auto& line : report.lines) std::printf("%s\n", line.c_str());
        if (!report.problems.empty()) {
          log::error(std::to_string(report.problems.size()) + " problem(s); first: " + report.problems.front());
          return cli::kExitData;
        }
        log::info("deployment is valid");
        return cli::kExitOk;
      });
}
