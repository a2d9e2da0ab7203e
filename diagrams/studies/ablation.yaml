# The paper's method beside simpler or less informed schemes, on the moving-base run of
# each kind (mobile-osf study ablation). Each variant is a scenario setting, usable in a
# single run: mobile-osf run force_moving --set velocity.base_inverse=pseudo_inverse.
description: >-
  How much the dynamically consistent velocity command and the paper's controller
  choices buy: the paper's method (paper) beside (a) the base commanded through the
  kinematic pseudo-inverse J+ instead of Jbar, (b) uncoordinated (the base drives its
  posture path alone, the arm runs the arm-only OSF with the base's motion measured, as a
  disturbance; in polish_moving the base has no path of its own, so it stays still),
  (c) the full base inertia in the controller's model, (d) an ideal torque-controlled
  base (all nine joints take the OSF's torques; the XR4000's drive and the link are
  gone, and with the drive its caster scrub and wheel slip; the odometry and the rest of
  the paper hardware stay; no_drive_link is its control, the velocity interface with the
  same drive and link removed), (e) the friction compensation off. Paper hardware.
scenarios: [free_motion_high, force_moving, polish_moving]
duration_s: 12
seeds: 3
set: {hardware: paper}
variants:
  paper: {}
  pseudo_inverse: {velocity.base_inverse: pseudo_inverse}
  uncoordinated: {velocity.base_inverse: none}
  full_base_inertia: {controller_model.base_inertia: full}
  # The control for (d): the velocity interface with the same drive and link removed, so
  # that (d) against it is the torque interface alone.
  no_drive_link:
    base_drive.enabled: false
    link.enabled: false
  torque_base:
    base_actuator.mode: torque
    base_drive.enabled: false
    link.enabled: false
  friction_compensation_off:
    friction_compensation.joint: false
    friction_compensation.surface: false
metrics:
  - position_error_true_max_m.x
  - motion_error_true_max_m
  - force_error_true_max_N
  - force_error_true_rms_N
  - contact_lost_true_s
  - torque_peak_fraction.max
