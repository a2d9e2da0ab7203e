# The rate gap the paper blames: the velocity loop's command period, 1 to 50 ms.
description: >-
  Errors against the period of the base velocity command (velocity.period_s), 1-50 ms.
  On the paper hardware the XR4000's drive and odometry tick at 10 ms, so commands faster
  than that are resampled by the drive. Paper hardware, 12 s runs.
scenarios: [free_motion_high, force_moving]
duration_s: 12
seeds: 3
set: {hardware: paper}
grid:
  velocity.period_s: [0.001, 0.002, 0.005, 0.01, 0.02, 0.05]
metrics:
  - position_error_true_max_m.x
  - motion_error_true_max_m
  - force_error_true_rms_N
  - force_error_true_max_N
  - contact_lost_true_s
