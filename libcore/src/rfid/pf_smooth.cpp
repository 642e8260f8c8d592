// PF track + encoder -> smoothed track (rfid/pf_smooth.hpp, docs/rfid-localisation.md#smoother).
#include "pipescan/rfid/pf_smooth.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "pipescan/core/error.hpp"

namespace pipescan::rfid {

void SmoothOptions::validate() const {
  if (method != "rts" && method != "off") throw UsageError("--smooth: expected rts or off, got '" + method + "'");
}

namespace {
using Vec2 = Eigen::Vector2d;
using Mat2 = Eigen::Matrix2d;

struct Pass {
  std::vector<Vec2> xs;
  std::vector<Mat2> ps;
};

// One Kalman filter + RTS pass. de[k]: encoder increment from row k-1 to k (de[0] unused);
// r[k]: measurement variance; qx[k]: position noise variance of step k.
Pass rts(const std::vector<double>& z, const std::vector<double>& r, const std::vector<double>& de,
         const std::vector<double>& qx, double scale_walk2, double scale_prior2) {
  const size_t n = z.size();
  std::vector<Vec2> xp(n), xf(n);
  std::vector<Mat2> pp(n), pf(n);
  for (size_t k = 0; k < n; ++k) {
    Vec2 x;
    Mat2 p;
    if (k == 0) {
      x << z[0], 0;
      p << r[0] + 1.0, 0, 0, scale_prior2;  // diffuse in chainage: the first row is the anchor's start
    } else {
      Mat2 f;
      f << 1, de[k], 0, 1;
      x = f * xf[k - 1];
      x(0) += de[k];
      Mat2 q;
      q << qx[k], 0, 0, scale_walk2 * std::abs(de[k]);
      p = f * pf[k - 1] * f.transpose() + q;
    }
    xp[k] = x;
    pp[k] = p;
    // Update with the scalar measurement z = chainage.
    const double s = p(0, 0) + r[k];
    const Vec2 gain = p.col(0) / s;
    x += gain * (z[k] - x(0));
    p -= gain * p.row(0);
    p = 0.5 * (p + p.transpose());
    xf[k] = x;
    pf[k] = p;
  }
  Pass out;
  out.xs.resize(n);
  out.ps.resize(n);
  out.xs[n - 1] = xf[n - 1];
  out.ps[n - 1] = pf[n - 1];
  for (size_t k = n - 1; k-- > 0;) {
    Mat2 f;
    f << 1, de[k + 1], 0, 1;
    const Mat2 c = pf[k] * f.transpose() * pp[k + 1].inverse();
    out.xs[k] = xf[k] + c * (out.xs[k + 1] - xp[k + 1]);
    Mat2 p = pf[k] + c * (out.ps[k + 1] - pp[k + 1]) * c.transpose();
    out.ps[k] = 0.5 * (p + p.transpose());
  }
  return out;
}

double huber_weight(double u, double k) {  // k > 0: with huber_k 0 there is no reweighting pass
  const double a = std::abs(u);
  return a <= k ? 1.0 : k / a;
}
}  // namespace

std::vector<deploy::PoseSample> smooth_with_encoder(const std::vector<deploy::PoseSample>& pf,
                                                    const std::vector<deploy::PoseSample>& encoder,
                                                    const SmoothOptions& opt, SmoothStats* stats) {
  opt.validate();
  if (pf.empty()) throw DataError("smoother: no PF rows");
  if (encoder.empty()) throw DataError("smoother: no encoder rows");
  deploy::PoseTrack enc;
  enc.samples = encoder;
  const size_t n = pf.size();
  std::vector<double> z(n), r0(n), de(n, 0.0), e(n);
  for (size_t k = 0; k < n; ++k) {
    const auto& p = pf[k];
    if (!std::isfinite(p.chainage_m) || !std::isfinite(p.std_m) || !std::isfinite(p.t_s))
      throw DataError("smoother: PF row " + std::to_string(k + 1) + " is not finite");
    if (k > 0 && p.t_s < pf[k - 1].t_s) throw DataError("smoother: PF rows go back in time at row " + std::to_string(k + 1));
    z[k] = p.chainage_m;
    const double sd = opt.inflate * p.std_m;
    r0[k] = sd * sd + opt.floor_m * opt.floor_m;
    e[k] = enc.chainage_at(p.t_s);
    if (!std::isfinite(e[k])) throw DataError("smoother: encoder track is not finite");
    if (k > 0) de[k] = e[k] - e[k - 1];
  }
  if (!(r0[0] > 0)) r0[0] = 1e-12;
  std::vector<double> q0(n, 0.0);
  for (size_t k = 1; k < n; ++k) q0[k] = std::max(opt.slip_m * opt.slip_m * std::abs(de[k]), 1e-14);

  std::vector<double> r = r0;
  Pass s;
  SmoothStats st;
  const int passes = opt.huber_k > 0 ? std::max(1, opt.iterations) : 1;
  for (int it = 0; it < passes; ++it) {
    s = rts(z, r, de, q0, opt.scale_walk * opt.scale_walk, opt.scale_prior * opt.scale_prior);
    if (it + 1 == passes) break;
    // Huber weights from this pass's residuals against the base (unweighted) variances. (The
    // same reweighting of the motion steps, to let a sudden slip through, did not trigger: the
    // smoother spreads a step over metres, so no single step's residual stands out.)
    st.outlier_rows = 0;
    for (size_t k = 0; k < n; ++k) {
      const double w = huber_weight((z[k] - s.xs[k](0)) / std::sqrt(r0[k]), opt.huber_k);
      r[k] = r0[k] / w;
      st.outlier_rows += w < 1;
    }
  }
  std::vector<deploy::PoseSample> out(n);
  for (size_t k = 0; k < n; ++k) {
    out[k] = {pf[k].t_s, s.xs[k](0), std::sqrt(std::max(0.0, s.ps[k](0, 0)))};
    st.max_change_m = std::max(st.max_change_m, std::abs(out[k].chainage_m - z[k]));
  }
  st.applied = true;
  st.rows = long(n);
  st.scale_end = s.xs[n - 1](1);
  st.scale_end_std = std::sqrt(std::max(0.0, s.ps[n - 1](1, 1)));
  if (stats) *stats = st;
  return out;
}

}  // namespace pipescan::rfid
