// pipescan-config: the pipescan.yml entry of a deployment's pipe as a make fragment for
// pipelines/deployment.mk (docs/layout.md#pipescanyml).
#include "pipescan/cli/harness.hpp"
#include "pipescan/deploy/pipescan_config.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  std::string site;
  cli::ToolSpec spec{
      "pipescan-config",
      "Per-pipe configuration for unattended runs: the entry of the deployment's pipe_id in pipescan.yml (the "
      "--site file, e.g. the nightly root's, with the deployment's own pipescan.yml over it) as make variables.",
      {{"deployment", "deployment folder (input: deployment.yml, optional pipescan.yml)", cli::PathRole::Deployment},
       {"fragment-out", "output make fragment, e.g. derived/config.mk; stamps beside it in config/<tool>.flags",
        cli::PathRole::Output}},
      "Checks what the entry names (the model file exists, training runs are deployments of this pipe, the lab model "
      "and tag map exist) and every path and option value against the pipelines' safe characters. Writes CFG_MODEL, "
      "CFG_TRAIN, CFG_LAB, CFG_TAG_MAP and CFG_<TOOL>_FLAGS; a stamp file is rewritten only when its tool's "
      "configuration changes.",
      {{"site", cli::PathRole::Input}}};
  return cli::run(
      argc, argv, spec,
      [&](cli::OptionSet& set) {
        set.add("site", site, "", "the site's pipescan.yml (e.g. the nightly root's); the deployment's own overrides it");
      },
      [&](const cli::Invocation& inv) {
        const std::string& out = inv.arg("fragment-out");
        const deploy::ConfigFragment f = deploy::run_pipescan_config(inv.arg("deployment"), out, site);
        std::vector<std::string> inputs = {inv.arg("deployment")};
        inputs.insert(inputs.end(), f.inputs.begin(), f.inputs.end());
        nlohmann::json summary{{"pipe_id", f.pipe_id}, {"entry", f.entry ? nlohmann::json(f.entry->file + ":" +
                                                                                          std::to_string(f.entry->line))
                                                                         : nlohmann::json(nullptr)}};
        if (!f.note.empty()) summary["note"] = f.note;
        inv.write_sidecar(out, inputs, {{"summary", summary}});
        return cli::kExitOk;
      });
}
