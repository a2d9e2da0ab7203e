"""Tests for ``mobile-osf bench`` (diagrams/bench.py), run as the user runs it. No timing is
asserted (the machine decides those): only that the quick bench produces every figure, in
the documented shape, finite and positive, and that the plant-alone run presses the same
contact as the full diagram."""

import json
import math
import shutil
import subprocess
from dataclasses import replace

import pytest
from cli_runner import cli

from mobile_osf.diagrams.bench import SYSTEMS, TARGETS, update_callback
from mobile_osf.diagrams.experiment import make_experiment
from mobile_osf.diagrams.run import build_scenario

# One free-motion scenario (no contact) and one in contact, to keep the test short.
NAMES = ("free_motion_low", "polish_stationary")
# A setting applied to both (bench --set): a finer pad mesh, so the contact scenario's
# bench.json shows whether its process ran with it (more contact faces).
FINE_PAD = "contact_mesh.tool_resolution_hint_m=0.01"


def positive(value) -> bool:
    return isinstance(value, int | float) and math.isfinite(value) and value > 0


@pytest.fixture(scope="module")
def quick_bench(tmp_path_factory) -> tuple[subprocess.CompletedProcess, dict]:
    out = tmp_path_factory.mktemp("bench")
    result = cli(
        "bench", "--quick", "--quiet", "--out", str(out), "--only", *NAMES, "--set", FINE_PAD
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    return result, json.loads((out / "bench.json").read_text())


def test_quick_bench_writes_every_figure_finite_and_positive(quick_bench):
    """bench.json has each figure of the issue for every scenario and system asked for."""
    _, data = quick_bench
    for key in ("realtime_factor", "diagram_over_plant", "peak_rss_mib"):
        assert set(data[key]) == set(NAMES), key
        assert all(positive(v) for v in data[key].values()), (key, data[key])
    for key in ("tick_us", "floor_us", "tick_over_floor"):
        # The built-in scenarios run the paper hardware: the XR4000's drive, not the servo.
        assert set(data[key]) == set(SYSTEMS) - {"BaseVelocityServo"}, key
    for system, tick in data["tick_us"].items():
        assert set(tick) == {"median", "p95"}
        assert positive(tick["median"]) and positive(tick["p95"]), system
        assert tick["p95"] >= tick["median"], system
        assert positive(data["floor_us"][system]), system
        assert positive(data["tick_over_floor"][system]), system
        assert data["floor_contains"][system], system
    for name in NAMES:
        force = data["contact_force_N"][name]
        assert set(force) == {"start", "diagram", "plant"}
        assert all(math.isfinite(v) and v >= 0 for v in force.values()), (name, force)
    settings = data["settings"]
    assert settings["quick"] is True and settings["scenarios"] == list(NAMES)
    for key in ("warm_s", "span_s", "repeats", "ticks"):
        assert positive(settings[key]), key
    assert data["machine"]["cpu_count"] >= 1 and data["date"]


def test_quick_bench_reports_each_target_with_a_verdict(quick_bench):
    """Every target that applies to the scenarios run is listed with its value and verdict,
    in bench.json and in the printed table."""
    result, data = quick_bench
    checked = {(t["figure"], t["key"]) for t in data["targets"]}
    for target in TARGETS:
        keys = NAMES if target.key == "*" else [target.key]
        for key in keys:
            if key in data[target.figure]:
                assert (target.figure, key) in checked
    for t in data["targets"]:
        assert isinstance(t["pass"], bool) and math.isfinite(t["value"])
    assert "PASS" in result.stdout or "MISS" in result.stdout
    for name in (*NAMES, *SYSTEMS):
        assert name in result.stdout


def test_plant_alone_presses_the_same_contact(quick_bench):
    """The plant-alone run (arm on the plant's PD, fed the OSF torque) ends pressing the
    canopy like the full diagram (within 30 %), and touches nothing in free motion."""
    _, data = quick_bench
    polish = data["contact_force_N"]["polish_stationary"]
    assert polish["diagram"] > 1.0
    assert abs(polish["plant"] - polish["diagram"]) <= 0.3 * polish["diagram"], polish
    assert set(data["contact_force_N"]["free_motion_low"].values()) == {0.0}


def test_bench_set_reaches_each_scenarios_process(quick_bench):
    """bench --set applies to the scenario each measuring process builds: with the finer
    pad the contact at the end of the warm-up has far more faces than the model file's pad
    gives at the same time of the same run (about 1.8 times: 0.01 against 0.02 m), and
    bench.json and the printed table name the setting."""
    from pydrake.systems.analysis import Simulator

    from mobile_osf.diagrams.experiment import initialize_context
    from mobile_osf.diagrams.station import contact_summary

    result, data = quick_bench
    assert data["settings"]["overrides"] == [FINE_PAD]
    assert f"settings: --set {FINE_PAD}" in result.stdout
    experiment = make_experiment(build_scenario("polish_stationary"))
    simulator = Simulator(experiment.diagram)
    initialize_context(experiment, simulator.get_mutable_context())
    simulator.AdvanceTo(data["settings"]["warm_s"])
    plant = experiment.plant
    _, faces_model_pad, _ = contact_summary(
        plant, plant.GetMyContextFromRoot(simulator.get_context())
    )
    faces_fine_pad = data["by_scenario"]["polish_stationary"]["contact_faces"]["start"]
    assert faces_model_pad > 10 and faces_fine_pad > 1.4 * faces_model_pad, (
        faces_fine_pad,
        faces_model_pad,
    )


def test_bench_times_the_update_callback_each_system_registered():
    """update_callback finds the method given to DeclarePeriodicDiscreteUpdateEvent, for
    every system of either hardware profile."""
    found = set()
    for hardware in ("ideal", "paper"):
        scenario = build_scenario("free_motion_low", overrides=[f"hardware={hardware}"])
        diagram = make_experiment(scenario).diagram
        for label, subsystem in SYSTEMS.items():
            if not diagram.HasSubsystemNamed(subsystem):
                continue
            system = diagram.GetSubsystemByName(subsystem)
            callback = update_callback(system)
            assert callback.__self__ is system
            assert callable(callback)
            found.add(label)
    assert found == set(SYSTEMS)


@pytest.mark.parametrize(
    "args, message",
    [
        (("--only", "nope"), "unknown scenario 'nope'"),
        (
            ("--only", "polish_moving", "--set", "contact_mesh.scene_resolution_hint_m=2"),
            "contact_mesh.scene_resolution_hint_m must be in [0, 1] m (0: the model file's, "
            "else at least 0.025), got 2.0",
        ),
        (("--instructions", "--set", "gains.wn=-1"), "gains.wn"),
        (("--set", "duration_s=0.5"), "bench --set duration_s has no effect"),
    ],
)
def test_bench_rejects_bad_input_on_one_line(tmp_path, args, message):
    """Bad input (an unknown scenario, a --set out of range, for the timing and the
    instruction bench alike): exit 2, one line naming it, nothing written."""
    result = cli("bench", "--quick" if "--instructions" not in args else "--quiet",
                 "--out", str(tmp_path / "b"), *args)  # fmt: skip
    assert result.returncode == 2, result.stderr
    assert result.stderr.count("\n") == 1 and message in result.stderr, result.stderr
    assert not (tmp_path / "b").exists()


@pytest.mark.skipif(
    shutil.which("valgrind") is None or shutil.which("callgrind_control") is None,
    reason="valgrind not installed (.ci/run installs it)",
)
def test_instruction_count_is_repeatable_and_the_plants_size():
    """bench --instructions counts the span alone: two counts of the same span agree to
    2 % (the build, inputs and hash seed fixed; seen: 0.8 % apart over 10 steps, 0.007 %
    over 20), and the plant alone's count per step is of the size a 1 ms PUMA step takes
    (0.3-3 M instructions), so neither the warm-up nor the interpreter's start is in it."""
    from concurrent.futures import ThreadPoolExecutor

    from mobile_osf.diagrams.instructions import count

    span_s = 0.02

    def one(_) -> int:
        return count("free_motion_low", "plant", warm_s=0.05, span_s=span_s)

    with ThreadPoolExecutor(2) as pool:
        counts = list(pool.map(one, [0, 1]))
    assert abs(counts[0] - counts[1]) <= 0.02 * counts[0], counts
    per_step = counts[0] / (span_s / 1e-3)
    assert 3e5 < per_step < 3e6, per_step


def test_instructions_without_valgrind_fail_on_one_line(tmp_path):
    """No valgrind on the PATH: exit 1, one line naming it and the package to install."""
    result = cli(
        "bench", "--instructions", "--quiet", "--out", str(tmp_path / "i"), "--only",
        "free_motion_low", env={"PATH": str(tmp_path)},
    )  # fmt: skip
    assert result.returncode == 1, result.stderr
    assert result.stderr.count("\n") == 1 and "valgrind not found" in result.stderr
    assert "apt-get install valgrind" in result.stderr
    assert not (tmp_path / "i").exists()


def test_instructions_refuse_quick_on_one_line(tmp_path):
    """--quick has no meaning for --instructions (fixed span): exit 2, one line, nothing
    written."""
    result = cli("bench", "--instructions", "--quick", "--out", str(tmp_path / "i"))
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "--quick does not apply" in result.stderr
    assert not (tmp_path / "i").exists()


def test_instruction_count_passes_the_overrides_to_the_counted_child(monkeypatch):
    """bench --instructions --set reaches the process valgrind counts: count() puts the
    overrides on the child's command line, and the child's argument parsing hands them to
    the scenario it builds (checked without valgrind: the command is captured, and the
    child's entry point is called with a stand-in for the run)."""
    from mobile_osf.diagrams import instructions

    commands = []

    class Captured(Exception):
        pass

    def popen(command, **_):
        commands.append(command)
        raise Captured

    monkeypatch.setattr(instructions.shutil, "which", lambda tool: f"/usr/bin/{tool}")
    monkeypatch.setattr(instructions.subprocess, "Popen", popen)
    overrides = ["contact_mesh.tool_resolution_hint_m=0.04", "gains.wn=40"]
    with pytest.raises(Captured):
        instructions.count("polish_moving", "plant", overrides=overrides)
    (command,) = commands
    child_args = command[command.index("--child") :]
    assert child_args[0] == "--child" and child_args[-2:] == overrides
    seen = []
    monkeypatch.setattr(instructions, "_child", lambda *args: seen.append(args))
    assert instructions.main(child_args) == 0
    (args,) = seen
    assert args[:2] == ("polish_moving", "plant") and list(args[-1]) == overrides


def test_run_bench_measures_the_start_up_without_the_overrides(monkeypatch, tmp_path):
    """bench --set applies to the benched scenarios' processes, not to the start-up figure
    (free_motion_low as built: a setting valid for a benched Panda, its q0, need not be
    valid there, and it would fail only after the whole bench had run)."""
    from mobile_osf.diagrams import bench

    calls = {}
    monkeypatch.setattr(
        bench, "_run_child", lambda name, settings: calls.setdefault("child", settings)
    )
    monkeypatch.setattr(
        bench, "measure_startup", lambda *a, **k: calls.setdefault("startup", (a, k))
    )
    monkeypatch.setattr(bench, "merge", lambda *a, **k: {})
    overrides = ("contact_mesh.tool_resolution_hint_m=0.04",)
    settings = replace(bench.QUICK_SETTINGS, overrides=overrides)
    bench.run_bench(names=["polish_moving"], settings=settings, out_dir=None, progress=False)
    assert calls["child"].overrides == overrides
    assert calls["startup"] == ((), {})


def test_bench_warns_of_a_scene_hint_that_does_nothing(tmp_path):
    """A --set that is valid but does nothing in a benched scenario (the scene's mesh hint
    on the table's box) is a warning line before the bench starts (here the instruction
    bench, stopped at once by a PATH without valgrind)."""
    result = cli(
        "bench", "--instructions", "--quiet", "--out", str(tmp_path / "i"), "--only",
        "force_stationary", "--set", "contact_mesh.scene_resolution_hint_m=0.05",
        env={"PATH": str(tmp_path)},
    )  # fmt: skip
    warning, error = result.stderr.splitlines()
    assert warning.startswith("mobile-osf: warning: contact_mesh.scene_resolution_hint_m=0.05")
    assert "has no effect in scene 'table'" in warning and "valgrind not found" in error
