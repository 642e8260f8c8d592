#include "pipescan/rfid/gp_plot.hpp"

#include <cmath>
#include <filesystem>
#include <map>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/plot/chart.hpp"

namespace pipescan::rfid {

int plot_gp_model(const GpModel& model, const std::vector<std::string>& deployments, const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw DataError(dir, "a folder for the plots (" + ec.message() + ")");
  // Training reads per channel (as gptrain saw them; outliers included, they are what one inspects).
  struct Pts {
    std::vector<double> x, rssi, phase, pred_phase_x, pred_phase;
  };
  std::vector<Pts> pts(static_cast<size_t>(model.channel_count()));
  for (const std::string& d : deployments) {
    std::vector<deploy::RfidRead> reads;
    const std::vector<double> ch = read_chainages(deploy::Deployment::open(d), reads);
    for (size_t i = 0; i < reads.size(); ++i) {
      const int c = model.channel(reads[i].epc, reads[i].antenna);
      if (c < 0 || !std::isfinite(ch[i])) continue;
      Pts& p = pts[static_cast<size_t>(c)];
      p.x.push_back(ch[i]);
      p.rssi.push_back(reads[i].rssi_dbm);
      p.phase.push_back(reads[i].phase_rad);
      const SignalPrediction sp =
          model.predict(c, ch[i], std::isfinite(reads[i].freq_khz) ? reads[i].freq_khz : 0.0);
      if (sp.has_phase) {
        p.pred_phase_x.push_back(ch[i]);
        p.pred_phase.push_back(sp.phase_mean_rad);
      }
    }
  }
  int written = 0;
  for (int c = 0; c < model.channel_count(); ++c) {
    const ChannelFit& f = model.fits()[static_cast<size_t>(c)];
    const Pts& p = pts[static_cast<size_t>(c)];
    const std::string stem = dir + "/" + f.epc + "_a" + std::to_string(f.antenna);
    plot::Series reads{"reads", p.x, p.rssi, plot::SeriesStyle::Points, 0, 2};
    plot::Series mean{"GP mean", {}, {}, plot::SeriesStyle::Line, 1, 2};
    plot::Series lo{"+-2 sigma (one read)", {}, {}, plot::SeriesStyle::Line, 7, 1}, hi{"", {}, {}, plot::SeriesStyle::Line, 7, 1};
    const double step = std::max(model.grid_step_m(), (f.hi_m - f.lo_m) / 2000);
    for (double x = f.lo_m; x <= f.hi_m; x += step) {
      const SignalPrediction sp = model.predict(c, x, 0);
      if (!sp.in_support) continue;
      const double s = std::sqrt(sp.rssi_var_db2);
      mean.x.push_back(x);
      mean.y.push_back(sp.rssi_mean_dbm);
      lo.x.push_back(x);
      lo.y.push_back(sp.rssi_mean_dbm - 2 * s);
      hi.x.push_back(x);
      hi.y.push_back(sp.rssi_mean_dbm + 2 * s);
    }
    plot::ChartSpec spec;
    char title[256];
    std::snprintf(title, sizeof title, "%s antenna %d: RSSI, %ld reads, %ld outliers, l = %.3f m, sigma_f = %.2f dB, sigma_n = %.2f dB, RMS %.2f dB",
                  f.epc.c_str(), f.antenna, f.n_reads, f.n_outliers, f.hyper.length_m, f.hyper.sigma_f,
                  f.hyper.sigma_n, f.rms_residual_db);
    spec.title = title;
    spec.x_label = "chainage (m)";
    spec.y_label = "RSSI (dBm)";
    if (!p.x.empty()) {
      plot::write_line_chart(stem + "_rssi.png", spec, {reads, lo, hi, mean});
      ++written;
    }
    if (f.phase.ok && !p.pred_phase.empty()) {
      plot::ChartSpec ps;
      std::snprintf(title, sizeof title, "%s antenna %d: phase, map circular RMS %.3f rad (kappa %.3f, x0 %.3f m)",
                    f.epc.c_str(), f.antenna, f.phase.circ_rms_rad, f.phase.kappa, f.phase.x0_m);
      ps.title = title;
      ps.x_label = "chainage (m)";
      ps.y_label = "phase (rad)";
      ps.y_min = 0;
      ps.y_max = 2 * 3.14159265358979323846;
      plot::write_line_chart(stem + "_phase.png", ps,
                               {{"reads", p.x, p.phase, plot::SeriesStyle::Points, 0, 2},
                                {"map at the read's carrier", p.pred_phase_x, p.pred_phase, plot::SeriesStyle::Points, 1, 1}});
      ++written;
    }
  }
  return written;
}

}  // namespace pipescan::rfid
