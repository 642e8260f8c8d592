%YAML:1.0
# Realistic conditions in one run (issue 19): a 10 m, 445 mm pipe 2 % oval (major axis at
# 45 deg), the robot slowly yawing and pitching (mean 3 / -2 deg), two wheel-slip bursts
# (encoder over-reads at 3 m and 7 m), a texture-poor stretch (4.5-5.5 m: nothing for visual
# odometry to track), the thesis's black 14 mm plate (low laser return), water shallowing
# from 20 to 8 mm along the pipe and a 25 mm deposit at 8.5 m. ~1500 frames: render a stretch
# with --frames-from-m/--frames-to-m.
deployment:
  pipe_id: "COND-445"
  stage: "survey"
  date: "2026-12-24"
pipe:
  nominal_diameter_mm: 445
  length_m: 10
  ovality: { major_mm: 449.5, minor_mm: 440.5, axis_deg: 45 }
  geometry_seed: 19
  roughness_mm: 0.2
defects:
  - { type: plate, chainage_m: 2.0, clock_deg: 135, length_mm: 60, width_mm: 120, height_mm: 14,
      rgb: [ 0.03, 0.03, 0.03 ], ir_reflectance: 0.03 }
colour:
  plain:
    - { from_m: 4.5, to_m: 5.5 }
robot:
  start_chainage_m: 0.2
  speed_mps: 0.2
  travel_m: 9.4
  yaw_deg: { mean: 3.0, amp: 2.0, period_m: 4.0 }
  pitch_deg: { mean: -2.0, amp: 1.5, period_m: 3.0 }
  slip_bursts:
    - { chainage_m: 3.0, length_m: 0.3, slip: 0.6 }
    - { chainage_m: 7.0, length_m: 0.5, slip: 0.4 }
cameras:
  laser: { distance_mm: 300 }
rfid:
  enabled: 0
invert:
  water: { depth_mm: 20, depth_end_mm: 8 }
  sediment:
    - { chainage_m: 8.5, length_mm: 600, height_mm: 25, ramp_mm: 120 }
