"""Tests for diagrams/encoders.py: each test names the property of ArmEncoders it protects."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from mobile_osf import models
from mobile_osf.controllers.force_sensor import low_pass_coefficient
from mobile_osf.diagrams.encoders import (
    ArmEncoders,
    EncoderConfig,
    add_arm_encoders,
    quantize,
    resolution_rad,
)

PERIOD_S = 1e-3
DEFAULT = EncoderConfig()
DELTA = resolution_rad(DEFAULT)
GAIN = low_pass_coefficient(DEFAULT.velocity_cutoff_hz, PERIOD_S)


def tick(dut: ArmEncoders, context: Context, q: np.ndarray) -> np.ndarray:
    """Samples the true angles ``q`` once (velocity input zero: it is not read); returns
    measured_state."""
    dut.GetInputPort("arm_state").FixValue(context, np.concatenate((q, np.zeros(6))))
    context.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(context))
    return dut.GetOutputPort("measured_state").Eval(context).copy()


# --- configuration and structure ---------------------------------------------------------


def test_resolution_is_the_notes_counts_per_degree() -> None:
    """One count is 1 / counts_per_degree degrees: 0.7-1.6e-4 rad, 0.07-0.16 rad/s of
    backward difference at 1 kHz."""
    assert_allclose(DELTA, np.deg2rad(1.0) / np.array(DEFAULT.counts_per_degree), rtol=1e-15)
    assert 0.7e-4 < DELTA.min() and DELTA.max() < 1.7e-4
    assert_allclose(DELTA / PERIOD_S, [0.100, 0.073, 0.117, 0.083, 0.087, 0.164], atol=6e-4)


def test_ports_period_and_no_direct_feedthrough() -> None:
    """12 in, 12 out, one 1 ms periodic update, and no direct feedthrough from arm_state
    to measured_state (the output is the filter's discrete state)."""
    dut = ArmEncoders(DEFAULT)
    assert dut.GetInputPort("arm_state").size() == 12
    assert dut.GetOutputPort("measured_state").size() == 12
    assert dut.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == PERIOD_S
    assert not dut.HasDirectFeedthrough(
        dut.GetInputPort("arm_state").get_index(), dut.GetOutputPort("measured_state").get_index()
    )
    assert not dut.HasAnyDirectFeedthrough()


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("period_s", 0.0, r" must be in \(0, 1\] s, got 0.0"),
        ("period_s", math.nan, r" must be in \(0, 1\] s, got nan"),
        ("velocity_cutoff_hz", 0.0, r" must be in \(0, 1e5\] Hz, got 0.0"),
        ("velocity_cutoff_hz", 500.0, r" must be in \(0, 500\) Hz"),
        ("velocity_cutoff_hz", True, r" must be a number in \(0, 1e5\] Hz, got True"),
        ("counts_per_degree", [100.0] * 65, r" must be a list of at most 64 numbers"),
        ("counts_per_degree", [100.0] * 5 + [-1.0], r"\[5\] must be in \(0, 1e12\]"),
        ("counts_per_degree", [100.0] * 5 + [math.inf], r"\[5\] must be in \(0, 1e12\]"),
        ("counts_per_degree", ["a"] * 6, r"\[0\] must be a number in \(0, 1e12\]"),
    ],
)
def test_bad_config_names_the_field(field: str, value, message: str) -> None:
    """validate() and the constructor reject it naming ``encoders.<field>`` and the range."""
    config = EncoderConfig(**{field: value})
    with pytest.raises(ValueError, match=rf"^encoders\.{field}{message}"):
        config.validate()
    with pytest.raises(ValueError, match=rf"^encoders\.{field}"):
        ArmEncoders(config)
    with pytest.raises(ValueError, match=rf"^arm\.encoders\.{field}"):
        config.validate("arm.encoders")


# --- quantization --------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(3))
def test_measured_q_is_a_whole_count_within_half_a_count(seed: int) -> None:
    """The measured angle is an integer multiple of the joint's resolution and within half a
    count of the truth, for angles across the joints' range (either sign)."""
    rng = np.random.default_rng(seed)
    dut = ArmEncoders(DEFAULT)
    context = dut.CreateDefaultContext()
    for _ in range(50):
        q = rng.uniform(-3.2, 3.2, 6)
        q_measured = tick(dut, context, q)[:6]
        counts = q_measured / DELTA
        assert_allclose(counts, np.rint(counts), rtol=0, atol=1e-6)
        assert np.all(np.abs(q_measured - q) <= 0.5 * DELTA * (1 + 1e-9))
        assert_array_equal(q_measured, quantize(q, DEFAULT))


def test_rounds_to_the_nearest_count() -> None:
    """0.49 of a count rounds down, 0.51 up, on both sides of zero."""
    dut = ArmEncoders(DEFAULT)
    context = dut.CreateDefaultContext()
    k = np.array([0, 7, -3, 1000, -25000, 12])
    for fraction, expected in ((0.49, k), (0.51, k + 1), (-0.51, k - 1), (-0.49, k)):
        q_measured = tick(dut, context, (k + fraction) * DELTA)[:6]
        assert_allclose(q_measured / DELTA, expected, rtol=0, atol=1e-6)


# --- velocity estimate --------------------------------------------------------------


def test_ramp_velocity_converges_within_the_quantization_bound() -> None:
    """q = q0 + c t: after the filter's transient, each estimate is within a Delta / h of c
    (the filtered difference of quantization errors each within Delta / 2: a bound, not a
    statistic), and the mean over N samples within Delta / (N h) (the difference
    telescopes). The raw difference is off by up to Delta / h, so the bound is not vacuous:
    the error is nonzero."""
    c = np.array([0.3, -0.2, 0.5, 1.0, -0.7, 0.25])
    q0 = np.array([0.1, -0.4, 2.0, 0.0, 1.0, -3.0])
    dut = ArmEncoders(DEFAULT)
    context = dut.CreateDefaultContext()
    dut.set_initial_state(context, q0)
    n_settle, n = 200, 1000  # (1 - a)^200 = exp(-50)
    estimates = np.array(
        [tick(dut, context, q0 + c * k * PERIOD_S)[6:] for k in range(n_settle + n + 1)]
    )[n_settle + 1 :]
    error = estimates - c
    bound = GAIN * DELTA / PERIOD_S
    assert np.all(np.abs(error) <= bound * (1 + 1e-6)), (np.abs(error).max(axis=0), bound)
    assert np.all(np.abs(error).max(axis=0) > 0.1 * bound)
    assert np.all(np.abs(error.mean(axis=0)) <= DELTA / (n * PERIOD_S) * (1 + 1e-6) + 1e-12)


@pytest.mark.parametrize("cutoff_hz", [10.0, 40.0, 150.0])
def test_velocity_step_response_has_the_cutoffs_time_constant(cutoff_hz: float) -> None:
    """With resolution far below the motion (1e9 counts/deg), a ramp starting at sample 0
    is a velocity step: n samples later the estimate is c (1 - exp(-n h / tau)) with
    tau = 1 / (2 pi cutoff), and 63.2 % of c at n h = tau (to within one sample)."""
    config = EncoderConfig(counts_per_degree=[1e9] * 6, velocity_cutoff_hz=cutoff_hz)
    dut = ArmEncoders(config)
    context = dut.CreateDefaultContext()
    q0 = np.linspace(-1, 1, 6)
    dut.set_initial_state(context, q0)
    c = np.array([1.0, -2.0, 0.5, 3.0, -1.0, 0.1])
    tau = 1.0 / (2 * math.pi * cutoff_hz)
    n_max = int(5 * tau / PERIOD_S) + 2
    v = np.array([tick(dut, context, q0 + c * k * PERIOD_S)[6:] for k in range(n_max + 1)])
    assert_array_equal(v[0], 0.0)
    n = np.arange(n_max + 1)[:, None]
    assert_allclose(v / c, np.broadcast_to(1 - np.exp(-n * PERIOD_S / tau), v.shape), atol=1e-6)
    n_tau = tau / PERIOD_S
    below, above = int(math.floor(n_tau)), int(math.ceil(n_tau))
    assert np.all(v[below] / c <= 1 - math.exp(-1) + 1e-9)
    assert np.all(v[above] / c >= 1 - math.exp(-1) - 1e-9)


# --- priming and wiring ----------------------------------------------------------


def _held_still(q0: np.ndarray, prime: bool) -> np.ndarray:
    """measured_state after the t = 0 sample of encoders fed a constant q0 in a diagram."""
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(np.concatenate((q0, np.zeros(6)))))
    arm_state, measured_state, encoders = add_arm_encoders(builder, DEFAULT)
    builder.Connect(source.get_output_port(), arm_state)
    simulator = Simulator(builder.Build())
    root = simulator.get_mutable_context()
    if prime:
        encoders.set_initial_state(root, q0)
    simulator.AdvanceTo(0.0)
    return measured_state.Eval(encoders.GetMyContextFromRoot(root)).copy()


def test_priming_gives_zero_initial_velocity() -> None:
    """Primed at q0, an arm at rest measures quantize(q0) and exactly zero velocity from the
    first sample (t = 0); unprimed, that sample reads the jump from 0 to q0 as a velocity
    of a q0 / h (hundreds of rad/s)."""
    q0 = np.array([0.3, 0.5, -3.3, 0.001, -0.27, 1.0])
    primed = _held_still(q0, prime=True)
    assert_array_equal(primed[:6], quantize(q0, DEFAULT))
    assert_array_equal(primed[6:], 0.0)
    unprimed = _held_still(q0, prime=False)
    assert_allclose(unprimed[6:], GAIN * quantize(q0, DEFAULT) / PERIOD_S, rtol=1e-12)
    with pytest.raises(ValueError, match="q0 must be 6 finite numbers"):
        ArmEncoders(DEFAULT).set_initial_state(ArmEncoders(DEFAULT).CreateDefaultContext(), [0])


def test_tracks_the_plants_arm_state_without_a_priming_jump() -> None:
    """Wired to a plant's arm state port, after every step the encoders hold the plant's
    current angles rounded to counts (the plant steps, as an unrestricted update, before
    the encoders sample at the same time, so the sample at t_k already sees the state the
    plant stepped to); primed at q0, the velocity estimate rises smoothly from zero to a
    coasting joint's speed instead of starting with the jump from 0 to q0."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=PERIOD_S), builder)
    robot = models.add_mobile_puma(plant, Parser(plant))
    plant.Finalize()
    arm_state, measured_state, encoders = add_arm_encoders(builder, DEFAULT)
    builder.Connect(plant.get_state_output_port(robot.arm), arm_state)
    simulator = Simulator(builder.Build())
    root = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(root)
    q0 = np.array([0.3, 0.5, -3.3, 0.0, -0.3, 0.0])
    plant.SetPositions(plant_context, robot.arm, q0)
    plant.SetVelocities(plant_context, robot.arm, [0.5, 0, 0, 0, 0, 0])
    plant.get_actuation_input_port().FixValue(
        plant_context, -plant.CalcGravityGeneralizedForces(plant_context)
    )
    encoders.set_initial_state(root, q0)
    encoders_context = encoders.GetMyContextFromRoot(root)
    v_estimates = []
    for k in range(0, 101):
        simulator.AdvanceTo(k * PERIOD_S)
        measured = measured_state.Eval(encoders_context)
        assert_array_equal(
            measured[:6], quantize(plant.GetPositions(plant_context, robot.arm), DEFAULT)
        )
        v_estimates.append(measured[6])
    assert 0.0 < v_estimates[0] < 0.5
    assert np.all(np.abs(v_estimates) < 0.6)
    v_true = plant.GetVelocities(plant_context, robot.arm)[0]
    # Lag of ~tau on a slowly decaying speed, plus the quantization bound (0.022 rad/s).
    assert abs(v_estimates[-1] - v_true) < 0.05


def test_a_scenario_needs_one_encoder_per_torque_joint() -> None:
    """The encoders' count is the robot's torque joints' (the PUMA's 6): a scenario with 5
    names the field, the count and the robot."""
    from mobile_osf.diagrams.scenario import ScenarioError, load_scenario

    with pytest.raises(
        ScenarioError,
        match=r"^encoders.counts_per_degree must be 6 numbers, one per torque-controlled "
        r"joint of robot puma_xr4000, got 5",
    ):
        load_scenario(
            data="encoders: {enabled: true, counts_per_degree: [100, 100, 100, 100, 100]}"
        )
