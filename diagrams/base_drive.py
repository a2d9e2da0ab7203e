"""The Nomad XR4000's onboard drive: what the base's own computer does with the velocity
commands it receives over the network from the arm's computer, and what the floor does to it.

How the real base executes a velocity command, from Nomadic's GPL client as kept in CARMEN
(read in LCAD-UFES/carmen_lcad, ``src/base/xr4000_base/``):

- ``i200m.c: I200M_SetAxes``: an axis in ``N_AXIS_VELOCITY`` mode is sent as a move to a
  far target (0x7fffffff or 0x80000000 by the sign of the speed) at speed |DesiredSpeed|
  with the axis ``Acceleration``: the motor controller ramps its trajectory velocity at that
  acceleration and its position servo tracks the trajectory (``I200M_GetAxes`` reads back
  both ``TrajectoryVelocity`` and ``ActualVelocity``). ``N_AXIS_STOP`` is speed 0 at
  acceleration 1000.
- ``xr4000.h``: XR4000_MAX_TV 1500 mm/s, XR4000_MAX_RV 500 mrad/s, XR4000_T_ACCEL
  1500 mm/s^2, XR4000_R_ACCEL 5000 mrad/s^2 (software settings of the driver).
- ``Nclient.h: struct N_Timer``: ``long Timeout; /* Limp timeout value in msec. */``, set
  by ``N_SetTimer``. CARMEN never sets it (``robot_client.c`` only stores it), and its daemon
  (``xr4000.c: main``) re-sends the last velocity and calls ``N_ResetMotionTimer`` every
  0.1 s whether or not a new command arrived. No default value is given anywhere there.

This module models that executor as one Python system (:class:`BaseDrive`: watchdog plus
acceleration ramp, the "trajectory velocity") and Drake primitives for the floor's
disturbance; the drive's servo is the plant's own PD on the base joints, tracking the
trajectory [q_ref; v_ref] with the gains of a lag_s time constant (:func:`drive_servo_gains`)
and finite force (:func:`apply_drive_limits`).
"""

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from pydrake import symbolic
from pydrake.common import RandomDistribution, RandomGenerator
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import (
    BasicVector,
    Context,
    Diagram,
    DiagramBuilder,
    DiscreteValues,
    InputPort,
    LeafSystem,
    OutputPort,
)
from pydrake.systems.primitives import (
    LinearSystem,
    Multiplexer,
    RandomSource,
    SymbolicVectorSystem,
)

from mobile_osf.controllers import time_windows
from mobile_osf.controllers.base_velocity_servo import BASE_DOF, BaseServoConfig, servo_step
from mobile_osf.controllers.checks import Config, is_real, rng
from mobile_osf.controllers.force_sensor import low_pass_coefficient

BASE_JOINT_NAMES = ("x", "y", "theta")
"""The base's joints in model instance ``nomad_xr4000`` (models/nomad_xr4000.sdf)."""

_SEED_LIMIT = 2**32
"""RandomSource is seeded through a RandomGenerator (a 32-bit Mersenne twister)."""


def _require(ok: bool, name: str, valid: str, value: object) -> None:
    if not ok:
        raise ValueError(f"{name} must be {valid}, got {value!r}")


@dataclass(kw_only=True)
class BaseDriveConfig(Config, prefix="base_drive"):
    """Settings of the XR4000's onboard drive (:class:`BaseDrive`, :func:`add_base_drive`,
    :func:`add_base_disturbance`, :func:`apply_drive_limits`). Each field's range is
    declared beside it (:func:`mobile_osf.controllers.checks.rng`); ``validate(prefix)``
    checks them and the watchdog against the tick. The ramp's caps share the ranges of
    BaseServoConfig, whose settings they become (:meth:`servo_config`)."""

    # Tick of the base computer's command handling and trajectory ramp, s, in (0, 1].
    # Modelling choice: the project's 200 Hz base rate; the controller's rate is not
    # sourced (CARMEN's daemon only re-sends every 0.1 s).
    period_s: float = rng(0.005, low=0, low_open=True, high=1, unit="s")
    # Translational acceleration of the ramp (2-norm of (xdot, ydot)), m/s^2, in (0, 100].
    # CARMEN xr4000.h XR4000_T_ACCEL = 1500 mm/s^2.
    accel_mps2: float = rng(1.5, low=0, low_open=True, high=100, unit="m/s^2")
    # Yaw acceleration of the ramp, rad/s^2, in (0, 100]. CARMEN XR4000_R_ACCEL =
    # 5000 mrad/s^2.
    yaw_accel_radps2: float = rng(5.0, low=0, low_open=True, high=100, unit="rad/s^2")
    # Cap on the translational speed (2-norm), m/s, in (0, 10]. CARMEN XR4000_MAX_TV =
    # 1500 mm/s (carmen_xr4000_set_velocity clamps each axis, and only from above;
    # servo_step caps the norm, keeping the direction).
    max_speed_mps: float = rng(1.5, low=0, low_open=True, high=10, unit="m/s")
    # Cap on the yaw rate, rad/s, in (0, 10]. CARMEN XR4000_MAX_RV = 500 mrad/s (the notes'
    # software limit; carmen_xr4000_set_velocity in xr4000_control.c actually clamps rv
    # with XR4000_MAX_TV, i.e. 1.5 rad/s).
    max_yaw_rate_radps: float = rng(0.5, low=0, low_open=True, high=10, unit="rad/s")
    # Time constant of the drive's velocity loop tracking the ramped velocity, s, in (0, 1]:
    # the plant's PD base actuators get kd = M_ii / lag_s (M_ii the robot's inertia on that
    # joint at the start pose), so the base lags its setpoint by lag_s and yields to forces
    # (the arm's reaction, the floor) in the same measure. Modelling choice
    # (hardware-realism notes: 20-100 ms, not sourced).
    lag_s: float = rng(0.05, low=0, low_open=True, high=1, unit="s")
    # Watchdog: with no NEW command for this long the target velocity becomes zero and the
    # base brakes along its ramp until a new command arrives; s, in (0, 3600] and >=
    # period_s, or inf to disable (an hour: past any run; inf says "off" plainly).
    # Modelling choice: CARMEN has the limp timeout in ms (Nclient.h N_Timer) but sets no
    # value; its daemon resets the motion timer every 0.1 s, so a timeout must be longer
    # than that; 0.5 s is five such intervals.
    limp_timeout_s: float = rng(0.5, low=0, low_open=True, high=3600, unit="s", inf_ok=True)
    # Effort limit of each translational base actuator (x, y), N, in (0, 1e5]. Modelling
    # choice: about 2.9 m/s^2 on the ~210 kg robot, twice the ramp, leaving margin for
    # the disturbance.
    drive_force_N: float = rng(600.0, low=0, low_open=True, high=1e5, unit="N")
    # Effort limit of the yaw actuator (theta), N m, in (0, 1e5]. Modelling choice.
    drive_torque_Nm: float = rng(150.0, low=0, low_open=True, high=1e5, unit="N m")
    # Standard deviation of the caster-scrub / wheel-slip force on each of x and y at the
    # base speed disturbance_speed_mps, N, in [0, 1e4] (0 turns it off). Modelling choice.
    disturbance_force_std_N: float = rng(20.0, low=0, high=1e4, unit="N")
    # Standard deviation of the disturbance moment about the yaw axis at that speed, N m,
    # in [0, 1e4]. Modelling choice.
    disturbance_torque_std_Nm: float = rng(5.0, low=0, high=1e4, unit="N m")
    # Casters scrub and wheels slip only while rolling: the disturbance scales with the
    # wheel speed |(xdot, ydot)| + 0.3 m |thetadot| (0.3 m: the footprint radius), reaching
    # the stds above at this speed, m/s, in (0, 10]. Zero at rest. Modelling choice.
    disturbance_speed_mps: float = rng(0.2, low=0, low_open=True, high=10, unit="m/s")
    # Cutoff of the disturbance's first-order low-pass, Hz, in (0, 1e4] and below the
    # Nyquist frequency of the disturbance's sample period (checked by
    # add_base_disturbance). Modelling choice.
    disturbance_bandwidth_hz: float = rng(5.0, low=0, low_open=True, high=1e4, unit="Hz")
    # Seed of the disturbance, integer in [0, 2**32): the same seed gives the same force.
    seed: int = rng(0, low=0, high=_SEED_LIMIT, high_open=True)

    def _cross_checks(self) -> None:
        """The watchdog against the tick (each field already in its range)."""
        if self.limp_timeout_s < self.period_s:
            raise ValueError(
                f"limp_timeout_s must be >= period_s ({self.period_s:g} s), or inf to disable "
                f"the watchdog, got {self.limp_timeout_s!r}"
            )

    def servo_config(self) -> BaseServoConfig:
        """The ramp's caps as the :func:`servo_step` settings."""
        return BaseServoConfig(
            period_s=self.period_s,
            max_speed_mps=self.max_speed_mps,
            max_accel_mps2=self.accel_mps2,
            max_yaw_rate_radps=self.max_yaw_rate_radps,
            max_yaw_accel_radps2=self.yaw_accel_radps2,
        )


def timeout_ticks(config: BaseDriveConfig) -> float:
    """Ticks without a new command after which the watchdog trips: limp_timeout_s / period_s
    rounded up (a timeout between ticks is noticed at the next tick); inf if disabled."""
    if math.isinf(config.limp_timeout_s):
        return math.inf
    # The margin keeps 0.5 / 0.005 = 100.00000000000001 from becoming 101.
    return float(math.ceil(config.limp_timeout_s / config.period_s - 1e-9))


class BaseDrive(LeafSystem):
    """The XR4000's command executor: limp-timeout watchdog and acceleration ramp.

    .. pydrake_system::

        name: BaseDrive
        input_ports:
        - velocity_command
        - command_sequence
        output_ports:
        - desired_state
        - velocity_reference
        - watchdog_tripped
        - watchdog_trips

    ``velocity_command`` (3): [xdot m/s, ydot m/s, thetadot rad/s] in world (the base's
    joint velocities; the XR4000's "Global" axis mode). ``command_sequence`` (1): a counter
    from the network link that changes whenever a new command message arrives; a tick that
    sees a value different from the last one seen (initially 0) counts as a new command. If
    the port is not connected every tick counts as a new command (a perfect link).

    Every ``period_s`` (offset 0): the watchdog counts ticks since the last new command;
    after ``limp_timeout_s`` of none (:func:`timeout_ticks`) it trips and the target
    velocity becomes zero until a new command arrives, otherwise the target is the current
    command. The setpoint then moves towards the target by one :func:`servo_step` (speed
    caps, then acceleration caps; a non-finite command counts as zero). Outputs:

    - ``desired_state`` (6): [q_ref; v_ref], the trajectory the drive's position servo
      tracks (the plant's base PD actuators take it): q_ref integrates v_ref from the start
      pose (:meth:`set_initial_position`), as the XR4000's move-to-a-far-target does, and
      moves on at v_ref between ticks (a function of time, no feedthrough from the inputs);
    - ``velocity_reference`` (3): v_ref, the ramped, capped setpoint (CARMEN's "trajectory
      velocity"), world frame, same units as the command;
    - ``watchdog_tripped`` (1): 1.0 from the tick the watchdog trips until a new command
      arrives, else 0.0;
    - ``watchdog_trips`` (1): how many times it has tripped (ticks where it went from 0 to
      1).

    ``stall_windows_s``: windows ``(start, end)`` of simulated time (an injected
    ``base_stall``, :mod:`mobile_osf.diagrams.faults`) in which the speed caps are 0: the
    target velocity is zero, as when the watchdog trips, and the base brakes along its
    ramp and stands until the window ends.

    The trajectory is discrete state, so no output feeds an input through; all start at
    zero (q_ref at :meth:`set_initial_position`'s pose); the watchdog timer
    starts at zero at t = 0, as if a command had just arrived.
    """

    def __init__(
        self, config: BaseDriveConfig, *, stall_windows_s: tuple[tuple[float, float], ...] = ()
    ) -> None:
        super().__init__()
        config.validate()
        self._stalls = time_windows.windows(stall_windows_s, "stall_windows_s")
        self._servo_config = config.servo_config().validate()
        self._timeout_ticks = timeout_ticks(config)
        self._command_port = self.DeclareVectorInputPort(name="velocity_command", size=BASE_DOF)
        self._sequence_port = self.DeclareVectorInputPort(name="command_sequence", size=1)
        # [q_ref; v_ref]: the trajectory position and velocity.
        self._trajectory_state = self.DeclareDiscreteState(2 * BASE_DOF)
        self._tripped_state = self.DeclareDiscreteState(1)
        self._trips_state = self.DeclareDiscreteState(1)
        # [last command_sequence seen, ticks since the last new command].
        self._watchdog_state = self.DeclareDiscreteState(2)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=config.period_s, offset_sec=0.0, update=self._update
        )
        self._period_s = float(config.period_s)
        # The motor controller interpolates its trajectory between ticks: q_ref moves on at
        # v_ref in between, not in 5-10 ms steps (through the servo's kp a staircase would
        # be a sawtooth force on the base).
        self._desired_state_port = self.DeclareVectorOutputPort(
            name="desired_state",
            size=2 * BASE_DOF,
            calc=self._calc_desired_state,
            prerequisites_of_calc={
                self.time_ticket(),
                self.discrete_state_ticket(self._trajectory_state),
            },
        )
        self._velocity_port = self.DeclareVectorOutputPort(
            name="velocity_reference",
            size=BASE_DOF,
            calc=self._calc_velocity_reference,
            prerequisites_of_calc={self.discrete_state_ticket(self._trajectory_state)},
        )
        self._tripped_port = self.DeclareStateOutputPort(
            name="watchdog_tripped", state_index=self._tripped_state
        )
        self._trips_port = self.DeclareStateOutputPort(
            name="watchdog_trips", state_index=self._trips_state
        )

    def set_initial_position(self, context: Context, q: ArrayLike) -> None:
        """Sets q_ref (3: x m, y m, theta rad), e.g. to the base's start pose, keeping v_ref."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (BASE_DOF,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q must be {BASE_DOF} finite numbers, got {q!r}")
        state = context.get_mutable_discrete_state(self._trajectory_state)
        state.SetFromVector(np.concatenate((q, state.get_value()[BASE_DOF:])))

    def _calc_desired_state(self, context: Context, output: BasicVector) -> None:
        # On floats (the plant reads this at every step; numpy on six numbers costs several
        # times the arithmetic), the same operations as q_ref + since_tick v_ref.
        q0, q1, q2, v0, v1, v2 = (
            context.get_discrete_state(self._trajectory_state).get_value().tolist()
        )
        t = context.get_time()
        since_tick = t - self._period_s * math.floor(t / self._period_s + 1e-9)
        output.SetFromVector(
            [q0 + since_tick * v0, q1 + since_tick * v1, q2 + since_tick * v2, v0, v1, v2]
        )

    def _calc_velocity_reference(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(
            context.get_discrete_state(self._trajectory_state).get_value()[BASE_DOF:]
        )

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        last_sequence, ticks = context.get_discrete_state(self._watchdog_state).get_value()
        if self._sequence_port.HasValue(context):
            sequence = float(self._sequence_port.Eval(context)[0])
            fresh = sequence != last_sequence
        else:
            sequence, fresh = last_sequence, True
        ticks = 0.0 if fresh else ticks + 1.0
        tripped = ticks >= self._timeout_ticks
        stalled = bool(self._stalls) and time_windows.active(context.get_time(), self._stalls) >= 0
        target = np.zeros(BASE_DOF) if tripped or stalled else self._command_port.Eval(context)
        if tripped and context.get_discrete_state(self._tripped_state).GetAtIndex(0) < 0.5:
            trips = context.get_discrete_state(self._trips_state).GetAtIndex(0)
            discrete_state.set_value(self._trips_state, [trips + 1.0])
        x = context.get_discrete_state(self._trajectory_state).get_value()
        q_next, v_next, _ = servo_step(x[:BASE_DOF], x[BASE_DOF:], target, self._servo_config)
        discrete_state.set_value(self._trajectory_state, np.concatenate((q_next, v_next)))
        discrete_state.set_value(self._tripped_state, [1.0 if tripped else 0.0])
        discrete_state.set_value(self._watchdog_state, [sequence, ticks])


@dataclass(frozen=True)
class BaseDriveHandles:
    """What :func:`add_base_drive` added and the ports to wire."""

    # The executor (its watchdog_tripped output is there too).
    drive: BaseDrive
    # BaseDrive's velocity_command input (3, world).
    velocity_command: InputPort
    # BaseDrive's command_sequence input (1); leave unconnected for a perfect link.
    command_sequence: InputPort
    # [q_ref (3); v_ref (3)] for plant.get_desired_state_input_port(base).
    desired_state: OutputPort


def add_base_drive(
    builder: DiagramBuilder,
    config: BaseDriveConfig,
    *,
    name_prefix: str = "base_drive",
    stall_windows_s: tuple[tuple[float, float], ...] = (),
) -> BaseDriveHandles:
    """Adds the XR4000's drive, :class:`BaseDrive` named ``name_prefix`` (stalled in
    ``stall_windows_s``). Its trajectory [q_ref; v_ref] is the plant's base desired state;
    the drive's servo is the plant's own PD on the base joints, with the gains of
    :func:`drive_servo_gains` (set by the station), so its lag also sets how far the base
    yields to forces."""
    config.validate()
    drive = builder.AddNamedSystem(name_prefix, BaseDrive(config, stall_windows_s=stall_windows_s))
    return BaseDriveHandles(
        drive=drive,
        velocity_command=drive.GetInputPort("velocity_command"),
        command_sequence=drive.GetInputPort("command_sequence"),
        desired_state=drive.GetOutputPort("desired_state"),
    )


def drive_servo_gains(
    inertia_diagonal: ArrayLike, config: BaseDriveConfig
) -> tuple[np.ndarray, np.ndarray]:
    """(kp, kd), 3 each (x, y: N/m, N s/m; theta: N m/rad, N m s/rad), of the drive's
    servo on each base joint, from the robot's joint-space inertia M_ii there (kg, kg m^2):
    kd = M_ii / lag_s and kp = M_ii / (4 lag_s)^2. The velocity then follows the
    trajectory with a time constant of about lag_s (the fast pole, 1.07 lag_s) and the
    position error decays over about 15 lag_s (the slow pole): a position servo that holds
    a still base against steady forces (20 N moves a 185 kg base 4 mm at 50 ms), as the
    XR4000's does, rather than a velocity loop that lets it creep."""
    config.validate()
    inertia = np.asarray(inertia_diagonal, dtype=np.float64)
    if inertia.shape != (BASE_DOF,) or not np.all(np.isfinite(inertia) & (inertia > 0)):
        raise ValueError(f"inertia_diagonal must be {BASE_DOF} finite numbers > 0, got {inertia!r}")
    return inertia / (4.0 * config.lag_s) ** 2, inertia / config.lag_s


CASTER_RADIUS_M = 0.3
"""Footprint radius of the XR4000 (SPEC): yaw turns the casters at this radius."""


def disturbance_pole(config: BaseDriveConfig, period_s: float) -> float:
    """The pole a = exp(-2 pi f_c h) of the disturbance's low-pass ``y+ = a y + (1 - a) u``;
    also the lag-1 autocorrelation of its output."""
    return 1.0 - low_pass_coefficient(config.disturbance_bandwidth_hz, period_s)


def add_base_disturbance(
    builder: DiagramBuilder,
    config: BaseDriveConfig,
    *,
    base_state: OutputPort,
    period_s: float = 0.001,
    name_prefix: str = "base_disturbance",
) -> OutputPort:
    """Adds the floor's disturbance on the base and returns its output port: the generalized
    force [Fx N, Fy N, Mz N m] on the base joints x, y, theta (world X, world Y, yaw), for
    the caller to add into the plant's applied generalized force.

    A Gaussian RandomSource (``name_prefix_noise``, unit variance, a new sample every
    ``period_s``) drives a discrete first-order low-pass (``name_prefix_filter``) at
    ``disturbance_bandwidth_hz``. With pole a (:func:`disturbance_pole`) the filter
    ``x+ = a x + (1 - a) k u`` has var(x) = (1 - a) k^2 / (1 + a) for white unit-variance
    u, so k = sqrt((1 + a) / (1 - a)) makes x unit-variance; its output matrix C =
    diag(force std, force std, torque std) is the gain, so the output has the configured
    standard deviations at the base speed ``disturbance_speed_mps``. ``name_prefix_speed``
    (a SymbolicVectorSystem, C++) then scales it by the wheel speed read from
    ``base_state`` (the plant's base [q; v], 6): ``(|(xdot, ydot)| + 0.3 |thetadot|) /
    disturbance_speed_mps``, so a base at rest feels nothing.

    The seed is not applied here: RandomSource takes it through its context, so call
    :func:`seed_base_disturbance` on every new context (otherwise the noise follows the
    RandomSource's per-process instance seed and ignores ``config.seed``).
    """
    config.validate()
    _require(
        is_real(period_s) and math.isfinite(period_s) and period_s > 0,
        "period_s",
        "a finite number > 0 s",
        period_s,
    )
    nyquist = 0.5 / period_s
    _require(
        config.disturbance_bandwidth_hz < nyquist,
        "base_drive.disturbance_bandwidth_hz",
        f"below the Nyquist frequency {nyquist:g} Hz of period_s",
        config.disturbance_bandwidth_hz,
    )
    noise = builder.AddNamedSystem(
        f"{name_prefix}_noise",
        RandomSource(
            distribution=RandomDistribution.kGaussian,
            num_outputs=BASE_DOF,
            sampling_interval_sec=period_s,
        ),
    )
    a = disturbance_pole(config, period_s)
    k = math.sqrt((1.0 + a) / (1.0 - a))
    std = np.diag(
        [
            config.disturbance_force_std_N,
            config.disturbance_force_std_N,
            config.disturbance_torque_std_Nm,
        ]
    )
    identity = np.eye(BASE_DOF)
    low_pass = builder.AddNamedSystem(
        f"{name_prefix}_filter",
        LinearSystem(
            A=a * identity,
            B=(1.0 - a) * k * identity,
            C=std,
            D=np.zeros((BASE_DOF, BASE_DOF)),
            time_period=period_s,
        ),
    )
    builder.Connect(noise.get_output_port(), low_pass.get_input_port())
    u = symbolic.MakeVectorVariable(BASE_DOF + 2 * BASE_DOF, "u")
    force, v = u[:BASE_DOF], u[BASE_DOF + 3 :]
    wheel_speed = symbolic.sqrt(v[0] * v[0] + v[1] * v[1]) + CASTER_RADIUS_M * symbolic.abs(v[2])
    scaled = [force[i] * wheel_speed / config.disturbance_speed_mps for i in range(BASE_DOF)]
    inputs = builder.AddNamedSystem(f"{name_prefix}_inputs", Multiplexer([BASE_DOF, 2 * BASE_DOF]))
    speed = builder.AddNamedSystem(
        f"{name_prefix}_speed", SymbolicVectorSystem(input=u, output=scaled)
    )
    builder.Connect(low_pass.get_output_port(), inputs.GetInputPort("u0"))
    builder.Connect(base_state, inputs.GetInputPort("u1"))
    builder.Connect(inputs.get_output_port(), speed.get_input_port())
    return speed.get_output_port()


def seed_base_disturbance(
    diagram: Diagram,
    root_context: Context,
    config: BaseDriveConfig,
    *,
    name_prefix: str = "base_disturbance",
) -> None:
    """Seeds the disturbance that :func:`add_base_disturbance` put in ``diagram`` (its
    direct subsystems) in ``root_context`` from ``config.seed``: the RandomSource through
    ``SetRandomContext`` with a RandomGenerator of that seed (pydrake 1.58 does not bind
    ``RandomSource.set_fixed_seed``), and the filter state with a unit-variance draw of the
    same seed, so the force is stationary from t = 0 rather than rising from zero.
    """
    config.validate()
    noise: RandomSource = diagram.GetSubsystemByName(f"{name_prefix}_noise")
    low_pass: LinearSystem = diagram.GetSubsystemByName(f"{name_prefix}_filter")
    noise.SetRandomContext(
        noise.GetMyMutableContextFromRoot(root_context), RandomGenerator(int(config.seed))
    )
    x0 = np.random.Generator(np.random.Philox(key=int(config.seed))).standard_normal(BASE_DOF)
    low_pass.GetMyMutableContextFromRoot(root_context).SetDiscreteState(x0)


def apply_drive_limits(
    plant: MultibodyPlant, base_instance: ModelInstanceIndex, config: BaseDriveConfig
) -> None:
    """Sets the effort limits of the base actuators (x, y: drive_force_N; theta:
    drive_torque_Nm). The plant clamps its PD servos' output at these limits, so the
    drive force is finite. Must precede ``plant.Finalize()``."""
    config.validate()
    if plant.is_finalized():
        raise ValueError("apply_drive_limits must be called before plant.Finalize()")
    limits = {"x": config.drive_force_N, "y": config.drive_force_N}
    limits["theta"] = config.drive_torque_Nm
    found = set()
    # GetJointActuatorIndices(instance) is empty before Finalize, so filter all of them.
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        name = actuator.joint().name()
        if actuator.model_instance() != base_instance or name not in limits:
            continue
        actuator.set_effort_limit(limits[name])
        found.add(name)
    missing = [name for name in BASE_JOINT_NAMES if name not in found]
    if missing:
        raise ValueError(
            f"model instance {plant.GetModelInstanceName(base_instance)!r} has no actuator on "
            f"base joint(s) {', '.join(missing)}"
        )
