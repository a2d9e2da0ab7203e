# Hardware profiles: a YAML layer each, applied beneath a scenario's own layers (so any value
# here can be overridden with --scenario-file or --set). `ideal` is the dataclass defaults:
# exact state, no delays, no friction. `paper` is the lab's robot with its non-idealities;
# each value's source, or "modelling choice", is in the comment of its field (the
# dataclasses) and in the README's hardware table.
ideal: {}

paper:
  # The XR4000 executes the velocity command on its own computer: acceleration ramp, a
  # 50 ms lag, watchdog, finite drive force, caster scrub and wheel slip.
  # Its computer, like the arm's, ran a Linux kernel with HZ = 100: it handles commands and
  # reports odometry on a 10 ms tick.
  base_drive: {enabled: true, period_s: 0.01}
  # The command and the odometry cross a TCP/IP link between the two computers.
  link: {enabled: true}
  # The controllers read the base from drifting odometry and the arm from its encoders.
  odometry: {enabled: true, period_s: 0.01}
  encoders: {enabled: true}
  force_sensor:
    # The JR3's built-in 31.25 Hz low-pass stage (the paper's "low pass filter").
    cutoff_hz: 31.25
    # One count: +-16384 counts over 100/100/200 N and 5 N m.
    resolution: [3.05e-4, 3.05e-4, 3.05e-4, 0.0061, 0.0061, 0.0122]
    # Two counts of white noise per sample: a modelling choice (no figure found).
    noise_std: [6.1e-4, 6.1e-4, 6.1e-4, 0.0122, 0.0122, 0.0244]
  # The PUMA's tabled joint friction with stiction, off from the controller's model by a
  # seeded per-joint factor.
  arm_friction: {enabled: true}
  # The paper's friction compensation: joint friction and tool-surface friction.
  friction_compensation: {joint: true, surface: true}
