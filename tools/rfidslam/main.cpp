// rfidslam: RFID graph-SLAM in unknown terrain: robot trajectory and tag map (docs/rfid-slam.md).
#include "pipescan/cli/harness.hpp"
#include "pipescan/rfid/slam.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  rfid::SlamOptions opt;
  std::string plot = "auto";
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
      argc, argv, spec,
      [&](cli::OptionSet& set) {
        opt.register_options(set);
        set.add("plot", plot, "",
                "diagnostic PNG of the matches along the pipe: auto (<poses-out without .csv>.matches.png), none, or a "
                "path");
      },
      [&](const cli::Invocation& inv) {
        const std::string& poses = inv.arg("poses-out");
        std::string png = plot;
        if (plot == "auto") {
          png = poses;
          if (png.size() > 4 && png.compare(png.size() - 4, 4, ".csv") == 0) png.resize(png.size() - 4);
          png += ".matches.png";
        } else if (plot == "none") {
          png.clear();
        }
        nlohmann::json summary =
            rfid::run_rfidslam(inv.arg("deployment"), inv.arg("lab-model"), poses, inv.arg("tags-out"), png, opt);
        std::vector<std::string> inputs = {inv.arg("deployment"), inv.arg("lab-model")};
        if (!summary["tag_prior_file"].get<std::string>().empty())
          inputs.push_back(summary["tag_prior_file"].get<std::string>());
        inv.write_sidecar(poses, inputs, {{"summary", summary}});
        inv.write_sidecar(inv.arg("tags-out"), inputs, {{"summary", summary}});
        if (!png.empty()) inv.write_sidecar(png, inputs, {{"summary", summary}});
        if (!opt.handover_model.empty()) inv.write_sidecar(opt.handover_model, inputs, {{"summary", summary}});
        return cli::kExitOk;
      });
}
