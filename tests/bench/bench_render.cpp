// Renderer throughput: one frame = left + right IR + RGB at 1280x720 (the robot's 30 fps
// rig). items_per_second is frames per second; docs/rendering.md quotes the numbers.
#include <benchmark/benchmark.h>

#include <cmath>
#include <thread>

#include "pipescan/sim/render.hpp"

namespace {

using namespace pipescan::sim;
constexpr double kPi = 3.14159265358979323846;

// A lab-pipe-like 445 mm wall: slight ovality, an inward bump, an outward dimple, a joint
// groove, colour stripes and a dark patch, so the general (marching) ray caster is timed.
class LabWall : public PipeSurface {
 public:
  double radius_mm(double z_m, double th) const override {
    const double t = th * kPi / 180, z = z_m * 1000;
    double r = 222.5 + 1.5 * std::cos(2 * t);  // 3 mm ovality
    auto cap = [&](double z0, double th0, double h, double a) {
      if (std::abs(z - z0) >= a) return 0.0;  // the cheap rejection a real scene would do
      const double dx = std::remainder(th - th0, 360.0) * kPi / 180 * 222.5, dz = z - z0;
      const double q = std::hypot(dx, dz) / a;
      return q >= 1 ? 0.0 : h * 0.5 * (1 + std::cos(kPi * q));
    };
    r -= cap(1200, 90, 10, 40);   // bump 10 mm
    r += cap(1250, 250, 5, 30);   // dimple 5 mm
    const double g = (z - 1300) / 4;  // joint groove 2 mm deep, 8 mm wide
    if (std::abs(g) < 1) r += 2 * (1 - g * g);
    return r;
  }
  SurfaceSample sample(double z_m, double th) const override {
    SurfaceSample s;
    s.radius_mm = radius_mm(z_m, th);
    const bool stripe = std::fmod(std::abs(z_m * 1000), 100.0) < 20;  // 20 mm stripes every 100 mm
    s.rgb[0] = stripe ? 0.8f : 0.45f;
    s.rgb[1] = stripe ? 0.2f : 0.42f;
    s.rgb[2] = stripe ? 0.1f : 0.38f;
    s.ir_reflectance = (th > 300 && th < 330) ? 0.05f : 0.5f;
    return s;
  }
  double min_radius_mm() const override { return 222.5 - 1.5 - 10; }
  double max_radius_mm() const override { return 222.5 + 1.5 + 5 + 2; }
};

void run(benchmark::State& state, const PipeSurface& wall) {
  static const pipescan::deploy::StereoCalib rig = default_rig();
  LaserConfig laser;
  laser.distance_mm = 250;
  Renderer renderer(rig, laser, RgbConfig{});
  renderer.set_threads(int(state.range(0)));
  RobotPose pose;
  pose.chainage_m = 0.95;
  pose.yaw_deg = 1.5;
  pose.lateral_x_mm = 4;
  uint64_t seed = 1;
  for (auto _ : state) {
    FrameImages f = renderer.render(wall, pose, seed++);
    benchmark::DoNotOptimize(f.left.data);
  }
  state.SetItemsProcessed(state.iterations());  // frames
}

void BM_RenderFrame_Cylinder445(benchmark::State& state) { run(state, CylinderSurface(222.5, 0.5f, 0.6f)); }
void BM_RenderFrame_LabWall445(benchmark::State& state) { run(state, LabWall()); }

}  // namespace

BENCHMARK(BM_RenderFrame_Cylinder445)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RenderFrame_LabWall445)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
