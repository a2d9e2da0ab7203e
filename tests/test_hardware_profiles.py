"""The hardware profiles end to end: `ideal` is the dataclass defaults and inserts no
hardware stand-in (so it reproduces the results from before the realism work exactly),
`paper` inserts every non-ideality, and a profile is a layer every value of which stays
overridable."""

import numpy as np
import pytest

from mobile_osf.diagrams.experiment import make_experiment
from mobile_osf.diagrams.run import build_scenario, run
from mobile_osf.diagrams.scenario import Scenario, ScenarioError, load_scenario

# Every system the paper profile adds between the plant and the controllers.
HARDWARE_SYSTEMS = (
    "odometry",
    "link_odometry",
    "link_command",
    "encoders",
    "base_drive",
    "measured_state",
)
STATION_SYSTEMS = ("joint_friction", "base_disturbance_speed")


def _has(experiment, name: str) -> bool:
    return experiment.diagram.HasSubsystemNamed(name)


def _station_has(experiment, name: str) -> bool:
    return experiment.diagram.GetSubsystemByName("station").HasSubsystemNamed(name)


def test_builtin_scenarios_default_to_paper_and_dataclass_to_ideal():
    """A built-in scenario is `paper` unless a layer says otherwise; a bare Scenario() is
    the ideal hardware, and so is what loading YAML without `hardware` gives."""
    assert build_scenario("polish_moving").hardware == "paper"
    assert Scenario().hardware == "ideal"
    assert load_scenario(data="{}").hardware == "ideal"
    paper = build_scenario("polish_moving")
    assert paper.link.enabled and paper.base_drive.enabled and paper.encoders.enabled
    assert paper.odometry.enabled and paper.arm_friction.enabled
    assert paper.friction_compensation.joint and paper.friction_compensation.surface
    assert paper.force_sensor.cutoff_hz == 31.25
    assert max(paper.force_sensor.resolution) > 0


def test_a_profile_is_a_layer_beneath_the_scenarios_own():
    """--set hardware=ideal after the built-in entry gives the ideal values, yet the
    scenario's own settings survive; a single --set over paper changes only that value."""
    ideal = build_scenario("force_moving", overrides=["hardware=ideal"])
    assert ideal.hardware == "ideal"
    assert not (ideal.link.enabled or ideal.base_drive.enabled or ideal.encoders.enabled)
    assert ideal.gains.kv_force == 80.0 and ideal.gains.ki_force == 2.0  # the entry's own
    paper = build_scenario("force_moving", overrides=["link.enabled=false"])
    assert paper.hardware == "paper" and not paper.link.enabled and paper.encoders.enabled
    assert load_scenario(data="hardware: paper").link.enabled


def test_an_unknown_profile_is_refused_by_name():
    with pytest.raises(ScenarioError, match="hardware must be one of ideal, paper"):
        build_scenario("free_motion_low", overrides=["hardware=lab"])


def test_ideal_inserts_no_hardware_stand_in_and_paper_inserts_every_one():
    ideal = make_experiment(build_scenario("polish_moving", overrides=["hardware=ideal"]))
    paper = make_experiment(build_scenario("polish_moving"))
    for name in HARDWARE_SYSTEMS:
        assert not _has(ideal, name), name
        assert _has(paper, name), name
    for name in STATION_SYSTEMS:
        assert not _station_has(ideal, name), name
        assert _station_has(paper, name), name
    assert _has(ideal, "base_velocity_servo") and not _has(paper, "base_velocity_servo")


def test_ideal_reproduces_the_recorded_metrics():
    """3 s of polish_sweep on ideal hardware gives the recorded numbers exactly, and the
    ground-truth errors equal the measured ones. First recorded at commit 1988467, before
    any non-ideality existed (the hardware models left them unchanged to the last digit);
    re-recorded when the motion PD's velocity error was masked like its position error (at
    most 6 % change), and again for issue 10's control changes (torque-rate limit, force
    ramp from the contact force, 0.015 m/s approach from 1 cm above the crown): contact
    comes at 0.77 s instead of 1.06 s; the force maximum, the landing's tail inside the
    0.25 s window, went from 0.54 to 0.75 N; the motion error is unchanged to 0.2 %. Then
    with the canopy's tuned force gains (0.1, 3, 60): contact at 0.76 s, force maximum
    0.47 N. Then with the approach's acceleration capped (0.5 m/s^2) and contact debounced
    (5 ms) on every profile: contact at 0.765 s, force maximum 0.472 N, motion error 0.05 %
    less."""
    scenario = build_scenario(
        "polish_sweep", overrides=["hardware=ideal", "metrics.settle_s=0.25"], duration_s=3.0
    )
    m = run(scenario=scenario, out_dir=None).metrics
    expected = {
        "first_contact_s": 0.765,
        "motion_error_max_m": 0.0003327395945346748,
        "force_error_max_N": 0.47152704785168886,
        "force_error_rms_N": 0.11616887823266175,
    }
    for key, value in expected.items():
        assert m[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
    np.testing.assert_allclose(
        m["position_error_max_m"][:2], [0.00016885088014999966, 0.00028812625798194796], rtol=1e-9
    )
    np.testing.assert_allclose(
        m["torque_peak_fraction"],
        [0.025547327619018005, 0.27377397453589997, 0.14262875972361266,
         0.010838894589650833, 0.014105119496484035, 0.01585024166338367],
        rtol=1e-9,
    )  # fmt: skip
    assert m["position_error_true_max_m"] == m["position_error_max_m"]
    assert m["motion_error_true_max_m"] == m["motion_error_max_m"]


@pytest.fixture(scope="module")
def paper_free_motion():
    scenario = build_scenario(
        "free_motion_high", overrides=["metrics.settle_s=0.25"], duration_s=1.5
    )
    return run(scenario=scenario, out_dir=None)


def test_paper_runs_and_the_robot_sees_less_than_the_truth(paper_free_motion):
    """1.5 s of free_motion_high on paper hardware: no NaN, no torque over its limit, errors
    of the paper's order (millimetres, not microns), and the measured state differs from the
    plant's: the arm's angles are whole encoder counts and the base pose comes from
    odometry, while the ground-truth error is computed from the plant's exact state."""
    result = paper_free_motion
    m = result.metrics
    assert m["status"] == "ok"
    assert max(m["torque_peak_fraction"]) <= 1.0
    assert 1e-4 < m["position_error_max_m"][0] < 0.02
    assert m["position_error_true_max_m"][0] != m["position_error_max_m"][0]
    measured, true = result.log["measured_state"], result.log["state"]
    assert np.all(np.isfinite(measured))
    assert not np.array_equal(measured[:9], true[:9])
    from mobile_osf.diagrams.encoders import EncoderConfig, resolution_rad

    counts = measured[3:9] / resolution_rad(EncoderConfig())[:, None]
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)


def test_true_contact_force_metrics_beside_the_sensors():
    """The plant's exact contact force gives force errors beside the sensor's: on ideal
    hardware they differ only by the sensor's filter (within 25 % here), contact is never
    lost for real, and the true error is not below the filtered one's maximum by more than
    the filter can explain (it removes ripple, so the true maximum is the larger)."""
    scenario = build_scenario(
        "polish_stationary", overrides=["hardware=ideal", "metrics.settle_s=0.25"], duration_s=3.0
    )
    result = run(scenario=scenario, out_dir=None)
    m = result.metrics
    assert m["force_error_true_max_N"] == pytest.approx(m["force_error_max_N"], rel=0.25)
    assert m["force_error_true_max_N"] >= m["force_error_max_N"]
    assert m["contact_lost_true_s"] == 0.0
    f = result.log["contact_force_true_W"]
    # Pressing down on the crown: the tool pushes the canopy down with about 10 N.
    assert -f[2, -1] == pytest.approx(10.0, abs=2.0)


def test_report_fails_contact_lost_when_only_the_truth_saw_it():
    """A pad that left the surface for 20 ms fails the contact check even if the
    controller's contact flag stayed up."""
    from mobile_osf.diagrams.report import experiment_checks

    metrics = {
        "status": "ok", "first_contact_s": 1.0, "force_error_max_N": 0.5,
        "motion_error_max_m": 0.001, "torque_peak_fraction": [0.3] * 6,
        "contact_lost_s": 0.0, "contact_lost_true_s": 0.02,
    }  # fmt: skip
    checks = experiment_checks("polish_stationary", {"polish_stationary": metrics})
    lost = next(c for c in checks if c.what.startswith("contact lost"))
    assert lost.passed is False
    metrics["contact_lost_true_s"] = 0.0
    checks = experiment_checks("polish_stationary", {"polish_stationary": metrics})
    assert next(c for c in checks if c.what.startswith("contact lost")).passed is True


def test_a_watchdog_shorter_than_the_links_gaps_is_refused():
    """With the link's 10 ms delivery tick, a 5 ms limp timeout would stop the base between
    every two commands: refused by name, with the bound."""
    with pytest.raises(ScenarioError, match=r"base_drive.limp_timeout_s must be > 0.017 s"):
        build_scenario(
            "free_motion_high",
            overrides=["base_drive.period_s=0.005", "base_drive.limp_timeout_s=0.005"],
        )


def test_still_base_law_chooses_the_arm_only_or_the_full_law():
    """With the base still, `still_base_law: arm` runs the 6-joint law (no share of Jbar on
    the base), `full` the 9-joint one (the base joints take part in Jbar), the base being
    commanded zero either way; an unknown law is refused by name."""
    for law, base_share in (("arm", False), ("full", True)):
        scenario = build_scenario(
            "force_stationary", overrides=["hardware=ideal", f"still_base_law={law}"]
        )
        experiment = make_experiment(scenario)
        torque = experiment.diagram.GetSubsystemByName("osf_torque_controller")
        assert torque._base_locked is not base_share
        assert experiment.diagram.HasSubsystemNamed("base_still")
    with pytest.raises(ScenarioError, match="still_base_law must be one of arm, full"):
        build_scenario("force_stationary", overrides=["still_base_law=locked"])


def test_released_times_split_the_landing_bounce_from_a_later_loss():
    """released_times counts the samples whose exact normal force is below TRUE_CONTACT_N:
    between first contact and t0 as the landing's bounce, from t0 on as contact lost, and
    nothing before first contact."""
    from mobile_osf.diagrams.run import TRUE_CONTACT_N, released_times

    t = np.arange(0.0, 1.0, 1e-3)
    force = np.full(t.size, 10.0)
    force[t < 0.1] = 0.0  # free air before first contact at 0.1 s: not counted
    force[(t >= 0.2) & (t < 0.23)] = 0.5 * TRUE_CONTACT_N  # a 30 ms bounce
    force[(t >= 0.7) & (t < 0.75)] = 0.0  # 50 ms off the surface, after t0 = 0.5 s
    lost, bounce = released_times(t, force, first_contact_s=0.1, t0=0.5)
    assert bounce == pytest.approx(0.030, abs=1e-9)
    assert lost == pytest.approx(0.050, abs=1e-9)


def test_the_pad_lands_on_the_table_without_a_bounce():
    """On ideal hardware the pad lands on the table (the pad's foam, 1.4e4 N/m) and stays:
    no landing bounce, no contact lost by the flag or in truth, and the report's contact
    check passes. (On the 22 times stiffer table of before it bounced for 27-29 ms.)"""
    from mobile_osf.diagrams.report import experiment_checks

    scenario = build_scenario(
        "force_stationary", overrides=["hardware=ideal", "metrics.settle_s=0.25"], duration_s=1.0
    )
    m = run(scenario=scenario, out_dir=None).metrics
    assert m["first_contact_s"] is not None and m["first_contact_s"] > 0.1  # a real landing
    assert m["contact_lost_s"] == 0.0
    assert m["landing_bounce_s"] == 0.0
    assert m["contact_lost_true_s"] == 0.0
    lost = next(
        c for c in experiment_checks("force_stationary", {"force_stationary": m})
        if c.what.startswith("contact lost")
    )  # fmt: skip
    assert lost.passed is True


def test_torque_rate_peak_is_the_largest_tick_to_tick_change():
    """torque_rate_peak_Nm_per_ms is max |tau[k+1] - tau[k]| / 1 ms per joint, from the
    log. With the torque-rate limit (the default) no joint exceeds its effort limit per
    torque_rise_s, on either profile; without it (torque_rise_s = 0) an ideal approach at
    0.03 m/s with kv_force 80 and no acceleration cap (the settings of before) kicks joint 2
    in its first tick harder than the limit allows."""
    from mobile_osf.diagrams.station import make_controller_plant

    # The approach of before: faster, stiffer, its acceleration not capped.
    fast = ["gains.approach_speed_mps=0.03", "gains.kv_force=80", "gains.approach_accel_mps2=0"]
    cases = {
        "paper": ["hardware=paper"],
        "ideal_fast": ["hardware=ideal", *fast],
        "ideal_fast_unlimited": ["hardware=ideal", *fast, "gains.torque_rise_s=0.0"],
    }
    rates = {}
    for label, overrides in cases.items():
        scenario = build_scenario("force_stationary", overrides=overrides, duration_s=0.3)
        result = run(scenario=scenario, out_dir=None)
        tau = result.log["arm_torque"]
        expected = np.abs(np.diff(tau, axis=1)).max(axis=1) / 1.0
        np.testing.assert_allclose(result.metrics["torque_rate_peak_Nm_per_ms"], expected)
        rates[label] = expected
    scenario = build_scenario("force_stationary")
    per_ms = make_controller_plant(scenario).effort_limits * 1e-3 / scenario.gains.torque_rise_s
    for label in ("paper", "ideal_fast"):
        assert np.all(rates[label] <= per_ms * (1 + 1e-9)), (label, rates[label], per_ms)
    assert rates["ideal_fast_unlimited"][1] > per_ms[1], rates["ideal_fast_unlimited"]
