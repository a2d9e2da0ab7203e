"""Tests for controllers/friction.py: each test names the property of the friction law it
protects."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from mobile_osf import models
from mobile_osf.controllers.friction import (
    COULOMB_MOTOR_NEGATIVE_NM,
    COULOMB_MOTOR_POSITIVE_NM,
    GEAR_RATIOS,
    VISCOUS_NMS,
    FrictionModelConfig,
    friction_torque,
    mismatch_factors,
)

# The notes' link-side table (hardware-realism.md, PUMA 560 arm), rounded there to 3
# significant figures: Coulomb for positive / negative MOTOR speed, and viscous B G^2.
TABLE_POSITIVE = np.array([24.7, 13.6, 7.1, 0.85, 0.67, 0.30])
TABLE_NEGATIVE = np.array([27.2, 7.7, 5.6, 1.29, 1.04, 0.81])
TABLE_VISCOUS = np.array([5.80, 9.50, 3.98, 0.41, 0.43, 0.22])

FAST = 5.0
"""rad/s: 25 Stribeck velocities and 100 smoothing widths at the defaults."""


def test_constants_match_the_notes_table_and_the_sdf() -> None:
    """The link-side constants are the notes' table (to its rounding), and the viscous
    part and gear ratios are exactly the SDF's joint damping and drake:gear_ratio, which
    both the simulated plant and the controller's model load."""
    assert_allclose(COULOMB_MOTOR_POSITIVE_NM, TABLE_POSITIVE, atol=0.051)
    assert_allclose(COULOMB_MOTOR_NEGATIVE_NM, TABLE_NEGATIVE, atol=0.051)
    assert_allclose(VISCOUS_NMS, TABLE_VISCOUS, atol=0.006)
    plant = MultibodyPlant(1e-3)
    models.add_mobile_puma(plant, Parser(plant))
    plant.Finalize()
    damping = [plant.GetJointByName(name).default_damping() for name in models.ARM_JOINTS]
    assert_allclose(VISCOUS_NMS, damping, rtol=1e-12)
    gears = [
        plant.get_joint_actuator(index).default_gear_ratio()
        for index in plant.GetJointActuatorIndices()
        if plant.get_joint_actuator(index).joint().name() in models.ARM_JOINTS
    ]
    assert_allclose(GEAR_RATIOS, gears, rtol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_friction_opposes_motion_on_every_joint(seed: int) -> None:
    """tau_j v_j < 0 for every joint and speed, with and without viscous part and factors;
    zero at rest."""
    rng = np.random.default_rng(seed)
    config = FrictionModelConfig(stiction_ratio=1.5)
    for scale in (1e-3, 0.1, 1.0, 10.0):
        v = rng.choice([-1, 1], 6) * scale * rng.uniform(0.1, 1.0, 6)
        factors = rng.uniform(0.5, 2.0, 6)
        for include_viscous in (True, False):
            tau = friction_torque(v, config, factors=factors, include_viscous=include_viscous)
            assert np.all(tau * v < 0), (v, tau)
    assert_array_equal(friction_torque(np.zeros(6), config), 0.0)


@pytest.mark.parametrize("coulomb_scale", [1.0, 0.5])
def test_fast_coulomb_part_is_the_tabled_value_for_the_motor_direction(coulomb_scale) -> None:
    """Far above the Stribeck velocity and the smoothing, the Coulomb part is the tabled
    value for the direction the MOTOR turns (sign(G v)), times coulomb_scale: joints 1 and
    3 have G < 0, so a positive joint speed gets the negative-motor-speed value."""
    config = FrictionModelConfig(coulomb_scale=coulomb_scale)
    for sign in (1.0, -1.0):
        v = sign * np.full(6, FAST)
        tau = friction_torque(v, config, include_viscous=False)
        motor_positive = (np.sign(GEAR_RATIOS) * sign) > 0
        expected = np.where(motor_positive, COULOMB_MOTOR_POSITIVE_NM, COULOMB_MOTOR_NEGATIVE_NM)
        assert_allclose(-sign * tau, coulomb_scale * expected, rtol=1e-12)
        # Independent of the constants' code: the notes' rounded table.
        table = np.where(motor_positive, TABLE_POSITIVE, TABLE_NEGATIVE)
        assert_allclose(-sign * tau, coulomb_scale * table, atol=0.051 * coulomb_scale)
    # Joint 1 (G < 0) turning forward is the 27.2 N m direction.
    tau1 = friction_torque(np.full(6, FAST), config, include_viscous=False)[0]
    assert tau1 == pytest.approx(-27.2 * coulomb_scale, abs=0.05)


def test_breakaway_peak_is_near_stiction_ratio_times_coulomb_at_low_speed() -> None:
    """With smoothing far below the Stribeck velocity the friction peaks at stiction_ratio
    x Coulomb just off zero speed and falls to Coulomb above a few Stribeck velocities.
    At the defaults (smoothing 0.05, Stribeck 0.2) the peak is still clearly above
    Coulomb; with stiction_ratio 1 there is none."""
    v = np.linspace(1e-6, 0.5, 50001)
    coulomb = friction_torque(np.full(6, FAST), FrictionModelConfig(), include_viscous=False)

    def peak(config: FrictionModelConfig) -> tuple[np.ndarray, np.ndarray]:
        tau = np.array([friction_torque(np.full(6, x), config, include_viscous=False) for x in v])
        ratio = tau / coulomb
        return ratio.max(axis=0), v[ratio.argmax(axis=0)]

    sharp = FrictionModelConfig(
        stiction_ratio=1.4, stribeck_velocity_radps=0.05, smoothing_radps=1e-4
    )
    ratio, where = peak(sharp)
    assert_allclose(ratio, 1.4, rtol=0.01)
    assert np.all(where < 0.01)
    tail = friction_torque(np.full(6, 0.25), sharp, include_viscous=False)
    assert_allclose(tail / coulomb, 1.0, rtol=1e-9)

    ratio, where = peak(FrictionModelConfig())
    assert np.all(ratio > 1.15) and np.all(ratio < 1.3)
    assert np.all((0.05 < where) & (where < 0.2))

    ratio, _ = peak(FrictionModelConfig(stiction_ratio=1.0))
    assert np.all(ratio <= 1.0 + 1e-12)


def test_viscous_part_is_linear_in_speed_and_scaled() -> None:
    """Adding the viscous part adds exactly -viscous_scale B G^2 v: linear in v."""
    config = FrictionModelConfig(viscous_scale=0.7)
    for v in (np.linspace(-2, 2, 6), np.linspace(0.01, 3, 6)):
        viscous = friction_torque(v, config) - friction_torque(v, config, include_viscous=False)
        assert_allclose(viscous, -0.7 * VISCOUS_NMS * v, rtol=1e-12, atol=1e-15)
    off = FrictionModelConfig(viscous_scale=0.0)
    v = np.linspace(-2, 2, 6)
    assert_array_equal(friction_torque(v, off), friction_torque(v, off, include_viscous=False))


def test_factors_scale_each_joint() -> None:
    """factors multiply each joint's whole friction (Coulomb, breakaway and viscous)."""
    rng = np.random.default_rng(1)
    config = FrictionModelConfig()
    factors = rng.uniform(0.5, 1.5, 6)
    for v in (rng.normal(size=6), 0.01 * rng.normal(size=6), 5 * rng.normal(size=6)):
        assert_allclose(
            friction_torque(v, config, factors=factors),
            factors * friction_torque(v, config),
            rtol=1e-12,
        )


def test_mismatch_factors_are_seeded_and_bounded_by_the_spread() -> None:
    """Same seed, same factors; another seed, others; every factor in
    [exp(-spread), exp(spread)]; spread 0 gives exactly ones."""
    first = mismatch_factors(7, 0.2)
    assert_array_equal(first, mismatch_factors(7, 0.2))
    assert np.abs(first - mismatch_factors(8, 0.2)).max() > 0.01
    assert first.shape == (6,)
    many = np.array([mismatch_factors(seed, 0.2) for seed in range(200)])
    assert np.all((many >= math.exp(-0.2)) & (many <= math.exp(0.2)))
    # Log-uniform: the log factors fill the interval, centred on 0.
    logs = np.log(many)
    assert logs.min() < -0.19 and logs.max() > 0.19
    assert abs(logs.mean()) < 0.02
    assert_array_equal(mismatch_factors(3, 0.0), np.ones(6))


@pytest.mark.parametrize(
    "field, value, bound",
    [
        ("coulomb_scale", -0.1, r"in \[0, 10\], got -0.1"),
        ("viscous_scale", math.nan, r"in \[0, 10\], got nan"),
        ("stiction_ratio", 0.9, r"in \[1, 10\], got 0.9"),
        ("stribeck_velocity_radps", 0.0, r"in \(0, 10\] rad/s, got 0.0"),
        ("smoothing_radps", -1.0, r"in \(0, 10\] rad/s, got -1.0"),
        ("smoothing_radps", math.inf, r"in \(0, 10\] rad/s, got inf"),
        ("stiction_ratio", True, r"a number in \[1, 10\], got True"),
    ],
)
def test_bad_config_names_the_field_and_range(field: str, value: float, bound: str) -> None:
    config = FrictionModelConfig(**{field: value})
    with pytest.raises(ValueError, match=rf"^controller_friction\.{field} must be .*{bound}"):
        config.validate("controller_friction")
    assert FrictionModelConfig().validate() is not None


@pytest.mark.parametrize("seed, spread", [(-1, 0.2), (1.5, 0.2), (0, -0.1), (0, math.nan)])
def test_bad_mismatch_arguments_raise(seed, spread) -> None:
    with pytest.raises(ValueError):
        mismatch_factors(seed, spread)
