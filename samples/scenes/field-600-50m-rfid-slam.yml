%YAML:1.0
# The thesis's 50 m RFID localisation experiment (section 3.4, Fig. 3.32-3.33) as a full
# deployment: a 50 m, 600 mm cement-mortar-lined steel main with a 3 mm spray-epoxy liner
# (stage post), RFID tags 1 m apart on the side wall, two reader antennas, the robot at
# 0.1 m/s with a 2400-pulse encoder and the laser distance meter as ground truth.
# This is field-600-50m-rfid.yml set up for RFID SLAM in unknown terrain (thesis chapter 4,
# docs/rfid-slam.md): the tags were placed by a robot with poor odometry, so rfid/tags.csv
# holds only their *planned* positions (1 m apart; the true ones are up to 10 cm off, in
# truth/tags.csv), and the crawler's motor controller holds the commanded speed at the wheel,
# so cmd.csv is as poor an odometry as the encoder (wheel radius 2.7 %, slip ~1 %). The same
# 50 tags (same EPCs) were measured in the lab first: lab-rfid-field-tags.yml.
deployment:
  pipe_id: "WM-600-1187"
  stage: "post"
  date: "2026-11-03"
pipe:
  nominal_diameter_mm: 600
  length_m: 50
  ovality: { major_mm: 602, minor_mm: 597, axis_deg: 95 }
  geometry_seed: 6001187
  roughness_mm: 0.2
  roughness_length_mm: 10
defects:
  - { type: joint, chainage_m: 0.8, length_mm: 18, height_mm: 4 }
  - { type: joint, chainage_m: 6.8, length_mm: 18, height_mm: 4 }
  - { type: joint, chainage_m: 12.8, length_mm: 18, height_mm: 4 }
  - { type: joint, chainage_m: 18.8, length_mm: 18, height_mm: 4 }
  - { type: joint, chainage_m: 24.8, length_mm: 18, height_mm: 4 }
  - { type: joint, chainage_m: 30.8, length_mm: 18, height_mm: 4 }
  - { type: joint, chainage_m: 36.8, length_mm: 18, height_mm: 4 }
  - { type: joint, chainage_m: 42.8, length_mm: 18, height_mm: 4 }
  - { type: joint, chainage_m: 48.8, length_mm: 18, height_mm: 4 }
  - { type: bump, profile: cosine, chainage_m: 2.30, clock_deg: 180, length_mm: 80, width_mm: 150, height_mm: 12 }
  - { type: dimple, profile: cosine, chainage_m: 5.90, clock_deg: 300, length_mm: 120, width_mm: 150, height_mm: 1 }
  - { type: plate, profile: flat, chainage_m: 8.87, clock_deg: 60, length_mm: 200, width_mm: 60, height_mm: 2 }
  - { type: fold, profile: triangle, chainage_m: 11.50, clock_deg: 30, length_mm: 80, width_mm: 150, height_mm: 2 }
  - { type: bump, profile: triangle, chainage_m: 13.84, clock_deg: 120, length_mm: 200, width_mm: 250, height_mm: 12 }
  - { type: dimple, profile: flat, chainage_m: 16.00, clock_deg: 30, length_mm: 200, width_mm: 150, height_mm: 15 }
  - { type: bump, profile: cosine, chainage_m: 19.24, clock_deg: 150, length_mm: 40, width_mm: 100, height_mm: 3 }
  - { type: dimple, profile: cosine, chainage_m: 21.72, clock_deg: 150, length_mm: 40, width_mm: 100, height_mm: 5 }
  - { type: plate, profile: flat, chainage_m: 24.21, clock_deg: 300, length_mm: 200, width_mm: 250, height_mm: 2 }
  - { type: fold, profile: triangle, chainage_m: 26.69, clock_deg: 60, length_mm: 200, width_mm: 60, height_mm: 5 }
  - { type: bump, profile: triangle, chainage_m: 29.92, clock_deg: 300, length_mm: 40, width_mm: 250, height_mm: 5 }
  - { type: dimple, profile: flat, chainage_m: 33.52, clock_deg: 210, length_mm: 60, width_mm: 250, height_mm: 8 }
  - { type: bump, profile: cosine, chainage_m: 37.01, clock_deg: 90, length_mm: 40, width_mm: 150, height_mm: 15 }
  - { type: dimple, profile: cosine, chainage_m: 39.94, clock_deg: 0, length_mm: 80, width_mm: 60, height_mm: 8 }
  - { type: plate, profile: flat, chainage_m: 43.16, clock_deg: 180, length_mm: 200, width_mm: 100, height_mm: 2 }
  - { type: fold, profile: triangle, chainage_m: 46.47, clock_deg: 30, length_mm: 60, width_mm: 150, height_mm: 5 }
  # Liner defects (post only).
  - { type: wrinkle, chainage_m: 17.40, clock_deg: 180, length_mm: 240, width_mm: 500, height_mm: 4, waves: 5, on_liner: 1 }
  - { type: fold, chainage_m: 33.10, clock_deg: 270, length_mm: 30, width_mm: 300, height_mm: 6, on_liner: 1 }
liner:
  name: "spray epoxy"
  thickness_mm: 3
  variation_mm: 0.4
  variation_length_m: 0.5
  thin_spots:
    - { chainage_m: 9.6, clock_deg: 0, length_mm: 250, width_mm: 200, thickness_mm: 0.6 }
    - { chainage_m: 28.3, clock_deg: 200, length_mm: 500, width_mm: 300, thickness_mm: 1.0 }
    - { chainage_m: 44.0, clock_deg: 90, length_mm: 150, width_mm: 150, thickness_mm: 0.3 }
  rgb: [ 0.80, 0.82, 0.86 ]
colour:
  base_rgb: [ 0.52, 0.50, 0.47 ]
  texture: 0.15
  ir_reflectance: 0.7
  patches:
    # A reference mark on the liner at the crown near the end (the thesis's alignment mark, Fig. 3.33).
    - { chainage_m: 49.0, clock_deg: 0, length_mm: 30, width_mm: 120, rgb: [ 0.85, 0.10, 0.08 ], on_liner: 1 }
    - { chainage_m: 21.5, clock_deg: 180, length_mm: 300, width_mm: 250, rgb: [ 0.05, 0.05, 0.05 ], ir_reflectance: 0.05, on_liner: 1 }
robot:
  start_chainage_m: 0.3
  speed_mps: 0.1
  travel_m: 48.0
  wheel_speed_control: 1
  pulses_per_rev: 2400
  laser_meter: 1
cameras:
  # A 600 mm pipe needs the ring ~390 mm ahead to fit 720 rows at the default 100 deg lens
  # (docs/rendering.md); this robot keeps the laser at 300 mm and has a 125 deg lens instead.
  hfov_deg: 125
  laser: { distance_mm: 300 }
  fps: 30
  frames: 0
rfid:
  enabled: 1
  tags: { first_chainage_m: 0.5, spacing_m: 1.0, clock_deg: 90, jitter_m: 0.1, stray_count: 3, listed: planned }
  antennas:
    - { offset_m: 0.15, clock_deg: 0 }
    - { offset_m: -0.15, clock_deg: 0 }
