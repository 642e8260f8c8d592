// defects: defect table, unmeasured areas and ovality from raycast's ring profiles (docs/defects.md).
#include "pipescan/cli/harness.hpp"
#include "pipescan/map/defects.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  map::DefectsToolOptions opt;
  cli::ToolSpec spec{"defects",
                     "Finds defects on the unrolled wall (noise-scaled hysteresis threshold, wrap-around components), "
                     "lists unmeasured areas, and measures ovality per ring and per metre.",
                     {{"deployment", "deployment folder (input: deployment.yml)", cli::PathRole::Deployment},
                      {"rings-dir", "raycast's output folder (input: rings.csv, profiles.csv)",
                       cli::PathRole::DerivedInput},
                      {"out-dir", "output folder (usually <deployment>/derived): defects.csv, defects.json, "
                                  "ovality.csv, ovality_per_m.csv (+ .meta.json sidecars)", cli::PathRole::OutputDir}},
                     "Sign: deviation = radius - baseline; negative = inward (into the bore, a bulge), positive = "
                     "outward (a dimple). Every output is published atomically, defects.json last. Method, type and "
                     "severity rules, accuracy: docs/defects.md."};
  return cli::run(
      argc, argv, spec, [&](cli::OptionSet& set) { opt.register_options(set); },
      [&](const cli::Invocation& inv) {
        const std::string& rings = inv.arg("rings-dir");
        map::DefectsToolResult r = map::run_defects(inv.arg("deployment"), rings, inv.arg("out-dir"), opt);
        const std::vector<std::string> inputs = {inv.arg("deployment"), rings + "/rings.csv", rings + "/profiles.csv"};
        for (const std::string& out : r.outputs) inv.write_sidecar(out, inputs, {{"summary", r.summary}});
        return cli::kExitOk;
      });
}
