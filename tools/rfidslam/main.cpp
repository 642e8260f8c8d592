// rfidslam: RFID graph-SLAM in unknown terrain: robot trajectory and tag map (docs/rfid-slam.md).
#include "pipescan/cli/harness.hpp"
#include "pipescan/rfid/rfidslam.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  rfid::SlamOptions opt;
  cli::ToolSpec spec{
      "rfidslam",
      "RFID SLAM in unknown terrain: robot chainage over time and every tag's chainage from a 1-D pose graph (Ceres) "
      "with windowed-NCC signal matches against a lab-trained model.",
      {{"deployment", "deployment folder (input: deployment.yml, rfid/reads.csv, odometry/cmd.csv; optional "
                      "rfid/tags.csv as tag priors, odometry/encoder.csv with --encoder)",
        cli::PathRole::Deployment},
       {"lab-model", "lab-trained measurement model (input): a lab deployment folder with known tags (kernel-smoothed RSSI), or a gptrain model file",
        cli::PathRole::Input},
       {"poses-out", "pose CSV t_s,chainage_m,std_m at the keyframes (output)", cli::PathRole::Output},
       {"tags-out", "tag map CSV epc,chainage_m,std_m, readable as rfid/tags.csv (output)", cli::PathRole::Output}},
      "Method, accuracy and limits in docs/rfid-slam.md. A tag map from a previous run can be given with --tag-prior "
      "(or handed to pflocalise as its rfid/tags.csv).",
      {{"tag-prior", cli::PathRole::Input, {"auto", "none"}},
       {"handover-model", cli::PathRole::Output},
       {"matches", cli::PathRole::Output},
       {"plot", cli::PathRole::Output, {"auto", "none"}}}};
  return cli::run(
      argc, argv, spec, [&](cli::OptionSet& set) { opt.register_options(set); },
      [&](const cli::Invocation& inv) {
        const rfid::RfidSlamRun r =
            rfid::run_rfidslam(inv.arg("deployment"), inv.arg("lab-model"), inv.arg("poses-out"), inv.arg("tags-out"), opt);
        for (const std::string& out : r.outputs) inv.write_sidecar(out, r.inputs, {{"summary", r.summary}});
        return cli::kExitOk;
      });
}
