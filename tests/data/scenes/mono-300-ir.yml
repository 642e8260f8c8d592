%YAML:1.0
# Mono laser profiler (tests/e2e/test_mono.cpp): one camera and an IR laser plane 250 mm
# ahead in a 300 mm pipe; a 6 mm plate where the ring sweeps (camera at 0.40-0.56 m, ring
# 0.65-0.81 m). 960x540 frames at 15 fps, 13 mm apart at 0.2 m/s: the test renders 12.
deployment: { pipe_id: "MONO-300", stage: "lab", date: "2026-12-24" }
pipe: { nominal_diameter_mm: 300, length_m: 1.2, geometry_seed: 21, roughness_mm: 0.15 }
defects:
  - { type: plate, chainage_m: 0.73, clock_deg: 90, length_mm: 60, width_mm: 80, height_mm: 6 }
colour: { base_rgb: [ 0.50, 0.49, 0.46 ], texture: 0.12, ir_reflectance: 0.75 }
robot: { start_chainage_m: 0.30, speed_mps: 0.2, travel_m: 0.35, idle_start_s: 0.05, idle_end_s: 0.05, roll_deg: 0 }
cameras: { mono: 1, hfov_deg: 100, width: 960, height: 540, fps: 15, rgb: 0, laser: { distance_mm: 250 } }
rfid: { enabled: 0 }
