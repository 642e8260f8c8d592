#pragma once
// rfidslam's stages as slam.cpp (the run), slam_match.cpp (signal matching: one window, one round) and
// slam_graph.cpp (the Ceres pose graph) share them. Private to libcore/src/rfid: the API is
// pipescan/rfid/slam.hpp.
#include <algorithm>
#include <cstddef>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "pipescan/rfid/signal_model.hpp"
#include "pipescan/rfid/slam.hpp"

namespace ceres {
class Problem;
}

namespace pipescan::rfid::slam_detail {

// ---- signal matching of one window (slam_match.cpp)

// A channel's signature against the robot-frame offset from the tag, clipped to the floor.
struct Signature {
  double lo = 0, step = 0.005;
  std::vector<double> v;
  double hi() const { return lo + double(v.size() - 1) * step; }
  double at(double o, double floor) const {
    const double u = (o - lo) / step;
    if (!(u >= 0 && u <= double(v.size() - 1))) return floor;
    const size_t i = std::min(size_t(u), v.size() - 2);
    const double f = u - double(i);
    return v[i] * (1 - f) + v[i + 1] * f;
  }
};

// The model's RSSI of channel `ch` tabulated against the offset o = lab_direction * (x - tag).
Signature make_signature(const SignalModel& m, int ch, int lab_direction, double floor);

struct NccResult {
  bool ok = false;
  double tau = 0, gamma = -2, eta = 0, margin = 0;
};

// Normalised cross-correlation of reads r_k (at robot-frame offsets tau + rel_k) with the
// signature, for tau on a grid in [a, b]; parabola through the peak.
NccResult ncc_search(const Signature& sig, const std::vector<double>& r, const std::vector<double>& rel, double a,
                     double b, double step, double floor, bool want_margin, bool detrend);

struct PhaseResult {
  bool ok = false;
  double tau = 0, coherence = -2;
  int reads = 0;
};

// Phase match of one window: the mean cos of (measured - predicted phase) over the reads with a
// phase prediction, for the offset tau on a grid in [a, b] (the model's phase at the read's own
// carrier: it hops over 50 channels). The phase advances ~2 beta = 30 rad/m, so the peak is sharp
// (a 1 cm shift costs 0.3 rad) but repeats every ~21 cm: the search stays within half a wrap of
// the RSSI solution.
PhaseResult phase_search(const SignalModel& m, int ch, double lab_tag, int lab_dir, const double* phase,
                         const double* freq, const std::vector<double>& rel, double a, double b, double step);

// ---- the pose graph (slam_graph.cpp)

// Keyframe interpolation: x(t) = (1 - w) x_j + w x_{j+1}.
struct Keyframes {
  double t0 = 0, dt = 0.25;
  size_t n = 0;
  void locate(double t, size_t& j, double& w) const {
    double u = (t - t0) / dt;
    u = std::clamp(u, 0.0, double(n - 1));
    j = std::min(size_t(u), n - 2);
    w = u - double(j);
  }
  double time(size_t j) const { return t0 + double(j) * dt; }
};

// The odometry at the keyframes: what the motion factors and scale variables are built from.
struct Odometry {
  Keyframes kf;
  double t0 = 0, t1 = 0;         // the run's time span (cmd.csv and the reads)
  std::vector<double> D, P, E;   // per keyframe: commanded signed travel, path length, encoder distance
  std::vector<int> seg;          // per keyframe interval: its odometry scale segment
  int n_seg = 0;
  std::vector<double> acc_var;   // per interval: extra motion variance where the speed steps
  double travel_m = 0;           // commanded path length of the run
};

// The estimate. The Ceres problem holds pointers into it: it stays in place while a Graph lives.
struct State {
  std::vector<double> x;                   // robot chainage per keyframe
  std::vector<double> tag;                 // tag chainages
  std::vector<double> kscale, kenc;        // odometry scale per segment: commanded speed, encoder
  std::vector<bool> tag_known;             // the tag has a value from matches
  // The field's signatures against the lab's: one stretch per run (the run's lining radius and
  // moisture move the modes' wavelengths; ~0.5 % between runs of one pipe). Field offset =
  // stretch * lab offset; the NCC works in lab units, the graph estimates the stretch.
  double stretch = 1.0;
  std::vector<const SlamTagPrior*> prior_of;  // per tag: its prior or null
  double x_at(const Keyframes& kf, double t) const {
    size_t j;
    double w;
    kf.locate(t, j, w);
    return (1 - w) * x[j] + w * x[j + 1];
  }
};

// One solved graph; kept for the covariance of the last one.
struct Graph {
  Graph();
  ~Graph();
  Graph(Graph&&) noexcept;
  Graph& operator=(Graph&&) noexcept;
  std::unique_ptr<ceres::Problem> problem;
  std::vector<bool> in_problem;  // per tag: it has a matching factor
  double final_cost = 0;
  size_t solver_iterations = 0;
};

// Builds the factors (start prior, motion, encoder, scale priors and walks, stretch prior,
// matches, tag priors) over `s` and solves in place. Throws DataError naming `reads_path` when
// the solution is not usable.
Graph solve_graph(const Odometry& od, const std::vector<SlamMatch>& matches, double start_chainage_m, int dir,
                  double stretch_std, const SlamOptions& opt, const std::string& reads_path, State& s);

// Marginal std of every keyframe (a subset beyond 4000, interpolated) and of every tag in the
// graph, from the solved problem. Throws DataError when the covariance is rank deficient.
struct Uncertainty {
  std::vector<double> x_std, tag_std;
  double seconds = 0;
};
Uncertainty graph_uncertainty(const Graph& g, State& s, const Keyframes& kf, const SlamOptions& opt,
                              const std::string& reads_path);

// ---- the reads and the run

// The lab's direction: a lab run drives its deployment direction; SignalModel gives the tag's
// lab chainage, and the signature is taken in the robot frame (offset ahead of the tag > 0).
inline constexpr int kLabDir = 1;
inline constexpr double kRef = (1 + 0.9) / (1.5 * 1.5);  // (1 + gamma) eta of the reference match

struct Channel {
  int tag = -1, antenna = 0, model_ch = -1;
  std::vector<double> t, rssi, phase, freq;  // freq_khz 0 when unknown
};

struct Window {
  int channel = -1;
  size_t k0 = 0, k1 = 0;  // reads [k0, k1)
  double t_c = 0;
};

// The reads by (EPC, antenna) channel of the model, and the tags.
struct Channels {
  std::vector<Channel> list;
  std::map<std::string, int> tag_of;      // EPC -> tag index
  std::vector<std::string> epcs;          // tag index -> EPC
  std::set<std::string> unknown_epcs;     // read, but not in the model
  size_t reads_used = 0;
  std::vector<std::vector<size_t>> of_tag;  // tag -> its channels
  std::vector<Signature> sigs;            // per channel
  int phase_rounds = 0;                   // phase rounds the model allows
  int n_tags() const { return int(epcs.size()); }
};

// What the rounds share (read-only within a round).
struct Context {
  const SlamInput& in;
  const SignalModel& model;
  const SlamOptions& opt;
  const Channels& ch;
  const Odometry& od;
  const std::vector<Window>& wins;
  int dir = 1;
};

// ---- one round of matching every window (slam_match.cpp)

// The accepted matches of a round: a phase match where the phase is coherent, else the RSSI
// match when it passes the NCC, confidence, offset and (global search) margin thresholds.
struct Round {
  std::vector<SlamMatch> matches;
  size_t tried = 0, phase_matches = 0;
  size_t rejected_far = 0, rejected_ncc = 0, rejected_conf = 0, rejected_margin = 0;
};

// The round `it` (0-based; from opt.iterations on, a phase round) around the estimate `s`.
Round match_round(const Context& c, const State& s, int it);

double median(std::vector<double> v);

}  // namespace pipescan::rfid::slam_detail
