#pragma once
// The pipescan-config tool: the pipescan.yml entry (deploy/site_config.hpp) of one deployment's
// pipe as a make fragment that pipelines/deployment.mk includes (docs/pipeline.md#pipescanyml),
// plus one stamp file per configurable tool that changes only when what the tool is given does,
// so a step depends on its own configuration and nothing else.
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "pipescan/deploy/site_config.hpp"

namespace pipescan::deploy {

struct ConfigFragment {
  std::string pipe_id;                        // the deployment's
  std::optional<PipeConfig> entry;            // nullopt: no entry for it
  std::string note;                           // why the entry gives no RFID source, when it does not
  std::string mk;                             // the fragment's text
  std::map<std::string, std::string> stamps;  // tool -> its stamp file's text
  std::vector<std::string> inputs;            // the pipescan.yml files read
};

// The fragment of `deployment` from `site_yml` (the root's pipescan.yml, "" for none) and the
// deployment's own pipescan.yml (when present; it overrides the root's entry). Checks what the
// entry names: the model file exists, training runs are deployments of this pipe, the lab model
// and tag map exist; a deployment that is itself one of the entry's training runs gets no model.
// Throws DataError(pipescan.yml, line, what).
ConfigFragment config_fragment(const std::string& deployment, const std::string& site_yml);

// The make variable holding a tool's configured flags: "CFG_ALIGN_SCANS_FLAGS".
std::string flags_variable(const std::string& tool);

// Writes the fragment to `fragment_out` and the stamps to `<its folder>/config/<tool>.flags`
// (each only when its bytes change). Returns the fragment.
ConfigFragment run_pipescan_config(const std::string& deployment, const std::string& fragment_out,
                                   const std::string& site_yml);

}  // namespace pipescan::deploy
