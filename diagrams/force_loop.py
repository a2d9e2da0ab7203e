"""A discrete-time linear model of the normal force loop, per 1 ms tick (issue 10).

The loop, traced through the diagram (diagrams/experiment.py) with every periodic system
at offset 0, where Drake's updates at one instant all read the state from before it:

    plant step k:   x_k -> x_{k+1} driven by the controller's torque state U_k; its
                    sampled ports then show that step's contact force f_{k+1} and weld
                    reaction R_{k+1} (use_sampled_output_ports, Drake's default)
    sensor tick k:  y_{k+1} = y_k + a (R_k - y_k),  a = 1 - exp(-2 pi fc h)
                    (force_sensor.py's exact first-order stage; its output is its state)
    encoder tick k: q_prev,{k+1} = q_k,  v_hat,{k+1} = v_hat,k + b ((q_k - q_prev,k)/h - v_hat,k)
    controller tick k (reads y_k and v_hat,k; on ideal hardware the plant's v_k):
                    e_k = y_k - F_d,  I_{k+1} = I_k + h e_k,
                    U_{k+1} = F_d + m (-kp e_k - ki I_{k+1} - kv v_meas,k)

So the force of plant step k-1 (sampled at t_k) drives plant step k+2: three ticks, the
plant's sampled port, the sensor's state and the controller's torque state, with the
sensor's stage a / (z - 1 + a) in series; the encoders' velocity comes one tick later
than the plant's own and through their 40 Hz filter. From a setpoint step the true force
moves two ticks later, the sensor's reading three (tests/test_force_loop.py).

Along the force axis (tool z into the surface, penetration d, rate v) the OSF decouples
the task space (``F = Lambda F* + mu + p + F_d`` with an exact model), so the plant is a
mass m on the contact spring: ``m dv/dt = U - f``, ``f = k d + c v``, integrated as Drake's
discrete plant does (semi-implicit Euler with the contact force implicit in the step:
``m (v_{k+1} - v_k) / h = U_k - k d_{k+1} - c v_{k+1}``, ``d_{k+1} = d_k + h v_{k+1}``;
the implicit step alone damped a 25 Hz contact mode by zeta ~ 0.07). The sensor
reads the weld reaction: the contact force plus the inertia force of the tool below the
weld, ``R = f + m_tool dv/dt``. m is ``1 / [(Lambda_FF)^-1]_zz`` over the task axes F
left free at the contact mode's frequency (:func:`effective_mass`): Lambda_zz if all
five others were held, 1 / (Lambda^-1)_zz if none is.

Everything here is numpy only (no scipy). Drake is needed only by the functions that look
at the robot or run a simulation (:func:`effective_mass`, :func:`probe_contact`,
:func:`simulate_scenario`, :func:`analyse`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mobile_osf.diagrams.step_response import one_step_response, setpoint_switches

FloatArray = NDArray[np.float64]


def low_pass_gain(cutoff_hz: float, period_s: float) -> float:
    """a of ``y += a (u - y)``, the exact discretisation of a first-order low-pass (the
    force sensor's and the encoders' form: controllers/force_sensor.py)."""
    return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * period_s)


JR3_STAGES_HZ = (500.0, 125.0, 31.25, 7.8125, 1.953125)
"""The low-pass stages a JR3 offers (comedi's jr3_pci.h: each a quarter of the last)."""


# ---------------------------------------------------------------------------------------
# The model.


@dataclass(kw_only=True)
class ForceLoopModel:
    """The normal force loop's parameters (SI units)."""

    # Effective mass along the force axis, kg, > 0 (see effective_mass).
    mass_kg: float
    # Contact stiffness, N/m, > 0, and damping, N s/m, >= 0 (Hunt-Crossley d F0).
    stiffness_N_per_m: float
    contact_damping_Ns_per_m: float = 0.0
    # Mass between the sensor and the contact: the sensor reads f + m_tool a, kg, >= 0.
    tool_mass_kg: float = 0.0
    # The controller's force PI with velocity damping (OsfGains): (m/s^2)/N, /(N s), 1/s.
    kp_force: float = 0.05
    ki_force: float = 3.0
    kv_force: float = 40.0
    # The tick of every system in the loop, s.
    period_s: float = 1e-3
    # The sensor's first-order stage, Hz; None: no filter.
    sensor_cutoff_hz: float | None = 31.25
    # The sensor's output is its state (read one tick after it sampled); False: the
    # controller reads the plant's reaction directly (for analysis only).
    sensor_hold: bool = True
    # The velocity the damping uses: None, the plant's own (ideal hardware); a cutoff, Hz:
    # the encoders' filtered backward difference, one tick old (paper hardware).
    velocity_cutoff_hz: float | None = 40.0
    # The torque is the controller's state: it acts one tick after it was computed.
    compute_delay: bool = True

    def validate(self) -> ForceLoopModel:
        for name in ("mass_kg", "stiffness_N_per_m", "period_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        for name in ("contact_damping_Ns_per_m", "tool_mass_kg", "kp_force", "ki_force",
                     "kv_force"):  # fmt: skip
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        nyquist = 0.5 / self.period_s
        for name in ("sensor_cutoff_hz", "velocity_cutoff_hz"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and 0 < value < nyquist):
                raise ValueError(f"{name} must be None or in (0, {nyquist:g}) Hz, got {value!r}")
        return self

    def with_gains(self, kp: float, ki: float, kv: float) -> ForceLoopModel:
        return replace(self, kp_force=kp, ki_force=ki, kv_force=kv)

    def scaled(self, *, stiffness: float = 1.0, mass: float = 1.0) -> ForceLoopModel:
        """The same loop on a contact ``stiffness`` times as stiff (the contact damping,
        d F0, unchanged) and a mass ``mass`` times as large."""
        return replace(
            self,
            stiffness_N_per_m=self.stiffness_N_per_m * stiffness,
            mass_kg=self.mass_kg * mass,
        )

    def ideal(self) -> ForceLoopModel:
        """No filter, no sample delay: the discretised continuous loop."""
        return replace(
            self,
            sensor_cutoff_hz=None,
            sensor_hold=False,
            velocity_cutoff_hz=None,
            compute_delay=False,
        )


@dataclass
class StateSpace:
    """x_{k+1} = A x_k + B u_k; the named rows of C read outputs of x_k (+ D u_k)."""

    A: FloatArray
    B: FloatArray
    C: dict[str, FloatArray]
    D: dict[str, FloatArray]
    states: list[str]
    inputs: list[str]


class _Rows:
    """Linear expressions over [state; inputs] as row vectors, by name."""

    def __init__(self, states: list[str], inputs: list[str]):
        self.states, self.inputs = states, inputs
        self.n = len(states) + len(inputs)

    def var(self, name: str) -> FloatArray:
        row = np.zeros(self.n)
        names = self.states + self.inputs
        row[names.index(name)] = 1.0
        return row

    def zero(self) -> FloatArray:
        return np.zeros(self.n)


def state_space(
    model: ForceLoopModel,
    *,
    break_at_plant_input: bool = False,
    position_noise: bool = False,
    surface_motion: bool = False,
) -> StateSpace:
    """The loop as a discrete state space, one step per tick, in deviation variables.

    Inputs: ``F_d`` (the setpoint, N), ``F_dist`` (a force disturbance added at the plant's
    input, N: what the joint friction the compensation leaves does); with
    ``break_at_plant_input`` also ``u_plant`` (the
    force the plant receives, N, replacing the controller's U_k: the loop is then open and
    output ``U`` is what the controller would apply; the setpoint's feed-forward is left
    in U so the caller sets F_d = 0); with ``position_noise`` also ``n_q`` (the encoder's
    position error along the force axis, m, e.g. quantisation); with ``surface_motion``
    also ``s_surf`` (the surface's position along the force axis at the end of the step,
    m: a curved surface passing under a sliding pad, which the pad must follow against
    kv). Outputs (each a function
    of x_k and the inputs of tick k): ``f`` the plant's contact force (ground truth, as
    logged), ``sensor`` what the controller reads as force (as logged), ``v_meas`` the
    velocity it damps, ``U`` the command it computes at tick k (applied at k + 1 with
    ``compute_delay``), ``U_loop`` the command the plant receives at tick k (opened at the
    plant's input, the loop gain is -U_loop / u_plant)."""
    model.validate()
    h, m, k = model.period_s, model.mass_kg, model.stiffness_N_per_m
    c, mt = model.contact_damping_Ns_per_m, model.tool_mass_kg
    states = ["d", "v", "v_prev"]
    if surface_motion:
        states += ["s_prev", "s_prev2"]
    has_sensor_state = model.sensor_cutoff_hz is not None or model.sensor_hold
    if has_sensor_state:
        states.append("y")
    encoders = model.velocity_cutoff_hz is not None
    if encoders:
        states += ["q_prev", "v_hat"]
    integral = model.ki_force > 0
    if integral:
        states.append("I")
    if model.compute_delay:
        states.append("U")
    inputs = ["F_d", "F_dist"]
    if break_at_plant_input:
        inputs.append("u_plant")
    if position_noise:
        inputs.append("n_q")
    if surface_motion:
        inputs.append("s_surf")
    r = _Rows(states, inputs)
    d, v, v_prev = r.var("d"), r.var("v"), r.var("v_prev")
    F_d = r.var("F_d")

    # Outputs of x_k: the contact force and the weld reaction the plant's sampled ports
    # show for the step that ended at x_k.
    if surface_motion:
        s_prev, s_prev2, s_in = r.var("s_prev"), r.var("s_prev2"), r.var("s_surf")
        f = k * (d - s_prev) + c * (v - (s_prev - s_prev2) / h)
    else:
        f = k * d + c * v
    R = f + (mt / h) * (v - v_prev)
    sensor = r.var("y") if has_sensor_state else R
    if encoders:
        v_meas = r.var("v_hat")
    else:
        v_meas = v
    error = sensor - F_d
    # Without integral action (ki = 0) the integral's state is left out: it would be a pole
    # at z = 1 that nothing sees.
    I_next = r.var("I") + h * error if integral else r.zero()
    U_now = F_d + m * (-model.kp_force * error - model.ki_force * I_next - model.kv_force * v_meas)

    # The plant's step k, driven by U_k (the state) or, open, by u_plant.
    if break_at_plant_input:
        applied = r.var("u_plant")
    elif model.compute_delay:
        applied = r.var("U")
    else:
        applied = U_now
    applied = applied + r.var("F_dist")
    drive = m / h * v + applied - k * d
    if surface_motion:
        drive = drive + k * s_in + c * (s_in - s_prev) / h
    v_next = drive / (m / h + c + k * h)
    nxt = {"d": d + h * v_next, "v": v_next, "v_prev": v}
    if surface_motion:
        nxt["s_prev"], nxt["s_prev2"] = s_in, s_prev
    if has_sensor_state:
        a = 1.0 if model.sensor_cutoff_hz is None else low_pass_gain(model.sensor_cutoff_hz, h)
        nxt["y"] = r.var("y") + a * (R - r.var("y"))
    if encoders:
        b = low_pass_gain(model.velocity_cutoff_hz, h)
        q = d + (r.var("n_q") if position_noise else 0.0)
        nxt["q_prev"] = q
        nxt["v_hat"] = r.var("v_hat") + b * ((q - r.var("q_prev")) / h - r.var("v_hat"))
    if integral:
        nxt["I"] = I_next
    if model.compute_delay:
        nxt["U"] = U_now
    ns = len(states)
    rows = np.array([nxt[s] for s in states])
    # What the plant receives at tick k when the loop is closed: the torque state (computed
    # a tick before) with the computation delay, else this tick's command. Opened at the
    # plant's input, -U_loop / u_plant is the loop gain.
    U_loop = r.var("U") if model.compute_delay else U_now
    outputs = {"f": f, "sensor": sensor, "v_meas": v_meas, "U": U_now, "U_loop": U_loop}
    return StateSpace(
        A=rows[:, :ns],
        B=rows[:, ns:],
        C={name: row[:ns] for name, row in outputs.items()},
        D={name: row[ns:] for name, row in outputs.items()},
        states=states,
        inputs=inputs,
    )


# ---------------------------------------------------------------------------------------
# Poles, damping, margins.


def closed_loop_poles(model: ForceLoopModel) -> np.ndarray:
    """Eigenvalues of the closed loop's A (z-plane), largest magnitude first."""
    poles = np.linalg.eigvals(state_space(model).A)
    return poles[np.argsort(-np.abs(poles))]


def is_stable(model: ForceLoopModel) -> bool:
    return bool(np.max(np.abs(closed_loop_poles(model))) < 1.0)


def s_plane(z: np.ndarray, period_s: float) -> np.ndarray:
    """s = ln(z) / h of discrete poles (z = 0, a pure delay, maps to -inf)."""
    z = np.asarray(z, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.log(z) / period_s


@dataclass
class DominantPole:
    """The least-damped oscillatory closed-loop pair (or, with none, the slowest pole)."""

    z: complex
    zeta: float
    wn_radps: float
    ring_hz: float
    decay_per_s: float


def pole_summary(z: complex, period_s: float) -> DominantPole:
    s = complex(s_plane(np.array([z]), period_s)[0])
    wn = abs(s)
    zeta = -s.real / wn if wn > 0 else 1.0
    return DominantPole(
        z=complex(z),
        zeta=float(zeta),
        wn_radps=float(wn),
        ring_hz=float(abs(s.imag) / (2 * math.pi)),
        decay_per_s=float(-s.real),
    )


def dominant_pole(model: ForceLoopModel) -> DominantPole:
    """The least-damped complex pair of the closed loop (by damping ratio), or the slowest
    real pole when there is none. Poles on the real axis, negative ones included (they
    alternate sign each tick and die within a few), are left to the slowest-pole case."""
    poles = closed_loop_poles(model)
    poles = poles[np.abs(poles) > 1e-9]
    pairs = poles[poles.imag > 1e-9]
    if pairs.size:
        summaries = [pole_summary(z, model.period_s) for z in pairs]
        return min(summaries, key=lambda p: p.zeta)
    return pole_summary(poles[0], model.period_s)


def frequency_response(
    ss: StateSpace, output: str, input_: str, w_radps: np.ndarray, period_s: float
) -> np.ndarray:
    """Transfer from ``input_`` to ``output`` at z = exp(j w h)."""
    j = ss.inputs.index(input_)
    n = ss.A.shape[0]
    B, C, D = ss.B[:, j], ss.C[output], ss.D[output][j]
    out = np.empty(w_radps.size, dtype=complex)
    for i, w in enumerate(w_radps):
        z = np.exp(1j * w * period_s)
        out[i] = C @ np.linalg.solve(z * np.eye(n) - ss.A, B) + D
    return out


@dataclass
class Margins:
    """Margins of the loop broken at the plant input (L = -U/u_plant)."""

    gain_margin: float | None  # factor (inf: the phase never crosses -180 deg)
    gain_margin_db: float | None
    phase_crossover_hz: float | None
    phase_margin_deg: float | None
    gain_crossover_hz: float | None


def loop_gain(model: ForceLoopModel, w_radps: np.ndarray) -> np.ndarray:
    """L(e^{jwh}) of the loop broken at the plant input: minus the controller's command
    over the force the plant received (F_d = 0), so that 1 + L = 0 on the closed loop's
    poles."""
    ss = state_space(model, break_at_plant_input=True)
    return -frequency_response(ss, "U_loop", "u_plant", w_radps, model.period_s)


def margins(model: ForceLoopModel, points: int = 4000) -> Margins:
    """Gain margin (the smallest factor on the loop gain that puts L on -1 at a phase
    crossover with |L| < 1) and phase margin (the smallest angular distance of L from -1
    over the gain crossovers), on a log grid up to Nyquist."""
    h = model.period_s
    w = np.geomspace(0.5, math.pi / h * 0.9999, points)
    L = loop_gain(model, w)
    mag = np.abs(L)
    gm, pc = math.inf, None
    # Phase crossovers: L real and negative (Im L changes sign with Re L < 0).
    for i in np.flatnonzero(np.sign(L.imag[:-1]) != np.sign(L.imag[1:])):
        t = L.imag[i] / (L.imag[i] - L.imag[i + 1])
        Lx = L[i] + t * (L[i + 1] - L[i])
        if Lx.real < 0 and abs(Lx) < 1:
            if 1 / abs(Lx) < gm:
                gm, pc = 1 / abs(Lx), float(w[i] + t * (w[i + 1] - w[i])) / (2 * math.pi)
    # The phase margin as the angular distance of L from -1 at each gain crossover (the
    # smallest): how much more lag, or lead, would put L on -1. Its sign would need the
    # Nyquist plot's encirclements; stability is the poles' to say (is_stable).
    pm, gc = None, None
    for i in np.flatnonzero(np.sign(mag[:-1] - 1) != np.sign(mag[1:] - 1)):
        t = (mag[i] - 1) / (mag[i] - mag[i + 1])
        Lx = L[i] + t * (L[i + 1] - L[i])
        margin = 180.0 - abs(math.degrees(math.atan2(Lx.imag, Lx.real)))
        if pm is None or margin < pm:
            pm, gc = margin, float(w[i] + t * (w[i + 1] - w[i])) / (2 * math.pi)
    return Margins(
        gain_margin=None if math.isinf(gm) else float(gm),
        gain_margin_db=None if math.isinf(gm) else float(20 * math.log10(gm)),
        phase_crossover_hz=pc,
        phase_margin_deg=None if pm is None else float(pm),
        gain_crossover_hz=gc,
    )


def continuous_poles(model: ForceLoopModel) -> np.ndarray:
    """Roots of the delay-free continuous loop (no filters, exact velocity, the sensor
    reading f + m_t a): for ``m dv/dt = m (-kp e - ki int(e) - kv v) + F_d - f`` with
    ``e = f_s - F_d``, ``f = k d + c v``, ``f_s = f + m_t dv/dt``,

        (m + m kp m_t) s^3 + (m kv + c (1 + m kp) + m ki m_t) s^2
            + (k (1 + m kp) + m ki c) s + m ki k = 0

    (without integral action the quadratic, the integral's root at 0 left out)."""
    m, k, c = model.mass_kg, model.stiffness_N_per_m, model.contact_damping_Ns_per_m
    kp, ki, kv, mt = model.kp_force, model.ki_force, model.kv_force, model.tool_mass_kg
    coefficients = [
        m + m * kp * mt,
        m * kv + c * (1 + m * kp) + m * ki * mt,
        k * (1 + m * kp) + m * ki * c,
        m * ki * k,
    ]
    return np.roots(coefficients if ki > 0 else coefficients[:3])


# ---------------------------------------------------------------------------------------
# Step response.


@dataclass
class StepResponse:
    """The loop's response to a setpoint step of ``step_N`` at tick ``k0`` (deviations)."""

    t: FloatArray
    desired: FloatArray
    f: FloatArray
    sensor: FloatArray
    k0: int
    step_N: float

    def metrics(self, band_fraction: float = 0.05) -> dict:
        """Overshoot fraction and settle time (the run metrics' definitions, diagrams/run.py
        step_response_metrics) of the true force and of the sensor reading."""
        out = {}
        for name, signal in (("true", self.f), ("sensor", self.sensor)):
            o, s = step_metrics(self.t, self.desired, signal, self.k0, band_fraction=band_fraction)
            out[f"overshoot_{name}"] = o
            out[f"settle_{name}_s"] = s
        return out


def step_metrics(
    t: FloatArray, desired: FloatArray, force: FloatArray, k0: int, *, band_fraction: float = 0.05
) -> tuple[float, float | None]:
    """(overshoot fraction, settle time s) of the step starting at index k0 and running to
    the end of the arrays, by the run's own definition
    (:func:`mobile_osf.diagrams.step_response.one_step_response`; settle None: never, in
    the window)."""
    return one_step_response(t, desired, force, k0, len(force), band_fraction=band_fraction)


def simulate_linear(
    ss: StateSpace, inputs: FloatArray, x0: FloatArray | None = None
) -> dict[str, FloatArray]:
    """Outputs over ticks for inputs (len(ss.inputs) x N)."""
    n, N = ss.A.shape[0], inputs.shape[1]
    x = np.zeros(n) if x0 is None else np.asarray(x0, float).copy()
    out = {name: np.empty(N) for name in ss.C}
    for i in range(N):
        u = inputs[:, i]
        for name in ss.C:
            out[name][i] = ss.C[name] @ x + ss.D[name] @ u
        x = ss.A @ x + ss.B @ u
    return out


def step_response(
    model: ForceLoopModel,
    *,
    step_N: float = -5.0,
    duration_s: float = 1.0,
    pre_ticks: int = 20,
    ramp_s: float = 0.0,
) -> StepResponse:
    """The closed loop's response (deviation from equilibrium) to a setpoint step of
    ``step_N`` (force_stationary's 20 -> 15 N: -5) read by the controller from tick
    ``pre_ticks`` on; with ``ramp_s`` > 0 the setpoint the controller reads ramps linearly
    to the new level over that time instead (the metrics still measure against the
    step: ``desired`` is the step)."""
    ss = state_space(model)
    N = pre_ticks + int(round(duration_s / model.period_s))
    n = np.arange(N) - pre_ticks
    desired = np.where(n >= 0, step_N, 0.0)
    inputs = np.zeros((len(ss.inputs), N))
    ramp_ticks = ramp_s / model.period_s
    inputs[0] = desired * (np.clip((n + 1) / ramp_ticks, 0.0, 1.0) if ramp_ticks > 1 else 1.0)
    out = simulate_linear(ss, inputs)
    t = np.arange(N) * model.period_s
    return StepResponse(
        t=t, desired=desired, f=out["f"], sensor=out["sensor"], k0=pre_ticks, step_N=step_N
    )


def dc_gain(model: ForceLoopModel, output: str = "f", input_: str = "F_d") -> float:
    """Steady-state output per unit of a constant input: C (I - A)^-1 B + D. From the
    setpoint F_d it is 1 (the feed-forward alone gives it with an exact model; the integral
    keeps it so against disturbances); from a disturbance F_dist it is 0 with integral
    action and 1 / (1 + m kp) without."""
    ss = state_space(model)
    n, j = ss.A.shape[0], ss.inputs.index(input_)
    x = np.linalg.solve(np.eye(n) - ss.A, ss.B[:, j])
    return float(ss.C[output] @ x + ss.D[output][j])


def ringing_frequency_hz(t: FloatArray, signal: FloatArray, final: float, k0: int) -> float | None:
    """Frequency of the ringing after a step at k0: from the mean spacing of the crossings
    of ``final`` over the first crossings (None with fewer than three)."""
    x = signal[k0:] - final
    crossings = np.flatnonzero(np.sign(x[:-1]) * np.sign(x[1:]) < 0)
    if crossings.size < 3:
        return None
    # Sub-sample crossing times, then the mean half period over up to 6 half periods.
    tc = []
    for i in crossings[:7]:
        frac = x[i] / (x[i] - x[i + 1])
        tc.append(t[k0 + i] + frac * (t[k0 + i + 1] - t[k0 + i]))
    return float(1.0 / (2.0 * np.mean(np.diff(tc))))


# ---------------------------------------------------------------------------------------
# Noise: the encoders' quantisation through the damping term.


def noise_std(model: ForceLoopModel, position_noise_std_m: float) -> dict[str, float]:
    """Steady-state std of the loop's signals for white position noise of
    ``position_noise_std_m`` on the encoders' reading along the force axis (the
    quantisation's uniform Delta / sqrt(12), treated as white): the velocity estimate's
    own noise (open loop: the filtered difference of the noise) and the true and sensed
    force noise it causes through kv (closed loop, discrete Lyapunov equation). Also the
    crude bound ``m kv sigma_v`` (the damping force's noise, before the loop filters it).
    Needs velocity_cutoff_hz (encoders)."""
    if model.velocity_cutoff_hz is None:
        raise ValueError("noise_std needs the encoders (velocity_cutoff_hz)")
    h = model.period_s
    b = low_pass_gain(model.velocity_cutoff_hz, h)
    # v_hat of a white sequence n: v_hat += b ((n_k - n_{k-1}) / h - v_hat); its variance
    # from the 2-state filter's Lyapunov equation.
    A_f = np.array([[0.0, 0.0], [-b / h, 1.0 - b]])
    B_f = np.array([1.0, b / h])
    P_f = _lyapunov(A_f, np.outer(B_f, B_f) * position_noise_std_m**2)
    sigma_v = math.sqrt(P_f[1, 1])
    ss = state_space(model, position_noise=True)
    j = ss.inputs.index("n_q")
    Bn = ss.B[:, j]
    P = _lyapunov(ss.A, np.outer(Bn, Bn) * position_noise_std_m**2)
    out = {
        "velocity_std_mps": sigma_v,
        "damping_force_std_N": model.mass_kg * model.kv_force * sigma_v,
    }
    for name in ("f", "sensor"):
        C = ss.C[name]
        out[f"{name}_std_N"] = (
            float(math.sqrt(max(C @ P @ C, 0.0))) if np.all(np.isfinite(P)) else math.inf
        )
    return out


def _lyapunov(
    A: FloatArray, Q: FloatArray, tol: float = 1e-14, max_doublings: int = 60
) -> FloatArray:
    """P = A P A^T + Q for a stable A, by the doubling algorithm (numpy only)."""
    if np.max(np.abs(np.linalg.eigvals(A))) >= 1.0:
        return np.full_like(Q, np.inf)
    P, Ak = Q.copy(), A.copy()
    for _ in range(max_doublings):
        P_next = P + Ak @ P @ Ak.T
        Ak = Ak @ Ak
        if np.max(np.abs(P_next - P)) <= tol * max(1.0, np.max(np.abs(P_next))):
            return P_next
        P = P_next
    return P


# ---------------------------------------------------------------------------------------
# The robot and the contact, from the simulation (Drake).


SURFACE_HEIGHT_M = {"table": 0.62, "canopy": 0.85}
"""World height of the surface under each scenario's nominal pad position: the table's top
(table_scene.dmd.yaml: 0.62) and the canopy's crown (0.45 + the dome's 0.40 radius)."""

CANOPY_CENTRE_M = np.array([0.0, 0.0, 0.45])
CANOPY_RADII_M = np.array([1.0, 0.40, 0.40])
"""The dome's ellipsoid (models/canopy.sdf, canopy_scene.dmd.yaml)."""


def surface_point(scene: str, p0_W, z_W) -> FloatArray:
    """Where the pad's axis from ``p0_W`` along ``z_W`` (the tool's +Z, into the surface)
    meets the scene's surface: the table's top plane, or the canopy's ellipsoid (the crown
    below a pad held level over it, a flank point below a pad tilted to its normal)."""
    p0, z = np.asarray(p0_W, float), np.asarray(z_W, float)
    if scene == "table":
        return p0 + z * ((SURFACE_HEIGHT_M["table"] - p0[2]) / z[2])
    # |(p0 + s z - c) / r| = 1: the nearer root in front of the pad.
    d, e = (p0 - CANOPY_CENTRE_M) / CANOPY_RADII_M, z / CANOPY_RADII_M
    a, b, c = e @ e, 2.0 * d @ e, d @ d - 1.0
    return p0 + z * ((-b - np.sqrt(b * b - 4.0 * a * c)) / (2.0 * a))


def _lambda_in_task_frame(scenario, q: FloatArray) -> FloatArray:
    """The controller's Lambda (6 x 6, [rot; trans]) at q, in the tool frame, for the law
    the controller runs (the arm's six joints when the base is locked)."""
    from pydrake.multibody.tree import JacobianWrtVariable

    from mobile_osf.controllers import osf
    from mobile_osf.diagrams.station import make_controller_plant

    model = make_controller_plant(scenario)
    plant, ctx = model.plant, model.context
    plant.SetPositions(ctx, np.asarray(q, float))
    M = plant.CalcMassMatrix(ctx)
    J = plant.CalcJacobianSpatialVelocity(
        ctx, JacobianWrtVariable.kV, model.tool_tip, np.zeros(3), plant.world_frame(),
        plant.world_frame(),
    )  # fmt: skip
    base_locked = not scenario.move_base and scenario.still_base_law == "arm"
    j = model.torque_indices if base_locked else np.arange(model.num_joints)
    terms = osf.osf_terms(M[np.ix_(j, j)], J[:, j], eig_floor=scenario.gains.eig_floor)
    R = plant.CalcRelativeTransform(ctx, plant.world_frame(), model.tool_tip).rotation().matrix()
    R6 = np.zeros((6, 6))
    R6[:3, :3] = R
    R6[3:, 3:] = R
    return R6.T @ terms.Lambda @ R6


def contact_configuration(scenario) -> FloatArray:
    """q with the pad on the surface under the task's nominal pose (IK, base fixed)."""
    import copy

    from pydrake.math import RollPitchYaw

    from mobile_osf.diagrams.experiment import resolve_initial_configuration

    s = copy.deepcopy(scenario)
    if s.scene in SURFACE_HEIGHT_M:
        z_W = RollPitchYaw(s.task.rpy0_W).ToRotationMatrix().matrix()[:, 2]
        s.task.p0_W = [float(v) for v in surface_point(s.scene, s.task.p0_W, z_W)]
    s.solve_q0 = True
    return np.asarray(resolve_initial_configuration(s).q0, float)


def sliding(scenario) -> bool:
    """Whether the pad slides on the surface in this scenario (strokes). A moving base
    alone does not make it slide: the task holds the pad where it is."""
    task = scenario.task
    return bool(any(v != 0 for v in task.sine_amplitude_W)
                or any(v != 0 for v in task.sine2_amplitude_W))  # fmt: skip


def joints_moving(scenario) -> bool:
    """Whether the arm's joints keep moving while the pad is in contact (strokes, or a
    moving base the arm compensates): their encoder counts then change all the time,
    whatever the contact does, and the quantisation acts as white noise on a velocity
    estimate that otherwise tracks (dithered). With the arm still, the counts change only
    when the contact's own motion crosses one."""
    return bool(scenario.move_base or sliding(scenario))


def effective_mass(
    scenario, q: FloatArray | None = None, *, held: tuple[int, ...] | None = None
) -> dict:
    """The mass the contact force sees along the force axis (tool z), kg.

    From the controller's Lambda in the task frame: with the task axes in ``held`` fixed,
    the force axis and the others move together, ``m = 1 / [(Lambda_FF)^-1]_zz`` over the
    free set F (Lambda_zz when every other axis is held; 1 / (Lambda^-1)_zz when none is).
    Default ``held``: the two tangential translations (3, 4) when the pad stands still
    (static friction holds them at the resonance's micrometres), none when it slides; the
    rotations are free: the pad face's tilt stiffness, k r^2 / 4 ~ 9 N m/rad at the pad's
    1.4e4 N/m, puts the tilt near 0.4 Hz, far below the force loop's 5-7 Hz (at 3.1e5 N/m:
    near 2 Hz against 20-30 Hz). Returns the mass and,
    for the record, Lambda_zz and the all-free value."""
    q = contact_configuration(scenario) if q is None else np.asarray(q, float)
    L = _lambda_in_task_frame(scenario, q)
    axis = scenario.task.wrench_axis_F
    if held is None:
        held = () if sliding(scenario) else tuple(i for i in (3, 4, 5) if i != axis)
    free = [i for i in range(6) if i not in held and i != axis] + [axis]
    m = 1.0 / np.linalg.inv(L[np.ix_(free, free)])[-1, -1]
    return {
        "encoder_noise_std_m": encoder_noise_along_axis(scenario, q),
        "mass_kg": float(m),
        "lambda_zz_kg": float(L[axis, axis]),
        "all_free_kg": float(1.0 / np.linalg.inv(L)[axis, axis]),
        "held_axes": list(held),
        "q": [float(v) for v in q],
    }


def encoder_noise_along_axis(scenario, q: FloatArray) -> float:
    """Std of the encoders' quantisation error seen along the force axis, m: each arm
    joint's count (diagrams/encoders.py) as a uniform error Delta_j / sqrt(12), independent
    across joints, through the tool-z row of the arm's Jacobian (task frame)."""
    from pydrake.multibody.tree import JacobianWrtVariable

    from mobile_osf.diagrams.encoders import resolution_rad
    from mobile_osf.diagrams.station import make_controller_plant

    model = make_controller_plant(scenario)
    plant, ctx = model.plant, model.context
    plant.SetPositions(ctx, np.asarray(q, float))
    J = plant.CalcJacobianSpatialVelocity(
        ctx, JacobianWrtVariable.kV, model.tool_tip, np.zeros(3), plant.world_frame(),
        plant.world_frame(),
    )  # fmt: skip
    R = plant.CalcRelativeTransform(ctx, plant.world_frame(), model.tool_tip).rotation().matrix()
    axis = scenario.task.wrench_axis_F - 3
    row = (R.T @ J[3:, model.torque_indices])[axis]
    delta = resolution_rad(scenario.encoders)
    return float(np.sqrt(np.sum((row * delta) ** 2) / 12.0))


def hydroelastic_modulus(scene: str) -> float:
    """The compliant surface's hydroelastic modulus, Pa, as its model file declares it."""
    import re

    from mobile_osf.models import MODELS_DIR

    if scene not in ("table", "canopy"):
        raise ValueError(f"no contact in scene {scene!r}")
    # SDFormat files here use the drake: prefix without declaring it, so no XML parser.
    text = (MODELS_DIR / f"{scene}.sdf").read_text(encoding="utf-8")
    moduli = [float(m) for m in re.findall(r"<drake:hydroelastic_modulus>\s*([^<\s]+)", text)]
    if len(moduli) != 1:
        raise ValueError(f"models/{scene}.sdf declares {len(moduli)} hydroelastic moduli, not 1")
    return moduli[0]


def hydroelastic_stiffness_estimate(scene: str, force_N: float) -> float:
    """k from the hydroelastic model (models/*.sdf): a rigid flat pad of radius 5 cm on a
    compliant body of modulus E (read from the model) whose pressure rises linearly from
    the surface to the body's medial axis: the table top (0.05 m thick) E / 0.025 per metre
    of penetration, over the whole pad face: k = E / 0.025 * pi r^2 (force-independent).
    The canopy's crown (semi-axis 0.40 m) E / 0.40 per metre over the patch a smooth dome
    would give: the paraboloid cap of radii of curvature 2.5 m (along X) and 0.4 m (along
    Y), F = g pi sqrt(Rx Ry) d^2, so k = dF/dd = 2 sqrt(F g pi sqrt(Rx Ry)) (the tessellated
    dome is flatter near the crown, hence stiffer; measure it)."""
    E, r = hydroelastic_modulus(scene), 0.05
    if scene == "table":
        return E / 0.025 * math.pi * r**2
    g = E / 0.40
    return 2.0 * math.sqrt(force_N * g * math.pi * math.sqrt(2.5 * 0.4))


def simulate_scenario(name: str, overrides: list[str] = (), duration_s: float | None = None):
    """One run of a built-in scenario (diagrams/run.py ``run``, nothing written): returns
    the RunResult (metrics, logs)."""
    from mobile_osf.diagrams.run import build_scenario, run

    scenario = build_scenario(name, overrides=list(overrides), duration_s=duration_s)
    return run(scenario=scenario, out_dir=None, figure=False)


def force_signals(result) -> dict[str, FloatArray]:
    """From a run: time, the setpoint, the sensor's and the plant's force along the task's
    force axis, and the pad's position along that axis (world, m), per torque tick."""
    from mobile_osf.controllers.layouts import TaskReference
    from mobile_osf.diagrams.experiment import in_task_frame, task_frame_rotations
    from mobile_osf.diagrams.station import make_controller_plant

    scenario, log = result.scenario, result.log
    axis = scenario.task.wrench_axis_F
    model = make_controller_plant(scenario)
    plant, ctx = model.plant, model.context
    q = log["state"][: model.num_joints]
    poses = []
    for k in range(q.shape[1]):
        plant.SetPositions(ctx, q[:, k])
        poses.append(plant.CalcRelativeTransform(ctx, plant.world_frame(), model.tool_tip))
    R = task_frame_rotations(scenario.task.task_frame_is_tool, poses)
    sensor = in_task_frame(R, log["wrench_tool_tip"])[axis]
    true = np.einsum("nji,jn->in", R, log["contact_force_true_W"])[axis - 3]
    # The pad's position along one fixed direction, the force axis averaged over contact
    # (the tool's own axis tilts by ~1e-4 rad, which at 0.6 m from the origin would move
    # a projection onto it by tens of micrometres: more than the contact deflects).
    n_W = R[:, :, axis - 3]
    touching = true > 1.0
    n_mean = (n_W[touching] if touching.any() else n_W).mean(axis=0)
    n_mean /= np.linalg.norm(n_mean)
    position = np.array([X.translation() for X in poses]) @ n_mean
    desired = log["task_reference"][TaskReference.slices()["wrench_d_F"]][axis]
    return {"t": log["t"], "desired": desired, "sensor": sensor, "true": true,
            "position": position}  # fmt: skip


def stiffness_from_signals(signals: dict, *, window_s: float = 0.3, t_start: float = 0.0) -> dict:
    """k from the steady force vs penetration at the setpoint levels: over the last
    ``window_s`` of each constant-setpoint segment after ``t_start`` (in contact), the mean
    true force and pad position along the force axis (+ into the surface); a
    least-squares line through the windows' (position, force): k = dF/dx, and the position
    at zero force (the undeformed surface)."""
    t, desired = signals["t"], signals["desired"]
    edges = [0] + list(np.flatnonzero(np.diff(desired) != 0) + 1) + [t.size]
    forces, positions = [], []
    for start, end in zip(edges[:-1], edges[1:], strict=True):
        w = np.arange(start, end)
        w = w[(t[w] >= t[end - 1] - window_s) & (t[w] >= t_start)]
        if w.size < 0.9 * window_s / np.median(np.diff(t)) or signals["true"][w].mean() < 1.0:
            continue
        forces.append(signals["true"][w].mean())
        positions.append(signals["position"][w].mean())
    if len(forces) < 2 or np.ptp(forces) < 0.5:
        raise ValueError("the probe needs two steady contact levels at least 0.5 N apart")
    forces, positions = np.array(forces), np.array(positions)
    slope, intercept = np.polyfit(positions, forces, 1)
    return {
        "stiffness_N_per_m": float(slope),
        "levels_N": [float(f) for f in forces],
        "positions_m": [float(p) for p in positions],
        "surface_position_m": float(-intercept / slope),
    }


def measured_steps(signals: dict, t_start: float) -> list[dict]:
    """Each setpoint step after t_start, seen through: its metrics (the run's
    definitions), its ringing frequency, and its responses (deviation from the old level
    at the switch, per tick) for overlaying on the model."""
    t, desired = signals["t"], signals["desired"]
    switches = setpoint_switches(desired)
    if switches.size == 0:
        return []
    ends = list(switches[1:]) + [t.size]
    steps = []
    for k, end in zip(switches, ends, strict=True):
        if t[k] < t_start:
            continue
        half = t[min(end, t.size - 1)] - t[k]
        if end == t.size and half < 0.5:
            continue
        old, new = desired[k - 1], desired[end - 1]
        entry = {"t_s": float(t[k]), "from_N": float(old), "to_N": float(new)}
        for name in ("true", "sensor"):
            o, s = step_metrics(t[:end], desired[:end], signals[name][:end], k)
            entry[f"overshoot_{name}"] = o
            entry[f"settle_{name}_s"] = s
            entry[f"ring_{name}_hz"] = ringing_frequency_hz(t[:end], signals[name][:end], new, k)
            entry[name] = signals[name][k - 5 : end] - old
        entry["time"] = t[k - 5 : end] - t[k]
        steps.append(entry)
    return steps


# ---------------------------------------------------------------------------------------
# Requirements and tuning.


@dataclass(kw_only=True)
class Requirements:
    """What issue 10 asks of the loop, on every contact variant considered."""

    zeta_min: float = 0.5
    overshoot_max: float = 0.2
    settle_max_s: float = 0.3
    # The contact variants: stiffness and mass factors on the nominal model.
    stiffness_scales: tuple[float, ...] = (0.5, 1.0, 2.0)
    mass_scales: tuple[float, ...] = (1.0,)
    # Also stable with no velocity damping at all: where the pad's motion stays below one
    # encoder count along the force axis (a stiff contact: 16 um per 5 N at 3.1e5 N/m,
    # against ~50 um per count), the quantised velocity estimate is mostly zero, so kv
    # acts only on larger motions, and a loop that needs kv to be stable rings in a limit
    # cycle instead.
    stable_without_velocity: bool = True
    # A step of force disturbance at the plant's input (what the joint friction does when a
    # joint reverses: the compensation's model is off by up to 22 % and feeds no stiction)
    # must also be rejected: the contact force back within 5 % of the step's size within
    # this, s (None: not required). Without integral action it never is.
    disturbance_settle_max_s: float | None = 0.3
    # ... and its integral of |force error| per newton of disturbance, s, at most this
    # (None: not required): how much of the friction's flips reach the contact. analyse()
    # sets it to the scenario's own gains' value (reject friction no worse than today).
    disturbance_iae_max_s: float | None = None
    # With the encoders: the true force's noise from their quantisation through kv
    # (noise_std, white-noise model) at most this fraction of the step (the settling band:
    # noise beyond it never settles; None: not required). When the step's motion is below
    # velocity_snr_min times the velocity estimate's noise (velocity_snr), kv cannot damp
    # it: the requirements must then hold without kv too, and kv is capped where the
    # damping force's noise, m kv sigma_v, reaches damping_noise_max_fraction of the step.
    noise_max_fraction: float | None = 0.05
    velocity_snr_min: float = 1.0
    damping_noise_max_fraction: float = 0.5
    step_N: float = -5.0
    window_s: float = 1.0


def disturbance_response(model: ForceLoopModel, duration_s: float = 1.0) -> FloatArray:
    """The contact force's deviation after a unit step of force disturbance at the plant's
    input (what a joint's friction flipping at a reversal does), per tick."""
    ss = state_space(model)
    pre, N = 5, int(round(duration_s / model.period_s))
    inputs = np.zeros((len(ss.inputs), pre + N))
    inputs[ss.inputs.index("F_dist"), pre:] = 1.0
    return simulate_linear(ss, inputs)["f"][pre:]


def disturbance_settle(model: ForceLoopModel, duration_s: float = 1.0) -> float | None:
    """Time until the contact force stays within 5 % of a step of force disturbance at the
    plant's input (of its size) around its value before the step, s; None: never within
    ``duration_s`` (no integral action: a fraction 1 / (1 + m kp) of it stays)."""
    f = disturbance_response(model, duration_s)
    outside = np.flatnonzero(np.abs(f) > 0.05)
    if outside.size and outside[-1] == f.size - 1:
        return None
    return float((outside[-1] + 1 if outside.size else 0) * model.period_s)


def surface_following(model: ForceLoopModel, frequency_hz: float = 0.5) -> float:
    """Contact force error per unit speed of the surface along the force axis at
    ``frequency_hz``, N per m/s: a pad sliding over a curved surface must follow its
    height, and the velocity damping resists exactly that motion (the canopy's strokes
    change the height under the pad at 1/3 and 1/2 Hz, by mm)."""
    ss = state_space(model, surface_motion=True)
    w = 2.0 * math.pi * frequency_hz
    f_per_position = frequency_response(ss, "f", "s_surf", np.array([w]), model.period_s)[0]
    return float(abs(f_per_position) / w)


def disturbance_iae(model: ForceLoopModel, duration_s: float = 1.0) -> float:
    """Integral of |contact force error| after a unit disturbance step, s (N s per N)."""
    return float(np.sum(np.abs(disturbance_response(model, duration_s))) * model.period_s)


def evaluate(model: ForceLoopModel, req: Requirements | None = None) -> dict:
    """The loop against the requirements over its variants: the worst damping ratio,
    overshoot (true, sensor) and settle time, the damping ratio with kv = 0, the margins and
    the encoder-noise sensitivity of the nominal model, and whether each holds."""
    req = req or Requirements()
    worst = {"zeta": math.inf, "overshoot_true": 0.0, "overshoot_sensor": 0.0,
             "settle_true_s": 0.0, "settle_sensor_s": 0.0, "disturbance_settle_s": 0.0,
             "disturbance_iae_s": 0.0}  # fmt: skip
    variants = []
    for ks in req.stiffness_scales:
        for ms in req.mass_scales:
            variant = model.scaled(stiffness=ks, mass=ms)
            pole = dominant_pole(variant)
            stable = is_stable(variant)
            entry = {"stiffness_scale": ks, "mass_scale": ms, "zeta": pole.zeta,
                     "ring_hz": pole.ring_hz, "stable": stable}  # fmt: skip
            if stable:
                entry.update(step_response(variant, step_N=req.step_N,
                                           duration_s=req.window_s).metrics())  # fmt: skip
                entry["disturbance_settle_s"] = disturbance_settle(variant, req.window_s)
                entry["disturbance_iae_s"] = disturbance_iae(variant, req.window_s)
            variants.append(entry)
            worst["zeta"] = min(worst["zeta"], pole.zeta if stable else -math.inf)
            for key in ("overshoot_true", "overshoot_sensor", "settle_true_s", "settle_sensor_s",
                        "disturbance_settle_s", "disturbance_iae_s"):  # fmt: skip
                value = entry.get(key)
                if worst[key] is None:
                    continue
                worst[key] = None if value is None else max(worst[key], value)
    no_kv = replace(model, kv_force=0.0)
    zeta_no_kv = dominant_pole(no_kv).zeta if is_stable(no_kv) else -1.0
    ok = {
        "zeta": worst["zeta"] >= req.zeta_min,
        "overshoot": all(worst[k] is not None and worst[k] <= req.overshoot_max
                         for k in ("overshoot_true", "overshoot_sensor")),
        "settle": all(worst[k] is not None and worst[k] <= req.settle_max_s
                      for k in ("settle_true_s", "settle_sensor_s")),
        "stable_without_velocity": (zeta_no_kv > 0) or not req.stable_without_velocity,
        "disturbance": req.disturbance_settle_max_s is None or (
            worst["disturbance_settle_s"] is not None
            and worst["disturbance_settle_s"] <= req.disturbance_settle_max_s),
        "disturbance_iae": req.disturbance_iae_max_s is None
        or worst["disturbance_iae_s"] <= req.disturbance_iae_max_s,
    }  # fmt: skip
    return {"worst": worst, "zeta_without_kv": zeta_no_kv, "ok": ok, "feasible": all(ok.values()),
            "variants": variants}  # fmt: skip


def score(result: dict, req: Requirements) -> float:
    """The worst requirement's ratio to its bound over the variants (<= 1: all met):
    zeta_min / zeta, overshoot / max (true and sensor), settle / max (true and sensor), the
    disturbance's settle / max and IAE / max; inf for an unstable variant or one that never
    settles."""
    w = result["worst"]
    ratios = [req.zeta_min / w["zeta"] if w["zeta"] > 0 else math.inf]
    for key in ("overshoot_true", "overshoot_sensor"):
        ratios.append(w[key] / req.overshoot_max)
    keys = [("settle_true_s", req.settle_max_s), ("settle_sensor_s", req.settle_max_s)]
    if req.disturbance_settle_max_s is not None:
        keys.append(("disturbance_settle_s", req.disturbance_settle_max_s))
    if req.disturbance_iae_max_s is not None:
        keys.append(("disturbance_iae_s", req.disturbance_iae_max_s))
    for key, bound in keys:
        ratios.append(math.inf if w[key] is None else w[key] / bound)
    return float(max(ratios))


DEFAULT_GRID = {
    "kp_force": (0.0, 0.01, 0.02, 0.04, 0.06, 0.08, 0.1, 0.12, 0.15, 0.2),
    "ki_force": (0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0),
    "kv_force": tuple(float(v) for v in range(20, 161, 10)),
}


def velocity_snr(model: ForceLoopModel, position_noise_std_m: float, step_N: float) -> float:
    """How well the encoders see the motion the damping is for: the largest pad speed in
    the passive contact's response to the setpoint's step over the velocity estimate's noise
    std
    (:func:`noise_std`). Below 1 the estimate of that motion is mostly quantisation: kv
    then damps only larger motions and injects noise into the rest."""
    # The passive contact's motion (no feedback at all: the feed-forward's step on the mass
    # and spring), the motion any damping is there to see.
    ss = state_space(replace(model, kp_force=0.0, ki_force=0.0, kv_force=0.0))
    N = int(round(0.3 / model.period_s))
    inputs = np.zeros((len(ss.inputs), N))
    inputs[0] = step_N
    # The true pad speed is the state v; read it through a temporary output row.
    ss.C["v"] = np.eye(ss.A.shape[0])[ss.states.index("v")]
    ss.D["v"] = np.zeros(len(ss.inputs))
    v_peak = float(np.max(np.abs(simulate_linear(ss, inputs)["v"])))
    return v_peak / noise_std(model, position_noise_std_m)["velocity_std_mps"]


def tune(
    model: ForceLoopModel,
    req: Requirements | None = None,
    grid: dict | None = None,
    *,
    position_noise_std_m: float | None = None,
) -> dict:
    """Grid search over (kp, ki, kv), each candidate judged on every variant of ``req``.

    With the encoders (model.velocity_cutoff_hz) and their noise figure:

    - the predicted force noise (:func:`noise_std`) enters the score against
      ``req.noise_max_fraction`` of the step;
    - when the encoders cannot see the step's motion (:func:`velocity_snr` below
      ``req.velocity_snr_min``) the requirements must hold without kv as well (the score is
      the worse of the loop with kv and without): kv is then no damping to count on, and
      it is capped where the damping force's noise, m kv sigma_v (sigma_v the velocity
      estimate's noise std), reaches ``req.damping_noise_max_fraction`` of the step.

    Gains that need kv to be stable are left out when ``req.stable_without_velocity``.
    Among the rest meeting every requirement (score <= 1): the largest ki (the integral is
    what rejects the joint friction the compensation leaves), then the smallest force noise
    from the encoders through kv (or the smallest kv without a noise figure), then the
    largest kp. With none: the smallest score (to 1 %), then the best score with kv, then
    the least noise. Returns the choice, its evaluation and score, and the search's
    bounds."""
    req = req or Requirements()
    grid = grid or DEFAULT_GRID
    encoders = position_noise_std_m is not None and model.velocity_cutoff_hz is not None
    kv_cap, snr, blind = math.inf, None, False
    if encoders:
        sigma_v = noise_std(model, position_noise_std_m)["velocity_std_mps"]
        snr = velocity_snr(model, position_noise_std_m, req.step_N)
        blind = snr < req.velocity_snr_min
        if blind:
            kv_cap = req.damping_noise_max_fraction * abs(req.step_N) / (model.mass_kg * sigma_v)
    kv_values = [kv for kv in grid["kv_force"] if kv <= kv_cap] or [min(grid["kv_force"])]

    def worst_zeta(m: ForceLoopModel) -> float:
        zetas = []
        for ks in req.stiffness_scales:
            for ms in req.mass_scales:
                v = m.scaled(stiffness=ks, mass=ms)
                zetas.append(dominant_pole(v).zeta if is_stable(v) else -1.0)
        return min(zetas)

    # The damping ratios first (cheap): the score is at least zeta_min / zeta.
    scored = []
    for kp in grid["kp_force"]:
        for ki in grid["ki_force"]:
            for kv in kv_values:
                m = model.with_gains(float(kp), float(ki), float(kv))
                no_kv = replace(m, kv_force=0.0)
                z0 = dominant_pole(no_kv).zeta if is_stable(no_kv) else -1.0
                if req.stable_without_velocity and z0 <= 0:
                    continue
                z = worst_zeta(m)
                if blind:
                    z = min(z, worst_zeta(no_kv))
                bound = req.zeta_min / z if z > 0 else math.inf
                scored.append((bound, m))
    if not scored:
        raise ValueError(
            "no gains in the grid are stable"
            + (" without velocity damping" if req.stable_without_velocity else "")
        )
    scored.sort(key=lambda e: e[0])

    def noise_of(m: ForceLoopModel) -> float:
        return noise_std(m, position_noise_std_m)["f_std_N"] if encoders else m.kv_force

    best_score, ranked, feasible = math.inf, [], []
    for bound, m in scored:
        if bound > 1.0 and bound > 1.01 * best_score:
            break
        result = evaluate(m, req)
        full = score(result, req)
        if encoders and req.noise_max_fraction is not None and not blind:
            result["noise_f_std_N"] = noise_of(m)
            full = max(full, noise_of(m) / (req.noise_max_fraction * abs(req.step_N)))
        value = max(full, score(evaluate(replace(m, kv_force=0.0), req), req)) if blind else full
        if value <= 1.0:
            feasible.append(((-m.ki_force, noise_of(m), -m.kp_force), m, result, value))
        ranked.append((m, result, value, full))
        best_score = min(best_score, value)
    if feasible:
        feasible.sort(key=lambda e: e[0])
        _, m, result, value = feasible[0]
        chosen = "feasible"
    else:
        near = [e for e in ranked if e[2] <= 1.01 * best_score]
        m, result, value, _ = min(near, key=lambda e: (e[3], noise_of(e[0])))
        chosen = "least violation (no gains meet every requirement)"
    return {
        "kp_force": m.kp_force, "ki_force": m.ki_force, "kv_force": m.kv_force,
        "choice": chosen, "score": value, "feasible_count": len(feasible),
        "searched": len(scored), "kv_cap": None if math.isinf(kv_cap) else kv_cap,
        "velocity_snr": snr, "kv_blind": blind, "evaluation": result,
    }  # fmt: skip


# ---------------------------------------------------------------------------------------
# A scenario's loop, measured and analysed.


HUNT_CROSSLEY_S_PER_M = 5.0
"""The table's and the canopy's ``hunt_crossley_dissipation`` (models/*.sdf; against the
rigid pad the compliant body's value is the pair's): linearised at force F0 the contact
damping is d F0."""


def setpoint_levels(scenario) -> tuple[float, float]:
    """(high, low) of the task's force setpoint, N (equal for a constant one)."""
    return float(scenario.task.force_high_N), float(scenario.task.force_low_N)


def tool_mass_kg(scenario) -> float:
    """Mass below the force sensor's weld (the tool), from the robot model."""
    from mobile_osf.diagrams.station import make_controller_plant

    plant = make_controller_plant(scenario).plant
    return float(plant.GetJointByName("ft_sensor").frame_on_child().body().default_mass())


def model_for_scenario(
    scenario,
    *,
    stiffness_N_per_m: float | None = None,
    mass_kg: float | None = None,
) -> ForceLoopModel:
    """The loop of a built scenario: its gains, its sensor stage, its velocity estimate
    (the encoders' when enabled, else the plant's own), the effective mass from the
    controller's Lambda at the contact pose (or ``mass_kg``), the contact stiffness given
    (measure it: :func:`probe_contact`) or else the hydroelastic estimate at the mean
    setpoint, and the Hunt-Crossley damping at that force."""
    high, low = setpoint_levels(scenario)
    F0 = 0.5 * (abs(high) + abs(low))
    if stiffness_N_per_m is None:
        stiffness_N_per_m = hydroelastic_stiffness_estimate(scenario.scene, F0)
    if mass_kg is None:
        mass_kg = effective_mass(scenario)["mass_kg"]
    g = scenario.gains
    return ForceLoopModel(
        mass_kg=float(mass_kg),
        stiffness_N_per_m=float(stiffness_N_per_m),
        contact_damping_Ns_per_m=HUNT_CROSSLEY_S_PER_M * F0,
        tool_mass_kg=tool_mass_kg(scenario),
        kp_force=g.kp_force,
        ki_force=g.ki_force,
        kv_force=g.kv_force,
        period_s=g.period_s,
        sensor_cutoff_hz=scenario.force_sensor.cutoff_hz,
        velocity_cutoff_hz=(
            scenario.encoders.velocity_cutoff_hz if scenario.encoders.enabled else None
        ),
    )


def probe_overrides(
    scenario_name: str, *, switch_period_s: float = 1.0, amplitude_N: float = 2.5
) -> tuple[list[str], float]:
    """Overrides that turn a force scenario into a contact probe on ideal hardware: the pad
    still (no strokes, base still), the setpoint a square wave about the scenario's mean
    (its own levels if it has two, else +-amplitude_N), switching every switch_period_s
    from task.start_s; and a duration covering three switches after settling. Returns
    (overrides, duration_s)."""
    from mobile_osf.diagrams.run import build_scenario

    s = build_scenario(scenario_name)
    high, low = setpoint_levels(s)
    if high == low:
        high, low = high + amplitude_N, low - amplitude_N
    overrides = [
        "hardware=ideal",
        "move_base=false",
        "task.sine_amplitude_W=[0,0,0]",
        "task.sine2_amplitude_W=[0,0,0]",
        f"task.force_high_N={high}",
        f"task.force_low_N={low}",
        f"task.force_switch_period_s={switch_period_s}",
        # Steps, not ramps: the probe is there to excite the contact's mode.
        "task.force_switch_ramp_s=0.0",
    ]
    duration = s.task.start_s + 3.0 * switch_period_s
    return overrides, duration


def probe_contact(
    scenario_name: str, *, switch_period_s: float = 1.0, extra: tuple[str, ...] = ()
) -> dict:
    """Measures the contact's stiffness in a short simulation (:func:`probe_overrides`, about
    5 s of simulated time, then ``extra`` overrides): the steady force against the pad's
    position along the force axis at the two setpoint levels
    (:func:`stiffness_from_signals`), and the measured steps (for the ringing frequency)."""
    overrides, duration = probe_overrides(scenario_name, switch_period_s=switch_period_s)
    overrides = [*overrides, *extra]
    result = simulate_scenario(scenario_name, overrides, duration)
    signals = force_signals(result)
    first = result.metrics["first_contact_s"] or 0.0
    out = stiffness_from_signals(signals, t_start=first + 0.3)
    out["overrides"] = overrides
    out["duration_s"] = duration
    out["scenario"] = result.scenario
    out["signals"] = signals
    out["steps"] = measured_steps(signals, first + result.scenario.metrics.settle_s)
    return out


def predicted(
    model: ForceLoopModel,
    *,
    step_N: float = -5.0,
    window_s: float = 1.0,
    position_noise_std_m: float | None = None,
) -> dict:
    """The model's numbers for one set of gains: the dominant pair, the damping ratio
    without kv, the margins, the step metrics and ringing frequency, and the encoder
    noise's effect (with a position noise figure and encoders)."""
    pole = dominant_pole(model)
    no_kv = replace(model, kv_force=0.0)
    sr = step_response(model, step_N=step_N, duration_s=window_s)
    mg = margins(model)
    out = {
        "gains": {"kp_force": model.kp_force, "ki_force": model.ki_force,
                  "kv_force": model.kv_force},
        "stable": is_stable(model),
        "zeta": pole.zeta, "ring_hz": pole.ring_hz, "wn_radps": pole.wn_radps,
        "zeta_without_kv": dominant_pole(no_kv).zeta if is_stable(no_kv) else None,
        "poles_z": [[float(z.real), float(z.imag)] for z in closed_loop_poles(model)],
        "margins": asdict(mg),
        **sr.metrics(),
        "ring_step_hz": ringing_frequency_hz(sr.t, sr.f, step_N, sr.k0),
        "disturbance_settle_s": disturbance_settle(model, window_s),
        "disturbance_iae_s": disturbance_iae(model, window_s),
        "surface_following_N_per_mps_0p5Hz": surface_following(model, 0.5),
        "effective_p_gain": model.mass_kg * model.kp_force,
        "effective_i_gain_per_s": model.mass_kg * model.ki_force,
    }  # fmt: skip
    if position_noise_std_m and model.velocity_cutoff_hz is not None:
        out["encoder_noise"] = noise_std(model, position_noise_std_m)
    return out


def validation_overrides(scenario_name: str, hardware: str) -> tuple[list[str], float]:
    """How to see a scenario's force steps: as it is when its setpoint is a square wave
    (long enough for two steps after the metrics' settle window; its switches as steps,
    unramped, since the model's response is to a step), else the contact probe on
    ``hardware``. Returns (overrides, duration_s)."""
    from mobile_osf.diagrams.run import build_scenario

    s = build_scenario(scenario_name)
    high, low = setpoint_levels(s)
    if high != low:
        half = s.task.force_switch_period_s
        # The model's step response is to steps: the scenario's switches as steps.
        steps = [f"hardware={hardware}", "task.force_switch_ramp_s=0.0"]
        return steps, s.task.start_s + 3.0 * half
    overrides, duration = probe_overrides(scenario_name)
    overrides[0] = f"hardware={hardware}"
    return overrides, duration


def measure(scenario_name: str, overrides: list[str], duration_s: float) -> dict:
    """One run: its metrics.json force numbers, its steps seen through, and their mean
    and worst overshoot, settle time and ringing (``None`` settle: a step that did not
    settle before the next switch)."""
    result = simulate_scenario(scenario_name, overrides, duration_s)
    signals = force_signals(result)
    m = result.metrics
    first = m["first_contact_s"] or 0.0
    steps = measured_steps(signals, first + result.scenario.metrics.settle_s)
    keys = [k for k in m if k.startswith("force_")] + ["first_contact_s", "status"]
    summary = {}
    for key in ("overshoot_true", "overshoot_sensor", "settle_true_s", "settle_sensor_s",
                "ring_true_hz"):  # fmt: skip
        values = [st[key] for st in steps]
        known = [v for v in values if v is not None]
        summary[key] = {
            "mean": float(np.mean(known)) if known else None,
            "worst": (float(np.max(known)) if known and len(known) == len(values) else None),
        }
    return {
        "overrides": list(overrides), "duration_s": duration_s,
        "metrics": {k: m[k] for k in keys}, "summary": summary,
        "steps": [{k: v for k, v in st.items() if not isinstance(v, np.ndarray)}
                  for st in steps],
        "_steps": steps, "_scenario": result.scenario,
    }  # fmt: skip


def _gain_overrides(gains: dict) -> list[str]:
    return [f"gains.{k}={gains[k]:g}" for k in ("kp_force", "ki_force", "kv_force")]


def _gains_of(model: ForceLoopModel) -> dict:
    return {"kp_force": model.kp_force, "ki_force": model.ki_force, "kv_force": model.kv_force}


def analyse(
    scenario_name: str,
    *,
    overrides: list[str] = (),
    stiffness_N_per_m: float | None = None,
    probe: bool = True,
    tune_gains: bool = True,
    proposed: dict[str, dict] | None = None,
    requirements: Requirements | None = None,
    validate: bool = False,
    error_run_s: float | None = None,
    hardware: tuple[str, ...] = ("paper", "ideal"),
    out_dir: str | Path | None = None,
) -> dict:
    """The force loop of a built-in scenario (issue 10), as numbers for the CLI.

    - ``contact``: the stiffness measured by :func:`probe_contact` (a 5 s ideal-hardware
      run; ``probe=False`` uses ``stiffness_N_per_m`` or the hydroelastic estimate), the
      hydroelastic estimate, the effective mass (:func:`effective_mass`), the encoders'
      count along the force axis;
    - per hardware profile in ``hardware`` (``profiles``): the model with the scenario's
      gains (``current``, :func:`predicted`), the gains :func:`tune` picks (``tuned``,
      with ``tune_gains``; the requirements' disturbance IAE bound defaults to the current
      gains' own: reject the friction no worse than today) and the gains ``proposed``
      (``proposed[profile]``, a dict of kp_force, ki_force, kv_force; default the tuned
      ones) with their prediction;
    - with ``validate``, per profile: runs of the scenario's steps
      (:func:`validation_overrides`: the scenario itself when its setpoint is a square
      wave, else the contact probe on that hardware) with the current and the proposed
      gains, ``measured`` beside ``predicted`` for the same run's contact (two runs of
      ~10 s per profile);
    - with ``error_run_s``, per profile: the scenario itself that long, current and
      proposed gains: its force error metrics (``error_runs``);
    - with ``out_dir``: ``out_dir/force_loop_<scenario>.png`` (:func:`plot_analysis`) and
      ``.json`` (this dict).

    ``overrides`` are --set style changes applied to every model and run (e.g. a JR3
    stage, ``force_sensor.cutoff_hz=7.8125``)."""
    import json

    from mobile_osf.diagrams.run import build_scenario

    requirements = requirements or Requirements()
    out: dict = {"scenario": scenario_name, "overrides": list(overrides)}
    base = build_scenario(scenario_name, overrides=list(overrides))
    contact: dict = {}
    if probe and stiffness_N_per_m is None:
        measured_contact = probe_contact(scenario_name)
        stiffness_N_per_m = measured_contact["stiffness_N_per_m"]
        contact["probe"] = {
            k: measured_contact[k]
            for k in ("levels_N", "positions_m", "surface_position_m", "overrides")
        }
        contact["probe"]["ring_true_hz"] = [st["ring_true_hz"] for st in measured_contact["steps"]]
    high, low = setpoint_levels(base)
    mean_force = 0.5 * (abs(high) + abs(low))
    estimate = hydroelastic_stiffness_estimate(base.scene, mean_force)
    stiffness = stiffness_N_per_m or estimate
    mass = effective_mass(base)
    noise_m = mass["encoder_noise_std_m"]
    contact.update({
        "stiffness_N_per_m": stiffness, "hydroelastic_estimate_N_per_m": estimate,
        "deflection_per_5N_m": 5.0 / stiffness,
        "encoder_noise_std_m": noise_m, "encoder_count_m": noise_m * math.sqrt(12.0),
        "hunt_crossley_damping_Ns_per_m": HUNT_CROSSLEY_S_PER_M * mean_force,
        **{k: mass[k] for k in ("mass_kg", "lambda_zz_kg", "all_free_kg", "held_axes")},
    })  # fmt: skip
    out["contact"] = contact
    step_N = (low - high) if high != low else -5.0
    out["profiles"] = {}
    figure_data = {}
    for hw in hardware:
        hw_overrides = [f"hardware={hw}", *overrides]
        scenario = build_scenario(scenario_name, overrides=hw_overrides)
        model = model_for_scenario(scenario, stiffness_N_per_m=stiffness,
                                   mass_kg=mass["mass_kg"])  # fmt: skip
        current = predicted(model, step_N=step_N, position_noise_std_m=noise_m)
        entry = {"model": asdict(model), "current": current}
        # With the joints moving anyway (strokes, a moving base) the counts dither and the
        # velocity estimate tracks: the encoders' blindness to sub-count motion is then moot.
        dithered = joints_moving(scenario)
        req = replace(
            requirements,
            step_N=step_N,
            stable_without_velocity=requirements.stable_without_velocity
            and model.velocity_cutoff_hz is not None
            and not dithered,
            velocity_snr_min=0.0 if dithered else requirements.velocity_snr_min,
            disturbance_iae_max_s=(
                requirements.disturbance_iae_max_s
                if requirements.disturbance_iae_max_s is not None
                else disturbance_iae(model)
            ),
        )
        entry["requirements"] = asdict(req)
        proposed_model = None
        if tune_gains:
            t = tune(model, req, position_noise_std_m=noise_m)
            tuned_model = model.with_gains(t["kp_force"], t["ki_force"], t["kv_force"])
            entry["tuned"] = {
                "choice": t["choice"], "score": t["score"],
                "feasible_count": t["feasible_count"], "searched": t["searched"],
                "kv_cap": t["kv_cap"], "velocity_snr": t["velocity_snr"],
                "kv_blind": t["kv_blind"], "worst_over_variants": t["evaluation"]["worst"],
                **predicted(tuned_model, step_N=step_N, position_noise_std_m=noise_m),
            }  # fmt: skip
            proposed_model = tuned_model
        if proposed and hw in proposed:
            g = proposed[hw]
            proposed_model = model.with_gains(g["kp_force"], g["ki_force"], g["kv_force"])
        if proposed_model is not None:
            result = evaluate(proposed_model, req)
            entry["proposed"] = {
                "score": score(result, req), "worst_over_variants": result["worst"],
                "variants": result["variants"],
                **predicted(proposed_model, step_N=step_N, position_noise_std_m=noise_m),
            }  # fmt: skip
            # What a setpoint ramped over one period of the ringing would give (a change
            # of the task reference, not of the gains), with kv and without it.
            ring = entry["proposed"]["ring_hz"]
            if ring > 0:
                ramp = round(1.0 / ring, 3)
                entry["proposed"]["with_setpoint_ramp"] = {
                    "ramp_s": ramp,
                    **step_response(proposed_model, step_N=step_N, ramp_s=ramp).metrics(),
                    "without_kv": step_response(
                        replace(proposed_model, kv_force=0.0), step_N=step_N, ramp_s=ramp
                    ).metrics() if is_stable(replace(proposed_model, kv_force=0.0)) else None,
                }  # fmt: skip
        runs, predictions = {}, {}
        gain_sets = {"current": model}
        if proposed_model is not None:
            gain_sets["proposed"] = proposed_model
        if validate:
            ov, duration = validation_overrides(scenario_name, hw)
            for which, m in gain_sets.items():
                run = measure(scenario_name, [*ov, *overrides, *_gain_overrides(_gains_of(m))],
                              duration)  # fmt: skip
                # The model of this run's own contact (the probe holds the pad still).
                run_model = model_for_scenario(
                    run["_scenario"], stiffness_N_per_m=stiffness,
                    mass_kg=effective_mass(run["_scenario"])["mass_kg"],
                )  # fmt: skip
                run_step = (run["_steps"][0]["to_N"] - run["_steps"][0]["from_N"]
                            if run["_steps"] else step_N)  # fmt: skip
                predictions[which] = run_model
                runs[which] = run
                run["predicted"] = predicted(run_model, step_N=run_step)
            entry["measured"] = {
                k: {kk: vv for kk, vv in v.items() if not kk.startswith("_")}
                for k, v in runs.items()
            }
        if error_run_s:
            entry["error_runs"] = {}
            for which, m in gain_sets.items():
                result = simulate_scenario(
                    scenario_name, [*hw_overrides, *_gain_overrides(_gains_of(m))], error_run_s
                )
                entry["error_runs"][which] = {
                    "gains": _gains_of(m), "duration_s": error_run_s,
                    **{k: result.metrics[k] for k in result.metrics
                       if k.startswith("force_error")},
                }  # fmt: skip
        out["profiles"][hw] = entry
        figure_data[hw] = {"model": model, "proposed": proposed_model, "runs": runs,
                           "predictions": predictions, "step_N": step_N}  # fmt: skip
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        png = out_dir / f"force_loop_{scenario_name}.png"
        plot_analysis(png, scenario_name, figure_data)
        out["figure"] = str(png)
        (out_dir / f"force_loop_{scenario_name}.json").write_text(
            json.dumps(_jsonable(out), indent=2) + "\n"
        )
    return _jsonable(out)


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.floating | np.integer | np.bool_):
        value = value.item()
    if isinstance(value, complex):
        return [value.real, value.imag]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


# ---------------------------------------------------------------------------------------
# The figure.


def root_locus_kv(model: ForceLoopModel, kv_values: np.ndarray) -> list[np.ndarray]:
    """Closed-loop poles (s-plane, rad/s) for each kv, the other gains as in ``model``."""
    return [s_plane(closed_loop_poles(replace(model, kv_force=float(kv))), model.period_s)
            for kv in kv_values]  # fmt: skip


def plot_analysis(path, scenario_name: str, data: dict) -> None:
    """Per hardware profile, one row: the root locus of the least-damped pole pair
    against kv_force (0..300 1/s) with the scenario's kp, ki and with the proposed ones
    (contact stiffness x0.5 triangles, x2 squares, faint; the large dot is the actual
    kv), and the step
    response, model (solid) against measured (dashed), of the true contact force and the
    sensor reading, with the scenario's and with the proposed gains. ``data``: {profile:
    {"model", "proposed" (or None), "runs" and "predictions" (from analyse's
    validation, may be empty), "step_N"}}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    profiles = list(data)
    fig, axes = plt.subplots(len(profiles), 3, figsize=(16, 4.6 * len(profiles)), squeeze=False)
    kv_values = np.linspace(0.0, 300.0, 151)
    for row, hw in enumerate(profiles):
        d = data[hw]
        model, tuned, runs = d["model"], d["proposed"], d["runs"]
        ax = axes[row][0]
        for label, m, color in (("scenario's kp, ki", model, "C0"),
                                ("proposed kp, ki", tuned, "C3")):  # fmt: skip
            if m is None:
                continue
            # Points, not lines: the least-damped pair can switch branches as kv grows.
            for scale, marker in ((1.0, "o"), (0.5, "v"), (2.0, "s")):
                locus = root_locus_kv(m.scaled(stiffness=scale), kv_values)
                pts = np.array([_dominant_s(p, m.period_s) for p in locus])
                name = f"{label} (kv 0..300)" if scale == 1.0 else f"{label}, k x{scale:g}"
                ax.plot(pts[:, 0], pts[:, 1] / (2 * math.pi), marker, color=color, ms=2.0,
                        ls="none", alpha=1.0 if scale == 1.0 else 0.45, label=name)  # fmt: skip
                if scale == 1.0:
                    here = s_plane(closed_loop_poles(m), m.period_s)
                    mark = _dominant_s(here, m.period_s)
                    ax.plot(mark[0], mark[1] / (2 * math.pi), "o", color=color, ms=8,
                            mec="k")  # fmt: skip
                    ax.annotate(
                        f"kv={m.kv_force:g}",
                        (mark[0], mark[1] / (2 * math.pi)),
                        textcoords="offset points",
                        xytext=(5, 5),
                        fontsize=8,
                    )
        # zeta = 0.5: Re s = -|Im s| / sqrt(3).
        w = np.linspace(0, 2 * math.pi * 60, 10)
        ax.plot(-w / math.sqrt(3.0), w / (2 * math.pi), color="0.5", lw=0.8)
        ax.text(-2 * math.pi * 12 / math.sqrt(3.0), 12, " zeta 0.5", fontsize=8, color="0.4")
        ax.axvline(0, color="k", lw=0.8)
        ax.set_xlim(-250, 60)
        ax.set_ylim(0, 60)
        ax.set_xlabel("Re s (1/s)")
        ax.set_ylabel("ringing (Hz)")
        ax.set_title(f"{scenario_name} [{hw}]: least-damped pair vs kv_force", fontsize=10)
        ax.legend(fontsize=7, loc="upper left")
        for col, which in enumerate(("current", "proposed"), start=1):
            ax = axes[row][col]
            m = d["predictions"].get(which) or (model if which == "current" else tuned)
            if m is None:
                ax.axis("off")
                continue
            run = runs.get(which)
            step_N = d["step_N"]
            if run and run["_steps"]:
                st = run["_steps"][0]
                step_N = st["to_N"] - st["from_N"]
            sr = step_response(m, step_N=step_N, duration_s=0.5)
            t = (sr.t - sr.t[sr.k0]) * 1e3
            ax.plot(t, sr.f / step_N, color="C0", lw=1.5, label="model: true force")
            ax.plot(t, sr.sensor / step_N, color="C1", lw=1.5, label="model: sensor")
            if run and run["_steps"]:
                st = run["_steps"][0]
                ax.plot(
                    st["time"] * 1e3,
                    st["true"] / step_N,
                    color="C0",
                    lw=0.8,
                    ls="--",
                    label=f"measured: true ({st['from_N']:g} -> {st['to_N']:g} N)",
                )
                ax.plot(st["time"] * 1e3, st["sensor"] / step_N, color="C1", lw=0.8,
                        ls="--", label="measured: sensor")  # fmt: skip
            ax.axhspan(0.95, 1.05, color="0.9")
            ax.axhline(1.2, color="0.6", lw=0.6, ls=":")
            ax.set_xlim(-10, 500)
            ax.set_xlabel("time after the step (ms)")
            ax.set_ylabel("force change / step")
            p = dominant_pole(m)
            ax.set_title(
                f"{which}: kp {m.kp_force:g}, ki {m.ki_force:g}, kv {m.kv_force:g}"
                f" (model zeta {p.zeta:.2f} at {p.ring_hz:.1f} Hz)",
                fontsize=10,
            )
            ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _dominant_s(s: np.ndarray, period_s: float = 1e-3) -> tuple[float, float]:
    """The least-damped oscillatory pole (upper half-plane, below Nyquist) of s-plane
    poles, else the slowest."""
    s = s[np.isfinite(s)]
    upper = s[(s.imag > 1e-6) & (s.imag < math.pi / period_s - 1e-6)]
    if upper.size:
        z = upper[np.argmax(upper.real / np.abs(upper))]
        return float(z.real), float(z.imag)
    z = s[np.argmax(s.real)]
    return float(z.real), 0.0
