// Ovality per ring and per chainage bin (docs/defects.md#ovality).
#include "pipescan/map/ovality.hpp"
#include "pipescan/core/math.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "pipescan/cli/harness.hpp"
#include "pipescan/core/error.hpp"
#include "pipescan/io/csv.hpp"

namespace pipescan::map {

namespace {

double median_abs(std::vector<double> v) {
  if (v.empty()) return 0;
  for (double& x : v) x = std::abs(x);
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Robust ellipse through the opposite-ray diameters. For a centred ellipse 1 / r^2 =
// p0 + p1 cos 2 theta + p2 sin 2 theta exactly, so 4 / D^2 is fitted linearly (Tukey IRLS:
// a dent does not tilt the ellipse).
bool fit_ellipse_diameters(const std::vector<double>& th, const std::vector<double>& D, double p[3]) {
  const size_t n = D.size();
  if (n < 8) return false;
  std::vector<double> y(n), e(n);
  for (size_t i = 0; i < n; ++i) y[i] = 4 / (D[i] * D[i]);
  double m = 0;
  for (double v : y) m += v;
  p[0] = m / double(n);
  p[1] = p[2] = 0;
  for (int it = 0; it < 20; ++it) {
    for (size_t i = 0; i < n; ++i) e[i] = y[i] - (p[0] + p[1] * std::cos(2 * th[i]) + p[2] * std::sin(2 * th[i]));
    const double c = 4.685 * std::max(1e-12 * p[0], 1.4826 * median_abs(e));
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < n; ++i) {
      const double u = e[i] / c;
      const double w = std::abs(u) < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
      if (w == 0) continue;
      Eigen::Vector3d x(1, std::cos(2 * th[i]), std::sin(2 * th[i]));
      A += w * x * x.transpose();
      b += w * y[i] * x;
    }
    Eigen::Vector3d q = A.ldlt().solve(b);
    if (!q.allFinite()) return false;
    const double change = (q - Eigen::Vector3d(p[0], p[1], p[2])).cwiseAbs().maxCoeff();
    p[0] = q[0], p[1] = q[1], p[2] = q[2];
    if (change < 1e-12 * p[0]) break;
  }
  return p[0] > std::hypot(p[1], p[2]);
}

std::string cell(double v, int decimals) { return std::isfinite(v) ? io::format_fixed(v, decimals) : std::string(); }

}  // namespace

const std::vector<std::string> kOvalityFigures = {"d_mean_mm", "d_min_mm", "d_max_mm", "d_x_mm", "d_y_mm",
                                                  "ovality_astm_f1216_pct", "ovality_dmax_dmin_dn_pct",
                                                  "ellipse_ovality_astm_pct", "area_change_pct"};

double ovality_figure(const RingOvality& r, size_t k) {
  switch (k) {
    case 0: return r.d_mean_mm;
    case 1: return r.d_min_mm;
    case 2: return r.d_max_mm;
    case 3: return r.d_x_mm;
    case 4: return r.d_y_mm;
    case 5: return r.ovality_astm_pct;
    case 6: return r.ovality_dn_pct;
    case 7: return r.ellipse_ovality_astm_pct;
    case 8: return r.area_change_pct;
    default: return kNaN;
  }
}

void OvalityOptions::register_options(cli::OptionSet& set) {
  set.add("ovality-smooth-deg", smooth_deg, "deg", "ovality: diameters smoothed (local quadratic) over +-this clock angle before min/max",
          0.0, 45.0);
  set.add("ovality-min-valid", min_valid_fraction, "",
          "ovality: rings with a smaller fraction of valid opposite-ray pairs get empty figures", 0.0, 1.0);
  set.add("ovality-bin-m", bin_m, "m", "ovality_per_m.csv: chainage bin", 0.001, 1e6);
}

RingOvality ring_ovality(const std::vector<double>& radius, double nominal_d, const OvalityOptions& o) {
  RingOvality out;
  const int n = int(radius.size());
  out.rays = n;
  out.d_mean_mm = out.d_min_mm = out.d_max_mm = out.clock_d_min_deg = out.clock_d_max_deg = kNaN;
  out.d_x_mm = out.d_y_mm = out.ovality_astm_pct = out.ovality_dn_pct = kNaN;
  out.ellipse_major_mm = out.ellipse_minor_mm = out.ellipse_major_clock_deg = out.ellipse_ovality_astm_pct = kNaN;
  out.area_mm2 = out.area_change_pct = kNaN;
  for (double r : radius) out.valid_rays += std::isfinite(r) ? 1 : 0;
  if (n < 8) return out;
  const double step = 360.0 / n;
  // Opposite-ray diameter for every ray j (the opposite ray interpolated when n is odd).
  std::vector<double> D(size_t(n), kNaN);
  for (int j = 0; j < n; ++j) {
    const double t = j + n / 2.0;
    const int k0 = int(std::floor(t)) % n, k1 = (k0 + 1) % n;
    const double f = t - std::floor(t);
    double opp = f == 0 ? radius[size_t(k0)] : radius[size_t(k0)] * (1 - f) + radius[size_t(k1)] * f;
    if (std::isfinite(radius[size_t(j)]) && std::isfinite(opp)) D[size_t(j)] = radius[size_t(j)] + opp;
  }
  int valid = 0;
  for (double d : D) valid += std::isfinite(d) ? 1 : 0;
  out.valid_pairs = n % 2 == 0 ? valid / 2 : valid;
  if (valid < std::max(8, int(std::ceil(o.min_valid_fraction * n)))) return out;
  out.ok = true;
  // Smoothed diameters (valid pairs only): per-ray noise and roughness would otherwise set the
  // extremes. A local quadratic (Savitzky-Golay) over +-smooth_deg rather than a mean, so the
  // ellipse's own extremes are not shaved (a +-10 deg mean would take 2 % off its amplitude).
  const int w = int(std::lround(o.smooth_deg / step));
  std::vector<double> S(size_t(n), kNaN);
  double sum_all = 0;
  for (int j = 0; j < n; ++j) {
    if (!std::isfinite(D[size_t(j)])) continue;
    sum_all += D[size_t(j)];
    double m[5] = {0, 0, 0, 0, 0}, t[3] = {0, 0, 0};
    for (int k = -w; k <= w; ++k) {
      const double v = D[size_t(((j + k) % n + n) % n)];
      if (!std::isfinite(v)) continue;
      double p = 1;
      for (int e = 0; e < 5; ++e, p *= k) m[e] += p;
      t[0] += v, t[1] += v * k, t[2] += v * k * k;
    }
    Eigen::Matrix3d A;
    A << m[0], m[1], m[2], m[1], m[2], m[3], m[2], m[3], m[4];
    const Eigen::Vector3d q = A.fullPivLu().solve(Eigen::Vector3d(t[0], t[1], t[2]));
    // Too few neighbours (or all on one side) for a quadratic: their mean.
    S[size_t(j)] = (m[0] >= 5 && q.allFinite() && A.fullPivLu().rank() == 3) ? q[0] : t[0] / m[0];
  }
  out.d_mean_mm = sum_all / valid;
  int jmin = -1, jmax = -1;
  for (int j = 0; j < n; ++j) {
    if (!std::isfinite(S[size_t(j)])) continue;
    if (jmin < 0 || S[size_t(j)] < S[size_t(jmin)]) jmin = j;
    if (jmax < 0 || S[size_t(j)] > S[size_t(jmax)]) jmax = j;
  }
  out.d_min_mm = S[size_t(jmin)];
  out.d_max_mm = S[size_t(jmax)];
  out.clock_d_min_deg = std::fmod(jmin * step, 180.0);
  out.clock_d_max_deg = std::fmod(jmax * step, 180.0);
  auto at = [&](double clock) {
    const double t = clock / step;
    const int k0 = int(std::floor(t)) % n, k1 = (k0 + 1) % n;
    const double f = t - std::floor(t);
    if (f == 0) return S[size_t(k0)];
    return S[size_t(k0)] * (1 - f) + S[size_t(k1)] * f;  // NaN when either is unmeasured
  };
  out.d_x_mm = at(90);
  out.d_y_mm = at(0);
  out.ovality_astm_pct = 100 * (out.d_mean_mm - out.d_min_mm) / out.d_mean_mm;
  if (nominal_d > 0) out.ovality_dn_pct = 100 * (out.d_max_mm - out.d_min_mm) / nominal_d;
  std::vector<double> th, dv;
  for (int j = 0; j < n; ++j)
    if (std::isfinite(D[size_t(j)])) th.push_back(j * step * kPi / 180), dv.push_back(D[size_t(j)]);
  double p[3];
  if (fit_ellipse_diameters(th, dv, p)) {
    const double amp = std::hypot(p[1], p[2]);
    out.ellipse_major_mm = 2 / std::sqrt(p[0] - amp);
    out.ellipse_minor_mm = 2 / std::sqrt(p[0] + amp);
    // 1 / r^2 is smallest along the major axis: 2 theta = atan2(p2, p1) + 180 deg.
    double ax = 0.5 * std::atan2(p[2], p[1]) * 180 / kPi + 90;
    out.ellipse_major_clock_deg = std::fmod(ax + 180, 180.0);
    double sum = 0;  // the fitted ellipse's mean opposite-ray diameter
    for (int k = 0; k < 3600; ++k) {
      const double t = 2 * kPi * k / 3600;
      sum += 2 / std::sqrt(p[0] + p[1] * std::cos(2 * t) + p[2] * std::sin(2 * t));
    }
    const double dmean = sum / 3600;
    out.ellipse_ovality_astm_pct = 100 * (dmean - out.ellipse_minor_mm) / dmean;
  }
  // Area by the rays' sectors, 1/2 sum r^2 dtheta (the rectangle rule of the polar area
  // integral, spectrally accurate for a smooth wall; a polygon would under-read by 1 - sinc),
  // unmeasured rays bridged linearly between their valid neighbours.
  std::vector<double> r(radius);
  std::vector<int> vidx;
  for (int j = 0; j < n; ++j) if (std::isfinite(radius[size_t(j)])) vidx.push_back(j);
  for (size_t a = 0; a < vidx.size(); ++a) {
    const int j0 = vidx[a], j1 = vidx[(a + 1) % vidx.size()];
    const int gap = ((j1 - j0) % n + n) % n;
    for (int k = 1; k < gap; ++k)
      r[size_t((j0 + k) % n)] = radius[size_t(j0)] + (radius[size_t(j1)] - radius[size_t(j0)]) * k / gap;
  }
  double area = 0;
  for (int j = 0; j < n; ++j) area += r[size_t(j)] * r[size_t(j)];
  out.area_mm2 = 0.5 * area * (2 * kPi / n);
  if (nominal_d > 0) {
    const double a_nom = kPi * nominal_d * nominal_d / 4;
    out.area_change_pct = 100 * (out.area_mm2 - a_nom) / a_nom;
  }
  return out;
}

std::vector<RingOvality> read_ring_ovality(const std::string& rings_dir, double nominal_d, const OvalityOptions& o) {
  const std::string rings_csv = rings_dir + "/rings.csv", prof_csv = rings_dir + "/profiles.csv";
  std::map<long, double> chainage;
  std::vector<long> order;
  {
    io::CsvReader rd(rings_csv, {"frame", "t_s", "distance_m", "chainage_m"});
    while (rd.next()) {
      const long f = long(rd.integer(0));
      if (chainage.count(f)) rd.fail(0, "each ring once, but frame " + std::to_string(f) + " repeats");
      chainage[f] = rd.number(3);
      order.push_back(f);
    }
  }
  if (order.empty()) throw DataError(rings_csv, "at least one ring");
  std::vector<RingOvality> out;
  io::CsvReader rd(prof_csv, {"frame", "ray", "clock_deg", "radius_mm", "deviation_mm", "confidence"});
  std::vector<double> radius;
  long frame = -1;
  size_t next_ring = 0;
  auto finish = [&]() {
    if (frame < 0) return;
    RingOvality r = ring_ovality(radius, nominal_d, o);
    r.frame = frame;
    r.chainage_m = chainage[frame];
    out.push_back(r);
    radius.clear();
  };
  while (rd.next()) {
    const long f = long(rd.integer(0));
    const long ray = long(rd.integer(1));
    if (f != frame) {
      finish();
      if (next_ring >= order.size() || order[next_ring] != f)
        rd.fail(0, next_ring < order.size() ? "rings in rings.csv's order: frame " + std::to_string(order[next_ring]) + ", got " +
                                                 std::to_string(f)
                                           : "only the rings of rings.csv, got frame " + std::to_string(f));
      ++next_ring;
      frame = f;
    }
    if (ray != long(radius.size()))
      rd.fail(1, "ray " + std::to_string(radius.size()) + " of frame " + std::to_string(f) + ", got " + std::to_string(ray));
    double r = kNaN;
    if (!rd.empty_cell(3)) {
      const double conf = rd.number(5);
      r = rd.number(3);
      if (!(r > 0)) rd.fail(3, "a positive radius, got " + std::string(rd.str(3)));
      if (conf < o.min_confidence) r = kNaN;
    }
    radius.push_back(r);
  }
  finish();
  if (next_ring != order.size())
    throw DataError(prof_csv, rd.line(), "the rays of every ring of rings.csv; frame " + std::to_string(order[next_ring]) +
                                             " has none");
  return out;
}

std::vector<OvalityBin> ovality_per_bin(const std::vector<RingOvality>& rings, double bin_m) {
  std::map<long, std::vector<const RingOvality*>> bins;
  for (const RingOvality& r : rings) bins[long(std::floor(r.chainage_m / bin_m + 1e-9))].push_back(&r);
  std::vector<OvalityBin> out;
  const size_t nf = kOvalityFigures.size();
  for (auto& [k, rs] : bins) {
    OvalityBin b;
    b.from_m = k * bin_m;
    b.to_m = (k + 1) * bin_m;
    b.min.assign(nf, kNaN);
    b.max.assign(nf, kNaN);
    b.mean.assign(nf, kNaN);
    for (const RingOvality* r : rs) b.rings += r->ok ? 1 : 0;
    for (size_t f = 0; f < nf; ++f) {
      double s = 0;
      int m = 0;
      for (const RingOvality* r : rs) {
        const double v = ovality_figure(*r, f);
        if (!r->ok || !std::isfinite(v)) continue;
        b.min[f] = m ? std::min(b.min[f], v) : v;
        b.max[f] = m ? std::max(b.max[f], v) : v;
        s += v;
        ++m;
      }
      if (m) b.mean[f] = s / m;
    }
    out.push_back(b);
  }
  return out;
}

void write_ovality_csv(const std::string& path, const std::vector<RingOvality>& rings,
                       const std::vector<std::string>& defect_ids) {
  io::CsvWriter w(path, {"frame", "chainage_m", "valid_rays", "valid_pairs", "d_mean_mm", "d_min_mm", "clock_d_min_deg",
                         "d_max_mm", "clock_d_max_deg", "d_x_mm", "d_y_mm", "ovality_astm_f1216_pct",
                         "ovality_dmax_dmin_dn_pct", "ellipse_major_mm", "ellipse_minor_mm", "ellipse_major_clock_deg",
                         "ellipse_ovality_astm_pct", "area_mm2", "area_change_pct", "defect_ids"});
  for (size_t i = 0; i < rings.size(); ++i) {
    const RingOvality& r = rings[i];
    w.row({std::to_string(r.frame), io::format_fixed(r.chainage_m, 4), std::to_string(r.valid_rays),
           std::to_string(r.valid_pairs), cell(r.d_mean_mm, 3), cell(r.d_min_mm, 3), cell(r.clock_d_min_deg, 2),
           cell(r.d_max_mm, 3), cell(r.clock_d_max_deg, 2), cell(r.d_x_mm, 3), cell(r.d_y_mm, 3),
           cell(r.ovality_astm_pct, 4), cell(r.ovality_dn_pct, 4), cell(r.ellipse_major_mm, 3), cell(r.ellipse_minor_mm, 3),
           cell(r.ellipse_major_clock_deg, 2), cell(r.ellipse_ovality_astm_pct, 4), cell(r.area_mm2, 1),
           cell(r.area_change_pct, 4), i < defect_ids.size() ? defect_ids[i] : std::string()});
  }
  w.commit();
}

void write_ovality_per_bin_csv(const std::string& path, const std::vector<OvalityBin>& bins) {
  std::vector<std::string> header = {"chainage_from_m", "chainage_to_m", "rings"};
  for (const std::string& f : kOvalityFigures)
    for (const char* s : {"_min", "_max", "_mean"}) header.push_back(f + s);
  io::CsvWriter w(path, header);
  for (const OvalityBin& b : bins) {
    std::vector<std::string> row = {io::format_fixed(b.from_m, 3), io::format_fixed(b.to_m, 3), std::to_string(b.rings)};
    for (size_t f = 0; f < kOvalityFigures.size(); ++f) {
      const int d = kOvalityFigures[f].find("_pct") != std::string::npos ? 4 : 3;
      row.push_back(cell(b.min[f], d));
      row.push_back(cell(b.max[f], d));
      row.push_back(cell(b.mean[f], d));
    }
    w.row(row);
  }
  w.commit();
}

}  // namespace pipescan::map
