%YAML:1.0
# raycast orientation test (tests/e2e/test_raycast.cpp): a round 445 mm pipe, the robot held at
# yaw 0 deg and pitch 10 deg to the pipe axis, no roll; the 125 deg lens keeps the tilted
# ring inside the 720 rows.
deployment:
  pipe_id: "ORIENT-pitch10"
  stage: "lab"
  date: "2026-11-03"
pipe:
  nominal_diameter_mm: 445
  length_m: 1.5
  geometry_seed: 7
  roughness_mm: 0.15
robot:
  start_chainage_m: 0.20
  speed_mps: 0.2
  travel_m: 0.5
  idle_start_s: 0.05
  idle_end_s: 0.05
  yaw_deg: 0
  pitch_deg: 10
  roll_deg: 0
cameras:
  hfov_deg: 125
  laser: { distance_mm: 300 }
rfid:
  enabled: 0
