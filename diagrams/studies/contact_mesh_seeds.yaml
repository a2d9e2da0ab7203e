# contact_mesh's follow-up over seeds (README, "The contact meshes"): one seed cannot tell
# a mesh's effect from how the run's events moved (a different mesh, a different
# trajectory under the same draws of the noise), so the two candidates nearest the model
# files' meshes are paired with them over three seeds on the four short scenarios where one
# seed had moved a force metric by more than 5 % (not polish_canopy's 256 s runs, nor
# polish_stationary's -5.4 % orientation maximum; mobile-osf study contact_mesh_seeds: 36
# runs, 13 min measured on 2 cores). On the table the dome's hint changes nothing (a box):
# its pairs are 0, and the run warns.
description: >-
  The dome at 0.05 m and the pad at 0.04 m against the model files' meshes (dome 0.1 m,
  pad 0.02 m), three seeds, paired by seed, on the four short scenarios where one seed of
  contact_mesh had moved a force metric by more than 5 % (polish_canopy not rerun). Paper
  hardware, each scenario at its own duration.
scenarios: [force_stationary, polish_moving, polish_moving_panda, polish_sweep_panda]
duration_s: 0
seeds: 3
set: {hardware: paper}
variants:
  model_files: {}
  dome_0.05: {contact_mesh.scene_resolution_hint_m: 0.05}
  pad_0.04: {contact_mesh.tool_resolution_hint_m: 0.04}
metrics:
  - force_error_true_max_N
  - force_error_true_rms_N
  - force_error_true_p95_N
  - motion_error_true_max_m
  - orientation_error_true_max_rad
  - torque_peak_fraction.max
  - wall_s
