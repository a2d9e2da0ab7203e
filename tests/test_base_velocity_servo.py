"""Tests for controllers/base_velocity_servo.py: each test names the property of
BaseVelocityServo it protects."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from mobile_osf import models
from mobile_osf.controllers.base_velocity_servo import (
    BaseServoConfig,
    BaseVelocityServo,
    servo_step,
)

PERIOD_S = 0.005


def tick(dut: BaseVelocityServo, context: Context, n: int = 1) -> None:
    """Applies n periodic updates to ``context`` (input held)."""
    for _ in range(n):
        context.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(context))


def read(dut: BaseVelocityServo, context: Context) -> tuple[np.ndarray, np.ndarray, float]:
    x = dut.GetOutputPort("desired_state").Eval(context)
    return x[:3].copy(), x[3:].copy(), float(dut.GetOutputPort("saturated").Eval(context)[0])


def servo_with_command(config: BaseServoConfig, command) -> tuple[BaseVelocityServo, Context]:
    dut = BaseVelocityServo(config)
    context = dut.CreateDefaultContext()
    dut.GetInputPort("velocity_command").FixValue(context, np.asarray(command, dtype=float))
    return dut, context


# --- configuration and structure -----------------------------------------------------


@pytest.mark.parametrize(
    "field",
    ["period_s", "max_speed_mps", "max_accel_mps2", "max_yaw_rate_radps", "max_yaw_accel_radps2"],
)
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_bad_config_raises_naming_the_field(field: str, value: float) -> None:
    """Every field must be a finite number > 0 (and below its upper bound); the error names
    the field and the range, from validate() and from the constructor."""
    config = BaseServoConfig(**{field: value})
    message = rf"^base_servo\.{field} must be in \(0, \d+\] \S+, got {value!r}$"
    with pytest.raises(ValueError, match=message):
        config.validate()
    with pytest.raises(ValueError, match=message):
        BaseVelocityServo(config)


def test_defaults_are_the_specified_caps() -> None:
    """Defaults: 200 Hz, 1.5 m/s, 1.5 m/s^2, 1 rad/s (assumed), 5 rad/s^2 (SPEC sec. 1)."""
    config = BaseServoConfig().validate()
    assert (
        config.period_s,
        config.max_speed_mps,
        config.max_accel_mps2,
        config.max_yaw_rate_radps,
        config.max_yaw_accel_radps2,
    ) == (0.005, 1.5, 1.5, 1.0, 5.0)


def test_period_ports_and_no_direct_feedthrough() -> None:
    """The servo updates every period_s from t = 0, its outputs are state (no feedthrough),
    sized for the plant's base desired-state port (6) and the flag (1), starting at zero."""
    dut = BaseVelocityServo(BaseServoConfig(period_s=0.004))
    attribute = dut.GetUniquePeriodicDiscreteUpdateAttribute()
    assert attribute.period_sec() == 0.004
    assert attribute.offset_sec() == 0.0
    assert not dut.HasAnyDirectFeedthrough()
    assert dut.GetInputPort("velocity_command").size() == 3
    assert dut.GetOutputPort("desired_state").size() == 6
    assert dut.GetOutputPort("saturated").size() == 1
    context = dut.CreateDefaultContext()
    assert_array_equal(dut.GetOutputPort("desired_state").Eval(context), np.zeros(6))
    assert_array_equal(dut.GetOutputPort("saturated").Eval(context), [0.0])


# --- the hold ------------------------------------------------------------------------


def test_output_changes_only_at_period_boundaries() -> None:
    """The command changes continuously, but the desired state changes only every 5 ms,
    and holds the command sampled at the last boundary (a zero-order hold)."""
    # A ramp well inside the caps (0.4 m/s^2, 0.2 rad/s^2).
    times = [0.0, 0.1]
    values = np.array([[0.0, 0.04], [0.0, -0.03], [0.0, 0.02]])
    ramp = PiecewisePolynomial.FirstOrderHold(times, values)
    builder = DiagramBuilder()
    source = builder.AddSystem(TrajectorySource(ramp))
    dut = builder.AddSystem(BaseVelocityServo(BaseServoConfig()))
    builder.Connect(source.get_output_port(), dut.GetInputPort("velocity_command"))
    log = LogVectorOutput(dut.GetOutputPort("desired_state"), builder, publish_period=1e-3)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.1)
    data = log.FindLog(simulator.get_context())
    t, v = data.sample_times(), data.data()[3:]

    # Drake publishes at t before handling the updates scheduled at t, so the value logged
    # in (k h, (k + 1) h] is the one computed by tick k, at t = k h; t = 0 shows the initial
    # state.
    tick_index = np.ceil(t / PERIOD_S - 1e-9).astype(int) - 1
    assert_array_equal(v[:, tick_index == -1], 0.0)
    ticks = np.unique(tick_index[tick_index >= 0])
    assert len(ticks) == 20
    firsts = []
    for k in ticks:
        held = v[:, tick_index == k]
        assert held.shape[1] == 5
        assert_array_equal(held, np.repeat(held[:, :1], held.shape[1], axis=1))
        assert_allclose(held[:, 0], ramp.value(k * PERIOD_S).ravel(), atol=1e-15)
        firsts.append(held[:, 0])
    # ... and it does change at every boundary (the ramp never stops).
    assert np.all(np.abs(np.diff(np.array(firsts), axis=0)) > 0)


def test_position_reference_integrates_the_held_velocity() -> None:
    """q_ref starts where set_initial_base_position puts it and advances by v_ref h each
    tick: it is the integral of the velocity the servo emitted."""
    dut, context = servo_with_command(BaseServoConfig(), [0.2, -0.1, 0.3])
    q0 = np.array([1.0, -2.0, 0.5])
    dut.set_initial_base_position(context, q0)
    q, v, _ = read(dut, context)
    assert_array_equal(q, q0)
    assert_array_equal(v, np.zeros(3))
    expected = q0.copy()
    for _ in range(100):
        _, v_held, _ = read(dut, context)
        tick(dut, context)
        expected += PERIOD_S * v_held
        q, _, _ = read(dut, context)
        assert_allclose(q, expected, atol=1e-14)
    # By now the command is reached, so q_ref moves at the commanded velocity.
    assert_allclose(read(dut, context)[1], [0.2, -0.1, 0.3], atol=1e-15)
    with pytest.raises(ValueError, match="q must be 3 finite"):
        dut.set_initial_base_position(context, [0.0, math.nan, 0.0])


# --- caps ----------------------------------------------------------------------------


def test_speed_and_yaw_rate_caps_hold_and_keep_direction() -> None:
    """A command beyond the caps is held at 1.5 m/s translational speed (norm, same
    direction) and 1 rad/s yaw rate, and the saturated flag says so."""
    dut, context = servo_with_command(BaseServoConfig(), [3.0, 4.0, -10.0])
    for _ in range(300):
        tick(dut, context)
        _, v, saturated = read(dut, context)
        assert np.linalg.norm(v[:2]) <= 1.5 * (1 + 1e-12)
        assert abs(v[2]) <= 1.0 * (1 + 1e-12)
        assert saturated == 1.0
    assert_allclose(v, [0.9, 1.2, -1.0], atol=1e-12)


def test_acceleration_caps_hold() -> None:
    """From rest to a step command and then to the reversed one, each tick changes the
    translational velocity by at most 1.5 m/s^2 * h (norm) and the yaw rate by at most
    5 rad/s^2 * h; the flag is 1 while rate-limited and 0 once the command is reached."""
    config = BaseServoConfig()
    dut, context = servo_with_command(config, [0.6, -0.8, 0.9])
    previous = np.zeros(3)
    flags = []
    for command in ([0.6, -0.8, 0.9], [-0.6, 0.8, -0.9]):
        dut.GetInputPort("velocity_command").FixValue(context, np.array(command))
        for _ in range(300):
            tick(dut, context)
            _, v, saturated = read(dut, context)
            step = v - previous
            assert np.linalg.norm(step[:2]) <= config.max_accel_mps2 * PERIOD_S * (1 + 1e-12)
            assert abs(step[2]) <= config.max_yaw_accel_radps2 * PERIOD_S * (1 + 1e-12)
            # The capped step points at the command, so v stays on the line through it.
            assert abs(command[0] * v[1] - command[1] * v[0]) < 1e-12
            flags.append(saturated)
            previous = v
        assert_allclose(v, command, atol=1e-12)
    # Rest to |v| = 1 m/s at 1.5 m/s^2 takes 0.667 s = 134 ticks.
    assert flags[:133] == [1.0] * 133
    assert flags[140:300] == [0.0] * 160
    # Reversing (|dv| = 2 m/s) takes 267 ticks.
    assert flags[300:566] == [1.0] * 266
    assert flags[575:] == [0.0] * 25


def test_non_finite_command_gives_finite_output_and_brakes() -> None:
    """NaN or inf anywhere in the command is treated as a zero command: the outputs stay
    finite, the base brakes at the acceleration caps, and the flag is raised."""
    dut, context = servo_with_command(BaseServoConfig(), [0.5, 0.0, 0.5])
    tick(dut, context, 200)
    assert_allclose(read(dut, context)[1], [0.5, 0.0, 0.5], atol=1e-12)
    for bad in ([math.nan, 0.1, 0.0], [0.1, math.inf, 0.0], [0.0, 0.0, -math.inf]):
        dut.GetInputPort("velocity_command").FixValue(context, np.array(bad))
        _, v_before, _ = read(dut, context)
        tick(dut, context)
        q, v, saturated = read(dut, context)
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(v))
        assert saturated == 1.0
        assert np.all(np.abs(v) <= np.abs(v_before))
    tick(dut, context, 200)
    q, v, _ = read(dut, context)
    assert_array_equal(v, np.zeros(3))
    assert np.all(np.isfinite(q))


def test_servo_step_is_the_systems_update() -> None:
    """The plain function the tests and users can call is exactly what the system does."""
    config = BaseServoConfig()
    dut, context = servo_with_command(config, [1.0, 2.0, 3.0])
    dut.set_initial_base_position(context, [0.1, 0.2, 0.3])
    tick(dut, context, 3)
    q, v, _ = read(dut, context)
    q_next, v_next, saturated = servo_step(q, v, np.array([1.0, 2.0, 3.0]), config)
    tick(dut, context)
    q_sys, v_sys, flag = read(dut, context)
    assert_array_equal(q_sys, q_next)
    assert_array_equal(v_sys, v_next)
    assert flag == float(saturated) == 1.0


# --- with the simulated plant --------------------------------------------------------


def test_plant_base_tracks_constant_command_within_one_percent() -> None:
    """Driving the real plant's base actuators (PD with p = 0, a velocity loop) through
    their desired-state port, a constant command is tracked within 1 % per axis once the
    acceleration ramp is over, while the arm (gravity-compensated only) swings."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="lagged"), builder
    )
    parser = Parser(plant)
    robot = models.add_mobile_puma(plant, parser)
    parser.AddModels(url=models.SCENES["empty"])
    # Gains must be set before Finalize: GetJointActuatorIndices(instance) is empty until then.
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        if actuator.model_instance() == robot.base:
            kd = 2e3 if actuator.joint().name() == "theta" else 2e4
            actuator.set_controller_gains(PdControllerGains(p=0.0, d=kd))
    plant.Finalize()
    command = np.array([0.3, -0.2, 0.4])
    source = builder.AddSystem(ConstantVectorSource(command))
    servo = builder.AddSystem(BaseVelocityServo(BaseServoConfig()))
    builder.Connect(source.get_output_port(), servo.GetInputPort("velocity_command"))
    builder.Connect(
        servo.GetOutputPort("desired_state"), plant.get_desired_state_input_port(robot.base)
    )
    log = LogVectorOutput(plant.get_state_output_port(robot.base), builder, publish_period=0.01)
    diagram = builder.Build()

    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    plant.SetPositions(plant_context, [0.0, 0.0, 0.0, 0.0, 0.5, -2.4, 0.0, -0.8, 0.0])
    tau_g = plant.CalcGravityGeneralizedForces(plant_context)
    plant.get_actuation_input_port(robot.arm).FixValue(plant_context, -tau_g[3:])
    simulator.AdvanceTo(1.0)

    data = log.FindLog(context)
    t, v = data.sample_times(), data.data()[3:]
    # The ramp ends by 0.24 s (|v_xy| = 0.36 m/s at 1.5 m/s^2); judge from 0.4 s.
    settled = t >= 0.4
    assert np.count_nonzero(settled) >= 50
    error = np.abs(v[:, settled] - command[:, None]) / np.abs(command)[:, None]
    assert error.max() < 0.01
    # The servo reached the command and no longer saturates.
    servo_context = servo.GetMyContextFromRoot(context)
    assert_allclose(servo.GetOutputPort("desired_state").Eval(servo_context)[3:], command)
    assert servo.GetOutputPort("saturated").Eval(servo_context)[0] == 0.0
