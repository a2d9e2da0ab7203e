"""Closed loop through the real plant: the OSF holds the tool while the base translates."""

import numpy as np

from mobile_osf.diagrams.run import build_scenario, run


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


def test_pressing_on_the_table_reads_the_setpoint_on_the_sensor_and_the_plant():
    """force_stationary for 2 s on ideal hardware: the pad presses 20 N down on the table.
    The sensor's wrench (tool on environment, world) is 20 N downward within 1 N, and the
    plant's own contact force on the tool is the same force pushing up: the physical signs,
    end to end. (On the paper hardware the pad also holds up to ~2 N of tangential friction
    against the odometry's drift, which would blur the check.)"""
    from pydrake.systems.analysis import Simulator

    from mobile_osf.diagrams.experiment import initialize_context, make_experiment
    from mobile_osf.diagrams.station import contact_summary

    scenario = build_scenario("force_stationary", overrides=["hardware=ideal"], duration_s=2.0)
    experiment = make_experiment(scenario)
    simulator = Simulator(experiment.diagram)
    initialize_context(experiment, simulator.get_mutable_context())
    simulator.AdvanceTo(2.0)
    root = simulator.get_context()
    sensor = experiment.diagram.GetSubsystemByName("force_sensor")
    wrench_W = sensor.GetOutputPort("wrench_tool_tip").Eval(sensor.GetMyContextFromRoot(root))
    assert abs(wrench_W[5] - (-20.0)) < 1.0  # the tool pushes the table down
    # Tangentially the stuck pad holds what the landing left against the position loop
    # (1.1 N along y here, well inside static friction's 0.25 x 20 N).
    assert abs(wrench_W[3]) < 2.0 and abs(wrench_W[4]) < 2.0
    plant = experiment.plant
    results = plant.get_contact_results_output_port().Eval(plant.GetMyContextFromRoot(root))
    assert results.num_hydroelastic_contacts() == 1
    info = results.hydroelastic_contact_info(0)
    force_on_M = info.F_Ac_W().translational()
    inspector = (
        plant.get_geometry_query_input_port().Eval(plant.GetMyContextFromRoot(root)).inspector()
    )
    body_M = plant.GetBodyFromFrameId(inspector.GetFrameId(info.contact_surface().id_M()))
    force_on_tool = force_on_M if body_M.name() == "tool" else -force_on_M
    assert abs(force_on_tool[2] - 20.0) < 1.0  # the table pushes the tool up
    np.testing.assert_allclose(-force_on_tool, wrench_W[3:], atol=0.2)
    magnitude, faces, _ = contact_summary(plant, plant.GetMyContextFromRoot(root))
    assert faces > 0 and abs(magnitude - 20.0) < 1.0


def test_a_torque_controlled_base_carries_the_arm_with_the_full_law():
    """base_actuator.mode torque (ideal hardware, 2 s of free_motion_high): the base takes
    the OSF's own torques (the plant's base actuators get Gamma[0:3], clipped, no velocity
    loop), travels as with the velocity interface and the tool stays put after the start's
    0.5 s: within 20 um (measured 8.9 um; the velocity interface, same run, 30 um). Asking
    it with the XR4000's drive on is refused, naming the field."""
    overrides = ["hardware=ideal", "posture.ramp_s=0.5", "metrics.settle_s=0.5"]
    scenario = build_scenario(
        "free_motion_high", duration_s=2.0, overrides=[*overrides, "base_actuator.mode=torque"]
    )
    result = run(scenario=scenario, out_dir=None, figure=False)
    log = result.log
    base_travel = np.linalg.norm(log["state"][0:2, -1] - log["state"][0:2, 0])
    assert base_travel > 0.02
    assert result.metrics["status"] == "ok"
    assert max(result.metrics["position_error_true_max_m"]) < 2e-5
    # The base's torque is the law's own: nonzero, and no velocity command was sent.
    assert np.abs(log["full_torque"][0:2]).max() > 1.0
    assert np.all(log["base_desired_state"] == 0.0)
    import pytest

    from mobile_osf.diagrams.scenario import ScenarioError

    with pytest.raises(
        ScenarioError, match=r"base_actuator\.mode torque needs base_drive\.enabled"
    ):
        build_scenario("free_motion_high", overrides=["base_actuator.mode=torque"])


def test_a_torque_controlled_base_with_the_odometry_in_its_loop_stays_bounded():
    """The ablation's (d) on the paper hardware (the 100 Hz drifting odometry in the base's
    torque loop, the XR4000's drive and link removed), 3 s of free_motion_high: status ok,
    the tool within 1 cm (measured 2.6 mm), no torque
    over a limit."""
    scenario = build_scenario(
        "free_motion_high",
        duration_s=3.0,
        overrides=[
            "hardware=paper",
            "base_actuator.mode=torque",
            "base_drive.enabled=false",
            "link.enabled=false",
        ],
    )
    result = run(scenario=scenario, out_dir=None, figure=False)
    assert result.metrics["status"] == "ok"
    assert result.metrics["motion_error_true_max_m"] < 0.01
    assert max(result.metrics["torque_peak_fraction"]) < 1.0
    assert np.linalg.norm(result.log["state"][0:2, -1] - result.log["state"][0:2, 0]) > 0.01
