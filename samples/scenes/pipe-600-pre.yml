%YAML:1.0
# A 10 m, 600 mm cement-mortar-lined steel water main before rehabilitation (stage pre).
# pipe-600-post.yml is the same pipe (same geometry_seed, defects, tags) after a spray liner:
# compare the two scans to measure the liner (truth/liner_thickness_map.csv of the post run).
# Frames: 0.2 m/s over 9.4 m at 30 fps is ~1450 frames at 1280x720, about 25 min on two
# cores; --frames-max or --no-frames make quick runs.
deployment:
  pipe_id: "WM-600-0042"
  stage: "pre"
  date: "2026-03-10"
pipe:
  nominal_diameter_mm: 600
  length_m: 10
  ovality: { major_mm: 603, minor_mm: 598, axis_deg: 100 }
  geometry_seed: 600042
  roughness_mm: 0.2
  roughness_length_mm: 10
defects:
  - { type: joint, chainage_m: 0.8, length_mm: 18, height_mm: 4 }
  - { type: joint, chainage_m: 6.8, length_mm: 18, height_mm: 4 }
  - { type: bump, chainage_m: 1.9, clock_deg: 200, length_mm: 120, width_mm: 90, height_mm: 8 }
  - { type: dimple, chainage_m: 2.7, clock_deg: 90, length_mm: 150, width_mm: 150, height_mm: 6 }
  - { type: plate, chainage_m: 3.6, clock_deg: 150, length_mm: 80, width_mm: 300, height_mm: 10 }
  - { type: fold, chainage_m: 4.4, clock_deg: 300, length_mm: 40, width_mm: 250, height_mm: 4 }
  - { type: bump, chainage_m: 5.3, clock_deg: 10, length_mm: 60, width_mm: 60, height_mm: 2 }
  - { type: dimple, chainage_m: 8.1, clock_deg: 240, length_mm: 300, width_mm: 200, height_mm: 12 }
  # Defects of the liner itself, only in the post stage.
  - { type: wrinkle, chainage_m: 5.9, clock_deg: 180, length_mm: 200, width_mm: 400, height_mm: 3, waves: 4,
      on_liner: 1 }
  - { type: fold, chainage_m: 9.1, clock_deg: 60, length_mm: 30, width_mm: 150, height_mm: 5, on_liner: 1 }
liner:
  name: "spray epoxy"
  thickness_mm: 3
  variation_mm: 0.4
  variation_length_m: 0.4
  thin_spots:
    - { chainage_m: 2.2, clock_deg: 0, length_mm: 200, width_mm: 150, thickness_mm: 0.5 }
    - { chainage_m: 7.5, clock_deg: 270, length_mm: 400, width_mm: 300, thickness_mm: 1.2 }
  rgb: [ 0.80, 0.82, 0.86 ]
  ir_reflectance: 0.85
colour:
  base_rgb: [ 0.52, 0.50, 0.47 ]
  texture: 0.15
  ir_reflectance: 0.7
  patches:
    - { chainage_m: 4.0, clock_deg: 180, length_mm: 600, width_mm: 300, rgb: [ 0.30, 0.22, 0.15 ], ir_reflectance: 0.35 }
    - { chainage_m: 7.2, clock_deg: 170, length_mm: 200, width_mm: 200, rgb: [ 0.04, 0.04, 0.04 ], ir_reflectance: 0.04 }
robot:
  start_chainage_m: 0.3
  speed_mps: 0.2
  travel_m: 9.4
cameras:
  # A 600 mm pipe needs the ring ~390 mm ahead to fit 720 rows at the default 100 deg lens
  # (docs/rendering.md); this robot keeps the laser at 300 mm and has a 125 deg lens instead.
  hfov_deg: 125
  laser: { distance_mm: 300 }
  fps: 30
rfid:
  enabled: 1
  tags: { first_chainage_m: 0.5, spacing_m: 1.0, clock_deg: 90, jitter_m: 0.1, stray_count: 1 }
