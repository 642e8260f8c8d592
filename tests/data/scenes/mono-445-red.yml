%YAML:1.0
# Mono CCTV profiler (tests/e2e/test_mono.cpp): one colour camera and a visible red laser
# plane 300 mm ahead in a 445 mm pipe with a rust-brown wall (the red channel against the
# wall's own colour); a 10 mm plate where the ring sweeps (camera 0.40-0.56 m, ring
# 0.70-0.86 m). 960x540 colour frames at 15 fps, 13 mm apart: the test renders 12.
deployment: { pipe_id: "MONO-445", stage: "lab", date: "2026-12-24" }
pipe: { nominal_diameter_mm: 445, length_m: 1.2, geometry_seed: 22, roughness_mm: 0.15 }
defects:
  - { type: plate, chainage_m: 0.78, clock_deg: 270, length_mm: 60, width_mm: 100, height_mm: 10 }
colour:
  base_rgb: [ 0.55, 0.40, 0.30 ]
  texture: 0.12
  ir_reflectance: 0.75
  patches:
    # A strongly red patch across the ring's path: the laser channel's worst background.
    - { chainage_m: 0.78, clock_deg: 30, length_mm: 200, width_mm: 60, rgb: [ 0.80, 0.10, 0.08 ], ir_reflectance: 0.7 }
robot: { start_chainage_m: 0.30, speed_mps: 0.2, travel_m: 0.35, idle_start_s: 0.05, idle_end_s: 0.05, roll_deg: 0 }
cameras:
  mono: 1
  hfov_deg: 100
  width: 960
  height: 540
  fps: 15
  laser: { distance_mm: 300, colour: red, peak: 140 }
rfid: { enabled: 0 }
