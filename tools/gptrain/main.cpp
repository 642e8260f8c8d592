// gptrain: the RFID measurement model (GP of RSSI and a phase map per EPC and antenna) from training runs.
#include "pipescan/cli/harness.hpp"
#include "pipescan/rfid/gptrain.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  rfid::GpTrainOptions opt;
  cli::ToolSpec spec{"gptrain",
                     "RFID measurement model from training runs: one Gaussian process of RSSI against chainage per "
                     "(EPC, antenna) (SE kernel + noise, hyperparameters by maximum marginal likelihood), outlier "
                     "rejection, and a circular phase map per channel.",
                     {{"training-deployment", "training deployment folder(s) (input: odometry/laser.csv, rfid/reads.csv, "
                                              "optional rfid/tags.csv); several runs are merged",
                       cli::PathRole::Deployment, true},
                      {"model-out", "output model file (JSON, format pipescan-rfid-gp-model, + .meta.json sidecar)",
                       cli::PathRole::Output}},
                     "Chainage of a read: laser distance interpolated at its time, start_chainage_m + direction * "
                     "distance. Reads of EPCs not in rfid/tags.csv (when present) are ignored. Logs the per-channel "
                     "fit table on stderr (not with -q). Method and accuracy in docs/rfid-gp.md.",
                     {{"holdout", cli::PathRole::Deployment}, {"plot", cli::PathRole::OutputDir}}};
  return cli::run(
      argc, argv, spec, [&](cli::OptionSet& set) { opt.register_options(set); },
      [&](const cli::Invocation& inv) {
        const std::vector<std::string>& runs = inv.args("training-deployment");
        const std::string& out = inv.arg("model-out");
        const nlohmann::json summary = rfid::run_gptrain(runs, out, opt);
        inv.write_sidecar(out, runs, {{"summary", summary}});
        return cli::kExitOk;
      });
}
