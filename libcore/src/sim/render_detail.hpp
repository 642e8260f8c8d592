#pragma once
// What the renderer's passes share (render.cpp, ray_table.cpp, render_ir.cpp,
// render_rgb.cpp): camera placements, the laser sheet, the row-stripe thread pool, and the
// two image passes. Private to libcore/src/sim.
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <exception>
#include <thread>
#include <unordered_map>
#include <vector>

#include "pipescan/core/threads.hpp"
#include "render_noise.hpp"
#include "render_wall.hpp"

namespace pipescan::sim::detail {

// A camera placed in the pipe frame: centre and pipe_from_camera rotation.
struct CamPlacement {
  V3 o;
  Eigen::Matrix3d R;
};

// The laser sheet in the pipe frame: unit normal (the robot axis) and its centre point,
// which is also where the conical mirror's apex sits.
// A cone projector (cone = true): the surface of the cone of half-angle a about n with its
// apex at `centre`, opening along n; dist is then the signed distance in the cone's
// meridian plane, h sin a - r cos a (h along n, r off it), which is the plane's for a = 90.
struct Sheet {
  V3 n, centre;
  double sigma, half_width;
  bool cone = false;
  double sin_a = 1, cos_a = 0;
  double dist(const V3& p) const {
    if (!cone) return (p - centre).dot(n);
    const V3 w = p - centre;
    const double h = w.dot(n);
    return h * sin_a - (w - h * n).norm() * cos_a;
  }
};

// Worker threads: n, or one per core for 0 (the project's one convention).
inline int resolve_threads(int n) { return core::worker_threads(n); }

// Rows are cut into fixed stripes that workers take in turn; every pixel is a pure function
// of its inputs, so which thread takes which stripe cannot change a byte.
template <class F>
void for_stripes(int threads, int rows, int stripe, const F& body) {
  const int n = (rows + stripe - 1) / stripe;
  std::atomic<int> next{0};
  std::vector<std::exception_ptr> errors(size_t(std::max(1, threads)));
  auto work = [&](size_t w) {
    try {
      for (int s = next++; s < n; s = next++) body(s * stripe, std::min(rows, (s + 1) * stripe));
    } catch (...) {
      errors[w] = std::current_exception();
      next = n;  // the others stop at their next stripe
    }
  };
  const int k = std::clamp(threads, 1, std::max(1, n));
  std::vector<std::thread> pool;
  for (int w = 1; w < k; ++w) pool.emplace_back(work, size_t(w));
  work(0);
  for (auto& t : pool) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}
constexpr int kStripeRows = 8;
template <class F>
void for_rows(int threads, int rows, const F& body) {
  for_stripes(threads, rows, kStripeRows, [&](int v0, int v1) {
    for (int v = v0; v < v1; ++v) body(v);
  });
}

// Angular size of one pixel near the image centre (rad): sets march steps and margins.
inline double pixel_angle(const RayTable& T) {
  const int u = T.width() / 2, v = T.height() / 2;
  const cv::Vec3f a = T.ray(u, v), b = T.ray(u + 1, v);
  return std::acos(std::clamp(double(a.dot(b)), -1.0, 1.0));
}

// The light a mirror throws on the wall (render_ir.cpp): spots along the false line,
// each with the reflected sheet's local normal, the light's direction and its grey level at
// reflectance 1 (before the sheet's profile), on a grid of cells for the nearest-spot query.
struct MirrorSpot {
  V3 q, sheet_n, dir;
  double gain = 0, half_gap_mm = 0;
};
struct MirrorLight {
  std::vector<MirrorSpot> spots;
  double cell_mm = 4;
  V3 lo = V3::Zero(), hi = V3::Zero();  // the spots' bounding box
  std::unordered_map<uint64_t, std::vector<uint32_t>> grid;
  const MirrorSpot* nearest(const V3& p) const;
};

struct IrJob {
  const RayTable* table;
  CamPlacement cam;
  uint64_t stream;
  const MirrorLight* mirror_light = nullptr;  // set exactly when the surface has mirrors (has_specular)
};

// Traces the sheet onto the wall's mirrors and their reflected light to its second hit.
MirrorLight trace_mirror_light(const Wall& wall, const Sheet& sheet, const LaserConfig& cfg);

// The mirrored light's grey level in one IR camera's pixels (render_ir.cpp), for a
// surface with has_specular(): a full ray cast per pixel, so only then.
class SpecularView {
 public:
  SpecularView(const IrJob& job, const Wall& wall, const Sheet& sheet, const Speckle& speckle, const LaserConfig& cfg);
  double signal(int u, int v) const;

 private:
  double ring_at(const V3& q) const;
  double mirrored(int u, int v, const V3& d, double s, double fine) const;
  double lit_by_mirror(int u, int v, const V3& h, double reflectance) const;
  const RayTable& T_;
  const Eigen::Matrix3d& R_;
  const V3& o_;
  const Wall& wall_;
  const Sheet& sheet_;
  const Speckle& speckle_;
  const LaserConfig& cfg_;
  const MirrorLight* light_;
  const double pix_, inv_2s2_;
};

// One IR image (render_ir.cpp): ambient + noise everywhere, the laser sheet on the wall
// integrated over each pixel near it.
cv::Mat render_ir(const IrJob& job, const Wall& wall, const Sheet& sheet, const Speckle& speckle,
                  const LaserConfig& cfg, uint64_t seed, int threads);

// The RGB image (render_rgb.cpp): the wall's colour under the robot's light, 8-bit BGR.
cv::Mat render_rgb(const RayTable& T, const CamPlacement& cam, const Wall& wall, const RgbConfig& cfg,
                   uint64_t seed, int threads);

// A colour camera's frame of a visible red laser (render_red.cpp): the wall's colour through
// the job's lens and placement, plus the laser's ring (render_ir's model, without ambient or
// read noise) added mostly to the red channel; 8-bit BGR.
cv::Mat render_red_laser(const IrJob& job, const Wall& wall, const Wall& wall_rgb, const Sheet& sheet,
                         const Speckle& speckle, const LaserConfig& laser, const RgbConfig& rgb, uint64_t seed,
                         int threads);

}  // namespace pipescan::sim::detail
