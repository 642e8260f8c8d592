#pragma once
// Water and deposits in the invert (scene section `invert`, docs/pipesim.md): the wall as the
// cameras see it with a level water surface and raised deposits at the bottom. A PipeSurface
// wrapped around the scene's wall, so a scene without them renders exactly as before.
#include <cmath>
#include <vector>

#include "pipescan/sim/scene.hpp"
#include "pipescan/sim/scene_surface.hpp"
#include "pipescan/sim/world.hpp"

namespace pipescan::sim {

class InvertSurface : public PipeSurface {
 public:
  // `wall` must outlive this surface.
  InvertSurface(const Scene& scene, const PipeSurface& wall);

  // The wall, or the floor (water or deposit) where it is nearer the axis. In polar form a
  // level surface y = h (pipe frame, y toward 6 o'clock) is r = h / -cos(theta).
  double radius_mm(double chainage_m, double clock_deg) const override;
  SurfaceSample sample(double chainage_m, double clock_deg) const override;
  SurfaceSample appearance(double chainage_m, double clock_deg) const override;
  bool has_specular() const override { return water_.specular > 0 || wall_.has_specular(); }
  double min_radius_mm() const override { return min_r_; }
  double max_radius_mm() const override { return wall_.max_radius_mm(); }
  RadiusBounds radius_bounds(double chainage_lo_m, double chainage_hi_m, double clock_from_deg,
                             double clock_span_deg) const override;

  // Truth along the pipe (mm above the bore's invert): the water's depth, the deposits'
  // nominal height (without their roughness), and the floor's level (the larger).
  double water_depth_mm(double chainage_m) const;
  double sediment_height_mm(double chainage_m) const;
  double invert_radius_mm() const { return invert_r_; }

  // What a point of the floor is: 0 wall, 1 water, 2 deposit.
  enum class Kind { Wall, Water, Deposit };
  Kind kind(double chainage_m, double clock_deg) const;
  const WaterSpec& water() const { return water_; }

 private:
  // The floor's level above the invert at a point (deposits with their roughness, water).
  double level_mm(double chainage_m, double clock_deg, Kind* kind) const;
  double floor_radius_mm(double level_mm, double clock_deg) const;
  SurfaceSample floor_sample(Kind k, double chainage_m, double clock_deg) const;

  const PipeSurface& wall_;
  WaterSpec water_;
  std::vector<Sediment> sediment_;
  std::vector<WallNoise> sediment_noise_;
  std::vector<double> noise_scale_;  // per deposit: roughness_mm / the noise's RMS
  static constexpr double kInfMm = 1e30;
  double invert_r_ = 0;     // bore radius at 6 o'clock
  double max_level_mm_ = 0; // the deepest water or highest deposit anywhere (with roughness)
  double min_r_ = 0;
  double lo_m_ = 0, hi_m_ = 0;  // chainages the floor spans
  // Clock angles farther than this from 6 o'clock never have the floor nearer the axis than the
  // wall (-1: nowhere does), so the floor is not evaluated there: the renderer's probes spend
  // most of their time on the wall.
  double floor_half_deg_ = 90;
  // Whether the floor may be nearer the axis than the wall at this point.
  bool floor_may_show(double chainage_m, double clock_deg) const {
    return chainage_m >= lo_m_ && chainage_m <= hi_m_ && clock_deg > 90 && clock_deg < 270 &&
           std::abs(clock_deg - 180) <= floor_half_deg_;
  }
};

}  // namespace pipescan::sim
