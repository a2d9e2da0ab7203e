"""The numeric core of one OsfTorqueController tick, compiled with numba.

:meth:`OsfTorqueController._update_reference` (numpy, with the helpers of
:mod:`mobile_osf.controllers.osf` and :mod:`mobile_osf.controllers.friction`) is the
readable definition of the law. :func:`tick` computes the same numbers from the same Drake
results in one compiled call: the controller keeps the Drake calls in Python and hands their
arrays, the tick's inputs and its previous state to :func:`tick`, which overwrites the
controller's six state groups in place (views of a scratch DiscreteValues). The test
tests/test_osf_kernel.py holds the two paths to 1e-10 on random states, references,
wrenches and contact states.

Why: each numpy call on a 6- or 9-vector costs about a microsecond of interpreter and
dispatch overhead whatever its size, and a tick makes a few hundred of them; compiled, the
whole tick's arithmetic costs a few microseconds. The solve (Cholesky) and the 6 x 6
eigendecomposition (tridiagonal QL) are written out here rather than called from
np.linalg: in the running diagram the LAPACK calls through OpenBLAS cost 20-30 us (its
worker threads are woken for each call) where these loops cost 8-9 (so the kernel needs
numba alone, not scipy).

Compilation: the first call of a new process compiles the kernel (8-11 s on this project's
2-core machines), unless numba's on-disk cache already has it: ``cache=True`` writes it
(about 1 MB) to the ``__pycache__`` folder next to this file, or, where that folder cannot
be written (a read-only site-packages), to numba's user-wide cache (``~/.cache/numba``);
the environment variable ``NUMBA_CACHE_DIR`` overrides both. Loading the cached kernel
takes about 0.25 s (and importing numba 0.2 s). Where no cache folder can be written at
all, the kernel compiles in memory in every process (a warning says so).
``MOBILE_OSF_COMPILED=0`` makes the controllers use the numpy reference instead (see
:func:`mobile_osf.controllers.compiled.compiled_default`).

Conventions as in :mod:`mobile_osf.controllers.osf` (spatial vectors [rotational;
translational], matrices as Drake returns them). Every floating-point operation that is
elementwise in the reference is done here in the same order (numba does not contract or
reorder them: no fastmath), so those agree to the last bit; the matrix products, the solve
and the eigendecomposition round differently, by about 1e-15 relative (1e-12 where the
singularity floor amplifies it).
"""

import math
import os
import warnings

import numba
import numpy as np

from mobile_osf.controllers.layouts import TaskReference

_uncached: list[str] = []


def _jit(function):
    """``numba.njit`` with the on-disk cache, or without it where numba finds no folder it
    can write (it raises at decoration then): the kernel still works, compiled per process."""
    options = {"error_model": "numpy", "fastmath": False}
    try:
        return numba.njit(cache=True, **options)(function)
    except RuntimeError as e:  # "cannot cache function ...: no locator available for file"
        if not _uncached:
            warnings.warn(
                f"mobile_osf: numba finds no writable cache folder ({e}); the OSF kernel is "
                "compiled in every process (set NUMBA_CACHE_DIR to a writable folder)",
                RuntimeWarning,
                stacklevel=2,
            )
        _uncached.append(function.__name__)
        return numba.njit(cache=False, **options)(function)


# --- Parameter vector: the controller's constants, packed once at construction ----------

_SCALARS = (
    "num_joints",  # n, the robot's joints (ControllerPlant.num_joints)
    "num_torque",  # na, its torque-controlled joints
    "num_law",  # nj, the joints the law runs on: n, or na with a locked base
    "base_locked",  # 1.0: the law runs on the torque-controlled joints alone
    "base_torque",  # 1.0: the velocity joints take Gamma too (null-space torques on them)
    "base_null_rate",
    "period_s",
    "kp",  # wn^2
    "kv",  # 2 zeta wn
    "eig_floor",
    "task_length_m",
    "max_task_accel_mps2",
    "max_angular_accel",  # max_task_accel_mps2 / task_length_m
    "contact_on_N",
    "contact_off_N",
    "contact_debounce_s",
    "force_ramp_s",
    "approach_speed_mps",
    "approach_accel_mps2",
    "search_depth_m",
    "search_gain",  # osf_torque_controller.SEARCH_GAIN, 1/s
    "pad_radius_m",
    "edge_trust",  # osf_torque_controller.EDGE_TRUST
    "edge_release",  # period_s / osf_torque_controller.EDGE_RELEASE_S
    "search_hold_s",  # osf_torque_controller.SEARCH_HOLD_S
    "edge_armed",  # osf_torque_controller.EDGE_ARMED
    "edge_start_m",  # edge_start * pad_radius_m
    "edge_width_m",  # (edge_end - edge_start) * pad_radius_m
    "null_stiffness",
    "null_damping",
    "joint_limit_stiffness",  # 0 when joint_limit_margin_rad is 0 (the potential off)
    "joint_ff",  # 1.0: joint friction feed-forward on
    "surface_ff",  # 1.0: tool-surface friction feed-forward on
    "mu_hat",
    "surface_smoothing2",  # surface_smoothing_mps ** 2
    "coulomb_scale",
    "stiction_minus_1",  # stiction_ratio - 1
    "stribeck_velocity_radps",
    "smoothing_radps",
)
_FIXED_VECTORS = (
    ("kp_wrench", 6),
    ("ki_wrench", 6),
    ("kv_wrench", 6),
    ("integral_limit", 6),
)
# The robot's vectors, after the fixed part, each sized by n, na or nj ("n", "na", "nj");
# their offsets are runtime (scalars "at_<name>"), so one compiled kernel serves any robot.
_ROBOT_VECTORS = (
    ("law_index", "nj"),  # the law's k-th joint: its index in q
    ("arm_index", "na"),  # the i-th torque-controlled joint: its index in q
    ("arm_in_law", "na"),  # the i-th torque-controlled joint: its row among the law's joints
    ("law_row", "n"),  # a joint of q: its row among the law's joints, -1 if not in the law
    ("is_base", "n"),  # a joint of q: 1.0 if velocity-controlled
    ("damping", "n"),
    ("effort_limits", "na"),
    ("torque_step", "na"),
    ("coulomb_positive", "na"),
    ("coulomb_negative", "na"),
    ("gear_sign", "na"),
    ("limit_band_low", "n"),  # lower position limit + joint_limit_margin_rad
    ("limit_band_high", "n"),  # upper position limit - joint_limit_margin_rad
)
_SCALARS = _SCALARS + tuple(f"at_{name}" for name, _ in _ROBOT_VECTORS)


def _offsets(fields):
    out, start = {}, 0
    for name, size in fields:
        out[name] = start
        start += size
    return out, start


P, FIXED_SIZE = _offsets([(name, 1) for name in _SCALARS] + list(_FIXED_VECTORS))
"""Offset of each scalar and fixed-size vector in the parameter vector, and the size of that
part; the robot's vectors follow it (their offsets are the ``at_<name>`` scalars)."""


def robot_offsets(n: int, na: int, nj: int) -> tuple[dict[str, int], int]:
    """Offsets of the robot's vectors in the parameter vector of a robot with n joints, na
    torque-controlled, the law on nj; and the vector's whole size."""
    sizes = {"n": n, "na": na, "nj": nj}
    out, size = _offsets([(name, sizes[kind]) for name, kind in _ROBOT_VECTORS])
    return {name: FIXED_SIZE + offset for name, offset in out.items()}, FIXED_SIZE + size


# Module-level integer constants are frozen into the compiled code.
_NUM_JOINTS = P["num_joints"]
_NUM_TORQUE = P["num_torque"]
_NUM_LAW = P["num_law"]
_BASE_TORQUE = P["base_torque"]
_BASE_NULL_RATE = P["base_null_rate"]
_PERIOD = P["period_s"]
_KP = P["kp"]
_KV = P["kv"]
_EIG_FLOOR = P["eig_floor"]
_LENGTH = P["task_length_m"]
_MAX_ACCEL = P["max_task_accel_mps2"]
_MAX_ANGULAR = P["max_angular_accel"]
_ON = P["contact_on_N"]
_OFF = P["contact_off_N"]
_DEBOUNCE = P["contact_debounce_s"]
_RAMP = P["force_ramp_s"]
_APPROACH_SPEED = P["approach_speed_mps"]
_APPROACH_ACCEL = P["approach_accel_mps2"]
_SEARCH_DEPTH = P["search_depth_m"]
_SEARCH_GAIN = P["search_gain"]
_PAD_RADIUS = P["pad_radius_m"]
_EDGE_TRUST = P["edge_trust"]
_EDGE_RELEASE = P["edge_release"]
_SEARCH_HOLD = P["search_hold_s"]
_EDGE_ARMED = P["edge_armed"]
_EDGE_START = P["edge_start_m"]
_EDGE_WIDTH = P["edge_width_m"]
_NULL_K = P["null_stiffness"]
_NULL_D = P["null_damping"]
_LIMIT_K = P["joint_limit_stiffness"]
_JOINT_FF = P["joint_ff"]
_SURFACE_FF = P["surface_ff"]
_MU_HAT = P["mu_hat"]
_SMOOTH2 = P["surface_smoothing2"]
_COULOMB_SCALE = P["coulomb_scale"]
_STICTION_M1 = P["stiction_minus_1"]
_STRIBECK = P["stribeck_velocity_radps"]
_SMOOTHING = P["smoothing_radps"]
_KP_W = P["kp_wrench"]
_KI_W = P["ki_wrench"]
_KV_W = P["kv_wrench"]
_INT_LIMIT = P["integral_limit"]
_AT_LAW_INDEX = P["at_law_index"]
_AT_ARM_INDEX = P["at_arm_index"]
_AT_ARM_IN_LAW = P["at_arm_in_law"]
_AT_LAW_ROW = P["at_law_row"]
_AT_IS_BASE = P["at_is_base"]
_AT_DAMPING = P["at_damping"]
_AT_EFFORT = P["at_effort_limits"]
_AT_STEP = P["at_torque_step"]
_AT_C_POS = P["at_coulomb_positive"]
_AT_C_NEG = P["at_coulomb_negative"]
_AT_G_SIGN = P["at_gear_sign"]
_AT_BAND_LOW = P["at_limit_band_low"]
_AT_BAND_HIGH = P["at_limit_band_high"]


def pack_params(
    gains,
    compensation,
    damping,
    effort_limits,
    torque_step,
    limit_band,
    *,
    torque_indices,
    velocity_indices,
    friction=None,
    base_locked: bool,
    base_torque: bool = False,
) -> np.ndarray:
    """The parameter vector of :func:`tick` (validated OsfGains and
    FrictionCompensationConfig, the model's joint damping (n), the torque joints' effort
    limits (na), the largest torque change per tick (na, inf without a rate limit), the
    joint-limit potential's band (lower + margin, upper - margin; n each, infinite on
    unlimited joints), the indices in q of the torque- and the velocity-controlled joints
    (ControllerPlant.torque_indices, velocity_indices) and the torque joints' FrictionTable
    (None: no joint friction feed-forward, which must then be off))."""
    from mobile_osf.controllers.osf_torque_controller import (
        EDGE_ARMED,
        EDGE_RELEASE_S,
        EDGE_TRUST,
        SEARCH_GAIN,
        SEARCH_HOLD_S,
    )

    g, comp, model = gains, compensation, compensation.joint_model
    arm = np.asarray(torque_indices, dtype=np.int64)
    base = np.asarray(velocity_indices, dtype=np.int64)
    n, na = arm.size + base.size, arm.size
    if sorted(np.concatenate([arm, base]).tolist()) != list(range(n)):
        raise ValueError("torque_indices and velocity_indices must partition 0..n-1")
    if comp.joint and friction is None:
        raise ValueError("the joint friction feed-forward needs the robot's friction table")
    law = arm if base_locked else np.arange(n)
    nj = law.size
    law_row = np.full(n, -1.0)
    law_row[law] = np.arange(nj)
    is_base = np.zeros(n)
    is_base[base] = 1.0
    at, size = robot_offsets(n, na, nj)
    out = np.zeros(size)
    scalars = {
        "num_joints": n,
        "num_torque": na,
        "num_law": nj,
        "base_locked": 1.0 if base_locked else 0.0,
        "base_torque": 1.0 if base_torque else 0.0,
        "base_null_rate": g.base_null_rate,
        "period_s": g.period_s,
        "kp": g.kp,
        "kv": g.kv,
        "eig_floor": g.eig_floor,
        "task_length_m": g.task_length_m,
        "max_task_accel_mps2": g.max_task_accel_mps2,
        "max_angular_accel": g.max_task_accel_mps2 / g.task_length_m,
        "contact_on_N": g.contact_on_N,
        "contact_off_N": g.contact_off_N,
        "contact_debounce_s": g.contact_debounce_s,
        "force_ramp_s": g.force_ramp_s,
        "approach_speed_mps": g.approach_speed_mps,
        "approach_accel_mps2": g.approach_accel_mps2,
        "search_depth_m": g.search_depth_m,
        "search_gain": SEARCH_GAIN,
        "pad_radius_m": g.pad_radius_m,
        "edge_trust": EDGE_TRUST,
        "edge_release": g.period_s / EDGE_RELEASE_S,
        "search_hold_s": SEARCH_HOLD_S,
        "edge_armed": EDGE_ARMED,
        "edge_start_m": g.edge_start * g.pad_radius_m,
        "edge_width_m": (g.edge_end - g.edge_start) * g.pad_radius_m,
        "null_stiffness": g.null_stiffness,
        "null_damping": g.null_damping,
        "joint_limit_stiffness": (
            g.joint_limit_stiffness if g.joint_limit_margin_rad > 0.0 else 0.0
        ),
        "joint_ff": 1.0 if comp.joint else 0.0,
        "surface_ff": 1.0 if comp.surface else 0.0,
        "mu_hat": comp.mu_hat,
        "surface_smoothing2": comp.surface_smoothing_mps**2,
        "coulomb_scale": model.coulomb_scale,
        "stiction_minus_1": model.stiction_ratio - 1.0,
        "stribeck_velocity_radps": model.stribeck_velocity_radps,
        "smoothing_radps": model.smoothing_radps,
    }
    scalars.update({f"at_{name}": at[name] for name, _ in _ROBOT_VECTORS})
    assert tuple(scalars) == _SCALARS
    for name, value in scalars.items():
        out[P[name]] = float(value)
    fixed = {
        "kp_wrench": [g.kp_moment] * 3 + [g.kp_force] * 3,
        "ki_wrench": [g.ki_moment] * 3 + [g.ki_force] * 3,
        "kv_wrench": [g.kv_moment] * 3 + [g.kv_force] * 3,
        "integral_limit": [g.moment_integral_limit] * 3 + [g.force_integral_limit] * 3,
    }
    for name, size in _FIXED_VECTORS:
        value = np.asarray(fixed[name], dtype=np.float64)
        assert value.shape == (size,), name
        out[P[name] : P[name] + size] = value
    no_friction = np.zeros(na)
    robot = {
        "law_index": law,
        "arm_index": arm,
        "arm_in_law": law_row[arm],
        "law_row": law_row,
        "is_base": is_base,
        "damping": damping,
        "effort_limits": effort_limits,
        "torque_step": torque_step,
        "coulomb_positive": no_friction if friction is None else friction.coulomb_positive_Nm,
        "coulomb_negative": no_friction if friction is None else friction.coulomb_negative_Nm,
        "gear_sign": no_friction if friction is None else friction.motor_sign,
        # Finite stand-ins for the unlimited joints' infinite band: no joint reaches 1e300.
        "limit_band_low": np.clip(limit_band[0], -1e300, 1e300),
        "limit_band_high": np.clip(limit_band[1], -1e300, 1e300),
    }
    sizes = {"n": n, "na": na, "nj": nj}
    for name, kind in _ROBOT_VECTORS:
        value = np.asarray(robot[name], dtype=np.float64)
        assert value.shape == (sizes[kind],), name
        out[at[name] : at[name] + sizes[kind]] = value
    return out


def num_diagnostics(num_torque: int) -> int:
    """len(osf_torque_controller.diagnostic_names(num_torque)); checked there: 31 entries
    and one saturation flag per torque-controlled joint."""
    return 31 + num_torque


_REF = TaskReference.slices()
_R_P_WD = _REF["p_WD"].start
_R_R_WD = _REF["R_WD"].start
_R_V_WD = _REF["V_WD"].start
_R_A_WD = _REF["A_WD"].start
_R_POS_MASK = _REF["position_mask_W"].start
_R_WRENCH_D = _REF["wrench_d_F"].start
_R_MOTION_MASK = _REF["motion_mask_F"].start
_R_IN_TOOL = _REF["task_frame_is_tool"].start
_SMALL_VECTOR_NORM = 1e-8  # osf._SMALL_VECTOR_NORM


@_jit
def inputs_finite(x, wrench, ref):
    """True if the sum of every entry of the three vectors is finite (as the reference's
    ``math.isfinite(x.sum() + wrench.sum() + ref.sum())``)."""
    total = 0.0
    for value in x:
        total += value
    for value in wrench:
        total += value
    for value in ref:
        total += value
    return math.isfinite(total)


@_jit
def _matvec6(A, x, out):
    """out = A x for a 6 x 6 A (summed in column order, as every product here)."""
    for r in range(6):
        s = 0.0
        for k in range(6):
            s += A[r, k] * x[k]
        out[r] = s


@_jit
def _orientation_error(R_WA, R_WD, out):
    """osf.orientation_error(R_WA, R_WD) into out[0:3] (Shepperd's method)."""
    r = np.empty((3, 3))
    for i in range(3):
        for k in range(3):
            r[i, k] = R_WA[i, 0] * R_WD[k, 0] + R_WA[i, 1] * R_WD[k, 1] + R_WA[i, 2] * R_WD[k, 2]
    r00, r01, r02 = r[0, 0], r[0, 1], r[0, 2]
    r10, r11, r12 = r[1, 0], r[1, 1], r[1, 2]
    r20, r21, r22 = r[2, 0], r[2, 1], r[2, 2]
    trace = r00 + r11 + r22
    # The first of the largest (as Python's max over range(4) picks).
    k = 0
    best = trace
    if r00 > best:
        k, best = 1, r00
    if r11 > best:
        k, best = 2, r11
    if r22 > best:
        k = 3
    if k == 0:
        w = 0.5 * math.sqrt(max(1.0 + trace, 0.0))
        f = 0.25 / w
        vx, vy, vz = (r21 - r12) * f, (r02 - r20) * f, (r10 - r01) * f
    elif k == 1:
        vx = 0.5 * math.sqrt(max(1.0 + r00 - r11 - r22, 0.0))
        f = 0.25 / vx
        w, vy, vz = (r21 - r12) * f, (r01 + r10) * f, (r02 + r20) * f
    elif k == 2:
        vy = 0.5 * math.sqrt(max(1.0 - r00 + r11 - r22, 0.0))
        f = 0.25 / vy
        w, vx, vz = (r02 - r20) * f, (r01 + r10) * f, (r12 + r21) * f
    else:
        vz = 0.5 * math.sqrt(max(1.0 - r00 - r11 + r22, 0.0))
        f = 0.25 / vz
        w, vx, vy = (r10 - r01) * f, (r02 + r20) * f, (r12 + r21) * f
    if w < 0.0:
        w, vx, vy, vz = -w, -vx, -vy, -vz
    v_norm = math.sqrt(vx * vx + vy * vy + vz * vz)
    if v_norm < _SMALL_VECTOR_NORM:
        scale = 2.0 / w
    else:
        scale = 2.0 * math.atan2(v_norm, w) / v_norm
    out[0] = scale * vx
    out[1] = scale * vy
    out[2] = scale * vz


@_jit
def _cholesky_solve(M, J, X):
    """X = M^-1 J^T for a symmetric positive definite M (n x n) and J (6 x n), by Cholesky
    (M = L L^T): what osf_terms's np.linalg.solve computes, to rounding. Drake's mass
    matrix is SPD by construction; were it not, a pivot would be NaN and so the torque
    (which the saturation then zeroes and flags)."""
    n = M.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    for c in range(J.shape[0]):
        for i in range(n):  # L y = J^T[:, c]
            s = J[c, i]
            for k in range(i):
                s -= L[i, k] * X[k, c]
            X[i, c] = s / L[i, i]
        for i in range(n - 1, -1, -1):  # L^T x = y
            s = X[i, c]
            for k in range(i + 1, n):
                s -= L[k, i] * X[k, c]
            X[i, c] = s / L[i, i]


@_jit
def _symmetric_eigh(A, w, V):
    """Eigenvalues ``w`` (ascending) and orthonormal eigenvectors ``V`` (columns) of the
    symmetric A (n x n, read only): np.linalg.eigh's result to rounding (up to the signs
    and, for repeated eigenvalues, the basis of the vectors, which the recomposition
    V diag V^T does not see). Householder tridiagonalisation and the implicit QL
    algorithm, EISPACK's tred2 and tql2 as the public-domain JAMA library writes them
    (LAPACK's dsteqr is the same method). Written out rather than np.linalg.eigh: for
    6 x 6 it costs about 1 us, and inside the running diagram a LAPACK call through
    OpenBLAS cost 20-30 us (its worker threads are woken for each call)."""
    n = A.shape[0]
    e = np.zeros(n)
    for i in range(n):
        for j in range(n):
            V[i, j] = A[i, j]
    for j in range(n):
        w[j] = V[n - 1, j]
    # tred2: Householder reduction to tridiagonal form, V accumulating the transforms.
    for i in range(n - 1, 0, -1):
        scale = 0.0
        h = 0.0
        for k in range(i):
            scale += abs(w[k])
        if scale == 0.0:
            e[i] = w[i - 1]
            for j in range(i):
                w[j] = V[i - 1, j]
                V[i, j] = 0.0
                V[j, i] = 0.0
        else:
            for k in range(i):
                w[k] /= scale
                h += w[k] * w[k]
            f = w[i - 1]
            g = math.sqrt(h)
            if f > 0:
                g = -g
            e[i] = scale * g
            h = h - f * g
            w[i - 1] = f - g
            for j in range(i):
                e[j] = 0.0
            for j in range(i):
                f = w[j]
                V[j, i] = f
                g = e[j] + V[j, j] * f
                for k in range(j + 1, i):
                    g += V[k, j] * w[k]
                    e[k] += V[k, j] * f
                e[j] = g
            f = 0.0
            for j in range(i):
                e[j] /= h
                f += e[j] * w[j]
            hh = f / (h + h)
            for j in range(i):
                e[j] -= hh * w[j]
            for j in range(i):
                f = w[j]
                g = e[j]
                for k in range(j, i):
                    V[k, j] -= f * e[k] + g * w[k]
                w[j] = V[i - 1, j]
                V[i, j] = 0.0
        w[i] = h
    for i in range(n - 1):
        V[n - 1, i] = V[i, i]
        V[i, i] = 1.0
        h = w[i + 1]
        if h != 0.0:
            for k in range(i + 1):
                w[k] = V[k, i + 1] / h
            for j in range(i + 1):
                g = 0.0
                for k in range(i + 1):
                    g += V[k, i + 1] * V[k, j]
                for k in range(i + 1):
                    V[k, j] -= g * w[k]
        for k in range(i + 1):
            V[k, i + 1] = 0.0
    for j in range(n):
        w[j] = V[n - 1, j]
        V[n - 1, j] = 0.0
    V[n - 1, n - 1] = 1.0
    e[0] = 0.0
    # tql2: implicit QL iterations on the tridiagonal (w diagonal, e off-diagonal).
    for i in range(1, n):
        e[i - 1] = e[i]
    e[n - 1] = 0.0
    f = 0.0
    tst1 = 0.0
    eps = 2.0**-52
    for lo in range(n):
        tst1 = max(tst1, abs(w[lo]) + abs(e[lo]))
        m = lo
        while m < n:
            if abs(e[m]) <= eps * tst1:
                break
            m += 1
        if m > lo:
            it = 0
            while True:
                it += 1
                g = w[lo]
                p = (w[lo + 1] - g) / (2.0 * e[lo])
                r = math.hypot(p, 1.0)
                if p < 0:
                    r = -r
                w[lo] = e[lo] / (p + r)
                w[lo + 1] = e[lo] * (p + r)
                dl1 = w[lo + 1]
                h = g - w[lo]
                for i in range(lo + 2, n):
                    w[i] -= h
                f += h
                p = w[m]
                c = 1.0
                c2 = c
                c3 = c
                el1 = e[lo + 1]
                s = 0.0
                s2 = 0.0
                for i in range(m - 1, lo - 1, -1):
                    c3 = c2
                    c2 = c
                    s2 = s
                    g = c * e[i]
                    h = c * p
                    r = math.hypot(p, e[i])
                    e[i + 1] = s * r
                    s = e[i] / r
                    c = p / r
                    p = c * w[i] - s * g
                    w[i + 1] = h + s * (c * g + s * w[i])
                    for k in range(n):
                        h = V[k, i + 1]
                        V[k, i + 1] = s * V[k, i] + c * h
                        V[k, i] = c * V[k, i] - s * h
                p = -s * s2 * c3 * el1 * e[lo] / dl1
                e[lo] = s * p
                w[lo] = c * p
                if not (abs(e[lo]) > eps * tst1) or it > 60:  # (converges in 2-3)
                    break
        w[lo] = w[lo] + f
        e[lo] = 0.0
    for i in range(n - 1):  # sort ascending, the vectors along
        k = i
        p = w[i]
        for j in range(i + 1, n):
            if w[j] < p:
                k = j
                p = w[j]
        if k != i:
            w[k] = w[i]
            w[i] = p
            for j in range(n):
                p = V[j, i]
                V[j, i] = V[j, k]
                V[j, k] = p


@_jit
def _indices(params, at_offset, count):
    """The integer vector of ``count`` entries that ``params`` holds from the offset stored
    at ``params[at_offset]`` (pack_params' index vectors; is_base's 0.0 / 1.0 too)."""
    at = int(params[at_offset])
    out = np.empty(count, dtype=np.int64)
    for k in range(count):
        out[k] = int(params[at + k])
    return out


@_jit
def tick(
    x,
    wrench_W,
    ref,
    M,
    J,
    Jdot_v,
    bias,
    gravity_forces,
    X_WT,
    posture,
    has_posture,
    v_command,
    use_command,
    params,
    torque,
    diagnostics,
    osf_tick,
    integral,
    contact,
    gamma,
):
    """One tick of the law from Drake's results, on the controller's six state groups.

    For a robot of n joints, na of them torque-controlled (the sizes and the joint split are
    in ``params``): ``x`` [q; v] (2n), ``wrench_W`` (6) and ``ref`` (TaskReference) are the
    inputs, finite (see :func:`inputs_finite`); ``M`` (n x n) CalcMassMatrix, ``J`` (6 x n)
    CalcJacobianSpatialVelocity, ``Jdot_v`` (6) CalcBiasSpatialAcceleration's coefficients,
    ``bias`` (n) CalcBiasTerm, ``gravity_forces`` (n) CalcGravityGeneralizedForces,
    ``X_WT`` (3 x 4) the tool pose [R | p], all at ``x`` on the controller's model;
    ``posture`` (PostureReference of n, read if ``has_posture``); ``v_command`` (n, read if
    ``use_command``: the joint feed-forward then follows it); ``params``
    (:func:`pack_params`). The last six are the state groups (arm torque (na), diagnostics,
    osf tick, integral, contact, Gamma (n)): ``torque``, ``integral`` and ``contact`` are
    read as the state before the tick, then all six are overwritten with the state after it.
    """
    integral_before = integral.copy()
    contact_state = contact.copy()
    tau_prev = torque.copy()
    p = params
    n = int(p[_NUM_JOINTS])
    na = int(p[_NUM_TORQUE])
    nj = int(p[_NUM_LAW])
    # Which joints of q the law runs on (law), which take torque (arm), and back.
    law = _indices(p, _AT_LAW_INDEX, nj)
    arm = _indices(p, _AT_ARM_INDEX, na)
    arm_in_law = _indices(p, _AT_ARM_IN_LAW, na)
    law_row = _indices(p, _AT_LAW_ROW, n)
    is_base = _indices(p, _AT_IS_BASE, n) > 0
    at_damping = int(p[_AT_DAMPING])
    at_effort = int(p[_AT_EFFORT])
    at_step = int(p[_AT_STEP])
    at_band_low = int(p[_AT_BAND_LOW])
    at_band_high = int(p[_AT_BAND_HIGH])
    period = p[_PERIOD]

    q = x[:n]
    v = x[n:]
    # b: Coriolis/centrifugal plus the model's viscous joint damping; grav: g with
    # M qddot + b + g = Gamma.
    b = np.empty(n)
    grav = np.empty(n)
    for i in range(n):
        b[i] = bias[i] + p[at_damping + i] * v[i]
        grav[i] = -gravity_forces[i]
    R_WT = X_WT[:, :3]
    p_WT = X_WT[:, 3]
    V_WT = np.zeros(6)
    for r in range(6):
        s = 0.0
        for c in range(n):
            s += J[r, c] * v[c]
        V_WT[r] = s
    J_j = np.empty((6, nj))
    for r in range(6):
        for c in range(nj):
            J_j[r, c] = J[r, law[c]]
    M_j = np.empty((nj, nj))
    for r in range(nj):
        for c in range(nj):
            M_j[r, c] = M[law[r], law[c]]

    # osf.osf_terms: Lambda, Jbar, N, bounded through the length-scaled eigenvalues.
    Minv_JT = np.empty((nj, 6))
    _cholesky_solve(M_j, J_j, Minv_JT)
    JMJ = np.empty((6, 6))
    for r in range(6):
        for c in range(6):
            s = 0.0
            for k in range(nj):
                s += J_j[r, k] * Minv_JT[k, c]
            JMJ[r, c] = s
    length = p[_LENGTH]
    svec = np.array([length, length, length, 1.0, 1.0, 1.0])
    scaled = np.empty((6, 6))
    SS = np.empty((6, 6))
    for r in range(6):
        for c in range(6):
            SS[r, c] = svec[r] * svec[c]
            scaled[r, c] = 0.5 * (JMJ[r, c] + JMJ[c, r]) * SS[r, c]
    eigenvalues = np.empty(6)
    V = np.empty((6, 6))
    _symmetric_eigh(scaled, eigenvalues, V)
    eig_floor = p[_EIG_FLOOR]
    floored = eigenvalues[0] < eig_floor
    inv_eig = np.empty(6)
    for k in range(6):
        inv_eig[k] = 1.0 / max(eigenvalues[k], eig_floor)
    Lam = np.empty((6, 6))
    for r in range(6):
        for c in range(6):
            s = 0.0
            for k in range(6):
                s += (V[r, k] * inv_eig[k]) * V[c, k]
            Lam[r, c] = s * SS[r, c]
    Jbar = np.empty((nj, 6))
    for r in range(nj):
        for c in range(6):
            s = 0.0
            for k in range(6):
                s += Minv_JT[r, k] * Lam[k, c]
            Jbar[r, c] = s
    Nj = np.empty((nj, nj))
    for r in range(nj):
        for c in range(nj):
            s = 0.0
            for k in range(6):
                s += Jbar[r, k] * J_j[k, c]
            Nj[r, c] = (1.0 if r == c else 0.0) - s

    # Selection matrices in world.
    mask = ref[_R_MOTION_MASK : _R_MOTION_MASK + 6]
    R_WF = np.eye(3)
    if ref[_R_IN_TOOL] > 0.5:
        for r in range(3):
            for c in range(3):
                R_WF[r, c] = R_WT[r, c]
    Omega = np.zeros((6, 6))
    for blk in range(2):
        o = 3 * blk
        for r in range(3):
            for c in range(3):
                s = 0.0
                for k in range(3):
                    s += (R_WF[r, k] * mask[o + k]) * R_WF[c, k]
                Omega[o + r, o + c] = s
    Omegabar = np.empty((6, 6))
    for r in range(6):
        for c in range(6):
            Omegabar[r, c] = (1.0 if r == c else 0.0) - Omega[r, c]

    # Motion PD (eq. 7), unit mass, world frame; velocity error and desired acceleration
    # masked like the position error.
    e_p = np.empty(3)
    for i in range(3):
        e_p[i] = ref[_R_POS_MASK + i] * (p_WT[i] - ref[_R_P_WD + i])
    R_WD = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            R_WD[r, c] = ref[_R_R_WD + 3 * r + c]
    e_R = np.empty(3)
    _orientation_error(R_WT, R_WD, e_R)
    kp = p[_KP]
    kv = p[_KV]
    F_motion = np.empty(6)
    for i in range(6):
        e_i = e_R[i] if i < 3 else e_p[i - 3]
        e_v = V_WT[i] - ref[_R_V_WD + i]
        a_d = ref[_R_A_WD + i]
        if i >= 3:
            e_v *= ref[_R_POS_MASK + i - 3]
            a_d *= ref[_R_POS_MASK + i - 3]
        F_motion[i] = a_d - kv * e_v - kp * e_i

    # Force PI (eq. 8) in the task frame F, with damping and anti-windup.
    force_axes = np.empty(6, dtype=np.bool_)
    translational = np.empty(6, dtype=np.bool_)
    any_force = False
    any_translational = False
    for i in range(6):
        force_axes[i] = mask[i] < 0.5
        translational[i] = force_axes[i] and i >= 3
        any_force = any_force or force_axes[i]
        any_translational = any_translational or translational[i]
    # integral (the output) holds integral_before until the PI step below.
    error_F = np.zeros(6)
    in_contact = True
    above_s = 0.0
    ramp = 1.0
    ramp_start = contact_state[3]
    contact_force = 0.0
    # The search bound's anchor (OsfTorqueController's contact state [4:11]).
    anchor = contact_state[4:11].copy()
    if not any_translational:  # no force axis pressing: no search to bound
        for i in range(7):
            anchor[i] = 0.0
    anchor_age = contact_state[12] if anchor[0] > 0.5 else 0.0
    # The edge rule's cut (1 - edge scale), held from the last tick in contact.
    edge_cut = contact_state[11] if contact_state[0] > 0.5 else 0.0
    cop = 0.0
    edge = 1.0
    bounded = False
    F_force = np.zeros(6)
    F_desired = np.zeros(6)
    wrench_d_F = ref[_R_WRENCH_D : _R_WRENCH_D + 6].copy()
    R6 = np.zeros((6, 6))
    if any_force:
        for r in range(3):
            for c in range(3):
                R6[r, c] = R_WF[r, c]
                R6[3 + r, 3 + c] = R_WF[r, c]
        wrench_F = np.empty(6)
        V_F = np.empty(6)
        for i in range(6):
            sw = 0.0
            sv = 0.0
            for k in range(6):
                sw += R6[k, i] * wrench_W[k]
                sv += R6[k, i] * V_WT[k]
            wrench_F[i] = sw
            V_F[i] = sv
        for i in range(6):
            error_F[i] = wrench_F[i] - wrench_d_F[i] if force_axes[i] else 0.0
        if any_translational:
            s = 0.0
            sd = 0.0
            sp = 0.0
            for i in range(3, 6):
                if translational[i]:
                    s += wrench_F[i] * wrench_F[i]
                    sd += wrench_d_F[i] * wrench_d_F[i]
                    sp += wrench_F[i] * wrench_d_F[i]
            # The force along the desired one (a pull, or the tool's inertia read as one,
            # is no contact); its magnitude when no force is desired.
            f_d_norm = math.sqrt(sd)
            contact_force = sp / f_d_norm if f_d_norm > 1e-9 else math.sqrt(s)
            if contact_state[0] > 0.5:
                in_contact = contact_force >= p[_OFF]
            else:
                above_s = contact_state[1] + period if contact_force >= p[_ON] else 0.0
                in_contact = contact_force >= p[_ON] and (above_s - period >= p[_DEBOUNCE] - 1e-12)
            if in_contact and contact_state[0] < 0.5:
                ramp_start = min(1.0, max(p[_ON], contact_force) / max(f_d_norm, 1e-9))
            if in_contact and p[_RAMP] > 0 and ramp_start < 1.0:
                t = min(1.0, contact_state[2] / p[_RAMP])
                ramp = ramp_start + (1.0 - ramp_start) * t * t * (3.0 - 2.0 * t)
                for i in range(6):
                    wrench_d_F[i] = wrench_d_F[i] * ramp
                for i in range(6):
                    error_F[i] = wrench_F[i] - wrench_d_F[i] if force_axes[i] else 0.0
            if in_contact and f_d_norm > 1e-9:
                # The pressing direction u (world), the anchor, and the centre of
                # pressure's distance |u x m| / f_n: the edge rule.
                u = np.zeros(3)
                for r in range(3):
                    su = 0.0
                    for c in range(3):
                        if translational[3 + c]:
                            su += R_WF[r, c] * ref[_R_WRENCH_D + 3 + c]
                    u[r] = su / f_d_norm
                c0 = u[1] * wrench_W[2] - u[2] * wrench_W[1]
                c1 = u[2] * wrench_W[0] - u[0] * wrench_W[2]
                c2 = u[0] * wrench_W[1] - u[1] * wrench_W[0]
                cop = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2) / max(contact_force, p[_ON], 1e-3)
                # Only with no moment axis, after the force ramp, for a setpoint of at
                # least contact_on_N.
                moment_axis = force_axes[0] or force_axes[1] or force_axes[2]
                if p[_PAD_RADIUS] > 0 and not moment_axis and ramp >= 1.0 and f_d_norm >= p[_ON]:
                    # Updated only at a force of at least EDGE_TRUST of the setpoint as
                    # scaled so far (and contact_off_N), else held; the cut rises at once and
                    # falls at most period / EDGE_RELEASE_S per tick.
                    asked = p[_EDGE_TRUST] * f_d_norm * (1.0 - edge_cut)
                    if contact_force >= max(p[_OFF], asked):
                        t = min(1.0, max(0.0, (cop - p[_EDGE_START]) / p[_EDGE_WIDTH]))
                        edge_cut = max(t * t * (3.0 - 2.0 * t), edge_cut - p[_EDGE_RELEASE])
                else:
                    edge_cut = 0.0
                # The anchor, armed only while the edge rule has cut by EDGE_ARMED or more.
                anchor[0] = 1.0 if edge_cut >= p[_EDGE_ARMED] else 0.0
                anchor_age = 0.0
                for r in range(3):
                    anchor[1 + r] = p_WT[r]
                    anchor[4 + r] = u[r]
                edge = 1.0 - edge_cut  # 1 with the rule off: the cut is 0 then
                if edge < 1.0:
                    for i in range(6):
                        wrench_d_F[i] = wrench_d_F[i] * edge
                    for i in range(6):
                        error_F[i] = wrench_F[i] - wrench_d_F[i] if force_axes[i] else 0.0
        # osf.force_pi_step.
        for i in range(6):
            if in_contact:
                limit = p[_INT_LIMIT + i]
                integral[i] = min(max(integral_before[i] + error_F[i] * period, -limit), limit)
            else:
                integral[i] = 0.0
        F_force_F = np.empty(6)
        if in_contact:
            for i in range(6):
                value = -p[_KP_W + i] * error_F[i] - p[_KI_W + i] * integral[i]
                value -= p[_KV_W + i] * V_F[i]
                F_force_F[i] = value if force_axes[i] else 0.0
            R6_wd = np.empty(6)
            _matvec6(R6, wrench_d_F, R6_wd)
            _matvec6(Omegabar, R6_wd, F_desired)
        else:
            # Approach: force axes track a bounded speed along the desired force; moment
            # axes hold the reference orientation before first contact, and after a lost
            # contact (ramp_start > 0) only damp their rotation (no snap back).
            held = ramp_start > 0.0
            v_approach = np.zeros(6)
            for i in range(3, 6):
                v_approach[i] = p[_APPROACH_SPEED] * np.sign(wrench_d_F[i])
            if anchor[0] > 0.5:
                # The search after a contact lost over an edge, bounded to search_depth_m
                # past the anchor along its direction u; a desired force turned away from u
                # or none (a commanded lift-off) clears the anchor, and it expires
                # SEARCH_HOLD_S after the loss.
                v_W = np.zeros(3)
                along = 0.0
                offset = np.empty(3)
                for r in range(3):
                    sv = 0.0
                    for c in range(3):
                        if translational[3 + c]:
                            sv += R_WF[r, c] * v_approach[3 + c]
                    v_W[r] = sv
                    along += sv * anchor[4 + r]
                    offset[r] = p_WT[r] - anchor[1 + r]
                # The depth along the force axes only.
                offset_F = np.empty(3)
                for c in range(3):
                    sf = 0.0
                    for r in range(3):
                        sf += R_WF[r, c] * offset[r]
                    offset_F[c] = sf if translational[3 + c] else 0.0
                depth = 0.0
                for r in range(3):
                    sd = 0.0
                    for c in range(3):
                        sd += R_WF[r, c] * offset_F[c]
                    depth += sd * anchor[4 + r]
                anchor_age += period
                if along <= 0.0 or anchor_age > p[_SEARCH_HOLD] + 1e-9:
                    for i in range(7):
                        anchor[i] = 0.0
                    anchor_age = 0.0
                elif p[_SEARCH_DEPTH] > 0:
                    allowed = max(0.0, p[_SEARCH_GAIN] * (p[_SEARCH_DEPTH] - depth))
                    if allowed < along:
                        bounded = True
                        for r in range(3):
                            v_W[r] += (allowed - along) * anchor[4 + r]
                        for c in range(3):
                            sv = 0.0
                            for r in range(3):
                                sv += R_WF[r, c] * v_W[r]
                            v_approach[3 + c] = sv
            for i in range(6):
                a_approach = -p[_KV_W + i] * (V_F[i] - v_approach[i])
                if p[_APPROACH_ACCEL] > 0:
                    a_approach = min(max(a_approach, -p[_APPROACH_ACCEL]), p[_APPROACH_ACCEL])
                F_force_F[i] = a_approach if translational[i] else 0.0
            for i in range(6):
                s = 0.0
                for k in range(6):
                    m = F_motion[k]
                    if held and k < 3:
                        m += kp * e_R[k]
                    s += R6[k, i] * m
                F_force_F[i] += s if (force_axes[i] and not translational[i]) else 0.0
        _matvec6(R6, F_force_F, F_force)

    # mu = Jbar^T b - Lambda Jdot_v, p = Jbar^T g (osf.operational_bias, _gravity).
    mu = np.empty(6)
    pg = np.empty(6)
    for r in range(6):
        sb = 0.0
        sg = 0.0
        for k in range(nj):
            sb += Jbar[k, r] * b[law[k]]
            sg += Jbar[k, r] * grav[law[k]]
        sl = 0.0
        for k in range(6):
            sl += Lam[r, k] * Jdot_v[k]
        mu[r] = sb - sl
        pg[r] = sg
    # The motion part of F*, bounded per block; the force axes' part added after.
    F_star = np.empty(6)
    _matvec6(Omega, F_motion, F_star)
    accel_clipped = False
    for blk in range(2):
        o = 3 * blk
        limit = p[_MAX_ANGULAR] if blk == 0 else p[_MAX_ACCEL]
        norm = math.sqrt(F_star[o] * F_star[o] + F_star[o + 1] * F_star[o + 1]
                         + F_star[o + 2] * F_star[o + 2])  # fmt: skip
        if norm > limit:
            for k in range(3):
                F_star[o + k] *= limit / norm
            accel_clipped = True
    for r in range(6):
        F_star[r] = F_star[r] + F_force[r]
    F = np.empty(6)
    _matvec6(Lam, F_star, F)
    for r in range(6):
        F[r] = F[r] + mu[r] + pg[r] + F_desired[r]
    surface_ff = 0.0
    if p[_SURFACE_FF] > 0.5 and in_contact and any_translational:
        # Pad-surface friction along the desired tangential velocity, mu_hat |F_n|.
        v_t = np.empty(3)
        for r in range(3):
            s = 0.0
            for k in range(3):
                s += Omega[3 + r, 3 + k] * ref[_R_V_WD + 3 + k]
            v_t[r] = s
        speed2 = v_t[0] * v_t[0] + v_t[1] * v_t[1] + v_t[2] * v_t[2]
        scale = p[_MU_HAT] * contact_force / math.sqrt(speed2 + p[_SMOOTH2])
        for r in range(3):
            F[3 + r] += scale * v_t[r]
        surface_ff = scale * math.sqrt(speed2)

    # Null space: gravity, posture stiffness and damping, on the arm joints only (with a
    # torque-controlled base, a velocity loop on the base's joints).
    base_torque = p[_BASE_TORQUE] > 0.5
    Gamma0 = np.empty(n)
    null_k = p[_NULL_K]
    null_d = p[_NULL_D]
    limit_k = p[_LIMIT_K]
    limit_push = np.zeros(n)
    for i in range(n):
        if has_posture:
            value = -null_k * posture[2 * n + i] * (q[i] - posture[i])
            value -= null_d * (v[i] - posture[n + i])
        else:
            value = -null_d * v[i]
        value += grav[i]
        if not is_base[i] and limit_k > 0.0:
            depth = min(q[i] - p[at_band_low + i], 0.0) + max(q[i] - p[at_band_high + i], 0.0)
            limit_push[i] = -limit_k * depth
            value += limit_push[i]
        if is_base[i]:
            # A velocity joint keeps only its gravity (zero on a planar base), so that with
            # no error Gamma = J^T p + N^T g = g; the rest of its null-space torque would
            # never be applied.
            value = grav[i]
            if base_torque:
                e_b = v[i]
                if has_posture:
                    k_i = posture[2 * n + i]
                    e_b += k_i * (q[i] - posture[i]) - (posture[n + i] if k_i > 0.0 else 0.0)
                value += -p[_BASE_NULL_RATE] * M[i, i] * e_b
        Gamma0[i] = value
    Gamma = np.zeros(n)
    for r in range(nj):
        s = 0.0
        for k in range(6):
            s += J_j[k, r] * F[k]
        s0 = 0.0
        for k in range(nj):
            s0 += Nj[k, r] * Gamma0[law[k]]
        Gamma[law[r]] = s + s0
    # What of the joint-limit potential reaches the arm's joints through N^T.
    limit_torque = 0.0
    if limit_k > 0.0:
        for r in range(nj):
            if is_base[law[r]]:
                continue
            s0 = 0.0
            for k in range(nj):
                s0 += Nj[k, r] * limit_push[law[k]]
            if abs(s0) > limit_torque:
                limit_torque = abs(s0)
    joint_ff = 0.0
    if p[_JOINT_FF] > 0.5:
        # friction.friction_torque(v, model, include_viscous=False), negated.
        at_c_pos = int(p[_AT_C_POS])
        at_c_neg = int(p[_AT_C_NEG])
        at_g_sign = int(p[_AT_G_SIGN])
        for i in range(na):
            vi = v_command[arm[i]] if use_command else v[arm[i]]
            if p[at_g_sign + i] * vi >= 0.0:
                coulomb = p[at_c_pos + i] * p[_COULOMB_SCALE]
            else:
                coulomb = p[at_c_neg + i] * p[_COULOMB_SCALE]
            ratio = vi / p[_STRIBECK]
            level = coulomb * (1.0 + p[_STICTION_M1] * math.exp(-(ratio * ratio)))
            tau_ff = level * math.tanh(vi / p[_SMOOTHING])
            Gamma[arm[i]] += tau_ff
            # The largest |tau_ff|, NaN if any is (as numpy's max).
            magnitude = abs(tau_ff)
            if i == 0 or magnitude > joint_ff or math.isnan(magnitude):
                joint_ff = magnitude

    # Saturation (osf.saturate: a non-finite entry becomes 0, flagged), then the rate limit.
    tau_cmd = np.empty(na)
    for i in range(na):
        tau_cmd[i] = Gamma[arm[i]]
    tau = np.empty(na)
    saturated = np.empty(na, dtype=np.bool_)
    rate_limited = np.empty(na, dtype=np.bool_)
    tau_sat = np.empty(na)
    any_limited = False
    num_rate_limited = 0
    for i in range(na):
        limit = p[at_effort + i]
        t_i = tau_cmd[i]
        if math.isfinite(t_i):
            saturated[i] = abs(t_i) > limit
            sat_i = min(max(t_i, -limit), limit)
        else:
            saturated[i] = True
            sat_i = min(max(0.0, -limit), limit)
        tau_sat[i] = sat_i
        step = p[at_step + i]
        tau[i] = min(max(sat_i, tau_prev[i] - step), tau_prev[i] + step)
        rate_limited[i] = tau[i] != sat_i
        if rate_limited[i]:
            num_rate_limited += 1
        any_limited = any_limited or saturated[i]
    # Anti-windup: hold an axis's integral where a torque it drives is at its effort limit
    # the way its growth would push (not on the rate limit: see _update_reference).
    held = np.zeros(6, dtype=np.bool_)
    if in_contact and any_force and any_limited:
        LR = np.empty((6, 6))
        for r in range(6):
            for c in range(6):
                s = 0.0
                for k in range(6):
                    s += Lam[r, k] * R6[k, c]
                LR[r, c] = s
        sens = np.empty((na, 6))
        for r in range(na):
            for c in range(6):
                s = 0.0
                for k in range(6):
                    s += J_j[k, arm_in_law[r]] * LR[k, c]
                sens[r, c] = s * -p[_KI_W + c]
        any_held = False
        for c in range(6):
            column_max = 0.0
            for r in range(na):
                column_max = max(column_max, abs(sens[r, c]) / p[at_effort + r])
            delta = integral[c] - integral_before[c]
            hit = False
            for r in range(na):
                limited = saturated[r]
                relevant = abs(sens[r, c]) / p[at_effort + r] >= 0.1 * column_max
                excess = tau_cmd[r] - tau_sat[r]
                if limited and relevant and (sens[r, c] * delta) * excess > 0:
                    hit = True
            held[c] = force_axes[c] and hit
            any_held = any_held or held[c]
        if any_held:
            for c in range(6):
                if held[c]:
                    integral[c] = integral_before[c]

    # Outputs.
    for i in range(na):
        torque[i] = tau[i]
    d = diagnostics
    for i in range(3):
        d[i] = e_p[i]
        d[3 + i] = e_R[i]
    for i in range(6):
        d[6 + i] = error_F[i]
    d[12] = 1.0 if in_contact else 0.0
    d[13] = eigenvalues[0]
    d[14] = 1.0 if floored else 0.0
    for i in range(na):
        d[15 + i] = 1.0 if saturated[i] else 0.0
    o = 15 + na  # after the saturation flags (one per torque joint)
    d[o] = 0.0
    d[o + 1] = joint_ff
    d[o + 2] = surface_ff
    d[o + 3] = float(num_rate_limited)
    for i in range(6):
        d[o + 4 + i] = 1.0 if held[i] else 0.0
    d[o + 10] = 1.0 if accel_clipped else 0.0
    d[o + 11] = ramp
    d[o + 12] = cop
    d[o + 13] = edge
    d[o + 14] = 1.0 if bounded else 0.0
    d[o + 15] = limit_torque
    # The tick (layouts.osf_tick_layout): q, p_WT, R_WT, V_WT, J, Jbar and N over all the
    # robot's joints in the order of q (a locked base gets no share of Jbar or N).
    out = osf_tick
    o = 0
    for i in range(n):
        out[o + i] = q[i]
    o += n
    for i in range(3):
        out[o + i] = p_WT[i]
    o += 3
    for r in range(3):
        for c in range(3):
            out[o + 3 * r + c] = R_WT[r, c]
    o += 9
    for i in range(6):
        out[o + i] = V_WT[i]
    o += 6
    for r in range(6):
        for c in range(n):
            out[o + n * r + c] = J[r, c]
    o += 6 * n
    for r in range(n):
        for c in range(6):
            out[o + 6 * r + c] = Jbar[law_row[r], c] if law_row[r] >= 0 else 0.0
    o += 6 * n
    for r in range(n):
        for c in range(n):
            inside = law_row[r] >= 0 and law_row[c] >= 0
            out[o + n * r + c] = Nj[law_row[r], law_row[c]] if inside else 0.0
    # integral already holds the new integral.
    contact[0] = 1.0 if in_contact else 0.0
    contact[1] = 0.0 if in_contact else above_s
    contact[2] = contact_state[2] + period if in_contact else 0.0
    contact[3] = ramp_start
    for i in range(7):
        contact[4 + i] = anchor[i]
    contact[11] = edge_cut if in_contact else 0.0
    contact[12] = anchor_age
    for i in range(n):
        gamma[i] = Gamma[i]


def recompile(functions) -> None:
    """Recompiles each compiled function of ``functions`` afresh (numba's recompile also
    empties its cache index, so its next call compiles and caches it again)."""
    for function in functions:
        if hasattr(function, "recompile"):
            function.recompile()


def any_cold(functions, recompiled: bool) -> bool:
    """True when the next call of one of ``functions`` will compile it: not loaded in this
    process, and no cache index on disk, one that this process just emptied (``recompiled``
    by a staleness guard) or no cache at all (an uncached kernel). False for plain Python
    functions (NUMBA_DISABLE_JIT)."""
    for function in functions:
        if getattr(function, "signatures", None) or not hasattr(function, "recompile"):
            continue
        if recompiled or function.__name__ in _uncached:
            return True
        try:
            if not os.path.exists(function._cache._cache_file._index_path):
                return True
        except AttributeError:
            return True
    return False


def cache_is_cold() -> bool:
    """True when the next call of :func:`tick` will compile it: a caller can say so before
    the ~10 s it takes."""
    return any_cold((tick,), _RECOMPILED)


# numba's cache is keyed on this file alone: constants imported from layouts.py are frozen
# into the cached code, and a change there alone would leave the old kernel running. The
# cached _frozen_layout returns them as compiled; when they differ from the imports now,
# every kernel function is recompiled (and re-cached).
_LAYOUT = (
    _R_P_WD, _R_R_WD, _R_V_WD, _R_A_WD, _R_POS_MASK, _R_WRENCH_D, _R_MOTION_MASK, _R_IN_TOOL,
)  # fmt: skip


@_jit
def _frozen_layout():
    return (
        _R_P_WD, _R_R_WD, _R_V_WD, _R_A_WD, _R_POS_MASK, _R_WRENCH_D, _R_MOTION_MASK, _R_IN_TOOL,
    )  # fmt: skip


def _recompile_if_stale() -> bool:
    """Recompiles the kernel if its cached constants are not the layouts' (True if so)."""
    if tuple(_frozen_layout()) == _LAYOUT:
        return False
    recompile((_frozen_layout, inputs_finite, _orientation_error, _cholesky_solve,
               _symmetric_eigh, _indices, tick))  # fmt: skip
    return True


_RECOMPILED = _recompile_if_stale()
