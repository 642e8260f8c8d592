// Defects where the signal is weak (docs/defects.md, "Significance" and "Types"): a weak plate
// typed by its shape like a thick one, a plate's fragments that are not waves, a clean realistic
// wall without defects, and a protrusion's shadow unmeasured on the grid and the heat-map sheet.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "defect_test_grids.hpp"
#include "pipescan/map/defect_detection.hpp"
#include "pipescan/map/defects.hpp"
#include "pipescan/map/heatmap.hpp"
#include "pipescan/map/synthetic.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using namespace pipescan::test_grids;
using map::Defect;
using map::DefectOptions;
using map::Grid;

namespace {

// A wall as a scan reads it: white noise (the rays) plus roughness correlated over ~8 mm, each
// `rms_mm` (sigma ~0.21 mm together, as defects-445's 0.21); seeded.
void add_wall_noise(Grid& g, double rms_mm, unsigned seed) {
  cv::Mat1f rough(g.rows(), g.rays);
  cv::RNG rng(seed);
  rng.fill(rough, cv::RNG::NORMAL, 0, 1);
  cv::GaussianBlur(rough, rough, cv::Size(0, 0), 8.0 / g.arc_step_mm() / 2, 8.0 / g.step_mm / 2, cv::BORDER_REFLECT);
  cv::Scalar m, sd;
  cv::meanStdDev(rough, m, sd);
  g.radius_mm += rough * (rms_mm / sd[0]);
}

// A flat plate (1 mm ramps) of height h (inward), length x width mm, centred at (ch_m, clock).
void add_plate(Grid& g, double ch_m, double clock, double len, double wid, double h, double top_noise = 0,
               const cv::Mat1f* top_field = nullptr) {
  for (int r = 0; r < g.rows(); ++r)
    for (int c = 0; c < g.rays; ++c) {
      const double dz = std::abs(g.chainage_m(r) - ch_m) * 1000;
      const double arc = std::abs(wrap180(g.clock_deg(c) - clock)) * M_PI / 180 * kR;
      const double f = std::clamp(len / 2 - dz, 0.0, 1.0) * std::clamp(wid / 2 - arc, 0.0, 1.0);
      g.radius_mm(r, c) -= float(f * (h + (top_field ? top_noise * (*top_field)(r, c) : 0.0)));
    }
}

}  // namespace

TEST(Defects, WeakPlateIsTypedByItsShapeNotItsHeight) {
  // A flat 60 x 60 mm plate 1 mm high is a bulge like the same plate 13 mm high, on a realistic
  // wall (sigma 0.21 mm: 1 mm is 4.8 sigma) and on a quiet wall with a rough top (0.3 mm of 6 mm
  // roughness on a 1 mm top: its dips made 2 crests, "wrinkle", against the wall's sigma).
  int n = 0;
  for (unsigned seed = 1; seed <= 4; ++seed)
    for (double h : {1.0, 13.0}) {
      Grid g = make_grid(160, 1000, 2.5, 0.15, seed);
      add_wall_noise(g, 0.15, seed);
      add_plate(g, 1.2, 45, 60, 60, h);
      update_deviation(g);
      const auto res = map::detect_defects(g, DefectOptions{});
      ASSERT_EQ(res.defects.size(), 1u) << "h " << h << " seed " << seed;
      EXPECT_EQ(res.defects[0].type, "bulge") << "h " << h << " seed " << seed;
      EXPECT_NEAR(res.defects[0].centre_chainage_m, 1.2, 0.005);
      ++n;
    }
  for (unsigned seed = 1; seed <= 4; ++seed) {
    Grid g = make_grid(160, 1000, 2.5, 0.08, seed);
    cv::Mat1f top(g.rows(), g.rays);
    cv::RNG rng(seed);
    rng.fill(top, cv::RNG::NORMAL, 0, 1);
    cv::GaussianBlur(top, top, cv::Size(0, 0), 6.0 / g.arc_step_mm(), 6.0 / g.step_mm, cv::BORDER_REFLECT);
    cv::Scalar m, sd;
    cv::meanStdDev(top, m, sd);
    top /= sd[0];
    add_plate(g, 1.2, 45, 60, 60, 1.0, 0.3, &top);
    update_deviation(g);
    const auto res = map::detect_defects(g, DefectOptions{});
    ASSERT_EQ(res.defects.size(), 1u) << "rough top, seed " << seed;
    EXPECT_EQ(res.defects[0].type, "bulge") << "rough top, seed " << seed << ": " << res.defects[0].ridges << " crests";
  }
  EXPECT_EQ(n, 8);
}

TEST(Defects, CleanRealisticWallGivesNoDefectAndCountsWhatTheNoiseGateDropped) {
  // 1 m of clean pipe, 2.5 mm rows x 1000 rays, the wall noise above; one sector 1.6x noisier
  // (stereo at a shallow angle). Seeded regions whose peak is below 5 x the noise around them
  // are counted (below_noise), not reported.
  size_t dropped = 0;
  for (unsigned seed = 1; seed <= 6; ++seed) {
    Grid g = make_grid(400, 1000, 2.5, 0.15, seed);
    add_wall_noise(g, 0.15, seed + 100);
    cv::RNG rng(seed + 200);
    for (int r = 0; r < g.rows(); ++r)
      for (int c = 0; c < g.rays; ++c)
        if (g.clock_deg(c) >= 200 && g.clock_deg(c) < 235) g.radius_mm(r, c) += float(rng.gaussian(0.2));
    update_deviation(g);
    const auto res = map::detect_defects(g, DefectOptions{});
    EXPECT_EQ(res.defects.size(), 0u) << "seed " << seed << ": " << (res.defects.empty() ? 0.0 : res.defects[0].peak_mm);
    dropped += res.below_noise;
  }
  std::printf("clean realistic wall, 6 x 1 m: 0 defects, %zu seeded regions below the noise gate\n", dropped);
}

TEST(Defects, ProtrusionShadowIsUnseenOnTheSheetAndNoDefect) {
  // lab-445's 13 mm plate, 60 mm long x 100 mm around at 3 o'clock, rings 16 mm apart, camera
  // 300 mm behind the laser: the ring 8 mm past the far edge (within the 17.5 mm shadow) has no
  // ray over the plate. Those columns' rows between the last ring on the plate and the next ring
  // are not filled (a ramp there beside the measured wall of the columns around is the comb):
  // unmeasured, drawn grey and hatched on the sheet, never a defect.
  const double za = 1120, zb = 1180, h = 13, half_deg = 50 / kR * 180 / M_PI;
  test::TempDir t;
  map::SyntheticRings spec;
  spec.rays = 360;
  for (double z = 904; z <= 1400; z += 16) spec.ring_chainage_m.push_back(z / 1000);  // rings at 1176, 1192, 1208
  auto on_plate = [&](double clock) { return std::abs(wrap180(clock - 90)) <= half_deg; };
  auto hidden = [&](long ring, int ray) {
    const double z = spec.ring_chainage_m[size_t(ring)] * 1000;
    return z > zb && z < zb + 300 * h / kR && on_plate(360.0 * ray / spec.rays);
  };
  spec.radius_mm = [&](double ch_m, double clock) {
    const double z = ch_m * 1000;
    return z >= za && z <= zb && on_plate(clock) ? kR - h : kR;
  };
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.05);
  spec.radius_noise_mm = [&](long, int) { return noise(rng); };
  spec.valid = [&](long ring, int ray) { return !hidden(ring, ray); };
  map::write_synthetic_rings(t.path(), t.file("rings"), spec);
  const Grid g = map::load_grid(t.path(), t.file("rings"), map::DefectsToolOptions::fine_grid());
  ASSERT_FALSE(g.occluded.empty());
  EXPECT_GT(g.cells_occluded, 0);
  // The shadow: rows strictly between the rings at 1176 and 1208 mm, in the plate's columns.
  const int col = 90, beside = 180;  // 3 o'clock (on the plate) and 6 o'clock (the wall)
  int shadow_cells = 0;
  for (int r = 0; r < g.rows(); ++r) {
    const double z = g.chainage_m(r) * 1000;
    if (z > 1176 + 1.25 && z < 1208 - 1.25) {
      EXPECT_TRUE(std::isnan(g.radius_mm(r, col))) << "row at " << z << " mm";
      EXPECT_TRUE(g.occluded(r, col)) << "row at " << z << " mm";
      EXPECT_TRUE(std::isfinite(g.radius_mm(r, beside))) << "row at " << z << " mm: the wall beside is filled";
      ++shadow_cells;
    }
  }
  EXPECT_GT(shadow_cells, 5);
  // The sheet: every plot pixel over the shadow is the grey of no data or its hatching.
  map::HeatmapOptions opt;
  const cv::Mat3b img = map::render_sheet(g, 1.0, 1.4, 15.0, opt, 1, 1);
  const int ml = 90, mt = 74, W = opt.sheet_width_px, H = opt.sheet_height_px;
  int grey = 0, hatched = 0, other = 0;
  for (int x = 0; x < W; ++x) {
    const double z = 1000 + 400.0 * (x + 0.5) / W;
    if (!(z > 1176 + 2.5 && z < 1208 - 2.5)) continue;
    for (int y = 0; y < H; ++y) {
      const double clock = 360.0 * (y + 0.5) / H;
      if (std::abs(wrap180(clock - 90)) > half_deg - 2) continue;
      const cv::Vec3b p = img(mt + y, ml + x);
      if (p == cv::Vec3b(128, 128, 128)) ++grey;
      else if (p == cv::Vec3b(90, 90, 90)) ++hatched;
      else ++other;
    }
  }
  EXPECT_GT(grey, 0);
  EXPECT_GT(hatched, 0);
  EXPECT_EQ(other, 0) << "a shadow pixel in a colour of the scale: drawn as if measured";
  // Defects: the plate, nothing in its shadow.
  const auto res = map::detect_defects(g, DefectOptions{});
  ASSERT_EQ(res.defects.size(), 1u);
  EXPECT_EQ(res.defects[0].type, "bulge");
  EXPECT_NEAR(res.defects[0].peak_mm, -h, 0.2);
  EXPECT_TRUE(res.defects[0].touches_unmeasured);
}

TEST(Defects, FragmentsOfAPlateAreNotWaves) {
  // A 60 x 60 mm, 2 mm plate cut by an X of 3 mm-wide cracks (a weak plate's top cut by the
  // growth threshold falls apart the same way): 4 parts merged within the merge gap, which the
  // parts rule took for a wrinkle's waves. Only two of them span the plate's width, and they
  // are not three one after another along the axis: a bulge.
  Grid g = make_grid(160, 1000, 2.5, 0.05, 4);
  const double ch = 1.2, clock = 45;
  for (int r = 0; r < g.rows(); ++r)
    for (int c = 0; c < g.rays; ++c) {
      const double x = (g.chainage_m(r) - ch) * 1000, y = wrap180(g.clock_deg(c) - clock) * M_PI / 180 * kR;
      if (std::abs(x) > 30 || std::abs(y) > 30) continue;
      if (std::abs(x - y) / std::sqrt(2.0) < 1.5 || std::abs(x + y) / std::sqrt(2.0) < 1.5) continue;
      g.radius_mm(r, c) -= 2;
    }
  update_deviation(g);
  const auto res = map::detect_defects(g, DefectOptions{});
  ASSERT_EQ(res.defects.size(), 1u);
  EXPECT_GE(res.defects[0].parts, 3);
  EXPECT_EQ(res.defects[0].type, "bulge") << res.defects[0].parts << " parts, " << res.defects[0].ridges << " crests";
}

namespace {

// A short stretch as raycast writes it: `rings` rings 13 mm apart (the mono scenes'), each
// tilted by `tilt_deg` (its rays up to R tan(tilt) ahead of and behind its centre, so the
// grid's first and last rows hold an arc of the first and last ring), `oval_pct` oval with its
// major axis at 45 deg, the ring's centre 1.3 mm off (raycast's circle
// centre in mono-600-cone); `wall` adds to the radius. Written and loaded as raycast's output is (map::load_grid at the defects tool's rows).
Grid short_tilted_stretch(const test::TempDir& t, int rings, double tilt_deg, double oval_pct, unsigned seed,
                          const std::function<double(double, double)>& wall) {
  map::SyntheticRings spec;
  for (int k = 0; k < rings; ++k) spec.ring_chainage_m.push_back(0.754 + 0.013 * k);
  const double lead_mm = kR * std::tan(tilt_deg * M_PI / 180);
  spec.axial_mm = [lead_mm](long, double clock) { return lead_mm * std::sin((clock + 20) * M_PI / 180); };
  spec.radius_mm = [&wall, oval_pct](double ch_m, double clock) {
    return kR + 1.3 * std::cos((clock - 230) * M_PI / 180) + kR * oval_pct / 200 * std::cos(2 * (clock - 45) * M_PI / 180) +
           (wall ? wall(ch_m, clock) : 0.0);
  };
  // Per ray 0.15 mm of white noise, per ring 0.2 mm of smooth shape (3rd and 4th harmonics,
  // phases of its own: what a ring's fit leaves), which an arc's fit amplifies like any misfit.
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 0.15);
  std::uniform_real_distribution<double> phase(0, 2 * M_PI);
  std::vector<double> p3, p4;
  for (int k = 0; k < rings; ++k) p3.push_back(phase(rng)), p4.push_back(phase(rng));
  spec.radius_noise_mm = [&](long ring, int ray) {
    const double t = 2 * M_PI * ray / spec.rays;
    return noise(rng) + 0.2 * std::cos(3 * t + p3[size_t(ring)]) + 0.2 * std::cos(4 * t + p4[size_t(ring)]);
  };
  map::write_synthetic_rings(t.path(), t.file("rings"), spec);
  return map::load_grid(t.path(), t.file("rings"), map::DefectsToolOptions::fine_grid());
}

}  // namespace

TEST(Defects, ShortStretchEndsMakeNoDefectAndAPlateAtAnEndIsSized) {
  // The rows at a run's ends hold an arc of its first or last ring (a tilted ring spans several
  // rows): a per-row fit of the mean radius and the centre offset on such an arc trades one for
  // the other, and read 0.7-1.4 mm "bulges" there on the 12-ring mono stretches. A plate at the
  // last ring is still found, with its height. Tilts up to 7.2 deg (yaw 6 and pitch -4, the
  // tilt-ovality scenes': a row holding 200 deg of a ring still misreads), round and 3 % oval.
  struct Case {
    double tilt_deg, oval_pct;
  };
  int ends = 0;
  double worst_plate = 0;
  for (Case k : {Case{0.3, 0}, Case{1, 0}, Case{4, 0}, Case{7.2, 3}})
    for (unsigned seed = 1; seed <= 3; ++seed) {
      const double tilt = k.tilt_deg;
      test::TempDir t;
      const Grid g = short_tilted_stretch(t, 12, tilt, k.oval_pct, seed, nullptr);
      const auto clean = map::detect_defects(g, DefectOptions{});
      for (const Defect& d : clean.defects)
        ADD_FAILURE() << "tilt " << tilt << " oval " << k.oval_pct << " seed " << seed << ": false " << d.type << " " << d.peak_mm << " mm at "
                      << d.extent.chainage_start_m << "-" << d.extent.chainage_end_m << " m";
      ends += int(clean.defects.size());
      // A plate 6 mm high (inward), 40 mm long x 80 mm around at 4 o'clock, its far edge past the
      // last ring: the stretch ends on it.
      test::TempDir tp;
      const Grid gp = short_tilted_stretch(tp, 12, tilt, k.oval_pct, seed, [](double ch_m, double clock) {
        const double z = ch_m * 1000, arc = std::abs(wrap180(clock - 120)) * M_PI / 180 * kR;
        return z > 872 && z < 912 && arc < 40 ? -6.0 : 0.0;
      });
      const auto plate = map::detect_defects(gp, DefectOptions{});
      ASSERT_EQ(plate.defects.size(), 1u) << "tilt " << tilt << " seed " << seed;
      EXPECT_EQ(plate.defects[0].direction, "inward");
      EXPECT_NEAR(plate.defects[0].peak_mm, -6.0, 0.3) << "tilt " << tilt << " seed " << seed;
      EXPECT_NEAR(plate.defects[0].centre_clock_deg, 120, 5) << "tilt " << tilt << " seed " << seed;
      worst_plate = std::max(worst_plate, std::abs(plate.defects[0].peak_mm + 6.0));
    }
  std::printf("12-ring stretches tilted 0.3-7.2 deg, 3 seeds each: %d false defects at the ends; a 6 mm plate at the "
              "last ring within %.3f mm\n", ends, worst_plate);
}

}}  // namespace PIPESCAN_TEST_UNIT
