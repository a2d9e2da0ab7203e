"""The 200 Hz velocity half of the OSF: ``dq = Jbar dx + N dq0`` over all the robot's joints.

SPEC section 2, paper [3, eq. 4] in resolved-rate form. Only ``dq`` on the
velocity-controlled joints is acted on (for the PUMA on the XR4000, ``dq[0:3]``, through the
base velocity servo); the torque-controlled joints' entries are discarded because the 1 kHz
torque loop commands them.
"""

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from mobile_osf.controllers.checks import Config, rng
from mobile_osf.controllers.compiled import load_kernel
from mobile_osf.controllers.controller_plant import ControllerPlant
from mobile_osf.controllers.layouts import (
    TaskReference,
    osf_tick_layout,
    posture_layout,
)
from mobile_osf.controllers.osf import (
    TASK_DIM,
    orientation_error,
    osf_terms,
    selection_matrices,
)

BASE_INVERSES = ("dynamically_consistent", "pseudo_inverse", "none")


@dataclass(kw_only=True)
class VelocityControllerConfig(Config, prefix="velocity"):
    """Gains and rate of :class:`NullSpaceVelocityController`. Each field's range is
    declared beside it (:func:`mobile_osf.controllers.checks.rng`); ``validate(prefix)``
    checks them."""

    # Update period, s, in (0, 1]; 0.005 is the paper's 200 Hz base loop.
    period_s: float = rng(0.005, low=0.0, low_open=True, high=1.0, unit="s")
    # Resolved-rate gain on the tool position error, 1/s, in [0, 1e3] (0: feed-forward
    # only; far past the 200 Hz loop's stability at 1e3).
    kp_position: float = rng(10.0, low=0.0, high=1e3, unit="1/s")
    # Resolved-rate gain on the tool orientation error, 1/s, in [0, 1e3].
    kp_orientation: float = rng(10.0, low=0.0, high=1e3, unit="1/s")
    # The singularity bound passed to osf_terms, used only when Jbar and N are computed
    # here (no osf_tick connected): the characteristic length, m, in (0, 10], and the
    # largest operational mass, kg, in (0, 1e6]. The same defaults as OsfGains, so the
    # law does not change when the tick is absent.
    task_length_m: float = rng(0.1, low=0.0, low_open=True, high=10.0, unit="m")
    max_task_mass_kg: float = rng(1000.0, low=0.0, low_open=True, high=1e6, unit="kg")
    # How the task reaches the base, one of BASE_INVERSES (for ablation studies):
    # "dynamically_consistent", the paper's Jbar = A^-1 J^T Lambda and its N;
    # "pseudo_inverse", the task through the kinematic J+ = J^T (J J^T)^-1 instead of Jbar,
    # which weights a metre of base travel like a radian of a joint and ignores the inertia
    # (the same singularity bound, on S J J^T S), the posture still through the paper's N
    # (through I - J+ J the base would follow its ellipse only a third as far, and the
    # variant would shrink the disturbance instead of changing the task's inverse);
    # "none", uncoordinated: the base gets only its posture velocity (its path), no task
    # term, and the diagram runs the arm-only torque law that meets the base's motion as a
    # measured disturbance.
    base_inverse: str = rng("dynamically_consistent", choices=BASE_INVERSES)


def resolved_rate_command(
    *,
    p_WT: np.ndarray,
    R_WT: np.ndarray,
    Jbar: np.ndarray,
    N: np.ndarray,
    q: np.ndarray,
    task: np.ndarray,
    posture: np.ndarray,
    kp_position: float,
    kp_orientation: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The velocity law for one tick; returns ``(dq, e_R, e_p)``.

    ``task`` and ``posture`` are a TaskReference and a PostureReference vector. With
    ``e_R = orientation_error(R_WT, R_WD)`` and ``e_p = position_mask_W * (p_WT - p_WD)``
    (both in world), ``dx = Omega [w_d - kp_orientation e_R; v_d - kp_position e_p]``: the
    force-controlled axes get no velocity, the torque loop owns them. The null-space
    velocity ``dq0 = (k > 0) v_d - k (q - q_d)`` descends the posture potential and adds
    the posture trajectory's feed-forward.
    """
    s = _TASK
    R_WD = task[s["R_WD"]].reshape(3, 3)
    e_R = orientation_error(R_WT, R_WD)
    e_p = task[s["position_mask_W"]] * (p_WT - task[s["p_WD"]])
    V_WD = task[s["V_WD"]]
    dx_full = np.empty(TASK_DIM)
    dx_full[:3] = V_WD[:3] - kp_orientation * e_R
    dx_full[3:] = V_WD[3:] - kp_position * e_p
    R_WF = R_WT if task[s["task_frame_is_tool"]][0] > 0.5 else _IDENTITY_3
    # R_WF is a pose's rotation and the mask a checked reference's: no validation (it
    # was over half of this tick's cost).
    Omega, _ = selection_matrices(R_WF, task[s["motion_mask_F"]], validate=False)
    dx = Omega @ dx_full
    # velocity_command's law, dq = Jbar dx + N dq0, on arrays of known shapes.
    return Jbar @ dx + N @ posture_velocity(q, posture), e_R, e_p


def posture_velocity(q: np.ndarray, posture: np.ndarray) -> np.ndarray:
    """The null-space velocity ``dq0 = (k > 0) v_d - k (q - q_d)`` of a PostureReference
    (of ``len(q)`` joints)."""
    n = len(q)
    if len(posture) != 3 * n:
        raise ValueError(f"posture has {len(posture)} entries, a {n}-joint robot's has {3 * n}")
    k = posture[2 * n :]
    return (k > 0.0) * posture[n : 2 * n] - k * (q - posture[:n])


def pseudo_inverse(J: np.ndarray, *, eig_floor: float, length_m: float) -> np.ndarray:
    """``J+``, the kinematic pseudo-inverse, in place of ``Jbar``: ``Jbar`` with the identity
    for the inertia, so the same singularity bound applies and J+ is exact
    (``J^T (J J^T)^-1``) wherever that bound is not active."""
    return osf_terms(np.eye(J.shape[1]), J, eig_floor=eig_floor, length_m=length_m).Jbar


DIAGNOSTICS = [
    "position_error_m",  # |e_p|, m, masked world position error
    "orientation_error_rad",  # |e_R|, rad
    "nonfinite",  # 1 if this tick's inputs or result were not finite (command zeroed)
    "osf_tick_used",  # 1 if J, Jbar, N came from osf_tick, 0 if computed here
    "osf_tick_q_offset",  # max |q - q_tick| (m or rad), 0 when computed here
    "eig_floored",  # 1 if computed here and J A^-1 J^T was floored (near singular)
]
"""Layout of the ``diagnostics`` output of :class:`NullSpaceVelocityController`."""

_DIAG = {name: i for i, name in enumerate(DIAGNOSTICS)}
_TASK = TaskReference.slices()
_IDENTITY_3 = np.eye(3)


class NullSpaceVelocityController(LeafSystem):
    """Resolved-rate OSF velocity command for all the robot's joints, held between ticks.

    .. pydrake_system::

        name: NullSpaceVelocityController
        input_ports:
        - state
        - task_reference
        - posture_reference
        - osf_tick (optional)
        output_ports:
        - base_velocity
        - joint_velocity
        - diagnostics

    Sizes are the PUMA on the XR4000's (n = 9 joints, 3 velocity-controlled), then any
    robot's in terms of its ``controller_plant``:

    - ``state`` (18: 2n): ``[q; v]`` of the robot (the PUMA's ``[x, y, theta, q1..q6]``).
    - ``task_reference`` (40): ``layouts.TaskReference``, tool_tip pose, twist and masks.
    - ``posture_reference`` (27: 3n): ``layouts.posture_layout(n)``, ``q_d``, ``v_d``,
      ``k``.
    - ``osf_tick`` (216, optional): ``layouts.osf_tick_layout(n)`` from the torque
      controller's last 1 kHz tick. When it has a value, ``J``, ``Jbar``, ``N`` and the
      tool pose come from it (the OSF terms are computed once per tick, not once per
      consumer); otherwise they are computed here from the controller plant at the current
      ``q``. A tick whose ``R_WT`` is all zero (the publisher has not ticked yet) counts as
      no value.
    - ``base_velocity`` (3: the velocity joints'): ``dq`` on ``velocity_joints`` in that
      order (the PUMA's ``[xdot m/s, ydot m/s, thetadot rad/s]`` in world), for the base
      velocity servo.
    - ``joint_velocity`` (9: n): the full ``dq``, for logging (the torque joints' part is
      not applied).
    - ``diagnostics``: see :attr:`DIAGNOSTICS`.

    Periodic discrete update every ``config.period_s`` (offset 0); all outputs are state,
    so there is no direct feedthrough and they start at zero. If any input or the result
    is not finite, the command is zero and ``nonfinite`` is 1 for that tick. No speed
    cap here: the base servo caps speed and acceleration.

    ``compiled`` (default :func:`~mobile_osf.controllers.compiled.compiled_default`): True
    runs the ticks through ``osf_tick`` with the dynamically consistent inverse (every tick
    of a run but the first) as one numba-compiled call
    (:func:`~mobile_osf.controllers.tick_kernels.velocity_command`); every other path, and
    False, runs the numpy :meth:`_update_reference` (the kernel matches it to 1e-12,
    tests/test_null_space_velocity_controller.py).
    """

    DIAGNOSTICS = DIAGNOSTICS
    """Names of the ``diagnostics`` entries, in order."""

    def __init__(
        self,
        controller_plant: ControllerPlant,
        config: VelocityControllerConfig | None = None,
        *,
        compiled: bool | None = None,
    ) -> None:
        super().__init__()
        self._config = (config if config is not None else VelocityControllerConfig()).validate()
        plant = controller_plant.plant
        n = controller_plant.num_joints
        self._n = n
        self._base = controller_plant.velocity_indices
        self._zero = np.zeros(n)
        posture = posture_layout(n)
        tick = osf_tick_layout(n)
        self._tick_slices = tick.slices()
        self._plant = plant
        self._tool_tip = controller_plant.tool_tip
        self._world = plant.world_frame()
        self._p_TTo = np.zeros(3)
        # Scratch: the one object on self that changes during a simulation. It holds the
        # controller's base inertia and is overwritten with q at each tick, so nothing
        # read from it outlives the tick.
        self._scratch = controller_plant.context.Clone()

        self._state_port = self.DeclareVectorInputPort(name="state", size=2 * n)
        self._task_port = self.DeclareVectorInputPort(
            name="task_reference", size=TaskReference.size()
        )
        self._posture_port = self.DeclareVectorInputPort(
            name="posture_reference", size=posture.size()
        )
        self._osf_tick_port = self.DeclareVectorInputPort(name="osf_tick", size=tick.size())

        self._dq_index = self.DeclareDiscreteState(n)
        self._diagnostics_index = self.DeclareDiscreteState(len(DIAGNOSTICS))
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._config.period_s, offset_sec=0.0, update=self._update
        )
        self._base_velocity_port = self.DeclareVectorOutputPort(
            name="base_velocity",
            size=len(self._base),
            calc=self._calc_base_velocity,
            prerequisites_of_calc={self.discrete_state_ticket(self._dq_index)},
        )
        self._joint_velocity_port = self.DeclareStateOutputPort(
            name="joint_velocity", state_index=self._dq_index
        )
        self._diagnostics_port = self.DeclareStateOutputPort(
            name="diagnostics", state_index=self._diagnostics_index
        )
        # The compiled law covers the path through osf_tick with the dynamically
        # consistent inverse (every tick of a run but the first); the rest is numpy.
        kernel = load_kernel(compiled, "NullSpaceVelocityController")
        self._kernel = kernel
        if kernel is not None:
            self._params = kernel.velocity_params(
                n,
                self._config.kp_position,
                self._config.kp_orientation,
                self._tick_slices,
                _TASK,
            )
            self._kernel_applies = self._config.base_inverse == "dynamically_consistent"
            self._scratch_state = self.AllocateDiscreteVariables()
            self._scratch_views = (
                self._scratch_state.get_mutable_value(self._dq_index),
                self._scratch_state.get_mutable_value(self._diagnostics_index),
            )

    @property
    def config(self) -> VelocityControllerConfig:
        """The configuration this controller was built with."""
        return self._config

    def _osf_quantities(
        self, context: Context, q: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float, bool] | None:
        """``(p_WT, R_WT, Jbar, N, used_tick, q_offset, floored)``, or None if not finite;
        ``Jbar`` and ``N`` are those of ``config.base_inverse``."""
        tick = self._osf_tick_port.Eval(context) if self._osf_tick_port.HasValue(context) else None
        # An all-zero R_WT is no rotation: it is the publisher's initial state before its
        # first tick (at t = 0 both controllers update together and this one reads it).
        if tick is not None and not np.isfinite(tick).all():
            return None
        s, n = self._tick_slices, self._n
        if tick is not None and np.any(tick[s["R_WT"]]):
            p_WT = tick[s["p_WT"]]
            R_WT = tick[s["R_WT"]].reshape(3, 3)
            Jbar = tick[s["Jbar"]].reshape(n, TASK_DIM)
            N = tick[s["N"]].reshape(n, n)
            q_offset = float(np.abs(q - tick[s["q"]]).max())
            if self._config.base_inverse == "pseudo_inverse":
                Jbar = self._pseudo_inverse(tick[s["J"]].reshape(TASK_DIM, n))
            return p_WT, R_WT, Jbar, N, 1.0, q_offset, False
        plant, scratch = self._plant, self._scratch
        plant.SetPositions(scratch, q)
        M = plant.CalcMassMatrix(scratch)
        J = plant.CalcJacobianSpatialVelocity(
            scratch,
            JacobianWrtVariable.kV,
            self._tool_tip,
            self._p_TTo,
            self._world,
            self._world,
        )
        X_WT = plant.CalcRelativeTransform(scratch, self._world, self._tool_tip)
        terms = osf_terms(
            M,
            J,
            eig_floor=1.0 / self._config.max_task_mass_kg,
            length_m=self._config.task_length_m,
        )
        Jbar, N = terms.Jbar, terms.N
        if self._config.base_inverse == "pseudo_inverse":
            Jbar = self._pseudo_inverse(J)
        return (X_WT.translation(), X_WT.rotation().matrix(), Jbar, N, 0.0, 0.0, terms.floored)

    def _pseudo_inverse(self, J: np.ndarray) -> np.ndarray:
        return pseudo_inverse(
            J, eig_floor=1.0 / self._config.max_task_mass_kg, length_m=self._config.task_length_m
        )

    def _calc_command(self, context: Context) -> tuple[np.ndarray, np.ndarray]:
        """``(dq, diagnostics)`` for the current inputs; zeros and the flag if not finite."""
        diagnostics = np.zeros(len(DIAGNOSTICS))
        state = self._state_port.Eval(context)
        task = self._task_port.Eval(context)
        posture = self._posture_port.Eval(context)
        finite = np.isfinite(state).all() and np.isfinite(task).all()
        if not (finite and np.isfinite(posture).all()):
            diagnostics[_DIAG["nonfinite"]] = 1.0
            return self._zero.copy(), diagnostics
        q = state[: self._n]
        quantities = self._osf_quantities(context, q)
        if quantities is None:
            diagnostics[_DIAG["nonfinite"]] = 1.0
            return self._zero.copy(), diagnostics
        p_WT, R_WT, Jbar, N, used_tick, q_offset, floored = quantities
        dq, e_R, e_p = resolved_rate_command(
            p_WT=p_WT,
            R_WT=R_WT,
            Jbar=Jbar,
            N=N,
            q=q,
            task=task,
            posture=posture,
            kp_position=self._config.kp_position,
            kp_orientation=self._config.kp_orientation,
        )
        diagnostics[_DIAG["position_error_m"]] = np.linalg.norm(e_p)
        diagnostics[_DIAG["orientation_error_rad"]] = np.linalg.norm(e_R)
        diagnostics[_DIAG["osf_tick_used"]] = used_tick
        diagnostics[_DIAG["osf_tick_q_offset"]] = q_offset
        diagnostics[_DIAG["eig_floored"]] = 1.0 if floored else 0.0
        if self._config.base_inverse == "none":
            # Uncoordinated: the base follows its posture path alone; the arm is the torque
            # loop's (no arm command to log or to feed the friction feed-forward).
            dq = self._zero.copy()
            dq[self._base] = posture_velocity(q, posture)[self._base]
        if not np.isfinite(dq).all():
            diagnostics[_DIAG["nonfinite"]] = 1.0
            return self._zero.copy(), diagnostics
        return dq, diagnostics

    @property
    def compiled(self) -> bool:
        """True if the ticks through osf_tick run the compiled law, False for numpy."""
        return self._kernel is not None

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        kernel = self._kernel
        if kernel is not None and self._kernel_applies and self._osf_tick_port.HasValue(context):
            dq, diagnostics = self._scratch_views
            diagnostics[:] = 0.0
            status = kernel.velocity_command(
                self._state_port.Eval(context),
                self._task_port.Eval(context),
                self._posture_port.Eval(context),
                self._osf_tick_port.Eval(context),
                self._params,
                dq,
                diagnostics,
            )
            if status == kernel.VELOCITY_OK:
                discrete_state.SetFrom(self._scratch_state)
                return
        self._update_reference(context, discrete_state)

    def _update_reference(self, context: Context, discrete_state: DiscreteValues) -> None:
        """The tick in numpy (every path; the compiled law matches it on its own)."""
        dq, diagnostics = self._calc_command(context)
        discrete_state.get_mutable_vector(self._dq_index).set_value(dq)
        discrete_state.get_mutable_vector(self._diagnostics_index).set_value(diagnostics)

    def _calc_base_velocity(self, context: Context, output: BasicVector) -> None:
        dq = context.get_discrete_state(self._dq_index).get_value()
        output.SetFromVector(dq[self._base])
