"""Closed loop through the real plant: the OSF holds the tool while the base translates."""

import numpy as np

from diagrams.run import build_scenario, run


def test_tool_holds_still_while_the_base_translates():
    """2 s of free_motion_high with a short ramp: the base drives several centimetres
    through the null space while the tool stays within a few millimetres of its start,
    and nothing the controllers output is NaN."""
    scenario = build_scenario(
        "free_motion_high",
        duration_s=2.0,
        overrides=["posture.ramp_s=0.5", "metrics.settle_s=0.0"],
    )
    result = run(scenario=scenario, out_dir=None, figure=False)
    log = result.log
    base_travel = np.linalg.norm(log["state"][0:2, -1] - log["state"][0:2, 0])
    assert base_travel > 0.02  # the base really moved
    assert result.metrics["base_speed_max_mps"] > 0.05
    error = np.linalg.norm(log["osf_diagnostics"][0:3], axis=0)
    assert error.max() < 3e-3
    for name in ("arm_torque", "full_torque", "joint_velocity_command", "base_desired_state"):
        assert np.all(np.isfinite(log[name])), name
    assert result.metrics["status"] == "ok"
