#pragma once
// gptrain's measurement model (docs/rfid-gp.md): one GP per (EPC, antenna) channel of RSSI against
// chainage, fitted on training runs with laser ground truth, and a per-channel phase map.
// The model file (JSON, format "pipescan-rfid-gp-model", version 1) holds the hyperparameters and
// the (binned) training points, so loading rebuilds every GP exactly and tabulates it on a fine
// chainage grid: predict() is then an O(1) table lookup with linear interpolation.
#include <nlohmann/json.hpp>
#include <map>
#include <string>
#include <vector>

#include "pipescan/rfid/gp.hpp"
#include "pipescan/rfid/signal_model.hpp"

namespace pipescan::cli {
class OptionSet;
}
namespace pipescan::deploy {
class Deployment;
struct RfidRead;
}

namespace pipescan::rfid {

inline constexpr const char* kGpModelFormat = "pipescan-rfid-gp-model";
inline constexpr int kGpModelVersion = 1;

// Phase map of one channel (docs/rfid-gp.md#phase). The read phase is dominated by the round trip,
// 2 beta(f) |d| plus cable and chip terms; it is demodulated by
//   D(x, f) = kappa k0 |x - x0| + (f - f0) (a + b |x - x0|)      (f in MHz, k0 = 2 pi f0 / c)
// (kappa = 2 beta / k, x0 the chainage where the antenna passes the tag, a the cable/port delay,
// b the round trip's group delay), and psi = phase - D is smoothed as a circular quantity by two
// GPs on cos psi and sin psi with shared hyperparameters and zero mean (far from the data the
// resultant falls to 0: no phase information). Predicted phase = arg(cos, sin) + D.
struct PhaseFit {
  bool ok = false;
  double kappa = 2, x0_m = 0, a_rad_per_mhz = 0, b_rad_per_mhz_m = 0;
  double f0_khz = 915000;
  GpHyper hyper;                 // of the cos/sin GPs
  GpData cos_data, sin_data;     // binned training points (same x and count)
  double resultant_min = 0.2;    // below this smoothed resultant length the map says "no phase" there
  // summary
  double pair_coherence = 0;     // mean cos of demodulated phase differences of close reads
  double circ_rms_rad = 0;       // circular RMS of training reads against the map
  double demod(double x_m, double freq_khz) const;
};

struct ChannelFit {
  std::string epc;
  int antenna = 1;
  double tag_chainage_m = 0;     // NaN when no training run listed the tag
  double lo_m = 0, hi_m = 0;     // support (training reads' chainage span)
  // RSSI GP
  GpHyper hyper;
  double mean_dbm = 0;           // constant mean
  GpData data;                   // binned training points (after outlier rejection)
  double lml = 0;                // log marginal likelihood of `data` at `hyper`
  // summary
  long n_reads = 0, n_outliers = 0;
  double rms_residual_db = 0;    // kept reads against the predictive mean
  PhaseFit phase;
};

class GpModel : public SignalModel {
 public:
  // Reads and validates a model file; rebuilds and tabulates every channel. Throws DataError naming
  // the file (another format or version, missing keys, inconsistent arrays).
  static GpModel load(const std::string& path);
  // Builds from fits (gptrain), tabulating as load() would.
  static GpModel from_fits(std::vector<ChannelFit> fits, double grid_step_m, nlohmann::json provenance);

  nlohmann::json to_json() const;
  void save(const std::string& path) const;  // atomic

  // The same signal patterns moved onto other tag positions: each channel's chainages (tag,
  // support, training points, phase centre) shifted by (tag_chainage_m[EPC] - its tag chainage), so
  // a model trained in the lab describes the same tags placed elsewhere (rfidslam's solved map, a
  // surveyed tag list). EPC keys upper-case; channels whose EPC is not listed or that have no tag
  // chainage are dropped. `note` is recorded in the provenance ("moved_onto_tags"), the source's
  // pipe id too ("moved_from_pipe_id"); the moved model has no pipe id until the caller sets the
  // pipe whose tags these are.
  GpModel moved_onto_tags(const std::map<std::string, double>& tag_chainage_m, const std::string& note) const;

  int channel(const std::string& epc, int antenna) const override;
  int channel_count() const override { return static_cast<int>(fits_.size()); }
  std::string channel_epc(int c) const override { return fits_.at(static_cast<size_t>(c)).epc; }
  int channel_antenna(int c) const override { return fits_.at(static_cast<size_t>(c)).antenna; }
  std::pair<double, double> support_m(int c) const override;
  double tag_chainage_m(int c) const override { return fits_.at(static_cast<size_t>(c)).tag_chainage_m; }
  SignalPrediction predict(int c, double chainage_m, double freq_khz) const override;

  const std::vector<ChannelFit>& fits() const { return fits_; }
  double grid_step_m() const { return step_m_; }
  // The pipe the model describes: deployment.yml's pipe_id of its training runs (the file's
  // "pipe_id"); "" for a file without one. pflocalise refuses a model of another pipe.
  const std::string& pipe_id() const { return pipe_id_; }
  void set_pipe_id(std::string id) { pipe_id_ = std::move(id); }

 private:
  // One grid point: RSSI mean (dBm) and predictive variance incl. noise (dB^2); the demodulated
  // phase's circular mean (rad) and wrapped-normal variance (-2 ln R; < 0: no phase there).
  // Interleaved so that a lookup touches one or two cache lines.
  struct Cell {
    float mean, var, psi, pvar;
  };
  struct Table {
    double lo = 0;
    std::vector<Cell> cells;
  };
  void tabulate();
  std::vector<ChannelFit> fits_;
  std::vector<Table> tables_;
  std::map<std::pair<std::string, int>, int> index_;
  double step_m_ = 0.0025;
  nlohmann::json provenance_;
  std::string pipe_id_;
};

// ---------- training (the gptrain tool around it: rfid/gptrain.hpp) ----------
struct GpTrainOptions {
  int min_reads = 30;               // channels with fewer reads get no GP (said)
  int max_points = 400;             // reads binned along the chainage to at most this many GP points
  double outlier_sigma = 3.5;       // reads beyond this many predictive sigmas are dropped, then refit
  double grid_step_mm = 2.5;        // tabulation step of the loaded model
  bool no_phase = false;            // RSSI only
  std::string plot_dir;             // PNG measured vs fitted per channel
  std::string holdout;              // a run not trained on: report how well the model predicts it
  int max_iterations = 200;         // LBFGS iterations per start
  int threads = 0;                  // channels fitted in parallel (0: one per core)

  void register_options(cli::OptionSet& set);  // the tool's flags (rfid/gptrain.cpp)
};

// Chainage of every read of a training run (laser.csv interpolated) and the fits of all channels of
// all runs merged. Returns the fit summary (also written into the model file).
struct TrainResult {
  GpModel model;
  nlohmann::json summary;
};
TrainResult train_gp_model(const std::vector<std::string>& deployments, const GpTrainOptions& opt);

// A run's reads and their chainage (laser.csv interpolated at t_s; start_chainage_m + direction *
// distance; NaN outside the laser log's time span). Requires odometry/laser.csv and rfid/reads.csv.
std::vector<double> read_chainages(const deploy::Deployment& dep, std::vector<deploy::RfidRead>& reads);

// A run's reads against the model (chainage from its laser.csv): RSSI residual RMS and RMS of the
// residual in predictive sigmas over reads in support, circular RMS of the phase where the model has
// phase, and the counts.
nlohmann::json evaluate_gp_model(const GpModel& model, const std::string& deployment);

}  // namespace pipescan::rfid
