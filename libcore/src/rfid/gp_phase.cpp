// Phase map: find the demodulation that makes close reads agree across carriers, then smooth.
#include "pipescan/rfid/gp_phase.hpp"
#include "pipescan/core/math.hpp"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <numeric>

namespace pipescan::rfid {

namespace {
constexpr double kDfStepMhz = 0.25;  // carrier differences bucketed for the grid search only
constexpr int kDfBuckets = 120;      // +-30 MHz


struct Pairs {
  std::vector<double> x, ph, df;   // reads (sorted by x), df = f - f0 in MHz
  std::vector<int> i, j;
};

// Mean cos of the demodulated phase differences: the fit's objective (1 = perfectly consistent).
class PairCost : public ceres::FirstOrderFunction {
 public:
  PairCost(const Pairs& p, double k0) : p_(p), k0_(k0) {}
  int NumParameters() const override { return 4; }  // kappa, x0, a, b
  bool Evaluate(const double* q, double* cost, double* grad) const override {
    double c = 0, g[4] = {0, 0, 0, 0};
    for (size_t n = 0; n < p_.i.size(); ++n) {
      const int i = p_.i[n], j = p_.j[n];
      double Di, Dj, gi[4], gj[4];
      eval(q, i, Di, gi);
      eval(q, j, Dj, gj);
      const double r = p_.ph[i] - p_.ph[j] - (Di - Dj);
      c += std::cos(r);
      const double s = std::sin(r);
      for (int k = 0; k < 4; ++k) g[k] += s * (gi[k] - gj[k]);
    }
    const double inv = 1.0 / static_cast<double>(p_.i.size());
    *cost = -c * inv;
    if (grad)
      for (int k = 0; k < 4; ++k) grad[k] = -g[k] * inv;
    return true;
  }

 private:
  void eval(const double* q, int i, double& D, double* g) const {
    const double u = p_.x[i] - q[1], d = std::abs(u), sg = u >= 0 ? 1.0 : -1.0, df = p_.df[i];
    D = q[0] * k0_ * d + df * (q[2] + q[3] * d);
    g[0] = k0_ * d;
    g[1] = -sg * (q[0] * k0_ + df * q[3]);
    g[2] = df;
    g[3] = df * d;
  }
  const Pairs& p_;
  double k0_;
};

// ---- fit_phase's stages

// The usable reads sorted along the pipe, the carrier f0 and the pairs of close reads (at most
// po.max_pairs, evenly strided) whose phase differences the demodulation must explain.
struct PhasePairs {
  std::vector<size_t> idx;  // the reads used, by chainage
  Pairs P;
  double f0_khz = 0, k0 = 0;
  bool enough_reads = false, enough_pairs = false;
};

PhasePairs phase_pairs(const std::vector<double>& x, const std::vector<double>& phase, const std::vector<double>& freq,
                       const std::vector<char>& keep, const PhaseFitOptions& po) {
  PhasePairs pp;
  std::vector<size_t>& idx = pp.idx;
  for (size_t i = 0; i < x.size(); ++i)
    if (keep[i] && freq[i] > 0) idx.push_back(i);
  if (static_cast<int>(idx.size()) < po.min_reads) return pp;
  pp.enough_reads = true;
  std::stable_sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return x[a] < x[b]; });
  // f0: the median carrier, so a and b are small corrections.
  std::vector<double> fs;
  for (size_t i : idx) fs.push_back(freq[i]);
  std::nth_element(fs.begin(), fs.begin() + static_cast<long>(fs.size() / 2), fs.end());
  pp.f0_khz = fs[fs.size() / 2];
  pp.k0 = 2 * kPi * pp.f0_khz * 1e3 / kSpeedOfLight_mps;

  Pairs& P = pp.P;
  for (size_t i : idx) {
    P.x.push_back(x[i]);
    P.ph.push_back(phase[i]);
    P.df.push_back((freq[i] - pp.f0_khz) * 1e-3);
  }
  const int n = static_cast<int>(P.x.size());
  std::vector<std::pair<int, int>> all;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n && j <= i + 8 && P.x[j] - P.x[i] < po.pair_max_dx_m; ++j) all.push_back({i, j});
  if (all.size() < 20) return pp;
  pp.enough_pairs = true;
  const size_t stride = std::max<size_t>(1, (all.size() + static_cast<size_t>(po.max_pairs) - 1) / static_cast<size_t>(po.max_pairs));
  for (size_t k = 0; k < all.size(); k += stride) {
    P.i.push_back(all[k].first);
    P.j.push_back(all[k].second);
  }
  return pp;
}

// Coarse grid over (x0, kappa, b); for each, the best a by a transform over bucketed carrier
// differences: sum cos(r - a df) = Re sum_m Z_m exp(-i a m step). q = (kappa, x0, a, b).
void grid_search(const Pairs& P, double k0, double centre_guess_m, const PhaseFitOptions& po, double q[4]) {
  const size_t np = P.i.size();
  std::vector<int> bucket(np);
  for (size_t k = 0; k < np; ++k) {
    const double dfk = P.df[static_cast<size_t>(P.i[k])] - P.df[static_cast<size_t>(P.j[k])];
    bucket[k] = std::clamp(static_cast<int>(std::lround(dfk / kDfStepMhz)), -kDfBuckets, kDfBuckets) + kDfBuckets;
  }
  std::vector<double> a_grid;
  for (double a = -0.5; a <= 0.5 + 1e-9; a += 0.005) a_grid.push_back(a);
  const int nb = 2 * kDfBuckets + 1;
  std::vector<std::complex<double>> rot(a_grid.size() * static_cast<size_t>(nb));
  for (size_t ia = 0; ia < a_grid.size(); ++ia)
    for (int m = 0; m < nb; ++m)
      rot[ia * static_cast<size_t>(nb) + static_cast<size_t>(m)] =
          std::polar(1.0, -a_grid[ia] * (m - kDfBuckets) * kDfStepMhz);
  double best = -2;
  q[0] = 2.0 * 0.7;
  q[1] = centre_guess_m;
  q[2] = 0;
  q[3] = 0;
  std::vector<std::complex<double>> Z(static_cast<size_t>(nb));
  for (double x0 = centre_guess_m - po.x0_half_range_m; x0 <= centre_guess_m + po.x0_half_range_m + 1e-9; x0 += 0.04)
    for (double kappa = 1.0; kappa <= 2.05; kappa += 0.1)
      for (double b = -0.03; b <= 0.12 + 1e-9; b += 0.03) {
        std::fill(Z.begin(), Z.end(), std::complex<double>(0, 0));
        std::vector<int> used;
        for (size_t k = 0; k < np; ++k) {
          const size_t i = static_cast<size_t>(P.i[k]), j = static_cast<size_t>(P.j[k]);
          const double di = std::abs(P.x[i] - x0), dj = std::abs(P.x[j] - x0);
          const double r = P.ph[i] - P.ph[j] - kappa * k0 * (di - dj) - b * (P.df[i] * di - P.df[j] * dj);
          Z[static_cast<size_t>(bucket[k])] += std::polar(1.0, r);
        }
        for (int m = 0; m < nb; ++m)
          if (std::norm(Z[static_cast<size_t>(m)]) > 0) used.push_back(m);
        for (size_t ia = 0; ia < a_grid.size(); ++ia) {
          double s = 0;
          const std::complex<double>* row = &rot[ia * static_cast<size_t>(nb)];
          for (int m : used) s += (Z[static_cast<size_t>(m)] * row[m]).real();
          s /= static_cast<double>(np);
          if (s > best + 1e-12) {
            best = s;
            q[0] = kappa;
            q[1] = x0;
            q[2] = a_grid[ia];
            q[3] = b;
          }
        }
      }
}

// LBFGS on the exact carriers from the grid's best q (kept unless it improves); returns the pair
// coherence at the result.
double refine_demodulation(const Pairs& P, double k0, double q[4]) {
  ceres::GradientProblem problem(new PairCost(P, k0));
  ceres::GradientProblemSolver::Options so;
  so.line_search_direction_type = ceres::LBFGS;
  so.max_num_iterations = 100;
  so.logging_type = ceres::SILENT;
  ceres::GradientProblemSolver::Summary summary;
  double q2[4] = {q[0], q[1], q[2], q[3]};
  ceres::Solve(so, problem, q2, &summary);
  double c0 = 0, c1 = 0;
  PairCost(P, k0).Evaluate(q, &c0, nullptr);
  PairCost(P, k0).Evaluate(q2, &c1, nullptr);
  if (c1 < c0 && std::isfinite(c1)) std::copy(q2, q2 + 4, q);
  PairCost(P, k0).Evaluate(q, &c0, nullptr);
  return -c0;
}

// The demodulated phase's cos and sin smoothed by one GP each (joint hyperparameters), and the
// circular RMS of the reads against the map.
void smooth_phase(const PhasePairs& pp, const std::vector<double>& freq, int max_points, const GpFitOptions& fo,
                  PhaseFit& out) {
  const std::vector<size_t>& idx = pp.idx;
  const Pairs& P = pp.P;
  const int n = static_cast<int>(P.x.size());
  // Smooth cos/sin of the demodulated phase.
  std::vector<double> cx(static_cast<size_t>(n)), sx(static_cast<size_t>(n));
  for (size_t k = 0; k < idx.size(); ++k) {
    const double psi = P.ph[k] - out.demod(P.x[k], freq[idx[k]]);
    cx[k] = std::cos(psi);
    sx[k] = std::sin(psi);
  }
  const std::vector<char> all_keep(static_cast<size_t>(n), 1);
  out.cos_data = bin_points(P.x, cx, all_keep, max_points);
  out.sin_data = bin_points(P.x, sx, all_keep, max_points);
  GpFitOptions f2 = fo;
  f2.min_sigma_n = 0.005;
  f2.max_sigma_f = 10;
  f2.max_sigma_n = 10;
  const GpFitResult fit = gp_fit_hyper_joint({&out.cos_data, &out.sin_data}, {0.0, 0.0}, f2);
  out.hyper = fit.hyper;
  const Gp gc(out.cos_data, 0.0, out.hyper), gs(out.sin_data, 0.0, out.hyper);
  double ss = 0;
  for (size_t k = 0; k < idx.size(); ++k) {
    double mc, ms, v;
    gc.predict_local(P.x[k], mc, v);
    gs.predict_local(P.x[k], ms, v);
    const double e = wrap_pi(P.ph[k] - std::atan2(ms, mc) - out.demod(P.x[k], freq[idx[k]]));
    ss += e * e;
  }
  out.circ_rms_rad = std::sqrt(ss / static_cast<double>(idx.size()));
}

}  // namespace

PhaseFit fit_phase(const std::vector<double>& x, const std::vector<double>& phase, const std::vector<double>& freq,
                   const std::vector<char>& keep, double centre_guess_m, int max_points, const GpFitOptions& fo,
                   const PhaseFitOptions& po) {
  PhaseFit out;
  const PhasePairs pp = phase_pairs(x, phase, freq, keep, po);
  if (!pp.enough_reads) return out;
  out.f0_khz = pp.f0_khz;
  if (!pp.enough_pairs) return out;
  double q[4];
  grid_search(pp.P, pp.k0, centre_guess_m, po, q);
  out.pair_coherence = refine_demodulation(pp.P, pp.k0, q);
  out.kappa = q[0];
  out.x0_m = q[1];
  out.a_rad_per_mhz = q[2];
  out.b_rad_per_mhz_m = q[3];
  smooth_phase(pp, freq, max_points, fo, out);
  out.ok = true;
  return out;
}

}  // namespace pipescan::rfid
