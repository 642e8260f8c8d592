%YAML:1.0
# An RFID-only training run in the lab (thesis sections 3.3-3.4): a 5 m pipe sample with
# tags 1 m apart, the robot driven at 0.1 m/s with the laser distance meter (80 m range,
# 1 mm accuracy) recording ground truth for the measurement model. No cameras.
deployment:
  pipe_id: "LAB-RFID-5M"
  stage: "lab"
  date: "2026-10-20"
pipe:
  nominal_diameter_mm: 600
  length_m: 5
  geometry_seed: 5005
robot:
  start_chainage_m: 0.2
  speed_mps: 0.1
  travel_m: 4.6
  pulses_per_rev: 2400
  laser_meter: 1
  laser_noise_mm: 1
cameras:
  frames: 0
rfid:
  enabled: 1
  tags: { first_chainage_m: 0.5, spacing_m: 1.0, clock_deg: 90, jitter_m: 0.05, stray_count: 1 }
