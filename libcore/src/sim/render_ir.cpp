// One IR image of the laser ring (docs/rendering.md): ambient + noise everywhere, the laser
// model only in the band of pixels whose ray can reach the sheet (found analytically on the
// bounding cylinders), there the sheet integrated over the pixel's footprint on the wall; on a
// surface with mirrors, their light (the last section).
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <unordered_map>
#include <vector>

#include "render_detail.hpp"

namespace pipescan::sim::detail {

namespace {

// Laser constants (documented in docs/rendering.md).
constexpr int kIrSuper = 3;  // 3x3 sub-rays per laser pixel: the pixel integral

// The wall at a pixel corner: its ray and (once a pixel there is lit) its exact hit. A
// corner is shared by four pixels, so each stripe of rows keeps two lines of them (corner
// row cv, at pixel row cv - 1/2, in lines[cv & 1]) and computes each corner once. Lines
// are reset at every stripe: a corner's hit depends (within the root tolerance) on the
// guess it started from, so it must come from the same pixel whatever the thread split.
struct Corner {
  int ray_row = -1, hit_row = -1;  // the corner row the entries hold, -1: none
  V3 ray;
  double dist = 0, z = 0, th = 0;  // sheet distance, chainage (mm), clock angle (rad, atan2's range)
};

// The laser's part of one IR camera's image: which pixels it may reach and the grey level
// it gives each of them, before ambient and noise.
class LaserView {
 public:
  LaserView(const IrJob& job, const Wall& wall, const Sheet& sheet, const Speckle& speckle, const LaserConfig& cfg)
      : T_(*job.table),
        R_(job.cam.R),
        o_(job.cam.o),
        wall_(wall),
        sheet_(sheet),
        speckle_(speckle),
        cfg_(cfg),
        dist0_(sheet.dist(o_)),
        pix_(pixel_angle(T_)),
        inv_2s2_(1.0 / (2 * sheet.sigma * sheet.sigma)) {}

  // Pass 1: which pixel-centre rays cross the sheet's slab inside the wall shell (1 in
  // `band`, CV_8U of the image's size).
  void mark_band(int threads, cv::Mat& band) const {
    const int W = T_.width();
    for_rows(threads, T_.height(), [&](int v) {
      uint8_t* row = band.ptr<uint8_t>(v);
      for (int u = 0; u < W; ++u) {
        const V3 d = R_ * to_v3(T_.ray(u, v));
        // The global shell in closed form first (most rays miss the sheet by far), then the
        // ray's own bracket.
        const double s_lo = cylinder_exit(o_, d, wall_.rmin());
        const double s_hi = wall_.cylinder() ? s_lo : cylinder_exit(o_, d, wall_.rmax());
        bool in = s_lo < kMaxRangeMm && crosses(d, s_lo, s_hi, widened(s_lo));
        if (in && !wall_.cylinder()) {
          const Span sp = wall_.span(o_, d);
          in = sp.hit() && crosses(d, sp.lo, sp.hi, widened(sp.lo));
        }
        row[u] = in ? 1 : 0;
      }
    });
  }

  // The laser's grey level in pixel (u, v), before ambient and noise; `top`, `bottom`: the
  // corner lines above and below the pixel.
  double signal(int u, int v, Corner* top, Corner* bottom) const {
    const V3 d = R_ * to_v3(T_.ray(u, v));
    const Span sp = wall_.span(o_, d);
    if (!sp.hit()) return 0;
    // March steps: about a pixel footprint (>= 1 mm) in the slab, 4x that in front of it;
    // each found crossing is then refined to the root tolerance.
    const double fine = std::max(1.0, sp.lo * pix_);
    const double sc = slab_hit(d, sp, fine);
    if (std::isnan(sc)) return 0;
    const V3 pc = o_ + sc * d;
    const V3 nc = wall_.normal(pc);
    Corner* corner[4] = {&top[u], &top[u + 1], &bottom[u], &bottom[u + 1]};
    if (!sheet_may_touch(u, v, pc, nc, sc, corner)) return 0;
    const SurfaceSample smp = wall_.surface().appearance(pc.z() * 1e-3, clock_deg(pc));
    // Lambertian wall: what the camera sees does not depend on its own range or angle; the
    // pixel integral below carries the footprint.
    const double cos_inc = std::max(0.0, (pc - sheet_.centre).normalized().dot(nc));
    if (!(cos_inc > 0) || !(smp.ir_reflectance > 0)) return 0;
    double cd[4], cz[4], cth[4];
    corner_hits(v, corner, sc, fine, cd, cz, cth);
    // The fan spreads in one dimension: irradiance ~ 1 / range from the apex.
    const double fall = cfg_.reference_range_mm / (pc - sheet_.centre).norm();
    double acc = pixel_integral(cd, cz, cth);
    acc *= fall;
    return cfg_.peak * double(smp.ir_reflectance) * cos_inc * acc / (kIrSuper * kIrSuper);
  }

 private:
  // The slab a centre ray must cross to be traced, widened by a few pixel footprints at the
  // ray's range so that a pixel is traced whenever a corner of it may touch the sheet.
  double widened(double s_lo) const { return sheet_.half_width + std::max(0.5, 3 * s_lo * pix_); }
  bool crosses(const V3& d, double s_lo, double s_hi, double widen) const {
    double d0 = dist0_, dn = d.dot(sheet_.n);
    if (sheet_.cone) linearise(d, s_lo, d0, dn);
    const double a = d0 + s_lo * dn, b = d0 + std::min(s_hi, kMaxRangeMm) * dn;
    return std::max(a, b) >= -widen && std::min(a, b) <= widen;
  }
  // The cone's distance along the ray o + s d as d0 + s dn, tangent at s_ref: near the wall the
  // cone is flat to well within the widened slab (its curvature radius is the pipe's radius or more).
  void linearise(const V3& d, double s_ref, double& d0, double& dn) const {
    const double a = sheet_.dist(o_ + s_ref * d), b = sheet_.dist(o_ + (s_ref + 1.0) * d);
    dn = b - a;
    d0 = a - s_ref * dn;
  }

  // The centre ray's wall hit inside the widened slab; NaN when there is none.
  double slab_hit(const V3& d, const Span& sp, double fine) const {
    constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
    const double widen = widened(sp.lo);
    double d0 = dist0_, dn = d.dot(sheet_.n);
    if (sheet_.cone) linearise(d, sp.lo, d0, dn);
    double s_near = sp.lo, s_far = sp.hi;
    if (std::abs(dn) > 1e-12) {
      const double sa = (-widen - d0) / dn, sb = (widen - d0) / dn;
      s_near = std::max(s_near, std::min(sa, sb));
      s_far = std::min(s_far, std::max(sa, sb));
    } else if (std::abs(d0) > widen) {
      return kNaN;
    }
    if (s_near > s_far) return kNaN;
    return wall_.hit_in(o_, d, sp, s_near, s_far, 4 * fine, fine);
  }

  const V3& corner_ray(Corner& c, int cu, int cv) const {
    if (c.ray_row != cv) {
      c.ray = R_ * interp_ray(T_, cu - 0.5, cv - 0.5);
      c.ray_row = cv;
      c.hit_row = -1;
    }
    return c.ray;
  }

  // The pixel's corners on the tangent plane at the centre hit pc: whether the sheet may
  // touch the pixel at all.
  bool sheet_may_touch(int u, int v, const V3& pc, const V3& nc, double sc, Corner* const corner[4]) const {
    double dmin = kInf, dmax = -kInf;
    for (int k = 0; k < 4; ++k) {
      const V3& dk = corner_ray(*corner[k], u + (k & 1), v + (k >> 1));
      const double den = dk.dot(nc);
      const double sk = std::abs(den) > 1e-9 ? (pc - o_).dot(nc) / den : sc;
      const double dist = sheet_.dist(o_ + sk * dk);
      dmin = std::min(dmin, dist);
      dmax = std::max(dmax, dist);
    }
    return !(dmax < -sheet_.half_width || dmin > sheet_.half_width);
  }

  // Exact wall hits at the pixel's four corners (each found once per corner row): sheet
  // distance cd, chainage cz (mm) and clock angle cth (rad, unwrapped near corner 0).
  void corner_hits(int v, Corner* const corner[4], double sc, double fine, double cd[4], double cz[4],
                   double cth[4]) const {
    for (int k = 0; k < 4; ++k) {
      Corner& c = *corner[k];
      const int row = v + (k >> 1);
      if (c.hit_row != row) {
        const V3 pk = o_ + wall_.near_hit(o_, c.ray, sc, fine) * c.ray;
        c.dist = sheet_.dist(pk);
        c.z = pk.z();
        c.th = fast_atan2(pk.x(), -pk.y());
        c.hit_row = row;
      }
      cd[k] = c.dist;
      cz[k] = c.z;
      cth[k] = k == 0 ? c.th : cth[0] + std::remainder(c.th - cth[0], 2 * kPi);  // unwrapped near corner 0
    }
  }

  // The sheet's profile times the speckle, summed over kIrSuper^2 sub-pixels. Inside the
  // pixel the sheet distance and wall position are bilinear between the corners (the wall's
  // curvature over half a millimetre moves them by ~1e-4 mm, against a sheet sigma of ~1 mm).
  double pixel_integral(const double cd[4], const double cz[4], const double cth[4]) const {
    double acc = 0;
    for (int j = 0; j < kIrSuper; ++j) {
      const double b = (j + 0.5) / kIrSuper;
      for (int i = 0; i < kIrSuper; ++i) {
        const double a = (i + 0.5) / kIrSuper;
        const double w0 = (1 - a) * (1 - b), w1 = a * (1 - b), w2 = (1 - a) * b, w3 = a * b;
        const double dist = w0 * cd[0] + w1 * cd[1] + w2 * cd[2] + w3 * cd[3];
        if (std::abs(dist) > sheet_.half_width) continue;
        const double z = w0 * cz[0] + w1 * cz[1] + w2 * cz[2] + w3 * cz[3];
        const double th = w0 * cth[0] + w1 * cth[1] + w2 * cth[2] + w3 * cth[3];
        acc += std::exp(-dist * dist * inv_2s2_) * speckle_.at(z, th);
      }
    }
    return acc;
  }

  const RayTable& T_;
  const Eigen::Matrix3d& R_;
  const V3& o_;
  const Wall& wall_;
  const Sheet& sheet_;
  const Speckle& speckle_;
  const LaserConfig& cfg_;
  const double dist0_;    // the camera centre's distance from the sheet
  const double pix_;      // pixel_angle()
  const double inv_2s2_;  // 1 / (2 sigma^2) of the sheet's profile
};

// Ambient + read noise at each of the normal table's quantiles: a pixel off the band is one
// table entry.
std::vector<uint16_t> background_levels(const LaserConfig& cfg, double scale, double maxv) {
  const std::vector<float>& gauss = normal_table();
  std::vector<uint16_t> background(gauss.size());
  for (size_t i = 0; i < gauss.size(); ++i)
    background[i] = uint16_t(std::clamp(std::round((cfg.ambient + cfg.read_noise * gauss[i]) * scale), 0.0, maxv));
  return background;
}

}  // namespace

cv::Mat render_ir(const IrJob& job, const Wall& wall, const Sheet& sheet, const Speckle& speckle,
                  const LaserConfig& cfg, uint64_t seed, int threads) {
  const RayTable& T = *job.table;
  const int W = T.width(), H = T.height();
  const LaserView laser(job, wall, sheet, speckle, cfg);
  std::unique_ptr<SpecularView> mirrors;
  if (job.mirror_light) mirrors = std::make_unique<SpecularView>(job, wall, sheet, speckle, cfg);

  // Pass 1: the band of pixels the laser may reach, dilated by one pixel, since a pixel's
  // corner may reach the sheet while its centre does not.
  // Scratch images are kept per thread: fresh 1-10 MB buffers every frame cost more in page
  // faults than the work done in them.
  // (Named through references: a lambda naming a thread_local would see the worker's own.)
  thread_local cv::Mat band_tls, near_tls;
  cv::Mat& band = band_tls;
  cv::Mat& near = near_tls;
  band.create(H, W, CV_8U);
  laser.mark_band(threads, band);
  cv::dilate(band, near, cv::Mat::ones(3, 3, CV_8U));

  const double scale = cfg.bit_depth == 16 ? 65535.0 / 255.0 : 1.0;  // grey levels are 8-bit units
  const double maxv = cfg.bit_depth == 16 ? 65535.0 : 255.0;
  const std::vector<float>& gauss = normal_table();
  const std::vector<uint16_t> background = background_levels(cfg, scale, maxv);
  const uint64_t key = stream_key(seed, job.stream);
  const int depth = cfg.bit_depth == 16 ? CV_16U : CV_8U;
  cv::Mat img(H, W, depth);

  // Pass 2: every pixel.
  for_stripes(threads, H, kStripeRows, [&](int v0, int v1) {
    thread_local std::vector<Corner> lines_tls[2];  // this worker's, reused across frames
    std::vector<Corner>* lines = lines_tls;
    for (auto& l : lines_tls) l.assign(size_t(W) + 1, Corner{});
    for (int v = v0; v < v1; ++v) {
      Corner* top = lines[v & 1].data();
      Corner* bottom = lines[(v + 1) & 1].data();
      const uint8_t* nrow = near.ptr<uint8_t>(v);
      uint8_t* out8 = depth == CV_8U ? img.ptr<uint8_t>(v) : nullptr;
      uint16_t* out16 = depth == CV_16U ? img.ptr<uint16_t>(v) : nullptr;
      for (int u = 0; u < W; ++u) {
        const uint64_t q = pixel_hash(key, size_t(v) * W + u) >> 48;
        double val = background[q];
        double signal = nrow[u] ? laser.signal(u, v, top, bottom) : 0;
        if (mirrors) signal += mirrors->signal(u, v);
        if (signal > 0)
          val = std::floor(std::clamp((cfg.ambient + signal + cfg.read_noise * gauss[q]) * scale, 0.0, maxv) + 0.5);
        if (out8) out8[u] = uint8_t(val);
        else out16[u] = uint16_t(val);
      }
    }
  });
  return img;
}

// ---------------------------------------------------------------- specular surfaces
// The mirrored part of the laser light (docs/rendering.md#specular-surfaces): a surface with a
// specular fraction (a glossy plate, a wet film, still water) mirrors that part of the light
// instead of scattering it. Two paths reach a camera:
//  - the light's: the sheet's hit P on a mirror is reflected about the surface normal, and
//    its second hit Q on the wall is lit (a second, false line off the laser's plane);
//  - the camera's: a pixel whose ray meets a mirror sees, along the reflected ray, the lit
//    ring elsewhere (the ring's mirror image in water).
// One bounce each; the mirrored light is added to the pixel's laser signal before noise.

namespace {

constexpr int kSpecSuper = 3;             // 3x3 sub-rays per pixel, as the direct ring's integral
constexpr double kSpecStepMm = 0.25;      // the mirrored sheet's sampling along the ring, < sigma / 3
constexpr double kSpecLeaveMm = 0.02;     // a reflected ray starts this far off its mirror
constexpr double kSpecMaxGainRatio = 4;   // a curved mirror's focusing, capped (caustics)

// The reflected ray's first wall hit from a point on a mirror; NaN when none in range.
double spec_bounce(const Wall& wall, const V3& p, const V3& r, double step) {
  const V3 o = p + kSpecLeaveMm * r;
  const Span sp = wall.span(o, r);
  if (!sp.hit()) return std::numeric_limits<double>::quiet_NaN();
  const double s = wall.first_hit(o, r, sp, sp.hi, step, kMaxMarchSteps);
  return std::isnan(s) ? s : s + kSpecLeaveMm;
}

V3 spec_reflect(const V3& d, const V3& n) { return d - 2 * d.dot(n) * n; }

// The sheet's local unit normal at p (the gradient of Sheet::dist).
V3 spec_sheet_normal(const Sheet& sh, const V3& p) {
  if (!sh.cone) return sh.n;
  const V3 w = p - sh.centre;
  const V3 radial = w - w.dot(sh.n) * sh.n;
  const double r = radial.norm();
  return r > 0 ? (sh.sin_a * sh.n - sh.cos_a * radial / r).normalized() : sh.n;
}

int64_t spec_cell_of(double x, double size) { return int64_t(std::floor(x / size)); }
uint64_t spec_cell_key(int64_t i, int64_t j, int64_t k) {
  return splitmix64(uint64_t(i) * 0x9E3779B97F4A7C15ull ^ uint64_t(j) * 0xC2B2AE3D27D4EB4Full ^ uint64_t(k));
}

}  // namespace

// The light's path: the sheet's centre line traced from its apex every kSpecStepMm of the
// wall; where it meets a mirror, the reflected ray's hit on the wall is a spot of the false line.
MirrorLight trace_mirror_light(const Wall& wall, const Sheet& sheet, const LaserConfig& cfg) {
  MirrorLight out;
  const V3 e1 = sheet.n.unitOrthogonal(), e2 = sheet.n.cross(e1);
  const double reach = wall.rmax() + sheet.centre.head<2>().norm();
  const int n = std::max(360, int(std::ceil(2 * kPi * reach / kSpecStepMm)));
  const double dphi = 2 * kPi / n;
  struct Hit {
    bool ok = false;
    V3 q, normal, dir;
    double fall = 0, spec = 0;
  };
  std::vector<Hit> hits(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double phi = dphi * i;
    const V3 d = (sheet.cos_a * sheet.n + sheet.sin_a * (std::cos(phi) * e1 + std::sin(phi) * e2)).normalized();
    const Span sp = wall.span(sheet.centre, d);
    if (!sp.hit()) continue;
    const double s = wall.first_hit(sheet.centre, d, sp, sp.hi, 1.0, kMaxMarchSteps);
    if (std::isnan(s)) continue;
    const V3 p = sheet.centre + s * d;
    const SurfaceSample smp = wall.surface().appearance(p.z() * 1e-3, clock_deg(p));
    if (!(smp.specular > 0)) continue;
    const V3 np = wall.normal(p);
    if (!(d.dot(np) > 0)) continue;
    const V3 r = spec_reflect(d, np);
    const double t = spec_bounce(wall, p, r, 1.0);
    if (std::isnan(t)) continue;
    Hit& h = hits[size_t(i)];
    h.ok = true;
    h.q = p + t * r;
    h.normal = spec_reflect(spec_sheet_normal(sheet, p), np);
    h.dir = r;
    h.fall = cfg.reference_range_mm / (s + t);
    h.spec = smp.specular;
  }
  // The line's density: the fan's light of one step spread over the spots' spacing (a flat
  // mirror: the path's length times the step, as the direct ring's 1 / range).
  for (int i = 0; i < n; ++i) {
    const Hit& h = hits[size_t(i)];
    if (!h.ok) continue;
    const Hit& a = hits[size_t((i + n - 1) % n)];
    const Hit& b = hits[size_t((i + 1) % n)];
    const double flat = cfg.reference_range_mm * dphi / h.fall;  // (s + t) dphi
    double gap = flat;
    if (a.ok && b.ok) gap = 0.5 * (h.q - a.q).norm() + 0.5 * (h.q - b.q).norm();
    else if (a.ok) gap = (h.q - a.q).norm();
    else if (b.ok) gap = (h.q - b.q).norm();
    gap = std::max(gap, flat / kSpecMaxGainRatio);
    MirrorSpot m;
    m.q = h.q;
    m.sheet_n = h.normal;
    m.dir = h.dir;
    m.gain = cfg.peak * h.spec * h.fall * (flat / gap);
    m.half_gap_mm = std::max(gap, kSpecStepMm);
    out.spots.push_back(m);
  }
  if (out.spots.empty()) return out;
  out.cell_mm = std::max(4.0, 6 * sheet.sigma);
  out.lo = out.hi = out.spots.front().q;
  for (size_t k = 0; k < out.spots.size(); ++k) {
    const V3& q = out.spots[k].q;
    out.lo = out.lo.cwiseMin(q), out.hi = out.hi.cwiseMax(q);
    out.grid[spec_cell_key(spec_cell_of(q.x(), out.cell_mm), spec_cell_of(q.y(), out.cell_mm), spec_cell_of(q.z(), out.cell_mm))]
        .push_back(uint32_t(k));
  }
  return out;
}

// The spot of the false line nearest to p (within a cell), or null.
const MirrorSpot* MirrorLight::nearest(const V3& p) const {
  // A spot is taken only within cell_mm: nothing to look up farther than that from every spot.
  if (spots.empty() || ((p - lo).array() <= -cell_mm).any() || ((p - hi).array() >= cell_mm).any()) return nullptr;
  const int64_t ci = spec_cell_of(p.x(), cell_mm), cj = spec_cell_of(p.y(), cell_mm), ck = spec_cell_of(p.z(), cell_mm);
  const MirrorSpot* best = nullptr;
  double bd = cell_mm * cell_mm;
  for (int64_t i = ci - 1; i <= ci + 1; ++i)
    for (int64_t j = cj - 1; j <= cj + 1; ++j)
      for (int64_t k = ck - 1; k <= ck + 1; ++k) {
        auto it = grid.find(spec_cell_key(i, j, k));
        if (it == grid.end()) continue;
        for (uint32_t idx : it->second) {
          const double d2 = (spots[idx].q - p).squaredNorm();
          if (d2 < bd || (d2 == bd && best && idx < uint32_t(best - spots.data()))) bd = d2, best = &spots[idx];
        }
      }
  return best;
}

SpecularView::SpecularView(const IrJob& job, const Wall& wall, const Sheet& sheet, const Speckle& speckle,
                           const LaserConfig& cfg)
    : T_(*job.table),
      R_(job.cam.R),
      o_(job.cam.o),
      wall_(wall),
      sheet_(sheet),
      speckle_(speckle),
      cfg_(cfg),
      light_(job.mirror_light),
      pix_(pixel_angle(T_)),
      inv_2s2_(1.0 / (2 * sheet.sigma * sheet.sigma)) {}

// The direct ring's value at a wall point q lit by the sheet, seen from any direction.
double SpecularView::ring_at(const V3& q) const {
  const double dist = sheet_.dist(q);
  if (std::abs(dist) > sheet_.half_width) return 0;
  const SurfaceSample smp = wall_.surface().appearance(q.z() * 1e-3, clock_deg(q));
  const V3 nq = wall_.normal(q);
  const double cos_inc = std::max(0.0, (q - sheet_.centre).normalized().dot(nq));
  const double fall = cfg_.reference_range_mm / (q - sheet_.centre).norm();
  return cfg_.peak * double(smp.ir_reflectance) * cos_inc * fall * std::exp(-dist * dist * inv_2s2_) *
         speckle_.at(q.z(), fast_atan2(q.x(), -q.y()));
}

double SpecularView::signal(int u, int v) const {
  const V3 d = R_ * to_v3(T_.ray(u, v));
  const Span sp = wall_.span(o_, d);
  if (!sp.hit()) return 0;
  const double fine = std::max(1.0, sp.lo * pix_);
  const double s = wall_.first_hit(o_, d, sp, sp.hi, fine, kMaxMarchSteps);
  if (std::isnan(s)) return 0;
  const V3 h = o_ + s * d;
  const SurfaceSample smp = wall_.surface().appearance(h.z() * 1e-3, clock_deg(h));
  double out = 0;
  if (smp.specular > 0) out += smp.specular * mirrored(u, v, d, s, fine);
  if (!light_->spots.empty()) out += lit_by_mirror(u, v, h, double(smp.ir_reflectance));
  return out;
}

// The camera's path: the pixel's sub-rays reflected at the mirror, the ring where they land.
double SpecularView::mirrored(int u, int v, const V3& d, double s, double fine) const {
  const V3 h = o_ + s * d;
  const V3 nh = wall_.normal(h);
  if (!(d.dot(nh) > 0)) return 0;
  const V3 r = spec_reflect(d, nh);
  const double t = spec_bounce(wall_, h, r, fine);
  if (std::isnan(t)) return 0;
  // Only pixels whose reflected centre ray lands within a few pixel footprints of the sheet.
  const V3 q = h + t * r;
  if (std::abs(sheet_.dist(q)) > sheet_.half_width + std::max(0.5, 3 * (s + t) * pix_)) return 0;
  double acc = 0;
  for (int j = 0; j < kSpecSuper; ++j)
    for (int i = 0; i < kSpecSuper; ++i) {
      const V3 dk = R_ * interp_ray(T_, u - 0.5 + (i + 0.5) / kSpecSuper, v - 0.5 + (j + 0.5) / kSpecSuper);
      const double sk = wall_.near_hit(o_, dk, s, fine);
      if (!(sk < kMaxRangeMm)) continue;
      const V3 hk = o_ + sk * dk;
      const V3 nk = wall_.normal(hk);
      if (!(dk.dot(nk) > 0)) continue;
      const V3 rk = spec_reflect(dk, nk);
      const double tk = spec_bounce(wall_, hk, rk, fine);
      if (std::isnan(tk)) continue;
      acc += ring_at(hk + tk * rk);
    }
  return acc / (kSpecSuper * kSpecSuper);
}

// The light's path: the wall at the pixel lit by the false line's nearest spot, over the
// pixel's sub-rays on the tangent plane at the centre hit.
double SpecularView::lit_by_mirror(int u, int v, const V3& h, double reflectance) const {
  const MirrorSpot* m = light_->nearest(h);
  if (!m) return 0;
  const V3 nh = wall_.normal(h);
  const double cos_inc = std::max(0.0, m->dir.dot(nh));
  if (!(cos_inc > 0) || !(reflectance > 0)) return 0;
  const double plane = (h - o_).dot(nh);
  double acc = 0;
  for (int j = 0; j < kSpecSuper; ++j)
    for (int i = 0; i < kSpecSuper; ++i) {
      const V3 dk = R_ * interp_ray(T_, u - 0.5 + (i + 0.5) / kSpecSuper, v - 0.5 + (j + 0.5) / kSpecSuper);
      const double den = dk.dot(nh);
      if (!(std::abs(den) > 1e-9)) continue;
      const V3 hk = o_ + (plane / den) * dk;
      const V3 w = hk - m->q;
      const double dist = w.dot(m->sheet_n);
      if (std::abs(dist) > sheet_.half_width) continue;
      // Past the line's last spot: not lit.
      if (w.squaredNorm() - dist * dist > m->half_gap_mm * m->half_gap_mm) continue;
      acc += std::exp(-dist * dist * inv_2s2_) * speckle_.at(hk.z(), fast_atan2(hk.x(), -hk.y()));
    }
  return m->gain * reflectance * cos_inc * acc / (kSpecSuper * kSpecSuper);
}

}  // namespace pipescan::sim::detail
