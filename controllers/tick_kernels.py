"""The numeric cores of the other 1 kHz and 200 Hz ticks, compiled with numba.

Like :mod:`mobile_osf.controllers.osf_kernel` for the torque controller: each system keeps
its Drake calls in Python and hands their arrays to one compiled function here, which
writes the system's new state into numpy views of a scratch DiscreteValues. Each system's
numpy ``_update_reference`` stays the readable definition; the tests hold the kernel to it
(tests/test_force_sensor.py, tests/test_null_space_velocity_controller.py).

Why: in the running diagram the Python arithmetic of a tick runs about three times slower
than standalone (each plant step evicts the interpreter's working set from the caches), so
a sensor sample of ~60 lines of float arithmetic cost ~40 us a tick there against ~15 us
standalone; the same numbers in one compiled call cost what its Drake calls do. Compiled
on first use and cached on disk as the OSF kernel is (``osf_kernel._jit``);
``MOBILE_OSF_COMPILED=0`` runs the numpy references instead.

Every elementwise operation is done in the reference's order (no fastmath), so those agree
to the last bit; the 3 x 3 products are plain loops, where numpy's BLAS may round the last
bit differently.
"""

import inspect
import math
import zlib

import numpy as np

from mobile_osf.controllers import osf_kernel
from mobile_osf.controllers.osf_kernel import _jit, _orientation_error

# --- ForceSensor ------------------------------------------------------------------------

# Layout of the sensor's parameter vector (sensor_params).
_S_ALPHA, _S_MASS, _S_GZ_ONLY, _S_G = 0, 1, 2, 3  # g: 3
_S_COM = 6  # p_SoScm_S: 3
_S_TIP = 9  # p_SoTip_S: 3
_S_BIAS = 12  # 6
_S_STD = 18  # noise std: 6
_S_COUNT = 24  # count size per axis, 0: not counted: 6
_S_NOISY = 30  # 1.0: add the noise (any std > 0)
SENSOR_PARAMS = 31


def sensor_params(
    alpha: float,
    mass: float,
    g_W: np.ndarray,
    p_SoScm_S: np.ndarray,
    p_SoTip_S: np.ndarray,
    bias: np.ndarray,
    noise_std: np.ndarray,
    resolution: np.ndarray,
) -> np.ndarray:
    """The ForceSensor's constants packed for :func:`sensor_sample`."""
    p = np.zeros(SENSOR_PARAMS)
    p[_S_ALPHA], p[_S_MASS] = alpha, mass
    g = np.asarray(g_W, dtype=np.float64)
    p[_S_GZ_ONLY] = 1.0 if (g[0] == 0.0 and g[1] == 0.0) else 0.0
    p[_S_G : _S_G + 3] = g
    p[_S_COM : _S_COM + 3] = p_SoScm_S
    p[_S_TIP : _S_TIP + 3] = p_SoTip_S
    p[_S_BIAS : _S_BIAS + 6] = bias
    p[_S_STD : _S_STD + 6] = noise_std
    p[_S_COUNT : _S_COUNT + 6] = np.where(np.asarray(resolution) > 0, resolution, 0.0)
    p[_S_NOISY] = 1.0 if np.any(np.asarray(noise_std) > 0) else 0.0
    return p


@_jit
def sensor_sample(state, reaction, R_WS, params, noise, noise_row, out_filter, out_sensor, out_tip):
    """One ForceSensor sample (what ``ForceSensor._update_reference`` computes).

    ``state`` is the filter group [filtered (6); tick], ``reaction`` the weld's F_L6_Tool
    coefficients, ``R_WS`` the sensor's orientation, ``noise[noise_row]`` the sample's
    standard normal draws (any row when the noise std is zero). Writes the new filter group,
    ``wrench_sensor`` and ``wrench_tool_tip``."""
    alpha = params[_S_ALPHA]
    # raw = -F_L6_Tool; filtered += alpha (raw - filtered).
    for i in range(6):
        f = state[i]
        out_filter[i] = f + alpha * (-reaction[i] - f)
    out_filter[6] = state[6] + 1.0
    # The reported reading: whole counts of the filtered reading where counted (round half
    # to even, as np.round).
    reading = np.empty(6)
    for i in range(6):
        count = params[_S_COUNT + i]
        if count > 0.0:
            reading[i] = np.rint(out_filter[i] / count) * count
        else:
            reading[i] = out_filter[i]
    # The tool's weight about So in S: m g_S, g_S = R_WS^T g_W.
    mass = params[_S_MASS]
    if params[_S_GZ_ONLY] != 0.0:
        g_z = params[_S_G + 2]
        f0 = mass * (R_WS[2, 0] * g_z)
        f1 = mass * (R_WS[2, 1] * g_z)
        f2 = mass * (R_WS[2, 2] * g_z)
    else:
        g0, g1, g2 = params[_S_G], params[_S_G + 1], params[_S_G + 2]
        f0 = mass * (R_WS[0, 0] * g0 + R_WS[1, 0] * g1 + R_WS[2, 0] * g2)
        f1 = mass * (R_WS[0, 1] * g0 + R_WS[1, 1] * g1 + R_WS[2, 1] * g2)
        f2 = mass * (R_WS[0, 2] * g0 + R_WS[1, 2] * g1 + R_WS[2, 2] * g2)
    c0, c1, c2 = params[_S_COM], params[_S_COM + 1], params[_S_COM + 2]
    weight = (c1 * f2 - c2 * f1, c2 * f0 - c0 * f2, c0 * f1 - c1 * f0, f0, f1, f2)
    noisy = params[_S_NOISY] != 0.0
    for i in range(6):
        F = (weight[i] - reading[i]) + params[_S_BIAS + i]
        if noisy:  # on every axis, as the reference adds its noise vector
            F = F + params[_S_STD + i] * noise[noise_row, i]
        out_sensor[i] = F
    # About the tip, then both halves in world.
    m0, m1, m2 = out_sensor[0], out_sensor[1], out_sensor[2]
    g0, g1, g2 = out_sensor[3], out_sensor[4], out_sensor[5]
    t0, t1, t2 = params[_S_TIP], params[_S_TIP + 1], params[_S_TIP + 2]
    n0 = m0 - (t1 * g2 - t2 * g1)
    n1 = m1 - (t2 * g0 - t0 * g2)
    n2 = m2 - (t0 * g1 - t1 * g0)
    for i in range(3):
        out_tip[i] = R_WS[i, 0] * n0 + R_WS[i, 1] * n1 + R_WS[i, 2] * n2
        out_tip[3 + i] = R_WS[i, 0] * g0 + R_WS[i, 1] * g1 + R_WS[i, 2] * g2


# --- NullSpaceVelocityController --------------------------------------------------------

# Layout of the velocity law's parameter vector (velocity_params): scalars, then the
# offsets of the osf_tick and task_reference fields the law reads.
_V_N, _V_KP_POSITION, _V_KP_ORIENTATION = 0, 1, 2
_V_TICK_P, _V_TICK_R, _V_TICK_JBAR, _V_TICK_N, _V_TICK_Q = 3, 4, 5, 6, 7
_V_TASK_R, _V_TASK_MASK_P, _V_TASK_P, _V_TASK_V, _V_TASK_TOOL, _V_TASK_MOTION = (
    8,
    9,
    10,
    11,
    12,
    13,
)
VELOCITY_PARAMS = 14

VELOCITY_OK, VELOCITY_NONFINITE, VELOCITY_NO_TICK = 0, 1, 2
"""What :func:`velocity_command` did: wrote the command; found a non-finite input or
result (wrote nothing); found no usable osf_tick (an all-zero R_WT; wrote nothing)."""


def velocity_params(
    n: int,
    kp_position: float,
    kp_orientation: float,
    tick_slices: dict[str, slice],
    task_slices: dict[str, slice],
) -> np.ndarray:
    """The velocity law's constants packed for :func:`velocity_command`."""
    p = np.zeros(VELOCITY_PARAMS)
    p[_V_N], p[_V_KP_POSITION], p[_V_KP_ORIENTATION] = n, kp_position, kp_orientation
    for at, name in (
        (_V_TICK_P, "p_WT"),
        (_V_TICK_R, "R_WT"),
        (_V_TICK_JBAR, "Jbar"),
        (_V_TICK_N, "N"),
        (_V_TICK_Q, "q"),
    ):
        p[at] = tick_slices[name].start
    for at, name in (
        (_V_TASK_R, "R_WD"),
        (_V_TASK_MASK_P, "position_mask_W"),
        (_V_TASK_P, "p_WD"),
        (_V_TASK_V, "V_WD"),
        (_V_TASK_TOOL, "task_frame_is_tool"),
        (_V_TASK_MOTION, "motion_mask_F"),
    ):
        p[at] = task_slices[name].start
    return p


@_jit
def _all_finite(x):
    for value in x:
        if not math.isfinite(value):
            return False
    return True


@_jit
def velocity_command(state, task, posture, tick, params, out_dq, out_diagnostics):
    """One NullSpaceVelocityController tick from the torque controller's osf_tick (what
    ``_calc_command`` computes on that path): ``dq = Jbar Omega dx + N dq0``. Returns
    VELOCITY_OK after writing ``out_dq`` (n) and the diagnostics' first, second, fourth and
    fifth entries (|e_p|, |e_R|, 1, max |q - q_tick|); otherwise one of the other codes."""
    n = int(params[_V_N])
    if not (_all_finite(state) and _all_finite(task) and _all_finite(posture)):
        return VELOCITY_NONFINITE
    if not _all_finite(tick):
        return VELOCITY_NONFINITE
    r_at = int(params[_V_TICK_R])
    ticked = False
    for i in range(9):
        if tick[r_at + i] != 0.0:
            ticked = True
    if not ticked:
        return VELOCITY_NO_TICK
    R_WT = tick[r_at : r_at + 9].reshape(3, 3)
    p_at = int(params[_V_TICK_P])
    t_at = int(params[_V_TASK_R])
    R_WD = task[t_at : t_at + 9].reshape(3, 3)
    e_R = np.empty(3)
    _orientation_error(R_WT, R_WD, e_R)
    mask_at, pd_at, v_at = (
        int(params[_V_TASK_MASK_P]),
        int(params[_V_TASK_P]),
        int(params[_V_TASK_V]),
    )
    kp_o, kp_p = params[_V_KP_ORIENTATION], params[_V_KP_POSITION]
    e_p = np.empty(3)
    dx_full = np.empty(6)
    for i in range(3):
        e_p[i] = task[mask_at + i] * (tick[p_at + i] - task[pd_at + i])
        dx_full[i] = task[v_at + i] - kp_o * e_R[i]
    for i in range(3):
        dx_full[3 + i] = task[v_at + 3 + i] - kp_p * e_p[i]
    # Omega's blocks R_WF diag(mask) R_WF^T, applied to dx_full.
    R_WF = R_WT if task[int(params[_V_TASK_TOOL])] > 0.5 else np.eye(3)
    m_at = int(params[_V_TASK_MOTION])
    dx = np.empty(6)
    for block in range(2):
        local = np.empty(3)  # mask * (R_WF^T dx)
        for k in range(3):
            s = 0.0
            for i in range(3):
                s += R_WF[i, k] * dx_full[3 * block + i]
            local[k] = task[m_at + 3 * block + k] * s
        for i in range(3):
            s = 0.0
            for k in range(3):
                s += R_WF[i, k] * local[k]
            dx[3 * block + i] = s
    # dq = Jbar dx + N dq0, dq0 = (k > 0) v_d - k (q - q_d).
    jbar_at, n_at, q_at = int(params[_V_TICK_JBAR]), int(params[_V_TICK_N]), int(params[_V_TICK_Q])
    dq0 = np.empty(n)
    q_offset = 0.0
    for j in range(n):
        k = posture[2 * n + j]
        v_d = posture[n + j] if k > 0.0 else 0.0
        dq0[j] = v_d - k * (state[j] - posture[j])
        q_offset = max(q_offset, abs(state[j] - tick[q_at + j]))
    for i in range(n):
        s = 0.0
        for c in range(6):
            s += tick[jbar_at + 6 * i + c] * dx[c]
        for j in range(n):
            s += tick[n_at + n * i + j] * dq0[j]
        if not math.isfinite(s):
            return VELOCITY_NONFINITE
        out_dq[i] = s
    out_diagnostics[0] = math.sqrt(e_p[0] * e_p[0] + e_p[1] * e_p[1] + e_p[2] * e_p[2])
    out_diagnostics[1] = math.sqrt(e_R[0] * e_R[0] + e_R[1] * e_R[1] + e_R[2] * e_R[2])
    out_diagnostics[3] = 1.0
    out_diagnostics[4] = q_offset
    return VELOCITY_OK


# numba's cache is keyed on this file alone, and velocity_command compiles osf_kernel's
# _orientation_error into itself, with the constants that function reads and _jit's
# options: a change there alone would leave the old copy running. The cached
# _frozen_callee returns the fingerprint of osf_kernel.py's whole source as it was when
# these were compiled; when that is not the fingerprint now, every function here is
# recompiled (numba's recompile also empties their cache index, so the next call compiles).
_CALLEE = zlib.crc32(inspect.getsource(osf_kernel).encode())


@_jit
def _frozen_callee():
    return _CALLEE


def _recompile_if_stale() -> bool:
    """Recompiles the kernels if their copy of osf_kernel's code is stale (True if so)."""
    if _frozen_callee() == _CALLEE:
        return False
    osf_kernel.recompile((_frozen_callee, _all_finite, sensor_sample, velocity_command))
    return True


_RECOMPILED = _recompile_if_stale()


def cache_is_cold() -> bool:
    """True when the next sample or velocity tick will compile its kernel."""
    return osf_kernel.any_cold((sensor_sample, velocity_command), _RECOMPILED)
