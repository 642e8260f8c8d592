// rfidslam's pose graph (slam_internal.hpp): the factors over keyframe chainages, tag chainages,
// odometry scales and the signature stretch, the Ceres solve, and the marginal covariances.
#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "pipescan/core/error.hpp"
#include "slam_internal.hpp"

namespace pipescan::rfid::slam_detail {

namespace {

// ---- Ceres factors (all linear except the odometry scale product)
struct PriorCost {
  double mean, inv_std;
  template <class T>
  bool operator()(const T* x, T* r) const {
    r[0] = (x[0] - mean) * inv_std;
    return true;
  }
};
struct DiffCost {  // (a - b) / std
  double inv_std;
  template <class T>
  bool operator()(const T* a, const T* b, T* r) const {
    r[0] = (a[0] - b[0]) * inv_std;
    return true;
  }
};
struct MotionCost {  // x1 - x0 = direction * k * dD
  double dd, inv_std;
  template <class T>
  bool operator()(const T* x0, const T* x1, const T* k, T* r) const {
    r[0] = (x1[0] - x0[0] - k[0] * dd) * inv_std;
    return true;
  }
};
struct MatchCost {  // direction * ((1 - w) x0 + w x1 - tag) = stretch * offset   (eq. 4.11-4.12)
  double w, dir, offset, inv_std;
  template <class T>
  bool operator()(const T* x0, const T* x1, const T* tag, const T* stretch, T* r) const {
    r[0] = (dir * ((1 - w) * x0[0] + w * x1[0] - tag[0]) - stretch[0] * offset) * inv_std;
    return true;
  }
};

}  // namespace

Graph::Graph() = default;
Graph::~Graph() = default;
Graph::Graph(Graph&&) noexcept = default;
Graph& Graph::operator=(Graph&&) noexcept = default;

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

Graph solve_graph(const Odometry& od, const std::vector<SlamMatch>& matches, double start_chainage_m, int dir,
                  double stretch_std, const SlamOptions& opt, const std::string& reads_path, State& s) {
  const Keyframes& kf = od.kf;
  const int n_tags = int(s.tag.size());
  Graph g;
  g.problem = std::make_unique<ceres::Problem>();
  ceres::Problem& pb = *g.problem;
  pb.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorCost, 1, 1>(new PriorCost{start_chainage_m, 1.0 / opt.start_std_m}),
                      nullptr, &s.x[0]);
  for (size_t j = 0; j + 1 < kf.n; ++j) {
    const double dd = od.D[j + 1] - od.D[j];
    const double var = opt.motion_std_m * opt.motion_std_m * std::abs(od.P[j + 1] - od.P[j]) + od.acc_var[j] + 1e-10;
    pb.AddResidualBlock(new ceres::AutoDiffCostFunction<MotionCost, 1, 1, 1, 1>(
                            new MotionCost{dir * dd, 1.0 / std::sqrt(var)}),
                        nullptr, &s.x[j], &s.x[j + 1], &s.kscale[size_t(od.seg[j])]);
    if (opt.encoder) {
      const double de = od.E[j + 1] - od.E[j];
      const double ve = opt.encoder_std_m * opt.encoder_std_m * std::abs(de) + 1e-10;
      pb.AddResidualBlock(new ceres::AutoDiffCostFunction<MotionCost, 1, 1, 1, 1>(
                              new MotionCost{dir * de, 1.0 / std::sqrt(ve)}),
                          nullptr, &s.x[j], &s.x[j + 1], &s.kenc[size_t(od.seg[j])]);
    }
  }
  for (int k = 0; k < od.n_seg; ++k) {
    pb.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorCost, 1, 1>(new PriorCost{1.0, 1.0 / opt.scale_prior_std}),
                        nullptr, &s.kscale[size_t(k)]);
    if (k > 0)
      pb.AddResidualBlock(new ceres::AutoDiffCostFunction<DiffCost, 1, 1, 1>(new DiffCost{1.0 / opt.scale_walk_std}),
                          nullptr, &s.kscale[size_t(k)], &s.kscale[size_t(k - 1)]);
    if (opt.encoder) {
      pb.AddResidualBlock(
          new ceres::AutoDiffCostFunction<PriorCost, 1, 1>(new PriorCost{1.0, 1.0 / opt.scale_prior_std}), nullptr,
          &s.kenc[size_t(k)]);
      if (k > 0)
        pb.AddResidualBlock(new ceres::AutoDiffCostFunction<DiffCost, 1, 1, 1>(new DiffCost{1.0 / opt.scale_walk_std}),
                            nullptr, &s.kenc[size_t(k)], &s.kenc[size_t(k - 1)]);
    }
  }
  if (stretch_std > 0)
    pb.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorCost, 1, 1>(new PriorCost{1.0, 1.0 / stretch_std}),
                        nullptr, &s.stretch);
  g.in_problem.assign(size_t(n_tags), false);
  for (const auto& m : matches) {
    size_t j;
    double w;
    kf.locate(m.t_s, j, w);
    ceres::LossFunction* loss = nullptr;
    if (opt.loss == "cauchy") loss = new ceres::CauchyLoss(opt.loss_scale);
    if (opt.loss == "huber") loss = new ceres::HuberLoss(opt.loss_scale);
    pb.AddResidualBlock(new ceres::AutoDiffCostFunction<MatchCost, 1, 1, 1, 1, 1>(
                            new MatchCost{w, double(dir), m.offset_m, 1.0 / m.std_m}),
                        loss, &s.x[j], &s.x[j + 1], &s.tag[size_t(m.tag)], &s.stretch);
    g.in_problem[size_t(m.tag)] = true;
  }
  for (int i = 0; i < n_tags; ++i)
    if (g.in_problem[size_t(i)] && s.prior_of[size_t(i)])
      pb.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorCost, 1, 1>(new PriorCost{
                              s.prior_of[size_t(i)]->chainage_m, 1.0 / s.prior_of[size_t(i)]->std_m}),
                          nullptr, &s.tag[size_t(i)]);
  if (stretch_std <= 0 && pb.HasParameterBlock(&s.stretch)) pb.SetParameterBlockConstant(&s.stretch);
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  so.num_threads = opt.threads;
  so.max_num_iterations = 100;
  so.function_tolerance = 1e-10;
  so.gradient_tolerance = 1e-12;
  so.parameter_tolerance = 1e-10;
  so.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &pb, &summary);
  if (!summary.IsSolutionUsable()) throw DataError(reads_path, "the pose graph did not solve: " + summary.message);
  g.final_cost = summary.final_cost;
  g.solver_iterations = summary.iterations.size();
  return g;
}

Uncertainty graph_uncertainty(const Graph& g, State& s, const Keyframes& kf, const SlamOptions& opt,
                              const std::string& reads_path) {
  const auto tc = std::chrono::steady_clock::now();
  const int n_tags = int(s.tag.size());
  Uncertainty u;
  u.x_std.assign(kf.n, 0.0);
  u.tag_std.assign(size_t(n_tags), 0.0);
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::SPARSE_QR;
  co.num_threads = opt.threads;
  co.apply_loss_function = true;
  ceres::Covariance cov(co);
  // Marginals of every keyframe are what costs (the inverse's columns); beyond 4000
  // keyframes take every stride-th and interpolate: std varies slowly along the travel.
  const size_t stride = std::max<size_t>(1, (kf.n + 3999) / 4000);
  std::vector<size_t> at;
  for (size_t j = 0; j < kf.n; j += stride) at.push_back(j);
  if (at.back() != kf.n - 1) at.push_back(kf.n - 1);
  std::vector<std::pair<const double*, const double*>> blocks;
  for (size_t j : at) blocks.push_back({&s.x[j], &s.x[j]});
  for (int i = 0; i < n_tags; ++i)
    if (g.problem->HasParameterBlock(&s.tag[size_t(i)])) blocks.push_back({&s.tag[size_t(i)], &s.tag[size_t(i)]});
  if (!cov.Compute(blocks, g.problem.get()))
    throw DataError(reads_path, "the pose graph's covariance could not be computed (rank deficient); use --no-std");
  double v;
  for (size_t j : at) {
    cov.GetCovarianceBlock(&s.x[j], &s.x[j], &v);
    u.x_std[j] = std::sqrt(std::max(v, 0.0));
  }
  for (size_t q = 0; q + 1 < at.size(); ++q)
    for (size_t j = at[q] + 1; j < at[q + 1]; ++j) {
      const double f = double(j - at[q]) / double(at[q + 1] - at[q]);
      u.x_std[j] = (1 - f) * u.x_std[at[q]] + f * u.x_std[at[q + 1]];
    }
  for (int i = 0; i < n_tags; ++i)
    if (g.problem->HasParameterBlock(&s.tag[size_t(i)])) {
      cov.GetCovarianceBlock(&s.tag[size_t(i)], &s.tag[size_t(i)], &v);
      u.tag_std[size_t(i)] = std::sqrt(std::max(v, 0.0));
    }
  u.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - tc).count();
  return u;
}

}  // namespace pipescan::rfid::slam_detail
