"""The force loop's linear model (diagrams/force_loop.py): properties its math guarantees,
the exact discrete forms it shares with the sensor and the encoders, and one short
simulation whose contact stiffness and ringing frequency the model must reproduce."""

import math

import numpy as np
import pytest

from mobile_osf.controllers.force_sensor import low_pass_coefficient
from mobile_osf.diagrams import force_loop as fl

# The table under the pad (force_stationary, measured: see the README's force-loop section).
TABLE = fl.ForceLoopModel(
    mass_kg=15.0,
    stiffness_N_per_m=3.06e5,
    contact_damping_Ns_per_m=87.5,
    tool_mass_kg=1.5,
    kp_force=0.05,
    ki_force=3.0,
    kv_force=80.0,
    sensor_cutoff_hz=31.25,
    velocity_cutoff_hz=40.0,
)
CANOPY = fl.ForceLoopModel(
    mass_kg=7.0,
    stiffness_N_per_m=1.36e4,
    contact_damping_Ns_per_m=50.0,
    tool_mass_kg=1.5,
    kp_force=0.05,
    ki_force=3.0,
    kv_force=40.0,
)


def test_delay_free_loop_matches_its_continuous_analogue():
    """No filter, no sample delay, exact velocity, a 10 us tick: the discrete poles map
    (s = ln z / h) onto the roots of the continuous cubic; with ki = 0 and kv chosen for
    critical damping the pair is the double root -wn, wn = sqrt(k (1 + m kp) / m)."""
    h = 1e-5
    m, k, kp = 10.0, 2e4, 0.05
    wn = math.sqrt(k * (1 + m * kp) / m)
    critical = fl.ForceLoopModel(
        mass_kg=m, stiffness_N_per_m=k, kp_force=kp, ki_force=0.0, kv_force=2 * wn,
        period_s=h,
    ).ideal()  # fmt: skip
    s = fl.s_plane(fl.closed_loop_poles(critical), h)
    s = s[np.isfinite(s)]
    # A double root splits under any perturbation (here the implicit step's, O(sqrt(h))).
    assert np.allclose(np.sort(s.real), [-wn, -wn], rtol=0.05)
    assert np.max(np.abs(s.imag)) < 0.05 * wn
    assert np.allclose(np.sort(fl.continuous_poles(critical).real), [-wn, -wn], rtol=1e-6)
    for gains in ((0.05, 3.0, 40.0), (0.0, 8.0, 120.0), (0.2, 1.0, 10.0)):
        model = fl.ForceLoopModel(
            mass_kg=m, stiffness_N_per_m=k, contact_damping_Ns_per_m=30.0, period_s=h,
            tool_mass_kg=1.5,
        ).ideal().with_gains(*gains)  # fmt: skip
        discrete = fl.s_plane(fl.closed_loop_poles(model), h)
        # Left out: the tick-to-tick pole of the sensor's m_t a against the command (z < 0,
        # at Nyquist, gone in a tick), which the continuous loop has no counterpart of.
        discrete = np.sort_complex(discrete[np.isfinite(discrete) & (np.abs(discrete) < 1e4)])
        continuous = np.sort_complex(fl.continuous_poles(model))
        assert discrete.size == continuous.size == 3
        assert np.allclose(discrete, continuous, rtol=0.01, atol=0.5)


@pytest.mark.parametrize(
    "model",
    [
        TABLE,
        TABLE.with_gains(0.05, 3.0, 0.0),  # the limit cycle's linear cause: unstable
        TABLE.with_gains(0.0, 0.5, 40.0),
        TABLE.with_gains(0.3, 10.0, 10.0),
        CANOPY,
        CANOPY.with_gains(0.2, 3.0, 90.0),
        CANOPY.with_gains(2.0, 40.0, 0.0),
    ],
)
def test_poles_inside_the_unit_circle_iff_the_step_response_converges(model):
    """The simulated step response settles (its last 0.5 s within 1 % of the step of the
    final value, and shrinking) exactly when every closed-loop pole has |z| < 1."""
    response = fl.step_response(model, step_N=-5.0, duration_s=4.0)
    error = np.abs(response.f - response.f[-1])
    late, early = error[-500:].max(), error[response.k0 : response.k0 + 500].max()
    converges = bool(np.all(np.isfinite(response.f)) and late < 0.05 and late < early)
    assert fl.is_stable(model) == converges


def test_dc_gain_is_one_and_the_integral_rejects_a_disturbance():
    """From the setpoint the static gain is 1 (the feed-forward; the integral keeps it);
    from a force disturbance at the plant input it is 0 with integral action and
    1 / (1 + m kp) without; the step response ends at the step."""
    for model in (TABLE, CANOPY, TABLE.with_gains(0.0, 0.5, 40.0)):
        assert fl.dc_gain(model) == pytest.approx(1.0, abs=1e-9)
        assert fl.dc_gain(model, "sensor") == pytest.approx(1.0, abs=1e-9)
        assert fl.dc_gain(model, input_="F_dist") == pytest.approx(0.0, abs=1e-9)
        no_integral = model.with_gains(model.kp_force, 0.0, model.kv_force)
        assert fl.dc_gain(no_integral, input_="F_dist") == pytest.approx(
            1.0 / (1.0 + model.mass_kg * model.kp_force)
        )
        response = fl.step_response(model, step_N=-5.0, duration_s=3.0)
        assert response.f[-1] == pytest.approx(-5.0, abs=1e-3)


def test_a_surface_offset_leaves_no_force_error_and_kv_resists_following_it():
    """A surface moved along the force axis and held: with integral action the contact
    force returns to the setpoint (static gain 0). Followed at 0.5 Hz (a sliding pad on a
    curved surface), the force error per unit surface speed grows with kv."""
    ss = fl.state_space(CANOPY, surface_motion=True)
    n, j = ss.A.shape[0], ss.inputs.index("s_surf")
    x = np.linalg.solve(np.eye(n) - ss.A, ss.B[:, j])
    assert ss.C["f"] @ x + ss.D["f"][j] == pytest.approx(0.0, abs=1e-6)
    sensitivity = [fl.surface_following(CANOPY.with_gains(0.2, 3.0, kv)) for kv in (40, 90, 140)]
    assert sensitivity[0] < sensitivity[1] < sensitivity[2]


def test_loop_broken_at_the_plant_input_is_minus_one_at_the_closed_loop_poles():
    """1 + L(z) = 0 on the closed loop's poles: L = -(U / u_plant) of the opened loop."""
    for model in (TABLE, CANOPY.with_gains(0.2, 3.0, 90.0)):
        open_ = fl.state_space(model, break_at_plant_input=True)
        j = open_.inputs.index("u_plant")
        n = open_.A.shape[0]
        for z in fl.closed_loop_poles(model):
            if abs(z) < 1e-6:
                continue
            G = open_.C["U_loop"] @ np.linalg.solve(z * np.eye(n) - open_.A, open_.B[:, j])
            assert -(G + open_.D["U_loop"][j]) == pytest.approx(-1.0, abs=1e-6)


def test_the_sensor_and_velocity_stages_are_the_simulations_exact_forms():
    """The sensor's stage is y += a (u - y) with the ForceSensor's a, read one tick after
    its sample; the velocity estimate's white-noise variance is (b/h)^2 s^2 2 / (2 - b)."""
    a = low_pass_coefficient(31.25, 1e-3)
    assert fl.low_pass_gain(31.25, 1e-3) == a
    # Open loop: the plant's force steps by 1 N at tick 0 (a stiff, heavy, held contact).
    ss = fl.state_space(TABLE.with_gains(0.0, 0.0, 0.0))
    y = ss.states.index("y")
    x = np.zeros(ss.A.shape[0])
    readings = []
    R = 1.0  # the reaction the sensor samples, constant
    for _ in range(6):
        readings.append(x[y])
        x = x.copy()
        x[y] = x[y] + a * (R - x[y])
    assert readings == pytest.approx([1 - (1 - a) ** n for n in range(6)])
    assert ss.A[y, y] == pytest.approx(1 - a)
    b, h, sigma = low_pass_coefficient(40.0, 1e-3), 1e-3, 1.5e-5
    noise = fl.noise_std(TABLE, sigma)
    assert noise["velocity_std_mps"] == pytest.approx(b / h * sigma * math.sqrt(2 / (2 - b)))
    assert noise["damping_force_std_N"] == pytest.approx(15.0 * 80.0 * noise["velocity_std_mps"])


def test_the_pure_delays_count_as_traced():
    """From the setpoint's step the true force first moves two ticks later (controller
    state, then the plant's step), the sensor three (its own sample-and-hold)."""
    r = fl.step_response(TABLE, step_N=-5.0, duration_s=0.01, pre_ticks=5)
    moved_f = np.flatnonzero(np.abs(r.f) > 1e-12)[0] - r.k0
    moved_s = np.flatnonzero(np.abs(r.sensor) > 1e-12)[0] - r.k0
    assert (moved_f, moved_s) == (2, 3)


def test_model_rings_at_the_simulated_frequency_on_the_table():
    """One short simulation (force_stationary on ideal hardware, 20/15 N steps every
    second, gains that leave the contact mode lightly damped so that it rings): the table's
    stiffness from steady force against penetration agrees with the hydroelastic estimate,
    and the model built from it and from the controller's Lambda predicts the measured
    ringing within 20 %."""
    ringing = ("gains.kp_force=0", "gains.ki_force=1", "gains.kv_force=10")
    measured = fl.probe_contact("force_stationary", extra=ringing)
    k = measured["stiffness_N_per_m"]
    scenario = measured["scenario"]
    assert k == pytest.approx(fl.hydroelastic_stiffness_estimate("table", 17.5), rel=0.1)
    model = fl.model_for_scenario(scenario, stiffness_N_per_m=k)
    assert model.velocity_cutoff_hz is None  # ideal hardware: the plant's own velocity
    rings = [st["ring_true_hz"] for st in measured["steps"]]
    assert rings and all(r is not None for r in rings)
    predicted = fl.dominant_pole(model).ring_hz
    assert predicted == pytest.approx(np.mean(rings), rel=0.2)
