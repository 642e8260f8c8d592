// Renderer throughput: one frame = left + right IR + RGB at 1280x720 (the robot's 30 fps
// rig). items_per_second is frames per second; docs/rendering.md quotes the numbers.
#include <benchmark/benchmark.h>

#include <cmath>
#include <thread>

#include "pipescan/sim/render.hpp"
#include "pipescan/sim/scene.hpp"
#include "pipescan/sim/scene_surface.hpp"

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

// The wall of samples/scenes/lab-445.yml (what `make demo` renders): ovality, roughness, the
// thesis's plates, profile, dimple and wrinkle, colour stripes and a dark patch, through
// ScenePipeSurface (defects binned by chainage, local radius bounds).
const Scene& lab_scene() {
  static const Scene scene = parse_scene(
      "%YAML:1.0\n"
      "deployment: { pipe_id: \"LAB-SW445\", stage: \"lab\" }\n"
      "pipe:\n"
      "  nominal_diameter_mm: 445\n"
      "  length_m: 2.0\n"
      "  ovality: { major_mm: 445.8, minor_mm: 444.3, axis_deg: 80 }\n"
      "  geometry_seed: 445\n"
      "  roughness_mm: 0.15\n"
      "defects:\n"
      "  - { type: plate, chainage_m: 0.48, clock_deg: 90, length_mm: 60, width_mm: 250, height_mm: 13 }\n"
      "  - { type: plate, chainage_m: 0.60, clock_deg: 270, length_mm: 250, width_mm: 60, height_mm: 6 }\n"
      "  - { type: plate, chainage_m: 0.72, clock_deg: 45, length_mm: 60, width_mm: 60, height_mm: 1 }\n"
      "  - { type: plate, chainage_m: 0.82, clock_deg: 135, length_mm: 60, width_mm: 120, height_mm: 14,\n"
      "      rgb: [ 0.03, 0.03, 0.03 ], ir_reflectance: 0.03 }\n"
      "  - { type: bump, profile: triangle, chainage_m: 0.96, clock_deg: 225, length_mm: 110, width_mm: 110,\n"
      "      height_mm: 15, rgb: [ 0.92, 0.92, 0.90 ] }\n"
      "  - { type: dimple, chainage_m: 1.09, clock_deg: 30, length_mm: 80, width_mm: 80, height_mm: 4 }\n"
      "  - { type: wrinkle, chainage_m: 1.20, clock_deg: 315, length_mm: 90, width_mm: 150, height_mm: 3, waves: 3 }\n"
      "colour:\n"
      "  base_rgb: [ 0.50, 0.49, 0.46 ]\n"
      "  texture: 0.12\n"
      "  ir_reflectance: 0.75\n"
      "  patches:\n"
      "    - { chainage_m: 0.85, clock_deg: 330, length_mm: 500, width_mm: 40, rgb: [ 0.80, 0.08, 0.07 ], ir_reflectance: 0.7 }\n"
      "    - { chainage_m: 0.85, clock_deg: 345, length_mm: 500, width_mm: 40, rgb: [ 0.08, 0.65, 0.12 ], ir_reflectance: 0.7 }\n"
      "    - { chainage_m: 0.85, clock_deg: 0, length_mm: 500, width_mm: 40, rgb: [ 0.07, 0.12, 0.75 ], ir_reflectance: 0.7 }\n"
      "    - { chainage_m: 1.15, clock_deg: 180, length_mm: 150, width_mm: 150, rgb: [ 0.04, 0.04, 0.04 ], ir_reflectance: 0.04 }\n",
      "lab-445.yml");
  return scene;
}

void run(benchmark::State& state, const PipeSurface& wall, double chainage_m = 0.95, double laser_mm = 250) {
  static const pipescan::deploy::StereoCalib rig = default_rig();
  LaserConfig laser;
  laser.distance_mm = laser_mm;
  Renderer renderer(rig, laser, RgbConfig{});
  renderer.set_threads(int(state.range(0)));
  RobotPose pose;
  pose.chainage_m = chainage_m;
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
// The lab scene's robot mid-run, the laser ring (300 mm ahead, as in the scene) on the plates.
void BM_RenderFrame_LabScene445(benchmark::State& state) {
  static const ScenePipeSurface wall(lab_scene());
  run(state, wall, 0.5, 300);
}

// A run's set-up: one camera's ray table at 1280x720, the default rig's lens through the
// analytic inversion (Arg 0) and through OpenCV's undistortPoints (Arg 1: the path a tilted
// sensor model takes; a 1e-12 rad tilt sends the same lens there).
void BM_RayTable(benchmark::State& state) {
  const pipescan::deploy::StereoCalib rig = default_rig(60, 125, 1280, 720);
  cv::Mat D = cv::Mat::zeros(1, 14, CV_64F);
  for (int i = 0; i < 5; ++i) D.at<double>(0, i) = rig.D1.at<double>(0, i);
  if (state.range(0)) D.at<double>(0, 12) = 1e-12;
  for (auto _ : state) {
    RayTable t(rig.K1, D, rig.image_width, rig.image_height);
    benchmark::DoNotOptimize(t.ray(0, 0));
  }
}

}  // namespace

BENCHMARK(BM_RayTable)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RenderFrame_Cylinder445)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RenderFrame_LabWall445)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RenderFrame_LabScene445)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
