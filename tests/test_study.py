"""Tests for diagrams/study.py, diagrams/study_report.py and ``mobile-osf study``: each
names the property it protects. One real study (4 runs of 0.6 s on a LocalCluster of two
worker processes) is shared by the tests that read its files; resuming and failing runs
use the engine in this process; the --scheduler path runs against a cluster the test
starts; bad study files must exit 2 on one line with nothing written."""

import contextlib
import csv
import io
import json
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mobile_osf.diagrams import cli
from mobile_osf.diagrams.run import RunResult, build_scenario
from mobile_osf.diagrams.study import (
    LOG_EVERY,
    SEEDED_SECTIONS,
    executor,
    finished_runs,
    load_study,
    plan_study,
    run_study,
    set_text,
    study_names,
)
from mobile_osf.diagrams.study_report import paired_differences, paired_table, write_outputs

KEY = "posture.ellipse_period_s"
PERIODS = (10, 5)
TINY = f"""\
description: two base speeds, two seeds
scenarios: [free_motion_high]
duration_s: 0.6
seeds: 2
set: {{metrics.settle_s: 0.1}}
grid:
  {KEY}: [{PERIODS[0]}, {PERIODS[1]}]
metrics: [position_error_max_m.x, base_speed_max_mps, force_error_max_N]
marks: [10]
"""


def study_file(folder: Path, text: str = TINY, name: str = "tiny") -> str:
    path = folder / f"{name}.yaml"
    path.write_text(text)
    return str(path)


@pytest.fixture(scope="module")
def studied(tmp_path_factory):
    """``mobile-osf study tiny.yaml --workers 2`` called in-process (the workers are real
    processes): its exit code, stdout and study folder."""
    folder = tmp_path_factory.mktemp("study")
    path = study_file(folder)
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = cli.study(name=path, workers=2, out_dir=folder / "out", quiet=True)
    return code, stdout.getvalue(), folder / "out" / "study-tiny", path


def test_a_study_on_two_workers_writes_every_run_and_the_tables(studied):
    """2 points x 2 seeds give 4 runs, each written with run.json, metrics.json and a log at
    a tenth of the rate; seed k adds k to every section's seed; the runs ran on 2 worker
    processes; study.json's counts, workers and summary (mean over the 2 seeds, with a
    spread) agree with the runs."""
    code, _, folder, _ = studied
    assert code == 0
    runs = sorted((folder / "runs").iterdir())
    assert len(runs) == 4
    pids = set()
    for run_dir in runs:
        row = json.loads((run_dir / "run.json").read_text())
        metrics = json.loads((run_dir / "metrics.json").read_text())
        assert row["status"] == metrics["status"] == "ok"
        assert metrics["settings"]["posture"]["ellipse_period_s"] == row["point"][KEY]
        for section in SEEDED_SECTIONS:
            default = build_scenario("free_motion_high")
            assert (
                metrics["settings"][section]["seed"] == getattr(default, section).seed + row["seed"]
            )
        t = np.load(run_dir / "log.npz")["t"]
        assert np.diff(t).min() == pytest.approx(LOG_EVERY * 1e-3)
        pids.add(row["pid"])
    assert len(pids) == 2  # two worker processes shared the runs
    document = json.loads((folder / "study.json").read_text())
    assert document["workers"] == 2 and "LocalCluster of 2" in document["executor"]
    assert document["counts"]["ok"] == 4 and document["counts"]["executed"] == 4
    assert document["runs_per_hour"] > 0
    summary = {e["point"][KEY]: e["metrics"]["base_speed_max_mps"] for e in document["summary"]}
    assert set(summary) == set(PERIODS)
    for period, stat in summary.items():
        speeds = [
            r["metrics"]["base_speed_max_mps"]
            for r in document["runs"]
            if r["point"][KEY] == period
        ]
        assert stat["n"] == 2 and stat["mean"] == pytest.approx(np.mean(speeds))
        assert stat["std"] == pytest.approx(np.std(speeds, ddof=1))
        assert stat["min"] == min(speeds) and stat["max"] == max(speeds)
    assert summary[5]["mean"] > summary[10]["mean"]  # the faster ellipse drives faster


def test_the_study_writes_its_csv_markdown_and_plot(studied):
    """study.csv has a row per run with its metrics; study.md has the table the command
    prints, the date, versions, the worker count and runs/hour; the PNG is an image; a
    metric null in every run (a force error in free motion) is left out of the table."""
    _, stdout, folder, _ = studied
    with (folder / "study.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and {r["status"] for r in rows} == {"ok"}
    assert all(float(r["base_speed_max_mps"]) > 0 for r in rows)
    markdown = (folder / "study.md").read_text()
    table = [line for line in stdout.splitlines() if line.startswith("|")]
    assert len(table) == 2 + len(PERIODS)
    assert "\n".join(table) in markdown
    assert "force_error_max_N" not in table[0]
    assert "Drake" in markdown and "2 workers" in markdown and "runs/hour" in markdown
    png = (folder / "free_motion_high.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert stdout.count(": ok, 0.6 s simulated") == 4


def test_paired_differences_match_each_seed_against_the_reference(tmp_path):
    """Each variant's run minus the reference variant's run of the same seed and point:
    a constant offset with common seed noise gives that offset with no spread, a missing
    or failed partner leaves the seed out (n shown), and the table has a row per variant
    after the reference, each cell with the difference as a percentage of the reference's
    mean; with one seed, that one pair. A study without variants has none."""
    text = TINY.replace(f"grid:\n  {KEY}: [{PERIODS[0]}, {PERIODS[1]}]\n", "") + (
        "variants:\n  a: {}\n  b: {gains.wn: 40.0}\n"
    )
    plan = plan_study(study_file(tmp_path, text, "pair"))
    noise = {0: 0.004, 1: 0.009, 2: 0.001}
    rows = []
    for variant, offset in (("a", 0.0), ("b", 0.002)):
        for seed in range(plan.seeds):
            rows.append(
                {
                    "scenario": "free_motion_high", "variant": variant, "point": {},
                    "seed": seed, "status": "ok",
                    "metrics": {"position_error_max_m": [noise[seed] + offset, 0.0, 0.0]},
                }
            )  # fmt: skip
    ((variant, point, stats),) = paired_differences(plan, rows, "free_motion_high", METRIC)
    mean, std, n, reference = stats[METRIC[0]]
    assert (variant, point, n) == ("b", {}, 2)
    assert mean == pytest.approx(0.002) and std == pytest.approx(0.0, abs=1e-15)
    assert reference == pytest.approx(np.mean([noise[0], noise[1]]))
    rows[-1]["status"] = "error"
    ((_, _, stats),) = paired_differences(plan, rows, "free_motion_high", METRIC)
    assert stats[METRIC[0]][2] == 1
    table = paired_table(plan, rows, "free_motion_high", METRIC).splitlines()
    assert table[0] == "| variant - a | position_error_max_m.x |"
    assert table[2].startswith("| b | 0.002") and table[2].endswith("(n=1) |")
    # One pair left (seed 0: reference 0.004): +0.002 is +50 % of it.
    assert "(+50.0 %)" in table[2]
    one_seed = plan_study(study_file(tmp_path, text.replace("seeds: 2", "seeds: 1"), "one"))
    ((_, _, stats),) = paired_differences(one_seed, rows, "free_motion_high", METRIC)
    assert stats[METRIC[0]][:3] == (pytest.approx(0.002), None, 1)
    # study.json carries the same pairs; study.md says what one seed's pair is.
    from mobile_osf.diagrams.study import StudyRun

    one_rows = [r | {"status": "ok"} for r in rows if r["seed"] == 0]
    for r in one_rows:
        r.update(label=r["variant"], key=r["variant"], error=None, wall_s=1.0, host="h", pid=1)
    out = tmp_path / "out"
    out.mkdir()
    write_outputs(one_seed, StudyRun(one_rows, 0, 2, 2.0, 1, "test"), out, "study one")
    (pair,) = json.loads((out / "study.json").read_text())["paired"]["free_motion_high"]
    assert pair["variant"] == "b"
    assert pair["metrics"][METRIC[0]] == {
        "mean": pytest.approx(0.002), "std": None, "n": 1, "reference_mean": pytest.approx(0.004)
    }  # fmt: skip
    markdown = (out / "study.md").read_text()
    assert "one seed: the same draws of the hardware's noise, though not the same" in markdown
    assert "(+50.0 %)" in markdown
    assert (
        paired_differences(plan_study(study_file(tmp_path)), rows, "free_motion_high", METRIC) == []
    )


METRIC = ["position_error_max_m.x"]


def test_resume_skips_the_runs_already_written(studied, tmp_path):
    """--resume runs only what is missing: with one run's folder removed, one run
    executes, the other three are read back (their files untouched) and the table has all
    four."""
    _, _, folder, path = studied
    copy = tmp_path / "study-tiny"
    shutil.copytree(folder, copy)
    removed = sorted((copy / "runs").iterdir())[0]
    shutil.rmtree(removed)
    kept = {p: (p / "run.json").stat().st_mtime_ns for p in (copy / "runs").iterdir()}
    plan = plan_study(path)
    with executor(workers=0) as pool:
        result = run_study(plan.runs, title="t", runs_dir=copy / "runs", pool=pool, resume=True)
    assert (result.resumed, result.executed) == (3, 1)
    assert (removed / "run.json").exists()
    assert all((p / "run.json").stat().st_mtime_ns == m for p, m in kept.items())
    assert [r["key"] for r in result.rows] == [s.key for s in plan.runs]
    assert set(finished_runs(copy / "runs")) == {s.key for s in plan.runs}


def test_a_run_that_raises_or_stops_is_a_row_and_the_study_goes_on(tmp_path, monkeypatch):
    """A run that raises is an ``error`` row with its message, one that stops early
    (non-finite state) a ``stopped`` row; the other runs finish, study.md lists both, and
    --resume retries the error but keeps the stopped run."""
    import mobile_osf.diagrams.study as study_module

    real_run = study_module.run
    behaviour = iter(["raise", "stop", "run"])

    def flaky_run(**kwargs):
        what = next(behaviour)
        if what == "raise":
            raise RuntimeError("solver failed")
        result = real_run(**kwargs)
        if what == "stop":
            metrics = {**result.metrics, "status": "non-finite plant state at t = 0.300 s"}
            return RunResult(
                scenario=result.scenario, metrics=metrics, log=result.log, out_dir=None
            )
        return result

    monkeypatch.setattr(study_module, "run", flaky_run)
    path = study_file(tmp_path, TINY.replace("seeds: 2", "seeds: 1").replace("5]", "5, 7.5]"))
    plan = plan_study(path)
    runs_dir = tmp_path / "runs"
    with executor(workers=0) as pool:
        result = run_study(plan.runs, title="t", runs_dir=runs_dir, pool=pool)
    assert [r["status"] for r in result.rows] == ["error", "stopped", "ok"]
    assert result.rows[0]["error"] == "RuntimeError: solver failed"
    assert result.rows[1]["error"] == "non-finite plant state at t = 0.300 s"
    write_outputs(plan, result, tmp_path, "mobile-osf study tiny")
    markdown = (tmp_path / "study.md").read_text()
    assert "1 stopped early, 1 failed" in markdown
    assert "RuntimeError: solver failed" in markdown
    assert set(finished_runs(runs_dir)) == {plan.runs[1].key, plan.runs[2].key}


def test_the_scheduler_path_runs_on_a_cluster_given_by_address(tmp_path):
    """--scheduler ADDRESS runs the study on that scheduler's workers (a LocalCluster this
    test starts); a run whose settings are invalid on the worker (out of range) comes back
    as an error row naming the field and its range, beside the good run."""
    from distributed import LocalCluster

    path = study_file(tmp_path, TINY.replace("seeds: 2", "seeds: 1").replace(", 5]", "]"))
    with LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", dashboard_address=None
    ) as cluster:
        address = cluster.scheduler_address
        stdout = io.StringIO()
        with contextlib.redirect_stdout(stdout):
            code = cli.study(name=path, scheduler=address, out_dir=tmp_path / "out", quiet=True)
        assert code == 0
        document = json.loads((tmp_path / "out" / "study-tiny" / "study.json").read_text())
        assert address in document["executor"] and document["counts"]["ok"] == 1
        good = plan_study(path).runs[0]
        bad = replace(
            good,
            key="0" * 16,
            label="bad",
            settings=good.settings.replace("wn: 45.0", "wn: -1.0", 1),
        )
        assert bad.settings != good.settings
        with executor(scheduler=address) as pool:
            result = run_study([bad, good], title="t", runs_dir=tmp_path / "runs", pool=pool)
    statuses = {r["label"]: (r["status"], r["error"]) for r in result.rows}
    assert statuses[good.label] == ("ok", None)
    assert statuses["bad"][0] == "error"
    assert "gains.wn must be in (0, 1e4] rad/s, got -1.0" in statuses["bad"][1]


def test_every_built_in_study_reads_and_builds():
    """The built-in studies are the issue's six, the payload error, the canopy's base
    placement and the contact meshes' convergence check (one seed: a scan; the others, its
    follow-up contact_mesh_seeds included, have at least three); each reads, every
    variant and every grid value builds a valid scenario on the paper hardware, and the
    ablation's variants are those of the issue that exist (a, b, c, e) beside the paper's
    method."""
    assert study_names() == [
        "ablation",
        "base_lag",
        "base_rate",
        "base_speed",
        "canopy_turn",
        "contact_mesh",
        "contact_mesh_seeds",
        "link_latency",
        "mismatch",
        "payload",
    ]
    for name in study_names():
        _, study, sets, variants, grid, _ = load_study(name)
        assert study.seeds >= 3 or (name == "contact_mesh" and study.seeds == 1)
        for scenario in study.scenarios:
            for layer in [
                [],
                *variants.values(),
                *([f"{k}={set_text(v)}"] for k in grid for v in grid[k]),
            ]:
                built = build_scenario(scenario, overrides=[*sets, *layer])
                assert built.hardware == "paper"
    _, _, _, variants, _, _ = load_study("ablation")
    assert variants == {
        "paper": [],
        "pseudo_inverse": ['velocity.base_inverse="pseudo_inverse"'],
        "uncoordinated": ['velocity.base_inverse="none"'],
        "full_base_inertia": ['controller_model.base_inertia="full"'],
        "no_drive_link": ["base_drive.enabled=false", "link.enabled=false"],
        "torque_base": [
            'base_actuator.mode="torque"',
            "base_drive.enabled=false",
            "link.enabled=false",
        ],
        "friction_compensation_off": [
            "friction_compensation.joint=false",
            "friction_compensation.surface=false",
        ],
    }


BAD_STUDIES = {
    "unknown field": ("seed: 3\n", "unknown field 'seed'"),
    "seeds 0": ("seeds: 0\n", "seeds must be an integer in [1, 100], got 0"),
    "seeds text": ("seeds: three\n", "seeds must be an integer"),
    "duration": ("duration_s: -1\n", "duration_s must be in [0, 86400] s, got -1"),
    "unknown scenario": ("scenarios: [nope]\n", "unknown scenario 'nope'"),
    "no scenario": ("seeds: 2\n", "scenarios must name at least one scenario"),
    "grid out of range": (
        f"grid: {{{KEY}: [10, -5]}}\n",
        f"{KEY}=-5: {KEY} must be in",
    ),
    "grid unknown key": ("grid: {posture.nope: [1]}\n", "posture.nope"),
    "grid not a list": (f"grid: {{{KEY}: 5}}\n", f"grid.{KEY} must be a non-empty list"),
    "grid repeat": (f"grid: {{{KEY}: [10, 10.0]}}\n", "lists 10.0 twice"),
    "variant bad value": (
        "variants: {a: {controller_model.base_inertia: wrong}}\n",
        "controller_model.base_inertia must be one of diagonal, full, got 'wrong'",
    ),
    "variant sets a grid key": (
        f"variants: {{a: {{{KEY}: 3}}}}\ngrid: {{{KEY}: [10]}}\n",
        f"variants.a sets {KEY}, a grid key",
    ),
    "unknown metric": ("metrics: [speed]\n", "metrics: 'speed': no such metric"),
    "tag": ("description: !!python/object/apply:os.system [x]\n", "YAML tags are not allowed"),
}


def refused(capsys, *args: str) -> str:
    """``mobile-osf ARGS`` in this process: exit 2, nothing on stdout, one stderr line."""
    code = cli.main(list(args))
    out, err = capsys.readouterr()
    assert code == 2, out + err
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("mobile-osf: error: ")
    return lines[0]


@pytest.mark.parametrize("case", list(BAD_STUDIES))
def test_a_bad_study_file_is_one_line_exit_2_and_writes_nothing(case, tmp_path, capsys):
    """Each bad field is named on one line with what is valid, before any run: exit 2 and
    no output folder."""
    extra, expected = BAD_STUDIES[case]
    base = "" if case == "no scenario" else "scenarios: [free_motion_high]\nduration_s: 0.5\n"
    if case in ("unknown scenario", "duration"):
        base = (
            "duration_s: 0.5\n" if case == "unknown scenario" else "scenarios: [free_motion_high]\n"
        )
    path = study_file(tmp_path, base + extra)
    out = tmp_path / "out"
    line = refused(capsys, "study", path, "--out", str(out), "--quiet")
    assert expected in line, line
    assert not out.exists()


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["nope"], "unknown study 'nope': a study file (.yaml) or one of: ablation"),
        (["tiny", "--workers", "0"], "--workers must be an integer in [1, 1024], got 0"),
        (["tiny", "--scheduler", "localhost"], "--scheduler must be an address like tcp://"),
        (["tiny", "--workers", "2", "--scheduler", "tcp://h:8786"], "--workers is for the local"),
        (["tiny", "--set", f"{KEY}=3"], f"--set {KEY} is a grid key of study tiny"),
        (["tiny", "--set", "gains.wn=-1"], "gains.wn must be in (0, 1e4] rad/s, got -1"),
        (["empty"], "study file"),
        (["missing.yaml"], "study file 'missing.yaml' does not exist"),
    ],
)
def test_bad_command_lines_are_one_line_exit_2(args, expected, tmp_path, capsys, monkeypatch):
    """An unknown study, a bad --workers or --scheduler, --set of a grid key or out of
    range, an empty or missing file: one line, exit 2, nothing written; no cluster is
    started for any of them."""
    monkeypatch.chdir(tmp_path)
    study_file(tmp_path)
    (tmp_path / "empty.yaml").write_text("")
    args = [f"{a}.yaml" if a in ("tiny", "empty") and i == 0 else a for i, a in enumerate(args)]
    line = refused(capsys, "study", *args, "--out", "out", "--quiet")
    assert expected in line, line
    assert not (tmp_path / "out").exists()
