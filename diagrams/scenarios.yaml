# The paper's experiments (section 5), each layered over the Scenario defaults
# (diagrams/scenario.py). Override any field with --scenario-file or --set key=value.
#
# World layout: free motion in an empty scene with the base at the origin; force tracking
# on a 0.8 x 0.6 m table whose top is at z = 0.62, centred at the origin, the base at
# x = -0.9; polishing on the canopy (crown at (0, 0, 0.90)), the base on its -Y side.

free_motion_low:
  name: free_motion_low
  scene: empty
  duration_s: 32.0
  q0: [0.0, 0.0, 0.0, 0.0, 0.6, -3.0, 0.0, -0.6, 0.0]
  solve_q0: true
  task:
    p0_W: [0.5, -0.15, 0.7]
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
  q0: [0.0, 0.0, 0.0, 0.0, 0.6, -3.0, 0.0, -0.6, 0.0]
  solve_q0: true
  task:
    p0_W: [0.5, -0.15, 0.7]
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
  scene: table
  duration_s: 12.0
  q0: [-0.9, 0.0, 0.0, 0.0, 0.6, -3.0, 0.0, -0.6, 0.0]
  solve_q0: true
  move_base: false
  task:
    # 1 cm above the table: the pad approaches, touches, then tracks the square wave.
    p0_W: [-0.35, -0.15, 0.63]
    rpy0_W: [3.141592653589793, 0.0, 0.0]
    task_frame_is_tool: true
    motion_mask_F: [1, 1, 1, 1, 1, 0]
    wrench_axis_F: 5
    force_high_N: 20.0
    force_low_N: 15.0
    force_switch_period_s: 2.0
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
  q0: [-0.9, 0.0, 0.0, 0.0, 0.6, -3.0, 0.0, -0.6, 0.0]
  solve_q0: true
  task:
    p0_W: [-0.35, -0.15, 0.63]
    rpy0_W: [3.141592653589793, 0.0, 0.0]
    task_frame_is_tool: true
    motion_mask_F: [1, 1, 1, 1, 1, 0]
    wrench_axis_F: 5
    force_high_N: 20.0
    force_low_N: 15.0
    force_switch_period_s: 2.0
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
