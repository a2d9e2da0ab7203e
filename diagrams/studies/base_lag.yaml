# The base drive's time constant: how sluggish a base the method tolerates.
description: >-
  Errors against the time constant of the XR4000's drive (base_drive.lag_s; the paper
  profile's is 50 ms). Paper hardware, 12 s runs.
scenarios: [free_motion_high, force_moving]
duration_s: 12
seeds: 3
set: {hardware: paper}
grid:
  base_drive.lag_s: [0.01, 0.025, 0.05, 0.1, 0.2, 0.4]
metrics:
  - position_error_true_max_m.x
  - motion_error_true_max_m
  - force_error_true_rms_N
  - force_error_true_max_N
  - contact_lost_true_s
