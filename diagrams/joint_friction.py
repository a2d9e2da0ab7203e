"""Friction of the PUMA 560's joints, applied to the simulated plant only.

MultibodyPlant has no joint Coulomb friction, so this system computes it from the joint
velocities (the law of :func:`mobile_osf.controllers.friction.friction_torque`: Coulomb
with a Stribeck breakaway peak) and feeds it to the plant's applied generalized force
input. The plant's viscous friction is its joints' SDF damping B G^2, which the controller's
model has too; this system adds only the real arm's departure from it, so the simulated arm
differs from any model by its per-joint mismatch factors.
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.symbolic import Expression, MakeVectorVariable, exp, if_then_else, tanh
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import SymbolicVectorSystem

from mobile_osf.controllers.checks import Config, rng
from mobile_osf.controllers.friction import (
    PUMA560_FRICTION,
    SPREAD,
    FrictionModelConfig,
    FrictionTable,
    friction_torque,
    mismatch_factors,
)


@dataclass(kw_only=True)
class ArmFrictionConfig(Config, prefix="arm_friction"):
    """Friction on the arm joints of the simulated plant (the real arm's, not a model's).
    Each field's range is declared beside it (:func:`mobile_osf.controllers.checks.rng`);
    ``validate(prefix)`` checks them."""

    # True: apply it; False (default): the plant has only its viscous joint damping B G^2.
    enabled: bool = False
    # Multiplier on the tabled Coulomb friction and with it the breakaway level (breakaway =
    # stiction_ratio x scale x Coulomb), in [0, 10] (0.5: a better-maintained arm). The
    # viscous part is not scaled: it stays the SDF's B G^2 times the mismatch factor.
    scale: float = rng(1.0, low=0, high=10)
    # Breakaway over Coulomb friction, in [1, 10] (1: no stiction). Modelling choice:
    # 1.1-1.5 is the typical range quoted from Armstrong-Helouvry et al.'s survey
    # (Automatica 30(7), 1994; not re-checked here); the PUMA's own ratio is not tabled.
    stiction_ratio: float = rng(1.3, low=1, high=10)
    # Joint speed over which friction falls from breakaway to Coulomb, rad/s, in (0, 10].
    # Modelling choice; it must be several times smoothing_radps or the tanh hides the
    # peak (0.2 with smoothing 0.05: peak 1.19 x Coulomb at 0.11 rad/s).
    stribeck_velocity_radps: float = rng(0.2, low=0, low_open=True, high=10, unit="rad/s")
    # Joint speed over which the friction rises to its full value (tanh), rad/s, in
    # (0, 10]. The friction is explicit at the plant's step, its slope at rest breakaway /
    # smoothing: the arm chatters once that exceeds about 2 x inertia / step. Measured at
    # 1 ms (scale 1.22, stiction 1.3, default q0, joint 1 ~4.8 kg m^2): steady at 0.01,
    # chatter at 0.005; joint 1's worst pose (2.2 kg m^2) doubles that limit. 0.05 keeps a
    # margin >= 2.5.
    smoothing_radps: float = rng(0.05, low=0, low_open=True, high=10, unit="rad/s")
    # Half-width of the log-uniform spread of the real arm's per-joint friction around the
    # tabled values, in [0, 2]: each joint's friction (Coulomb, breakaway and viscous) is
    # the table's times a factor in [exp(-spread), exp(spread)] (up to 7.4 at 2).
    # Modelling choice: published PUMA 560 friction figures disagree widely and friction
    # drifts with temperature and wear; 0.2 is a factor of up to 1.22 either way. 0: the
    # arm is exactly the table.
    mismatch_spread: float = rng(0.2, low=SPREAD.low, high=SPREAD.high)
    # Key of the factors' generator, integer in [0, 2**64): same seed, same arm.
    seed: int = rng(0, low=0, high=2**64, high_open=True)

    def friction_model(self) -> FrictionModelConfig:
        """The friction law's settings, before the mismatch factors (``scale`` becomes
        ``coulomb_scale``; ``viscous_scale`` is unused: see :class:`JointFriction`)."""
        return FrictionModelConfig(
            coulomb_scale=self.scale,
            viscous_scale=1.0,
            stiction_ratio=self.stiction_ratio,
            stribeck_velocity_radps=self.stribeck_velocity_radps,
            smoothing_radps=self.smoothing_radps,
        )

    def factors(self, num_joints: int = 6) -> np.ndarray:
        """The real arm's per-joint factors on the tabled friction (one per arm joint)."""
        return mismatch_factors(self.seed, self.mismatch_spread, num_joints)


def _arm_torque(
    v_arm: np.ndarray,
    model: FrictionModelConfig,
    factors: np.ndarray,
    table: FrictionTable = PUMA560_FRICTION,
) -> np.ndarray:
    """What JointFriction applies on the arm joints (N m) on top of the SDF damping:
    ``factors`` times ``table``'s Coulomb/breakaway law, plus ``-(factors - 1) B G^2 v``
    (the table's viscous friction), so that with the plant's own damping the arm's viscous
    friction is ``factors`` B G^2."""
    v = np.asarray(v_arm, dtype=np.float64)
    tau = friction_torque(v, model, factors=factors, include_viscous=False, table=table)
    return tau - (factors - 1.0) * table.viscous_Nms * v


class JointFriction(Diagram):
    """Friction of the arm joints as a generalized force on the plant.

    .. pydrake_system::

        name: JointFriction
        input_ports:
        - state
        output_ports:
        - generalized_force

    ``state`` is the plant's [q; v] (18: base x, y, theta then q1..q6; velocities in the
    same order); ``generalized_force`` (9, N m; zero on the base joints) goes to the plant's
    applied generalized force input. For another robot: ``table`` is its arm's friction
    table, the arm's joints q[num_base:], the sizes 2n and n. On arm joint j it is ``f_j``
    times the tabled Coulomb friction with its breakaway peak, plus ``(f_j - 1) B G^2``
    viscous on top of the SDF's damping, with ``f`` the config's seeded mismatch factors
    (fixed at construction).

    The law, with its constants folded in, is a symbolic expression per joint evaluated in
    C++ by a SymbolicVectorSystem (``friction_law``) inside this diagram: it runs at every
    plant step, where a Python callback cost ~20 us against ~4 us for the expressions
    (tests/test_joint_friction.py holds it to the numpy law ``_arm_torque``). Direct
    feedthrough from the velocities.
    """

    def __init__(
        self,
        config: ArmFrictionConfig,
        *,
        table: FrictionTable = PUMA560_FRICTION,
        num_base: int = 3,
    ):
        super().__init__()
        config.validate()
        model = config.friction_model()
        self._factors = config.factors(table.size)
        n = num_base + table.size
        x = MakeVectorVariable(2 * n, "x")
        peak = model.stiction_ratio - 1.0
        inv_vs = 1.0 / model.stribeck_velocity_radps
        inv_eps = 1.0 / model.smoothing_radps
        force = [Expression(0.0)] * num_base
        for j, (g, cp, cn, f, b) in enumerate(
            zip(
                table.motor_sign,
                table.coulomb_positive_Nm,
                table.coulomb_negative_Nm,
                self._factors,
                table.viscous_Nms,
                strict=True,
            )
        ):
            v = x[n + num_base + j]
            # friction_torque's Coulomb level for the motor's direction sign(G v), its
            # breakaway peak and tanh smoothing, times the mismatch factor; then the
            # viscous excess over the SDF's damping, (f - 1) B G^2 v.
            coulomb = if_then_else(
                math.copysign(1.0, g) * v >= 0.0,
                float(cp) * model.coulomb_scale,
                float(cn) * model.coulomb_scale,
            )
            level = coulomb * (1.0 + peak * exp(-(v * inv_vs) * (v * inv_vs)))
            force.append(-(level * tanh(v * inv_eps)) * float(f) - float((f - 1.0) * b) * v)
        builder = DiagramBuilder()
        law = builder.AddNamedSystem("friction_law", SymbolicVectorSystem(input=x, output=force))
        builder.ExportInput(law.get_input_port(), "state")
        builder.ExportOutput(law.get_output_port(), "generalized_force")
        builder.BuildInto(self)

    @property
    def factors(self) -> np.ndarray:
        """The per-joint mismatch factors this arm uses (6)."""
        return self._factors.copy()
