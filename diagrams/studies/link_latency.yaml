# Where polishing breaks as the arm-base link gets slower: one-way command delay 0-100 ms,
# on a steady link and on one that stalls.
description: >-
  Polishing with the base moving against the one-way delay of the base command over the
  TCP/IP link (link.command.delay_s, 0-100 ms), on a steady link and on one that stalls
  (0.2 stalls/s of 0.3 s in each direction). Polishing breaks where the force error
  passes 2 N or the pad leaves the surface (contact_lost_true_s > 0). Paper hardware,
  14 s runs.
scenarios: [polish_moving, force_moving]
duration_s: 14
seeds: 3
set: {hardware: paper}
variants:
  steady: {}
  stalls:
    link.command.stall_rate_hz: 0.2
    link.command.stall_s: 0.3
    link.odometry.stall_rate_hz: 0.2
    link.odometry.stall_s: 0.3
grid:
  link.command.delay_s: [0, 0.01, 0.02, 0.05, 0.1]
metrics:
  - force_error_true_max_N
  - force_error_true_rms_N
  - contact_lost_true_s
  - motion_error_true_max_m
