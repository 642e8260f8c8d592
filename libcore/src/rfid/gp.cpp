#include "pipescan/rfid/gp.hpp"
#include "pipescan/core/math.hpp"

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace pipescan::rfid {

namespace {
constexpr double kWindowLengths = 8.0;  // exp(-8^2/2) = 1.3e-14: beyond it a kernel term is rounding noise

Eigen::MatrixXd kernel_matrix(const GpData& d, const GpHyper& h, Eigen::MatrixXd* d2_over_l2) {
  const Eigen::Index n = static_cast<Eigen::Index>(d.size());
  Eigen::MatrixXd K(n, n);
  if (d2_over_l2) d2_over_l2->resize(n, n);
  const double sf2 = h.sigma_f * h.sigma_f, inv_l2 = 1.0 / (h.length_m * h.length_m);
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = j; i < n; ++i) {
      const double dx = d.x[i] - d.x[j];
      const double r = dx * dx * inv_l2;
      K(i, j) = K(j, i) = sf2 * std::exp(-0.5 * r);
      if (d2_over_l2) (*d2_over_l2)(i, j) = (*d2_over_l2)(j, i) = r;
    }
  return K;
}

void add_noise(const GpData& d, const GpHyper& h, Eigen::MatrixXd& K) {
  const double sn2 = h.sigma_n * h.sigma_n;
  for (size_t i = 0; i < d.size(); ++i) K(i, i) += sn2 / d.weight(i);
}

Eigen::VectorXd centred(const GpData& d, double mean) {
  Eigen::VectorXd y(static_cast<Eigen::Index>(d.size()));
  for (size_t i = 0; i < d.size(); ++i) y[i] = d.y[i] - mean;
  return y;
}

// Sum of the LMLs of independent data sets; those sharing inputs and counts share one factorisation.
double joint_lml(const std::vector<const GpData*>& ds, const std::vector<double>& means, const GpHyper& h,
                 Eigen::Vector3d* grad) {
  bool shared = true;
  for (const GpData* d : ds) shared = shared && d->x == ds[0]->x && d->count == ds[0]->count;
  if (shared) {
    std::vector<const std::vector<double>*> ys;
    for (const GpData* d : ds) ys.push_back(&d->y);
    return gp_log_marginal_likelihood_multi(*ds[0], ys, means, h, grad);
  }
  double lml = 0;
  if (grad) grad->setZero();
  for (size_t k = 0; k < ds.size(); ++k) {
    Eigen::Vector3d g;
    lml += gp_log_marginal_likelihood(*ds[k], means[k], h, grad ? &g : nullptr);
    if (grad) *grad += g;
  }
  return lml;
}

// Ceres minimises: cost = -sum of LMLs over p = (log sigma_f, log length, log sigma_n).
class NegLml : public ceres::FirstOrderFunction {
 public:
  NegLml(const std::vector<const GpData*>& d, const std::vector<double>& means, const GpFitOptions& opt, int* evals)
      : d_(d), means_(means), opt_(opt), evals_(evals) {}
  int NumParameters() const override { return 3; }
  bool Evaluate(const double* p, double* cost, double* gradient) const override {
    GpHyper h{std::exp(p[0]), std::exp(p[1]), std::exp(p[2])};
    if (!(h.sigma_f >= opt_.min_sigma_f && h.sigma_f <= opt_.max_sigma_f && h.length_m >= opt_.min_length_m &&
          h.length_m <= opt_.max_length_m && h.sigma_n >= opt_.min_sigma_n && h.sigma_n <= opt_.max_sigma_n))
      return false;
    ++*evals_;
    Eigen::Vector3d gsum = Eigen::Vector3d::Zero();
    const double lml = joint_lml(d_, means_, h, gradient ? &gsum : nullptr);
    if (!std::isfinite(lml)) return false;
    *cost = -lml;
    if (gradient)
      for (int k = 0; k < 3; ++k) gradient[k] = -gsum[k];
    return true;
  }

 private:
  const std::vector<const GpData*>& d_;
  const std::vector<double>& means_;
  const GpFitOptions& opt_;
  int* evals_;
};
}  // namespace

namespace {
// The SE kernel falls below double rounding (exp(-36) = 2.3e-16) beyond 8.49 length scales, so with
// the inputs sorted K is an envelope (skyline) matrix: row i is non-zero only from column first[i].
// Its Cholesky factor keeps the envelope (no fill-in), and the entries of K^-1 on it, all the
// gradient needs, follow from the Takahashi recursion. Cost O(n b^2) for b points per 8.5 length
// scales instead of O(n^3); identical to the dense computation up to rounding (tests: dense formula,
// finite differences, scikit-learn).
constexpr double kEnvelopeR2 = 72.0;  // (x_i - x_j)^2 / l^2 beyond which the kernel term is dropped

class Envelope {
 public:
  Envelope(const std::vector<double>& xs, double length) : n_(xs.size()), first_(n_), off_(n_ + 1) {
    const double cut = std::sqrt(kEnvelopeR2) * length;
    size_t f = 0;
    for (size_t i = 0; i < n_; ++i) {
      while (xs[i] - xs[f] > cut) ++f;
      first_[i] = f;
      off_[i + 1] = off_[i] + (i - f + 1);
    }
    last_.assign(n_, 0);
    for (size_t i = 0; i < n_; ++i)
      for (size_t j = first_[i]; j <= i; ++j) last_[j] = i;  // monotone: the last row reaching column j
  }
  size_t n() const { return n_; }
  size_t first(size_t i) const { return first_[i]; }
  size_t last(size_t j) const { return last_[j]; }
  size_t nnz() const { return off_[n_]; }
  size_t at(size_t i, size_t j) const { return off_[i] + (j - first_[i]); }  // j in [first(i), i]

 private:
  size_t n_;
  std::vector<size_t> first_, off_, last_;
};
}  // namespace

double gp_log_marginal_likelihood(const GpData& d, double mean, const GpHyper& h, Eigen::Vector3d* grad) {
  return gp_log_marginal_likelihood_multi(d, {&d.y}, {mean}, h, grad);
}

double gp_log_marginal_likelihood_multi(const GpData& d, const std::vector<const std::vector<double>*>& ys,
                                        const std::vector<double>& means, const GpHyper& h, Eigen::Vector3d* grad) {
  const size_t n = d.size();
  const size_t m = ys.size();
  // Sort by x (the envelope needs it); everything below works in sorted order.
  std::vector<size_t> ord(n);
  std::iota(ord.begin(), ord.end(), size_t{0});
  std::stable_sort(ord.begin(), ord.end(), [&](size_t a, size_t b) { return d.x[a] < d.x[b]; });
  std::vector<double> xs(n), noise(n);
  const double sf2 = h.sigma_f * h.sigma_f, sn2 = h.sigma_n * h.sigma_n, inv_l2 = 1.0 / (h.length_m * h.length_m);
  for (size_t i = 0; i < n; ++i) {
    xs[i] = d.x[ord[i]];
    noise[i] = sn2 / d.weight(ord[i]);
  }
  const Envelope E(xs, h.length_m);
  std::vector<double> kf(E.nnz()), r2(E.nnz()), L(E.nnz());
  for (size_t i = 0; i < n; ++i)
    for (size_t j = E.first(i); j <= i; ++j) {
      const double dx = xs[i] - xs[j];
      const size_t q = E.at(i, j);
      r2[q] = dx * dx * inv_l2;
      kf[q] = sf2 * std::exp(-0.5 * r2[q]);
    }
  // Cholesky, row by row (rows of the envelope start at non-decreasing columns).
  for (size_t i = 0; i < n; ++i) {
    const size_t fi = E.first(i);
    for (size_t j = fi; j <= i; ++j) {
      double s = kf[E.at(i, j)] + (i == j ? noise[i] : 0.0);
      const size_t k0 = std::max(fi, E.first(j));
      const double* li = &L[E.at(i, k0)];
      const double* lj = &L[E.at(j, k0)];
      for (size_t k = 0; k < j - k0; ++k) s -= li[k] * lj[k];
      if (j < i) {
        L[E.at(i, j)] = s / L[E.at(j, j)];
      } else {
        if (!(s > 0) || !std::isfinite(s)) return -std::numeric_limits<double>::infinity();
        L[E.at(i, i)] = std::sqrt(s);
      }
    }
  }
  double log_det_half = 0;
  for (size_t i = 0; i < n; ++i) log_det_half += std::log(L[E.at(i, i)]);
  // alpha_k = K^-1 (y_k - mean_k): forward then backward substitution on the envelope.
  std::vector<std::vector<double>> alpha(m, std::vector<double>(n));
  double fit = 0;
  for (size_t c = 0; c < m; ++c) {
    std::vector<double>& z = alpha[c];
    for (size_t i = 0; i < n; ++i) {
      double s = (*ys[c])[ord[i]] - means[c];
      for (size_t k = E.first(i); k < i; ++k) s -= L[E.at(i, k)] * z[k];
      z[i] = s / L[E.at(i, i)];
    }
    for (size_t i = 0; i < n; ++i) fit += z[i] * z[i];  // y^T K^-1 y = |L^-1 y|^2
    for (size_t ii = n; ii-- > 0;) {
      z[ii] /= L[E.at(ii, ii)];
      for (size_t k = E.first(ii); k < ii; ++k) z[k] -= L[E.at(ii, k)] * z[ii];
    }
  }
  const double lml = -0.5 * fit - static_cast<double>(m) * (log_det_half + 0.5 * static_cast<double>(n) * kLog2Pi);
  if (grad) {
    // Z = K^-1 on the envelope (Takahashi): for i >= j,
    //   Z_ij = (delta_ij / L_jj - sum_{k > j, L_kj != 0} Z_ik L_kj) / L_jj, columns from the last.
    std::vector<double> Z(E.nnz());
    auto z_at = [&](size_t a, size_t b) -> double& { return a >= b ? Z[E.at(a, b)] : Z[E.at(b, a)]; };
    for (size_t j = n; j-- > 0;) {
      const double ljj = L[E.at(j, j)];
      const size_t lj = E.last(j);
      for (size_t i = lj + 1; i-- > j;) {
        double s = i == j ? 1.0 / ljj : 0.0;
        for (size_t k = j + 1; k <= lj; ++k) s -= z_at(i, k) * L[E.at(k, j)];
        Z[E.at(i, j)] = s / ljj;
      }
    }
    // d LML / d theta = 1/2 tr((sum_k alpha_k alpha_k^T - m K^-1) dK/dtheta)   (R&W eq. 5.9)
    double g_sf = 0, g_l = 0, g_sn = 0;
    for (size_t i = 0; i < n; ++i)
      for (size_t j = E.first(i); j <= i; ++j) {
        const size_t q = E.at(i, j);
        double w = -static_cast<double>(m) * Z[q];
        for (size_t c = 0; c < m; ++c) w += alpha[c][i] * alpha[c][j];
        const double sym = i == j ? 1.0 : 2.0;
        const double wk = sym * w * kf[q];
        g_sf += wk;            // dK/dlog sf = 2 Kf
        g_l += wk * r2[q];     // dK/dlog l = Kf r^2/l^2
        if (i == j) g_sn += w * noise[i];  // dK/dlog sn = 2 sn^2/c on the diagonal
      }
    *grad = Eigen::Vector3d(g_sf, 0.5 * g_l, g_sn);
  }
  return lml;
}

GpFitResult gp_fit_hyper(const GpData& d, double mean, const GpFitOptions& opt, const GpHyper* warm_start) {
  return gp_fit_hyper_joint({&d}, {mean}, opt, warm_start);
}

GpFitResult gp_fit_hyper_joint(const std::vector<const GpData*>& ds, const std::vector<double>& means,
                               const GpFitOptions& opt, const GpHyper* warm_start) {
  double var = 0, wsum = 0;
  for (size_t k = 0; k < ds.size(); ++k) {
    const GpData& d = *ds[k];
    if (d.size() < 2) throw std::runtime_error("gp_fit_hyper: need at least 2 training points");
    for (size_t i = 0; i < d.size(); ++i) {
      var += d.weight(i) * (d.y[i] - means[k]) * (d.y[i] - means[k]);
      wsum += d.weight(i);
    }
  }
  const double sd = std::sqrt(var / wsum);
  auto clamp = [](double v, double lo, double hi) { return std::min(std::max(v, lo), hi); };
  std::vector<GpHyper> starts;
  for (double l : opt.start_lengths_m)
    starts.push_back({clamp(sd, 2 * opt.min_sigma_f, 0.5 * opt.max_sigma_f),
                      clamp(l, opt.min_length_m * 1.01, opt.max_length_m / 1.01),
                      clamp(sd / 3, 2 * opt.min_sigma_n, 0.5 * opt.max_sigma_n)});
  if (warm_start) starts.push_back(*warm_start);
  auto total_lml = [&](const GpHyper& h) { return joint_lml(ds, means, h, nullptr); };

  GpFitResult best;
  best.lml = -std::numeric_limits<double>::infinity();
  int evals = 0, iterations = 0;
  for (const GpHyper& s : starts) {
    double p[3] = {std::log(s.sigma_f), std::log(s.length_m), std::log(s.sigma_n)};
    ceres::GradientProblem problem(new NegLml(ds, means, opt, &evals));
    ceres::GradientProblemSolver::Options so;
    so.line_search_direction_type = ceres::LBFGS;
    so.max_num_iterations = opt.max_iterations;
    so.function_tolerance = 1e-10;
    so.gradient_tolerance = 1e-8;
    so.parameter_tolerance = 1e-10;
    so.logging_type = ceres::SILENT;
    ceres::GradientProblemSolver::Summary summary;
    ceres::Solve(so, problem, p, &summary);
    iterations += static_cast<int>(summary.iterations.size());
    const GpHyper h{std::exp(p[0]), std::exp(p[1]), std::exp(p[2])};
    const double lml = total_lml(h);
    // Strictly better only: ties keep the earlier start, so the result does not depend on float noise.
    if (std::isfinite(lml) && lml > best.lml + 1e-9) {
      best.lml = lml;
      best.hyper = h;
    }
  }
  if (!std::isfinite(best.lml)) throw std::runtime_error("gp_fit_hyper: no start gave a positive-definite kernel");
  best.iterations = iterations;
  best.evaluations = evals;
  return best;
}

// Equal-width chainage bins, at most max_points of them; each non-empty bin becomes one GP point
// (mean chainage, mean value, count). With n <= max_points every read is its own point.
GpData bin_points(const std::vector<double>& x, const std::vector<double>& y, const std::vector<char>& keep,
                 int max_points) {
  std::vector<size_t> idx;
  for (size_t i = 0; i < x.size(); ++i)
    if (keep[i]) idx.push_back(i);
  GpData d;
  if (idx.size() <= static_cast<size_t>(max_points)) {
    for (size_t i : idx) {
      d.x.push_back(x[i]);
      d.y.push_back(y[i]);
      d.count.push_back(1);
    }
    return d;
  }
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (size_t i : idx) {
    lo = std::min(lo, x[i]);
    hi = std::max(hi, x[i]);
  }
  const double w = (hi - lo) / max_points * (1 + 1e-12);
  std::vector<double> sx(static_cast<size_t>(max_points), 0), sy(sx), sc(sx);
  for (size_t i : idx) {
    const size_t b = std::min(static_cast<size_t>((x[i] - lo) / w), static_cast<size_t>(max_points - 1));
    sx[b] += x[i];
    sy[b] += y[i];
    sc[b] += 1;
  }
  for (size_t b = 0; b < sc.size(); ++b)
    if (sc[b] > 0) {
      d.x.push_back(sx[b] / sc[b]);
      d.y.push_back(sy[b] / sc[b]);
      d.count.push_back(sc[b]);
    }
  return d;
}

Gp::Gp(GpData data, double mean, GpHyper hyper, bool with_variance) : mean_(mean), h_(hyper) {
  // Sorted by x, so that predict_local can find its window by bisection.
  const size_t n = data.size();
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return data.x[a] < data.x[b]; });
  GpData s;
  for (size_t i : order) {
    s.x.push_back(data.x[i]);
    s.y.push_back(data.y[i]);
    s.count.push_back(data.weight(i));
  }
  Eigen::MatrixXd K = kernel_matrix(s, h_, nullptr);
  add_noise(s, h_, K);
  Eigen::LLT<Eigen::MatrixXd> llt(K);
  if (llt.info() != Eigen::Success) throw std::runtime_error("Gp: kernel matrix not positive definite");
  const Eigen::VectorXd y = centred(s, mean_);
  alpha_ = llt.solve(y);
  if (with_variance)
    kinv_ = llt.solve(Eigen::MatrixXd::Identity(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n)));
  x_ = Eigen::Map<const Eigen::VectorXd>(s.x.data(), static_cast<Eigen::Index>(n));
  double log_det_half = 0;
  const Eigen::MatrixXd& L = llt.matrixLLT();
  for (size_t i = 0; i < n; ++i) log_det_half += std::log(L(i, i));
  lml_ = -0.5 * y.dot(alpha_) - log_det_half - 0.5 * static_cast<double>(n) * kLog2Pi;
}

void Gp::predict(double x, double& mean, double& var_f) const {
  const Eigen::Index n = x_.size();
  const double sf2 = h_.sigma_f * h_.sigma_f, inv_2l2 = 0.5 / (h_.length_m * h_.length_m);
  Eigen::VectorXd k(n);
  for (Eigen::Index i = 0; i < n; ++i) k[i] = sf2 * std::exp(-(x - x_[i]) * (x - x_[i]) * inv_2l2);
  mean = mean_ + k.dot(alpha_);
  var_f = std::max(0.0, sf2 - k.dot(kinv_ * k));
}

double Gp::predict_mean_local(double x) const {
  const double* b = x_.data();
  const double* e = b + x_.size();
  const double w = kWindowLengths * h_.length_m;
  const Eigen::Index lo = std::lower_bound(b, e, x - w) - b;
  const Eigen::Index hi = std::upper_bound(b, e, x + w) - b;
  const double sf2 = h_.sigma_f * h_.sigma_f, inv_2l2 = 0.5 / (h_.length_m * h_.length_m);
  double m = mean_;
  for (Eigen::Index i = lo; i < hi; ++i) m += sf2 * std::exp(-(x - x_[i]) * (x - x_[i]) * inv_2l2) * alpha_[i];
  return m;
}

void Gp::predict_local(double x, double& mean, double& var_f) const {
  const double* b = x_.data();
  const double* e = b + x_.size();
  const double w = kWindowLengths * h_.length_m;
  const Eigen::Index lo = std::lower_bound(b, e, x - w) - b;
  const Eigen::Index hi = std::upper_bound(b, e, x + w) - b;
  const Eigen::Index m = hi - lo;
  const double sf2 = h_.sigma_f * h_.sigma_f, inv_2l2 = 0.5 / (h_.length_m * h_.length_m);
  if (m <= 0) {
    mean = mean_;
    var_f = sf2;
    return;
  }
  Eigen::VectorXd k(m);
  for (Eigen::Index i = 0; i < m; ++i) k[i] = sf2 * std::exp(-(x - x_[lo + i]) * (x - x_[lo + i]) * inv_2l2);
  mean = mean_ + k.dot(alpha_.segment(lo, m));
  var_f = std::max(0.0, sf2 - k.dot(kinv_.block(lo, lo, m, m) * k));
}

}  // namespace pipescan::rfid
