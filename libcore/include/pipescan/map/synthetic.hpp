#pragma once
// Synthetic raycast output (deployment.yml, rings/rings.csv, rings/profiles.csv) from a
// radius function, for the grid's unit tests and the heat-map benchmark: exact, fast and
// independent of pipesim's rendering and raycast's fitting.
#include <functional>
#include <string>
#include <vector>

namespace pipescan::map {

struct SyntheticRings {
  std::string pipe_id = "SYN-1", stage = "survey", date = "2026-01-02";
  double nominal_diameter_mm = 445;
  int direction = 1;
  int rays = 1000;
  // Ring chainages (m); when empty: from start_chainage_m, speed_mps / fps, over length_m.
  std::vector<double> ring_chainage_m;
  double start_chainage_m = 0, length_m = 1, speed_mps = 0.2, fps = 30;
  // Wall radius (mm) at a chainage (m) and clock angle (deg); default a 222.5 mm cylinder.
  std::function<double(double chainage_m, double clock_deg)> radius_mm;
  // Added to the radius of ray `ray` of ring `ring` (measurement noise); default none.
  std::function<double(long ring, int ray)> radius_noise_mm;
  // Axial offset (mm) of each ray's point ahead of the ring centre (a tilted ring); default 0.
  std::function<double(long ring, double clock_deg)> axial_mm;
  // Ray validity and confidence; default valid, 1.
  std::function<bool(long ring, int ray)> valid;
  std::function<double(long ring, int ray)> confidence;
  // rings.csv's ahead_mm: the laser ring's distance ahead of the camera.
  double ahead_mm = 300;
  // Also <rings_dir>/cloud.ply as raycast writes it (x y z rgb confidence frame; z = the ring's
  // chainage in mm + direction * axial_mm; x to 3 o'clock, y to 6).
  bool write_cloud = false;
  // Colour of a ray; default (100, 110, 120).
  std::function<void(double chainage_m, double clock_deg, unsigned char rgb[3])> rgb;
};

// Writes <deployment>/deployment.yml and <rings_dir>/{rings.csv,profiles.csv}. The ring's
// fit radius is the median of its valid rays' radii; deviation_mm = radius - fit radius.
// Each ray sits at the ring's chainage + direction * axial_mm / 1000 and samples radius_mm
// there. Returns the number of rings.
long write_synthetic_rings(const std::string& deployment, const std::string& rings_dir, const SyntheticRings& spec);

}  // namespace pipescan::map
