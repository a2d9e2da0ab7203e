# The controller's model of the tool against the real one: a payload it does not know of
# (negative: the model's tool lighter than the real one) or one it wrongly believes in.
description: >-
  Errors against a payload error in the controller's model
  (controller_model.payload_mass_kg: mass the model adds to the 1.5 kg tool; 0 is the
  true tool). The force sensor still removes the true tool's weight: only the arm's
  dynamics model is wrong. Paper hardware, 12 s runs.
scenarios: [free_motion_high, force_moving, polish_moving]
duration_s: 12
seeds: 3
set: {hardware: paper}
grid:
  controller_model.payload_mass_kg: [-1.0, -0.5, 0.0, 0.5, 1.0, 2.0]
metrics:
  - position_error_true_max_m.x
  - motion_error_true_max_m
  - force_error_true_rms_N
  - force_error_true_max_N
  - contact_lost_true_s
marks: [0.0]
