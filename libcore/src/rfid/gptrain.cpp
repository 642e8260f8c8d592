// gptrain's tool side (rfid/gptrain.hpp): its flags, the training (gp_train.cpp), the model file,
// the charts (gp_plot.cpp) and the report (stderr).
#include "pipescan/rfid/gptrain.hpp"

#include <cstdio>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/log.hpp"
#include "pipescan/rfid/gp_plot.hpp"

namespace pipescan::rfid {

using json = nlohmann::json;

void GpTrainOptions::register_options(cli::OptionSet& set) {
  set.add("min-reads", min_reads, "reads", "channels (EPC, antenna) with fewer reads get no GP (listed)", 3, 1000000);
  set.add("max-points", max_points, "points",
          "reads are averaged in equal chainage bins to at most this many GP points per channel (keeps the "
          "cost per channel bounded)",
          10, 5000);
  set.add("outlier-sigma", outlier_sigma, "sigma",
          "reads beyond this many predictive standard deviations of the first fit are dropped, then refit", 1.0, 100.0);
  set.add("grid-step-mm", grid_step_mm, "mm", "chainage step of the prediction tables (linear interpolation)", 0.1,
          100.0);
  set.flag("no-phase", no_phase, "RSSI only: fit no phase maps");
  set.add("threads", threads, "", "channels fitted in parallel (0: one per core)", 0, 256);
  set.add("max-iterations", max_iterations, "iterations", "LBFGS iterations per start of the hyperparameter search", 1,
          100000);
  set.add("holdout", holdout, "",
          "a run not trained on (with odometry/laser.csv): report RSSI and phase residuals of its reads against the model");
  set.add("plot", plot_dir, "", "folder for PNG charts, measured vs fitted RSSI (and phase) per channel");
}

nlohmann::json run_gptrain(const std::vector<std::string>& deployments, const std::string& model_out,
                           const GpTrainOptions& opt) {
  TrainResult res = train_gp_model(deployments, opt);
  if (!opt.holdout.empty()) {
    res.summary["holdout"] = evaluate_gp_model(res.model, opt.holdout);
    const json& h = res.summary["holdout"];
    auto num = [](const json& v) { return v.is_null() ? std::string("-") : std::to_string(v.get<double>()); };
    log::info("holdout " + opt.holdout + ": " + std::to_string(h["in_support_reads"].get<long>()) + " of " +
              std::to_string(h["reads"].get<long>()) + " reads in support, RSSI residual RMS " + num(h["rssi_rms_db"]) +
              " dB (" + num(h["rssi_z_rms"]) + " sigma), phase circular RMS " + num(h["phase_circ_rms_rad"]) +
              " rad over " + std::to_string(h["phase_reads"].get<long>()) + " reads");
  }
  res.model.save(model_out);
  if (!opt.plot_dir.empty()) {
    const int n = plot_gp_model(res.model, deployments, opt.plot_dir);
    log::info(std::to_string(n) + " charts -> " + opt.plot_dir);
  }
  // The per-channel table is a report for the reader, not data (the model file has the fits):
  // info lines on stderr, silent with -q.
  char line[256];
  std::snprintf(line, sizeof line, "%-26s %3s %6s %5s %5s %8s %8s %8s %10s %8s %8s", "epc", "ant", "reads", "outl", "pts",
                "sf_db", "len_m", "sn_db", "lml", "rms_db", "ph_rad");
  log::info(line);
  for (const ChannelFit& f : res.model.fits()) {
    char ph[32] = "-";
    if (f.phase.ok) std::snprintf(ph, sizeof ph, "%.3f", f.phase.circ_rms_rad);
    std::snprintf(line, sizeof line, "%-26s %3d %6ld %5ld %5zu %8.3f %8.4f %8.3f %10.2f %8.3f %8s", f.epc.c_str(),
                  f.antenna, f.n_reads, f.n_outliers, f.data.size(), f.hyper.sigma_f, f.hyper.length_m,
                  f.hyper.sigma_n, f.lml, f.rms_residual_db, ph);
    log::info(line);
  }
  const json& s = res.summary;
  std::string phs = s["phase_circ_rms_rad"].is_null() ? "no phase" : "phase circular RMS " + std::to_string(s["phase_circ_rms_rad"].get<double>()) + " rad";
  log::info(std::to_string(s["channels"].get<int>()) + " channels, " + std::to_string(s["reads"].get<long>()) +
            " reads, " + std::to_string(s["outliers"].get<long>()) + " outliers, RSSI residual RMS " +
            std::to_string(s["rms_residual_db"].get<double>()) + " dB, " + phs + ", " +
            std::to_string(s["skipped_channels"].size()) + " channels without GP -> " + model_out);
  nlohmann::json summary = res.summary;
  summary.erase("per_channel");  // in the model file already
  return summary;
}

}  // namespace pipescan::rfid
