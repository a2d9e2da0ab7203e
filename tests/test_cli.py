"""Tests for diagrams/cli.py, run as the user runs it (a subprocess): each test names the
property of the command line it protects. Bad input must fail fast, on one line, with exit
code 2 and nothing written; good input must leave the documented files."""

import json
import shutil
from pathlib import Path

import pytest
from cli_runner import cli

SUBCOMMANDS = (
    "station",
    "run",
    "graph",
    "list",
    "settings",
    "reproduce",
    "bench",
    "sweep",
    "study",
    "force-loop",
)
SCENARIOS = (
    "free_motion_low",
    "free_motion_high",
    "force_stationary",
    "force_moving",
    "polish_stationary",
    "polish_moving",
    # Ours, not the paper's, listed after them: the sweep, the other robots, the canopy.
    "polish_sweep",
    "free_motion_panda",
    "polish_moving_panda",
    "polish_sweep_panda",
    "polish_sweep_rail",
    "polish_canopy",
)
SUBSYSTEMS = (
    "station",
    "force_sensor",
    "osf_torque_controller",
    "null_space_velocity_controller",
    "task_reference",
    "posture_reference",
    # The built-in scenarios' paper hardware between plant and controllers.
    "base_drive",
    "link_command",
    "link_odometry",
    "odometry",
    "encoders",
)


def test_help_lists_every_subcommand():
    """``--help`` exits 0 and names each subcommand with its one-line description."""
    result = cli("--help")
    assert result.returncode == 0, result.stderr
    for name in SUBCOMMANDS:
        assert f"\n    {name}" in result.stdout
    assert "run one experiment" in result.stdout


@pytest.mark.parametrize("command", SUBCOMMANDS)
def test_each_subcommand_has_help(command):
    """``mobile-osf COMMAND --help`` exits 0 and shows that command's usage."""
    result = cli(command, "--help")
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"usage: mobile-osf {command}")


def test_no_subcommand_is_a_usage_error():
    """Without a subcommand argparse exits 2 (usage error), not 0 or a traceback."""
    result = cli()
    assert result.returncode == 2
    assert "Traceback" not in result.stderr


def test_list_names_every_scenario():
    """``list`` prints the six paper experiments, then ours (polish_sweep, the other robots'
    and polish_canopy, described as ours), one line each, with a description."""
    result = cli("list")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert [line.split()[0] for line in lines] == list(SCENARIOS)
    assert all(len(line.split()) > 3 for line in lines)
    assert all("ours, not the paper's" in line for line in lines[6:])


def test_settings_lists_every_field_with_its_default_and_range():
    """``settings`` prints one line per scenario field (the validator's own walk of the
    dataclasses): its dotted name, default and declared range; a prefix narrows it, and an
    unknown prefix is a one-line error naming the sections; --scenario shows a built-in
    scenario's values."""
    from mobile_osf.controllers.checks import walk_fields
    from mobile_osf.diagrams.scenario import Scenario

    result = cli("settings")
    assert result.returncode == 0, result.stderr
    names = [line.split()[0] for line in result.stdout.splitlines()]
    assert names == [name for name, _, _ in walk_fields(Scenario)]
    gains = cli("settings", "gains").stdout.splitlines()
    assert all(line.startswith("gains.") for line in gains)
    assert any(line.split() == ["gains.pad_radius_m", "0.05", "[0,", "1]", "m"] for line in gains)
    assert any(
        line.split()[:2] == ["gains.edge_start", "0.7"] and "(0, 1)" in line for line in gains
    )
    bad = cli("settings", "nope")
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.startswith("mobile-osf: error: settings: no field name starts with 'nope'")
    # --scenario NAME: that built-in scenario's values (its profile beneath), not defaults.
    canopy = cli("settings", "path.base_turn", "--scenario", "polish_canopy")
    assert canopy.returncode == 0, canopy.stderr
    assert canopy.stdout.split()[:2] == ["path.base_turn_deg", "25"]
    assert cli("settings", "path.base_turn").stdout.split()[:2] == ["path.base_turn_deg", "0"]
    unknown = cli("settings", "--scenario", "nope")
    assert unknown.returncode == 2 and unknown.stderr.startswith("mobile-osf: error: unknown")


def test_run_writes_results_and_layers_file_and_overrides(tmp_path):
    """``run`` writes metrics.json, log.npz, figure.png and the graph under OUT/NAME, and the
    scenario file and ``--set`` both reach the settings actually used."""
    scenario_file = tmp_path / "wn.yaml"
    scenario_file.write_text("gains: {wn: 40.0}\n")
    out = tmp_path / "out"
    result = cli(
        "run", "free_motion_low", "--duration", "0.3", "--out", str(out), "--quiet",
        "--scenario-file", str(scenario_file), "--set", "metrics.settle_s=0.1",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""  # --quiet: no progress bar
    run_dir = out / "free_motion_low"
    expected = ["metrics.json", "log.npz", "figure.png", "diagram.dot"]
    if shutil.which("dot"):
        expected.append("diagram.svg")
    for name in expected:
        assert (run_dir / name).stat().st_size > 0, name
    assert str(run_dir) in result.stdout
    assert "position_error_max_m" in result.stdout and "realtime_factor" in result.stdout
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics["status"] == "ok"
    assert metrics["duration_s"] == pytest.approx(0.3)
    assert metrics["settings"]["gains"]["wn"] == 40.0
    assert metrics["settle_s"] == 0.1
    assert all(isinstance(e, float) for e in metrics["position_error_max_m"])
    # Nothing but the run's folder: the staging folder is gone.
    assert [p.name for p in out.iterdir()] == ["free_motion_low"]


BAD_INPUTS = {
    "unknown scenario": (["run", "no_such_scenario"], "no_such_scenario"),
    "negative gain": (["run", "free_motion_low", "--set", "gains.wn=-1"], "gains.wn"),
    "unknown key": (["run", "free_motion_low", "--set", "gains.kpp=1"], "gains.kpp"),
    "wrong size": (["run", "free_motion_low", "--set", "q0=[1,2]"], "q0"),
    "zero time step": (["run", "free_motion_low", "--set", "plant.time_step=0"], "time_step"),
    "negative duration": (["run", "free_motion_low", "--duration", "-1"], "duration"),
    "zero servo period": (
        ["run", "free_motion_low", "--set", "base_servo.period_s=0"],
        "base_servo.period_s",
    ),
    "missing scenario file": (
        ["run", "free_motion_low", "--scenario-file", "MISSING/none.yaml"],
        "--scenario-file",
    ),
    "unknown contact model": (
        ["run", "free_motion_low", "--set", "plant.contact_model=foo"],
        "plant.contact_model",
    ),
    "negative penetration allowance": (
        ["run", "free_motion_low", "--set", "plant.penetration_allowance=-1"],
        "plant.penetration_allowance",
    ),
}


@pytest.mark.parametrize("command", [["run", "free_motion_low"], ["reproduce"]])
def test_out_that_is_a_file_is_refused_before_simulating(command, tmp_path):
    """``--out`` naming an existing file: one line, exit 2, before any simulation."""
    target = tmp_path / "afile"
    target.write_text("not a folder")
    result = cli(*command, "--out", str(target), "--quiet")
    assert result.returncode == 2, result.stderr
    assert result.stderr.splitlines() == [
        f"mobile-osf: error: --out {str(target)!r} exists and is not a folder"
    ]
    assert target.read_text() == "not a folder"


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_is_one_line_exit_2_and_writes_nothing(case, tmp_path):
    """Each bad input exits 2 with exactly one stderr line naming the field, and creates no
    output folder."""
    args, field = BAD_INPUTS[case]
    out = tmp_path / "out"
    args = [a.replace("MISSING", str(tmp_path)) for a in args]
    result = cli(*args, "--out", str(out), "--quiet")
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("mobile-osf: error:")
    assert field in lines[0]
    assert not out.exists()


def test_graph_names_every_subsystem(tmp_path):
    """``graph --out FILE`` writes a .dot naming each of the experiment's subsystems (and the
    .svg next to it when Graphviz is installed)."""
    dot = tmp_path / "g.dot"
    result = cli("graph", "free_motion_low", "--out", str(dot))
    assert result.returncode == 0, result.stderr
    text = dot.read_text()
    for name in SUBSYSTEMS:
        assert name in text, name
    assert str(dot) in result.stdout
    if shutil.which("dot"):
        assert (tmp_path / "g.svg").stat().st_size > 0


def report_rows(report: str) -> dict[str, str]:
    """The summary table's lines of report.md, keyed by experiment."""
    table = report.split("## Summary", 1)[1].split("\n## ", 1)[0]
    return {line.split("|")[1].strip(): line for line in table.splitlines() if line[:2] == "| "}


def test_reproduce_runs_both_profiles_of_the_chosen_runs(tmp_path):
    """``reproduce --only A B --no-ablation`` runs just those (scaled durations) under both
    hardware profiles into DIR/paper/NAME and DIR/ideal/NAME, and writes report.md with
    their rows, the others marked not run, links to both figures, and no ablation."""
    out = tmp_path / "out"
    result = cli(
        "reproduce", "--duration-scale", "0.02", "--out", str(out),
        "--only", "free_motion_low", "force_stationary", "--no-ablation", "--quiet",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    report = (out / "report.md").read_text()
    rows = report_rows(report)
    assert "not run" not in rows["free_motion_low"]
    assert "not run" not in rows["force_stationary"]
    assert "not run" in rows["polish_moving"]
    for profile in ("paper", "ideal"):
        for name in ("free_motion_low", "force_stationary"):
            assert (out / profile / name / "figure.png").exists(), (profile, name)
            assert f"({profile}/{name}/figure.png)" in report
        # The profile ran is the one named (the built-in scenarios default to paper).
        metrics = json.loads((out / profile / "free_motion_low" / "metrics.json").read_text())
        assert metrics["settings"]["hardware"] == profile
        # The durations used are the YAML's times the scale (32 s).
        assert metrics["duration_s"] == pytest.approx(0.64)
    assert not (out / "paper" / "polish_moving").exists()
    assert not (out / "ablation").exists()
    assert "Not run (`--no-ablation`)" in report
    assert "times 0.02" in report
    assert "paper/free_motion_low:" in result.stdout and "ideal/force_stationary:" in result.stdout
    # The still base again under the 9-joint law, for the trend that changes only the base.
    full_law = json.loads(
        (out / "paper" / "force_stationary_full_law" / "metrics.json").read_text()
    )
    assert full_law["settings"]["still_base_law"] == "full"
    assert "still under the 9-joint law -> moving" in report
    assert not (out / "paper" / "polish_stationary_full_law").exists()


def test_reproduce_runs_the_ablation_of_the_chosen_scenario(tmp_path):
    """The ablation runs each variant of the scenarios it covers (``--ablation-duration``
    long) into DIR/ablation/NAME/VARIANT with that variant's overrides, and report.md has
    its table; a scenario it does not cover gets none."""
    from mobile_osf.diagrams.ablation import VARIANTS

    out = tmp_path / "out"
    result = cli(
        "reproduce", "--duration-scale", "0.02", "--ablation-duration", "0.1",
        "--out", str(out), "--only", "free_motion_high", "--quiet",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    for profile in ("paper", "ideal"):
        assert (out / profile / "free_motion_high" / "metrics.json").exists()
    folder = out / "ablation" / "free_motion_high"
    assert sorted(p.name for p in folder.iterdir()) == sorted(VARIANTS)
    for variant in VARIANTS:
        metrics = json.loads((folder / variant / "metrics.json").read_text())
        assert metrics["duration_s"] == pytest.approx(0.1), variant
    settings = {
        v: json.loads((folder / v / "metrics.json").read_text())["settings"] for v in VARIANTS
    }
    assert settings["all_on"]["hardware"] == "paper" and settings["all_on"]["link"]["enabled"]
    assert not settings["no_link"]["link"]["enabled"]
    assert settings["no_link"]["odometry"]["enabled"]
    assert settings["ideal"]["hardware"] == "ideal"
    assert not settings["no_friction_compensation"]["friction_compensation"]["joint"]
    report = (out / "report.md").read_text()
    assert "## Realism ablation" in report and "### free_motion_high" in report
    assert "### force_moving" not in report
    assert "ablation/free_motion_high/no_link:" in result.stdout


@pytest.mark.parametrize(
    "args, field",
    [
        (["--only", "free_motion_low", "no_such_scenario"], "no_such_scenario"),
        (["--only", "free_motion_high", "--ablation-duration", "0"], "--ablation-duration"),
        (["--duration-scale", "-1"], "--duration-scale"),
    ],
)
def test_reproduce_bad_input_runs_nothing(args, field, tmp_path):
    """Bad reproduce input (an unknown name among several --only, a bad duration) exits 2
    with one line naming it, before any run: nothing is written."""
    out = tmp_path / "out"
    result = cli("reproduce", *args, "--out", str(out), "--quiet")
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("mobile-osf: error:"), result.stderr
    assert field in lines[0]
    assert result.stdout == ""
    assert not out.exists()


def test_set_reads_exponent_notation_as_numbers():
    """``--set`` takes 1e-3 as a number (YAML 1.1 alone would read it as text), in lists
    too, and leaves quoted text alone."""
    from mobile_osf.diagrams.run import build_scenario, parse_override

    assert parse_override("gains.wn=1e2") == "{gains: {wn: 100.0}}"
    assert parse_override("x=[1e-20, .5E1]") == "{x: [1.0e-20, 5.0]}"
    assert parse_override('name="run1e5"') == '{name: "run1e5"}'
    scenario = build_scenario("free_motion_low", overrides=["gains.max_task_mass_kg=5000"])
    assert scenario.gains.max_task_mass_kg == 5000


@pytest.mark.parametrize("text", ["nan", "inf", "-inf", ".nan"])
def test_a_non_finite_number_is_refused_with_its_field(text):
    """nan or inf for a number names the field and says numbers must be finite (not the
    exponent-notation hint, which does not apply)."""
    from mobile_osf.diagrams.run import build_scenario

    with pytest.raises(Exception, match=r"gains\.max_task_mass_kg") as error:
        build_scenario(
            "free_motion_low", overrides=[f"gains.max_task_mass_kg={text}"]
        ).gains.validate()
    assert "exponent" not in str(error.value)


def test_graph_takes_the_scenario_layers(tmp_path):
    """``graph --set hardware=ideal`` draws the ideal diagram: the servo, no hardware
    stand-ins."""
    dot = tmp_path / "g.dot"
    result = cli("graph", "free_motion_low", "--set", "hardware=ideal", "--out", str(dot))
    assert result.returncode == 0, result.stderr
    text = dot.read_text()
    assert "base_velocity_servo" in text
    assert "link_command" not in text and "odometry" not in text


def test_force_loop_analyses_a_force_scenario_and_refuses_free_motion(tmp_path):
    """``force-loop`` prints the model's damping ratio, margins and step response per
    profile and writes its JSON and figure; a scenario with no force axis exits 2, writing
    nothing."""
    out = tmp_path / "fl"
    result = cli("force-loop", "force_stationary", "--no-probe", "--hardware", "ideal",
                 "--out", str(out))  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "zeta" in result.stdout and "ideal    current" in result.stdout
    data = json.loads((out / "force_loop_force_stationary.json").read_text())
    assert data["profiles"]["ideal"]["current"]["stable"] is True
    assert (out / "force_loop_force_stationary.png").stat().st_size > 0
    bad = cli("force-loop", "free_motion_low", "--no-probe", "--out", str(tmp_path / "no"))
    assert bad.returncode == 2 and "no force-controlled axis" in bad.stderr
    assert not (tmp_path / "no").exists()


@pytest.mark.parametrize("command", ["run", "force-loop", "reproduce", "bench", "sweep"])
def test_an_unwritable_out_is_refused_before_any_work(command, tmp_path):
    """An --out under a regular file (or, on Linux, in /proc) exits 2 with one line naming
    --out, before any simulation, and writes nothing."""
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    args = {
        "run": ["run", "free_motion_low", "--duration", "0.01"],
        "force-loop": ["force-loop", "force_stationary", "--no-probe"],
        "reproduce": ["reproduce", "--duration-scale", "0.01", "--no-ablation"],
        "bench": ["bench", "--quick", "--only", "free_motion_low"],
        "sweep": ["sweep", "free_motion_low", "--vary", "gains.wn=40,45", "--duration", "0.01"],
    }[command]
    outs = [blocker / "sub"] + ([Path("/proc/mobile-osf-test")] if Path("/proc").is_dir() else [])
    for out in outs:
        result = cli(*args, "--out", str(out))
        assert result.returncode == 2, (out, result.stderr)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and "--out" in lines[0], result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]
