%YAML:1.0
# defects end-to-end test (tests/e2e/test_defects.cpp): a clean but rough oval 445 mm pipe: no
# defect may be found on it, and every ring's ovality must match the ellipse's. 0.25 mm RMS
# roughness (new concrete is 0.1-0.2) and the default robot wobble; 25 frames at 0.15 m/s.
deployment:
  pipe_id: "CLEAN-OVAL-445"
  stage: "lab"
  date: "2026-11-04"
pipe:
  nominal_diameter_mm: 445
  length_m: 1.0
  ovality: { major_mm: 453.0, minor_mm: 437.0, axis_deg: 120 }
  geometry_seed: 12
  roughness_mm: 0.25
robot:
  start_chainage_m: 0.10
  speed_mps: 0.15
  travel_m: 0.12
  accel_mps2: 1.0
  idle_start_s: 0.05
  idle_end_s: 0.05
cameras:
  laser: { distance_mm: 300 }
rfid:
  enabled: 0
