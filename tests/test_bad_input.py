"""Tests for the bad input of issue 12 that the field ranges cannot catch: each names what
the command line does with it. Bad input is one line on stderr naming the bad thing and
what is valid, exit code 2, nothing written; a valid but ineffective setting is a warning.
Most cases call ``cli.main`` in this process (same code, no interpreter start-up); those
that need the real process (exit of argparse, a simulation) run it as the user does."""

import shutil
from pathlib import Path

import pytest
from cli_runner import cli

from mobile_osf.diagrams.cli import main, make_parser
from mobile_osf.diagrams.experiment import MAX_START_PENETRATION_M, make_experiment
from mobile_osf.diagrams.run import build_scenario
from mobile_osf.diagrams.scenario import ScenarioError, load_scenario
from mobile_osf.diagrams.sweep import parse_vary, yaml_value


def refused(capsys, *args: str) -> str:
    """Runs ``mobile-osf ARGS`` in this process; asserts exit 2, nothing on stdout and one
    stderr line; returns that line."""
    code = main(list(args))
    out, err = capsys.readouterr()
    assert code == 2, out + err
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("mobile-osf: error: ")
    return lines[0]


def write(path: Path, data: bytes) -> str:
    path.write_bytes(data)
    return str(path)


# Scenario files: (bytes, what the line must say). Run with graph and with run: neither
# writes anything.
BAD_FILES = {
    "empty": (b"", "is empty"),
    "only whitespace": (b"\n  \n", "is empty"),
    "only comments": (b"# gains: {wn: 40.0}\n", "is empty (nothing but comments)"),
    "invalid UTF-8": (b"gains: {wn: 4\xff0.0}\n", "is not UTF-8 text: byte 0xff at offset 13 "
                      "(line 1)"),
    "Latin-1 on line 2": (b"gains: {wn: 40.0}\nname: caf\xe9\n", "byte 0xe9 at offset 27 "
                          "(line 2)"),
    "tag on a sequence": (
        b"gains: !!python/object:os.system [echo hi]\n",
        "YAML tags are not allowed, got '!!python/object:os.system' (line 1)",
    ),
    "local tag": (b"gains:\n  wn: !Foo 3\n", "YAML tags are not allowed, got '!Foo' (line 2)"),
    "syntax error": (b"gains: {wn: [1, 2\n", "expected ',' or ']'"),
    "a list": (b"[]\n", "must be a mapping of fields (e.g. gains: {wn: 40.0}), got a YAML list"),
    "a number": (b"5\n", "must be a mapping of fields (e.g. gains: {wn: 40.0}), got a YAML single"),
}  # fmt: skip


@pytest.mark.parametrize("command", ["graph", "run"])
@pytest.mark.parametrize("case", list(BAD_FILES))
def test_a_bad_scenario_file_is_named_on_one_line(case, command, tmp_path, capsys):
    """An empty file, invalid UTF-8 (with the byte's offset and line), a YAML tag or a
    syntax error: one line naming the file and what is wrong, exit 2, nothing written."""
    data, expected = BAD_FILES[case]
    path = write(tmp_path / "s.yaml", data)
    out = tmp_path / "out"
    line = refused(capsys, command, "free_motion_low", "--scenario-file", path, "--out", str(out))
    assert f"scenario file {path!r}" in line and expected in line
    assert not out.exists()


def test_a_directory_as_scenario_file_is_called_a_directory(tmp_path, capsys):
    """A folder given as --scenario-file is 'a directory', not 'does not exist'; a missing
    file still 'does not exist'; a device is 'not a regular file'."""
    line = refused(capsys, "graph", "free_motion_low", "--scenario-file", str(tmp_path))
    assert line.endswith(f"--scenario-file {str(tmp_path)!r} is a directory, not a YAML file")
    missing = str(tmp_path / "none.yaml")
    line = refused(capsys, "graph", "free_motion_low", "--scenario-file", missing)
    assert "does not exist" in line
    if Path("/dev/null").exists():
        line = refused(capsys, "graph", "free_motion_low", "--scenario-file", "/dev/null")
        assert "'/dev/null' is not a regular file" in line


def test_a_yaml_tag_is_refused_before_anything_is_constructed(tmp_path, capsys):
    """A tag that would run a command if it were constructed (PyYAML's unsafe loader) is
    refused from a file, --set and --vary alike, and the command never runs."""
    marker = tmp_path / "constructed"
    apply = f"!!python/object/apply:os.system ['touch {marker}']"
    path = write(tmp_path / "s.yaml", f"gains: {apply}\n".encode())
    out = str(tmp_path / "out")
    for args in (
        ["run", "free_motion_low", "--scenario-file", path],
        ["run", "free_motion_low", "--set", f"gains={apply}"],
        ["sweep", "free_motion_low", "--vary", f"gains.wn=40,{apply}"],
    ):
        line = refused(capsys, *args, "--out", out)
        assert "YAML tags are not allowed, got '!!python/object/apply:os.system'" in line
    with pytest.raises(ScenarioError, match="YAML tags are not allowed"):
        load_scenario(data="gains: !!python/object/new:dict {}")
    assert not marker.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.yaml"]


def test_exponent_notation_is_a_number_in_a_file_too(tmp_path):
    """4.5e1, 1e3 and 5e-3 (YAML 1.1 text, which Drake's typed loader reads as numbers) are
    numbers in a scenario file as on --set and --vary, in lists too; an integer field says
    to write it without an exponent and a quoted number says it is quoted."""
    path = write(
        tmp_path / "s.yaml",
        b"gains: {wn: 4.5e1, kv_force: 1e2}\nplant: {penetration_allowance: 2e-3}\n"
        b"force_sensor: {noise_std: [0, 0, 0, 2e-1, 0.2, 5E-1]}\n",
    )
    scenario = build_scenario("free_motion_low", scenario_file=path)
    assert scenario.gains.wn == 45.0 and scenario.gains.kv_force == 100.0
    assert scenario.plant.penetration_allowance == 0.002
    assert scenario.force_sensor.noise_std == [0.0, 0.0, 0.0, 0.2, 0.2, 0.5]
    assert build_scenario("free_motion_low", overrides=["gains.wn=4.5e1"]).gains.wn == 45.0
    assert yaml_value("1e2") == 100.0 and yaml_value("[5e-3, 1]") == [0.005, 1]
    with pytest.raises(ScenarioError, match="lists '100' twice"):
        parse_vary("gains.wn=1e2,100")
    with pytest.raises(ScenarioError, match=r"odometry\.seed must be an integer .* got '1e3' "
                       r"\(write it without an exponent\)"):  # fmt: skip
        load_scenario(data="odometry: {seed: 1e3}")
    with pytest.raises(ScenarioError, match=r"gains\.wn must be a number .* \(quoted text"):
        load_scenario(data="gains: {wn: '45'}")


def test_a_start_inside_a_surface_is_refused_with_its_depth(tmp_path, capsys):
    """The pad started 2 cm into the table (a 298 N impact at t = 0) or 1 cm into the
    canopy is refused before simulating, with the depth in mm and the surface; resting on
    the surface (less than half a millimetre in) is a valid start."""
    out = tmp_path / "out"
    line = refused(
        capsys, "run", "force_stationary", "--set", "task.p0_W=[0,-0.25,0.6]", "--out", str(out)
    )
    assert "the tool starts 19.9 mm inside table::top (at task.p0_W = [0.0, -0.25, 0.6]" in line
    assert f"at most {MAX_START_PENETRATION_M * 1e3:g} mm in" in line
    assert not out.exists()
    canopy = build_scenario("polish_stationary", overrides=["task.p0_W=[0,0,0.84]"])
    with pytest.raises(ScenarioError, match=r"9\.9 mm inside canopy::dome"):
        make_experiment(canopy)
    # 0.2 mm into the table: the pad resting on it.
    make_experiment(build_scenario("force_stationary", overrides=["task.p0_W=[0,-0.25,0.6198]"]))


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["station", "--duration", "1e308"], "--duration must be in (0, 86400] s"),
        (["run", "free_motion_low", "--duration", "86401"], "--duration must be in (0, 86400] s"),
        (
            ["sweep", "free_motion_low", "--vary", "gains.wn=40,45", "--duration", "1e308"],
            "--duration must be in (0, 86400] s",
        ),
        (
            ["reproduce", "--only", "free_motion_high", "--ablation-duration", "1e308"],
            "--ablation-duration must be in (0, 86400] s",
        ),
        (
            ["reproduce", "--only", "free_motion_high", "--duration-scale", "1e308"],
            "--duration-scale 1e+308 makes free_motion_high inf s long",
        ),
        (
            ["run", "free_motion_low", "--duration", "1e-300"],
            "duration_s must be at least one torque tick (gains.period_s 0.001 s), got 1e-300",
        ),
    ],
)
def test_every_duration_is_bounded(args, expected, tmp_path, capsys):
    """Every option that sets a simulated time is held to duration_s's range (a day), and
    the line names the option given, before anything runs or is written."""
    out = tmp_path / "out"
    extra = [] if args[0] == "station" else ["--out", str(out)]
    assert expected in refused(capsys, *args, *extra)
    assert not out.exists()


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz 'dot' is not installed")
def test_graph_out_writes_the_format_its_suffix_names(tmp_path, capsys):
    """``graph --out x.png`` writes the PNG x.png (and the source x.dot beside it), not
    x.png.dot and x.png.svg; .pdf likewise; an existing folder gets NAME.dot and NAME.svg."""
    for suffix, magic in ((".png", b"\x89PNG"), (".pdf", b"%PDF")):
        target = tmp_path / f"x{suffix}"
        assert main(["graph", "free_motion_low", "--out", str(target)]) == 0
        assert target.read_bytes().startswith(magic)
        assert "digraph" in (tmp_path / "x.dot").read_text()
    folder = tmp_path / "graphs"
    folder.mkdir()
    assert main(["graph", "free_motion_low", "--out", str(folder)]) == 0
    names = sorted(p.name for p in folder.iterdir())
    assert names == ["free_motion_low.dot", "free_motion_low.svg"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["graphs", "x.dot", "x.pdf", "x.png"]
    # A folder that does not exist yet, written with a trailing slash, is created.
    assert main(["graph", "free_motion_low", "--out", str(tmp_path / "new") + "/"]) == 0
    assert (tmp_path / "new" / "free_motion_low.dot").is_file()
    capsys.readouterr()


def test_an_integer_field_given_an_integral_float_says_how_to_write_it(capsys):
    """--set base_drive.seed=1e3 reads as 1000.0: the message says to write an integer."""
    line = refused(capsys, "run", "force_stationary", "--set", "base_drive.seed=1e3")
    assert "base_drive.seed must be an integer" in line and "no exponent" in line


def test_graph_out_with_another_suffix_or_unwritable_is_refused(tmp_path, capsys):
    """An --out suffix graph cannot write (x.jpg) is one line listing the ones it can; an
    --out that cannot be written (under a file, in /proc) is refused before any work."""
    line = refused(capsys, "graph", "free_motion_low", "--out", str(tmp_path / "x.jpg"))
    assert "a graph is written as .dot, .svg, .png, .pdf" in line and "not .jpg" in line
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    outs = [blocker / "g.dot"]
    if Path("/proc").is_dir():
        outs.append(Path("/proc/mobile-osf/g.dot"))
    for out in outs:
        assert "--out" in refused(capsys, "graph", "free_motion_low", "--out", str(out))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


@pytest.mark.parametrize("command", ["reproduce", "bench"])
def test_only_takes_several_names_after_one_flag_or_repeated(command):
    """``--only A B`` and ``--only A --only B`` mean the same on reproduce and bench."""
    parser = make_parser()
    assert parser.parse_args([command, "--only", "a", "b"]).only == ["a", "b"]
    assert parser.parse_args([command, "--only", "a", "--only", "b"]).only == ["a", "b"]


def test_an_ineffective_setting_and_a_force_task_without_contact_are_warnings(tmp_path):
    """still_base_law=full with a moving base is a warning before the run (a layer may set
    it for a still base), and a force task whose pad never touched the surface is a warning
    after it: the run still succeeds with status ok and writes its results."""
    out = tmp_path / "out"
    result = cli(
        "run", "force_stationary", "--set", "move_base=true", "--set", "still_base_law=full",
        "--duration", "0.05", "--out", str(out), "--quiet", "--no-figure",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    warnings = [line for line in result.stderr.splitlines() if "warning" in line]
    assert warnings == [
        "mobile-osf: warning: still_base_law=full has no effect with move_base true (a moving "
        "base always runs the 9-joint law); it applies only with move_base false",
        "mobile-osf: warning: force_stationary: the pad never touched the surface in 0.05 s "
        "(first_contact_s is null): the force task never started and its force metrics are "
        "empty",
    ]
    assert '"status": "ok"' in (out / "force_stationary" / "metrics.json").read_text()


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["run", "free_motion_low", "--duration", "abc"], "mobile-osf run: error: argument "
         "--duration: invalid float value: 'abc' (see mobile-osf run --help)"),
        (["run"], "mobile-osf run: error: the following arguments are required: NAME"),
        (["run", "free_motion_low", "--bogus"], "unrecognized arguments: --bogus"),
        (["reproduce", "--only"], "argument --only: expected at least one argument"),
        ([], "mobile-osf: error: the following arguments are required: COMMAND"),
        (["no-such-command"], "invalid choice: 'no-such-command'"),
    ],
)  # fmt: skip
def test_usage_errors_are_one_line_too(args, expected):
    """argparse's own errors are one line (the usage is in --help), exit 2, as the
    README says of all bad input."""
    result = cli(*args)
    assert result.returncode == 2
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert expected in lines[0]


def _metrics(**values):
    base = {
        "status": "ok",
        "first_contact_s": 1.0,
        "contact_lost_true_s": 0.0,
        "torque_peak_fraction": [0.4] * 6,
    }
    return {**base, **values}


def test_a_false_contact_and_a_torque_past_its_limit_are_warnings():
    """run_warnings, on a force scenario's metrics: none for a good run; the plant's contact
    force below 0.1 N for over half the force window (the controller's flag read something
    else as contact) is one line naming the times; a command past a joint's limit is one
    line naming the joint; a run that stopped says nothing more (its status says it)."""
    from mobile_osf.diagrams.run import build_scenario, run_warnings

    scenario = build_scenario("polish_moving", duration_s=12.0)  # force window 10 s
    assert run_warnings(scenario, _metrics()) == []
    assert run_warnings(scenario, _metrics(contact_lost_true_s=4.0)) == []
    (false_contact,) = run_warnings(scenario, _metrics(contact_lost_true_s=9.5))
    assert "below 0.1 N for 9.5 s of the 10 s force window" in false_contact
    (torque,) = run_warnings(scenario, _metrics(torque_peak_fraction=[0.4, 0.3, 2.5, 0, 0, 0]))
    assert "2.50x joint 3's effort limit" in torque
    assert run_warnings(scenario, _metrics(status="stopped", contact_lost_true_s=9.5)) == []


def test_settings_that_do_nothing_here_are_warnings():
    """k_anchor outside facing mode, a map updated faster than the plant steps, and a
    scene mesh hint in a scene with nothing meshed from a hint (the table's box) are valid
    but do nothing more: one warning line each, none for the built-in scenarios."""
    from mobile_osf.diagrams.run import build_scenario, setting_warnings

    assert setting_warnings(build_scenario("polish_moving")) == []
    assert setting_warnings(build_scenario("free_motion_high")) == []
    (anchor,) = setting_warnings(
        build_scenario("free_motion_high", overrides=["posture.k_anchor=0.5"])
    )
    assert "posture.k_anchor=0.5 has no effect in posture mode 'ellipse'" in anchor
    (period,) = setting_warnings(
        build_scenario(
            "polish_moving", overrides=["coverage.enabled=true", "coverage.period_s=0.0005"]
        )
    )
    assert "coverage.period_s=0.0005 is shorter than the plant's step" in period
    hint = "contact_mesh.scene_resolution_hint_m=0.05"
    (table,) = setting_warnings(build_scenario("force_moving", overrides=[hint]))
    assert f"{hint} has no effect in scene 'table'" in table and "'canopy'" in table
    assert setting_warnings(build_scenario("polish_moving", overrides=[hint])) == []


def test_an_empty_out_and_an_edge_rule_out_of_order_are_refused(tmp_path, capsys, monkeypatch):
    """``--out ''`` would write into the current folder: refused, nothing written there; the
    edge rule's bounds out of order name both fields and both values."""
    monkeypatch.chdir(tmp_path)
    line = refused(capsys, "run", "free_motion_low", "--out", "")
    assert "--out must name a folder, got ''" in line
    assert list(tmp_path.iterdir()) == []
    line = refused(capsys, "run", "force_stationary", "--set", "gains.edge_end=0.5", "--out", "x")
    assert "gains.edge_start must be < edge_end: got edge_start 0.7 and edge_end 0.5" in line
