%YAML:1.0
# invert end-to-end test (tests/e2e/test_invert.cpp): a round 445 mm pipe with water in the
# invert, 34 mm deep at 0 m shallowing to 10 mm at 1.2 m, and a 25 mm deposit of sediment at
# 0.80 m standing out of it (300 mm long, 60 mm ramps, 1.5 mm rough). The dry twin is the same scene
# without the invert section.
deployment:
  pipe_id: "WATER-445"
  stage: "lab"
  date: "2026-12-24"
pipe:
  nominal_diameter_mm: 445
  length_m: 1.2
  geometry_seed: 21
  roughness_mm: 0.2
robot:
  start_chainage_m: 0.05
  speed_mps: 0.15
  travel_m: 0.6
  accel_mps2: 1.0
  idle_start_s: 0.05
  idle_end_s: 0.05
cameras:
  laser: { distance_mm: 300 }
rfid:
  enabled: 0
invert:
  water: { depth_mm: 34, depth_end_mm: 10 }
  sediment:
    - { chainage_m: 0.80, length_mm: 300, height_mm: 25, ramp_mm: 60 }
