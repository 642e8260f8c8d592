// viewer: one self-contained HTML page to inspect a deployment in a browser (docs/viewer.md).
#include "pipescan/cli/harness.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/view/viewer.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  view::ViewerOptions opt;
  cli::ToolSpec spec{
      "viewer",
      "Writes one self-contained HTML page to inspect a deployment offline in a browser: the wall in 3-D, the "
      "unrolled heat map with a chainage cursor, the cross-section and the IR and RGB frames at the cursor, the "
      "defects, the pose source; with a compare folder (align-scans) the pre/post pair and the liner thickness.",
      {{"deployment", "deployment folder (input: deployment.yml, calib/stereo.yml, frames/; its derived/ outputs: "
                      "rings/rings.csv and profiles.csv, defects.json, poses/trajectory.csv)",
        cli::PathRole::Deployment},
       {"[compare-dir] viewer.html", "optional align-scans output folder (input: align.json, difference.csv), then "
                                     "the output page (+ .meta.json sidecar)",
        cli::PathRole::None, true}},
      "The page holds three.js (Debian's libjs-three, inlined), its script and every datum (base64 typed arrays, "
      "frames as reduced JPEGs); its Content-Security-Policy forbids any network access. No rings: exit 1, no page.",
      {{"derived-dir", cli::PathRole::DerivedInput}, {"three-js", cli::PathRole::Input}}};
  return cli::run(
      argc, argv, spec, [&](cli::OptionSet& set) { opt.register_options(set); },
      [&](const cli::Invocation& inv) {
        const std::vector<std::string>& rest = inv.args("[compare-dir] viewer.html");
        if (rest.size() > 2) throw UsageError("unexpected argument '" + rest[2] + "' (viewer <deployment> [<compare-dir>] <viewer.html>)");
        const std::string compare = rest.size() == 2 ? rest[0] : std::string();
        const std::string& out = rest.back();
        std::vector<cli::PathArg> paths = {{"deployment", inv.arg("deployment"), cli::PathRole::Deployment},
                                           {"viewer.html", out, cli::PathRole::Output}};
        // The page may go into the compare folder (beside compare-report's), not over its files.
        if (!compare.empty()) paths.push_back({"compare-dir", compare, cli::PathRole::DerivedInput});
        if (!opt.derived_dir.empty()) paths.push_back({"--derived-dir", opt.derived_dir, cli::PathRole::DerivedInput});
        paths.push_back({"--three-js", opt.three_js, cli::PathRole::Input});
        cli::check_paths(paths);
        view::ViewerResult r = view::run_viewer(inv.arg("deployment"), compare, out, opt);
        inv.write_sidecar(out, r.inputs, {{"summary", r.summary}});
        return cli::kExitOk;
      });
}
