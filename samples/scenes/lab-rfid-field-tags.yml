%YAML:1.0
# The lab training run for RFID SLAM (docs/rfid-slam.md): the 50 tags that are then installed
# in field-600-50m-rfid-slam.yml (the same EPCs: same epc_prefix, numbers 1..50) laid out 1 m
# apart in a 57 m test line of the same 600 mm pipe (another pipe: other geometry/world seed,
# unlined, so the tags keep only their intrinsic part of the pattern, docs/rfid-model.md
# section 6), the robot at 0.1 m/s with the laser distance meter recording ground truth.
# The line is longer than the tags' span so that every tag is seen from -7 m to +7 m. It is cut
# from the same lined main: 594 mm inside the 3 mm liner (the RFID model sees the inner radius;
# a 600 mm lab pipe stretches the signatures by ~0.4 %, docs/rfid-slam.md).
deployment:
  pipe_id: "LAB-RFID-FIELD-TAGS"
  stage: "lab"
  date: "2026-10-20"
pipe:
  nominal_diameter_mm: 594
  length_m: 57
  geometry_seed: 5057
robot:
  start_chainage_m: 0.2
  speed_mps: 0.1
  travel_m: 56.5
  pulses_per_rev: 2400
  laser_meter: 1
  laser_noise_mm: 1
cameras:
  frames: 0
rfid:
  enabled: 1
  tags: { first_chainage_m: 0.5, spacing_m: 1.0, count: 50, clock_deg: 90, jitter_m: 0.05, stray_count: 1 }
