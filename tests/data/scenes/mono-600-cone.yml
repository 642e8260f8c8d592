%YAML:1.0
# Mono laser profiler with a cone-mirror projector (tests/e2e/test_mono.cpp): one camera, an
# IR cone of half-angle 80 deg with its apex 300 mm ahead, in a 600 mm pipe: the ring lies
# 300 + 300 / tan 80 = 353 mm ahead. A 125 deg lens (the ring fits its 540 rows); an 8 mm
# plate where the ring sweeps (camera 0.40-0.56 m, ring 0.75-0.91 m). 12 frames, 13 mm apart.
deployment: { pipe_id: "MONO-600", stage: "lab", date: "2026-12-24" }
pipe: { nominal_diameter_mm: 600, length_m: 1.3, geometry_seed: 23, roughness_mm: 0.15 }
defects:
  - { type: plate, chainage_m: 0.83, clock_deg: 45, length_mm: 60, width_mm: 120, height_mm: 8 }
colour: { base_rgb: [ 0.50, 0.49, 0.46 ], texture: 0.12, ir_reflectance: 0.75 }
robot: { start_chainage_m: 0.30, speed_mps: 0.2, travel_m: 0.35, idle_start_s: 0.05, idle_end_s: 0.05, roll_deg: 0 }
cameras: { mono: 1, hfov_deg: 125, width: 960, height: 540, fps: 15, rgb: 0, laser: { distance_mm: 300, cone_half_angle_deg: 80 } }
rfid: { enabled: 0 }
