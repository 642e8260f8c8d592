// ingest: robot logs (ROS 1 bags, ROS 2 MCAP and .db3 bags) -> a deployment folder.
#include "pipescan/cli/harness.hpp"
#include "pipescan/ingest/ingest.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  ingest::IngestOptions opt;
  cli::ToolSpec spec{"ingest",
                     "Convert robot logs (ROS 1 bags, ROS 2 MCAP or .db3 bags; several files = one run) or a CCTV "
                     "video (MP4, AVI, MKV) into a deployment folder.",
                     {{"bags", "bag files of one run (.bag, .mcap, .db3), in order; or one video file",
                       cli::PathRole::Input, /*many=*/true},
                      {"deployment", "output deployment folder (must be empty or absent unless --force)",
                       cli::PathRole::OutputDir}},
                     "Streams the bags: images to frames/{left,right,rgb}/NNNNNN.png (stereo pairs matched by stamp, "
                     "renumbered from 0) with frames/frames.csv, CameraInfo to calib/stereo.yml (or --calib), "
                     "odometry/*.csv, rfid/reads.csv and deployment.yml (--template, its date the bag's). One clock: "
                     "header stamps (receive time where zero), t_s = 0 at the earliest message. Topics by "
                     "--topic-map or by type and name (docs/ingest.md). The folder is assembled as "
                     "<deployment>.partial and renamed when complete. A video (told by its first bytes) becomes a mono "
                     "deployment: its frames to frames/left/ by presentation time, --calib (mono) required, the distance "
                     "from --counter or from the on-screen counter in --overlay-box (tesseract).",
                     {{"topic-map", cli::PathRole::Input},
                      {"template", cli::PathRole::Input},
                      {"calib", cli::PathRole::Input},
                      {"rfid-csv", cli::PathRole::Input},
                      {"counter", cli::PathRole::Input}},
                     /*publish_at_end=*/false};
  return cli::run(
      argc, argv, spec, [&](cli::OptionSet& set) { opt.register_options(set); },
      [&](const cli::Invocation& inv) {
        const std::string& out = inv.arg("deployment");
        const std::vector<std::string>& bags = inv.args("bags");
        nlohmann::json summary = ingest::run_ingest(bags, out, opt);
        inv.write_sidecar(out + "/deployment.yml", bags, {{"summary", summary}});
        return cli::kExitOk;
      });
}
