"""Tests for the task and posture reference sources: each names the property it protects
(exact feed-forward derivatives, the configured shapes, smooth starts, validation)."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from pydrake.math import RollPitchYaw

from mobile_osf.controllers.layouts import PostureReference, TaskReferenceValue
from mobile_osf.controllers.references import (
    PostureConfig,
    PostureReferenceSource,
    TaskConfig,
    TaskReferenceSource,
    ellipse_base_xy,
    smoothstep,
)

# Central differences with step H have error ~ H^2 f''' / 6; the signals here have
# derivatives of order 1 to 100, so 1e-5 s gives errors below 1e-6.
H = 1e-5
FD_ATOL = 1e-6

Q_D = [0.3, -0.8, 1.5, 0.188, 0.496, -2.368, 0.0, -1.271, 0.0]


def task_at(dut: TaskReferenceSource, t: float) -> TaskReferenceValue:
    """The output port's value at time t, read through a context (not dut.value)."""
    context = dut.CreateDefaultContext()
    context.SetTime(t)
    return TaskReferenceValue.unpack(dut.GetOutputPort("task_reference").Eval(context))


def posture_at(dut: PostureReferenceSource, t: float) -> dict[str, np.ndarray]:
    context = dut.CreateDefaultContext()
    context.SetTime(t)
    vector = dut.GetOutputPort("posture_reference").Eval(context)
    return {name: vector[s] for name, s in PostureReference.slices().items()}


def lissajous_config(**overrides) -> TaskConfig:
    values = dict(
        p0_W=[0.1, -0.2, 0.9],
        rpy0_W=[math.pi, 0.1, -1.3],
        sine_amplitude_W=[0.05, 0.0, 0.01],
        sine_period_s=4.0,
        sine_phase_rad=0.3,
        sine2_amplitude_W=[0.0, 0.08, 0.0],
        sine2_period_s=7.0,
        yaw_amplitude_rad=0.2,
        yaw_period_s=3.0,
        start_s=0.5,
        ramp_s=1.5,
    )
    values.update(overrides)
    return TaskConfig(**values)


# Sample times before the start, inside the ramp, near its end and after it (not at the
# joins themselves, where the jerk jumps and a central difference of v is O(H) off).
TASK_TIMES = [0.2, 0.7, 1.3, 1.99, 2.6, 3.9, 7.3]


@pytest.mark.parametrize("t", TASK_TIMES)
def test_task_velocity_and_acceleration_are_derivatives_of_the_pose(t):
    """v_d = d p_d / dt, a_d = d v_d / dt, w_d = the angular velocity of R_d (all world)."""
    dut = TaskReferenceSource(lissajous_config())
    now, before, after = task_at(dut, t), task_at(dut, t - H), task_at(dut, t + H)
    assert_allclose(now.V_WD[3:], (after.p_WD - before.p_WD) / (2 * H), atol=FD_ATOL)
    assert_allclose(now.A_WD, (after.V_WD - before.V_WD) / (2 * H), atol=FD_ATOL)
    # dR/dt = skew(w) R, so skew(w) = dR/dt R^T.
    dR = (after.R_WD - before.R_WD) / (2 * H)
    W = dR @ now.R_WD.T
    assert_allclose([W[2, 1], W[0, 2], W[1, 0]], now.V_WD[:3], atol=FD_ATOL)


def test_task_pose_is_nominal_before_start_and_rotations_are_proper():
    config = lissajous_config()
    dut = TaskReferenceSource(config)
    R0 = RollPitchYaw(config.rpy0_W).ToRotationMatrix().matrix()
    for t in (0.0, 0.25, 0.5):
        value = task_at(dut, t)
        assert_array_equal(value.p_WD, config.p0_W)
        assert_allclose(value.R_WD, R0, atol=1e-15)
        assert_array_equal(value.V_WD, np.zeros(6))
    for t in TASK_TIMES:
        R = task_at(dut, t).R_WD
        assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) > 0.0


def test_task_motion_starts_smoothly():
    """At start_s the velocity and acceleration are zero; the ramp has C2 joins."""
    config = lissajous_config()
    dut = TaskReferenceSource(config)
    start = task_at(dut, config.start_s)
    assert_array_equal(start.V_WD, np.zeros(6))
    assert_array_equal(start.A_WD, np.zeros(6))
    just_after = task_at(dut, config.start_s + 1e-4)
    assert np.abs(just_after.V_WD).max() < 1e-6
    assert np.abs(just_after.A_WD).max() < 1e-2
    # At the end of the ramp, acceleration is continuous (no jerk spike beyond the smooth one).
    end = config.start_s + config.ramp_s
    assert_allclose(task_at(dut, end - 1e-7).A_WD, task_at(dut, end + 1e-7).A_WD, atol=1e-5)
    # And after the ramp the full amplitude is reached.
    dut_no_ramp = TaskReferenceSource(lissajous_config(ramp_s=0.0))
    t = end + 0.3
    assert_allclose(task_at(dut, t).p_WD, task_at(dut_no_ramp, t).p_WD, atol=1e-15)


def test_smoothstep_is_c2_at_both_ends():
    assert smoothstep(0.0) == (0.0, 0.0, 0.0)
    assert smoothstep(1.0) == (1.0, 0.0, 0.0)
    for x in (1e-6, 1 - 1e-6):
        s, ds, dds = smoothstep(x)
        assert abs(ds) < 1e-9 and abs(dds) < 1e-3


def test_square_wave_switches_every_period():
    """High for the first force_switch_period_s after start, then low, alternating."""
    config = TaskConfig(
        motion_mask_F=[1, 1, 1, 1, 1, 0],
        wrench_axis_F=5,
        force_high_N=20.0,
        force_low_N=15.0,
        force_switch_period_s=2.0,
        start_s=1.0,
    )
    dut = TaskReferenceSource(config)
    expected = {0.0: 20, 0.99: 20, 1.0: 20, 2.9: 20, 3.01: 15, 4.9: 15, 5.01: 20, 7.5: 15}
    for t, force in expected.items():
        wrench = task_at(dut, t).wrench_d_F
        assert wrench[5] == force, t
        assert_array_equal(wrench[:5], np.zeros(5))
    times = np.arange(0.0, 12.0, 0.01)
    forces = np.array([task_at(dut, t).wrench_d_F[5] for t in times])
    switch_times = times[1:][np.diff(forces) != 0.0]
    assert_allclose(np.diff(switch_times), 2.0, atol=0.011)
    assert_allclose(switch_times[0], 3.0, atol=0.011)


def test_masks_and_task_frame_pass_through():
    config = TaskConfig(
        motion_mask_F=[0, 0, 1, 1, 1, 0],
        task_frame_is_tool=True,
        position_mask_W=[1, 1, 0],
        force_high_N=10.0,
        force_low_N=10.0,
    )
    value = task_at(TaskReferenceSource(config), 3.0)
    assert_array_equal(value.motion_mask_F, config.motion_mask_F)
    assert_array_equal(value.position_mask_W, config.position_mask_W)
    assert value.task_frame_is_tool
    assert value.wrench_d_F[5] == 10.0


def ellipse_config(**overrides) -> PostureConfig:
    values = dict(mode="ellipse", q_d=Q_D, ellipse_period_s=30.0, ellipse_start_s=1.0, ramp_s=3.0)
    values.update(overrides)
    return PostureConfig(**values)


ELLIPSE_TIMES = [0.5, 1.5, 2.5, 3.9, 4.0, 4.1, 12.0, 29.0]


@pytest.mark.parametrize("t", ELLIPSE_TIMES)
def test_ellipse_velocity_and_acceleration_are_derivatives_of_position(t):
    config = ellipse_config()
    dut = PostureReferenceSource(config)
    now, before, after = posture_at(dut, t), posture_at(dut, t - H), posture_at(dut, t + H)
    assert_allclose(now["v_d"], (after["q_d"] - before["q_d"]) / (2 * H), atol=FD_ATOL)
    _, v_before, _ = ellipse_base_xy(config, t - H)
    _, v_after, _ = ellipse_base_xy(config, t + H)
    _, _, a_now = ellipse_base_xy(config, t)
    assert_allclose(a_now, (v_after - v_before) / (2 * H), atol=FD_ATOL)


def test_ellipse_has_the_configured_axes_and_period():
    """Over one period after the ramp, x spans ellipse_major_m and y ellipse_minor_m, and
    the target returns to where it was."""
    config = ellipse_config()
    dut = PostureReferenceSource(config)
    t0 = config.ellipse_start_s + config.ramp_s + 0.7
    times = np.linspace(t0, t0 + config.ellipse_period_s, 20001)
    xy = np.array([posture_at(dut, t)["q_d"][0:2] for t in times])
    assert_allclose(np.ptp(xy[:, 0]), 0.40, atol=1e-6)
    assert_allclose(np.ptp(xy[:, 1]), 0.14, atol=1e-6)
    assert_allclose(xy[-1], xy[0], atol=1e-12)


def test_ellipse_starts_at_rest_at_q_d():
    config = ellipse_config()
    dut = PostureReferenceSource(config)
    for t in (0.0, 0.5, config.ellipse_start_s):
        value = posture_at(dut, t)
        assert_allclose(value["q_d"], Q_D, atol=1e-15)
        assert_array_equal(value["v_d"], np.zeros(9))
    # Just after the start the speed is still tiny (the phase speed ramps in smoothly).
    assert np.abs(posture_at(dut, config.ellipse_start_s + 1e-3)["v_d"]).max() < 1e-9
    # Only x and y move; the other joints' targets are the configured q_d throughout.
    later = posture_at(dut, 10.0)
    assert_array_equal(later["q_d"][2:], Q_D[2:])
    assert_array_equal(later["v_d"][2:], np.zeros(7))
    assert np.linalg.norm(later["v_d"][0:2]) > 0.01


@pytest.mark.parametrize(
    "mode, expected_k",
    [
        ("none", [0, 0, 0, 0, 0, 0, 0, 0, 0]),
        ("hold", [2, 2, 0.5, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]),
        ("ellipse", [2, 2, 0.5, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1]),
        ("facing", [0.05, 0.05, 0, 1, 0.1, 0.1, 0.1, 0.1, 0.1]),
        ("ellipse_facing", [2, 2, 0, 1, 0.1, 0.1, 0.1, 0.1, 0.1]),
    ],
)
def test_posture_weights_by_mode(mode, expected_k):
    config = PostureConfig(
        mode=mode, q_d=Q_D, k_base=2.0, k_theta=0.5, k_facing=1.0, k_arm=0.1, k_anchor=0.05
    )
    value = posture_at(PostureReferenceSource(config), 5.0)
    assert_array_equal(value["k"], expected_k)
    if mode in ("ellipse", "ellipse_facing"):
        assert np.linalg.norm(value["v_d"][0:2]) > 0  # the base target moves
    else:
        assert_array_equal(value["q_d"], Q_D)
        assert_array_equal(value["v_d"], np.zeros(9))


def test_sources_have_no_state_and_depend_on_time():
    for dut in (TaskReferenceSource(TaskConfig()), PostureReferenceSource(PostureConfig())):
        context = dut.CreateDefaultContext()
        assert context.num_discrete_state_groups() == 0
        assert context.num_continuous_states() == 0
        assert dut.num_input_ports() == 0


@pytest.mark.parametrize(
    "field, value",
    [
        ("p0_W", [0.0, 0.0]),
        ("rpy0_W", [0.0, float("nan"), 0.0]),
        ("motion_mask_F", [1, 1, 1, 1, 1, 0.5]),
        ("task_frame_is_tool", 1),
        ("position_mask_W", [1, 1]),
        ("sine_amplitude_W", [0.0, float("inf"), 0.0]),
        ("sine_period_s", 0.0),
        ("sine2_period_s", -1.0),
        ("yaw_period_s", 0.0),
        ("wrench_axis_F", 6),
        ("wrench_axis_F", 2.0),
        ("force_high_N", float("nan")),
        ("force_switch_period_s", 0.0),
        ("start_s", -0.1),
        ("ramp_s", -1.0),
    ],
)
def test_bad_task_config_raises_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        TaskReferenceSource(TaskConfig(**{field: value}))


def test_force_on_a_motion_controlled_axis_is_rejected():
    with pytest.raises(ValueError, match=r"motion_mask_F\[5\]"):
        TaskConfig(force_high_N=10.0).validate()


@pytest.mark.parametrize(
    "field, value",
    [
        ("mode", "circle"),
        ("q_d", [0.0] * 8),
        ("k_base", -1.0),
        ("k_theta", float("nan")),
        ("k_facing", -0.5),
        ("k_arm", float("inf")),
        ("ellipse_major_m", -0.4),
        ("ellipse_minor_m", float("nan")),
        ("ellipse_period_s", 0.0),
        ("ellipse_start_s", -1.0),
        ("ramp_s", -0.1),
        ("ellipse_start_angle_rad", float("inf")),
    ],
)
def test_bad_posture_config_raises_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        PostureReferenceSource(PostureConfig(**{field: value}))


def test_an_untracked_world_axis_cannot_be_motion_controlled():
    """In a world-frame task the motion PD masks an untracked axis's position and velocity
    errors: a motion-controlled axis left with no feedback would drift, so the config is
    refused naming both fields."""
    from mobile_osf.controllers.references import TaskConfig

    with pytest.raises(
        ValueError, match=r"position_mask_W\[2\] must be 1 where motion_mask_F\[5\]"
    ):
        TaskConfig(position_mask_W=[1, 1, 0]).validate()
    TaskConfig(position_mask_W=[1, 1, 0], motion_mask_F=[1, 1, 1, 1, 1, 0]).validate()


# --- the ports' hot path -----------------------------------------------------------------


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b))


def _scenario_configs() -> list[tuple[str, TaskConfig, PostureConfig, object]]:
    from mobile_osf.diagrams.run import build_scenario, scenario_names
    from mobile_osf.diagrams.scenario import scenario_path

    out = []
    for name in scenario_names():
        scenario = build_scenario(name)
        planned = scenario_path(scenario)
        path = planned[0] if planned is not None else None
        out.append((name, scenario.task, scenario.posture, path))
    return out


HOT_PATH_CONFIGS = [
    ("lissajous+yaw", lissajous_config(), ellipse_config(), None),
    (
        "square-wave, no ramp",
        lissajous_config(
            motion_mask_F=[1, 1, 1, 1, 1, 0], force_high_N=20.0, force_low_N=-5.0, ramp_s=0.0
        ),
        ellipse_config(mode="ellipse_facing", ramp_s=0.0, ellipse_start_angle_rad=-0.4),
        None,
    ),
    ("defaults", TaskConfig(), PostureConfig(), None),
    *_scenario_configs(),
]
HOT_PATH_TIMES = np.concatenate(
    [np.arange(0.0, 12.0, 0.0037), np.random.default_rng(3).uniform(-1.0, 60.0, 2000)]
)


@pytest.mark.parametrize(
    ("task", "posture", "path"),
    [c[1:] for c in HOT_PATH_CONFIGS],
    ids=[c[0] for c in HOT_PATH_CONFIGS],
)
def test_ports_equal_the_numpy_value_bit_for_bit(task, posture, path):
    """What the ports carry (computed on Python floats) is value(t) (the readable numpy
    form) to the last bit, signed zeros included, before, during and after the ramps, for
    the built-in scenarios' references (with their coverage path, polish_canopy) and
    configs exercising every branch."""
    task_dut = TaskReferenceSource(task, path=path)
    posture_dut = PostureReferenceSource(posture, base_path=path)
    for t in HOT_PATH_TIMES:
        assert _same_bits(task_dut._vector(t), task_dut.value(t).pack()), t
        assert _same_bits(posture_dut._vector(t), posture_dut.value(t)), t
    for t in (0.0, 2.25, 7.5):
        assert _same_bits(
            np.array(task_dut.GetOutputPort("task_reference").Eval(_context_at(task_dut, t))),
            task_dut.value(t).pack(),
        )
        assert _same_bits(
            np.array(
                posture_dut.GetOutputPort("posture_reference").Eval(_context_at(posture_dut, t))
            ),
            posture_dut.value(t),
        )


def _context_at(dut, t: float):
    context = dut.CreateDefaultContext()
    context.SetTime(t)
    return context


@pytest.mark.parametrize(
    ("changes", "constant"),
    [
        ({}, True),
        ({"force_high_N": 10.0, "force_low_N": 10.0, "motion_mask_F": [1, 1, 1, 1, 1, 0]}, True),
        ({"force_high_N": 10.0, "force_low_N": 9.0, "motion_mask_F": [1, 1, 1, 1, 1, 0]}, False),
        ({"sine_amplitude_W": [0.0, 0.0, 1e-3]}, False),
        ({"sine2_amplitude_W": [1e-3, 0.0, 0.0]}, False),
        ({"yaw_amplitude_rad": 0.1}, False),
    ],
)
def test_a_reference_that_cannot_change_is_computed_once_per_context(changes, constant):
    """A task with no motion and one setpoint is a constant: its port is computed once per
    context, whatever the time (and is still value(t)); any motion or a second setpoint
    makes it follow the time, computed once per time step."""
    dut = TaskReferenceSource(TaskConfig(**changes))
    assert dut.is_constant is constant
    calls = []
    vector = dut._vector
    dut._vector = lambda t: calls.append(t) or vector(t)
    context = dut.CreateDefaultContext()
    port = dut.GetOutputPort("task_reference")
    for t in (0.0, 1.5, 3.0, 9.0):
        context.SetTime(t)
        for _reader in range(3):  # e.g. both controllers and the log, at one time step
            assert_array_equal(port.Eval(context), dut.value(t).pack())
    assert len(calls) == (1 if constant else 4)


@pytest.mark.parametrize("mode", ["none", "hold", "facing", "ellipse", "ellipse_facing"])
def test_only_the_ellipse_postures_follow_the_time(mode):
    """The ellipse modes move q_d and are computed once per time step; every other mode is a
    constant, computed once per context."""
    dut = PostureReferenceSource(PostureConfig(mode=mode, q_d=Q_D, k_arm=0.1))
    moving = mode in ("ellipse", "ellipse_facing")
    assert dut.is_constant is not moving
    calls = []
    vector = dut._vector
    dut._vector = lambda t: calls.append(t) or vector(t)
    context = dut.CreateDefaultContext()
    port = dut.GetOutputPort("posture_reference")
    for t in (0.0, 3.0, 12.0):
        context.SetTime(t)
        for _reader in range(3):
            assert_array_equal(port.Eval(context), dut.value(t))
    assert len(calls) == (3 if moving else 1)


def test_force_switch_ramp_moves_the_setpoint_smoothly_between_levels():
    """With force_switch_ramp_s the square wave reaches each new level over the ramp by the
    smoothstep (half-way at half the ramp), holds it after, and is a step without it; the
    first half-cycle and the time before the start hold the high level."""
    from mobile_osf.controllers.references import force_setpoint

    config = TaskConfig(
        force_high_N=20.0, force_low_N=15.0, force_switch_period_s=2.0,
        force_switch_ramp_s=0.05, start_s=1.0, motion_mask_F=[1, 1, 1, 1, 1, 0],
    )  # fmt: skip
    assert force_setpoint(config, -0.5) == 20.0 and force_setpoint(config, 0.01) == 20.0
    assert force_setpoint(config, 2.0) == 20.0  # the switch starts at the old level
    assert force_setpoint(config, 2.025) == pytest.approx(17.5)
    assert force_setpoint(config, 2.05) == 15.0 and force_setpoint(config, 3.9) == 15.0
    assert force_setpoint(config, 4.025) == pytest.approx(17.5)
    values = [force_setpoint(config, 2.0 + k * 1e-3) for k in range(51)]
    assert all(b <= a for a, b in zip(values, values[1:], strict=False))
    step = TaskConfig(**{**config.__dict__, "force_switch_ramp_s": 0.0})
    assert force_setpoint(step, 2.0) == 15.0
    with pytest.raises(ValueError, match="force_switch_ramp_s"):
        TaskConfig(**{**config.__dict__, "force_switch_ramp_s": 2.0}).validate()
