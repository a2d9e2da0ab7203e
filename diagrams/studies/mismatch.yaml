# The controller's model of the base against the simulated one: its mass scaled 0.5-2.
description: >-
  Errors against the scale of the base's mass in the controller's model
  (controller_model.base_mass_scale; 1 is the true mass), with the paper's diagonal base
  inertia. The payload error is the payload study. Paper hardware, 12 s runs.
scenarios: [free_motion_high, force_moving, polish_moving]
duration_s: 12
seeds: 3
set: {hardware: paper}
grid:
  controller_model.base_mass_scale: [0.5, 0.75, 1.0, 1.5, 2.0]
metrics:
  - position_error_true_max_m.x
  - motion_error_true_max_m
  - force_error_true_rms_N
  - force_error_true_max_N
  - contact_lost_true_s
