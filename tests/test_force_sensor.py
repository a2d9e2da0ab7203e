"""Tests for controllers/force_sensor.py: each test names the property of ForceSensor it
protects. Unit tests fix the sensor's inputs; the plant tests read the real station model."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, DiagramBuilder

from mobile_osf import models
from mobile_osf.controllers.force_sensor import (
    NOISE_BLOCK,
    ForceSensor,
    ForceSensorConfig,
    low_pass_coefficient,
)

PERIOD_S = 1e-3
# The polishing tool as models/polishing_tool.sdf states it: the sensor must find these.
TOOL_MASS_KG = 1.5
P_SOSCM_S = np.array([0.0, 0.0, 0.07])
P_SOTIP_S = np.array([0.0, 0.0, 0.18])
# Ticks after which a unit step through the default 30 Hz filter is within 1e-12.
SETTLE_TICKS = 200


def plant_config() -> MultibodyPlantConfig:
    return MultibodyPlantConfig(time_step=PERIOD_S, discrete_contact_approximation="lagged")


@pytest.fixture(scope="module")
def bare_plant() -> MultibodyPlant:
    """The station's robot (no scene), finalized: the sensor only reads constants from it."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(plant_config(), builder)
    models.add_mobile_puma(plant, Parser(plant))
    plant.Finalize()
    return plant


def fixed_inputs(
    dut: ForceSensor,
    plant: MultibodyPlant,
    context: Context,
    reading_S: np.ndarray,
    R_WS: RotationMatrix,
    p_WSo: np.ndarray | None = None,
) -> None:
    """Fixes the sensor inputs so its raw reading is ``reading_S`` and X_WS = (R_WS, p)."""
    joint = plant.GetJointByName("ft_sensor")
    tool = plant.GetBodyByName("tool")
    reactions = [SpatialForce() for _ in range(plant.num_joints())]
    reactions[int(joint.index())] = SpatialForce(-np.asarray(reading_S, dtype=float))
    poses = [RigidTransform() for _ in range(plant.num_bodies())]
    poses[int(tool.index())] = RigidTransform(R_WS, np.zeros(3) if p_WSo is None else p_WSo)
    dut.GetInputPort("reaction_forces").FixValue(context, reactions)
    dut.GetInputPort("body_poses").FixValue(context, poses)


def tick(dut: ForceSensor, context: Context, n: int = 1) -> None:
    """Applies n periodic updates to ``context`` (inputs held)."""
    for _ in range(n):
        context.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(context))


def weight_wrench_S(R_WS: RotationMatrix) -> np.ndarray:
    """Gravity wrench on the tool about So in S, from the SDF's numbers (independent of the
    sensor's own lookup)."""
    f_S = R_WS.inverse() @ np.array([0.0, 0.0, -9.81 * TOOL_MASS_KG])
    return np.concatenate((np.cross(P_SOSCM_S, f_S), f_S))


def outputs(dut: ForceSensor, context: Context) -> tuple[np.ndarray, np.ndarray]:
    return (
        dut.GetOutputPort("wrench_sensor").Eval(context).copy(),
        dut.GetOutputPort("wrench_tool_tip").Eval(context).copy(),
    )


# --- configuration ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"period_s": 0.0}, r"force_sensor\.period_s must be in \(0, 1\] s, got 0.0"),
        ({"period_s": math.nan}, r"force_sensor\.period_s"),
        # Reported against period_s, the field set, not as a cutoff out of (0, 5e-309).
        ({"period_s": 1e308}, r"^force_sensor\.period_s must be in \(0, 1\] s, got 1e\+308$"),
        ({"cutoff_hz": -1.0}, r"force_sensor\.cutoff_hz must be in \(0, 1e5\] Hz, got -1"),
        ({"cutoff_hz": 500.0}, r"force_sensor\.cutoff_hz must be in \(0, 500\) Hz"),
        ({"period_s": 0.01, "cutoff_hz": 60.0}, r"force_sensor\.cutoff_hz must be in \(0, 50\)"),
        (
            {"noise_std": [0.0, 0.0, 0.0, 0.0, 0.0, -1.0]},
            r"force_sensor\.noise_std\[5\] must be in \[0, 1000\] N m or N, got -1.0",
        ),
        ({"noise_std": [0.1] * 5}, r"force_sensor\.noise_std must be 6 numbers, each in \[0, "),
        ({"bias": [0.0, 0.0, math.inf, 0.0, 0.0, 0.0]}, r"force_sensor\.bias\[2\] must be in \["),
        ({"seed": -1}, r"force_sensor\.seed must be an integer"),
        ({"seed": 1.5}, r"force_sensor\.seed must be an integer"),
    ],
)
def test_bad_config_raises_naming_the_field(changes: dict, message: str, bare_plant) -> None:
    """A config out of range is rejected, by validate() and by the constructor, with a
    message that names the field and its valid range."""
    config = ForceSensorConfig(**changes)
    with pytest.raises(ValueError, match=message):
        config.validate()
    with pytest.raises(ValueError, match=message):
        ForceSensor(bare_plant, config)


def test_default_config_is_valid() -> None:
    """The defaults (1 kHz, 30 Hz, no noise, no bias) pass validation."""
    config = ForceSensorConfig()
    assert config.validate() is config
    assert (config.period_s, config.cutoff_hz, config.seed) == (1e-3, 30.0, 0)


def test_unfinalized_plant_is_rejected() -> None:
    """The sensor reads joint, body and frame data that exist only after Finalize."""
    plant, _ = AddMultibodyPlant(plant_config(), DiagramBuilder())
    models.add_mobile_puma(plant, Parser(plant))
    with pytest.raises(ValueError, match="finalized"):
        ForceSensor(plant, ForceSensorConfig())


# --- system structure --------------------------------------------------------------------


def test_ports_period_and_no_feedthrough(bare_plant) -> None:
    """The sensor samples every period_s and its outputs are state: no direct feedthrough,
    so it cannot close an algebraic loop with the controller."""
    dut = ForceSensor(bare_plant, ForceSensorConfig(period_s=2e-3, cutoff_hz=20.0))
    assert dut.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == 2e-3
    assert dut.GetUniquePeriodicDiscreteUpdateAttribute().offset_sec() == 0.0
    assert not dut.HasAnyDirectFeedthrough()
    assert dut.GetOutputPort("wrench_sensor").size() == 6
    assert dut.GetOutputPort("wrench_tool_tip").size() == 6
    assert dut.num_input_ports() == 2


def test_reads_tool_mass_com_and_tip_from_plant(bare_plant) -> None:
    """The weight removed and the tip offset are the tool's, as modelled."""
    dut = ForceSensor(bare_plant, ForceSensorConfig())
    assert dut.tool_mass == pytest.approx(TOOL_MASS_KG)
    assert_allclose(dut.p_SoScm_S, P_SOSCM_S, atol=1e-15)
    assert_allclose(dut.p_SoTip_S, P_SOTIP_S, atol=1e-15)


def test_initial_outputs_are_zero(bare_plant) -> None:
    """Before the first sample both outputs and the filter are zero."""
    dut = ForceSensor(bare_plant, ForceSensorConfig(bias=[1.0] * 6))
    context = dut.CreateDefaultContext()
    for port in ("wrench_sensor", "wrench_tool_tip"):
        assert_array_equal(dut.GetOutputPort(port).Eval(context), np.zeros(6))
    state = context.get_discrete_state()
    for group in range(state.num_groups()):
        assert_array_equal(state.get_vector(group).get_value(), 0.0)


# --- filter --------------------------------------------------------------------------


def test_filter_step_response_is_first_order(bare_plant) -> None:
    """A step in the reading reaches 1 - (1 - a)^n of its size after n samples, with
    a = 1 - exp(-2 pi fc h), and 63 % (1 - 1/e) at t = 1 / (2 pi fc) to within one sample."""
    cutoff = 5.0
    dut = ForceSensor(bare_plant, ForceSensorConfig(cutoff_hz=cutoff))
    a = dut.low_pass_gain
    assert a == pytest.approx(1.0 - math.exp(-2.0 * math.pi * cutoff * PERIOD_S), rel=1e-15)
    assert low_pass_coefficient(cutoff, PERIOD_S) == a
    context = dut.CreateDefaultContext()
    R_WS = RotationMatrix(RollPitchYaw(0.3, -0.4, 1.1))
    step = np.array([0.2, -0.1, 0.05, 3.0, -2.0, 10.0])
    fixed_inputs(dut, bare_plant, context, step, R_WS)
    W_S = weight_wrench_S(R_WS)

    fraction = []
    for n in range(1, 80):
        tick(dut, context)
        wrench_S, _ = outputs(dut, context)
        # Outputs are the weight minus the filtered reading.
        assert_allclose(W_S - wrench_S, step * (1.0 - (1.0 - a) ** n), rtol=1e-12, atol=1e-12)
        fraction.append((W_S[5] - wrench_S[5]) / step[5])
    n63 = 1 + int(np.argmax(np.array(fraction) >= 1.0 - math.exp(-1.0)))
    assert abs(n63 * PERIOD_S - 1.0 / (2.0 * math.pi * cutoff)) <= PERIOD_S


def test_set_filter_state_removes_the_start_transient(bare_plant) -> None:
    """Priming the filter with the current reading makes the first sample exact."""
    dut = ForceSensor(bare_plant, ForceSensorConfig())
    context = dut.CreateDefaultContext()
    R_WS = RotationMatrix(RollPitchYaw(2.0, 0.1, -0.5))
    reading = weight_wrench_S(R_WS) + np.array([0.0, 0.0, 0.0, 0.0, 0.0, 5.0])
    fixed_inputs(dut, bare_plant, context, reading, R_WS)
    dut.set_filter_state(context, dut.raw_reading(context))
    tick(dut, context)
    wrench_S, _ = outputs(dut, context)
    assert_allclose(wrench_S, [0, 0, 0, 0, 0, -5.0], atol=1e-12)


def test_filter_primed_with_tool_weight_reads_zero_from_the_first_sample() -> None:
    """Priming the filter with the still tool's weight at the initial pose makes the
    contact output zero (< 1e-9) from the first sample on, instead of a tool-weight
    transient. (The plant's reaction port reads zero until the plant's first step, so
    raw_reading cannot be used for this at t = 0; the plant steps, as an unrestricted
    update, before the sensor samples at the same time.)"""
    diagram, plant, _, _, sensor = sensor_station("empty")
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    sensor_context = sensor.GetMyContextFromRoot(context)
    plant.SetPositions(plant_context, STATIC_POSES[1])
    plant.get_actuation_input_port().FixValue(
        plant_context, -plant.CalcGravityGeneralizedForces(plant_context)
    )
    assert_array_equal(sensor.raw_reading(sensor_context), 0.0)
    sensor.set_filter_to_tool_weight(sensor_context)
    simulator.Initialize()
    for n in range(0, 20):
        simulator.AdvanceTo(n * PERIOD_S)
        assert np.abs(outputs(sensor, sensor_context)[0]).max() < 1e-9, n
    # Without priming, the first sample is off by (1 - a) times the tool weight.
    sensor_context.SetDiscreteState(sensor.CreateDefaultContext().get_discrete_state())
    simulator.get_mutable_context().SetTime(0.0)
    simulator.Initialize()
    simulator.AdvanceTo(0.0)
    first = np.linalg.norm(outputs(sensor, sensor_context)[0][3:])
    assert first == pytest.approx((1 - sensor.low_pass_gain) * 9.81 * TOOL_MASS_KG, rel=1e-9)


# --- noise and bias ----------------------------------------------------------------------


def noise_samples(dut: ForceSensor, plant: MultibodyPlant, n: int) -> np.ndarray:
    """n consecutive wrench_sensor samples with a zero reading at the identity pose, minus
    the (noise-free) weight term."""
    context = dut.CreateDefaultContext()
    fixed_inputs(dut, plant, context, np.zeros(6), RotationMatrix())
    W_S = weight_wrench_S(RotationMatrix())
    samples = np.empty((n, 6))
    for i in range(n):
        tick(dut, context)
        samples[i] = outputs(dut, context)[0] - W_S
    return samples


def test_noise_is_reproducible_from_seed(bare_plant) -> None:
    """Same seed: the same noise sequence (also from a fresh context); another seed: a
    different one. The noise has the configured standard deviation per axis, mean equal to
    the bias, and is white (uncorrelated across axes and consecutive samples)."""
    std = np.array([0.01, 0.02, 0.03, 0.5, 1.0, 2.0])
    bias = np.array([0.001, -0.002, 0.0, 0.3, 0.0, -0.4])
    n = 4000

    def run(seed: int) -> np.ndarray:
        config = ForceSensorConfig(noise_std=list(std), bias=list(bias), seed=seed)
        return noise_samples(ForceSensor(bare_plant, config), bare_plant, n)

    first, again, other = run(7), run(7), run(8)
    assert_array_equal(first, again)
    assert np.all(np.abs(first - other).max(axis=0) > 0.5 * std)

    noise = first - bias
    # Sample std of 4000 draws is within ~1 % (1 sigma) of the true one; 6 % is 5 sigma.
    assert_allclose(noise.std(axis=0), std, rtol=0.06)
    assert np.all(np.abs(noise.mean(axis=0)) < 5 * std / math.sqrt(n))
    # White across time and axes: no correlation between any axis of sample k and any axis
    # of samples k or k + 1 (a generator stream reused with a shift would show up here).
    z = noise / std
    same = np.corrcoef(z.T)
    lag1 = np.corrcoef(z[:-1].T, z[1:].T)[:6, 6:]
    bound = 5 / math.sqrt(n)
    assert np.all(np.abs(same - np.eye(6)) < bound)
    assert np.all(np.abs(lag1) < bound)


def test_zero_noise_std_means_no_noise_and_bias_adds_in_output_sign(bare_plant) -> None:
    """With noise_std all zero the output is exact; bias adds to wrench_sensor as given
    (output sign: tool on environment) and shows, rotated and shifted, at the tool tip."""
    bias = np.array([0.01, 0.02, -0.03, 1.0, -2.0, 3.0])
    samples = noise_samples(
        ForceSensor(bare_plant, ForceSensorConfig(bias=list(bias), seed=3)), bare_plant, 5
    )
    assert_allclose(samples, np.tile(bias, (5, 1)), rtol=0, atol=1e-13)


# --- frames and signs -----------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tool_tip_wrench_is_the_sensor_wrench_moved_and_rotated(bare_plant, seed) -> None:
    """wrench_tool_tip = R_WS [m_S - p_STip x f_S; f_S]: same force, moment about the pad
    centre, expressed in world (checked against Drake's SpatialForce Shift/Rotate); and
    wrench_sensor is the weight of the tool minus the reading."""
    rng = np.random.default_rng(seed)
    dut = ForceSensor(bare_plant, ForceSensorConfig())
    context = dut.CreateDefaultContext()
    R_WS = RotationMatrix(RollPitchYaw(rng.uniform(-math.pi, math.pi, 3)))
    reading = rng.normal(size=6) * np.array([1, 1, 1, 20, 20, 20])
    fixed_inputs(dut, bare_plant, context, reading, R_WS, p_WSo=rng.normal(size=3))
    dut.set_filter_state(context, reading)
    tick(dut, context)
    wrench_S, wrench_tip_W = outputs(dut, context)

    assert_allclose(wrench_S, weight_wrench_S(R_WS) - reading, atol=1e-12)
    m_S, f_S = wrench_S[:3], wrench_S[3:]
    expected = np.concatenate((R_WS @ (m_S - np.cross(P_SOTIP_S, f_S)), R_WS @ f_S))
    assert_allclose(wrench_tip_W, expected, atol=1e-12)
    drake = SpatialForce(wrench_S).Rotate(R_WS).Shift(R_WS @ P_SOTIP_S).get_coeffs()
    assert_allclose(wrench_tip_W, drake, atol=1e-12)


# --- with the simulated plant --------------------------------------------------------


def sensor_station(scene: str, arm_gains: PdControllerGains | None = None):
    """Plant + scene + sensor in a diagram. With ``arm_gains`` the arm and base actuators
    are PD-controlled (base held stiffly), so a test can hold a pose against contact."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(plant_config(), builder)
    parser = Parser(plant)
    robot = models.add_mobile_puma(plant, parser)
    parser.AddModels(url=models.SCENES[scene])
    if arm_gains is not None:
        for index in plant.GetJointActuatorIndices():
            actuator = plant.get_joint_actuator(index)
            if actuator.model_instance() == robot.base:
                actuator.set_controller_gains(PdControllerGains(p=1e6, d=1e4))
            else:
                actuator.set_controller_gains(arm_gains)
    plant.Finalize()
    sensor = builder.AddSystem(ForceSensor(plant, ForceSensorConfig()))
    builder.Connect(plant.get_reaction_forces_output_port(), sensor.GetInputPort("reaction_forces"))
    builder.Connect(plant.get_body_poses_output_port(), sensor.GetInputPort("body_poses"))
    diagram = builder.Build()
    return diagram, plant, scene_graph, robot, sensor


# Wrist orientations (q = [x, y, theta, q1..q6]) with the tool pointing in quite different
# directions, so the weight appears on different sensor axes.
STATIC_POSES = [
    [-0.75, 0.0, 0.0, 0.30443, 0.48129, -3.35552, 0.001, -0.26831, 0.0],  # tool down
    [0.0, 0.0, 0.3, 0.3, 0.5, -2.5, 1.0, 0.7, -0.4],
    [0.5, -0.2, -1.0, -0.8, 0.9, -2.0, -1.5, 1.2, 2.0],
    [0.0, 0.0, 0.0, 0.0, 0.2, -1.0, 0.5, -1.5, 1.0],  # tool roughly sideways
]


def test_still_tool_reads_zero_contact_in_any_orientation() -> None:
    """With the arm held still by gravity-compensation torques and nothing touching the
    tool, the contact wrench is zero (< 1e-6) once the filter has converged, in several
    wrist orientations: the tool weight is removed with the right mass, COM and R_WS."""
    diagram, plant, _, _, sensor = sensor_station("empty")
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    sensor_context = sensor.GetMyContextFromRoot(context)
    weight = 9.81 * TOOL_MASS_KG
    for q in STATIC_POSES:
        context.SetTime(0.0)
        sensor_context.SetDiscreteState(sensor.CreateDefaultContext().get_discrete_state())
        plant.SetPositions(plant_context, q)
        plant.SetVelocities(plant_context, np.zeros(plant.num_velocities()))
        plant.get_actuation_input_port().FixValue(
            plant_context, -plant.CalcGravityGeneralizedForces(plant_context)
        )
        simulator.Initialize()
        simulator.AdvanceTo(SETTLE_TICKS * PERIOD_S)
        # The raw reading carries the whole tool weight: the test is not vacuous.
        assert np.linalg.norm(sensor.raw_reading(sensor_context)[3:]) == pytest.approx(
            weight, rel=1e-9
        )
        wrench_S, wrench_tip_W = outputs(sensor, sensor_context)
        assert np.abs(wrench_S).max() < 1e-6, q
        assert np.abs(wrench_tip_W).max() < 1e-6, q
        assert np.abs(plant.GetPositions(plant_context) - q).max() < 1e-9


# Base 0.75 m behind the table centre; tool_tip pointing straight down and touching the
# table top (z = 0.62) at world (-0.25, 0, 0.62), well inside the top (0.8 x 0.6 m); and the
# same with the tip 5 mm lower: the arm's PD target, which presses the pad into the table.
# Found with diagrams/ik.py (solve_tool_pose); only the base x differs from STATIC_POSES[0].
Q_TOUCH = [-0.75, 0.0, 0.0, 0.30443, 0.48129, -3.35552, 0.001, -0.26831, 0.0]
Q_PRESSED = [-0.75, 0.0, 0.0, 0.30459, 0.47017, -3.35011, 0.0007, -0.26264, 0.0]


def test_pressed_pad_reads_the_plants_contact_wrench() -> None:
    """Pressing the pad on the compliant table, the sensor's contact wrench at the tool
    tip (tool on table, world frame) matches the plant's hydroelastic contact result moved
    to the tip, to 1e-2 N / 1e-2 N m after settling (filter lag only), and wrench_sensor is
    the same wrench in S about So."""
    diagram, plant, scene_graph, robot, sensor = sensor_station(
        "table", arm_gains=PdControllerGains(p=1000.0, d=300.0)
    )
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    sensor_context = sensor.GetMyContextFromRoot(context)
    plant.SetPositions(plant_context, Q_TOUCH)
    X_WTip = plant.CalcRelativeTransform(
        plant_context, plant.world_frame(), plant.GetFrameByName("tool_tip")
    )
    # Setup check: the pad faces down and touches the table top (to a millimetre).
    assert_allclose(X_WTip.rotation().col(2), [0, 0, -1], atol=1e-3)
    assert_allclose(X_WTip.translation(), [-0.25, 0.0, 0.62], atol=1e-3)

    tau_g = plant.CalcGravityGeneralizedForces(plant_context)
    plant.get_actuation_input_port(robot.arm).FixValue(plant_context, -tau_g[3:])
    plant.get_actuation_input_port(robot.base).FixValue(plant_context, np.zeros(3))
    plant.get_desired_state_input_port(robot.arm).FixValue(
        plant_context, np.concatenate((Q_PRESSED[3:], np.zeros(6)))
    )
    plant.get_desired_state_input_port(robot.base).FixValue(
        plant_context, np.concatenate((Q_PRESSED[:3], np.zeros(3)))
    )
    simulator.Initialize()
    simulator.AdvanceTo(0.8)

    contact = plant.get_contact_results_output_port().Eval(plant_context)
    assert contact.num_hydroelastic_contacts() == 1
    assert contact.num_point_pair_contacts() == 0
    info = contact.hydroelastic_contact_info(0)
    inspector = scene_graph.model_inspector()
    body_M = plant.GetBodyFromFrameId(inspector.GetFrameId(info.contact_surface().id_M()))
    # F_Ac_W is the force on body M at the centroid Ac; the sensor reports tool-on-table.
    sign = -1.0 if body_M.name() == "tool" else 1.0
    X_WTip = plant.CalcRelativeTransform(
        plant_context, plant.world_frame(), plant.GetFrameByName("tool_tip")
    )
    F_Tip_W = info.F_Ac_W().Shift(X_WTip.translation() - info.contact_surface().centroid())
    expected_tip_W = sign * F_Tip_W.get_coeffs()
    # A real press: several newtons down into the table.
    assert expected_tip_W[5] < -5.0

    wrench_S, wrench_tip_W = outputs(sensor, sensor_context)
    assert_allclose(wrench_tip_W, expected_tip_W, atol=1e-2)
    X_WS = plant.EvalBodyPoseInWorld(plant_context, plant.GetBodyByName("tool"))
    expected_S = (
        SpatialForce(expected_tip_W)
        .Shift(X_WS.translation() - X_WTip.translation())
        .Rotate(X_WS.rotation().inverse())
        .get_coeffs()
    )
    assert_allclose(wrench_S, expected_S, atol=1e-2)


def test_resolution_rounds_the_filtered_reading_to_whole_counts(bare_plant) -> None:
    """With a count size on an axis, the reading the sensor reports (tool weight minus the
    output, before bias) is an exact multiple of it; axes with resolution 0 are untouched."""
    resolution = [0.0, 3.05e-4, 0.0, 0.0061, 0.0, 0.0122]
    exact = ForceSensor(bare_plant, ForceSensorConfig())
    counted = ForceSensor(bare_plant, ForceSensorConfig(resolution=resolution))
    for dut in (exact, counted):
        context = dut.CreateDefaultContext()
        reaction = SpatialForce(tau=[0.0123, -0.0456, 0.0789], f=[1.2345, -2.3456, 9.8765])
        dut.GetInputPort("reaction_forces").FixValue(context, [reaction] * 40)
        dut.GetInputPort("body_poses").FixValue(context, [RigidTransform()] * 40)
        dut.set_filter_state(context, -reaction.get_coeffs())
        out = dut.EvalUniquePeriodicDiscreteUpdate(context)
        F_S = out.get_vector(dut._sensor_state).get_value()
        if dut is exact:
            F_exact = F_S
            continue
        weight = dut._weight_wrench_S(np.eye(3))
        reading = weight - F_S
        for axis, count in enumerate(resolution):
            if count > 0:
                assert abs(reading[axis] / count - round(reading[axis] / count)) < 1e-6
                assert abs(F_S[axis] - F_exact[axis]) <= 0.5 * count + 1e-12
            else:
                assert F_S[axis] == F_exact[axis]


# --- the hot path ------------------------------------------------------------------------


PAPER_LIKE = ForceSensorConfig(
    cutoff_hz=31.25,
    resolution=[3.05e-4, 3.05e-4, 3.05e-4, 0.0061, 0.0061, 0.0122],
    noise_std=[6.1e-4, 6.1e-4, 6.1e-4, 0.0122, 0.0122, 0.0244],
    bias=[0.01, -0.02, 0.03, 1.0, -2.0, 3.0],
    seed=99,
)


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return np.array_equal(a, b, equal_nan=True) and np.array_equal(np.signbit(a), np.signbit(b))


@pytest.mark.parametrize(
    "config",
    [ForceSensorConfig(), PAPER_LIKE, ForceSensorConfig(resolution=[0, 3e-4, 0, 6e-3, 0, 0.0122])],
    ids=["ideal", "paper-like", "some-axes-counted"],
)
def test_compiled_sample_matches_the_numpy_reference(bare_plant, config) -> None:
    """The sample the system registers (_update: tick_kernels.sensor_sample after the Drake
    calls) equals the plain numpy specification (_update_reference) for random readings,
    orientations, filter states and ticks (noise blocks crossed in any order): the filter
    and wrench_sensor bit for bit (elementwise arithmetic in the same order), wrench_tool_tip
    to the last bits of its 3 x 3 products (plain loops against numpy's BLAS); and a
    non-finite reading passes through the count rounding as np.round lets it."""
    rng = np.random.default_rng(5)
    dut = ForceSensor(bare_plant, config, compiled=True)
    assert dut.compiled
    context = dut.CreateDefaultContext()
    fast, reference = dut.AllocateDiscreteVariables(), dut.AllocateDiscreteVariables()
    readings = [rng.normal(size=6) * [1, 1, 1, 20, 20, 20] for _ in range(300)]
    readings += [np.array([np.nan, 0, 0, np.inf, -np.inf, 1.0])]
    for k, reading in enumerate(readings):
        R_WS = RotationMatrix(RollPitchYaw(rng.uniform(-math.pi, math.pi, 3)))
        fixed_inputs(dut, bare_plant, context, reading, R_WS, p_WSo=rng.normal(size=3))
        tick = [k, NOISE_BLOCK - 1, NOISE_BLOCK, 0, 2 * NOISE_BLOCK + 7][k % 5] + k
        context.SetDiscreteState(0, np.append(rng.normal(size=6) * 5, float(tick)))
        with np.errstate(invalid="ignore"):  # inf - inf in the non-finite reading
            dut._update(context, fast)
            dut._update_reference(context, reference)
        for group in (0, 1):  # the filter, wrench_sensor
            assert _same_bits(
                fast.get_vector(group).get_value(), reference.get_vector(group).get_value()
            ), (k, group)
        tip, tip_reference = fast.get_value(2), reference.get_value(2)
        if np.all(np.isfinite(reading)):
            # Each entry a sum of three products: a few ulps of the largest term.
            scale = np.max(np.abs(fast.get_value(1))) * 10
            assert np.max(np.abs(tip - tip_reference)) <= 4 * np.finfo(float).eps * scale, k
        else:
            assert_array_equal(np.isfinite(tip), np.isfinite(tip_reference))


def test_compiled_sample_with_gravity_off_the_z_axis_matches_the_reference() -> None:
    """With gravity not along world z the kernel takes its other weight branch (g_S = R_WS^T
    g_W in full): the filter bit for bit, both wrenches to the last bits of their 3 x 3
    products (plain loops against numpy's BLAS)."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(plant_config(), builder)
    models.add_mobile_puma(plant, Parser(plant))
    plant.mutable_gravity_field().set_gravity_vector([1.5, -2.0, -9.4])
    plant.Finalize()
    rng = np.random.default_rng(8)
    dut = ForceSensor(plant, PAPER_LIKE, compiled=True)
    context = dut.CreateDefaultContext()
    fast, reference = dut.AllocateDiscreteVariables(), dut.AllocateDiscreteVariables()
    eps = np.finfo(float).eps
    for k in range(200):
        R_WS = RotationMatrix(RollPitchYaw(rng.uniform(-math.pi, math.pi, 3)))
        fixed_inputs(dut, plant, context, rng.normal(size=6) * [1, 1, 1, 20, 20, 20], R_WS)
        context.SetDiscreteState(0, np.append(rng.normal(size=6) * 5, float(k)))
        dut._update(context, fast)
        dut._update_reference(context, reference)
        assert _same_bits(fast.get_value(0), reference.get_value(0)), k
        for group in (1, 2):
            a, b = fast.get_value(group), reference.get_value(group)
            scale = np.max(np.abs(reference.get_value(1))) + dut.tool_mass * 12.0
            assert np.max(np.abs(a - b)) <= 4 * eps * scale, (k, group)


def test_numpy_reference_is_the_sample_when_not_compiled(bare_plant, monkeypatch) -> None:
    """compiled=False (or MOBILE_OSF_COMPILED=0) registers the numpy reference itself."""
    dut = ForceSensor(bare_plant, PAPER_LIKE, compiled=False)
    assert not dut.compiled
    monkeypatch.setenv("MOBILE_OSF_COMPILED", "0")
    assert not ForceSensor(bare_plant, PAPER_LIKE).compiled
    context = dut.CreateDefaultContext()
    fixed_inputs(dut, bare_plant, context, np.arange(6.0), RotationMatrix(RollPitchYaw(1, 2, 3)))
    ours, reference = dut.AllocateDiscreteVariables(), dut.AllocateDiscreteVariables()
    dut._update(context, ours)
    dut._update_reference(context, reference)
    for group in range(3):
        assert _same_bits(ours.get_value(group), reference.get_value(group))


def test_noise_of_a_sample_is_that_of_a_fresh_generator_in_any_order(bare_plant) -> None:
    """The noise of sample k is the draw of a fresh Philox(key=seed, counter=[0, k, 0, 0])
    whatever samples were drawn before (the sensor keeps one generator and a memo of draws:
    neither may leak between samples or contexts)."""
    dut = ForceSensor(bare_plant, PAPER_LIKE)
    for tick in [5, 4, NOISE_BLOCK - 1, NOISE_BLOCK, 0, 123_456, NOISE_BLOCK + 1, 5, 2**40 + 3]:
        counter = np.array([0, tick, 0, 0], dtype=np.uint64)
        fresh = np.random.Generator(np.random.Philox(key=99, counter=counter))
        expected = fresh.standard_normal(6)
        assert_array_equal(dut._standard_normals(tick), expected)
        block, row = dut._noise_row(tick)
        assert_array_equal(block[row], expected)
        assert_array_equal(dut._noise(tick), np.array(PAPER_LIKE.noise_std) * expected)


def test_priming_the_filter_keeps_the_sample_counter(bare_plant) -> None:
    """set_filter_state changes the filter only: the noise sequence goes on from the sample
    it had reached."""
    dut = ForceSensor(bare_plant, PAPER_LIKE)
    context = dut.CreateDefaultContext()
    fixed_inputs(dut, bare_plant, context, np.zeros(6), RotationMatrix())
    tick(dut, context, 7)
    dut.set_filter_state(context, np.arange(6.0))
    state = context.get_discrete_state(0).get_value()
    assert_array_equal(state, [0, 1, 2, 3, 4, 5, 7])
