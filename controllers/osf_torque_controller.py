"""The operational-space torque controller over the whole arm+base (paper eq. 1, 3, 7, 8)."""

import math
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable, JointIndex
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem

from mobile_osf.controllers import osf
from mobile_osf.controllers.checks import Config, rng
from mobile_osf.controllers.compiled import load_kernel
from mobile_osf.controllers.friction import FrictionModelConfig, friction_torque
from mobile_osf.controllers.layouts import (
    NUM_ARM,
    TaskReference,
    osf_tick_layout,
    posture_layout,
)


@dataclass(kw_only=True)
class OsfGains(Config, prefix="gains"):
    """Gains and rates of :class:`OsfTorqueController`. Each field's range is declared
    beside it (:func:`mobile_osf.controllers.checks.rng`); ``validate(prefix)`` checks
    them and the rules between fields (:meth:`_cross_checks`). Upper bounds are generous:
    an order of magnitude or more past any value that keeps the 1 kHz loop stable, there
    only to stop a value that means nothing (1e308) before it overflows a run."""

    # Update period of the torque loop, s, in (0, 0.01]; the paper's servo ran at 1 kHz.
    period_s: float = rng(1e-3, low=0, low_open=True, high=0.01, unit="s")
    # Natural frequency of the unit-mass motion PD, rad/s, in (0, 1e4] (paper: 45; a
    # sampled PD is unstable long before wn reaches the 1 kHz loop's 6283 rad/s).
    wn: float = rng(45.0, low=0, low_open=True, high=1e4, unit="rad/s")
    # Damping ratio of the motion PD, in (0, 100] (paper: "slightly underdamped").
    zeta: float = rng(0.9, low=0, low_open=True, high=100)
    # Force PI (eq. 8) on force-controlled translational axes: proportional gain,
    # (m/s^2)/N, in [0, 1e3]; integral gain, (m/s^2)/(N s), in [0, 1e4]; velocity damping,
    # 1/s, in [0, 1e4].
    kp_force: float = rng(0.05, low=0, high=1e3, unit="(m/s^2)/N")
    ki_force: float = rng(3.0, low=0, high=1e4, unit="(m/s^2)/(N s)")
    kv_force: float = rng(40.0, low=0, high=1e4, unit="1/s")
    # The same for moment-controlled rotational axes: (rad/s^2)/(N m), /(N m s), 1/s, each
    # in [0, 1e4].
    kp_moment: float = rng(40.0, low=0, high=1e4, unit="(rad/s^2)/(N m)")
    ki_moment: float = rng(60.0, low=0, high=1e4, unit="(rad/s^2)/(N m s)")
    kv_moment: float = rng(25.0, low=0, high=1e4, unit="1/s")
    # Anti-windup: |integral of force error| <= this, N s in [0, 1e4] (moments: N m s in
    # [0, 1e3]).
    force_integral_limit: float = rng(2.0, low=0, high=1e4, unit="N s")
    moment_integral_limit: float = rng(0.2, low=0, high=1e3, unit="N m s")
    # Contact is made above contact_on_N and lost below contact_off_N (hysteresis), N,
    # each in [0, 1e3] (past what the PUMA can push), off <= on, for the measured force on
    # the force-controlled translational axes taken along the desired force (a pull is no
    # contact; its magnitude when no force is desired).
    contact_on_N: float = rng(2.0, low=0, high=1e3, unit="N")
    contact_off_N: float = rng(0.5, low=0, high=1e3, unit="N")
    # Out of contact the force axes approach along the desired force at this speed, m/s,
    # in [0, 1] (a pad arriving faster at an unknown surface is a crash, see below).
    # The surface is unknown, so nothing slows the pad as it lands: the impact peak grows
    # with this speed (on the table, paper hardware, 20 N setpoint, 2026-12-15: true peak
    # 51 N at 0.03 m/s, 33 N at 0.02, 25 N at 0.015, 23 N at 0.01). Start the tool about a
    # centimetre above the surface.
    approach_speed_mps: float = rng(0.015, low=0, high=1, unit="m/s")
    # Contact counts as made once the force has stayed above contact_on_N for this long, s,
    # in [0, 1] (0: at the first sample above it): a debounce, so that a transient reading
    # (the tool's own inertia as the arm starts to move, a noise spike) is not taken for
    # contact. 5 ms: with no debounce a 10x sensor noise figure reads as contact.
    contact_debounce_s: float = rng(0.005, low=0, high=1, unit="s")
    # Out of contact, the approach's acceleration along the force axes is capped at this,
    # m/s^2, in [0, 1e3] (0: no cap). Without a cap the first tick asks kv_force * approach
    # speed at once, and the sensor reads the tool's inertia as a contact (on the table at
    # t = 5 ms, 6.5 N in free air at a 0.25 m/s approach, 3.4 N with 10x the force gains).
    approach_accel_mps2: float = rng(0.5, low=0, high=1e3, unit="m/s^2")
    # After a contact lost over an edge (the edge rule had cut the setpoint by EDGE_ARMED
    # or more) the approach searches at most search_depth_m, m, in [0, 1] (0: no bound),
    # past the pad's last position in contact, along the force it was pressing with (depth
    # along the force axes only), and then holds there: a pad that slid off an edge stays
    # level with the surface it left and lands on it again when it comes back, instead of
    # sinking below it and striking its side. A commanded lift-off (the desired force
    # turned away from the surface, or none) clears the bound: the reference, not the last
    # contact, then says where the surface is; it expires SEARCH_HOLD_S after the loss.
    # Other losses, and the first approach, are never bounded.
    search_depth_m: float = rng(0.003, low=0, high=1, unit="m")
    # The edge rule. In contact the centre of pressure is estimated from the measured
    # wrench, r = |u x m| / f_n about tool_tip (u the desired force's direction, f_n the
    # force along it, at least contact_on_N). As the pad slides over an edge its contact
    # patch shrinks to a sliver at the rim, and holding the setpoint on it would press the
    # rigid pad into the edge; so the force setpoint is scaled from 1 at
    # edge_start * pad_radius_m to 0 at edge_end * pad_radius_m (smoothstep), and contact
    # is lost at the surface's height. The estimate is updated only at a force of at least
    # EDGE_TRUST of the setpoint as scaled so far, else held. pad_radius_m, m, in [0, 1]
    # (0: no edge rule; the polishing tool's pad is 0.05: this tells the controller the
    # size, the simulated pad is models/polishing_tool.sdf's); edge_start in (0, 1) below
    # edge_end in (0, 1]. The rule acts only with no moment axis (under moment control the
    # moment is that loop's error and the tool's inertia) and after the force ramp.
    pad_radius_m: float = rng(0.05, low=0, high=1, unit="m")
    edge_start: float = rng(0.7, low=0, low_open=True, high=1, high_open=True)
    edge_end: float = rng(0.9, low=0, low_open=True, high=1)
    # Null space: stiffness per unit posture weight, N m/rad, in [0, 1e5], and joint
    # damping on the arm joints, N m s/rad, in [0, 1e4]. The base (velocity) joints get no
    # null torque but their gravity unless the base takes torque (base_null_rate below):
    # otherwise it is never applied.
    null_stiffness: float = rng(20.0, low=0, high=1e5, unit="N m/rad")
    null_damping: float = rng(1.0, low=0, high=1e4, unit="N m s/rad")
    # Joint-limit potential in the null space: an arm joint within joint_limit_margin_rad,
    # rad, in [0, 1], of a position limit (the controller plant's) is pushed back by
    # joint_limit_stiffness, N m/rad, in [0, 1e4], times its depth into that margin
    # (through N^T, as all null-space torques: no task acceleration). 0 for either: off.
    # Near the wrist singularity joints 4 and 6 nearly duplicate each other and the
    # potential moves them off a limit freely; elsewhere N^T passes little of it (the heavy
    # base takes an arm joint's null-space term): README, "The whole canopy".
    joint_limit_margin_rad: float = rng(0.0, low=0, high=1, unit="rad")
    joint_limit_stiffness: float = rng(0.0, low=0, high=1e4, unit="N m/rad")
    # With a torque-controlled base (OsfTorqueController(base_torque=True)) its joints get
    # the null-space torque -m_i base_null_rate (v_i - (k_i > 0) v_d_i + k_i (q_i - q_d_i)),
    # m_i the model's inertia on that joint (its diagonal): a velocity loop at this rate, 1/s, in
    # [0, 1e3], driving each base joint towards the velocity law's dq0 = (k > 0) v_d -
    # k (q - q_d) (through N^T, as all null-space torques). Its product with the period of
    # the measured base state (odometry.period_s, or plant.time_step) must be <= 1: at
    # 300/s with the 100 Hz odometry the loop diverges.
    base_null_rate: float = rng(10.0, low=0, high=1e3, unit="1/s")
    # Near a singularity Lambda is bounded (osf.osf_terms): J A^-1 J^T's rotational rows are
    # scaled by task_length_m, m, in [0.01, 10], to one unit (1/kg), and its eigenvalues are
    # floored at 1 / max_task_mass_kg, kg, in [1, 1e6]: the operational mass is then at most
    # max_task_mass_kg and the rotational inertia at most max_task_mass_kg * task_length_m^2.
    # On the PUMA the scaled eigenvalues are >= 6e-3 (<= 170 kg) at every built-in start
    # pose and fall to 3e-5 at the wrist singularity (q5 = 0); the floor, 1e-3, binds for
    # |q5| below about 0.25 rad.
    task_length_m: float = rng(0.1, low=0.01, high=10, unit="m")
    max_task_mass_kg: float = rng(1000.0, low=1, high=1e6, unit="kg")
    # Bound on the motion axes' commanded unit-mass acceleration (their part of F*), m/s^2,
    # in [0.1, 1e4]: its translational part is clipped to this norm, its rotational part to
    # max_task_accel_mps2 / task_length_m (rad/s^2); the force axes' PI is not. It binds only
    # on large errors (2.5 cm at wn = 45); with Lambda bounded it bounds their task force.
    max_task_accel_mps2: float = rng(50.0, low=0.1, high=1e4, unit="m/s^2")
    # Torque-rate limit: each arm joint's torque may change by at most its effort limit per
    # torque_rise_s, s, in [0, 1] (0: no limit), per tick. The default and what it clips:
    # README, "The controller's limits".
    torque_rise_s: float = rng(0.01, low=0, high=1, unit="s")
    # Once contact is made the desired force ramps (smoothstep) from the force measured at
    # that tick (at least contact_on_N) to its setpoint over this time, s, in [0, 2] (0: a
    # step).
    force_ramp_s: float = rng(0.1, low=0, high=2, unit="s")

    @property
    def eig_floor(self) -> float:
        """Floor on the length-scaled eigenvalues of J A^-1 J^T, 1/kg."""
        return 1.0 / self.max_task_mass_kg

    @property
    def kp(self) -> float:
        return self.wn**2

    @property
    def kv(self) -> float:
        return 2.0 * self.zeta * self.wn

    def _cross_checks(self) -> None:
        """The rules between fields, after each is in its range."""
        if self.edge_start >= self.edge_end:
            raise ValueError(
                f"edge_start must be < edge_end: got edge_start {self.edge_start!r} and "
                f"edge_end {self.edge_end!r}"
            )
        if self.contact_off_N > self.contact_on_N:
            raise ValueError(
                f"contact_off_N must be <= contact_on_N ({self.contact_on_N}), "
                f"got {self.contact_off_N!r}"
            )
        # The derived gains the law multiplies by: finite within the ranges above, checked
        # so that a wider range can never let an overflow (wn**2 raises OverflowError) reach
        # a run. Each names the field that sets it.
        for source, derived, value in (
            ("wn", "kp = wn**2", lambda: self.kp),
            ("zeta", "kv = 2 zeta wn", lambda: self.kv),
            (
                "max_task_accel_mps2",
                "max_task_accel_mps2 / task_length_m",
                lambda: self.max_task_accel_mps2 / self.task_length_m,
            ),
        ):
            try:
                number = value()
            except OverflowError:
                number = math.inf
            if not (math.isfinite(number) and abs(number) < 1e12):
                raise ValueError(f"{source} gives {derived} = {number!r}, which must be < 1e12")


def _compensation_model() -> FrictionModelConfig:
    # The controller's friction model: the tabled Coulomb levels, no viscous part (the
    # model's joint damping already is the tabled B G^2, compensated through b), no stiction
    # (feeding breakaway forward kicks a joint that is about to move), and a sign smoothed
    # over 0.1 rad/s so that encoder noise near zero speed does not flip it.
    return FrictionModelConfig(viscous_scale=0.0, stiction_ratio=1.0, smoothing_radps=0.1)


@dataclass(kw_only=True)
class FrictionCompensationConfig(Config, prefix="friction_compensation"):
    """The paper's friction compensation (section 5.3), each part on or off. Ranges are
    declared beside the fields; ``validate(prefix)`` checks them."""

    # (a) Joint friction feed-forward: add -friction_torque(v) of ``joint_model`` to the arm
    # torque. The model's coefficients are its own (scale them to make the model wrong).
    joint: bool = False
    joint_model: FrictionModelConfig = field(default_factory=_compensation_model)
    # True: the joint feed-forward uses the velocity controller's joint velocity command
    # (input joint_velocity_command, when connected); False: the measured joint speed.
    use_command: bool = False
    # (b) Tool-surface friction feed-forward, in contact: mu_hat |F_n| along the tool's
    # desired tangential velocity on the motion-controlled translational axes, smoothed
    # as v / sqrt(|v|^2 + surface_smoothing_mps^2) near zero speed.
    surface: bool = False
    # Estimated Coulomb coefficient of the pad on the surface, in [0, 2] (the simulated pad
    # has mu = 0.2 dynamic: an estimate, which need not be right).
    mu_hat: float = rng(0.2, low=0, high=2)
    # Speed below which the surface feed-forward fades out, m/s, in (0, 1].
    surface_smoothing_mps: float = rng(0.005, low=0, low_open=True, high=1, unit="m/s")


def diagnostic_names(num_torque_joints: int) -> tuple[str, ...]:
    """The names of the ``diagnostics`` entries of a controller whose robot has
    ``num_torque_joints`` torque-controlled joints (one saturation flag each)."""
    return (
        _DIAGNOSTICS_HEAD
        + tuple(f"sat{i}" for i in range(1, num_torque_joints + 1))
        + _DIAGNOSTICS_TAIL
    )


_DIAGNOSTICS_HEAD = (
    # Position error p - p_d in world (masked), m, and orientation error (rotation vector), rad.
    "ex", "ey", "ez", "erx", "ery", "erz",
    # Wrench error (measured - desired) in the task frame, [m; f], on force axes, else 0.
    "emx", "emy", "emz", "efx", "efy", "efz",
    # 1 while in contact (hysteresis on the force-axis force), else 0.
    "in_contact",
    # Smallest eigenvalue of J A^-1 J^T and 1 when the singularity floor was active.
    "min_eig", "floored",
)  # fmt: skip
_DIAGNOSTICS_TAIL = (
    # 1 where the arm torque was clipped at its effort limit (sat1..satN, one per torque
    # joint, before this), 1 if any input was non-finite.
    "nonfinite",
    # Friction feed-forward: largest |joint torque| added, N m, and |tool-surface force|, N.
    "joint_ff_Nm", "surface_ff_N",
    # Number of arm joints whose torque the rate limit held back; 1 where a force/moment
    # axis's integral was held (anti-windup: its torque is limited the way it pushes); 1 when
    # F* was clipped at max_task_accel_mps2; the force setpoint's ramp fraction (0..1).
    "rate_limited", "int_held_mx", "int_held_my", "int_held_mz",
    "int_held_fx", "int_held_fy", "int_held_fz", "accel_clipped", "force_ramp",
    # The edge rule: the estimated centre of pressure's distance from tool_tip, m (0 out of
    # contact), and the factor on the force setpoint (1 away from an edge); 1 while the
    # search after a lost contact is slowed or held by its bound (search_depth_m).
    "cop_m", "edge_scale", "search_bounded",
    # The joint-limit potential's largest |torque| on an arm joint after N^T (what of it the
    # arm gets), N m; 0 when no joint is within the margin or the potential is off.
    "joint_limit_Nm",
)  # fmt: skip

DIAGNOSTICS = diagnostic_names(NUM_ARM)
"""The diagnostics of the built-in robot's controller (the PUMA's six torque joints)."""


CONTACT_STATE_SIZE = 13
"""The contact state: [in contact, s above contact_on_N, s in contact, ramp start, anchor
set, anchor position (3), anchor direction (3), 1 - edge scale, s out of contact since the
anchor was set]."""

EDGE_TRUST = 0.5
"""The edge rule updates its estimate only at a force of at least this fraction of the
setpoint as scaled so far (OsfGains.pad_radius_m)."""

EDGE_RELEASE_S = 0.1
"""s: the edge rule's cut falls from full to none in no less than this."""

EDGE_ARMED = 0.5
"""The search after a lost contact is bounded only if, at the last tick in contact, the edge
rule had cut the setpoint by at least this (the contact lost over an edge)."""

SEARCH_HOLD_S = 3.0
"""s: the search's anchor expires this long after the contact was lost: a pad that has not
found the surface again by then (the path moved on over a lower part) searches on."""

SEARCH_GAIN = 20.0
"""1/s: near its bound the search's speed is this times the depth left (with kv_force 40
to 80, a critically damped to overdamped stop)."""


class OsfTorqueController(LeafSystem):
    """Operational-space force/motion control of ``tool_tip`` over all the robot's joints.

    .. pydrake_system::

        name: OsfTorqueController
        input_ports:
        - state
        - wrench
        - task_reference
        - posture_reference
        - joint_velocity_command (optional)
        output_ports:
        - arm_torque
        - diagnostics
        - osf_tick
        - full_torque

    Every ``period_s`` (1 kHz) it computes, on the controller's model, the joint-space
    inertia A, the world Jacobian J of tool_tip, Lambda, Jbar and N, then
    ``Gamma = J^T F + N^T Gamma0`` (Gamma0: gravity, posture stiffness, joint damping) with
    ``F = Lambda (Omega F*_motion + Omegabar F*_force) + mu + p + Omegabar F_desired``.
    ``arm_torque`` is Gamma on the torque-controlled joints (``controller_plant``'s
    ``torque_joints``, in that order) clipped at their effort limits, held between ticks;
    Gamma on the velocity-controlled joints is discarded since the base only takes velocity
    commands. The sizes below are those of the PUMA on the XR4000 (n = 9 joints, 6 of them
    torque-controlled); for another robot they are its own (``controller_plant``).

    Inputs: ``state`` [q; v] (18: 2n); ``wrench`` the measured contact wrench [m; f] the
    tool applies to the environment, about tool_tip, expressed in world (ForceSensor's
    ``wrench_tool_tip``); ``task_reference`` (layouts.TaskReference); ``posture_reference``
    (layouts.posture_layout(n), optional: without it there is only joint damping);
    ``joint_velocity_command`` (9: n, optional) the velocity controller's
    ``joint_velocity``, which the joint friction feed-forward follows with ``use_command``.
    Outputs: ``diagnostics`` (names in :attr:`diagnostic_names`; :data:`DIAGNOSTICS` for the
    PUMA) and ``osf_tick`` (layouts.osf_tick_layout(n): this tick's J, Jbar, N and tool
    pose, for the velocity controller); ``full_torque`` the whole Gamma (9: n, before
    saturation, base entries included), for logs and for checking the law against the
    model's dynamics.

    Force axes use a PI on the wrench error with velocity damping and anti-windup; when the
    force along the force-controlled translational axes falls below ``contact_off_N`` the
    integral resets and those axes approach along the desired force at
    ``approach_speed_mps``, while moment axes hold the reference orientation.

    ``compiled`` (default :func:`~mobile_osf.controllers.compiled.compiled_default`): True
    runs each tick's arithmetic, after the Drake calls, in one numba-compiled function
    (:func:`osf_kernel.tick`); False runs the numpy reference (:meth:`_update_reference`),
    which defines the law. Both give the same outputs and state to rounding
    (tests/test_osf_kernel.py).
    """

    def __init__(
        self,
        controller_plant,
        gains: OsfGains | None = None,
        *,
        base_locked: bool = False,
        base_torque: bool = False,
        friction_compensation: FrictionCompensationConfig | None = None,
        compiled: bool | None = None,
    ):
        super().__init__()
        if base_torque and base_locked:
            raise ValueError("base_torque needs the whole-robot law (base_locked false)")
        # The joint split: the torque-controlled joints (arm) and the velocity-controlled
        # ones (base), each an index array into q.
        n = controller_plant.num_joints
        self._arm = controller_plant.torque_indices
        self._base = controller_plant.velocity_indices
        self._num_torque = controller_plant.num_torque_joints
        self._friction_table = controller_plant.friction
        self._diagnostic_names = diagnostic_names(self._num_torque)
        # A torque-controlled base takes Gamma on its joints: they then get null-space
        # torques too (OsfGains.base_null_rate); otherwise they get none (never applied).
        self._base_torque = base_torque
        # A base that is held still (never commanded) is not a degree of freedom: the OSF
        # then runs on the torque-controlled joints alone (the paper's stand-alone PUMA),
        # instead of assuming base motion that will not happen.
        self._joints = self._arm if base_locked else np.arange(n)
        self._joints_block = np.ix_(self._joints, self._joints)
        self._base_locked = base_locked
        self._gains = gains if gains is not None else OsfGains()
        self._gains.validate()
        self._compensation = (
            friction_compensation
            if friction_compensation is not None
            else FrictionCompensationConfig()
        )
        self._compensation.validate()
        if self._compensation.joint and self._friction_table is None:
            raise ValueError(
                "friction_compensation.joint: the robot has no joint friction table "
                "(ControllerPlant.friction is None); set it false"
            )
        self._plant = controller_plant.plant
        # Scratch context for the controller's model (the one accepted piece of data on self:
        # it is overwritten from the state input at every tick before any use).
        self._plant_context = controller_plant.context.Clone()
        self._tool = controller_plant.tool_tip
        self._world = self._plant.world_frame()
        self._effort_limits = controller_plant.effort_limits
        # The joint-limit potential's band on each joint: [lower + margin, upper - margin]
        # (the base's joints, unlimited, never enter it).
        margin = self._gains.joint_limit_margin_rad
        self._limit_band = (
            self._plant.GetPositionLowerLimits() + margin,
            self._plant.GetPositionUpperLimits() - margin,
        )
        self._damping = np.zeros(n)
        for index in range(self._plant.num_joints()):
            joint = self._plant.get_joint(JointIndex(index))
            if joint.num_velocities() == 1:
                self._damping[joint.velocity_start()] = joint.GetDampingVector(self._plant_context)[
                    0
                ]
        self._posture_layout = posture_layout(n)
        self._tick_layout = osf_tick_layout(n)
        self._state_port = self.DeclareVectorInputPort(name="state", size=2 * n)
        self._wrench_port = self.DeclareVectorInputPort(name="wrench", size=6)
        self._task_port = self.DeclareVectorInputPort(
            name="task_reference", size=TaskReference.size()
        )
        self._posture_port = self.DeclareVectorInputPort(
            name="posture_reference", size=self._posture_layout.size()
        )
        # Optional: the velocity controller's joint velocity command (n), the speed the
        # joint friction feed-forward uses when connected (see FrictionCompensationConfig).
        self._joint_velocity_port = self.DeclareVectorInputPort(
            name="joint_velocity_command", size=n
        )
        self._torque_index = self.DeclareDiscreteState(self._num_torque)
        self._diag_index = self.DeclareDiscreteState(len(self._diagnostic_names))
        self._tick_index = self.DeclareDiscreteState(self._tick_layout.size())
        # Force-error integral in the task frame [m; f]; the contact flag, how long the
        # force has been above contact_on_N while out of contact (the debounce), s, and how
        # long contact has lasted, s, the force setpoint's ramp start (a fraction of it),
        # and the search bound's anchor: 1 once set, the pad's last position in contact
        # (world, m) and the direction its desired force pressed along (world, unit).
        self._integral_index = self.DeclareDiscreteState(6)
        self._contact_index = self.DeclareDiscreteState(CONTACT_STATE_SIZE)
        self._gamma_index = self.DeclareDiscreteState(n)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._gains.period_s, offset_sec=0.0, update=self._update
        )
        self.DeclareStateOutputPort("arm_torque", self._torque_index)
        self.DeclareStateOutputPort("diagnostics", self._diag_index)
        self.DeclareStateOutputPort("osf_tick", self._tick_index)
        self.DeclareStateOutputPort("full_torque", self._gamma_index)
        # Hot-path constants (never written after construction): named slices and arrays.
        self._ref = SimpleNamespace(**TaskReference.slices())
        self._post = SimpleNamespace(**self._posture_layout.slices())
        self._origin = np.zeros(3)
        self._eye3 = np.eye(3)
        self._zero6 = np.zeros(6)
        self._zero1 = np.zeros(1)
        self._translational = np.array([False] * 3 + [True] * 3)
        g = self._gains
        self._kp_wrench = np.array([g.kp_moment] * 3 + [g.kp_force] * 3)
        self._ki_wrench = np.array([g.ki_moment] * 3 + [g.ki_force] * 3)
        self._kv_wrench = np.array([g.kv_moment] * 3 + [g.kv_force] * 3)
        self._integral_limit = np.array(
            [g.moment_integral_limit] * 3 + [g.force_integral_limit] * 3
        )
        # Largest torque change per tick (na, N m); inf without a rate limit.
        self._torque_step = (
            self._effort_limits * (g.period_s / g.torque_rise_s)
            if g.torque_rise_s > 0
            else np.full(self._num_torque, np.inf)
        )
        # The torque joints' rows of J^T (among the joints the law runs on).
        self._arm_rows = np.arange(self._num_torque) if base_locked else self._arm
        self._max_angular_accel = g.max_task_accel_mps2 / g.task_length_m
        self._kernel = load_kernel(compiled, "OsfTorqueController", "osf_kernel")
        if self._kernel is not None:
            self._init_compiled()

    def _init_compiled(self) -> None:
        """Constants and scratch of the compiled tick. The scratch, a DiscreteValues of this
        system's layout and numpy views of its six groups, is (like the plant context)
        overwritten at every tick before any use: the state is copied in, the kernel
        updates it in place, and it is copied out to the tick's discrete_state."""
        k = self._kernel
        assert k.num_diagnostics(self._num_torque) == len(self._diagnostic_names)
        self._params = k.pack_params(
            self._gains,
            self._compensation,
            self._damping,
            self._effort_limits,
            self._torque_step,
            self._limit_band,
            torque_indices=self._arm,
            velocity_indices=self._base,
            friction=self._friction_table,
            base_locked=self._base_locked,
            base_torque=self._base_torque,
        )
        self._scratch = self.AllocateDiscreteVariables()
        self._scratch_views = tuple(
            self._scratch.get_mutable_value(index)
            for index in (
                self._torque_index,
                self._diag_index,
                self._tick_index,
                self._integral_index,
                self._contact_index,
                self._gamma_index,
            )
        )
        # Read-only like the cache views the ports give (one compiled specialization).
        self._no_posture = np.zeros(self._posture_layout.size())
        self._no_command = np.zeros(len(self._damping))
        self._no_posture.flags.writeable = False
        self._no_command.flags.writeable = False
        self._follow_command = self._compensation.joint and self._compensation.use_command
        self._kV = JacobianWrtVariable.kV

    @property
    def gains(self) -> OsfGains:
        return self._gains

    @property
    def diagnostic_names(self) -> tuple[str, ...]:
        """Names of the ``diagnostics`` entries, in order (:func:`diagnostic_names`)."""
        return self._diagnostic_names

    def diagnostics_index(self, name: str) -> int:
        """Index of a named entry in this controller's ``diagnostics`` output."""
        return self._diagnostic_names.index(name)

    @property
    def compiled(self) -> bool:
        """True if the tick runs through the compiled kernel, False for the numpy reference."""
        return self._kernel is not None

    def set_initial_torque(self, context: Context, tau: np.ndarray) -> None:
        """Sets the arm torque held until the first tick (one per torque joint, N m), e.g.
        gravity compensation at the initial pose: otherwise the arm falls freely for the
        first period, and the force sensor reads the tool's inertia as a contact."""
        tau = np.asarray(tau, float)
        if tau.shape != (self._num_torque,) or not np.all(np.isfinite(tau)):
            raise ValueError(
                f"initial torque must be {self._num_torque} finite values, got {tau!r}"
            )
        context.SetDiscreteState(
            self._torque_index, np.clip(tau, -self._effort_limits, self._effort_limits)
        )

    def gravity_torque(self, q: np.ndarray) -> np.ndarray:
        """The controller model's gravity torque on the torque joints at ``q`` (N m)."""
        ctx = self._plant_context
        self._plant.SetPositions(ctx, np.asarray(q, float))
        self._plant.SetVelocities(ctx, np.zeros(len(self._damping)))
        return -self._plant.CalcGravityGeneralizedForces(ctx)[self._arm]

    def force_integral(self, context: Context) -> np.ndarray:
        """The force-error integral [m; f] in the task frame, N s (N m s)."""
        return context.get_discrete_state(self._integral_index).get_value().copy()

    def set_force_integral(self, context: Context, value: np.ndarray) -> None:
        """Sets the force-error integral (e.g. to start a run from a known state)."""
        context.SetDiscreteState(self._integral_index, np.asarray(value, float))

    def warm_up(self, context: Context) -> None:
        """Computes one tick's update from ``context`` and discards it: loads (or, the
        first time after an install, compiles) the compiled kernel before a simulation's
        clock starts. The state is unchanged."""
        self.EvalUniquePeriodicDiscreteUpdate(context)

    def set_in_contact(self, context: Context, seconds: float) -> None:
        """Marks contact as made ``seconds`` ago (e.g. to start a run, or a test, in contact
        past the force ramp)."""
        state = np.zeros(CONTACT_STATE_SIZE)
        state[:4] = [1.0, 0.0, float(seconds), 1.0]
        context.SetDiscreteState(self._contact_index, state)

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        # One tick at 1 kHz, the hot path: the Drake calls here, every number after them in
        # one compiled call (osf_kernel.tick, which computes what _update_reference does),
        # and as few Python-level calls as the ports and the state allow.
        kernel = self._kernel
        if kernel is None:
            self._update_reference(context, discrete_state)
            return
        # Read-only views of the inputs' cached values (Eval would copy each): read here and
        # by the kernel only, within this tick.
        x = self._state_port.EvalBasicVector(context).get_value()
        wrench_W = self._wrench_port.EvalBasicVector(context).get_value()
        ref = self._task_port.EvalBasicVector(context).get_value()
        if not kernel.inputs_finite(x, wrench_W, ref):
            self._update_reference(context, discrete_state)  # zero torque, flagged
            return
        plant, ctx = self._plant, self._plant_context
        tool, origin, world, kV = self._tool, self._origin, self._world, self._kV
        plant.SetPositionsAndVelocities(ctx, x)
        M = plant.CalcMassMatrix(ctx)
        J = plant.CalcJacobianSpatialVelocity(ctx, kV, tool, origin, world, world)
        Jdot_v = plant.CalcBiasSpatialAcceleration(ctx, kV, tool, origin, world, world)
        bias = plant.CalcBiasTerm(ctx)
        gravity = plant.CalcGravityGeneralizedForces(ctx)
        X_WT = plant.CalcRelativeTransform(ctx, world, tool).GetAsMatrix34()
        posture_port = self._posture_port
        has_posture = posture_port.HasValue(context)
        posture = (
            posture_port.EvalBasicVector(context).get_value() if has_posture else self._no_posture
        )
        command_port = self._joint_velocity_port
        use_command = self._follow_command and command_port.HasValue(context)
        command = (
            command_port.EvalBasicVector(context).get_value() if use_command else self._no_command
        )
        scratch = self._scratch
        scratch.SetFrom(context.get_discrete_state())
        kernel.tick(
            x,
            wrench_W,
            ref,
            M,
            J,
            Jdot_v.get_coeffs(),
            bias,
            gravity,
            X_WT,
            posture,
            has_posture,
            command,
            use_command,
            self._params,
            *self._scratch_views,
        )
        discrete_state.SetFrom(scratch)

    def _update_reference(self, context: Context, discrete_state: DiscreteValues) -> None:
        # The law in numpy, the readable reference that osf_kernel.tick is tested against
        # (and the tick itself with compiled=False). Slices, gains and constant arrays are
        # precomputed in the constructor, and the osf helpers run without their checks
        # (their inputs come from Drake and from validated configuration).
        g = self._gains
        n = len(self._damping)
        x = self._state_port.Eval(context)
        wrench_W = self._wrench_port.Eval(context)
        ref = self._task_port.Eval(context)
        # A sum is finite only if every term is (an overflow to inf errs on the safe side).
        if not math.isfinite(x.sum() + wrench_W.sum() + ref.sum()):
            # Never pass NaN on: hold zero arm torque (the brakes of a real arm would do
            # better), keep the last tick, and say so.
            diag = np.zeros(len(self._diagnostic_names))
            diag[self._diagnostic_names.index("nonfinite")] = 1.0
            discrete_state.set_value(self._torque_index, np.zeros(self._num_torque))
            discrete_state.set_value(self._diag_index, diag)
            discrete_state.set_value(self._gamma_index, np.zeros(n))
            return
        q, v = x[:n], x[n:]
        plant, ctx = self._plant, self._plant_context
        plant.SetPositionsAndVelocities(ctx, x)
        M = plant.CalcMassMatrix(ctx)
        J = plant.CalcJacobianSpatialVelocity(
            ctx, JacobianWrtVariable.kV, self._tool, self._origin, self._world, self._world
        )
        Jdot_v = plant.CalcBiasSpatialAcceleration(
            ctx, JacobianWrtVariable.kV, self._tool, self._origin, self._world, self._world
        ).get_coeffs()
        # Coriolis/centrifugal plus the model's viscous joint damping (B G^2): both are part
        # of the arm's model, and an uncompensated drag on the wrist tilts the pad.
        b = plant.CalcBiasTerm(ctx) + self._damping * v
        grav = -plant.CalcGravityGeneralizedForces(ctx)
        X_WT = plant.CalcRelativeTransform(ctx, self._world, self._tool)
        R_WT = X_WT.rotation().matrix()
        p_WT = X_WT.translation()
        V_WT = J @ v
        j = self._joints
        J_j = J[:, j]
        terms = osf.osf_terms(
            M[self._joints_block],
            J_j,
            eig_floor=g.eig_floor,
            length_m=g.task_length_m,
            validate=False,
        )

        s = self._ref
        R_WD = ref[s.R_WD].reshape(3, 3)
        wrench_d_F = ref[s.wrench_d_F]
        mask = ref[s.motion_mask_F]
        in_tool_frame = ref[s.task_frame_is_tool][0] > 0.5
        R_WF = R_WT if in_tool_frame else self._eye3
        Omega, Omegabar = osf.selection_matrices(R_WF, mask, validate=False)

        # Motion PD (eq. 7), unit mass, world frame.
        e_p = ref[s.position_mask_W] * (p_WT - ref[s.p_WD])
        e_R = osf.orientation_error(R_WT, R_WD)
        e = np.concatenate([e_R, e_p])
        # The velocity error and the desired acceleration are masked like the position
        # error: on a world axis the task does not track (the unknown surface's height), a
        # velocity error would leak through a tilted task frame onto the motion axes as a
        # drag along the stroke.
        mask_W = ref[s.position_mask_W]
        e_v = V_WT - ref[s.V_WD]
        e_v[3:] *= mask_W
        a_d = ref[s.A_WD].copy()
        a_d[3:] *= mask_W
        F_motion = a_d - g.kv * e_v - g.kp * e

        # Force PI (eq. 8) in the task frame F, with damping and anti-windup. R6_WF maps a
        # [rot; trans] 6-vector from F to W.
        force_axes = mask < 0.5
        translational = force_axes & self._translational
        integral_before = context.get_discrete_state(self._integral_index).get_value()
        integral = integral_before
        contact_state = context.get_discrete_state(self._contact_index).get_value()
        error_F = self._zero6
        in_contact = True
        above_s = 0.0
        ramp = 1.0
        ramp_start = contact_state[3]
        # No force axis pressing: no search to bound.
        anchor = contact_state[4:11] if translational.any() else np.zeros(7)
        anchor_age = contact_state[12] if anchor[0] > 0.5 else 0.0
        # The edge rule's cut (1 - edge scale), held from the last tick in contact.
        edge_cut = contact_state[11] if contact_state[0] > 0.5 else 0.0
        cop = 0.0
        edge = 1.0
        bounded = False
        F_force = self._zero6
        F_desired = self._zero6
        R6_WF = None
        if force_axes.any():
            R6_WF = np.zeros((6, 6))
            R6_WF[:3, :3] = R_WF
            R6_WF[3:, 3:] = R_WF
            wrench_F = R6_WF.T @ wrench_W
            V_F = R6_WF.T @ V_WT
            error_F = np.where(force_axes, wrench_F - wrench_d_F, 0.0)
            if translational.any():
                f = wrench_F[translational]
                f_d = wrench_d_F[translational]
                # The force along the desired one (a pull, or the tool's inertia read as
                # one, is no contact); its magnitude when no force is desired.
                f_d_norm = math.sqrt(float(f_d @ f_d))
                if f_d_norm > 1e-9:
                    contact_force = float(f @ f_d) / f_d_norm
                else:
                    contact_force = math.sqrt(float(f @ f))
                if contact_state[0] > 0.5:
                    in_contact = contact_force >= g.contact_off_N
                else:
                    above_s = (
                        contact_state[1] + g.period_s if contact_force >= g.contact_on_N else 0.0
                    )
                    # The first sample above the threshold counts as 0 s above it.
                    in_contact = contact_force >= g.contact_on_N and (
                        above_s - g.period_s >= g.contact_debounce_s - 1e-12
                    )
                # A smooth start: the setpoint rises from the force measured when contact
                # was made (at least contact_on_N) to its value over force_ramp_s
                # (smoothstep), instead of a step of F_d at first touch. Starting at the
                # measured force, not below it, keeps the ramp from pulling the pad off.
                if in_contact and contact_state[0] < 0.5:
                    ramp_start = min(1.0, max(g.contact_on_N, contact_force) / max(f_d_norm, 1e-9))
                if in_contact and g.force_ramp_s > 0 and ramp_start < 1.0:
                    t = min(1.0, contact_state[2] / g.force_ramp_s)
                    ramp = ramp_start + (1.0 - ramp_start) * t * t * (3.0 - 2.0 * t)
                    wrench_d_F = wrench_d_F * ramp
                    error_F = np.where(force_axes, wrench_F - wrench_d_F, 0.0)
                if in_contact and f_d_norm > 1e-9:
                    # The pressing direction (world) and, about tool_tip, the centre of
                    # pressure's distance: the edge rule (OsfGains.pad_radius_m).
                    u_W = R_WF @ (
                        np.where(translational[3:], ref[s.wrench_d_F][3:], 0.0) / f_d_norm
                    )
                    cross = np.cross(u_W, wrench_W[:3])
                    cop = math.sqrt(float(cross @ cross)) / max(contact_force, g.contact_on_N, 1e-3)
                    # Only where the pad's tilt is motion-controlled (no moment axis): under
                    # moment control the measured moment is that loop's error (and the
                    # tool's inertia), not a centre of pressure. Not during the force ramp
                    # (a landing), nor where the setpoint is below contact_on_N anyway.
                    if (
                        g.pad_radius_m > 0
                        and not (force_axes[:3]).any()
                        and ramp >= 1.0
                        and f_d_norm >= g.contact_on_N
                    ):
                        # Updated only while the force is at least EDGE_TRUST of the
                        # setpoint as scaled so far (and contact_off_N), else held: far
                        # below it the pad is leaving or landing, and the moment is the
                        # tool's own inertia and the sensor's lag over a small force.
                        asked = EDGE_TRUST * f_d_norm * (1.0 - edge_cut)
                        if contact_force >= max(g.contact_off_N, asked):
                            start = g.edge_start * g.pad_radius_m
                            width = (g.edge_end - g.edge_start) * g.pad_radius_m
                            t = min(1.0, max(0.0, (cop - start) / width))
                            # The cut rises at once, and falls at most 1 / EDGE_RELEASE_S per
                            # second: one low reading does not restore the full setpoint.
                            release = g.period_s / EDGE_RELEASE_S
                            edge_cut = max(t * t * (3.0 - 2.0 * t), edge_cut - release)
                    else:
                        edge_cut = 0.0
                    # The search's anchor: the pad's position and pressing direction, armed
                    # only while the edge rule has cut the setpoint by at least EDGE_ARMED
                    # (a pad going over an edge: it must not search below the edge's
                    # height); a surface that fell away is searched for as before.
                    armed = 1.0 if edge_cut >= EDGE_ARMED else 0.0
                    anchor = np.concatenate([[armed], p_WT, u_W])
                    anchor_age = 0.0
                    edge = 1.0 - edge_cut  # 1 with the rule off: the cut is 0 then
                    if edge < 1.0:
                        wrench_d_F = wrench_d_F * edge
                        error_F = np.where(force_axes, wrench_F - wrench_d_F, 0.0)
            integral = osf.force_pi_step(
                integral,
                error_F,
                g.period_s,
                self._integral_limit,
                in_contact=in_contact,
                validate=False,
            )
            if in_contact:
                F_force_F = -self._kp_wrench * error_F - self._ki_wrench * integral
                F_force_F -= self._kv_wrench * V_F
                F_force = R6_WF @ np.where(force_axes, F_force_F, 0.0)
                F_desired = Omegabar @ (R6_WF @ wrench_d_F)
            else:
                # Approach: force axes track a bounded speed along the desired force; moment
                # axes hold the reference orientation before first contact (all an unknown
                # surface allows). After a lost contact (ramp_start > 0: contact was made)
                # they only damp their rotation: the pad keeps the surface's tilt instead
                # of snapping back to the reference at the full motion stiffness.
                v_approach_F = np.zeros(6)
                v_approach_F[3:] = g.approach_speed_mps * np.sign(wrench_d_F[3:])
                if anchor[0] > 0.5:
                    # The search after a lost contact: its speed along the anchor's
                    # direction u is bounded so that the pad goes at most search_depth_m
                    # past the anchor (it stops there, never backs away). The anchor is
                    # cleared by a desired force turned away from u or none (a commanded
                    # lift-off: the reference then says where the surface is), and expires
                    # SEARCH_HOLD_S after the loss.
                    u_W = anchor[4:]
                    v_W = R_WF @ np.where(translational[3:], v_approach_F[3:], 0.0)
                    along = float(v_W @ u_W)
                    offset = p_WT - anchor[1:4]
                    # The depth along the force axes only: the motion axes' travel (along a
                    # path, across a tilted u) is not a search.
                    offset_F = R_WF.T @ offset
                    depth = float((R_WF @ np.where(translational[3:], offset_F, 0.0)) @ u_W)
                    anchor_age += g.period_s
                    if along <= 0.0 or anchor_age > SEARCH_HOLD_S + 1e-9:
                        anchor = np.zeros(7)
                        anchor_age = 0.0
                    elif g.search_depth_m > 0:
                        allowed = max(0.0, SEARCH_GAIN * (g.search_depth_m - depth))
                        if allowed < along:
                            bounded = True
                            v_approach_F[3:] = R_WF.T @ (v_W + (allowed - along) * u_W)
                rot_axes = force_axes & ~translational
                a_approach = -self._kv_wrench * (V_F - v_approach_F)
                if g.approach_accel_mps2 > 0:
                    a_approach = np.clip(a_approach, -g.approach_accel_mps2, g.approach_accel_mps2)
                F_force_F = np.where(translational, a_approach, 0.0)
                hold = F_motion
                if ramp_start > 0.0:
                    hold = F_motion.copy()
                    hold[:3] += g.kp * e_R
                F_force_F += np.where(rot_axes, R6_WF.T @ hold, 0.0)
                F_force = R6_WF @ F_force_F

        mu = osf.operational_bias(terms.Jbar, b[j], terms.Lambda, Jdot_v)
        p = osf.operational_gravity(terms.Jbar, grav[j])
        # The motion part of F*, bounded (with Lambda bounded, so is its force); the force
        # axes' PI is left alone, so a large motion error does not scale the force loop.
        F_star = Omega @ F_motion
        accel_clipped = False
        limits = ((slice(0, 3), self._max_angular_accel), (slice(3, 6), g.max_task_accel_mps2))
        for block, limit in limits:
            norm = math.sqrt(float(F_star[block] @ F_star[block]))
            if norm > limit:
                F_star[block] *= limit / norm
                accel_clipped = True
        F = terms.Lambda @ (F_star + F_force) + mu + p + F_desired
        comp = self._compensation
        surface_ff = 0.0
        if comp.surface and in_contact and translational.any():
            # Pad-surface friction opposes the tool's sliding: push along it by mu_hat |F_n|.
            # The sliding is the desired tangential velocity, not the measured one: near a
            # stroke's reversal a feed-forward on the measured speed has a slope of
            # mu_hat |F_n| / smoothing (negative damping), and it would push a pad that
            # should stay stuck.
            v_t = Omega[3:, 3:] @ ref[s.V_WD][3:]
            speed2 = float(v_t @ v_t)
            scale = comp.mu_hat * contact_force / math.sqrt(speed2 + comp.surface_smoothing_mps**2)
            F[3:] += scale * v_t
            surface_ff = scale * math.sqrt(speed2)

        # Null space: gravity (so that, with no error, Gamma = g exactly: J^T p holds only
        # the task part of it), posture stiffness and damping, on the arm joints (and, with
        # a torque-controlled base, a velocity loop on the base's).
        has_posture = self._posture_port.HasValue(context)
        if has_posture:
            post = self._posture_port.Eval(context)
            ps = self._post
            Gamma0 = -g.null_stiffness * post[ps.k] * (q - post[ps.q_d])
            Gamma0 -= g.null_damping * (v - post[ps.v_d])
        else:
            Gamma0 = -g.null_damping * v
        Gamma0 += grav
        limit_push = None
        if g.joint_limit_stiffness > 0.0 and g.joint_limit_margin_rad > 0.0:
            low, high = self._limit_band
            depth = np.minimum(q - low, 0.0) + np.maximum(q - high, 0.0)
            limit_push = np.zeros(n)
            arm = self._arm
            limit_push[arm] = -g.joint_limit_stiffness * depth[arm]
            Gamma0 += limit_push
        base = self._base
        if self._base_torque:
            e_b = v[base].copy()
            if has_posture:
                # The velocity law's dq0 = (k > 0) v_d - k (q - q_d) on the base's joints.
                k_b = post[ps.k][base]
                e_b -= (k_b > 0.0) * post[ps.v_d][base]
                e_b += k_b * (q[base] - post[ps.q_d][base])
            Gamma0[base] = grav[base] - g.base_null_rate * np.diag(M)[base] * e_b
        else:
            # A velocity joint keeps only its gravity (zero on a planar base), so that with
            # no error Gamma = J^T p + N^T g = g; the rest of its null-space torque would
            # never be applied.
            Gamma0[base] = grav[base]
        Gamma = np.zeros(n)
        Gamma[j] = osf.torque_command(J_j, F, terms.N, Gamma0[j])
        # What of the joint-limit potential reaches the arm's joints through N^T.
        limit_torque = 0.0
        if limit_push is not None:
            reached = np.zeros(n)
            reached[j] = terms.N.T @ limit_push[j]
            limit_torque = float(np.abs(reached[self._arm]).max())
        joint_ff = 0.0
        if comp.joint:
            # The speed the joints are commanded to move at when the velocity controller's
            # command is connected: it knows a reversal before the encoders do, and does
            # not flip with their noise near rest.
            v_ff = (
                self._joint_velocity_port.Eval(context)[self._arm]
                if comp.use_command and self._joint_velocity_port.HasValue(context)
                else v[self._arm]
            )
            tau_ff = -friction_torque(
                v_ff, comp.joint_model, include_viscous=False, table=self._friction_table
            )
            Gamma[self._arm] += tau_ff
            joint_ff = float(np.abs(tau_ff).max())
        tau_cmd = Gamma[self._arm]
        tau_sat, saturated = osf.saturate(tau_cmd, self._effort_limits, validate=False)
        # Torque-rate limit: at most one step per tick from the torque now applied.
        tau_prev = context.get_discrete_state(self._torque_index).get_value()
        tau = np.clip(tau_sat, tau_prev - self._torque_step, tau_prev + self._torque_step)
        rate_limited = tau != tau_sat
        # Anti-windup: an axis's integral is held where a torque it drives is at its effort
        # limit the way its growth would push: integrating on would only wind up. (Not on the
        # rate limit: it binds for single ticks, e.g. when the joint friction feed-forward
        # flips sign near zero speed, and the torque catches up the next tick.)
        held = np.zeros(6, dtype=bool)
        if in_contact and R6_WF is not None and saturated.any():
            delta = integral - integral_before
            # d(arm torque) / d(integral): the integral enters F* as -ki * integral, in F.
            sens = (J_j.T @ (terms.Lambda @ R6_WF))[self._arm_rows] * -self._ki_wrench
            push = sens * delta
            excess = tau_cmd - tau_sat
            # A joint counts for an axis if the axis moves its torque by at least a tenth of
            # the most it moves any joint's, each as a fraction of the joint's effort limit.
            share = np.abs(sens) / self._effort_limits[:, None]
            relevant = share >= 0.1 * share.max(axis=0)
            held = force_axes & (
                (saturated[:, None] & relevant & (push * excess[:, None] > 0)).any(axis=0)
            )
            if held.any():
                integral = np.where(held, integral_before, integral)
        # Jbar and N over all the joints for the tick; a locked base gets no share of either.
        if self._base_locked:
            Jbar = np.zeros((n, 6))
            Jbar[j] = terms.Jbar
            N = np.zeros((n, n))
            N[self._joints_block] = terms.N
        else:
            Jbar, N = terms.Jbar, terms.N

        diag = np.concatenate(
            [
                e_p,
                e_R,
                error_F,
                [1.0 if in_contact else 0.0, terms.eigenvalues[0], 1.0 if terms.floored else 0.0],
                saturated,
                self._zero1,
                [joint_ff, surface_ff, float(rate_limited.sum())],
                held,
                [1.0 if accel_clipped else 0.0, ramp, cop, edge, 1.0 if bounded else 0.0],
                [limit_torque],
            ]
        )
        tick = np.concatenate(
            [q, p_WT, R_WT.reshape(9), V_WT, J.reshape(-1), Jbar.reshape(-1), N.reshape(-1)]
        )  # fmt: skip
        discrete_state.set_value(self._torque_index, tau)
        discrete_state.set_value(self._diag_index, diag)
        discrete_state.set_value(self._tick_index, tick)
        discrete_state.set_value(self._integral_index, integral)
        discrete_state.set_value(
            self._contact_index,
            np.concatenate(
                [
                    [
                        1.0 if in_contact else 0.0,
                        0.0 if in_contact else above_s,
                        contact_state[2] + g.period_s if in_contact else 0.0,
                        ramp_start,
                    ],
                    anchor,
                    [edge_cut if in_contact else 0.0, anchor_age],
                ]
            ),
        )
        discrete_state.set_value(self._gamma_index, Gamma)


def diagnostics_index(name: str) -> int:
    """Index of a named entry in the built-in robot's ``diagnostics`` output (for any robot:
    :meth:`OsfTorqueController.diagnostics_index`)."""
    return DIAGNOSTICS.index(name)
