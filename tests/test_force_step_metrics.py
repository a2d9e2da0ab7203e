"""Step-response metrics of a square-wave force setpoint: `step_response_metrics` on
synthetic responses with known overshoot and settling time, then the four metrics.json keys
of one short force run."""

import math

import numpy as np
import pytest

from mobile_osf.diagrams.run import build_scenario, run, step_response_metrics
from mobile_osf.diagrams.step_response import mean_step_settle_s, setpoint_switches

DT = 1e-3  # Sample period of the synthetic logs, s (the logs' own: 1 kHz).
HALF_PERIOD = 0.5  # Time between setpoint switches, s.
BAND = 0.05  # The settling band, a fraction of the step.


def first_order(tau: float):
    """Unit step response of 1 / (tau s + 1)."""
    return lambda s: 1.0 - np.exp(-s / tau)


def second_order(zeta: float, f_d: float):
    """Unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2), damped frequency f_d Hz."""
    w_d = 2.0 * math.pi * f_d
    w_n = w_d / math.sqrt(1.0 - zeta**2)
    phi = math.acos(zeta)
    return lambda s: 1.0 - np.exp(-zeta * w_n * s) * np.sin(w_d * s + phi) / math.sqrt(1 - zeta**2)


def square_wave(responses, *, high=20.0, low=15.0, windows=3, cut=0):
    """(t, desired, force, switches): a setpoint starting at ``high`` switching every
    HALF_PERIOD, ``windows`` half-periods long less ``cut`` samples, the force following
    each step from the old level by ``responses[i]`` (cycled) of the time since switch i."""
    m = round(HALF_PERIOD / DT)
    n = windows * m - cut
    t = np.arange(n) * DT
    level = np.where((np.arange(n) // m) % 2 == 0, high, low)
    force = level.astype(float)
    for i, k in enumerate(range(m, n, m)):
        old, new = level[k - 1], level[k]
        s = t[k : k + m] - t[k]
        force[k : k + m] = old + (new - old) * responses[i % len(responses)](s)
    switches = np.flatnonzero(np.diff(level) != 0) + 1
    return t, level, force, switches


def metrics(t, desired, force, switches, t_start=0.0):
    return step_response_metrics(t, desired, force, switches, t_start, half_period_s=HALF_PERIOD)


def test_first_order_step_has_no_overshoot_and_settles_at_tau_ln20():
    """A first-order response never passes the new setpoint; it enters the 5 % band for good
    at tau ln(1 / 0.05), to within one sample."""
    tau = 0.04
    t, desired, force, switches = square_wave([first_order(tau)])
    assert len(switches) == 2
    overshoot, settle = metrics(t, desired, force, switches)
    assert overshoot == 0.0
    assert 0.0 <= settle - tau * math.log(1.0 / BAND) < DT


@pytest.mark.parametrize("high, low", [(20.0, 15.0), (15.0, 20.0)], ids=["down_up", "up_down"])
@pytest.mark.parametrize("zeta", [0.2, 0.5])
def test_underdamped_step_overshoot_and_settling(zeta, high, low):
    """A second-order response overshoots by exp(-pi zeta / sqrt(1 - zeta^2)) of the step,
    the same for a step down as for a step up, and settles where the response last leaves
    the 5 % band (found on a 100x finer grid), to within one sample."""
    response = second_order(zeta, f_d=25.0)
    t, desired, force, switches = square_wave([response], high=high, low=low)
    overshoot, settle = metrics(t, desired, force, switches)
    expected = math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta**2))
    assert overshoot == pytest.approx(expected, rel=0.01)
    fine = np.arange(0.0, HALF_PERIOD, DT / 100)
    outside = np.flatnonzero(np.abs(response(fine) - 1.0) > BAND)
    direct = fine[outside[-1] + 1]
    assert abs(settle - direct) <= DT
    # The decay envelope bounds it: |y - 1| <= exp(-zeta wn s) / sqrt(1 - zeta^2).
    w_n = 2.0 * math.pi * 25.0 / math.sqrt(1.0 - zeta**2)
    envelope = -math.log(BAND * math.sqrt(1.0 - zeta**2)) / (zeta * w_n)
    assert settle <= envelope + DT


def test_worst_step_is_reported():
    """Over several steps the metrics are the worst one's: the largest overshoot and the
    longest settling time."""
    soft, hard = second_order(0.6, 25.0), second_order(0.2, 25.0)
    t, desired, force, switches = square_wave([soft, hard, soft], windows=4)
    both = metrics(t, desired, force, switches)
    t1, d1, f1, s1 = square_wave([hard], windows=2)
    assert both == pytest.approx(metrics(t1, d1, f1, s1))


def test_moving_the_wrong_way_counts_as_overshoot():
    """A response that first moves away from the new setpoint, past the old one (as a lost
    contact does on a step up), counts by how far it goes past the old level."""

    def wrong_way(s):
        return np.where(s < 0.01, -0.3, 1.0)

    t, desired, force, switches = square_wave([wrong_way], high=15.0, low=20.0, windows=2)
    overshoot, settle = metrics(t, desired, force, switches)
    assert overshoot == pytest.approx(0.3)
    assert settle == pytest.approx(0.01)


def test_window_cut_by_next_switch_before_settling_never_settles():
    """A response too slow to settle within the half-period has not settled: None, while its
    overshoot (none) is still reported."""
    t, desired, force, switches = square_wave([first_order(HALF_PERIOD)])
    overshoot, settle = metrics(t, desired, force, switches)
    assert overshoot == 0.0
    assert settle is None


def test_window_cut_by_run_end_is_skipped():
    """A last step the run ends in the middle of is not counted: alone it leaves no metric;
    after full steps it changes nothing, even if it has not settled (or rung) yet."""
    response = second_order(0.2, 25.0)
    half = round(HALF_PERIOD / DT) // 2
    assert metrics(*square_wave([response], windows=2, cut=half)) == (None, None)
    # Ending on the last sample before the next switch would come is a full step.
    full = metrics(*square_wave([response], windows=2))
    assert full[0] is not None and full[1] is not None
    wild = [response, lambda s: 3.0 * np.ones_like(s)]
    assert metrics(*square_wave(wild, windows=3, cut=half)) == pytest.approx(full)


def test_constant_setpoint_and_steps_before_start_give_none():
    """No square wave (a constant setpoint), or no switch from t_start on: no step metrics;
    a switch before t_start (first contact + settle_s) is ignored."""
    t = np.arange(1000) * DT
    constant = np.full_like(t, 20.0)
    switches = np.flatnonzero(np.diff(constant) != 0) + 1
    assert metrics(t, constant, constant + 0.01 * np.sin(50 * t), switches) == (None, None)
    response = second_order(0.2, 25.0)
    t, desired, force, switches = square_wave([response], windows=3)
    assert metrics(t, desired, force, switches, t_start=t[-1]) == (None, None)
    wild = [lambda s: 3.0 * np.ones_like(s), response]
    after_first = t[switches[0]] + DT
    assert metrics(*square_wave(wild, windows=3), t_start=after_first) == pytest.approx(
        metrics(t, desired, force, switches, t_start=after_first)
    )


def test_force_run_reports_finite_step_metrics():
    """A short square-wave force run on the table gives all six step metrics, and the exact
    contact force overshoots at least as much as the (filtered) sensor shows."""
    scenario = build_scenario(
        "force_stationary",
        overrides=[
            "hardware=ideal",
            "metrics.settle_s=0.25",
            "task.force_switch_period_s=0.5",
            "task.start_s=0.5",
        ],
        duration_s=2.5,
    )
    m = run(scenario=scenario, out_dir=None, figure=False).metrics
    assert m["status"] == "ok"
    keys = (
        "force_step_overshoot_fraction",
        "force_step_overshoot_true_fraction",
        "force_settle_s",
        "force_settle_true_s",
        "force_settle_mean_s",
        "force_settle_mean_true_s",
    )
    for key in keys:
        assert m[key] is not None and math.isfinite(m[key]), key
    assert m["force_step_overshoot_true_fraction"] >= m["force_step_overshoot_fraction"] > 0.0
    assert 0.0 < m["force_settle_s"] < 0.5
    assert 0.0 < m["force_settle_true_s"] < 0.5


def test_a_ramped_switch_is_measured_against_the_level_it_reaches():
    """A setpoint that ramps to its new level over 50 ms, followed exactly: no overshoot,
    and settled when the ramp ends within the band (measured from the ramp's start)."""
    from mobile_osf.controllers.references import TaskConfig, force_setpoint

    config = TaskConfig(
        force_high_N=20.0, force_low_N=15.0, force_switch_period_s=HALF_PERIOD,
        force_switch_ramp_s=0.05, motion_mask_F=[1, 1, 1, 1, 1, 0],
    )  # fmt: skip
    t = np.arange(round(3 * HALF_PERIOD / DT)) * DT
    desired = np.array([force_setpoint(config, x) for x in t])
    switches = setpoint_switches(desired)
    assert len(switches) == 2
    overshoot, settle = metrics(t, desired, desired.copy(), switches)
    assert overshoot == 0.0
    # The smoothstep is within 5 % of the step from 0.79 of the ramp on (s(0.79) ~ 0.95+).
    assert 0.6 * 0.05 < settle <= 0.05


def test_overshoot_is_taken_within_the_window_after_the_switch():
    """An excursion later than overshoot_window_s after its switch (a disturbance) does
    not count as the step's overshoot; within the window it does."""
    t, desired, force, switches = square_wave([first_order(0.01)])
    k = switches[0]
    force = force.copy()
    force[k + 300] -= 5.0  # 0.3 s after the first (downward) switch: a full step beyond
    assert metrics(t, desired, force, switches)[0] == pytest.approx(1.0)
    late = step_response_metrics(
        t, desired, force, switches, 0.0, half_period_s=HALF_PERIOD, overshoot_window_s=0.2
    )
    assert late[0] == 0.0


def mean_settle(t, desired, force, switches, t_start=0.0):
    return mean_step_settle_s(t, desired, force, switches, t_start, half_period_s=HALF_PERIOD)


def test_mean_step_settle_equals_the_per_step_figure_without_noise():
    """Identical responses up and down: their mean is each of them, so the two settling
    times agree to a sample."""
    response = second_order(0.5, 6.0)
    t, desired, force, switches = square_wave([response], windows=7)
    _, settle = metrics(t, desired, force, switches)
    assert settle is not None
    assert abs(mean_settle(t, desired, force, switches) - settle) <= DT


def test_mean_step_settle_sees_through_noise_the_strict_figure_does_not():
    """Noise reaching the band leaves every step unsettled by the strict rule; the mean of
    many steps divides it by sqrt(n) and finds the response's own settling time."""
    tau = 0.04
    t, desired, force, switches = square_wave([first_order(tau)], windows=41)
    # Noise std 0.1 of the 5 N step's band (0.25 N) ... at 3 sigma it crosses the band.
    noisy = force + np.random.default_rng(3).normal(0.0, 0.1, force.size)
    assert metrics(t, desired, noisy, switches)[1] is None
    exact = tau * math.log(1.0 / BAND)
    assert mean_settle(t, desired, noisy, switches) == pytest.approx(exact, abs=0.02)


def test_mean_step_settle_never_settling_is_none():
    """A response that ends outside the band in every window has no settling time."""
    t, desired, force, switches = square_wave([lambda s: 0.5 * (1.0 - np.exp(-s / 0.02))])
    assert mean_settle(t, desired, force, switches) is None
    assert mean_settle(t, desired, force, switches, t_start=10.0) is None


def test_mean_step_settle_does_not_cancel_an_offset_between_up_and_down_steps():
    """A force settling 1 N (20 % of the step) above every setpoint: rising steps end at
    1.2, falling ones at 0.8 of their step; a common mean would read 1.0 and settle. Averaged
    by direction, neither settles."""
    t, desired, force, switches = square_wave([first_order(0.02)], windows=9)
    offset = force + 1.0
    assert mean_settle(t, desired, offset, switches) is None


def test_mean_step_settle_reports_the_slower_direction():
    """Rising steps settle fast, falling ones slowly: the figure is the falling steps'."""
    fast, slow = first_order(0.01), first_order(0.05)
    t, desired, force, switches = square_wave([slow, fast], windows=9)
    # square_wave starts high, so switch 0 falls (slow), switch 1 rises (fast), ...
    assert desired[switches[0]] < desired[switches[0] - 1]
    expected = 0.05 * math.log(1.0 / BAND)
    assert mean_settle(t, desired, force, switches) == pytest.approx(expected, abs=2 * DT)
