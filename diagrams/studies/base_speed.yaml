# The paper's "the error grows with the base speed" as a curve: the ellipse period from 5
# to 60 s (the paper ran 30 s and 10 s: the dotted lines).
description: >-
  Free-motion X error and force error against the base's ellipse period (its speed):
  the paper's two points, 30 s and 10 s, marked. Paper hardware, 20 s runs (a lap takes
  period_s + ramp_s / 2, so the slow ellipses cover only part of one).
scenarios: [free_motion_high, force_moving]
duration_s: 20
seeds: 3
set: {hardware: paper}
grid:
  posture.ellipse_period_s: [5, 7.5, 10, 15, 20, 30, 45, 60]
metrics:
  - position_error_true_max_m.x
  - position_error_max_m.x
  - force_error_true_rms_N
  - force_error_true_max_N
  - contact_lost_true_s
  - base_speed_max_mps
marks: [10, 30]
