// align-scans: two scans of one pipe in one frame, and their difference (docs/align.md).
#include "pipescan/align/align_scans.hpp"
#include "pipescan/cli/harness.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  align::AlignOptions opt;
  cli::ToolSpec spec{"align-scans",
                     "Puts scan b of a pipe into scan a's frame (best pose source, then correlation of the deviation "
                     "grids and ICP on the clouds) and maps their difference: for pre/post the liner thickness.",
                     {{"deployment-a", "scan a (e.g. pre-lining): deployment folder with derived/rings/",
                       cli::PathRole::Deployment},
                      {"deployment-b", "scan b (e.g. post-lining): deployment folder with derived/rings/",
                       cli::PathRole::Deployment},
                      {"out-dir", "output folder: align.json, difference.{csv,exr,ply,vtk}, difference/sheet_NNN.png, "
                                  "per_metre.csv, thin_spots.csv, defect_changes.csv, thumbs/ (+ .meta.json sidecars)",
                       cli::PathRole::OutputDir}},
                     "Pose source per scan: --poses-a/-b, else <derived>/poses/pf.csv, slam.csv, else the wheel encoder. "
                     "Scans of different pipe_id are refused unless --force. Method, outputs and accuracy: docs/align.md.",
                     {{"derived-a", cli::PathRole::DerivedInput},
                      {"derived-b", cli::PathRole::DerivedInput},
                      {"poses-a", cli::PathRole::Input},
                      {"poses-b", cli::PathRole::Input}}};
  return cli::run(
      argc, argv, spec, [&](cli::OptionSet& set) { opt.register_options(set); },
      [&](const cli::Invocation& inv) {
        align::AlignResult r = align::run_align_scans(inv.arg("deployment-a"), inv.arg("deployment-b"), inv.arg("out-dir"), opt);
        for (const std::string& out : r.outputs) inv.write_sidecar(out, r.inputs, {{"summary", r.summary["transform"]}});
        return cli::kExitOk;
      });
}
