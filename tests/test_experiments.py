"""Tests for the six experiments (and our polish_sweep) through ``mobile_osf.diagrams.run.run``
and for diagrams/report.py: each test names the property it protects. The runs are 1 s
long: they check that every experiment builds, runs and reports, not the paper's numbers
(those are the job of ``mobile-osf reproduce`` and its report)."""

import base64
import json
import math
import platform
import re
from importlib import metadata

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from mobile_osf import models
from mobile_osf.diagrams.ablation import REMOVED, VARIANTS
from mobile_osf.diagrams.experiment import LOGGED, make_experiment
from mobile_osf.diagrams.report import ablation_findings, experiment_checks, write_report
from mobile_osf.diagrams.run import batch_scenario_names, build_scenario, run, scenario_names

PAPERS = (
    "free_motion_low",
    "free_motion_high",
    "force_stationary",
    "force_moving",
    "polish_stationary",
    "polish_moving",
)
# Ours, not the paper's: listed after the paper's six.
OURS = (
    "polish_sweep",
    "free_motion_panda",
    "polish_moving_panda",
    "polish_sweep_panda",
    "polish_sweep_rail",
)
SCENARIOS = PAPERS + OURS
# Ours and long (tests/test_path_trajectory.py runs a few seconds of it): not in reproduce.
LONG = ("polish_canopy",)
# The keys SPEC section 4 asks of every metrics.json.
METRIC_KEYS = (
    "scenario",
    "duration_s",
    "settle_s",
    "position_error_max_m",
    "position_error_rms_m",
    "motion_error_max_m",
    "orientation_error_max_rad",
    "force_error_max_N",
    "force_error_rms_N",
    "force_error_p95_N",
    "force_error_max_all_N",
    "moment_error_max_Nm",
    "torque_peak_fraction",
    "base_speed_max_mps",
    "contact_lost_s",
    "realtime_factor",
    "settings",
    "environment",
)
FORCE_KEYS = ("force_error_max_N", "force_error_rms_N", "force_error_p95_N")
# 1 s runs: a short settle window so the metrics have samples to measure.
SETTLE = "metrics.settle_s=0.25"


# The arm's model instance of each robot (its SDF's model name), read independently of the
# controller's ControllerPlant.
ARM_MODEL = {"puma_xr4000": "puma560", "panda_ridgeback": "panda", "puma_rail": "puma560"}


def arm_effort_limits(robot: str = "puma_xr4000") -> np.ndarray:
    plant = MultibodyPlant(time_step=0.0)
    models.add_robot(plant, Parser(plant), models.ROBOTS[robot])
    plant.Finalize()
    return np.array(
        [
            plant.get_joint_actuator(i).effort_limit()
            for i in plant.GetJointActuatorIndices(plant.GetModelInstanceByName(ARM_MODEL[robot]))
        ]
    )


def non_finite_leaves(value, path="metrics"):
    """Paths of every number in ``value`` that is not finite (None is allowed)."""
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in non_finite_leaves(v, f"{path}.{k}")]
    if isinstance(value, list):
        return [p for i, v in enumerate(value) for p in non_finite_leaves(v, f"{path}[{i}]")]
    if isinstance(value, float) and not math.isfinite(value):
        return [path]
    return []


def test_the_scenarios_are_the_papers_six_then_ours():
    """scenarios.yaml holds exactly the six experiments of SPEC section 4, in order, then
    ours (polish_sweep), which the report lists as ours, then the long polish_canopy, which
    reproduce leaves out."""
    from mobile_osf.diagrams.report import EXPERIMENTS, PAPER, PAPERS_EXPERIMENTS

    assert scenario_names() == list(SCENARIOS + LONG)
    assert batch_scenario_names() == list(SCENARIOS)
    assert PAPERS_EXPERIMENTS == PAPERS and EXPERIMENTS == SCENARIOS
    assert all(PAPER[name].startswith("ours") for name in OURS)


def test_polish_moving_is_polish_stationary_with_the_base_free():
    """polish_moving is the paper's: polish_stationary's task, start and duration, the base
    free (move_base) and moved only by the law, under the facing posture (weight on PUMA
    joint 1, none on the base's theta, and on its x, y only the weak anchor, ten times
    slower than the facing term and than any stroke). The scripted 1 m sweep is
    polish_sweep."""
    from dataclasses import asdict

    from mobile_osf.controllers.references import posture_weights

    still, moving = build_scenario("polish_stationary"), build_scenario("polish_moving")
    assert asdict(moving.task) == asdict(still.task)
    assert moving.q0 == still.q0 and moving.duration_s == still.duration_s
    assert asdict(moving.metrics) == asdict(still.metrics)
    assert moving.scene == still.scene == "canopy"
    assert moving.move_base and not still.move_base
    assert moving.posture.mode == "facing" and moving.posture_from_q0
    k = posture_weights(moving.posture)
    assert k[3] > 0.0 and k[2] == 0.0, k
    assert np.all(k[:2] == 0.1) and k[3] >= 10 * k[0], k
    stroke_periods = [moving.task.sine_period_s, moving.task.sine2_period_s]
    assert 1.0 / k[0] > max(stroke_periods), k
    sweep = build_scenario("polish_sweep")
    assert sweep.posture.mode == "ellipse_facing" and sweep.posture.ellipse_major_m == 1.0
    assert sweep.task.sine_amplitude_W[0] == 0.5


@pytest.mark.parametrize("name", SCENARIOS)
def test_experiment_runs_briefly_and_reports(name, tmp_path):
    """1.5 s of each experiment (the pad lands on the table at 0.8 s, on the canopy at
    1.1 s): status ok, every SPEC metric present and finite (or None where it does not
    apply), no NaN in the logs, torque within the joints' limits, and the files on disk the
    same as the result returned."""
    scenario = build_scenario(name, duration_s=1.5, overrides=[SETTLE])
    figure = name == "polish_moving"  # one figure is enough; they cost ~1 s each
    result = run(scenario=scenario, out_dir=tmp_path, figure=figure)
    m = result.metrics
    task = result.scenario.task

    assert m["status"] == "ok"
    assert m["scenario"] == name
    missing = [k for k in METRIC_KEYS if k not in m]
    assert not missing
    assert non_finite_leaves(m) == []
    assert m["duration_s"] == pytest.approx(1.5)
    assert m["settle_s"] == 0.25
    assert m["settings"]["name"] == name
    assert m["settings"]["duration_s"] == 1.5
    # What it ran on, so a number can be traced to its Drake and Python.
    assert m["environment"]["drake"] == metadata.version("drake")
    assert m["environment"]["python"] == platform.python_version()

    # Motion metrics: every world axis under position control is measured, the others not.
    for key in ("position_error_max_m", "position_error_rms_m"):
        assert len(m[key]) == 3
        for axis, controlled in enumerate(task.position_mask_W):
            assert (m[key][axis] is not None) == (controlled > 0.5), (key, axis)
    assert m["motion_error_max_m"] >= 0.0
    assert m["orientation_error_max_rad"] >= 0.0

    # Force metrics exist exactly when there was contact with a force task.
    has_force = task.force_high_N != 0.0 or task.force_low_N != 0.0
    if name.startswith("force_"):
        assert m["first_contact_s"] is not None, "the pad starts 1 cm above the table"
    touched = has_force and m["first_contact_s"] is not None
    for key in (*FORCE_KEYS, "force_error_max_all_N", "contact_lost_s"):
        assert (m[key] is not None) == touched, key
    if m["moment_error_max_Nm"] is not None:
        assert name.startswith("polish_") and len(m["moment_error_max_Nm"]) == 2

    # The applied torque is clipped at the limits; the metric is the command before the clip,
    # and the scenarios never ask for more than a limit.
    limits = arm_effort_limits(result.scenario.robot)
    assert len(m["torque_peak_fraction"]) == len(limits)
    assert all(0.0 <= f <= 1.0 for f in m["torque_peak_fraction"])
    tau = result.log["arm_torque"]
    assert np.all(np.abs(tau) <= limits[:, None] * (1 + 1e-9))
    base = len(models.robot_description(result.scenario.robot).velocity_joints)
    commanded = result.log["full_torque"][base:]  # the base's joints first in q
    np.testing.assert_allclose(np.abs(commanded).max(axis=1) / limits, m["torque_peak_fraction"])
    assert m["torque_saturated_fraction_of_ticks"] == 0.0

    assert m["base_speed_max_mps"] >= 0.0
    if not result.scenario.move_base:
        assert m["base_speed_max_mps"] < 0.01, "a held base stays still"
    assert m["realtime_factor"] > 0.0

    # Logs: finite, one column per torque tick, saved as documented.
    assert set(result.log) == set(LOGGED) | {"t"}
    for key, values in result.log.items():
        assert np.all(np.isfinite(values)), key
        assert values.shape[-1] == result.log["t"].size, key
    run_dir = tmp_path / name
    assert result.out_dir == run_dir
    with np.load(run_dir / "log.npz") as saved:
        assert set(saved.files) == set(LOGGED) | {"t"}
        np.testing.assert_array_equal(saved["state"], result.log["state"])
    assert json.loads((run_dir / "metrics.json").read_text()) == m
    assert (run_dir / "diagram.dot").exists()
    assert (run_dir / "figure.png").exists() == figure
    if figure:
        assert (run_dir / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_replay_contains_the_scene(tmp_path):
    """``replay=True`` saves replay.html holding the recorded scene: robot, tool and canopy
    (Meshcat's commands are msgpack, base64-embedded)."""
    scenario = build_scenario("polish_stationary", duration_s=0.3)
    result = run(scenario=scenario, out_dir=tmp_path, replay=True, figure=False)
    html = (result.out_dir / "replay.html").read_text()
    blobs = re.findall(r"base64,([A-Za-z0-9+/=]+)", html)
    data = b"".join(base64.b64decode(blob) for blob in blobs)
    for model in (b"puma560", b"nomad_xr4000", b"polishing_tool", b"canopy"):
        assert model in data, model
    assert b"animation" in data  # the recording, not just the last frame


def passing_metrics() -> dict[str, dict]:
    """Synthetic metrics (one profile) that meet every bound of the report."""
    common = {"torque_peak_fraction": [0.2, 0.9, 0.1, 0.0, 0.0, 0.0], "status": "ok"}
    contact = {"first_contact_s": 2.1, "contact_lost_s": 0.0}
    return {
        "free_motion_low": {**common, "position_error_max_m": [0.004, 0.001, 0.0001]},
        "free_motion_high": {**common, "position_error_max_m": [0.015, 0.003, 0.0002]},
        "force_stationary": {
            **common,
            **contact,
            "force_error_max_N": 1.0,
            "force_error_rms_N": 0.3,
            "force_step_overshoot_fraction": 0.15,
            "force_step_overshoot_true_fraction": 0.18,
            "force_settle_mean_s": 0.25,
            "force_settle_mean_true_s": 0.22,
        },
        "force_moving": {**common, **contact, "force_error_max_N": 2.0, "force_error_rms_N": 0.6},
        "polish_stationary": {**common, **contact, "force_error_max_N": 1.5},
        "polish_moving": {
            **common,
            **contact,
            "force_error_max_N": 1.8,
            "motion_error_max_m": 0.05,
        },
        "polish_sweep": {
            **common,
            **contact,
            "force_error_max_N": 1.9,
            "motion_error_max_m": 0.01,
        },
        "free_motion_panda": {**common, "position_error_max_m": [0.007, 0.004, 0.0001]},
        "polish_moving_panda": {
            **common,
            **contact,
            "force_error_max_N": 1.1,
            "motion_error_max_m": 0.001,
        },
        "polish_sweep_panda": {
            **common,
            **contact,
            "force_error_max_N": 0.8,
            "motion_error_max_m": 0.002,
        },
        "polish_sweep_rail": {
            **common,
            **contact,
            "force_error_max_N": 1.9,
            "motion_error_max_m": 0.002,
        },
    }


def summary_rows(text: str) -> dict[str, list[str]]:
    """The cells of report.md's summary table, keyed by experiment."""
    table = text.split("## Summary", 1)[1].split("\n## ", 1)[0]
    rows = [line.split(" | ") for line in table.splitlines() if line.startswith("| ")]
    return {cells[0].removeprefix("| "): cells for cells in rows[1:]}


def test_report_passes_within_the_papers_bounds_and_fails_outside(tmp_path):
    """Each bound decides: metrics inside every bound all PASS; pushing one metric past its
    bound (or breaking a trend: high's X error under 1.5x low's, moving's force RMS under
    1.1x still's; contact lost on any force task; the still table's step overshoot or mean
    settling) turns exactly that check to FAIL."""
    results = passing_metrics()
    for name in SCENARIOS:
        assert all(c.passed in (True, None) for c in experiment_checks(name, results)), name
    broken = {
        ("free_motion_low", "position_error_max_m"): [0.011, 0.0, 0.0],
        ("free_motion_high", "position_error_max_m"): [0.005, 0.0, 0.0],  # above low's, < 1.5x
        ("free_motion_high", "torque_peak_fraction"): [0.1, 1.2, 0, 0, 0, 0],
        ("force_moving", "force_error_max_N"): 2.6,
        ("force_moving", "force_error_rms_N"): 0.32,  # above stationary's, < 1.1x
        ("force_moving", "contact_lost_s"): 0.05,
        ("force_stationary", "contact_lost_s"): 0.2,
        ("force_stationary", "force_step_overshoot_fraction"): 0.21,
        ("force_stationary", "force_step_overshoot_true_fraction"): 0.21,
        ("force_stationary", "force_settle_mean_s"): 0.31,
        ("force_stationary", "force_settle_mean_true_s"): 0.31,
        ("polish_stationary", "force_error_max_N"): 2.1,
        ("polish_stationary", "contact_lost_s"): 0.01,
        ("polish_moving", "motion_error_max_m"): 0.08,
        ("polish_moving", "contact_lost_s"): 0.01,
        ("polish_sweep", "force_error_max_N"): 3.0,
        ("polish_sweep", "motion_error_max_m"): 0.08,
        ("polish_sweep", "contact_lost_s"): 0.01,
        ("force_stationary", "torque_peak_fraction"): [1.01, 0, 0, 0, 0, 0],
        ("force_moving", "status"): "non-finite plant state at t = 1.000 s",
    }
    for (name, key), value in broken.items():
        bad = passing_metrics()
        bad[name][key] = value
        failed = [c.what for c in experiment_checks(name, bad) if c.passed is False]
        assert len(failed) == 1, (name, key, failed)
    # A mean step response that never settles (None, with steps measured) fails too.
    for key in ("force_settle_mean_s", "force_settle_mean_true_s"):
        bad = passing_metrics()
        bad["force_stationary"][key] = None
        failed = [c.what for c in experiment_checks("force_stationary", bad) if c.passed is False]
        assert failed == ["mean force step settling (5 %)"], key
    path = write_report({"paper": results, "ideal": passing_metrics()}, tmp_path)
    assert path == tmp_path / "report.md"
    text = path.read_text()
    assert "FAIL" not in text
    assert all(cells[-1].startswith("PASS") for cells in summary_rows(text).values())


def test_report_checks_the_paper_profile_and_shows_both(tmp_path):
    """The bounds are checked on the ``paper`` profile only: an ``ideal`` run outside them
    changes no verdict, a ``paper`` one turns its summary row to FAIL; each profile's
    headline value, the ground truth beside the measured error, and both figures (linked
    relative to the report) appear."""
    paper, ideal = passing_metrics(), passing_metrics()
    paper["free_motion_high"]["position_error_max_m"] = [0.005, 0.0, 0.0]  # < 1.5x low's
    paper["free_motion_high"]["position_error_true_max_m"] = [0.0042, 0.0, 0.0]
    ideal["free_motion_low"]["position_error_max_m"] = [0.5, 0.0, 0.0]  # unchecked
    figure = tmp_path / "paper" / "free_motion_high" / "figure.png"
    figure.parent.mkdir(parents=True)
    figure.write_bytes(b"\x89PNG\r\n\x1a\n")
    text = write_report({"paper": paper, "ideal": ideal}, tmp_path).read_text()
    rows = summary_rows(text)
    assert rows["free_motion_high"][-1].startswith("FAIL")
    assert rows["free_motion_low"][-1].startswith("PASS")
    assert "0.005 m" in rows["free_motion_high"][2] and "0.015 m" in rows["free_motion_high"][3]
    section = text.split("## free_motion_high", 1)[1].split("\n## ", 1)[0]
    trend = next(line for line in section.splitlines() if "grows with base speed" in line)
    assert ">= 1.5x free_motion_low's (0.004 m)" in trend and "| FAIL |" in trend
    x_row = next(line for line in section.splitlines() if "X position error" in line)
    assert "| 0.005 m | 0.0042 m |" in x_row
    assert "![free_motion_high, paper profile](paper/free_motion_high/figure.png)" in section
    assert "`ideal`: none written" in section


def test_report_survives_missing_runs_and_none_values(tmp_path):
    """A report from partial results (None metrics, runs and the whole ideal profile
    missing, no ablation) writes "n/a" and "not run" instead of failing; a missing ground
    truth reads n/a."""
    results = {
        "paper": {
            "free_motion_low": {"position_error_max_m": [None, None, None], "status": "ok"},
            "force_moving": {"force_error_max_N": 1.2, "torque_peak_fraction": None},
        }
    }
    text = write_report(results, tmp_path, duration_scale=0.5).read_text()
    assert "n/a" in text and "not run" in text and "FAIL" not in text
    rows = summary_rows(text)
    assert rows["free_motion_low"][3] == "not run"  # ideal
    assert rows["polish_moving"][2] == "not run"  # paper
    section = text.split("## force_moving", 1)[1].split("\n## ", 1)[0]
    force_row = next(line for line in section.splitlines() if "force error, max" in line)
    assert "| 1.2 N | n/a |" in force_row  # no force_error_true_max_N yet
    assert "Not run (`--no-ablation`)" in text
    assert "times 0.5" in text


def ablation_metrics() -> dict[str, dict[str, dict]]:
    """Synthetic ablation results: in free_motion_high the odometry makes the measured X
    error (not the true one, which the base drive makes); in force_moving the JR3 model makes
    the force error and the friction compensation lowers it."""
    free = {v: [0.010, 0.008, 0.004] for v in VARIANTS}  # X max, X max true, X RMS
    free["no_odometry"] = [0.004, 0.0079, 0.002]
    free["no_base_drive"] = [0.007, 0.002, 0.003]
    free["ideal"] = [0.0001, 0.0001, 0.00005]
    force = {v: (2.0, 0.6) for v in VARIANTS}
    force["no_jr3_model"] = (0.5, 0.2)
    force["no_link"] = (1.6, 0.5)
    force["no_friction_compensation"] = (2.6, 0.7)
    force["ideal"] = (0.2, 0.05)
    return {
        "free_motion_high": {
            v: {
                "position_error_max_m": [x, 0.0, 0.0],
                "position_error_true_max_m": [true, 0.0, 0.0],
                "position_error_rms_m": [rms, 0.0, 0.0],
                "status": "ok",
            }
            for v, (x, true, rms) in free.items()
        },
        "force_moving": {
            v: {"force_error_max_N": f_max, "force_error_rms_N": f_rms, "status": "ok"}
            for v, (f_max, f_rms) in force.items()
        },
    }


def test_ablation_names_the_dominant_effect_of_each_error(tmp_path):
    """The ablation's sentences name, per headline error, the removal that changes it most
    (as a ratio to all on), and say the friction compensation helps when the error grows
    without it; each variant is a row of its scenario's table."""
    ablation = ablation_metrics()
    findings = ablation_findings("force_moving", ablation["force_moving"])
    force_max = next(line for line in findings if line.startswith("- **force error max**"))
    assert f"removing {REMOVED['no_jr3_model']} changes it most" in force_max
    assert "0.25x" in force_max and f"next {REMOVED['no_link']}" in force_max
    compensation = next(line for line in findings if "Friction compensation" in line)
    assert "1.3x" in compensation and "it helps" in compensation
    findings = ablation_findings("free_motion_high", ablation["free_motion_high"])
    measured = next(line for line in findings if line.startswith("- **X error max**"))
    true = next(line for line in findings if line.startswith("- **X error max, true**"))
    assert f"removing {REMOVED['no_odometry']} changes it most" in measured
    assert f"removing {REMOVED['no_base_drive']} changes it most" in true
    compensation = next(line for line in findings if "Friction compensation" in line)
    assert "no clear effect" in compensation

    text = write_report({"paper": passing_metrics()}, tmp_path, ablation=ablation).read_text()
    part = text.split("### force_moving", 1)[1].split("\n## ", 1)[0]
    table = [line for line in part.splitlines() if line.startswith("| ")][1:]
    assert [row.split(" | ")[0].removeprefix("| ") for row in table] == list(VARIANTS)
    assert "`force_sensor.noise_std=[0,0,0,0,0,0]`" in part
    assert "| 0.5 N (0.25x) |" in part
    assert "### free_motion_high" in text and "### polish_moving" not in text


def test_make_experiment_leaves_its_scenario_unchanged():
    """Building solves q0 by IK and fills the posture target in a copy, not in the caller's
    scenario (building twice from one scenario gives the same diagram)."""
    scenario = build_scenario("polish_moving")
    before = (list(scenario.q0), list(scenario.posture.q_d))
    experiment = make_experiment(scenario)
    assert (list(scenario.q0), list(scenario.posture.q_d)) == before
    assert experiment.scenario.q0 != before[0]  # the IK-solved start lives in the result


def test_warm_up_loads_every_compiled_kernel_and_changes_nothing():
    """The run's warm-up ticks each compiled system once before the clock starts: after it
    no kernel is left to compile (kernels_cold is False), and the context is as it was."""
    from pydrake.systems.analysis import Simulator

    from mobile_osf.controllers import osf_kernel, tick_kernels
    from mobile_osf.diagrams.experiment import (
        COMPILED_SYSTEMS,
        initialize_context,
        kernels_cold,
        warm_up,
    )

    experiment = make_experiment(build_scenario("polish_moving"))
    assert all(experiment.diagram.GetSubsystemByName(n).compiled for n in COMPILED_SYSTEMS)
    context = Simulator(experiment.diagram).get_mutable_context()
    initialize_context(experiment, context)
    before = context.Clone()
    warm_up(experiment, context)
    assert not kernels_cold(experiment)
    for function in (osf_kernel.tick, tick_kernels.sensor_sample, tick_kernels.velocity_command):
        assert function.signatures  # loaded (or compiled) in this process
    for name in COMPILED_SYSTEMS:
        system = experiment.diagram.GetSubsystemByName(name)
        ours, theirs = system.GetMyContextFromRoot(context), system.GetMyContextFromRoot(before)
        for group in range(ours.num_discrete_state_groups()):
            np.testing.assert_array_equal(
                ours.get_discrete_state(group).get_value(),
                theirs.get_discrete_state(group).get_value(),
            )
