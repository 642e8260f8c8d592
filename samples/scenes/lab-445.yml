%YAML:1.0
# The thesis's laboratory validation pipe (section 2.4.1, Fig. 2.10, 2.11, Table 2.1): a
# 445 mm storm-water pipe with artificial defects of known size, colour stripes of red, green
# and blue for the colour-alignment check, and a dark plate that absorbs the IR laser (Table 2.1
# point 4: a 14 mm plate measured as 31 mm because of its black surface).
# `make demo` simulates this scene. Rendering 1280x720 frames of a wall with defects costs
# about 1 s per frame per core, so the run is kept short: 0.9 m of scanning at 0.5 m/s (the top
# of the robot's 0.1-0.5 m/s scanning range) at 30 fps, about 75 frames, a minute or so on two
# cores. The defects sit where the laser ring (300 mm ahead of the cameras) sweeps: 0.4-1.3 m.
deployment:
  pipe_id: "LAB-SW445"
  stage: "lab"
  date: "2026-11-03"
pipe:
  nominal_diameter_mm: 445
  length_m: 2.0
  # A slightly squashed used pipe: 1.5 mm between the largest and smallest diameter.
  ovality: { major_mm: 445.8, minor_mm: 444.3, axis_deg: 80 }
  geometry_seed: 445
  roughness_mm: 0.15
defects:
  # Plates glued to the wall (Table 2.1 points 1-3: 13, 6 and 1 mm). The thesis gives their
  # thickness; the footprints (250 and 60 mm sides, as in the Fig. 2.11e measurements) are ours.
  - { type: plate, chainage_m: 0.48, clock_deg: 90, length_mm: 60, width_mm: 250, height_mm: 13 }
  - { type: plate, chainage_m: 0.60, clock_deg: 270, length_mm: 250, width_mm: 60, height_mm: 6 }
  - { type: plate, chainage_m: 0.72, clock_deg: 45, length_mm: 60, width_mm: 60, height_mm: 1 }
  # Point 4: a 14 mm plate with a black, IR-absorbing surface.
  - { type: plate, chainage_m: 0.82, clock_deg: 135, length_mm: 60, width_mm: 120, height_mm: 14,
      rgb: [ 0.03, 0.03, 0.03 ], ir_reflectance: 0.03 }
  # The triangular styrofoam profile (Fig. 2.11g/h, 110 mm by 110 mm on the wall); its radial
  # height is not given in the thesis: 15 mm here, the top of the range pipescan targets.
  - { type: bump, profile: triangle, chainage_m: 0.96, clock_deg: 225, length_mm: 110, width_mm: 110,
      height_mm: 15, rgb: [ 0.92, 0.92, 0.90 ] }
  # Not in the thesis's rig: a dimple and a wrinkle, so that every defect type is seen.
  - { type: dimple, chainage_m: 1.09, clock_deg: 30, length_mm: 80, width_mm: 80, height_mm: 4 }
  - { type: wrinkle, chainage_m: 1.20, clock_deg: 315, length_mm: 90, width_mm: 150, height_mm: 3, waves: 3 }
colour:
  base_rgb: [ 0.50, 0.49, 0.46 ]
  texture: 0.12
  ir_reflectance: 0.75
  patches:
    # Red, green and blue stripes along the pipe (colour alignment, Fig. 2.10).
    - { chainage_m: 0.85, clock_deg: 330, length_mm: 500, width_mm: 40, rgb: [ 0.80, 0.08, 0.07 ], ir_reflectance: 0.7 }
    - { chainage_m: 0.85, clock_deg: 345, length_mm: 500, width_mm: 40, rgb: [ 0.08, 0.65, 0.12 ], ir_reflectance: 0.7 }
    - { chainage_m: 0.85, clock_deg: 0, length_mm: 500, width_mm: 40, rgb: [ 0.07, 0.12, 0.75 ], ir_reflectance: 0.7 }
    # A dark, low-IR-reflectance patch on the bare wall (soot / black paint).
    - { chainage_m: 1.15, clock_deg: 180, length_mm: 150, width_mm: 150, rgb: [ 0.04, 0.04, 0.04 ], ir_reflectance: 0.04 }
robot:
  start_chainage_m: 0.10
  speed_mps: 0.5
  travel_m: 0.9
  accel_mps2: 1.0
  idle_start_s: 0.1
  idle_end_s: 0.1
  # The lab run is short: the thesis's 1000-pulse encoder of the mini-PIRO (section 2.3).
  pulses_per_rev: 1000
  laser_meter: 1
cameras:
  baseline_mm: 60
  hfov_deg: 100
  width: 1280
  height: 720
  fps: 30
  # 300 mm (the top of the robot's 100-300 mm) keeps the whole ring in the 720 rows for a
  # 445 mm pipe (docs/rendering.md: the ring fits when the laser is > ~1.3 R ahead).
  laser: { distance_mm: 300 }
rfid:
  enabled: 0
