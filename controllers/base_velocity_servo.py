"""The base's velocity servo: a 200 Hz zero-order hold with speed and acceleration caps that
turns a base velocity command into the desired state of the plant's PD-controlled base
actuators (``PdControllerGains`` with p = 0 make them velocity loops)."""

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem

from mobile_osf.controllers import time_windows
from mobile_osf.controllers.checks import Config, rng

FloatArray = NDArray[np.float64]

BASE_DOF = 3
"""Base joints [x m, y m, theta rad]: world X, world Y and yaw about world Z."""

PLANAR_JOINTS = ("x", "y", "theta")
"""The joints a base may have, by name: world X and Y translation, yaw about world Z. A
base has some of them, in this order (the XR4000 and the Ridgeback all three, a linear
rail only x)."""


def base_axes(joints: tuple[str, ...]) -> tuple[tuple[int, ...], int | None]:
    """(indices of the translational joints, index of the yaw joint or None) of a base's
    ``joints``: a non-empty subsequence of PLANAR_JOINTS."""
    joints = tuple(joints)
    if (
        not joints
        or any(j not in PLANAR_JOINTS for j in joints)
        or list(joints) != sorted(joints, key=PLANAR_JOINTS.index)
    ):
        raise ValueError(
            f"a base's joints must be some of {', '.join(PLANAR_JOINTS)}, in that order; got "
            f"{', '.join(joints) or 'none'}"
        )
    translation = tuple(i for i, j in enumerate(joints) if j != "theta")
    yaw = joints.index("theta") if "theta" in joints else None
    return translation, yaw


_CAP_RTOL = 1e-12
"""A value within this relative margin of a cap is at the cap, not over it (rounding)."""


@dataclass(kw_only=True)
class BaseServoConfig(Config, prefix="base_servo"):
    """Settings of :class:`BaseVelocityServo` (caps from SPEC section 1). Each field's
    range is declared beside it (:func:`mobile_osf.controllers.checks.rng`);
    ``validate(prefix)`` checks them."""

    # Update period of the servo, s, in (0, 1] (200 Hz in the paper).
    period_s: float = rng(0.005, low=0, low_open=True, high=1, unit="s")
    # Cap on the translational speed |(xdot, ydot)|, m/s, in (0, 10] (the XR4000's driver
    # caps it at 1.5).
    max_speed_mps: float = rng(1.5, low=0, low_open=True, high=10, unit="m/s")
    # Cap on the translational acceleration |d(xdot, ydot)/dt|, m/s^2, in (0, 100].
    max_accel_mps2: float = rng(1.5, low=0, low_open=True, high=100, unit="m/s^2")
    # Cap on the yaw rate |thetadot|, rad/s, in (0, 10]. An assumption: neither the paper
    # nor the XR4000's public data give one.
    max_yaw_rate_radps: float = rng(1.0, low=0, low_open=True, high=10, unit="rad/s")
    # Cap on the yaw acceleration |d(thetadot)/dt|, rad/s^2, in (0, 100].
    max_yaw_accel_radps2: float = rng(5.0, low=0, low_open=True, high=100, unit="rad/s^2")


def cap_norm(vector: FloatArray, limit: float) -> tuple[FloatArray, bool]:
    """Scales ``vector`` down to Euclidean norm ``limit`` if longer; returns (vector, capped)."""
    norm = float(np.linalg.norm(vector))
    if norm > limit * (1.0 + _CAP_RTOL):
        return vector * (limit / norm), True
    return vector, False


def cap_abs(value: float, limit: float) -> tuple[float, bool]:
    """Clamps a scalar to [-limit, limit]; returns (value, capped)."""
    if abs(value) > limit * (1.0 + _CAP_RTOL):
        return math.copysign(limit, value), True
    return value, False


def servo_step(
    q_ref: FloatArray,
    v_ref: FloatArray,
    command: FloatArray,
    config: BaseServoConfig,
    axes: tuple[tuple[int, ...], int | None] = ((0, 1), 2),
) -> tuple[FloatArray, FloatArray, bool]:
    """One servo tick: returns (q_ref_next, v_ref_next, saturated). ``axes``: the base's
    translational joints and its yaw joint (:func:`base_axes`; default x, y, theta).

    A command with any non-finite entry is replaced by zero (the base brakes at the
    acceleration caps) and counts as saturated. The command is capped in speed (translation
    as a 2-vector norm, yaw as a scalar), then the step from ``v_ref`` towards it is capped
    at the acceleration limits times the period; both caps keep a capped translation's
    direction. ``q_ref`` advances by the velocity held over the period that just ended, so
    it is the exact integral of the emitted velocity reference.
    """
    h = config.period_s
    translation, yaw = axes
    command = np.asarray(command, dtype=np.float64)
    finite = bool(np.all(np.isfinite(command)))
    if not finite:
        command = np.zeros(len(v_ref))
    trans = list(translation)
    target_xy, speed_capped = cap_norm(command[trans], config.max_speed_mps)
    step_xy, accel_capped = cap_norm(target_xy - v_ref[trans], config.max_accel_mps2 * h)
    v_next = np.array(v_ref, dtype=np.float64)
    for k, i in enumerate(trans):
        v_next[i] = v_ref[i] + step_xy[k]
    yaw_rate_capped = yaw_accel_capped = False
    if yaw is not None:
        target_yaw, yaw_rate_capped = cap_abs(float(command[yaw]), config.max_yaw_rate_radps)
        step_yaw, yaw_accel_capped = cap_abs(
            target_yaw - v_ref[yaw], config.max_yaw_accel_radps2 * h
        )
        v_next[yaw] = v_ref[yaw] + step_yaw
    q_next = q_ref + h * v_ref
    saturated = not finite or speed_capped or yaw_rate_capped or accel_capped or yaw_accel_capped
    return q_next, v_next, saturated


class BaseVelocityServo(LeafSystem):
    """Zero-order hold with caps between a base velocity command and the base PD actuators.

    .. pydrake_system::

        name: BaseVelocityServo
        input_ports:
        - velocity_command
        output_ports:
        - desired_state
        - saturated

    ``velocity_command`` (3): [xdot m/s, ydot m/s, thetadot rad/s] of the base joints, that
    is world X and Y velocity and yaw rate. Every ``period_s`` (offset 0) the servo applies
    :func:`servo_step` and holds the result until the next tick:

    - ``desired_state`` (6): [q_ref (3); v_ref (3)] for
      ``plant.get_desired_state_input_port(base)``. With p = 0 gains only v_ref acts; q_ref
      integrates v_ref (from 0 or :meth:`set_initial_base_position`) for users with p > 0.
    - ``saturated`` (1): 1.0 when the last tick capped the command (speed, yaw rate,
      acceleration, or a non-finite command), else 0.0.

    Both outputs are discrete state (no direct feedthrough) and start at zero.

    ``stall_windows_s``: windows ``(start, end)`` of simulated time (an injected
    ``base_stall``, :mod:`mobile_osf.diagrams.faults`) in which the speed caps are 0: the
    ticks inside them step towards zero velocity at the acceleration caps, and count as
    saturated while the command is not zero.
    """

    def __init__(
        self,
        config: BaseServoConfig,
        *,
        stall_windows_s: tuple[tuple[float, float], ...] = (),
        joints: tuple[str, ...] = PLANAR_JOINTS,
    ) -> None:
        super().__init__()
        self._config = config.validate()
        self._stalls = time_windows.windows(stall_windows_s, "stall_windows_s")
        # A base with fewer joints (a rail: x alone): the sizes below are its own.
        self._axes = base_axes(joints)
        self._dof = nb = len(joints)
        self._command_port = self.DeclareVectorInputPort(name="velocity_command", size=nb)
        self._desired_state = self.DeclareDiscreteState(2 * nb)
        self._saturated_state = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=config.period_s, offset_sec=0.0, update=self._update
        )
        self._desired_state_port = self.DeclareStateOutputPort(
            name="desired_state", state_index=self._desired_state
        )
        self._saturated_port = self.DeclareStateOutputPort(
            name="saturated", state_index=self._saturated_state
        )

    def set_initial_base_position(self, context: Context, q: ArrayLike) -> None:
        """Sets q_ref (3: x m, y m, theta rad; the base's joints) in this servo's
        ``context``, keeping v_ref."""
        q = np.asarray(q, dtype=np.float64)
        nb = self._dof
        if q.shape != (nb,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be {nb} finite numbers, got {q!r}")
        state = context.get_mutable_discrete_state(self._desired_state)
        state.SetFromVector(np.concatenate((q, state.get_value()[nb:])))

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        x = context.get_discrete_state(self._desired_state).get_value()
        command = self._command_port.Eval(context)
        stalled = bool(self._stalls) and time_windows.active(context.get_time(), self._stalls) >= 0
        if stalled:  # speed caps of 0: the target is standstill
            capped = bool(np.any(command != 0.0))
            command = np.zeros(self._dof)
        nb = self._dof
        q_next, v_next, saturated = servo_step(x[:nb], x[nb:], command, self._config, self._axes)
        saturated = saturated or (stalled and capped)
        discrete_state.set_value(self._desired_state, np.concatenate((q_next, v_next)))
        discrete_state.set_value(self._saturated_state, [1.0 if saturated else 0.0])
