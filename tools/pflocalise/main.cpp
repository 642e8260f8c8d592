// pflocalise: the robot's chainage over time from RFID reads and a measurement model, by a
// particle filter (docs/rfid-localisation.md).
#include "pipescan/cli/harness.hpp"
#include "pipescan/rfid/pflocalise.hpp"
#include "pipescan/sim/oracle_model.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  rfid::PfOptions opt;
  cli::ToolSpec spec{"pflocalise",
                     "RFID localisation in known terrain: a 1-D particle filter over chainage weighting each read by the "
                     "measurement model's RSSI and phase likelihoods (thesis ch. 3, eq. 3.1-3.7).",
                     {{"deployment", "deployment folder (input: deployment.yml, rfid/reads.csv; odometry/cmd.csv and "
                                     "odometry/encoder.csv when present)",
                       cli::PathRole::Deployment},
                      {"model", "measurement model (input): a gptrain model file, or a pipesim deployment folder whose "
                                "truth/ gives the simulator's noise-free signal (oracle)",
                       cli::PathRole::Input},
                      {"poses-out", "output pose file t_s,chainage_m,std_m (+ .meta.json sidecar), e.g. derived/poses/pf.csv",
                       cli::PathRole::Output}},
                     "Reads are processed in time order; reads of EPCs the model does not know are ignored and counted. "
                     "The filter's rows are then smoothed with odometry/encoder.csv (--smooth rts) when it exists. "
                     "Also writes the encoder-only track (--encoder-out, default encoder.csv beside poses-out) when the "
                     "deployment has odometry/encoder.csv. Method and accuracy in docs/rfid-localisation.md.",
                     {{"tag-map", cli::PathRole::Input}, {"encoder-out", cli::PathRole::Output, {"-"}}}};
  return cli::run(
      argc, argv, spec, [&](cli::OptionSet& set) { opt.register_options(set); },
      [&](const cli::Invocation& inv) {
        const std::string& out = inv.arg("poses-out");
        // A folder as the model: the simulator's oracle of a pipesim deployment.
        const rfid::PflocaliseRun r =
            rfid::run_pflocalise(inv.arg("deployment"), inv.arg("model"), out, opt, sim::load_oracle_model);
        // The encoder track's sidecar first: pf.csv's is the last file written (the pipeline's target).
        if (!r.encoder_poses.empty()) inv.write_sidecar(r.encoder_poses, {inv.arg("deployment")}, {{"summary", r.encoder_summary}});
        inv.write_sidecar(out, {inv.arg("deployment"), inv.arg("model")}, {{"summary", r.summary}});
        return cli::kExitOk;
      });
}
