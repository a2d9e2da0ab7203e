# The paper's experiments (section 5), each layered over the Scenario defaults
# (diagrams/scenario.py). Override any field with --scenario-file or --set key=value.
#
# World layout: the base always faces +Y (theta = pi/2), so the ellipse's 40 cm major axis
# along world X is lateral to the arm (joint 1 absorbs it) rather than folding the elbow
# against its limit. Free motion: empty scene, base at the origin, tool 0.65 m ahead.
# Force tracking: a 0.8 x 0.6 m table, top at z = 0.62, centred at the origin, base at
# y = -0.9. Polishing: the canopy (crown at (0, 0, 0.85)), base 0.72 m from its axis.

free_motion_low:
  name: free_motion_low
  scene: empty
  duration_s: 32.0
  q0: [0.0, 0.0, 1.5707963267948966, 0.21, 0.63, -2.76, 0.0, -1.01, -1.36]
  solve_q0: true
  task:
    p0_W: [0.0, 0.65, 0.75]
    rpy0_W: [3.141592653589793, 0.0, 0.0]
  posture:
    mode: ellipse
    k_base: 2.0
    ellipse_period_s: 30.0
    ramp_s: 2.0
  metrics:
    settle_s: 1.0

free_motion_high:
  name: free_motion_high
  scene: empty
  duration_s: 12.0
  q0: [0.0, 0.0, 1.5707963267948966, 0.21, 0.63, -2.76, 0.0, -1.01, -1.36]
  solve_q0: true
  task:
    p0_W: [0.0, 0.65, 0.75]
    rpy0_W: [3.141592653589793, 0.0, 0.0]
  posture:
    mode: ellipse
    k_base: 2.0
    ellipse_period_s: 10.0
    ramp_s: 2.0
  metrics:
    settle_s: 1.0

force_stationary:
  name: force_stationary
  # As long as force_moving, so the two force errors are taken over the same window.
  scene: table
  duration_s: 32.0
  q0: [0.0, -0.9, 1.5707963267948966, 0.21, 0.63, -2.76, 0.0, -1.01, -1.36]
  solve_q0: true
  move_base: false
  gains:
    # The pad's contact on the table: 1.37e4 N/m measured, 15 kg effective mass along tool
    # Z (`mobile-osf force-loop force_stationary`), a 4.8 Hz contact mode the encoders see
    # (a 5 N step moves the pad 0.37 mm, 7 counts). Model (paper hardware): zeta 0.75 at
    # 6.8 Hz, gain margin 16 dB, phase margin 60 deg. Simulated on paper hardware,
    # 2026-12-15, the paper's steps, still base, 32 s (step overshoot sensor / true, mean
    # step settling sensor / true, force error max): 0.2/1.5/70 0.16/0.16, 0.34/0.30 s,
    # 0.27 N; 0.2/2/80 0.19/0.18, 0.29/0.27 s, 0.32 N; 0.3/2/90 0.17/0.14, 0.35/0.24 s,
    # 0.38 N (seeds 1, 2: 0.31, 0.26 s on the sensor); 0.3/2/80 0.16/0.15, 0.31/0.21 s;
    # these 0.17/0.16, 0.26/0.25 s, 0.31 N (seeds 1, 2: 0.18/0.16, 0.30/0.27 s and
    # 0.18/0.17, 0.27/0.25 s). The sensor's mean settling is noise-limited: more kv_force
    # feeds more of the encoders' quantisation into the force. Moving base, 12 s, force
    # error max: 0.2/1/70 1.17 N, 0.15/1.5/90 1.16 N, 0.3/2/90 0.90 N. The canopy's
    # 0.1/3/60 overshoots 36 %. README, "The force loop".
    kp_force: 0.25
    ki_force: 2.0
    kv_force: 80.0
  task:
    # 1 cm above the table: the pad approaches, touches, then tracks the square wave.
    p0_W: [0.0, -0.25, 0.63]
    rpy0_W: [3.141592653589793, 0.0, 0.0]
    task_frame_is_tool: true
    motion_mask_F: [1, 1, 1, 1, 1, 0]
    # The height is the force axis's: only x, y of p0_W are tracked.
    position_mask_W: [1, 1, 0]
    wrench_axis_F: 5
    force_high_N: 20.0
    force_low_N: 15.0
    force_switch_period_s: 2.0
    # Steps, as the paper's (task.force_switch_ramp_s ramps them if set).
    start_s: 2.0
  posture:
    mode: hold
    k_base: 0.0
  metrics:
    settle_s: 2.0
    switch_settle_s: 0.5

force_moving:
  name: force_moving
  scene: table
  duration_s: 32.0
  q0: [0.0, -0.9, 1.5707963267948966, 0.21, 0.63, -2.76, 0.0, -1.01, -1.36]
  solve_q0: true
  gains:
    # The pad's contact on the table: 1.37e4 N/m measured, 15 kg effective mass along tool
    # Z (`mobile-osf force-loop force_stationary`), a 4.8 Hz contact mode the encoders see
    # (a 5 N step moves the pad 0.37 mm, 7 counts). Model (paper hardware): zeta 0.75 at
    # 6.8 Hz, gain margin 16 dB, phase margin 60 deg. Simulated on paper hardware,
    # 2026-12-15, the paper's steps, still base, 32 s (step overshoot sensor / true, mean
    # step settling sensor / true, force error max): 0.2/1.5/70 0.16/0.16, 0.34/0.30 s,
    # 0.27 N; 0.2/2/80 0.19/0.18, 0.29/0.27 s, 0.32 N; 0.3/2/90 0.17/0.14, 0.35/0.24 s,
    # 0.38 N (seeds 1, 2: 0.31, 0.26 s on the sensor); 0.3/2/80 0.16/0.15, 0.31/0.21 s;
    # these 0.17/0.16, 0.26/0.25 s, 0.31 N (seeds 1, 2: 0.18/0.16, 0.30/0.27 s and
    # 0.18/0.17, 0.27/0.25 s). The sensor's mean settling is noise-limited: more kv_force
    # feeds more of the encoders' quantisation into the force. Moving base, 12 s, force
    # error max: 0.2/1/70 1.17 N, 0.15/1.5/90 1.16 N, 0.3/2/90 0.90 N. The canopy's
    # 0.1/3/60 overshoots 36 %. README, "The force loop".
    kp_force: 0.25
    ki_force: 2.0
    kv_force: 80.0
  task:
    p0_W: [0.0, -0.25, 0.63]
    rpy0_W: [3.141592653589793, 0.0, 0.0]
    task_frame_is_tool: true
    motion_mask_F: [1, 1, 1, 1, 1, 0]
    # The height is the force axis's: only x, y of p0_W are tracked.
    position_mask_W: [1, 1, 0]
    wrench_axis_F: 5
    force_high_N: 20.0
    force_low_N: 15.0
    force_switch_period_s: 2.0
    # Steps, as the paper's (task.force_switch_ramp_s ramps them if set).
    start_s: 2.0
  posture:
    mode: ellipse
    k_base: 2.0
    ellipse_period_s: 30.0
    ellipse_start_s: 2.0
    ramp_s: 2.0
  metrics:
    settle_s: 2.0
    switch_settle_s: 0.5

polish_stationary:
  name: polish_stationary
  # polish_moving runs this very task (strokes, duration, start) with the base free.
  scene: canopy
  duration_s: 14.0
  q0: [0.0, -0.72, 1.5707963267948966, 0.21, 0.63, -2.759, 0.0, -1.013, -1.36]
  solve_q0: true
  move_base: false
  gains:
    # The canopy's contact (1.4e4 N/m measured, 7-9 kg effective mass along tool Z), the
    # force loop tuned with `mobile-osf force-loop polish_stationary` (README, "The force
    # loop"): model damping ratio 0.68 on paper hardware (0.43 with the defaults, 0.38 at
    # twice the stiffness). Polishing force error max / RMS, 14 s, paper hardware,
    # 2026-12-15, still / moving base: defaults 1.85/0.54, 1.90/0.54 N; these 1.63/0.51,
    # 1.71/0.52 N; 0.2/3/90 (model zeta 0.85) 2.04/0.52, 2.21/0.53 N: a larger kv_force
    # resists the pad following the curved surface.
    kp_force: 0.1
    ki_force: 3.0
    kv_force: 60.0
  task:
    # 1 cm above the crown, pad down (it touches after about 1 s at 0.015 m/s). Force
    # 10 N along tool Z, zero moments about tool X and Y (the pad follows the surface),
    # motion along tool X, Y and about tool Z.
    p0_W: [0.0, 0.0, 0.86]
    rpy0_W: [3.141592653589793, 0.0, 0.0]
    task_frame_is_tool: true
    motion_mask_F: [0, 0, 1, 1, 1, 0]
    position_mask_W: [1, 1, 0]
    wrench_axis_F: 5
    force_high_N: 10.0
    force_low_N: 10.0
    # Polishing strokes: a Lissajous of +-12 cm along X (6 s) and +-6 cm along Y (4 s).
    sine_amplitude_W: [0.12, 0.0, 0.0]
    sine_period_s: 6.0
    sine2_amplitude_W: [0.0, 0.06, 0.0]
    sine2_period_s: 4.0
    start_s: 2.0
    ramp_s: 1.0
  posture:
    mode: hold
    k_base: 0.0
  metrics:
    settle_s: 1.0
    switch_settle_s: 0.5

polish_moving:
  name: polish_moving
  # The paper's section 5.3: polish_stationary's task (same strokes, duration and start),
  # the base free. It moves only as the law moves it: through Jbar dx and the facing
  # potential (eq. 9) on PUMA joint 1, which turns and drives the base so that it keeps
  # facing the tool.
  scene: canopy
  duration_s: 14.0
  q0: [0.0, -0.72, 1.5707963267948966, 0.21, 0.63, -2.759, 0.0, -1.013, -1.36]
  solve_q0: true
  gains:
    # The canopy's contact (1.4e4 N/m measured, 7-9 kg effective mass along tool Z), the
    # force loop tuned with `mobile-osf force-loop polish_stationary` (README, "The force
    # loop"): model damping ratio 0.68 on paper hardware (0.43 with the defaults, 0.38 at
    # twice the stiffness). Polishing force error max / RMS, 14 s, paper hardware,
    # 2026-12-15, still / moving base: defaults 1.85/0.54, 1.90/0.54 N; these 1.63/0.51,
    # 1.71/0.52 N; 0.2/3/90 (model zeta 0.85) 2.04/0.52, 2.21/0.53 N: a larger kv_force
    # resists the pad following the curved surface.
    kp_force: 0.1
    ki_force: 3.0
    kv_force: 60.0
  task:
    p0_W: [0.0, 0.0, 0.86]
    rpy0_W: [3.141592653589793, 0.0, 0.0]
    task_frame_is_tool: true
    motion_mask_F: [0, 0, 1, 1, 1, 0]
    position_mask_W: [1, 1, 0]
    wrench_axis_F: 5
    force_high_N: 10.0
    force_low_N: 10.0
    sine_amplitude_W: [0.12, 0.0, 0.0]
    sine_period_s: 6.0
    sine2_amplitude_W: [0.0, 0.06, 0.0]
    sine2_period_s: 4.0
    start_s: 2.0
    ramp_s: 1.0
  posture:
    # Eq. 9, V = k_d (q4 - q4_d)^2, on PUMA joint 1 (q[3]) alone; the base's x, y, theta
    # carry no posture. The target is the start's joint-1 angle (posture_from_q0), the
    # one at which the base faces the tool. The paper gives no k_d. The heavy base takes
    # little of the null-space velocity: at k_facing 1/s it moves about 1.4 cm and +-2 deg
    # (paper hardware, 2026-12-15, default force gains), invisible in a replay; at 5 it
    # turns +-6 deg and moves 3 cm for a force error maximum 1.93 N against 1.78 N (10:
    # 2.05 N, 20: 2.37 N). Ours, not the paper's: a weak anchor on the base's x, y
    # (k_anchor 0.1/s, a 10 s time constant, slower than every stroke). Without it the base
    # wanders about 1.4 mm/s (11 cm from its start by 75 s) until joint 5 reaches its stop
    # at 79 s and the arm flips (README, "Faults"); with it the base stays within 3.7 cm of
    # its start over 100 s, 1.9 cm of that in the first 4 s (the facing term's turn).
    mode: facing
    k_facing: 5.0
    k_anchor: 0.1
  metrics:
    settle_s: 1.0
    switch_settle_s: 0.5

polish_sweep:
  # Ours, not one of the paper's experiments: a scripted 1 m sweep, the base driven along
  # it through the null-space posture (the paper's base moves only as the law moves it:
  # that is polish_moving).
  name: polish_sweep
  scene: canopy
  duration_s: 44.0
  q0: [0.0, -0.72, 1.5707963267948966, 0.21, 0.63, -2.759, 0.0, -1.013, -1.36]
  solve_q0: true
  gains:
    # The canopy's contact (1.4e4 N/m measured, 7-9 kg effective mass along tool Z), the
    # force loop tuned with `mobile-osf force-loop polish_stationary` (README, "The force
    # loop"): model damping ratio 0.68 on paper hardware (0.43 with the defaults, 0.38 at
    # twice the stiffness). Polishing force error max / RMS, 14 s, paper hardware,
    # 2026-12-15, still / moving base: defaults 1.85/0.54, 1.90/0.54 N; these 1.63/0.51,
    # 1.71/0.52 N; 0.2/3/90 (model zeta 0.85) 2.04/0.52, 2.21/0.53 N: a larger kv_force
    # resists the pad following the curved surface.
    kp_force: 0.1
    ki_force: 3.0
    kv_force: 60.0
  task:
    # From the crown, a 1 m sweep along the canopy (+-0.5 m along X in 40 s) with +-8 cm
    # polishing strokes across it (5 s): the ends are out of the arm's reach from the
    # start pose, so the base must carry the arm.
    p0_W: [0.0, 0.0, 0.86]
    rpy0_W: [3.141592653589793, 0.0, 0.0]
    task_frame_is_tool: true
    motion_mask_F: [0, 0, 1, 1, 1, 0]
    position_mask_W: [1, 1, 0]
    wrench_axis_F: 5
    force_high_N: 10.0
    force_low_N: 10.0
    sine_amplitude_W: [0.5, 0.0, 0.0]
    sine_period_s: 40.0
    sine_phase_rad: 3.141592653589793
    sine2_amplitude_W: [0.0, 0.08, 0.0]
    sine2_period_s: 5.0
    start_s: 2.0
    ramp_s: 2.0
  posture:
    # The base follows the sweep (a back-and-forth line along X) and turns to face the
    # tool (the paper's eq. 9 on PUMA joint 1).
    mode: ellipse_facing
    k_base: 1.0
    k_facing: 1.0
    ellipse_major_m: 1.0
    ellipse_minor_m: 0.0
    ellipse_period_s: 40.0
    ellipse_start_s: 2.0
    ramp_s: 2.0
  metrics:
    settle_s: 1.0
    switch_settle_s: 0.5

# --- The second robot: a Franka Panda-class 7-DOF arm on a Ridgeback-class base -------------
# (models/panda.sdf, models/ridgeback.sdf; robot panda_ridgeback). On the `paper` hardware
# the XR4000's drive, link, odometry and the JR3 are kept as they are (their figures are
# the paper's, assumed here for a Ridgeback-class base); the arm's own non-idealities are
# what is known or assumed of a Panda: encoders of 2^16 counts per joint revolution
# (182.04 counts/deg, assumed: no published figure used), and no joint friction table
# (Gaz et al.'s is a different law, not modelled), so neither the arm's friction nor its
# feed-forward.

free_motion_panda:
  name: free_motion_panda
  # free_motion_low's task on the Panda: the tool held still 0.55 m ahead of the base, pad
  # down, while the base drives the 40 x 14 cm ellipse through the null space (30 s).
  robot: panda_ridgeback
  scene: empty
  duration_s: 32.0
  q0: [0.0, 0.0, 1.5707963267948966, 0.0, -0.2, 0.0, -2.1, 0.0, 1.9, 0.785]
  solve_q0: true
  encoders: {counts_per_degree: [182.04, 182.04, 182.04, 182.04, 182.04, 182.04, 182.04]}
  arm_friction: {enabled: false}
  friction_compensation: {joint: false}
  task:
    p0_W: [0.0, 0.55, 0.55]
    rpy0_W: [3.141592653589793, 0.0, 0.0]
  posture:
    mode: ellipse
    k_base: 2.0
    ellipse_period_s: 30.0
    ramp_s: 2.0
  metrics:
    settle_s: 1.0

polish_moving_panda:
  name: polish_moving_panda
  # polish_moving's task and law on the Panda: pad pressed at 10 N, zero moments, strokes
  # along the canopy, the base free under the facing potential (on Panda joint 1) and a
  # weak anchor. The Ridgeback is 0.96 m long: facing the canopy its front stays clear of
  # the stand (|y| <= 0.25) from y = -0.75, where the Panda reaches the canopy's flank, not
  # its crown; the pad polishes at y = -0.15 (the surface 22 deg from level there).
  robot: panda_ridgeback
  scene: canopy
  duration_s: 14.0
  q0: [0.0, -0.75, 1.5707963267948966, 0.0, 0.3, 0.0, -1.5, 0.0, 1.8, 0.785]
  solve_q0: true
  encoders: {counts_per_degree: [182.04, 182.04, 182.04, 182.04, 182.04, 182.04, 182.04]}
  arm_friction: {enabled: false}
  friction_compensation: {joint: false}
  gains:
    kp_force: 0.1
    ki_force: 3.0
    kv_force: 60.0
  task:
    # 1 cm above the flank along its normal (22 deg from vertical at y = -0.15: the
    # ellipsoid's gradient), the pad parallel to it, so it lands flat, not on its rim.
    p0_W: [0.0, -0.1538, 0.8301]
    rpy0_W: [3.526, 0.0, 0.0]
    task_frame_is_tool: true
    motion_mask_F: [0, 0, 1, 1, 1, 0]
    position_mask_W: [1, 1, 0]
    wrench_axis_F: 5
    force_high_N: 10.0
    force_low_N: 10.0
    sine_amplitude_W: [0.12, 0.0, 0.0]
    sine_period_s: 6.0
    sine2_amplitude_W: [0.0, 0.04, 0.0]
    sine2_period_s: 4.0
    start_s: 2.0
    ramp_s: 1.0
  posture:
    mode: facing
    k_facing: 5.0
    k_anchor: 0.1
  metrics:
    settle_s: 1.0
    switch_settle_s: 0.5

polish_sweep_panda:
  name: polish_sweep_panda
  # polish_sweep on the Panda: a 1 m sweep along the canopy's flank (+-0.5 m along X in
  # 40 s) with +-4 cm polishing strokes across it (5 s); the base carries the arm along
  # (the sweep's line through the null-space posture) and turns to face the tool.
  robot: panda_ridgeback
  scene: canopy
  duration_s: 44.0
  q0: [0.0, -0.75, 1.5707963267948966, 0.0, 0.3, 0.0, -1.5, 0.0, 1.8, 0.785]
  solve_q0: true
  encoders: {counts_per_degree: [182.04, 182.04, 182.04, 182.04, 182.04, 182.04, 182.04]}
  arm_friction: {enabled: false}
  friction_compensation: {joint: false}
  gains:
    kp_force: 0.1
    ki_force: 3.0
    kv_force: 60.0
  task:
    # 1 cm above the flank along its normal (22 deg from vertical at y = -0.15: the
    # ellipsoid's gradient), the pad parallel to it, so it lands flat, not on its rim.
    p0_W: [0.0, -0.1538, 0.8301]
    rpy0_W: [3.526, 0.0, 0.0]
    task_frame_is_tool: true
    motion_mask_F: [0, 0, 1, 1, 1, 0]
    position_mask_W: [1, 1, 0]
    wrench_axis_F: 5
    force_high_N: 10.0
    force_low_N: 10.0
    sine_amplitude_W: [0.5, 0.0, 0.0]
    sine_period_s: 40.0
    sine_phase_rad: 3.141592653589793
    sine2_amplitude_W: [0.0, 0.04, 0.0]
    sine2_period_s: 5.0
    start_s: 2.0
    ramp_s: 2.0
  posture:
    mode: ellipse_facing
    k_base: 1.0
    k_facing: 1.0
    ellipse_major_m: 1.0
    ellipse_minor_m: 0.0
    ellipse_period_s: 40.0
    ellipse_start_s: 2.0
    ramp_s: 2.0
  metrics:
    settle_s: 1.0
    switch_settle_s: 0.5

# --- The third configuration: the PUMA on a 1-DOF linear rail (a polishing cell's 7th axis) --
# (models/linear_rail.sdf; robot puma_rail, q = [x, q1..q6]). The rail is a servo axis of
# the cell's own controller: no XR4000 drive, no network link, no odometry (its position is
# the axis's own encoder, exact here); the arm's hardware is the paper's PUMA.

polish_sweep_rail:
  name: polish_sweep_rail
  # polish_sweep on the rail: from the crown, the 1 m sweep along the canopy with +-8 cm
  # strokes across it; the rail carries the arm along x (the sweep's line through the
  # null-space posture) while joint 1 is held to face the tool (eq. 9).
  robot: puma_rail
  scene: canopy
  duration_s: 44.0
  q0: [0.0, 0.21, 0.63, -2.759, 0.0, -1.013, -1.36]
  solve_q0: true
  base_drive: {enabled: false}
  link: {enabled: false}
  odometry: {enabled: false}
  gains:
    kp_force: 0.1
    ki_force: 3.0
    kv_force: 60.0
  task:
    p0_W: [0.0, 0.0, 0.86]
    rpy0_W: [3.141592653589793, 0.0, 0.0]
    task_frame_is_tool: true
    motion_mask_F: [0, 0, 1, 1, 1, 0]
    position_mask_W: [1, 1, 0]
    wrench_axis_F: 5
    force_high_N: 10.0
    force_low_N: 10.0
    sine_amplitude_W: [0.5, 0.0, 0.0]
    sine_period_s: 40.0
    sine_phase_rad: 3.141592653589793
    sine2_amplitude_W: [0.0, 0.08, 0.0]
    sine2_period_s: 5.0
    start_s: 2.0
    ramp_s: 2.0
  posture:
    mode: ellipse_facing
    k_base: 1.0
    k_facing: 1.0
    ellipse_major_m: 1.0
    ellipse_minor_m: 0.0
    ellipse_period_s: 40.0
    ellipse_start_s: 2.0
    ramp_s: 2.0
  metrics:
    settle_s: 1.0
    switch_settle_s: 0.5

polish_canopy:
  # Ours (issue 14): polishing the whole canopy along a coverage path planned from its
  # footprint and height range only (diagrams/coverage.py), with the base carrying the arm
  # beside each stroke and around the canopy's end between the two halves (README).
  name: polish_canopy
  scene: canopy
  # The path ends at 254.0 s (10 strokes and the drive around the end).
  duration_s: 256.0
  q0: [0.0, -0.64, 1.5707963267948966, 0.21, 0.63, -2.759, 0.0, -1.013, -1.36]
  solve_q0: true
  gains:
    # polish_sweep's (the canopy's force loop, README "The force loop").
    kp_force: 0.1
    ki_force: 3.0
    kv_force: 60.0
    # On the flanks joint 4 works near its -1.92 rad limit with the wrist near q5 = 0: a
    # null-space potential reduces the torque pushed into the stop (README "The whole canopy").
    joint_limit_margin_rad: 0.4
    joint_limit_stiffness: 60.0
  task:
    # The pad lands on the crown, then the path leads it to the first stroke; +-3 cm
    # polishing strokes across the path (3 s) ride on it.
    p0_W: [0.0, 0.0, 0.86]
    rpy0_W: [3.141592653589793, 0.0, 0.0]
    task_frame_is_tool: true
    motion_mask_F: [0, 0, 1, 1, 1, 0]
    position_mask_W: [1, 1, 0]
    wrench_axis_F: 5
    force_high_N: 10.0
    force_low_N: 10.0
    sine2_amplitude_W: [0.0, 0.03, 0.0]
    sine2_period_s: 3.0
    start_s: 2.0
    ramp_s: 2.0
  posture:
    # The base follows the planned base path, its heading turning with the tool's yaw
    # around the canopy's end, and faces the tool.
    mode: path_facing
    k_base: 1.0
    k_theta: 1.0
    k_facing: 1.0
  path:
    enabled: true
    footprint:
      # What the planner is told (models/canopy.sdf on its stand): footprint and height.
      shape: ellipse
      center_W: [0.0, 0.0]
      size_m: [2.0, 0.8]
      height_m: [0.45, 0.85]
    plan:
      pad_width_m: 0.10
      # 3 cm: at 2 cm the troughs of the +-3 cm sinusoid left holes between strokes.
      overlap_m: 0.03
      stroke_axis: x
      inset_m: 0.06
      lift_between_strokes: false
    stroke_speed_mps: 0.08
    move_speed_mps: 0.05
    base_speed_mps: 0.15
    base_standoff_m: 0.64
    # The outer strokes' base turned about the pad, 25 deg on the outermost (towards +x from
    # the -y side, -x from the +y side): the flanks tilt the tool towards the base, and
    # straight beside them the wrist reaches q5 = 0 (README).
    base_turn_deg: 25.0
    two_sided: true
    # The pad stays on the surface while the base drives around the +X end (lifted off,
    # the arm flipped during the 15 s drive: README).
    lift_at_side_change: false
    # The base re-registered against the canopy after the drive around (with seed 0 the
    # paper profile's odometry is 29 mrad off by then, the pad up to 10 cm later: README).
    register_after_side_change: true
  coverage:
    enabled: true
  metrics:
    settle_s: 1.0
    switch_settle_s: 0.5
