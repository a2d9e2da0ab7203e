# The convergence check of the hydroelastic contact meshes (README, "The contact meshes"):
# every contact scenario with the model files' meshes (the canopy's dome at 0.1 m, the pad
# at 0.02 m) against a coarser and a finer one of each, one seed, paired: a scan. A
# coarser mesh is worth taking only if every metric moves by less than 5 %; a finer one
# shows how far the model files' meshes are from converged. One seed cannot tell a mesh's
# effect on a maximum from how the run's events moved: contact_mesh_seeds repeats the
# nearest candidates over three seeds (mobile-osf study contact_mesh: 45 runs, 35 min
# measured on 2 cores, polish_canopy's five 256 s runs the most of it).
description: >-
  The contact meshes' resolution hints: the model files' (the canopy's dome 0.1 m, the
  pad 0.02 m) against the dome at 0.2 and 0.05 m and the pad at 0.04 and 0.01 m, each
  scenario at its own duration, paper hardware, one seed (each pair shares the draws of
  the hardware's noise, not the trajectory: a scan, contact_mesh_seeds the check).
scenarios:
  - force_stationary
  - force_moving
  - polish_stationary
  - polish_moving
  - polish_sweep
  - polish_moving_panda
  - polish_sweep_panda
  - polish_sweep_rail
  - polish_canopy
duration_s: 0
seeds: 1
set: {hardware: paper}
variants:
  model_files: {}
  dome_0.2: {contact_mesh.scene_resolution_hint_m: 0.2}
  dome_0.05: {contact_mesh.scene_resolution_hint_m: 0.05}
  pad_0.04: {contact_mesh.tool_resolution_hint_m: 0.04}
  pad_0.01: {contact_mesh.tool_resolution_hint_m: 0.01}
metrics:
  - force_error_true_max_N
  - force_error_true_rms_N
  - force_error_true_p95_N
  - motion_error_true_max_m
  - orientation_error_true_max_rad
  - torque_peak_fraction.max
  - coverage_fraction
  - wall_s
