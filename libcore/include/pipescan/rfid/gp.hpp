#pragma once
// One-dimensional Gaussian-process regression (thesis eq. 3.9-3.15; Rasmussen & Williams ch. 2, 5):
// squared-exponential kernel k(x,x') = sigma_f^2 exp(-|x-x'|^2 / (2 l^2)) plus observation noise,
// a constant mean, Cholesky (Eigen LLT) for the linear algebra, and the log marginal likelihood
// with analytic gradients w.r.t. the log hyperparameters, maximised by Ceres' LBFGS from a few
// deterministic starts.
//
// A training point may stand for the average of `count` reads (binning keeps n bounded): its noise
// variance is then sigma_n^2 / count. With every count 1 this is exactly scikit-learn's
// GaussianProcessRegressor(ConstantKernel * RBF + WhiteKernel) on y - mean (tests/peer/gp_peer.py).
#include <Eigen/Core>
#include <vector>

namespace pipescan::rfid {

struct GpHyper {
  double sigma_f = 1;   // signal std (units of y)
  double length_m = 0.1;  // SE length scale (units of x)
  double sigma_n = 1;   // noise std of one read (units of y)
};

struct GpData {
  std::vector<double> x;      // inputs (chainage, m), any order
  std::vector<double> y;      // targets (mean of `count` reads)
  std::vector<double> count;  // reads behind each point (>= 1); empty: all 1
  size_t size() const { return x.size(); }
  double weight(size_t i) const { return count.empty() ? 1.0 : count[i]; }
};

// Log marginal likelihood (eq. 3.15, with the n/2 log 2 pi term) of `d` with y centred on `mean`,
// and its gradient w.r.t. (log sigma_f, log length, log sigma_n) when `grad` is given.
// Returns -inf when K + noise is not positive definite.
double gp_log_marginal_likelihood(const GpData& d, double mean, const GpHyper& h, Eigen::Vector3d* grad = nullptr);
// The same summed over several target vectors sharing d's inputs and counts (one factorisation).
double gp_log_marginal_likelihood_multi(const GpData& d, const std::vector<const std::vector<double>*>& ys,
                                        const std::vector<double>& means, const GpHyper& h,
                                        Eigen::Vector3d* grad = nullptr);

struct GpFitOptions {
  // Box on the hyperparameters (the optimiser is unconstrained in the logs; a step leaving the box
  // is rejected by the line search).
  double min_length_m = 0.005, max_length_m = 20;
  double min_sigma_n = 0.05, max_sigma_n = 50;
  double min_sigma_f = 0.05, max_sigma_f = 200;
  int max_iterations = 200;
  // Starting length scales (m); sigma_f and sigma_n start from the data's spread.
  std::vector<double> start_lengths_m = {0.03, 0.1, 0.5};
};

struct GpFitResult {
  GpHyper hyper;
  double lml = 0;
  int iterations = 0;  // summed over the starts
  int evaluations = 0;
};

// Maximises the log marginal likelihood over the hyperparameters; deterministic.
GpFitResult gp_fit_hyper(const GpData& d, double mean, const GpFitOptions& opt,
                         const GpHyper* warm_start = nullptr);
// Hyperparameters shared by several independent data sets (sum of their LMLs), e.g. cos and sin of a phase.
GpFitResult gp_fit_hyper_joint(const std::vector<const GpData*>& ds, const std::vector<double>& means,
                               const GpFitOptions& opt, const GpHyper* warm_start = nullptr);

// Equal-width bins along x, at most max_points of them; each non-empty bin becomes one GP point
// (mean x, mean y, count). With n <= max_points every kept value is its own point (count 1).
GpData bin_points(const std::vector<double>& x, const std::vector<double>& y, const std::vector<char>& keep,
                  int max_points);

// A factorised GP: exact predictions at any x (dense, O(n) mean and O(n^2) variance), and
// fast windowed predictions for tabulation (terms beyond 8 length scales are below 1e-14).
class Gp {
 public:
  Gp() = default;
  // Throws std::runtime_error when not positive definite. with_variance = false: means only
  // (no K^-1; predict*'s var_f is then not computed).
  Gp(GpData data, double mean, GpHyper hyper, bool with_variance = true);

  bool empty() const { return x_.size() == 0; }
  const GpHyper& hyper() const { return h_; }
  double mean_offset() const { return mean_; }
  double log_marginal_likelihood() const { return lml_; }

  // Predictive mean and variance of the latent f (add sigma_n^2 for a new read).
  void predict(double x, double& mean, double& var_f) const;
  // Same, summing only over training points within 8 length scales (x_ sorted): for grids.
  void predict_local(double x, double& mean, double& var_f) const;
  double predict_mean_local(double x) const;

 private:
  Eigen::VectorXd x_, alpha_;
  Eigen::MatrixXd kinv_;  // (K + noise)^-1
  double mean_ = 0, lml_ = 0;
  GpHyper h_;
};

}  // namespace pipescan::rfid
