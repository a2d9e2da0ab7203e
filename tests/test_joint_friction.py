"""JointFriction: the PUMA's tabled friction, with breakaway and the real arm's per-joint
mismatch, on the simulated plant only."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from mobile_osf.controllers.friction import (
    COULOMB_MOTOR_NEGATIVE_NM,
    COULOMB_MOTOR_POSITIVE_NM,
    GEAR_RATIOS,
    VISCOUS_NMS,
)
from mobile_osf.diagrams.joint_friction import ArmFrictionConfig, JointFriction
from mobile_osf.diagrams.scenario import Scenario
from mobile_osf.diagrams.station import make_station, station_plant

EXACT = {"mismatch_spread": 0.0}
"""An arm exactly as tabled (factors all 1)."""


def _force(v_arm, **config):
    dut = JointFriction(ArmFrictionConfig(enabled=True, **config))
    ctx = dut.CreateDefaultContext()
    x = np.zeros(18)
    x[12:] = v_arm
    dut.GetInputPort("state").FixValue(ctx, x)
    return dut.GetOutputPort("generalized_force").Eval(ctx)


def _tabled_coulomb(v_arm) -> np.ndarray:
    """|link-side Coulomb| for the motor's direction sign(G v)."""
    motor_positive = np.sign(GEAR_RATIOS) * np.asarray(v_arm) > 0
    return np.where(motor_positive, COULOMB_MOTOR_POSITIVE_NM, COULOMB_MOTOR_NEGATIVE_NM)


def test_friction_opposes_motion_with_the_tabled_link_side_value():
    """At speeds far above the smoothing and the Stribeck velocity, an exactly tabled arm's
    joints feel |G| times the motor-side Coulomb value for their motor's direction, against
    the motion (the SDF's damping carries the viscous part, so nothing viscous is added);
    the base joints feel nothing."""
    for sign in (1.0, -1.0):
        v = sign * np.full(6, 5.0)
        force = _force(v, **EXACT)
        np.testing.assert_array_equal(force[:3], 0.0)
        np.testing.assert_allclose(np.abs(force[3:]), _tabled_coulomb(v), rtol=1e-9)
        assert np.all(force[3:] * v < 0)
    # With the default mismatch too, friction opposes motion on every joint.
    v = np.array([0.3, -0.01, 2.0, -0.2, 0.05, -3.0])
    assert np.all(_force(v)[3:] * v < 0)


def test_zero_at_rest_and_smooth_near_zero():
    """No friction at rest (no stiction impulse), and it grows smoothly with speed."""
    np.testing.assert_array_equal(_force(np.zeros(6)), 0.0)
    small = _force(np.full(6, 1e-4))[3:]
    large = _force(np.full(6, 1.0))[3:]
    assert np.all(np.abs(small) < 0.01 * np.abs(large))


def test_scale_multiplies_coulomb_and_breakaway_not_viscous():
    """The output is linear in scale with the viscous extra as the intercept: halving scale
    halves an exactly tabled arm's friction (no viscous extra) at any speed, and with the
    mismatch, scale 0 leaves only -(f - 1) B G^2 v."""
    v = np.linspace(-1, 1, 6)
    np.testing.assert_allclose(_force(v, scale=0.5, **EXACT), 0.5 * _force(v, **EXACT))
    full, half, none = (_force(v, scale=s) for s in (1.0, 0.5, 0.0))
    np.testing.assert_allclose(full - half, half - none, atol=1e-12)
    factors = JointFriction(ArmFrictionConfig(enabled=True)).factors
    np.testing.assert_allclose(none[3:], -(factors - 1) * VISCOUS_NMS * v, atol=1e-12)


def test_breakaway_above_coulomb_at_low_speed():
    """Stiction: at the defaults (stiction_ratio 1.3, Stribeck 0.2, smoothing 0.05 rad/s)
    the friction peaks clearly above its fast Coulomb value at a low speed (0.05-0.2
    rad/s) on every joint, in both directions; with stiction_ratio 1 it never does."""
    speeds = np.linspace(1e-3, 1.0, 1000)
    for sign in (1.0, -1.0):
        coulomb = np.abs(_force(sign * np.full(6, 5.0), **EXACT)[3:])
        for ratio, low, high in ((1.3, 1.15, 1.3), (1.0, 0.0, 1.0 + 1e-12)):
            dut = JointFriction(ArmFrictionConfig(enabled=True, stiction_ratio=ratio, **EXACT))
            ctx = dut.CreateDefaultContext()
            peaks = np.zeros(6)
            where = np.zeros(6)
            for s in speeds:
                x = np.zeros(18)
                x[12:] = sign * s
                dut.GetInputPort("state").FixValue(ctx, x)
                f = np.abs(dut.GetOutputPort("generalized_force").Eval(ctx)[3:]) / coulomb
                where = np.where(f > peaks, s, where)
                peaks = np.maximum(peaks, f)
            assert np.all(peaks <= high), (ratio, peaks)
            if ratio > 1:
                assert np.all(peaks > low), peaks
                assert np.all((0.05 < where) & (where < 0.2)), where


def test_mismatch_factors_scale_the_simulated_friction_per_joint():
    """The simulated arm's total friction (this system plus the plant's SDF damping B G^2)
    over the tabled one (Coulomb plus B G^2) is the factor of each joint, at any fast speed
    in both directions; the factors differ from 1 and lie within exp(+-spread)."""
    config = ArmFrictionConfig(enabled=True, mismatch_spread=0.2, seed=3)
    factors = JointFriction(config).factors
    assert np.all(np.abs(factors - 1) > 1e-3)
    assert np.all((factors >= math.exp(-0.2)) & (factors <= math.exp(0.2)))
    for v in (np.full(6, 5.0), np.full(6, -5.0), np.linspace(2.0, 6.0, 6)):
        simulated = _force(v, mismatch_spread=0.2, seed=3)[3:] - VISCOUS_NMS * v
        tabled = -np.sign(v) * _tabled_coulomb(v) - VISCOUS_NMS * v
        np.testing.assert_allclose(simulated / tabled, factors, rtol=1e-9)


def test_same_seed_same_friction():
    v = np.array([0.3, -0.01, 2.0, -0.2, 0.05, -3.0])
    np.testing.assert_array_equal(_force(v, seed=5), _force(v, seed=5))
    assert np.abs(_force(v, seed=5) - _force(v, seed=6)).max() > 1e-3


def test_feedthrough_from_state():
    dut = JointFriction(ArmFrictionConfig(enabled=True))
    assert dut.HasDirectFeedthrough(
        dut.GetInputPort("state").get_index(), dut.GetOutputPort("generalized_force").get_index()
    )


@pytest.mark.parametrize(
    "field, value",
    [
        ("scale", -1.0),
        ("smoothing_radps", 0.0),
        ("stiction_ratio", 0.5),
        ("stribeck_velocity_radps", -0.1),
        ("mismatch_spread", -0.1),
        ("mismatch_spread", math.nan),
        ("seed", -1),
        ("seed", 1.5),
        ("enabled", 1),
    ],
)
def test_bad_config_names_the_field(field, value):
    config = ArmFrictionConfig(enabled=True)
    setattr(config, field, value)
    with pytest.raises(ValueError, match=rf"^arm_friction\.{field} must"):
        JointFriction(config)


def _coast(enabled: bool) -> float:
    """Joint 1 of an unpowered arm spun at 1 rad/s in the empty scene: its speed after
    0.2 s (the base held still by its velocity loop)."""
    scenario = Scenario()
    scenario.scene = "empty"
    scenario.arm_friction.enabled = enabled
    station = make_station(scenario)
    simulator = Simulator(station)
    ctx = simulator.get_mutable_context()
    plant = station_plant(station)
    plant_ctx = plant.GetMyMutableContextFromRoot(ctx)
    v = np.zeros(9)
    v[3] = 1.0
    plant.SetVelocities(plant_ctx, v)
    station.GetInputPort("arm_torque").FixValue(
        station.GetMyMutableContextFromRoot(ctx),
        -plant.CalcGravityGeneralizedForces(plant_ctx)[3:],
    )
    station.GetInputPort("base_desired_state").FixValue(
        station.GetMyMutableContextFromRoot(ctx), np.r_[scenario.q0[:3], 0, 0, 0]
    )
    simulator.AdvanceTo(0.2)
    return plant.GetVelocities(plant_ctx)[3]


def test_the_station_applies_friction_only_when_enabled():
    """Joint 1 coasting from 1 rad/s slows much more with its ~27 N m of friction."""
    free = _coast(False)
    braked = _coast(True)
    assert braked < free - 0.5
    assert make_station(Scenario()).HasSubsystemNamed("joint_friction") is False
    with_friction = Scenario()
    with_friction.arm_friction.enabled = True
    assert make_station(with_friction).HasSubsystemNamed("joint_friction") is True


@pytest.mark.parametrize(
    "spread, shape",
    [
        (0.0, {}),
        (0.3, {}),
        (0.2, {"scale": 2.5, "stiction_ratio": 1.8, "stribeck_velocity_radps": 0.1}),
        (0.2, {"smoothing_radps": 0.2}),
    ],
)
def test_expressions_are_the_friction_law(spread, shape):
    """The output (symbolic expressions evaluated in C++, for speed) is ``_arm_torque``, the
    numpy law that friction_torque defines, to 1e-12 relative, at random speeds through the
    smoothing, breakaway and Coulomb ranges, both signs, with and without mismatch."""
    from mobile_osf.diagrams.joint_friction import _arm_torque

    config = ArmFrictionConfig(enabled=True, mismatch_spread=spread, **shape)
    dut = JointFriction(config)
    rng = np.random.default_rng(7)
    for scale in (1e-3, 0.05, 0.3, 3.0):
        v = scale * rng.standard_normal(6)
        expected = _arm_torque(v, config.friction_model(), dut.factors)
        force = _force(v, mismatch_spread=spread, **shape)
        np.testing.assert_array_equal(force[:3], 0.0)
        np.testing.assert_allclose(force[3:], expected, rtol=1e-12, atol=1e-15)
