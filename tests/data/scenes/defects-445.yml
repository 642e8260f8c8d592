%YAML:1.0
# defects end-to-end test (tests/e2e/test_defects.cpp): a round 445 mm pipe with cosine
# bumps and dimples of 2-15 mm over 20-100 mm (one across the 12 o'clock seam), an axial fold,
# a joint groove round the whole circumference (its near edge in the camera's shadow), an elongated plate, a 3-ridge
# wrinkle, a triangular (prism) bump, a dark low-IR patch on the bare wall and a dark
# (IR-absorbing) bump. The robot crawls at 0.15 m/s so that the rings lie 5 mm apart; the laser
# ring (300 mm ahead) sweeps chainage 0.40-0.80 m: defects in 0.45-0.71. No roll: raycast cannot
# see it, and the clock test is about defects. Round: in an oval pipe raycast's cylinder fit
# misses the robot's pitch and yaw (~0.5 deg), which shifts steep flanks by a millimetre or
# two; ovality has its own scene (clean-oval-445.yml).
deployment:
  pipe_id: "DEFECTS-445"
  stage: "lab"
  date: "2026-11-04"
pipe:
  nominal_diameter_mm: 445
  length_m: 1.2
  geometry_seed: 11
  roughness_mm: 0.15
defects:
  - { type: bump, chainage_m: 0.480, clock_deg: 45, length_mm: 40, width_mm: 20, height_mm: 2 }
  - { type: dimple, chainage_m: 0.500, clock_deg: 200, length_mm: 60, width_mm: 60, height_mm: 4 }
  - { type: bump, chainage_m: 0.550, clock_deg: 358, length_mm: 50, width_mm: 40, height_mm: 8 }
  - { type: bump, chainage_m: 0.600, clock_deg: 110, length_mm: 80, width_mm: 100, height_mm: 15 }
  - { type: wrinkle, chainage_m: 0.610, clock_deg: 290, length_mm: 150, width_mm: 25, height_mm: 3, waves: 1 }
  - { type: dimple, chainage_m: 0.640, clock_deg: 20, length_mm: 30, width_mm: 50, height_mm: 6 }
  - { type: bump, chainage_m: 0.660, clock_deg: 200, length_mm: 60, width_mm: 60, height_mm: 5,
      rgb: [ 0.03, 0.03, 0.03 ], ir_reflectance: 0.04 }
  - { type: joint, chainage_m: 0.700, length_mm: 20, height_mm: 3 }
  # For the typing rule: an elongated flat plate (a bulge, not a wrinkle) and a 3-ridge wrinkle
  # whose 15 mm ridges the 5 mm rings resolve.
  - { type: plate, chainage_m: 0.490, clock_deg: 250, length_mm: 140, width_mm: 40, height_mm: 4 }
  - { type: wrinkle, chainage_m: 0.755, clock_deg: 120, length_mm: 45, width_mm: 60, height_mm: 3, waves: 3 }
  # A triangular profile along the axis (flat across: pipesim's prism), for the size fit's shape family.
  - { type: bump, profile: triangle, chainage_m: 0.450, clock_deg: 140, length_mm: 70, width_mm: 50, height_mm: 4 }
colour:
  base_rgb: [ 0.50, 0.49, 0.46 ]
  texture: 0.12
  ir_reflectance: 0.75
  patches:
    - { chainage_m: 0.540, clock_deg: 150, length_mm: 80, width_mm: 80, rgb: [ 0.04, 0.04, 0.04 ], ir_reflectance: 0.04 }
robot:
  start_chainage_m: 0.10
  speed_mps: 0.15
  travel_m: 0.40
  accel_mps2: 1.0
  idle_start_s: 0.05
  idle_end_s: 0.05
  roll_deg: 0
  pulses_per_rev: 2400
cameras:
  laser: { distance_mm: 300 }
rfid:
  enabled: 0
