// Pose sources -> one trajectory (traj/fuse.hpp, docs/trajectory.md).
#include "pipescan/traj/fuse.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/io/csv.hpp"

namespace pipescan::traj {

void FuseOptions::register_options(cli::OptionSet& set) {
  set.add("dt-s", dt_s, "s", "spacing of the trajectory's rows", 0.001, 10.0);
  set.add("start-std-m", start_std_m, "m", "1-sigma of the start's chainage (start_chainage_m)", 1e-6, 1000.0);
  set.add("scale-prior", scale_prior, "", "prior 1-sigma of the encoder's scale error (0.017: 0.85 m drift over 50 m)",
          0.0, 1.0);
  set.add("scale-walk", scale_walk, "per sqrt(m)", "random walk of the encoder's scale error", 0.0, 1.0);
  set.add("slip-m", slip_m, "m per sqrt(m)", "position noise of the encoder's increments", 0.0, 1.0);
  set.add("floor-m", floor_m, "m", "added in quadrature to every absolute source's std_m", 0.0, 10.0);
  set.add("huber-k", huber_k, "sigma", "absolute measurements beyond this many sigmas are down-weighted (0: off)", 0.0,
          100.0);
  set.add("source-tau-s", source_tau_s, "s",
          "correlation time of an absolute source's error (a filter's rows err together); 0: independent rows", 0.0,
          3600.0);
  set.add("coverage-s", coverage_s, "s", "a row counts as covered by a source with a measurement this close in time",
          0.0, 3600.0);
}

void FuseOptions::validate() const {
  if (!(dt_s > 0) || !std::isfinite(dt_s)) throw UsageError("--dt-s: expected a positive number of seconds");
  if (iterations < 1) throw UsageError("fuse: iterations must be >= 1");
  if (max_rows < 2) throw UsageError("fuse: max_rows must be >= 2");
}

namespace {
using Vec2 = Eigen::Vector2d;
using Mat2 = Eigen::Matrix2d;

struct Meas {
  size_t k;    // grid index
  size_t src;  // index into the sources
  double z;    // chainage, m
  double r0;   // base variance, m^2
};

struct Grid {
  std::vector<double> t, m, dm;  // times, motion chainage, motion increment from k-1
};

void check_track(const std::vector<deploy::PoseSample>& rows, const std::string& path, const std::string& what) {
  double last = -INFINITY;
  for (size_t i = 0; i < rows.size(); ++i) {
    const deploy::PoseSample& p = rows[i];
    const long line = long(i) + 2;
    if (!std::isfinite(p.t_s) || !std::isfinite(p.chainage_m) || !std::isfinite(p.std_m))
      throw DataError(path, line, what + ": expected finite t_s, chainage_m, std_m");
    if (p.t_s < last) throw DataError(path, line, what + ": time goes backwards");
    if (p.std_m < 0) throw DataError(path, line, what + ": expected std_m >= 0");
    last = p.t_s;
  }
}

Grid make_grid(const deploy::PoseTrack& motion, const std::string& motion_path, const FuseOptions& opt) {
  const double t0 = motion.samples.front().t_s, t1 = motion.samples.back().t_s;
  const double span = t1 - t0;
  if (!(span > 0)) throw DataError(motion_path, "the motion source spans no time (one instant): cannot fuse");
  const double steps = std::ceil(span / opt.dt_s);
  if (!(steps + 1 <= double(opt.max_rows)))
    throw DataError(motion_path, "time span " + io::format_double(span) + " s at " + io::format_double(opt.dt_s) +
                                     " s per row would need " + io::format_double(steps + 1) + " rows (at most " +
                                     std::to_string(opt.max_rows) + "): a wrong time value?");
  const size_t n = size_t(steps) + 1;
  Grid g;
  g.t.resize(n);
  g.m.resize(n);
  g.dm.assign(n, 0.0);
  for (size_t k = 0; k < n; ++k) {
    g.t[k] = k + 1 == n ? t1 : t0 + double(k) * opt.dt_s;
    g.m[k] = motion.chainage_at(g.t[k]);
    if (k > 0) g.dm[k] = g.m[k] - g.m[k - 1];
  }
  return g;
}

// One measurement per source row inside the grid's span, at the nearest grid time (value
// interpolated there, so no timing error); a second row landing on the same grid time is dropped.
std::vector<Meas> make_measurements(const Grid& g, const std::vector<AbsoluteSource>& sources, const FuseOptions& opt,
                                    std::vector<SourceStats>& stats) {
  std::vector<Meas> ms;
  const double t0 = g.t.front(), t1 = g.t.back();
  for (size_t j = 0; j < sources.size(); ++j) {
    const AbsoluteSource& s = sources[j];
    deploy::PoseTrack tr;
    tr.samples = s.rows;
    size_t last_k = size_t(-1);
    for (const deploy::PoseSample& p : s.rows) {
      if (p.t_s < t0 || p.t_s > t1) {
        ++stats[j].outside;
        continue;
      }
      const size_t k = std::min(g.t.size() - 1, size_t(std::llround((p.t_s - t0) / opt.dt_s)));
      if (k == last_k) continue;
      last_k = k;
      const double sd = s.inflate * tr.std_at(g.t[k]);
      ms.push_back({k, j, tr.chainage_at(g.t[k]), sd * sd + opt.floor_m * opt.floor_m});
    }
    if (stats[j].outside == long(s.rows.size()))
      throw DataError(s.path, "its times (" + io::format_double(s.rows.front().t_s) + " .. " +
                                  io::format_double(s.rows.back().t_s) + " s) do not overlap the motion source's (" +
                                  io::format_double(t0) + " .. " + io::format_double(t1) +
                                  " s): poses of another run?");
  }
  std::stable_sort(ms.begin(), ms.end(), [](const Meas& a, const Meas& b) { return a.k < b.k; });
  for (Meas& m : ms)
    if (!(m.r0 > 0)) m.r0 = 1e-12;
  return ms;
}

struct Smoothed {
  std::vector<Eigen::VectorXd> xs;
  std::vector<Eigen::MatrixXd> ps;
};

// Kalman filter forward (sequential scalar updates per grid time), RTS backward. State:
// chainage, the motion scale error, then one error state per absolute source: a source's error
// is a first-order Gauss-Markov process (correlation time source_tau_s, stationary sigma its
// inflated std_m), since a filter's or a smoother's rows err together for seconds; treating them
// as independent would shrink the fused sigma below what the source can know.
Smoothed rts(const Grid& g, const std::vector<Meas>& ms, const std::vector<double>& r, size_t nsrc,
             const std::vector<double>& src_var, const FuseOptions& opt) {
  using Vec = Eigen::VectorXd;
  using Mat = Eigen::MatrixXd;
  const size_t n = g.t.size();
  const Eigen::Index d = 2 + Eigen::Index(nsrc);
  std::vector<Vec> xp(n), xf(n);
  std::vector<Mat> pp(n), pf(n);
  const double walk2 = opt.scale_walk * opt.scale_walk, slip2 = opt.slip_m * opt.slip_m;
  auto transition = [&](size_t k, double dt) {
    Mat f = Mat::Identity(d, d);
    f(0, 1) = g.dm[k];
    const double phi = opt.source_tau_s > 0 ? std::exp(-dt / opt.source_tau_s) : 0.0;
    for (Eigen::Index j = 2; j < d; ++j) f(j, j) = phi;
    return f;
  };
  size_t mi = 0;
  for (size_t k = 0; k < n; ++k) {
    Vec x = Vec::Zero(d);
    Mat p = Mat::Zero(d, d);
    if (k == 0) {
      x(0) = g.m[0];
      p(0, 0) = opt.start_std_m * opt.start_std_m;
      p(1, 1) = opt.scale_prior * opt.scale_prior;
      for (size_t j = 0; j < nsrc; ++j) p(2 + Eigen::Index(j), 2 + Eigen::Index(j)) = src_var[j];
    } else {
      const double dt = g.t[k] - g.t[k - 1];
      const Mat f = transition(k, dt);
      x = f * xf[k - 1];
      x(0) += g.dm[k];
      Mat q = Mat::Zero(d, d);
      q(0, 0) = std::max(slip2 * std::abs(g.dm[k]), 1e-14);
      q(1, 1) = walk2 * std::abs(g.dm[k]);
      for (size_t j = 0; j < nsrc; ++j) {
        const Eigen::Index i = 2 + Eigen::Index(j);
        q(i, i) = src_var[j] * (1 - f(i, i) * f(i, i));
      }
      p = f * pf[k - 1] * f.transpose() + q;
    }
    xp[k] = x;
    pp[k] = p;
    for (; mi < ms.size() && ms[mi].k == k; ++mi) {
      const Eigen::Index b = 2 + Eigen::Index(ms[mi].src);
      // z = chainage + the source's error + white noise of variance r.
      const Vec h_p = p.col(0) + p.col(b);
      const double s = h_p(0) + h_p(b) + r[mi];
      const Vec gain = h_p / s;
      x += gain * (ms[mi].z - x(0) - x(b));
      p -= gain * h_p.transpose();
      p = 0.5 * (p + p.transpose());
    }
    xf[k] = x;
    pf[k] = p;
  }
  Smoothed out;
  out.xs.resize(n);
  out.ps.resize(n);
  out.xs[n - 1] = xf[n - 1];
  out.ps[n - 1] = pf[n - 1];
  for (size_t k = n - 1; k-- > 0;) {
    const Mat f = transition(k + 1, g.t[k + 1] - g.t[k]);
    const Mat c = pf[k] * f.transpose() * pp[k + 1].ldlt().solve(Mat::Identity(d, d));
    out.xs[k] = xf[k] + c * (out.xs[k + 1] - xp[k + 1]);
    const Mat pk = pf[k] + c * (out.ps[k + 1] - pp[k + 1]) * c.transpose();
    out.ps[k] = 0.5 * (pk + pk.transpose());
  }
  return out;
}

// Row labels: the sources with a measurement within coverage_s of each row.
void label_rows(const Grid& g, const std::vector<Meas>& ms, const std::vector<AbsoluteSource>& sources,
                const std::string& motion_name, const FuseOptions& opt, FuseResult& res) {
  const size_t n = g.t.size();
  std::vector<std::vector<double>> times(sources.size());
  for (const Meas& m : ms) times[m.src].push_back(g.t[m.k]);
  std::vector<std::vector<char>> covered(sources.size(), std::vector<char>(n, 0));
  for (size_t j = 0; j < sources.size(); ++j) {
    const std::vector<double>& ts = times[j];
    long count = 0;
    for (size_t k = 0; k < n && !ts.empty(); ++k) {
      auto it = std::lower_bound(ts.begin(), ts.end(), g.t[k]);
      double d = INFINITY;
      if (it != ts.end()) d = *it - g.t[k];
      if (it != ts.begin()) d = std::min(d, g.t[k] - *(it - 1));
      covered[j][k] = d <= opt.coverage_s;
      count += covered[j][k];
    }
    res.sources[j].covered_fraction = double(count) / double(n);
  }
  for (size_t k = 0; k < n; ++k) {
    std::string label;
    for (size_t j = 0; j < sources.size(); ++j)
      if (covered[j][k]) label += (label.empty() ? "" : "+") + sources[j].name;
    res.rows[k].source = label.empty() ? motion_name : label;
  }
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t i = std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + long(i), v.end());
  return v[i];
}
}  // namespace

FuseResult fuse_trajectory(const std::vector<deploy::PoseSample>& motion, const std::string& motion_name,
                           const std::string& motion_path, const std::vector<AbsoluteSource>& sources,
                           const FuseOptions& opt) {
  opt.validate();
  if (motion.size() < 2) throw DataError(motion_path, "the motion source needs at least two rows");
  check_track(motion, motion_path, motion_name);
  FuseResult res;
  for (const AbsoluteSource& s : sources) {
    if (s.rows.empty()) throw DataError(s.path, s.name + ": no pose rows");
    check_track(s.rows, s.path, s.name);
    SourceStats st;
    st.name = s.name;
    st.rows = long(s.rows.size());
    res.sources.push_back(st);
  }
  deploy::PoseTrack mt;
  mt.samples = motion;
  const Grid g = make_grid(mt, motion_path, opt);
  const std::vector<Meas> ms = make_measurements(g, sources, opt, res.sources);

  // Each source's error variance (its inflated std_m, median over its rows) goes into its
  // Gauss-Markov state; what is left per measurement is the floor (white noise).
  std::vector<double> src_var(sources.size(), 0.0);
  for (size_t j = 0; j < sources.size(); ++j) {
    std::vector<double> v;
    for (const Meas& m : ms)
      if (m.src == j) v.push_back(m.r0);
    src_var[j] = v.empty() ? 1e-12 : std::max(1e-12, quantile(v, 0.5));
  }
  std::vector<double> white(ms.size()), r(ms.size());
  for (size_t i = 0; i < ms.size(); ++i) {
    white[i] = opt.floor_m * opt.floor_m + std::max(0.0, ms[i].r0 - src_var[ms[i].src]);
    if (!(white[i] > 0)) white[i] = 1e-12;
    r[i] = white[i];
  }
  const int passes = opt.huber_k > 0 && !ms.empty() ? opt.iterations : 1;
  Smoothed sm;
  for (int it = 0; it < passes; ++it) {
    sm = rts(g, ms, r, sources.size(), src_var, opt);
    if (it + 1 == passes) break;
    for (SourceStats& st : res.sources) st.outliers = 0;
    for (size_t i = 0; i < ms.size(); ++i) {
      const double u = std::abs(ms[i].z - sm.xs[ms[i].k](0)) / std::sqrt(ms[i].r0);
      const double w = u <= opt.huber_k ? 1.0 : opt.huber_k / u;
      r[i] = white[i] + (1 / w - 1) * ms[i].r0;
      res.sources[ms[i].src].outliers += w < 1;
    }
  }

  const size_t n = g.t.size();
  res.rows.resize(n);
  std::vector<double> stds(n);
  for (size_t k = 0; k < n; ++k) {
    FusedRow& row = res.rows[k];
    row.t_s = g.t[k];
    row.chainage_m = sm.xs[k](0);
    row.std_m = std::sqrt(std::max(0.0, sm.ps[k](0, 0)));
    row.motion_chainage_m = g.m[k];
    stds[k] = row.std_m;
    res.max_motion_offset_m = std::max(res.max_motion_offset_m, std::abs(row.chainage_m - row.motion_chainage_m));
  }
  std::vector<double> sq(sources.size(), 0.0);
  for (const Meas& m : ms) {
    const double e = m.z - sm.xs[m.k](0);
    sq[m.src] += e * e;
    ++res.sources[m.src].used;
  }
  for (size_t j = 0; j < sources.size(); ++j)
    res.sources[j].rms_residual_m = res.sources[j].used ? std::sqrt(sq[j] / double(res.sources[j].used)) : 0.0;
  label_rows(g, ms, sources, motion_name, opt, res);
  res.std_median_m = quantile(stds, 0.5);
  res.std_p95_m = quantile(stds, 0.95);
  res.std_max_m = *std::max_element(stds.begin(), stds.end());
  res.scale_end = sm.xs[n - 1](1);
  res.scale_end_std = std::sqrt(std::max(0.0, sm.ps[n - 1](1, 1)));
  return res;
}

}  // namespace pipescan::traj
