"""Tests for diagrams/sweep.py and ``mobile-osf sweep``: each test names the property it
protects. One short sweep (two 0.5 s runs of free_motion_high) is shared by the tests that
read its files; bad inputs run the command as a subprocess and must exit 2, on one line,
with nothing written."""

import contextlib
import io
import json

import pytest
from cli_runner import cli as cli_run
from pydrake.common.yaml import yaml_dump_typed

from mobile_osf.diagrams import cli
from mobile_osf.diagrams.run import build_scenario
from mobile_osf.diagrams.scenario import ScenarioError
from mobile_osf.diagrams.sweep import (
    METRIC_KEYS,
    metric_value,
    parse_metric,
    parse_vary,
    plan_sweep,
    run_label,
    run_sweep,
    split_values,
)

NAME = "free_motion_high"
KEY = "posture.ellipse_period_s"
PERIODS = (10, 5)


def test_split_keeps_lists_mappings_and_quoted_strings_whole():
    """Values split on top-level commas only: a YAML list, mapping or quoted string with
    commas inside stays one value, and spaces around values are dropped."""
    assert split_values("10, 7.5,5") == ["10", "7.5", "5"]
    assert split_values("[0, 1.5, 2],[3,4,5]") == ["[0, 1.5, 2]", "[3,4,5]"]
    assert split_values("{wn: 20, zeta: 1},'a,b',\"c,d\"") == [
        "{wn: 20, zeta: 1}",
        "'a,b'",
        '"c,d"',
    ]
    assert split_values("it's,fine") == ["it's", "fine"]  # an apostrophe is not a quote
    q0 = "[0, 0, 1.5707963267948966, 0.21, 0.63, -2.76, 0.0, -1.01, -1.36]"
    key, values = parse_vary(f"q0={q0},[0,0,0,0,0,0,0,0,0]")
    assert key == "q0"
    assert values == [q0, "[0,0,0,0,0,0,0,0,0]"]
    # The folder name keeps the numbers, not the brackets and commas.
    assert run_label({"q0": "[0, 0.5, -1]"}) == "q0=0_0.5_-1"
    assert run_label({KEY: "7.5", "gains.wn": "20"}) == f"{KEY}=7.5,gains.wn=20"


@pytest.mark.parametrize(
    "text",
    [
        "k=10,,5",
        "k=10,",
        "k=[1,2",
        "k=1]",
        "k='a,b",
        "k=10,10.0",
        "k=1,a: b",
        "k",
        "=1,2",
        "a..b=1",
        "name=a",
    ],
)
def test_malformed_vary_is_an_error(text):
    """An empty or repeated value, unbalanced brackets or quotes, a value that is not YAML,
    a missing ``=`` or a bad key raise ScenarioError naming the --vary instead of running
    something else."""
    with pytest.raises(ScenarioError, match="--vary"):
        parse_vary(text)


def test_metric_syntax():
    """``key`` for numbers, ``key.x|y|z`` and ``key.max`` for lists; anything else is an
    error naming the metric."""
    metrics = {"position_error_max_m": [0.1, None, 0.3], "torque_peak_fraction": [0.2, 0.5]}
    metrics["realtime_factor"] = 2.0
    assert metric_value(metrics, "position_error_max_m.x") == 0.1
    assert metric_value(metrics, "position_error_max_m.y") is None
    assert metric_value(metrics, "position_error_max_m.max") == 0.3
    assert metric_value(metrics, "torque_peak_fraction.max") == 0.5
    assert metric_value(metrics, "realtime_factor") == 2.0
    assert metric_value(metrics, "force_error_max_N") is None
    for bad in ("nope", "position_error_max_m", "realtime_factor.x", "moment_error_max_Nm.z"):
        with pytest.raises(ScenarioError, match="--metric"):
            parse_metric(bad)


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    """``mobile-osf sweep free_motion_high --vary posture.ellipse_period_s=10,5`` (0.5 s runs,
    settle_s 0.1 so the errors are measured), called in-process; its exit code, stdout and
    output folder."""
    out = tmp_path_factory.mktemp("sweep") / "out"
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = cli.sweep(
            name=NAME,
            vary=[f"{KEY}={','.join(map(str, PERIODS))}"],
            overrides=["metrics.settle_s=0.1"],
            duration_s=0.5,
            out_dir=out,
            quiet=True,
        )
    return code, stdout.getvalue(), out


def test_sweep_writes_one_run_per_value_and_its_metrics(swept):
    """Two values give two runs, each in its own folder with run()'s files, its value applied
    like --set; sweep.json's metric values are those of each run's metrics.json."""
    code, _, out = swept
    assert code == 0
    folder = out / f"sweep-{NAME}"
    assert sorted(p.name for p in out.iterdir()) == [folder.name]  # no staging left
    document = json.loads((folder / "sweep.json").read_text())
    assert document["scenario"] == NAME
    assert document["vary"] == {KEY: list(PERIODS)}
    runs = document["runs"]
    assert [r["values"] for r in runs] == [{KEY: p} for p in PERIODS]
    assert [r["label"] for r in runs] == [f"{KEY}={p}" for p in PERIODS]
    # Free motion: no force errors, so the defaults leave them out.
    assert document["metrics"] == [
        "position_error_max_m.x",
        "motion_error_max_m",
        "torque_peak_fraction.max",
        "base_speed_max_mps",
        "realtime_factor",
    ]
    assert document["skipped_metrics"] == ["force_error_max_N", "force_error_rms_N"]
    for r, period in zip(runs, PERIODS, strict=True):
        run_dir = folder / r["label"]
        assert (run_dir / "log.npz").stat().st_size > 0
        assert not (run_dir / "figure.png").exists()
        m = json.loads((run_dir / "metrics.json").read_text())
        assert m["settings"]["posture"]["ellipse_period_s"] == period
        assert m["duration_s"] == pytest.approx(0.5)
        assert r["status"] == m["status"] == "ok"
        assert r["metrics"] == {
            "position_error_max_m.x": m["position_error_max_m"][0],
            "motion_error_max_m": m["motion_error_max_m"],
            "torque_peak_fraction.max": max(m["torque_peak_fraction"]),
            "base_speed_max_mps": m["base_speed_max_mps"],
            "realtime_factor": m["realtime_factor"],
        }
        assert all(isinstance(v, float) for v in r["metrics"].values())
    # The faster ellipse drives the base faster.
    assert runs[1]["metrics"]["base_speed_max_mps"] > runs[0]["metrics"]["base_speed_max_mps"]


def test_sweep_writes_table_and_plot_and_prints_them(swept):
    """sweep.md holds the table the command prints (one row per run), and sweep.png is a
    PNG; stdout has a line per run, then the table."""
    _, stdout, out = swept
    folder = out / f"sweep-{NAME}"
    png = (folder / "sweep.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    table = [line for line in stdout.splitlines() if line.startswith("|")]
    assert len(table) == 2 + len(PERIODS)
    assert KEY in table[0] and "position_error_max_m.x" in table[0]
    assert "\n".join(table) in (folder / "sweep.md").read_text()
    assert f"[1/2] {KEY}=10: ok" in stdout and f"[2/2] {KEY}=5: ok" in stdout


def test_metric_keys_are_those_of_metrics_json(swept):
    """The metrics a sweep can show are exactly metrics.json's numeric keys, with the lists'
    lengths (so a --metric is checked before anything runs)."""
    _, _, out = swept
    m = json.loads((out / f"sweep-{NAME}" / f"{KEY}=10" / "metrics.json").read_text())
    # faults: a structured section (totals and one entry per injected event), like settings;
    # planned_liftoff_windows_s: a list of [start, end] pairs, as many as the path plans;
    # registrations: a record per re-registration of the base.
    structured = (
        "scenario",
        "status",
        "settings",
        "environment",
        "faults",
        "planned_liftoff_windows_s",
        "registrations",
        "robot_description",
        "contact_meshes",
    )
    numeric = {k: v for k, v in m.items() if k not in structured}
    assert set(numeric) == set(METRIC_KEYS)
    for key, value in numeric.items():
        if isinstance(value, list):
            assert METRIC_KEYS[key] == len(value), key
        elif value is not None:
            assert METRIC_KEYS[key] is None, key


def _failing_second_run(monkeypatch, error: BaseException) -> None:
    """The study engine's run() (which the sweep's runs go through) raises ``error`` on its
    second call."""
    import mobile_osf.diagrams.study as study_module

    calls = []
    real_run = study_module.run

    def failing_run(**kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise error
        return real_run(**kwargs)

    monkeypatch.setattr(study_module, "run", failing_run)


def test_interrupted_sweep_leaves_nothing_and_keeps_the_previous_one(tmp_path, monkeypatch):
    """A sweep interrupted mid-way (Ctrl-C) removes the staging folder and leaves an
    earlier sweep's folder as it was: a sweep is all or nothing."""
    plan = plan_sweep(NAME, vary=[f"{KEY}=10,5"], duration_s=0.05)
    out = tmp_path / "out"
    previous = out / f"sweep-{NAME}"
    previous.mkdir(parents=True)
    (previous / "sweep.json").write_text("{}")
    _failing_second_run(monkeypatch, KeyboardInterrupt())
    with pytest.raises(KeyboardInterrupt):
        run_sweep(plan, out_dir=out)
    assert [p.name for p in out.iterdir()] == [previous.name]
    assert [p.name for p in previous.iterdir()] == ["sweep.json"]


def test_a_run_that_raises_is_a_row_with_its_error(tmp_path, monkeypatch):
    """A run that raises does not end the sweep (the study engine's rule): it is a row
    whose status is the error, the other runs are there, and the command exits 1."""
    _failing_second_run(monkeypatch, RuntimeError("simulated failure"))
    out = tmp_path / "out"
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = cli.sweep(name=NAME, vary=[f"{KEY}=10,5"], duration_s=0.05, out_dir=out, quiet=True)
    assert code == 1
    runs = json.loads((out / f"sweep-{NAME}" / "sweep.json").read_text())["runs"]
    assert [r["status"] for r in runs] == ["ok", "error: RuntimeError: simulated failure"]
    assert runs[1]["wall_s"] is None and runs[0]["wall_s"] > 0
    assert f"[2/2] {KEY}=5: RuntimeError: simulated failure" in stdout.getvalue()


def test_every_combination_is_built_like_set():
    """Each combination's scenario is the one ``--set`` gives, the sweep's own --set and
    --duration included, and several --vary give their product, first key outermost."""
    plan = plan_sweep(
        NAME,
        vary=[f"{KEY}=10,5", "controller_model.base_inertia=diagonal,full"],
        overrides=["gains.wn=30"],
        duration_s=0.2,
    )
    assert [c.label for c in plan.combinations] == [
        f"{KEY}=10,controller_model.base_inertia=diagonal",
        f"{KEY}=10,controller_model.base_inertia=full",
        f"{KEY}=5,controller_model.base_inertia=diagonal",
        f"{KEY}=5,controller_model.base_inertia=full",
    ]
    expected = build_scenario(
        NAME,
        overrides=["gains.wn=30", f"{KEY}=5", "controller_model.base_inertia=full"],
        duration_s=0.2,
    )
    assert yaml_dump_typed(plan.combinations[3].scenario) == yaml_dump_typed(expected)


BAD_INPUTS = {
    "unknown key": ([f"--vary={KEY}x=10,5"], f"{KEY}x"),
    # The first value is fine: the bad second one must still stop the sweep before it runs.
    "bad value type": ([f"--vary={KEY}=10,fast"], KEY),
    "out of range": ([f"--vary={KEY}=10,-5"], KEY),
    "malformed vary": ([f"--vary={KEY}"], "--vary"),
    "unclosed bracket": (["--vary=q0=[0,0,0"], "q0"),
    "wrong list size": (["--vary=q0=[0,0,0],[1,1,1]"], "q0"),
    "too many runs": ([f"--vary={KEY}=5,6,7,8,9,10,11,12", "--vary=gains.wn=1,2,3,4,5,6,7"], "50"),
    "unknown metric": ([f"--vary={KEY}=10,5", "--metric", "speed"], "--metric"),
    "out of reach": (["--vary=task.p0_W=[0,0.65,0.75],[0,3,0.75]"], "task.p0_W"),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_is_one_line_exit_2_and_writes_nothing(case, tmp_path):
    """Each bad input exits 2 with one stderr line naming the field, before any run: no
    output folder at all."""
    args, field = BAD_INPUTS[case]
    out = tmp_path / "out"
    result = cli_run("sweep", NAME, *args, "--out", str(out), "--quiet")
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("mobile-osf: error:")
    assert field in lines[0]
    assert result.stdout == ""
    assert not out.exists()
