"""Task and posture reference sources: functions of time, with exact derivatives.

Both systems have no state and compute their output from the context's time only, so a
reference is evaluated when (and only when) a consumer's tick asks for it, once per time
step however many systems read it; a reference that does not change with time (no motion,
one setpoint; every posture mode but the ellipses) is computed once per context. The ports
compute on Python floats (``_vector``), bit-identical to the documented numpy ``value``
and ~5x cheaper. Every motion starts smoothly: amplitudes (task) and phase speed (posture
ellipse) ramp in with the C2 quintic smoothstep ``s(x) = 10 x^3 - 15 x^4 + 6 x^5``, so
position, velocity and acceleration are continuous and the feed-forward has no step.
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.math import RollPitchYaw
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from mobile_osf.controllers import time_windows
from mobile_osf.controllers.checks import Config, rng
from mobile_osf.controllers.layouts import (
    NUM_JOINTS,
    TaskReference,
    TaskReferenceValue,
    posture_layout,
)
from mobile_osf.controllers.path_trajectory import PathSample, PathTrajectory

# Index of the first arm joint (PUMA joint 1, the paper's "joint 4") in q.
_FIRST_ARM_JOINT = 3


@dataclass(frozen=True)
class PostureJoints:
    """Where the posture's joints sit in q: the base's x, y and theta (None for one the
    base lacks: a rail has x alone), first in q, the arm after it (q[first_arm:num_joints])
    and, among the arm's, the joint the facing potential turns (the arm's first). The
    default is the PUMA on the XR4000's: x, y, theta at 0, 1, 2, the arm from 3."""

    num_joints: int = NUM_JOINTS
    facing: int = _FIRST_ARM_JOINT
    x: int | None = 0
    y: int | None = 1
    theta: int | None = 2
    first_arm: int = _FIRST_ARM_JOINT

    def __post_init__(self) -> None:
        if not self.first_arm <= self.facing < self.num_joints:
            raise ValueError(
                f"the facing joint must be an arm joint, q[{self.first_arm}:"
                f"{self.num_joints}], got q[{self.facing}]"
            )

    @staticmethod
    def of(base_joints: tuple[str, ...], arm_joints: tuple[str, ...], facing: str):
        """The roles of a robot whose q is [base_joints (some of x, y, theta), arm_joints]."""
        base = tuple(base_joints)
        arm = tuple(arm_joints)
        return PostureJoints(
            num_joints=len(base) + len(arm),
            facing=len(base) + arm.index(facing),
            x=base.index("x") if "x" in base else None,
            y=base.index("y") if "y" in base else None,
            theta=base.index("theta") if "theta" in base else None,
            first_arm=len(base),
        )

    @property
    def planar(self) -> bool:
        """True for a base with all of x, y, theta."""
        return None not in (self.x, self.y, self.theta)


_WRENCH_AXES = 6


def smoothstep(x: float) -> tuple[float, float, float]:
    """``(s, ds/dx, d2s/dx2)`` of the quintic smoothstep, clamped to 0 below 0, 1 above 1."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    x2 = x * x
    return (
        x2 * x * (10.0 + x * (-15.0 + 6.0 * x)),
        30.0 * x2 * (1.0 - x) ** 2,
        60.0 * x * (1.0 - x) * (1.0 - 2.0 * x),
    )


def force_setpoint(config: "TaskConfig", tau: float) -> float:
    """The square wave's setpoint ``tau`` s after ``start_s``: force_high_N before the start
    and in even half-cycles, force_low_N in odd ones, each switch spread over
    ``force_switch_ramp_s`` by the quintic smoothstep (a step when 0)."""
    high, low, period = config.force_high_N, config.force_low_N, config.force_switch_period_s
    if tau < 0.0:
        return high
    n = math.floor(tau / period)
    level, previous = (high, low) if n % 2 == 0 else (low, high)
    ramp = config.force_switch_ramp_s
    if n == 0 or ramp == 0.0:
        return level
    x = (tau - n * period) / ramp
    if x >= 1.0:
        return level
    return previous + (level - previous) * smoothstep(x)[0]


def _rz(cos_psi: float, sin_psi: float) -> np.ndarray:
    """The rotation by psi about z, from its cosine and sine."""
    return np.array([[cos_psi, -sin_psi, 0.0], [sin_psi, cos_psi, 0.0], [0.0, 0.0, 1.0]])


def _ramp(tau: float, ramp_s: float) -> tuple[float, float, float]:
    """The smoothstep over ``ramp_s`` seconds and its time derivatives; a step if 0."""
    if ramp_s == 0.0:
        return (1.0, 0.0, 0.0) if tau >= 0.0 else (0.0, 0.0, 0.0)
    s, ds, dds = smoothstep(tau / ramp_s)
    return s, ds / ramp_s, dds / (ramp_s * ramp_s)


# Bounds shared by the fields below. Positions are m in the lab (the base's floor is a few
# metres across), angles rad; an angle beyond +-10 rad is almost surely degrees.
_POSITION_M = {"low": -100.0, "high": 100.0, "unit": "m"}
_PERIOD_S = {"low": 0.0, "low_open": True, "high": 1e4, "unit": "s"}
_PHASE_RAD = {"low": -100.0, "high": 100.0, "unit": "rad"}
# A time into a run, s: at most a day of simulated time (the longest soak is minutes).
_TIME_S = {"low": 0.0, "high": 86400.0, "unit": "s"}
_RAMP_S = {"low": 0.0, "high": 3600.0, "unit": "s"}


# ---------------------------------------------------------------------------------------
# Task reference.


@dataclass(kw_only=True)
class TaskConfig(Config, prefix="task"):
    """The operational-space task: a nominal tool pose, sinusoidal motion about it, and a
    square-wave force setpoint on one task-frame axis.

    Desired position ``p_WD(t) = p0_W + s(t) (a1 sin(2 pi tau / T1 + phi1) + a2 sin(2 pi
    tau / T2 + phi2))`` with ``tau = t - start_s`` and ``s`` the ramp; desired orientation
    ``R_WD(t) = R0 Rz(s(t) yaw_amplitude_rad sin(2 pi tau / yaw_period_s))`` (about the
    nominal tool Z axis). Before ``start_s`` the pose is the nominal one, at rest. Each
    field's range is declared beside it; ``validate(prefix)`` checks them and the rules
    between fields (:meth:`_cross_checks`).
    """

    # Nominal (start) tool_tip position in world, m, 3 values in [-100, 100].
    p0_W: list[float] = rng([0.0, 0.0, 0.9], size=3, **_POSITION_M)
    # Nominal tool_tip orientation in world, rad, Drake RollPitchYaw [roll, pitch, yaw],
    # each in [-10, 10] rad; the default points tool +Z (out of the pad) along world -Z.
    rpy0_W: list[float] = rng([math.pi, 0.0, 0.0], size=3, low=-10.0, high=10.0, unit="rad")
    # 1 motion-controlled / 0 force-controlled for [rx, ry, rz, x, y, z] of the task frame.
    motion_mask_F: list[float] = rng([1.0] * 6, size=6, choices=(0, 1))
    # False: the task frame F is the world frame; True: F is the tool frame.
    task_frame_is_tool: bool = False
    # 1 where a world component of the desired position is tracked, 0 where ignored.
    position_mask_W: list[float] = rng([1.0] * 3, size=3, choices=(0, 1))
    # Amplitude of the first sinusoid along world X, Y, Z, m, 3 values in [-100, 100].
    sine_amplitude_W: list[float] = rng([0.0] * 3, size=3, **_POSITION_M)
    # Period of the first sinusoid, s, in (0, 1e4].
    sine_period_s: float = rng(4.0, **_PERIOD_S)
    # Phase of the first sinusoid at start_s, rad, in [-100, 100].
    sine_phase_rad: float = rng(0.0, **_PHASE_RAD)
    # Amplitude of the second sinusoid (e.g. a Lissajous sweep in Y), m, 3 values in
    # [-100, 100].
    sine2_amplitude_W: list[float] = rng([0.0] * 3, size=3, **_POSITION_M)
    # Period of the second sinusoid, s, in (0, 1e4].
    sine2_period_s: float = rng(4.0, **_PERIOD_S)
    # Phase of the second sinusoid at start_s, rad, in [-100, 100].
    sine2_phase_rad: float = rng(0.0, **_PHASE_RAD)
    # Amplitude of a sinusoidal rotation about the nominal tool Z axis, rad, in [-10, 10].
    yaw_amplitude_rad: float = rng(0.0, low=-10.0, high=10.0, unit="rad")
    # Period of that rotation, s, in (0, 1e4].
    yaw_period_s: float = rng(4.0, **_PERIOD_S)
    # Axis of the force setpoint: index 0..5 into [mx, my, mz, fx, fy, fz] of F.
    wrench_axis_F: int = rng(5, low=0, high=5)
    # Setpoint on that axis in the first half-cycle, N (N m for a moment axis), in
    # [-1e3, 1e3] (past the PUMA's strength).
    force_high_N: float = rng(0.0, low=-1e3, high=1e3, unit="N or N m")
    # Setpoint in the second half-cycle, N or N m, in [-1e3, 1e3]; equal to force_high_N:
    # constant; both 0: no force. A non-zero setpoint needs motion_mask_F[wrench_axis_F] = 0.
    force_low_N: float = rng(0.0, low=-1e3, high=1e3, unit="N or N m")
    # Time between switches of the square wave, s, in (0, 1e4] (the paper: 2).
    force_switch_period_s: float = rng(2.0, **_PERIOD_S)
    # Each switch moves the setpoint over this time (quintic smoothstep), s, in
    # [0, force_switch_period_s) (0: a step, the paper's). A step excites the contact's
    # lightly damped mode; a ramp over one ringing period (~40 ms on the table) does not.
    force_switch_ramp_s: float = rng(0.0, low=0.0, high=1e4, unit="s")
    # Time the motion and the square wave start, s, in [0, 86400]; the high setpoint holds
    # before.
    start_s: float = rng(0.0, **_TIME_S)
    # Duration of the smooth start of the motion amplitudes, s, in [0, 3600] (0: a step).
    ramp_s: float = rng(1.0, **_RAMP_S)

    def _cross_checks(self) -> None:
        """The rules between fields (each field already in its range)."""
        if not self.task_frame_is_tool:
            for axis, name in enumerate("xyz"):
                if self.position_mask_W[axis] < 0.5 and self.motion_mask_F[3 + axis] > 0.5:
                    # The motion PD masks this axis's position and velocity errors: a
                    # motion-controlled axis left with no feedback at all would drift.
                    raise ValueError(
                        f"position_mask_W[{axis}] must be 1 where motion_mask_F[{3 + axis}] "
                        f"(world {name}) is motion-controlled in a world-frame task"
                    )
        if not self.force_switch_ramp_s < self.force_switch_period_s:
            raise ValueError(
                f"force_switch_ramp_s must be in [0, force_switch_period_s = "
                f"{self.force_switch_period_s}) s, got {self.force_switch_ramp_s!r}"
            )
        axis = self.wrench_axis_F
        if (self.force_high_N != 0.0 or self.force_low_N != 0.0) and self.motion_mask_F[axis] != 0:
            raise ValueError(
                f"motion_mask_F[{axis}] must be 0 (force-controlled) when wrench_axis_F = "
                f"{axis} has a non-zero setpoint, got {self.motion_mask_F!r}"
            )


class TaskReferenceSource(LeafSystem):
    """The task reference of a :class:`TaskConfig` as a function of time.

    .. pydrake_system::

        name: TaskReferenceSource
        output_ports:
        - task_reference

    ``task_reference`` (40) is a ``layouts.TaskReference``: desired tool_tip pose in world
    (m, row-major rotation), spatial velocity ``[w; v]`` (rad/s, m/s) and acceleration in
    world, exact derivatives of the pose; masks and task frame from the config; desired
    wrench in the task frame (N m, N). No state: the output depends on time only (on
    nothing when :attr:`is_constant`), and equals ``value(t).pack()`` bit for bit.

    ``setpoint_windows``: ``(start, end, value)`` in simulated time (an injected
    ``force_setpoint``, :mod:`mobile_osf.diagrams.faults`): inside the window the setpoint
    on ``wrench_axis_F`` is ``value`` instead of the square wave's (a planned lift-off with
    a value of the opposite sign, or a setpoint the arm cannot reach).

    ``path``: a planned path (:mod:`mobile_osf.controllers.path_trajectory`) the desired
    x-y follows instead of ``p0_W``'s, the sinusoids riding on it; its yaw turns the
    orientation about world Z (the base's heading turns the same way; the nominal tool Z
    must then be along world +-Z, so it is ``R0 Rz(+-yaw)``, the yaw sinusoid added) and
    its setpoint (a planned lift-off's negative one) replaces the square wave's.
    """

    def __init__(
        self,
        config: TaskConfig,
        *,
        setpoint_windows: tuple[tuple[float, float, float], ...] = (),
        path: PathTrajectory | None = None,
    ) -> None:
        super().__init__()
        self._config = config.validate()
        self._path = path
        # The path's yaw is about world Z: about the nominal tool Z with the sign of its
        # world-z component (tool Z down, the default: the opposite sense).
        z0_z = RollPitchYaw(np.array(config.rpy0_W, float)).ToRotationMatrix().matrix()[2, 2]
        if path is not None and abs(abs(z0_z) - 1.0) > 1e-9:
            raise ValueError(
                "task.rpy0_W must point tool Z along world +-Z to follow a path (its yaw is "
                f"about world Z), got tool Z's world z component {z0_z!r}"
            )
        self._path_yaw_sign = 1.0 if z0_z > 0 else -1.0
        c = config
        values = [float(v) for _, _, v in setpoint_windows]
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"setpoint_windows values must be finite, got {values!r}")
        order = sorted(range(len(values)), key=lambda i: tuple(setpoint_windows[i][:2]))
        self._setpoint_spans = time_windows.windows(
            [w[:2] for w in setpoint_windows], "setpoint_windows"
        )
        self._setpoint_values = tuple(values[i] for i in order)
        self._p0_W = np.array(c.p0_W, dtype=float)
        self._R0 = RollPitchYaw(np.array(c.rpy0_W, dtype=float)).ToRotationMatrix().matrix()
        self._z0_W = self._R0[:, 2].copy()
        self._sines = [
            (
                np.array(c.sine_amplitude_W, float),
                2.0 * math.pi / c.sine_period_s,
                c.sine_phase_rad,
            ),
            (
                np.array(c.sine2_amplitude_W, float),
                2.0 * math.pi / c.sine2_period_s,
                c.sine2_phase_rad,
            ),
        ]
        self._yaw_omega = 2.0 * math.pi / c.yaw_period_s
        # Shared by every value() result, so read-only.
        self._position_mask_W = np.array(c.position_mask_W, dtype=float)
        self._motion_mask_F = np.array(c.motion_mask_F, dtype=float)
        self._position_mask_W.flags.writeable = False
        self._motion_mask_F.flags.writeable = False
        # The port's hot path, _vector: value(t).pack() in Python floats, operation for
        # operation (bit-identical; tests/test_references.py checks it), with the parts
        # that do not change precomputed. With the yaw off, R_WD is R0 Rz(0) throughout.
        self._p0_l = self._p0_W.tolist()
        self._z0_l = self._z0_W.tolist()
        self._sines_l = [(a.tolist(), float(w), float(phi)) for a, w, phi in self._sines]
        self._R_still_l = (self._R0 @ _rz(math.cos(0.0), math.sin(0.0))).reshape(9).tolist()
        tail = [*c.position_mask_W, *([0.0] * _WRENCH_AXES), *c.motion_mask_F]
        tail.append(1.0 if c.task_frame_is_tool else 0.0)
        tail = [float(x) for x in tail]
        self._tail_high, self._tail_low = list(tail), list(tail)
        self._tail_high[3 + c.wrench_axis_F] = float(c.force_high_N)
        self._tail_low[3 + c.wrench_axis_F] = float(c.force_low_N)
        # Nothing moves and the setpoint never switches: the output is a constant, computed
        # once per context instead of at every time step.
        self._constant = (
            not any(c.sine_amplitude_W)
            and not any(c.sine2_amplitude_W)
            and c.yaw_amplitude_rad == 0.0
            and c.force_high_N == c.force_low_N
            and not self._setpoint_spans
            and path is None
        )
        self._task_reference_port = self.DeclareVectorOutputPort(
            name="task_reference",
            size=TaskReference.size(),
            calc=self._calc_task_reference,
            prerequisites_of_calc={self.nothing_ticket() if self._constant else self.time_ticket()},
        )

    @property
    def config(self) -> TaskConfig:
        """The configuration this source was built with."""
        return self._config

    def value(self, t: float) -> TaskReferenceValue:
        """The reference at time ``t``, s."""
        c = self._config
        tau = t - c.start_s
        s, ds, dds = _ramp(tau, c.ramp_s)
        p_WD = self._p0_W.copy()
        v_WD = np.zeros(3)
        a_WD = np.zeros(3)
        if tau > 0.0:
            for amplitude, omega, phase in self._sines:
                angle = omega * tau + phase
                f = amplitude * math.sin(angle)
                df = amplitude * (omega * math.cos(angle))
                ddf = -(omega * omega) * f
                # Product rule on s(t) f(t): the ramp's own derivatives enter too.
                p_WD += s * f
                v_WD += ds * f + s * df
                a_WD += dds * f + 2.0 * ds * df + s * ddf
        psi = dpsi = ddpsi = 0.0
        if tau > 0.0 and c.yaw_amplitude_rad != 0.0:
            psi, dpsi, ddpsi = self._yaw(tau, s, ds, dds)
        sample = None
        if self._path is not None:
            sample = self._path.sample(t)
            psi, dpsi, ddpsi = self._add_path(sample, p_WD, v_WD, a_WD, psi, dpsi, ddpsi)
        Rz = _rz(math.cos(psi), math.sin(psi))
        # The rotation axis (nominal tool Z) is fixed in world, so w = z0 dpsi exactly.
        V_WD = np.concatenate([self._z0_W * dpsi, v_WD])
        A_WD = np.concatenate([self._z0_W * ddpsi, a_WD])

        wrench_d_F = np.zeros(_WRENCH_AXES)
        wrench_d_F[c.wrench_axis_F] = self._setpoint(t, tau, sample)
        return TaskReferenceValue(
            p_WD=p_WD,
            R_WD=self._R0 @ Rz,
            V_WD=V_WD,
            A_WD=A_WD,
            position_mask_W=self._position_mask_W,
            wrench_d_F=wrench_d_F,
            motion_mask_F=self._motion_mask_F,
            task_frame_is_tool=c.task_frame_is_tool,
        )

    def _add_path(
        self, sample: PathSample, p, v, a, psi: float, dpsi: float, ddpsi: float
    ) -> tuple[float, float, float]:
        """Adds the path's pad offset from p0 and its derivatives to x, y of ``p``, ``v``,
        ``a`` (in place: arrays or lists) and returns the yaw (psi, dpsi, ddpsi) with the
        path's heading added: the numpy and the float paths' one copy."""
        for i in range(2):
            p[i] += sample.pad[i] - self._p0_l[i]
            v[i] += sample.pad_v[i]
            a[i] += sample.pad_a[i]
        sign = self._path_yaw_sign
        return psi + sign * sample.yaw[0], dpsi + sign * sample.yaw[1], ddpsi + sign * sample.yaw[2]

    def _yaw(self, tau: float, s: float, ds: float, dds: float) -> tuple[float, float, float]:
        """(psi, dpsi/dt, d2psi/dt2) of the yaw sinusoid ``tau`` after start, times the ramp
        ``s`` (with its derivatives ``ds``, ``dds``: the product rule)."""
        c = self._config
        angle = self._yaw_omega * tau
        g = c.yaw_amplitude_rad * math.sin(angle)
        dg = c.yaw_amplitude_rad * self._yaw_omega * math.cos(angle)
        ddg = -(self._yaw_omega**2) * g
        return s * g, ds * g + s * dg, dds * g + 2.0 * ds * dg + s * ddg

    def _setpoint(self, t: float, tau: float, sample: PathSample | None = None) -> float:
        """The force setpoint at time ``t`` (``tau`` after start_s): an injected window's
        value, else the path's (``sample``, the path at ``t``), else the square wave's."""
        if self._setpoint_spans:
            i = time_windows.active(t, self._setpoint_spans)
            if i >= 0:
                return self._setpoint_values[i]
        if sample is not None:
            return sample.force_N
        return force_setpoint(self._config, tau)

    @property
    def is_constant(self) -> bool:
        """True when the reference does not change with time (no motion, one setpoint):
        its port is then computed once per context."""
        return self._constant

    def _vector(self, t: float) -> np.ndarray:
        """``value(t).pack()``, computed on Python floats in the same operations and order
        (so bit-identical), ~5x faster."""
        c = self._config
        tau = t - c.start_s
        s, ds, dds = _ramp(tau, c.ramp_s)
        p = list(self._p0_l)
        v = [0.0, 0.0, 0.0]
        a = [0.0, 0.0, 0.0]
        if tau > 0.0:
            two_ds = 2.0 * ds
            for amplitude, omega, phase in self._sines_l:
                angle = omega * tau + phase
                sin_angle = math.sin(angle)
                omega_cos = omega * math.cos(angle)
                minus_omega2 = -(omega * omega)
                for i in range(3):
                    f = amplitude[i] * sin_angle
                    df = amplitude[i] * omega_cos
                    ddf = minus_omega2 * f
                    p[i] += s * f
                    v[i] += ds * f + s * df
                    a[i] += dds * f + two_ds * df + s * ddf
        psi = dpsi = ddpsi = 0.0
        R = self._R_still_l
        yawing = tau > 0.0 and c.yaw_amplitude_rad != 0.0
        if yawing:
            psi, dpsi, ddpsi = self._yaw(tau, s, ds, dds)
        sample = None
        if self._path is not None:
            sample = self._path.sample(t)
            psi, dpsi, ddpsi = self._add_path(sample, p, v, a, psi, dpsi, ddpsi)
            yawing = True
        if yawing:
            R = (self._R0 @ _rz(math.cos(psi), math.sin(psi))).reshape(9).tolist()
        z0, z1, z2 = self._z0_l
        tail = self._tail_high
        if c.force_high_N != c.force_low_N or self._setpoint_spans or sample is not None:
            tail = list(tail)
            tail[3 + c.wrench_axis_F] = self._setpoint(t, tau, sample)
        return np.array(
            [
                *p,
                *R,
                z0 * dpsi, z1 * dpsi, z2 * dpsi, *v,
                z0 * ddpsi, z1 * ddpsi, z2 * ddpsi, *a,
                *tail,
            ]
        )  # fmt: skip

    def _calc_task_reference(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._vector(context.get_time()))


# ---------------------------------------------------------------------------------------
# Posture reference.

POSTURE_MODES = ("none", "hold", "ellipse", "facing", "ellipse_facing", "path_facing")


_WEIGHT = {"low": 0.0, "high": 1e3, "unit": "1/s"}


@dataclass(kw_only=True)
class PostureConfig(Config, prefix="posture"):
    """The null-space posture ``V = 1/2 sum k_i (q_i - q_d_i)^2`` and its trajectory.

    Weights ``k`` by mode, in the PUMA on the XR4000's joint order ``[x, y, theta,
    q1..q6]`` (another robot's by :class:`PostureJoints`: its base's x, y, theta where it
    has them, its facing joint by name; ``q[3]`` below is the facing joint):

    - ``none``: all zero (no posture).
    - ``hold``: ``[k_base, k_base, k_theta, k_arm x 6]`` about the fixed ``q_d``.
    - ``ellipse``: as ``hold``, with ``q_d[0:2]`` moving along an ellipse that starts at
      ``q_d[0:2]`` (SPEC section 4: 40 cm along X, 14 cm along Y).
    - ``facing``: ``k_facing`` on ``q[3]`` (PUMA joint 1), ``k_arm`` on ``q[4:9]`` and
      ``k_anchor`` on the base's x, y: the base turns and drives to keep facing the tool.
      The paper's eq. 9, ``V = k_d (q4 - 0)^2``, is ``k_facing = 2 k_d`` with
      ``q_d[3] = 0`` and ``k_anchor = 0`` (the base free).
    - ``ellipse_facing``: both: ``k_base`` on x, y along the ellipse (a back-and-forth line
      with ``ellipse_minor_m = 0``) and ``k_facing`` on ``q[3]``, the base's yaw left to the
      facing term. It carries the arm along a long surface while the base faces the tool.
    - ``path_facing``: as ``ellipse_facing`` with ``q_d[0:2]`` (and its feed-forward) on a
      planned base path (the scenario's ``path`` section: beside each stroke of a coverage
      path, around the part between its halves) instead of the ellipse, and ``k_theta`` on
      the base's heading towards ``q_d[2]`` plus the path's base heading (the tool's yaw
      plus the base's turn about the pad: the base turns with the tool around the part's
      end and faces the pad where it stands turned from beside the stroke; facing alone,
      through the null space, lags it by over a radian at 0.15 m/s and winds the wrist to
      its limits).

    Each field's range is declared beside it; ``validate(prefix)`` checks them.
    """

    # One of "none", "hold", "ellipse", "facing", "ellipse_facing", "path_facing" (this
    # needs path.enabled).
    mode: str = rng("none", choices=POSTURE_MODES)
    # Posture target, one value per joint of the robot (the PUMA's [x m, y m, theta rad,
    # q1..q6 rad]: 9), each in [-100, 100]; in ellipse mode q_d on the base's x, y is the
    # ellipse's start point. Set from q0 unless posture_from_q0 is false.
    q_d: list[float] = rng([0.0] * NUM_JOINTS, max_size=64, low=-100.0, high=100.0, unit="m or rad")
    # Weight on base x and y (hold, ellipse), 1/s, in [0, 1e3] (a weight past the 200 Hz
    # velocity loop's rate only makes it ring).
    k_base: float = rng(2.0, **_WEIGHT)
    # Weight on base theta (hold, ellipse, path_facing), 1/s, in [0, 1e3].
    k_theta: float = rng(0.0, **_WEIGHT)
    # Weight on q[3] (facing), 1/s, in [0, 1e3].
    k_facing: float = rng(1.0, **_WEIGHT)
    # Weight on base x and y about q_d in facing mode, 1/s, in [0, 1e3] (0: the base free,
    # as in the paper). Facing fixes only one of the null space's three directions; with
    # nothing on the other two the base wanders (polish_moving, k_anchor 0: 11 cm in 75 s,
    # until joint 5 reaches its stop). A weak anchor, well below the stroke's frequencies,
    # holds it: the heavy base takes almost all of a base-joint term through N, unlike an
    # arm-joint one.
    k_anchor: float = rng(0.0, **_WEIGHT)
    # Weight on the arm joints not named above, 1/s, in [0, 1e3].
    k_arm: float = rng(0.0, **_WEIGHT)
    # Full length of the ellipse's axis along world X, m, in [0, 100].
    ellipse_major_m: float = rng(0.40, low=0.0, high=100.0, unit="m")
    # Full length of the ellipse's axis along world Y, m, in [0, 100].
    ellipse_minor_m: float = rng(0.14, low=0.0, high=100.0, unit="m")
    # Time for one ellipse once up to speed, s, in (0, 1e5].
    ellipse_period_s: float = rng(30.0, low=0.0, low_open=True, high=1e5, unit="s")
    # Time the ellipse starts, s, in [0, 86400]; q_d holds before.
    ellipse_start_s: float = rng(0.0, **_TIME_S)
    # Duration of the phase speed's smooth ramp from 0 to 2 pi / ellipse_period_s, s, in
    # [0, 3600].
    ramp_s: float = rng(2.0, **_RAMP_S)
    # Parametric angle of the start point on the ellipse, rad, in [-100, 100]: 0 is the +X
    # end of the major axis, pi/2 (default) the +Y end of the minor axis. The phase
    # increases, so from pi/2 the base first moves along -X.
    ellipse_start_angle_rad: float = rng(math.pi / 2, **_PHASE_RAD)


def posture_weights(config: PostureConfig, joints: PostureJoints | None = None) -> np.ndarray:
    """The weights ``k`` (one per joint, 1/s) of ``config.mode``; see :class:`PostureConfig`.
    ``joints``: where the robot's base, arm and facing joint are (default the PUMA's)."""
    joints = joints if joints is not None else PostureJoints()
    k = np.zeros(joints.num_joints)
    xy = [i for i in (joints.x, joints.y) if i is not None]
    theta = [joints.theta] if joints.theta is not None else []
    arm = slice(joints.first_arm, None)
    if config.mode in ("hold", "ellipse"):
        k[xy] = config.k_base
        k[theta] = config.k_theta
        k[arm] = config.k_arm
    elif config.mode == "facing":
        k[xy] = config.k_anchor
        k[arm] = config.k_arm
        k[joints.facing] = config.k_facing
    elif config.mode == "ellipse_facing":
        k[xy] = config.k_base
        k[arm] = config.k_arm
        k[joints.facing] = config.k_facing
    elif config.mode == "path_facing":
        k[xy] = config.k_base
        k[theta] = config.k_theta
        k[arm] = config.k_arm
        k[joints.facing] = config.k_facing
    return k


def ellipse_phase(config: PostureConfig, t: float) -> tuple[float, float, float]:
    """``(phi, dphi/dt, d2phi/dt2)`` of the ellipse: the phase speed ramps in, and the
    phase is its exact integral (the smoothstep's integral is ``2.5 x^4 - 3 x^5 + x^6``)."""
    tau = t - config.ellipse_start_s
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    omega = 2.0 * math.pi / config.ellipse_period_s
    ramp = config.ramp_s
    if tau >= ramp:
        return omega * (tau - 0.5 * ramp), omega, 0.0
    x = tau / ramp
    x4 = x**4
    integral = x4 * (2.5 + x * (-3.0 + x))
    s, ds, _ = smoothstep(x)
    return omega * ramp * integral, omega * s, omega * ds / ramp


def ellipse_base_xy(
    config: PostureConfig, t: float, start_xy: tuple[float, float] | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position (m), velocity (m/s) and acceleration (m/s^2) of the base's ellipse target
    at time ``t``, s, in world X, Y. The ellipse passes through ``start_xy`` (default
    ``q_d[0:2]``, the planar base's x, y) at phase 0."""
    x0, y0 = (config.q_d[0], config.q_d[1]) if start_xy is None else start_xy
    a = 0.5 * config.ellipse_major_m
    b = 0.5 * config.ellipse_minor_m
    phi0 = config.ellipse_start_angle_rad
    phi, dphi, ddphi = ellipse_phase(config, t)
    angle = phi0 + phi
    cos_a, sin_a = math.cos(angle), math.sin(angle)
    # Centre placed so that the start angle lands on q_d[0:2].
    x = x0 + a * (cos_a - math.cos(phi0))
    y = y0 + b * (sin_a - math.sin(phi0))
    vx, vy = -a * sin_a * dphi, b * cos_a * dphi
    ax = -a * (cos_a * dphi * dphi + sin_a * ddphi)
    ay = b * (-sin_a * dphi * dphi + cos_a * ddphi)
    return np.array([x, y]), np.array([vx, vy]), np.array([ax, ay])


class PostureReferenceSource(LeafSystem):
    """The null-space posture of a :class:`PostureConfig` as a function of time.

    .. pydrake_system::

        name: PostureReferenceSource
        output_ports:
        - posture_reference

    ``posture_reference`` (27) is a ``layouts.PostureReference``: ``q_d`` (9; m, rad),
    its time derivative ``v_d`` (9; the ellipse's feed-forward, zero otherwise) and the
    weights ``k`` (9, 1/s). No state: the output depends on time only (on nothing when
    :attr:`is_constant`), and equals ``value(t)`` bit for bit.

    ``base_path``: the planned path whose base x-y the ``path_facing`` mode follows (needed
    by that mode, unused by the others).
    """

    def __init__(
        self,
        config: PostureConfig,
        *,
        base_path: PathTrajectory | None = None,
        joints: PostureJoints | None = None,
    ) -> None:
        super().__init__()
        self._config = config.validate()
        joints = joints if joints is not None else PostureJoints()
        n = joints.num_joints
        if len(config.q_d) != n:
            raise ValueError(
                f"posture.q_d must be {n} numbers (the robot's joints), got {len(config.q_d)}"
            )
        if config.mode == "path_facing" and not joints.planar:
            raise ValueError("posture.mode path_facing needs a base with x, y and theta")
        self._joints = joints
        layout = posture_layout(n)
        self._size = layout.size()
        if config.mode == "path_facing" and base_path is None:
            raise ValueError("posture.mode path_facing needs a base path (path.enabled)")
        self._base_path = base_path if config.mode == "path_facing" else None
        self._q_d = np.array(config.q_d, dtype=float)
        self._k = posture_weights(config, joints)
        self._slices = layout.slices()
        # Only the ellipse and path modes move; the others are a constant, computed once
        # per context.
        self._moving = config.mode in ("ellipse", "ellipse_facing", "path_facing")
        self._still = None if self._moving else self.value(0.0)
        # The port's hot path, _vector: value(t) on Python floats (bit-identical).
        # [q_d; v_d; k] as a list the moving modes overwrite entry by entry.
        self._template = [*self._q_d.tolist(), *([0.0] * n), *self._k.tolist()]
        self._n = n
        self._half_major = 0.5 * config.ellipse_major_m
        self._half_minor = 0.5 * config.ellipse_minor_m
        self._phi0 = config.ellipse_start_angle_rad
        self._cos_phi0 = math.cos(self._phi0)
        self._sin_phi0 = math.sin(self._phi0)
        self._posture_reference_port = self.DeclareVectorOutputPort(
            name="posture_reference",
            size=self._size,
            calc=self._calc_posture_reference,
            prerequisites_of_calc={self.time_ticket() if self._moving else self.nothing_ticket()},
        )

    @property
    def config(self) -> PostureConfig:
        """The configuration this source was built with."""
        return self._config

    def value(self, t: float) -> np.ndarray:
        """The PostureReference vector at time ``t``, s."""
        out = np.zeros(self._size)
        q_d = out[self._slices["q_d"]]
        v_d = out[self._slices["v_d"]]
        q_d[:] = self._q_d
        j = self._joints
        if self._base_path is not None:
            sample = self._base_path.sample(t)
            q_d[[j.x, j.y]] = sample.base
            v_d[[j.x, j.y]] = sample.base_v
            q_d[j.theta] += sample.heading[0]
            v_d[j.theta] = sample.heading[1]
        elif self._config.mode in ("ellipse", "ellipse_facing"):
            p, v, _ = ellipse_base_xy(self._config, t, self._start_xy())
            for axis, index in enumerate((j.x, j.y)):
                if index is not None:
                    q_d[index] = p[axis]
                    v_d[index] = v[axis]
        out[self._slices["k"]] = self._k
        return out

    def _start_xy(self) -> tuple[float, float]:
        """The ellipse's start: q_d on the base's x and y (0 for one it lacks)."""
        j = self._joints
        return tuple(float(self._q_d[i]) if i is not None else 0.0 for i in (j.x, j.y))

    @property
    def is_constant(self) -> bool:
        """True when the posture does not change with time (every mode but the ellipses and
        the path): its port is then computed once per context."""
        return not self._moving

    def _vector(self, t: float) -> np.ndarray:
        """``value(t)``, computed on Python floats in the same operations and order (so
        bit-identical); the ellipse's acceleration, which the port does not carry, is not
        computed."""
        if not self._moving:
            return self._still.copy()
        j, n = self._joints, self._n
        out = self._template.copy()
        if self._base_path is not None:
            sample = self._base_path.sample(t)
            out[j.x], out[j.y] = sample.base
            out[j.theta] += sample.heading[0]
            out[n + j.x], out[n + j.y] = sample.base_v
            out[n + j.theta] = sample.heading[1]
            return np.array(out)
        a, b = self._half_major, self._half_minor
        phi, dphi, _ = ellipse_phase(self._config, t)
        angle = self._phi0 + phi
        cos_a, sin_a = math.cos(angle), math.sin(angle)
        if j.x is not None:
            out[j.x] += a * (cos_a - self._cos_phi0)
            out[n + j.x] = -a * sin_a * dphi
        if j.y is not None:
            out[j.y] += b * (sin_a - self._sin_phi0)
            out[n + j.y] = b * cos_a * dphi
        return np.array(out)

    def _calc_posture_reference(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._vector(context.get_time()))
