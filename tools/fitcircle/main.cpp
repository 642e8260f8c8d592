// fitcircle: the laser ring's circle in every left IR frame (thesis eq. 2.7-2.15 and better).
#include "pipescan/cli/harness.hpp"
#include "pipescan/profile/fitcircle.hpp"

int main(int argc, char** argv) {
  using namespace pipescan;
  profile::FitcircleOptions opt;
  cli::ToolSpec spec{"fitcircle", "Fit the laser ring's circle in every left IR frame of a deployment.",
                     {{"deployment", "deployment folder (input)", cli::PathRole::Deployment},
                      {"circles", "output CSV: frame,t_s,method,xc_px,yc_px,r_px,rms_px,ok", cli::PathRole::Output}}};
  return cli::run(
      argc, argv, spec, [&](cli::OptionSet& set) { opt.register_options(set); },
      [&](const cli::Invocation& inv) {
        profile::run_fitcircle(inv.arg("deployment"), inv.arg("circles"), opt);
        inv.write_sidecar(inv.arg("circles"), {inv.arg("deployment")});
        return cli::kExitOk;
      });
}
