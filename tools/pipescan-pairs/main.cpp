// pipescan-pairs: the pre/post pairs a site's pipescan.yml names, for pipelines/submit.
#include "pipescan/cli/harness.hpp"
#include "pipescan/deploy/pipescan_pairs.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  cli::ToolSpec spec{
      "pipescan-pairs",
      "The pre/post scan pairs a site's pipescan.yml names (its compare list), one line each, for pipelines/submit's "
      "comparison jobs.",
      {{"site", "the site's pipescan.yml (input)", cli::PathRole::Input},
       {"pairs-out", "output text file: one line '<pre folder> <post folder>' (absolute paths) per pair",
        cli::PathRole::Output}},
      "Each folder must be a deployment (it holds deployment.yml) and both folders of a pair must be scans of one "
      "pipe (the same pipe_id); pre and post must differ."};
  return cli::run(
      argc, argv, spec, [&](cli::OptionSet&) {},
      [&](const cli::Invocation& inv) {
        const auto pairs = deploy::run_pipescan_pairs(inv.arg("site"), inv.arg("pairs-out"));
        inv.write_sidecar(inv.arg("pairs-out"), {inv.arg("site")}, {{"summary", {{"pairs", pairs.size()}}}});
        return cli::kExitOk;
      });
}
