"""Joint friction of the PUMA 560: the tabled values and one friction law, in plain numpy.

The same function gives the simulated arm its friction (``diagrams/joint_friction.py``,
with per-joint :func:`mismatch_factors`) and the controller its friction model (a
feed-forward with its own, usually larger, smoothing), so the two differ only by the
configuration and the factors, never by the formula.

Sign convention: :func:`friction_torque` returns the generalized force friction applies
ON each arm joint (link side, N m), to be *added* to the plant's applied generalized force
(``tau_applied += friction_torque(v)``); it opposes the joint's motion, ``tau_j v_j <= 0``.
A controller that feeds friction forward commands ``-friction_torque(v)``.

Figures: Corke's Robotics Toolbox ``mdl_puma560`` (from Corke & Armstrong-Helouvry 1994),
tabled on the motor side (the README's hardware table lists the sources).
"""

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mobile_osf.controllers.checks import Config, check_value, rng, span

FloatArray = NDArray[np.float64]

NUM_ARM = 6
"""Arm joints q1..q6."""

# Gear ratios G (motor speed = G * joint speed), with the toolbox's signs: joints 1 and 3
# turn their motors backwards. Same values as the SDF's drake:gear_ratio.
GEAR_RATIOS = (-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686)
# Motor-side Coulomb friction, N m, for positive motor speed (G v > 0) and for negative
# motor speed (G v < 0, tabled negative), as the toolbox tables them (Tc+, Tc-).
TC_POSITIVE = (0.395, 0.126, 0.132, 11.2e-3, 9.26e-3, 3.96e-3)
TC_NEGATIVE = (-0.435, -0.071, -0.105, -16.9e-3, -14.5e-3, -10.5e-3)
# Motor-side viscous friction B, N m s/rad.
B_MOTOR = (1.48e-3, 0.817e-3, 1.38e-3, 71.2e-6, 82.6e-6, 36.7e-6)

_G = np.array(GEAR_RATIOS)
_G_SIGN = np.sign(_G)
# Link-side Coulomb magnitudes, N m (|G| times the motor's): for positive motor speed and
# for negative motor speed. Joint 1 moving at v > 0 spins its motor backwards: 27.2 N m.
COULOMB_MOTOR_POSITIVE_NM = np.abs(_G) * np.array(TC_POSITIVE)
COULOMB_MOTOR_NEGATIVE_NM = np.abs(_G) * -np.array(TC_NEGATIVE)
# Link-side viscous friction B G^2, N m s/rad: the SDF's joint <damping>, so both the
# simulated plant and the controller's model already contain it.
VISCOUS_NMS = np.array(B_MOTOR) * _G**2
for _array in (COULOMB_MOTOR_POSITIVE_NM, COULOMB_MOTOR_NEGATIVE_NM, VISCOUS_NMS):
    _array.flags.writeable = False


@dataclass(frozen=True, eq=False)
class FrictionTable:
    """A robot's tabled joint friction, link side, one entry per torque-controlled joint.

    - ``motor_sign``: the sign of each motor's speed per unit joint speed (the gear ratio's
      sign: which tabled level applies to which direction of joint motion).
    - ``coulomb_positive_Nm`` / ``coulomb_negative_Nm``: Coulomb magnitudes, N m, for
      positive and for negative motor speed.
    - ``viscous_Nms``: viscous friction, N m s/rad.
    """

    motor_sign: np.ndarray
    coulomb_positive_Nm: np.ndarray
    coulomb_negative_Nm: np.ndarray
    viscous_Nms: np.ndarray

    def __post_init__(self) -> None:
        sizes = set()
        for name in ("motor_sign", "coulomb_positive_Nm", "coulomb_negative_Nm", "viscous_Nms"):
            value = np.array(getattr(self, name), dtype=np.float64)
            if value.ndim != 1 or not np.all(np.isfinite(value)):
                raise ValueError(f"FrictionTable.{name} must be a vector of finite numbers")
            value.flags.writeable = False
            object.__setattr__(self, name, value)
            sizes.add(value.size)
        if len(sizes) != 1:
            raise ValueError(f"FrictionTable: the four vectors differ in length ({sorted(sizes)})")

    @property
    def size(self) -> int:
        return int(self.motor_sign.size)


PUMA560_FRICTION = FrictionTable(
    motor_sign=_G_SIGN,
    coulomb_positive_Nm=COULOMB_MOTOR_POSITIVE_NM,
    coulomb_negative_Nm=COULOMB_MOTOR_NEGATIVE_NM,
    viscous_Nms=VISCOUS_NMS,
)
"""The PUMA 560's table (Corke's toolbox, link side)."""

FRICTION_TABLES = {"puma560": PUMA560_FRICTION}
"""The friction tables a robot description may name (RobotDescription.friction)."""


@dataclass(kw_only=True)
class FrictionModelConfig(Config, prefix="friction_model"):
    """Shape and size of the friction law of :func:`friction_torque`. Each field's range is
    declared beside it (:func:`mobile_osf.controllers.checks.rng`); ``validate(prefix)``
    checks them."""

    # Multiplier on the tabled Coulomb friction (and so on the breakaway level), in [0, 10]
    # (10: an arm ten times the table's friction, past any published PUMA figure);
    # 1 = the toolbox's table, 0 = none.
    coulomb_scale: float = rng(1.0, low=0, high=10)
    # Multiplier on the tabled viscous friction B G^2, in [0, 10]. The SDF's joint damping
    # already is the tabled B G^2: a model built on that SDF must not add it again (use
    # 0 here or include_viscous=False).
    viscous_scale: float = rng(1.0, low=0, high=10)
    # Breakaway (static) friction over Coulomb friction, in [1, 10]; 1 = no stiction.
    # Modelling choice: 1.1-1.5 is the typical range quoted from Armstrong-Helouvry et al.'s
    # survey (Automatica 30(7), 1994; not re-checked here); the PUMA's is not tabled.
    stiction_ratio: float = rng(1.3, low=1, high=10)
    # Stribeck velocity: joint speed, rad/s, over which friction falls from breakaway to
    # Coulomb (exp(-(v/vs)^2)), in (0, 10] rad/s (above the joints' top speed, a few rad/s,
    # there is no breakaway to fall from). Modelling choice. It must be several times
    # smoothing_radps or the tanh hides the breakaway peak: with smoothing 0.05 and vs 0.2
    # the peak is 1.19 x Coulomb (for stiction_ratio 1.3), with vs 0.05 there is none.
    stribeck_velocity_radps: float = rng(0.2, low=0, low_open=True, high=10, unit="rad/s")
    # Joint speed, rad/s, over which the sign of the friction is smoothed (tanh(v/eps)),
    # in (0, 10] rad/s. Modelling choice: as the plant's explicit force at a 1 ms step the
    # slope at rest, breakaway / eps, must stay below about 2 x inertia / step (see
    # ArmFrictionConfig); a feed-forward in the controller uses a larger value so that
    # velocity noise near v = 0 does not flip its sign.
    smoothing_radps: float = rng(0.05, low=0, low_open=True, high=10, unit="rad/s")


# The spread of mismatch_factors: factors up to exp(2) = 7.4 either way.
SPREAD = span(low=0, high=2)


def friction_torque(
    v_arm: ArrayLike,
    config: FrictionModelConfig,
    *,
    factors: ArrayLike | None = None,
    include_viscous: bool = True,
    table: FrictionTable = PUMA560_FRICTION,
) -> FloatArray:
    """Link-side friction torque ON the arm joints (N m) at joint speeds ``v_arm`` (rad/s),
    from ``table`` (default the PUMA 560's, 6 joints).

    ``tau = -f * [(Fc + (Fs - Fc) exp(-(v/vs)^2)) tanh(v/eps) + b v]`` per joint, with Fc
    the tabled Coulomb level for the direction the *motor* turns (sign(G v)) times
    ``coulomb_scale``, Fs = ``stiction_ratio`` Fc, b = ``viscous_scale`` B G^2 (dropped if
    ``include_viscous`` is False) and f = ``factors[j]`` (1 if None). Add it to the
    plant's applied generalized force; it opposes motion. Zero at v = 0 (no stick: the
    tanh is the regularization).
    """
    v = np.asarray(v_arm, dtype=np.float64)
    coulomb = (
        np.where(table.motor_sign * v >= 0.0, table.coulomb_positive_Nm, table.coulomb_negative_Nm)
        * config.coulomb_scale
    )
    level = coulomb * (
        1.0 + (config.stiction_ratio - 1.0) * np.exp(-np.square(v / config.stribeck_velocity_radps))
    )
    tau = level * np.tanh(v / config.smoothing_radps)
    if include_viscous:
        tau += config.viscous_scale * table.viscous_Nms * v
    if factors is not None:
        tau *= np.asarray(factors, dtype=np.float64)
    return -tau


def mismatch_factors(seed: int, spread: float, num_joints: int = NUM_ARM) -> FloatArray:
    """Per-joint factors (``num_joints``, the PUMA's 6 by default) between the real arm's
    friction and the table: exp(U(-s, s)).

    Log-uniform because it is positive for any spread, symmetric in ratio (x1.2 as likely
    as /1.2) and bounded, so ``spread`` states the worst case: every factor lies in
    [exp(-spread), exp(spread)] (which also bounds the explicit plant force's stiffness).
    The same seed gives the same factors; spread 0 gives ones. ``seed`` is an integer
    >= 0, ``spread`` a number in [0, 2].
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    message = check_value("spread", spread, float, SPREAD)
    if message is not None:
        raise ValueError(message)
    generator = np.random.default_rng(int(seed))
    return np.exp(spread * generator.uniform(-1.0, 1.0, int(num_joints)))
