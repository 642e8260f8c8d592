#pragma once
// The pipescan-pairs tool: the pre/post pairs a site's pipescan.yml names (its `compare` list,
// docs/layout.md#pipescanyml), checked, as the `<pre> <post>` lines pipelines/submit takes.
#include <string>
#include <vector>

#include "pipescan/deploy/site_config.hpp"

namespace pipescan::deploy {

// The pairs of `site_yml`, each folder a deployment and both of one pipe_id. Throws
// DataError(pipescan.yml, line, what) otherwise.
std::vector<ComparePair> compare_pairs(const std::string& site_yml);

// Writes compare_pairs(site_yml) to `pairs_out`, one `<pre> <post>` line each. Returns them.
std::vector<ComparePair> run_pipescan_pairs(const std::string& site_yml, const std::string& pairs_out);

}  // namespace pipescan::deploy
