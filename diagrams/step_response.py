"""Step-response metrics of a force setpoint's steps (numpy only): the run's metrics
(diagrams/run.py) and the force-loop model (diagrams/force_loop.py) share these
definitions."""

import math

import numpy as np


def setpoint_switches(desired: np.ndarray) -> np.ndarray:
    """Sample indices where the setpoint starts to change: the first sample of each run of
    changes (a ramped switch changes the setpoint over several samples)."""
    changed = np.diff(desired) != 0
    return np.flatnonzero(changed & ~np.r_[False, changed[:-1]]) + 1


def one_step_response(
    t: np.ndarray,
    desired: np.ndarray,
    force: np.ndarray,
    k: int,
    end: int,
    *,
    band_fraction: float = 0.05,
    overshoot_window_s: float = math.inf,
) -> tuple[float, float | None]:
    """(overshoot as a fraction of the step, settling time in s or None) of the step that
    starts at sample ``k``, over the window ``k:end``; see :func:`step_response_metrics`."""
    # The setpoint the step goes to: where it rests at the window's end (a ramped switch
    # reaches it a ramp's time after k).
    new, old = desired[end - 1], desired[k - 1]
    step = abs(new - old)
    direction = np.sign(new - old)
    f = force[k:end]
    # The overshoot is the step's own transient: within overshoot_window_s of the switch
    # (later excursions are disturbances, which the force error metrics count).
    near = f[: max(1, int(np.searchsorted(t[k:end] - t[k], overshoot_window_s, "right")))]
    beyond = np.maximum((near - new) * direction, (old - near) * direction)
    overshoot = max(0.0, float(beyond.max()) / step)
    outside = np.flatnonzero(np.abs(f - new) > band_fraction * step)
    if outside.size and outside[-1] == f.size - 1:
        return overshoot, None
    first_inside = k + (outside[-1] + 1 if outside.size else 0)
    return overshoot, float(t[first_inside] - t[k])


def counted_steps(
    t: np.ndarray, switches: np.ndarray, t_start: float, half_period_s: float
) -> list[tuple[int, int]]:
    """The (switch, window end) sample pairs of the steps the metrics count: from
    ``t_start`` on (and not at sample 0), each window running to the next switch or the
    run's end; a window the run's end cuts before a full ``half_period_s`` is left out
    (within a sample of it counts as full)."""
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    ends = np.append(switches, t.size)[1:].astype(int)
    steps = []
    for k, end in zip(switches, ends, strict=True):
        if t[k] < t_start or k == 0:
            continue
        if end == t.size and t[-1] - t[k] < half_period_s - 1.5 * dt:
            continue
        steps.append((int(k), int(end)))
    return steps


def step_response_metrics(
    t: np.ndarray,
    desired: np.ndarray,
    force: np.ndarray,
    switches: np.ndarray,
    t_start: float,
    *,
    half_period_s: float,
    band_fraction: float = 0.05,
    overshoot_window_s: float = math.inf,
) -> tuple[float | None, float | None]:
    """(worst overshoot as a fraction of the step, worst settling time in s) of ``force``
    over the setpoint steps of ``desired`` at sample indices ``switches`` (where each step
    starts; a ramped one reaches its new value later) from ``t_start``.

    A step's window runs from its switch to the next switch (or the run's end). Overshoot:
    the largest excursion, within ``overshoot_window_s`` of the switch, beyond the new
    setpoint in the step's direction, or beyond the old one against it (a response that
    first moves the wrong way, or loses contact), over |step|; 0 if neither happens.
    Settling time: from the switch to the first sample after which the force stays within
    ``band_fraction`` |step| of the new setpoint to the window's end; None when the window
    ends outside that band, since not settling within a half-period of the square wave is
    a result, not missing data. A window cut by the run's end before a full
    ``half_period_s`` is skipped (the response was not seen through); (None, None) when no
    step is left: a constant setpoint, or none after ``t_start``."""
    overshoot, settle, counted = 0.0, 0.0, 0
    for k, end in counted_steps(t, switches, t_start, half_period_s):
        step_overshoot, step_settle = one_step_response(
            t, desired, force, k, end,
            band_fraction=band_fraction, overshoot_window_s=overshoot_window_s,
        )  # fmt: skip
        overshoot = max(overshoot, step_overshoot)
        counted += 1
        settle = None if step_settle is None or settle is None else max(settle, step_settle)
    if counted == 0:
        return None, None
    return overshoot, settle


def mean_step_settle_s(
    t: np.ndarray,
    desired: np.ndarray,
    force: np.ndarray,
    switches: np.ndarray,
    t_start: float,
    *,
    half_period_s: float,
    band_fraction: float = 0.05,
) -> float | None:
    """Settling time, s, of the mean step response, the worse of the rising and the falling
    steps: each step's response over its window, normalised to go from 0 (the old
    setpoint) to 1 (the new), averaged over the steps of one direction
    (:func:`counted_steps`); then the first sample after which that mean stays
    within ``band_fraction`` of 1 to the shortest window's end. None when either direction's
    mean never settles, or there is no step.

    The mean of n steps keeps the loop's own response and divides noise independent from
    step to step by about sqrt(n) (so the figure falls somewhat with more steps): the
    strict per-step figure measures the noise as well (a force whose steady fluctuation
    reaches the band never settles by it). Rising and falling steps are averaged apart, so
    an offset or an asymmetry between them (which would cancel in a common mean) shows."""
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    by_direction: dict[bool, list[np.ndarray]] = {True: [], False: []}
    for k, end in counted_steps(t, switches, t_start, half_period_s):
        new, old = desired[end - 1], desired[k - 1]
        if new == old:
            continue
        by_direction[bool(new > old)].append((force[k:end] - old) / (new - old))
    worst = None
    for responses in by_direction.values():
        if not responses:
            continue
        n = min(r.size for r in responses)
        mean = np.mean([r[:n] for r in responses], axis=0)
        outside = np.flatnonzero(np.abs(mean - 1.0) > band_fraction)
        if outside.size and outside[-1] == n - 1:
            return None
        settle = float((outside[-1] + 1 if outside.size else 0) * dt)
        worst = settle if worst is None else max(worst, settle)
    return worst
