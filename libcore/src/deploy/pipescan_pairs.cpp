#include "pipescan/deploy/pipescan_pairs.hpp"

#include <filesystem>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/io/atomic_file.hpp"

namespace pipescan::deploy {

namespace fs = std::filesystem;

std::vector<ComparePair> compare_pairs(const std::string& site_yml) {
  const SiteConfig site = read_site_config(site_yml);
  for (const ComparePair& c : site.compare) {
    std::string ids[2];
    for (int k = 0; k < 2; ++k) {
      const std::string& dir = k ? c.post : c.pre;
      if (!fs::is_regular_file(fs::path(dir) / "deployment.yml"))
        throw DataError(site_yml, c.line, std::string(k ? "post" : "pre") + ": '" + dir + "' is not a deployment folder (no deployment.yml)");
      ids[k] = read_deployment_yml((fs::path(dir) / "deployment.yml").string()).pipe_id;
    }
    if (ids[0] != ids[1])
      throw DataError(site_yml, c.line, "compare: '" + c.pre + "' is pipe '" + ids[0] + "' and '" + c.post + "' pipe '" +
                                            ids[1] + "': a comparison is of two scans of one pipe");
  }
  return site.compare;
}

std::vector<ComparePair> run_pipescan_pairs(const std::string& site_yml, const std::string& pairs_out) {
  const std::vector<ComparePair> pairs = compare_pairs(site_yml);
  std::string text;
  for (const ComparePair& c : pairs) text += c.pre + " " + c.post + "\n";
  io::AtomicFile out(pairs_out, true);
  out.write(text);
  out.commit();
  return pairs;
}

}  // namespace pipescan::deploy
