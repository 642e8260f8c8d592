// The RGB image (docs/rendering.md): the wall's colour under the robot's light, a point
// source at the RGB camera (inverse-square falloff, cosine incidence), gamma-encoded to 8-bit
// BGR. No laser: the camera has an IR-block filter.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "render_detail.hpp"
#include "pipescan/core/math.hpp"

namespace pipescan::sim::detail {

namespace {

// Colour constants (documented in docs/rendering.md).
constexpr int kRgbSuper = 2;                // 2x2 sub-rays on colour edges only: 1/4 px
constexpr double kRgbEdgeLinear = 0.02;     // neighbour difference that may mark an edge pixel,
constexpr double kRgbEdgeChroma = 0.02;     //   when their chromaticities differ by this much
constexpr double kRgbEdgeRatio = 1.3;       //   or their brightness by this factor (colour_edge)
constexpr double kRgbPlaneFit = 0.05;       // neighbours off the tangent plane, in pixel footprints
constexpr int kRgbMaxMarchSteps = 24;
constexpr int kRgbOcclusionProbes = 3;      // checks in front of a hit found from the neighbour's
constexpr int kRgbDirectMarchSteps = 3;     // brackets up to this many steps are marched outright

// sRGB encoding by table: pow() per channel would cost more than the ray cast.
class SrgbLut {
 public:
  SrgbLut() : t_(kN + 2) {
    for (int i = 0; i <= kN + 1; ++i) {
      const double v = std::min(1.0, double(i) / kN);
      t_[size_t(i)] = float(v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055);
    }
  }
  double operator()(double v) const {
    if (!(v > 0)) return 0;
    if (v >= 1) return 1;
    const double x = v * kN;
    const int i = int(x);
    return t_[size_t(i)] + (x - i) * (t_[size_t(i) + 1] - t_[size_t(i)]);
  }

 private:
  static constexpr int kN = 8192;
  std::vector<float> t_;
};
const SrgbLut& srgb_lut() {
  static const SrgbLut lut;
  return lut;
}

// Whether two neighbouring pixels' linear colours differ by a colour edge (a stripe, patch
// or painted defect boundary) that the pixel integral must place: more than kRgbEdgeLinear
// apart in some channel, and not one colour scaled. The wall's texture and the shading are
// gains common to the three channels, so on one paint neighbours differ by a factor only;
// between paints the chromaticity changes (by > kRgbEdgeChroma) or the brightness by more
// than any texture does (kRgbEdgeRatio). Texture differences alone (the far wall, where a
// pixel spans the texture's cells) are not integrated: a single sample there is as truthful
// as the texture field itself is at that scale.
inline bool colour_edge(const cv::Vec3f& c, const cv::Vec3f& q) {
  bool apart = false;
  for (int ch = 0; ch < 3; ++ch) apart = apart || std::abs(q[ch] - c[ch]) > kRgbEdgeLinear;
  if (!apart) return false;
  const double sc = double(c[0]) + c[1] + c[2], sq = double(q[0]) + q[1] + q[2];
  if (std::max(sc, sq) > kRgbEdgeRatio * std::min(sc, sq)) return true;  // black against lit included
  for (int ch = 0; ch < 3; ++ch)
    if (std::abs(double(c[ch]) * sq - double(q[ch]) * sc) > kRgbEdgeChroma * sc * sq) return true;
  return false;
}

// The RGB camera's view of the wall: pass 1 finds every pixel centre's hit and colour
// (`hit`, CV_64F, and `albedo`, CV_32FC3, the caller's scratch images), pass 2 shades each
// pixel from them.
class ColourView {
 public:
  ColourView(const RayTable& T, const CamPlacement& cam, const Wall& wall, const RgbConfig& cfg, cv::Mat& hit,
             cv::Mat& albedo)
      : T_(T), cam_(cam), wall_(wall), cfg_(cfg), pix_(pixel_angle(T)), W_(T.width()), H_(T.height()), hit_(hit),
        albedo_(albedo) {}

  // Pass 1: hit distance and wall colour at every pixel centre.
  void trace_centres(int threads) const {
    for_rows(threads, H_, [&](int v) {
      double prev = kNaN;
      for (int u = 0; u < W_; ++u) {
        const V3 d = cam_.R * to_v3(T_.ray(u, v));
        const double s = trace(d, prev);
        prev = s;
        hit_.at<double>(v, u) = s;
        cv::Vec3f c(0, 0, 0);
        if (s < kMaxRangeMm) {
          const V3 p = cam_.o + s * d;
          c = colour_at(p);
          // A cylinder's normal is known here: store the shaded colour (see pass 2).
          if (wall_.cylinder()) c *= float(irradiance(d, s, V3(p.x(), p.y(), 0).normalized()));
        }
        albedo_.at<cv::Vec3f>(v, u) = c;
      }
    });
  }

  // Pass 2 at pixel (u, v): its linear colour. Normals from the neighbours' hits (a general
  // wall; a cylinder was shaded in pass 1, and its edge test then sees shaded colours, whose
  // gradient is far below the threshold), shading, pixel integration on colour and depth edges.
  cv::Vec3d shade(int u, int v) const {
    const double sc = hit_.at<double>(v, u);
    if (!(sc < kMaxRangeMm)) return cv::Vec3d(0, 0, 0);
    const cv::Vec3f c = albedo_.at<cv::Vec3f>(v, u);
    bool edge = false;
    const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
    for (const auto& k : nb) {
      const int uu = u + k[0], vv = v + k[1];
      if (uu < 0 || vv < 0 || uu >= W_ || vv >= H_) continue;
      edge = edge || colour_edge(c, albedo_.at<cv::Vec3f>(vv, uu));
    }
    if (wall_.cylinder() && !edge) return cv::Vec3d(c[0], c[1], c[2]);  // shaded in pass 1
    const V3 d = cam_.R * to_v3(T_.ray(u, v));
    const V3 p = cam_.o + sc * d;
    bool planar = false;
    const V3 n = normal_at(u, v, p, sc, edge, planar);
    if (!edge) {
      const double e = irradiance(d, sc, n);
      return cv::Vec3d(c[0] * e, c[1] * e, c[2] * e);
    }
    return pixel_integral(u, v, p, sc, n, planar);
  }

 private:
  // The first hit of a ray; `guess` (the neighbour's hit, or NaN) lets a general wall be
  // solved locally, checked by a few probes in front for occluders.
  double trace(const V3& d, double guess) const {
    const Span sp = wall_.span(cam_.o, d);
    if (!sp.hit()) return kNaN;
    if (sp.exact) return sp.lo;
    const double step = std::max(1.0, 2 * sp.lo * pix_);
    // A short bracket (most rays, on a plain stretch of wall) is simply marched: that costs
    // no more than the local solve and its probes, and sees every occluder a step can.
    if (!std::isnan(guess) && sp.hi - sp.lo > kRgbDirectMarchSteps * step) {
      const double s = wall_.near_hit(cam_.o, d, sp, guess, step);
      bool clear = true;
      for (int k = 0; k < kRgbOcclusionProbes && clear; ++k)
        clear = wall_.f(cam_.o, d, sp.lo + (s - sp.lo) * (k + 0.5) / kRgbOcclusionProbes) < 0;
      if (clear) return s;
    }
    const double s = wall_.first_hit(cam_.o, d, sp, sp.hi, step, kRgbMaxMarchSteps);
    return std::isnan(s) ? sp.hi : s;
  }
  cv::Vec3f colour_at(const V3& p) const {
    const SurfaceSample smp = wall_.surface().appearance(p.z() * 1e-3, clock_deg(p));
    return cv::Vec3f(smp.rgb[0], smp.rgb[1], smp.rgb[2]);
  }
  double irradiance(const V3& d, double s, const V3& n) const {
    const double cos_inc = std::max(0.0, d.dot(n));
    return cfg_.light * cos_inc * (cfg_.reference_range_mm / s) * (cfg_.reference_range_mm / s);
  }
  // Pixel (uu, vv)'s wall point, when it lies on the same surface as the one at range sc
  // (not across a depth edge).
  bool point(int uu, int vv, double sc, V3* q) const {
    if (uu < 0 || vv < 0 || uu >= W_ || vv >= H_) return false;
    const double s = hit_.at<double>(vv, uu);
    if (!(std::abs(s - sc) < 0.05 * sc)) return false;  // a depth edge: not the same surface
    *q = cam_.o + s * (cam_.R * to_v3(T_.ray(uu, vv)));
    return true;
  }

  // The outward wall normal at pixel (u, v)'s hit p, from its four neighbours' hits; sets
  // `edge` at a depth edge, and `planar` when sub-rays may meet the tangent plane at p
  // instead of the wall: when the four neighbours' hits lie within kRgbPlaneFit pixel
  // footprints (sc * pix, across the ray) of that plane. Where a sub-ray meets the plane a
  // distance delta off the wall, its true hit is delta / tan(a) away along the wall (a: the
  // grazing angle), while the pixel spans sc * pix / sin(a) there: the colour is sampled at
  // most delta / (sc * pix) of a pixel off, i.e. within kRgbPlaneFit of a pixel.
  V3 normal_at(int u, int v, const V3& p, double sc, bool& edge, bool& planar) const {
    V3 n(p.x(), p.y(), 0);
    planar = false;  // a cylinder's exact hit is as cheap
    if (wall_.cylinder()) {
      n.normalize();
      return n;
    }
    V3 q[4] = {V3::Zero(), V3::Zero(), V3::Zero(), V3::Zero()};  // left, right, top, bottom
    const bool l = point(u - 1, v, sc, &q[0]), r = point(u + 1, v, sc, &q[1]);
    const V3 du = (l && r) ? V3(q[1] - q[0]) : r ? V3(q[1] - p) : l ? V3(p - q[0]) : V3::Zero();
    const bool t = point(u, v - 1, sc, &q[2]), w = point(u, v + 1, sc, &q[3]);
    const V3 dv = (t && w) ? V3(q[3] - q[2]) : w ? V3(q[3] - p) : t ? V3(p - q[2]) : V3::Zero();
    const bool depth_edge = !(l && r && t && w);
    edge = edge || depth_edge;
    n = du.cross(dv);
    if (n.squaredNorm() > 1e-20) {
      n.normalize();
      if (n.dot(V3(p.x(), p.y(), 0)) < 0) n = -n;  // outward, away from the axis
      planar = !depth_edge;
      for (int k = 0; k < 4 && planar; ++k) planar = std::abs((q[k] - p).dot(n)) <= kRgbPlaneFit * sc * pix_;
    } else {
      n = wall_.normal(p);
    }
    return n;
  }

  // Stripe and defect edges: the pixel's integral, so edges land to a fraction of a pixel.
  cv::Vec3d pixel_integral(int u, int v, const V3& p, double sc, const V3& n, bool planar) const {
    cv::Vec3d lin(0, 0, 0);
    for (int j = 0; j < kRgbSuper; ++j)
      for (int i = 0; i < kRgbSuper; ++i) {
        const double x = u + (i + 0.5) / kRgbSuper - 0.5, y = v + (j + 0.5) / kRgbSuper - 0.5;
        const V3 dk = cam_.R * interp_ray(T_, x, y);
        // Sub-rays stay within the pixel: the tangent plane on a smooth wall (a colour
        // edge: only where the colour is sampled matters), else the local solve, no
        // occluder probes.
        const double den = dk.dot(n);
        const double sk = planar && std::abs(den) > 1e-3 ? (p - cam_.o).dot(n) / den
                                                         : wall_.near_hit(cam_.o, dk, sc, std::max(1.0, 2 * sc * pix_));
        if (!(sk < kMaxRangeMm)) continue;
        const V3 pk = cam_.o + sk * dk;
        const cv::Vec3f ck = colour_at(pk);
        const double e = irradiance(dk, sk, n);
        lin += cv::Vec3d(ck[0] * e, ck[1] * e, ck[2] * e);
      }
    lin *= 1.0 / (kRgbSuper * kRgbSuper);
    return lin;
  }

  const RayTable& T_;
  const CamPlacement& cam_;
  const Wall& wall_;
  const RgbConfig& cfg_;
  const double pix_;  // pixel_angle()
  const int W_, H_;
  cv::Mat& hit_;
  cv::Mat& albedo_;
};

}  // namespace

cv::Mat render_rgb(const RayTable& T, const CamPlacement& cam, const Wall& wall, const RgbConfig& cfg,
                   uint64_t seed, int threads) {
  const int W = T.width(), H = T.height();
  thread_local cv::Mat albedo_tls, hit_tls;  // scratch, as in render_ir
  cv::Mat& albedo = albedo_tls;
  cv::Mat& hit = hit_tls;
  albedo.create(H, W, CV_32FC3);
  hit.create(H, W, CV_64F);
  const ColourView view(T, cam, wall, cfg, hit, albedo);
  view.trace_centres(threads);

  // Pass 2: shading, then noise and encoding.
  cv::Mat out(H, W, CV_8UC3);
  const std::vector<float>& gauss = normal_table();
  const SrgbLut& lut = srgb_lut();
  const uint64_t key = stream_key(seed, kStreamRgb);
  for_rows(threads, H, [&](int v) {
    for (int u = 0; u < W; ++u) {
      const cv::Vec3d lin = view.shade(u, v);
      // Noise in output units (after the camera's gamma), one 16-bit quantile per channel.
      const uint64_t h = pixel_hash(key, size_t(v) * W + u);
      cv::Vec3b& px = out.at<cv::Vec3b>(v, u);
      for (int ch = 0; ch < 3; ++ch) {
        const double enc = lut(lin[ch]) + cfg.noise * gauss[(h >> (16 * ch)) & 0xFFFF];
        px[2 - ch] = uint8_t(std::clamp(enc * 255.0, 0.0, 255.0) + 0.5);  // BGR, rounded
      }
    }
  });
  return out;
}

}  // namespace pipescan::sim::detail
