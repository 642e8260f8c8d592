// undistort: the IR pair's rectification as a file, rectified images and point-level undistortion (docs/profiling.md).
#include "pipescan/cli/harness.hpp"
#include "pipescan/profile/undistort.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  profile::UndistortOptions opt;
  cli::ToolSpec spec{"undistort",
                     "Rectification of the IR pair (cv::stereoRectify, the one triangulate uses) as rectification.yml; "
                     "rectified images with --images, undistorted RGB with --rgb, point-level mapping with --points.",
                     {{"deployment", "deployment folder (input: calib/stereo.yml; frames/ with --images)",
                       cli::PathRole::Deployment},
                      {"out-dir", "output folder: rectification.yml (+ .meta.json), left/ right/ rgb/, points_rectified.csv",
                       cli::PathRole::OutputDir}},
                     "Everything is checked before any output: the calibration (lens models invertible over the image, "
                     "a horizontal pair), frames.csv against frames/, image sizes, the --points CSV. Missing or "
                     "unreadable frames are skipped and named (all of them skipped is an error). rectification.yml is "
                     "published last. Files and columns in docs/layout.md.",
                     {{"points", cli::PathRole::Input}}};
  return cli::run(
      argc, argv, spec, [&](cli::OptionSet& set) { opt.register_options(set); },
      [&](const cli::Invocation& inv) {
        const std::string& out = inv.arg("out-dir");
        nlohmann::json summary = profile::run_undistort(inv.arg("deployment"), out, opt);
        std::vector<std::string> inputs = {inv.arg("deployment")};
        if (!opt.points.empty()) {
          inputs.push_back(opt.points);
          inv.write_sidecar(out + "/points_rectified.csv", inputs, {{"summary", summary}});
        }
        inv.write_sidecar(out + "/rectification.yml", inputs, {{"summary", summary}});
        return cli::kExitOk;
      });
}
