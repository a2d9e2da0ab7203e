"""``mobile-osf``: the command line. Each subcommand is a keyword-only function that tests (and
other programs) can call; :func:`main` only parses arguments and maps errors to exit codes.

Exit codes: 0 done (``bench`` too when targets are missed: they are reported, not enforced);
1 a simulation stopped early (non-finite state) or a benchmark measurement failed; 2 bad
input (unknown
scenario, bad ``--set``, out-of-range value, missing file) or a usage error. Bad input is
reported as one line ``mobile-osf: error: <message>`` on stderr (argparse's usage errors as
one line ``mobile-osf COMMAND: error: <message> (see mobile-osf COMMAND --help)``), and
nothing is written. A setting that is valid but does nothing, or a force run that never
made contact, is a ``mobile-osf: warning:`` line; the exit code is unchanged.
"""

import argparse
import contextlib
import json
import math
import os
import shlex
import shutil
import sys
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import replace
from pathlib import Path
from typing import NoReturn

from pydrake.geometry import Meshcat, MeshcatParams

from mobile_osf.controllers.checks import check_value, format_number, range_of, walk_fields
from mobile_osf.diagrams.experiment import make_experiment
from mobile_osf.diagrams.graph import RENDERED_FORMATS, write_graph
from mobile_osf.diagrams.run import (
    RunResult,
    batch_scenario_names,
    build_scenario,
    override_keys,
    run,
    run_warnings,
    scenario_names,
    setting_warnings,
)
from mobile_osf.diagrams.scenario import Scenario, ScenarioError
from mobile_osf.diagrams.study import executor
from mobile_osf.diagrams.sweep import MAX_RUNS as SWEEP_MAX_RUNS
from mobile_osf.diagrams.sweep import format_table, plan_sweep, run_sweep

PROG = "mobile-osf"

# --workers: dask worker processes on this machine; past this it is a typo.
MAX_WORKERS = 1024

# One line per built-in scenario: SPEC section 4, column "what"; then ours (not the paper's).
DESCRIPTIONS = {
    "free_motion_low": "free motion: tool held still in the world while the base drives a "
    "40 x 14 cm ellipse through the null space, one ellipse in 30 s",
    "free_motion_high": "free motion: the same, one ellipse in 10 s",
    "force_stationary": "force control: push down on the table, 20 N / 15 N square wave "
    "switching every 2 s, other 5 DOF hold position; base still",
    "force_moving": "force control: the same, the base on the 30 s ellipse through the null space",
    "polish_stationary": "polishing: 10 N along tool Z into the unknown canopy, zero moments "
    "about tool X/Y, sinusoidal strokes; base still",
    "polish_moving": "polishing: the same strokes with the base free, moved only by the law "
    "(Jbar dx and the facing potential on PUMA joint 1, the paper's eq. 9)",
    "polish_sweep": "ours, not the paper's: polishing along a scripted 1 m sweep of the "
    "canopy, the base driven along it through the null space and facing the tool",
    "free_motion_panda": "ours, not the paper's: the second robot (a Panda-class 7-DOF arm "
    "on a Ridgeback-class base), free_motion_low's task, the tool held still while the base "
    "drives the ellipse",
    "polish_moving_panda": "ours, not the paper's: the second robot, polish_moving's strokes "
    "on the canopy's flank, the base free under the facing potential on Panda joint 1",
    "polish_sweep_panda": "ours, not the paper's: the second robot, polish_sweep's 1 m sweep "
    "along the canopy's flank, the base carrying the arm",
    "polish_sweep_rail": "ours, not the paper's: the PUMA on a 1-DOF linear rail (a polishing "
    "cell's 7th axis), polish_sweep's 1 m sweep along the canopy, the rail carrying the arm",
    "polish_canopy": "ours, not the paper's: polishing the whole canopy along a coverage path "
    "planned from its footprint, the base carrying the arm beside the strokes and around the "
    "canopy (long: make canopy)",
}

# The key metrics `run` prints after a run (metrics.json holds them all).
SUMMARY_KEYS = (
    "position_error_max_m",
    "position_error_true_max_m",
    "motion_error_max_m",
    "motion_error_true_max_m",
    "force_error_max_N",
    "force_error_rms_N",
    "torque_peak_fraction",
    "realtime_factor",
    "status",
)


class InputError(Exception):
    """Bad input found before anything ran or was written (exit code 2)."""


@contextlib.contextmanager
def _checking_input() -> Iterator[None]:
    """Turns the validation errors raised inside the block into :class:`InputError`."""
    try:
        yield
    except (ScenarioError, ValueError) as e:
        raise InputError(str(e)) from None


def _check_out_folder(out_dir: str | Path, *names: str) -> None:
    """``out_dir`` (and ``out_dir/name`` for each name) must be folders or not exist yet;
    checked before anything runs, so a bad --out costs no simulation."""
    if not str(out_dir).strip():
        raise ScenarioError("--out must name a folder, got ''")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ScenarioError(f"--out {str(out_dir)!r} exists and is not a folder")
    # The folder, or the nearest part of its path that exists, must be a folder this
    # process can write in: otherwise the run would fail only when it writes, at its end.
    existing = out.absolute()
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise ScenarioError(
            f"--out {str(out_dir)!r} cannot be created: {str(existing)!r} is a file"
        )
    # A real try, removed at once (permission bits do not tell for root, or for /proc).
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".mobile-osf-check-", dir=existing))
    except OSError as e:
        raise ScenarioError(
            f"--out {str(out_dir)!r} cannot be written: {e.strerror} in {str(existing)!r}"
        ) from None
    for name in names:
        target = out / name
        if target.exists() and not target.is_dir():
            raise ScenarioError(f"{str(target)!r} exists and is not a folder")


def _one_line(text: str) -> str:
    return " ".join(text.split()) or "invalid input"


def _fmt(value: object) -> str:
    if value is None:
        return "n/a"
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list):
        return ", ".join(_fmt(v) for v in value)
    return str(value)


def _check_duration(duration_s: float | None) -> None:
    """--duration within the range declared for Scenario.duration_s."""
    if duration_s is not None:
        message = check_value("--duration", duration_s, float, range_of(Scenario, "duration_s"))
        if message is not None:
            raise ScenarioError(message)


def _warn(*scenarios: Scenario) -> None:
    """Prints each setting that is valid but does nothing (setting_warnings) once, on
    stderr; the command goes on."""
    seen: set[str] = set()
    for scenario in scenarios:
        for message in setting_warnings(scenario):
            if message not in seen:
                seen.add(message)
                print(f"{PROG}: warning: {message}", file=sys.stderr, flush=True)


def _warn_after_run(scenario: Scenario, metrics: dict, label: str | None = None) -> None:
    """A finished run's warnings (run_warnings: a force task that never made contact)."""
    for message in run_warnings(scenario, metrics, label):
        print(f"{PROG}: warning: {message}", file=sys.stderr, flush=True)


def _validate(scenario: Scenario) -> None:
    """Everything make_experiment checks (ranges, IK reach, the diagram's wiring); it works
    on a copy, so the scenario that runs is exactly the one given."""
    make_experiment(scenario)


def make_meshcat(port: int | None) -> Meshcat:
    """A Meshcat server on localhost: ``port`` None picks the first free port from 7000,
    0 lets the OS choose."""
    params = MeshcatParams(host="localhost")
    if port is not None:
        params.port = port
    try:
        return Meshcat(params)
    except RuntimeError as e:  # the port is taken
        raise InputError(f"cannot start Meshcat on port {port}: {e}") from None


def _wait_for_enter(wait: bool) -> None:
    """Keeps the Meshcat server alive until Enter, when there is someone to press it."""
    if not wait or not sys.stdin.isatty():
        return
    with contextlib.suppress(EOFError, KeyboardInterrupt):
        input("Press Enter to exit (the Meshcat view closes with this program) ...")


def station(*, duration_s: float, meshcat: bool, port: int | None, wait: bool) -> int:
    """The robot and scene held passively at the default pose; prints what it measured."""
    from mobile_osf.diagrams.station_demo import run_station_demo

    with _checking_input():
        _check_duration(duration_s)
        scenario = Scenario()
        scenario.name = "station"
        scenario.duration_s = duration_s
    viewer = make_meshcat(port) if meshcat else None
    if viewer is not None:
        print(f"meshcat: {viewer.web_url()}", flush=True)
    summary = run_station_demo(scenario=scenario, duration_s=duration_s, meshcat=viewer)
    p = summary.tool_position_W
    rate = summary.duration_s / summary.wall_s if summary.wall_s > 0 else float("inf")
    print(
        f"station: {summary.duration_s:.3g} s simulated in {summary.wall_s:.3g} s wall "
        f"({rate:.3g}x real time)"
    )
    print(f"  tool tip (world): x = {p[0]:.4f} m, y = {p[1]:.4f} m, z = {p[2]:.4f} m")
    print(f"  contact force:    {summary.contact_force_N:.3f} N")
    print(f"  contact faces:    {summary.num_contact_faces} (hydroelastic)")
    if viewer is not None:
        print(f"meshcat: {viewer.web_url()} (the run is recorded: use the Animation controls)")
        _wait_for_enter(wait)
    return 0


def print_summary(result: RunResult) -> None:
    """Where the results went and a short table of the key metrics."""
    if result.out_dir is not None:
        files = sorted(p.name for p in result.out_dir.iterdir())
        print(f"results: {result.out_dir}/ ({', '.join(files)})")
    metrics = result.metrics
    print(
        f"  on {result.scenario.hardware} hardware; *_true_* is the plant's exact state, the "
        "rest what the robot measures"
    )
    if metrics.get("registrations"):
        print(
            "  plus the base re-registered against the part (odometry.registration_*: a "
            "cell's fixture or tracker, not the paper's robot)"
        )
    if result.scenario.base_actuator.mode == "torque":
        print(
            "  base: ideal torque-controlled (base_actuator.mode torque: it takes the OSF's "
            "torques; no drive, no link)"
        )
    rows = []
    for key in SUMMARY_KEYS:
        value = metrics.get(key)
        label = key
        if key in ("position_error_max_m", "position_error_true_max_m"):
            label += " (x, y, z)"
        elif key == "torque_peak_fraction":
            label += " (max)"
            values = [v for v in value or [] if v is not None]
            value = max(values) if values else None
        rows.append((label, _fmt(value)))
    # Only where they apply: the map (coverage.enabled) and the planned path.
    for key in ("coverage_fraction", "dose_cv", "planned_liftoffs", "contact_lost_s"):
        if metrics.get(key) is not None and (
            key != "contact_lost_s" or result.scenario.path.enabled or metrics[key] > 0
        ):
            rows.append((key, _fmt(metrics[key])))
    # The controller's degraded modes, where they happened (README, "The controller's
    # limits"): the edge rule's cut makes a force error by design.
    for key in (
        "edge_rule_fraction_of_ticks",
        "search_bounded_fraction_of_ticks",
        "joint_limit_fraction_of_ticks",
    ):
        if metrics.get(key):
            rows.append((key, _fmt(metrics[key])))
    for r in metrics.get("registrations") or []:
        after = (
            f" -> {1e3 * r['error_after_m']:.1f} mm, {1e3 * r['heading_error_after_rad']:.1f} mrad"
            if r["error_after_m"] is not None
            else ""
        )
        rows.append(
            (
                f"base re-registered at {r['time_s']:.1f} s",
                f"error {1e3 * r['error_before_m']:.1f} mm, "
                f"{1e3 * r['heading_error_before_rad']:.1f} mrad{after}",
            )
        )
    width = max(len(label) for label, _ in rows)
    for label, text in rows:
        print(f"  {label:<{width}}  {text}")
    faults = metrics.get("faults")
    if faults:
        print(
            f"  faults: watchdog trips {faults['watchdog_trips']}, commands lost "
            f"{faults['command_messages_lost']}, messages dropped {faults['messages_dropped']}"
        )
        for event in faults["events"]:
            parts = [f"{event['kind']} {event['start_s']:g}-{event['end_s']:g} s"]
            for what, unit in (("force", "N"), ("motion", "m")):
                during = event.get(f"{what}_error_true_max_{unit}")
                if during is None:
                    continue
                recovery = event.get(f"{what}_recovery_s")
                if recovery is None:
                    back = "not back within its bound"
                elif recovery == 0:
                    back = "within its bound after it"
                else:
                    back = f"back within its bound in {recovery:.3g} s"
                parts.append(f"true {what} error max {during:.3g} {unit} during it, {back}")
            print("    " + "; ".join(parts))


def run_command(
    *,
    name: str,
    scenario_file: str | None = None,
    overrides: Sequence[str] = (),
    duration_s: float | None = None,
    out_dir: str | Path = "out",
    meshcat: bool = False,
    port: int | None = None,
    replay: bool = False,
    figure: bool = True,
    quiet: bool = False,
    wait: bool = True,
) -> int:
    """``mobile-osf run``: one experiment into ``out_dir/<name>/``."""
    with _checking_input():
        _check_duration(duration_s)
        _check_out_folder(out_dir, name)
        scenario = build_scenario(
            name, scenario_file=scenario_file, overrides=list(overrides), duration_s=duration_s
        )
        _validate(scenario)
    _warn(scenario)
    viewer = make_meshcat(port) if meshcat else None
    if viewer is not None:
        print(f"meshcat: {viewer.web_url()}", flush=True)
    result = run(
        scenario=scenario,
        meshcat=viewer,
        out_dir=out_dir,
        replay=replay,
        progress=not quiet,
        figure=figure,
    )
    print_summary(result)
    _warn_after_run(result.scenario, result.metrics)
    if viewer is not None:
        print(f"meshcat: {viewer.web_url()} (the run is recorded: use the Animation controls)")
        _wait_for_enter(wait)
    status = result.metrics.get("status")
    if status != "ok":
        print(f"{PROG}: {name} stopped early: {status}", file=sys.stderr)
        return 1
    return 0


def graph_path(name: str, out: str | Path | None) -> tuple[Path, str, bool]:
    """Where ``graph --out`` writes: (the .dot file, the format rendered beside it, whether
    that render was asked for). ``FILE.dot`` (default ``out/graph/NAME.dot``), a FILE
    without a suffix (FILE.dot) or a folder (an existing one, or FOLDER/ with a trailing
    slash, created: FOLDER/NAME.dot): the .dot and an
    .svg when Graphviz is installed; ``FILE.svg``, ``.png`` or ``.pdf``: that file, which
    needs Graphviz, and FILE.dot beside it. Another suffix is an error."""
    if out is None:
        return Path("out") / "graph" / f"{name}.dot", "svg", False
    path = Path(out)
    # A folder: an existing one, or a new one written with a trailing slash (created).
    if path.is_dir() or str(out).endswith(("/", os.sep)):
        return path / f"{name}.dot", "svg", False
    suffix = path.suffix.lower()
    if suffix == ".dot":
        return path, "svg", False
    if suffix[1:] in RENDERED_FORMATS:
        return path.with_suffix(".dot"), suffix[1:], True
    if suffix:
        formats = ", ".join(f".{f}" for f in ("dot", *RENDERED_FORMATS))
        raise ScenarioError(
            f"--out {str(out)!r}: a graph is written as {formats} (or FILE without a "
            f"suffix: FILE.dot and FILE.svg; or a FOLDER/), not {path.suffix}"
        )
    return path.with_name(path.name + ".dot"), "svg", False


def graph(
    *,
    name: str,
    out: str | Path | None = None,
    scenario_file: str | None = None,
    overrides: Sequence[str] = (),
) -> int:
    """``mobile-osf graph``: the experiment's diagram as Graphviz (and SVG, PNG or PDF with
    ``dot``)."""
    with _checking_input():
        dot_path, fmt, required = graph_path(name, out)
        rendered = dot_path.with_suffix(f".{fmt}")
        if required and shutil.which("dot") is None:
            raise ScenarioError(
                f"--out {str(out)!r} needs Graphviz 'dot' to render {fmt.upper()}: install it "
                f"(apt-get install graphviz), or write the source with --out {dot_path}"
            )
        _check_out_folder(dot_path.parent)
        for path in (dot_path, rendered):
            if path.is_dir():
                raise ScenarioError(f"--out: {str(path)!r} is a folder")
        scenario = build_scenario(name, scenario_file=scenario_file, overrides=list(overrides))
        experiment = make_experiment(scenario)
    _warn(scenario)
    dot_path.parent.mkdir(parents=True, exist_ok=True)
    messages = write_graph(experiment.diagram, dot_path, fmt=fmt, required=required)
    for path in (dot_path, rendered):
        if path.exists():
            print(f"wrote {path}")
    for message in messages:
        print(f"note: {message}")
    return 0


def list_scenarios() -> int:
    """``mobile-osf list``: the built-in scenarios, one line each."""
    names = scenario_names()
    width = max(len(n) for n in names)
    for n in names:
        print(f"{n:<{width}}  {DESCRIPTIONS.get(n, '(no description)')}")
    return 0


def _default_at(config: object, dotted: str) -> object:
    """The value of field ``dotted`` (``a.b[0].c``) in ``config``; None past an empty list."""
    value = config
    for part in dotted.split("."):
        name, _, index = part.partition("[")
        value = getattr(value, name)
        if index:
            if not value:
                return None
            value = value[int(index[:-1])]
    return value


def _show(value: object) -> str:
    if isinstance(value, bool) or value is None:
        return str(value).lower() if value is not None else "-"
    if isinstance(value, float):
        return format_number(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    return str(value)


def list_settings(prefix: str = "", scenario: str | None = None) -> int:
    """``mobile-osf settings [PREFIX] [--scenario NAME]``: every scenario field (what
    ``--set`` takes), its default (or its value in built-in scenario NAME, as run: the
    hardware profile beneath it) and its valid range, from the ranges declared beside the
    fields."""
    default = Scenario() if scenario is None else build_scenario(scenario)
    rows = [
        (name, _show(_default_at(default, name)), spec.interval() if spec else "")
        for name, _, spec in walk_fields(Scenario)
        if name.startswith(prefix)
    ]
    if not rows:
        raise ScenarioError(
            f"settings: no field name starts with {prefix!r} (sections: "
            + ", ".join(sorted({n.split(".")[0] for n, _, _ in walk_fields(Scenario)}))
            + ")"
        )
    width = max(len(r[0]) for r in rows)
    shown = max(min(len(r[1]), 28) for r in rows)
    for name, value, interval in rows:
        print(f"{name:<{width}}  {value:<{shown}}  {interval}".rstrip())
    return 0


def reproduce(
    *,
    out_dir: str | Path = "out",
    duration_scale: float = 1.0,
    only: Sequence[str] = (),
    ablation: bool = True,
    ablation_duration_s: float | None = None,
    quiet: bool = False,
) -> int:
    """``mobile-osf reproduce``: the paper's experiments (the YAML durations times
    ``duration_scale``) under the ``paper`` and ``ideal`` hardware profiles into
    ``out_dir/<profile>/<name>/``, the realism ablation (``ablation_duration_s`` each,
    default 12 s times ``duration_scale``) into ``out_dir/ablation/<name>/<variant>/``, then
    ``out_dir/report.md``. Every scenario is built and validated first."""
    from mobile_osf.diagrams.ablation import (
        COLUMNS,
        DEFAULT_DURATION_S,
        ablation_scenarios,
        run_variant,
    )
    from mobile_osf.diagrams.report import FULL_LAW_RUNS, PROFILES, fmt, metric, write_report

    with _checking_input():
        if not (math.isfinite(duration_scale) and duration_scale > 0):
            raise ScenarioError(f"--duration-scale must be > 0, got {duration_scale!r}")
        durations = range_of(Scenario, "duration_s")

        def scaled(label: str, seconds: float) -> float:
            # Each run's duration times --duration-scale stays in duration_s's range.
            value = seconds * duration_scale
            if check_value("duration", value, float, durations) is not None:
                raise ScenarioError(
                    f"--duration-scale {duration_scale:g} makes {label} {value:g} s long: "
                    f"every duration must be in {durations.interval()}"
                )
            return value

        names = list(dict.fromkeys(only)) if only else batch_scenario_names()
        plan = []  # (profile, scenario)
        # Each still-base run again under the 9-joint law, named FULL_LAW_RUNS[n].
        runs = [(n, n, []) for n in names]
        runs += [
            (n, FULL_LAW_RUNS[n], ["still_base_law=full"]) for n in names if n in FULL_LAW_RUNS
        ]
        for n, label, extra in runs:
            full = build_scenario(n)
            duration_s = scaled(n, full.duration_s)
            for profile in PROFILES:
                scenario = build_scenario(
                    n, overrides=[f"hardware={profile}", *extra], duration_s=duration_s
                )
                scenario.name = label
                plan.append((profile, scenario))
        variants = {}
        if ablation:
            if ablation_duration_s is None:
                ablation_duration_s = scaled("the ablation runs", DEFAULT_DURATION_S)
            message = check_value("--ablation-duration", ablation_duration_s, float, durations)
            if message is not None:
                raise ScenarioError(message)
            variants = ablation_scenarios(names, ablation_duration_s)
        folders = [*PROFILES, *(f"{p}/{label}" for p in PROFILES for _, label, _ in runs)]
        if variants:
            folders += ["ablation", *(f"ablation/{n}" for n in variants)]
            folders += [f"ablation/{n}/{v}" for n, runs in variants.items() for v in runs]
        _check_out_folder(out_dir, *folders)
        if (Path(out_dir) / "report.md").is_dir():
            raise ScenarioError(f"{str(Path(out_dir) / 'report.md')!r} is a folder")
        for _, scenario in plan:
            _validate(scenario)
        for runs in variants.values():
            for scenario in runs.values():
                _validate(scenario)
    _warn(*(s for _, s in plan), *(s for runs in variants.values() for s in runs.values()))
    total = len(plan) + sum(len(runs) for runs in variants.values())
    count = 0
    stopped = []

    def announce(label: str) -> None:
        nonlocal count
        count += 1
        if not quiet:
            print(f"reproduce [{count}/{total}]: {label}", file=sys.stderr, flush=True)

    results: dict[str, dict[str, dict]] = {p: {} for p in PROFILES}
    for profile, scenario in plan:
        label = f"{profile}/{scenario.name}"
        announce(label)
        result = run(scenario=scenario, out_dir=Path(out_dir) / profile, progress=not quiet)
        results[profile][scenario.name] = result.metrics
        if result.metrics.get("status") != "ok":
            stopped.append(label)
        print(f"{label}:")
        print_summary(result)
        _warn_after_run(result.scenario, result.metrics, label)
    ablation_results: dict[str, dict[str, dict]] = {}
    for name, runs in variants.items():
        ablation_results[name] = {}
        for variant, scenario in runs.items():
            label = f"ablation/{name}/{variant}"
            announce(label)
            result = run_variant(
                scenario,
                variant=variant,
                out_dir=Path(out_dir) / "ablation" / name,
                progress=not quiet,
            )
            m = result.metrics
            ablation_results[name][variant] = m
            if m.get("status") != "ok":
                stopped.append(label)
            values = ", ".join(
                f"{c.label} {fmt(metric(m, c.key, c.index), c.unit)}" for c in COLUMNS[name]
            )
            print(f"{label}: {values}, status {m.get('status')}")
            _warn_after_run(result.scenario, m, label)
    report = write_report(
        results,
        Path(out_dir),
        duration_scale=duration_scale,
        ablation=ablation_results if ablation else None,
    )
    print(f"report: {report}")
    if stopped:
        print(f"{PROG}: stopped early: {', '.join(stopped)}", file=sys.stderr)
        return 1
    return 0


def bench(
    *,
    out_dir: str | Path = "out",
    quick: bool = False,
    only: Sequence[str] = (),
    quiet: bool = False,
    instructions: bool = False,
    overrides: Sequence[str] = (),
) -> int:
    """``mobile-osf bench``: speed of each scenario and cost of each system, printed and
    written to ``out_dir/bench.json``; ``quick`` is the short CI run. ``instructions``:
    instead, executed instructions per step (callgrind) of the diagram and the plant alone,
    written to ``out_dir/instructions.json``. ``overrides`` (``--set``) apply to every
    benched scenario."""
    with _checking_input():
        if "duration_s" in override_keys(overrides):
            raise ValueError(
                "bench --set duration_s has no effect: the bench times its own span "
                "(a 2 s warm-up and 3 s; --quick 1.5 and 0.3 s; --instructions 0.3 s)"
            )
    if instructions:
        if quick:
            with _checking_input():
                raise ValueError("--quick does not apply to --instructions (its span is fixed)")
        return _bench_instructions(out_dir=out_dir, only=only, quiet=quiet, overrides=overrides)
    from mobile_osf.diagrams.bench import (
        DEFAULT_SETTINGS,
        QUICK_SETTINGS,
        BenchError,
        format_report,
        run_bench,
    )

    names = _bench_names(only, batch_scenario_names(), overrides, out_dir)
    settings = replace(QUICK_SETTINGS if quick else DEFAULT_SETTINGS, overrides=tuple(overrides))
    try:
        result = run_bench(names=names, settings=settings, out_dir=out_dir, progress=not quiet)
    except BenchError as e:
        print(f"{PROG}: bench: {_one_line(str(e))}", file=sys.stderr)
        return 1
    print(format_report(result))
    print(f"results: {Path(out_dir) / 'bench.json'}")
    return 0


def _bench_names(
    only: Sequence[str], defaults: Sequence[str], overrides: Sequence[str], out_dir: str | Path
) -> list[str]:
    """The scenarios a bench measures (``only``, else ``defaults``), each built with the
    ``--set`` overrides and the output folder checked before anything runs (bad input: one
    line, exit 2); the settings that do nothing in them are warned of."""
    with _checking_input():
        names = list(dict.fromkeys(only)) if only else list(defaults)
        built = [build_scenario(n, overrides=overrides) for n in names]
        _check_out_folder(out_dir)
    _warn(*built)
    return names


def _bench_instructions(
    *, out_dir: str | Path, only: Sequence[str], quiet: bool, overrides: Sequence[str] = ()
) -> int:
    from mobile_osf.diagrams.bench import BenchError
    from mobile_osf.diagrams.instructions import DEFAULT_NAMES, format_table, measure

    names = _bench_names(only, DEFAULT_NAMES, overrides, out_dir)
    try:
        result = measure(names, progress=not quiet, overrides=overrides)
    except BenchError as e:
        print(f"{PROG}: bench: {_one_line(str(e))}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: bench: interrupted; nothing written", file=sys.stderr)
        return 130
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "instructions.json").write_text(json.dumps(result, indent=2) + "\n")
    print(format_table(result))
    print(f"results: {out / 'instructions.json'}")
    return 0


def sweep(
    *,
    name: str,
    vary: Sequence[str],
    overrides: Sequence[str] = (),
    scenario_file: str | None = None,
    duration_s: float | None = None,
    metrics: Sequence[str] = (),
    out_dir: str | Path = "out",
    quiet: bool = False,
    workers: int = 0,
    scheduler: str | None = None,
) -> int:
    """``mobile-osf sweep``: scenario ``name`` once per value of each ``vary``
    (``KEY=V1,V2,...``, their cartesian product), into ``out_dir/sweep-<name>/``: one folder
    per run, sweep.json, sweep.md and sweep.png; prints a line per run and the table. The
    runs execute in this process (``workers=0``) or on dask (``workers``, ``scheduler``:
    see :func:`study`)."""
    with _checking_input():
        _check_executor(workers, scheduler, in_process_default=True)
        _check_duration(duration_s)
        _check_out_folder(out_dir, f"sweep-{name}")
        plan = plan_sweep(
            name,
            vary=vary,
            overrides=overrides,
            scenario_file=scenario_file,
            duration_s=duration_s,
            metrics=metrics,
        )
    _warn(*(c.scenario for c in plan.combinations))
    with contextlib.ExitStack() as stack:
        with _checking_input():  # a scheduler that cannot be reached is bad input
            pool = stack.enter_context(executor(workers=workers, scheduler=scheduler))
        result = run_sweep(plan, out_dir=out_dir, progress=not quiet, pool=pool)
    for combination, done in zip(plan.combinations, result.runs, strict=True):
        _warn_after_run(combination.scenario, done["metrics"], combination.label)
    print(format_table(result))
    if result.skipped:
        print(f"not shown (null in every run): {', '.join(result.skipped)}")
    print(
        f"results: {result.out_dir}/ (sweep.json, sweep.md, sweep.png, "
        f"{len(result.runs)} run folders)"
    )
    stopped = result.stopped()
    if stopped:
        print(f"{PROG}: sweep {name}: stopped early: {', '.join(stopped)}", file=sys.stderr)
        return 1
    return 0


def _check_executor(
    workers: int | None, scheduler: str | None, *, in_process_default: bool
) -> None:
    """--workers N (1..MAX_WORKERS; 0 too where the command runs in this process by
    default) or --scheduler ADDRESS, not both."""
    from mobile_osf.diagrams.study import check_scheduler_address

    if scheduler is not None:
        check_scheduler_address(scheduler)
        if workers:
            raise ScenarioError(
                "--workers is for the local cluster; with --scheduler the scheduler's workers "
                "run the runs"
            )
    low = 0 if in_process_default else 1
    if workers is not None and not low <= workers <= MAX_WORKERS:
        raise ScenarioError(
            f"--workers must be an integer in [{low}, {MAX_WORKERS}], got {workers}"
        )


def _study_run_done(i: int, total: int, spec, row: dict) -> None:
    """A finished study run's line, then its warnings (as ``run`` prints them)."""
    from mobile_osf.diagrams.study import run_line

    print(run_line(i, total, spec, row), flush=True)
    if row.get("metrics"):
        from pydrake.common.yaml import yaml_load_typed

        scenario = yaml_load_typed(schema=Scenario, data=spec.settings)
        _warn_after_run(scenario, row["metrics"], spec.label)


def study(
    *,
    name: str,
    workers: int | None = None,
    scheduler: str | None = None,
    out_dir: str | Path = "out",
    resume: bool = False,
    overrides: Sequence[str] = (),
    quiet: bool = False,
) -> int:
    """``mobile-osf study``: the study ``name`` (built-in) or file, every run built and
    checked first, then run on a dask LocalCluster of ``workers`` (default: the cores)
    single-threaded processes or on the workers of ``scheduler``, each run written to
    ``out_dir/study-NAME/runs/`` as it lands (``resume``: those already there are
    skipped), then study.json, study.csv, study.md and a PNG per scenario. Exit 1 when a
    run did not end ok, 130 when interrupted (the finished runs stay; --resume goes on)."""
    from mobile_osf.diagrams.study import plan_study, run_study
    from mobile_osf.diagrams.study_report import (
        markdown_table,
        shown_metrics,
        summarize,
        write_outputs,
    )

    with _checking_input():
        _check_executor(workers, scheduler, in_process_default=False)
        plan = plan_study(name, overrides=overrides)
        _check_out_folder(out_dir, f"study-{plan.name}", f"study-{plan.name}/runs")
    folder = Path(out_dir) / f"study-{plan.name}"
    args = [PROG, "study", name, *(f"--set={t}" for t in overrides)]
    args += [f"--workers={workers}"] if workers else []
    args += [f"--scheduler={scheduler}"] if scheduler else []
    args += [f"--out={out_dir}"] if str(out_dir) != "out" else []
    with contextlib.ExitStack() as stack:
        with _checking_input():  # a scheduler that cannot be reached is bad input
            pool = stack.enter_context(executor(workers=workers, scheduler=scheduler))
        if not resume and folder.exists():
            shutil.rmtree(folder)  # a new study replaces the old one, as run and sweep do
        folder.mkdir(parents=True, exist_ok=True)
        result = run_study(
            plan.runs,
            title=f"study {plan.name}",
            runs_dir=folder / "runs",
            pool=pool,
            resume=resume,
            progress=not quiet,
            on_run=lambda *done: _study_run_done(*done),
        )
    files = write_outputs(plan, result, folder, shlex.join(args))
    summary = summarize(plan, result.rows)
    for scenario in plan.scenarios:
        table = markdown_table(plan, summary, scenario, shown_metrics(plan, result.rows, scenario))
        print(f"\n{scenario}:\n{table}")
    print(f"results: {folder}/ ({', '.join(files)}, runs/)")
    if result.interrupted:
        print(
            f"{PROG}: study {plan.name} interrupted: {len(result.rows)} of {len(plan.runs)} runs "
            f"written; {shlex.join([*args, '--resume'])} runs the rest",
            file=sys.stderr,
        )
        return 130
    failed = [r["label"] for r in result.rows if r["status"] != "ok"]
    if failed:
        print(
            f"{PROG}: study {plan.name}: {len(failed)} runs did not end ok: "
            f"{', '.join(failed[:5])}{' ...' if len(failed) > 5 else ''}",
            file=sys.stderr,
        )
        return 1
    return 0


def force_loop(
    *,
    name: str,
    overrides: Sequence[str] = (),
    hardware: Sequence[str] = (),
    probe: bool = True,
    validate: bool = False,
    out_dir: str | Path = "out",
) -> int:
    """``mobile-osf force-loop``: the force-loop analysis of one scenario (force_loop.py)."""
    from mobile_osf.diagrams import force_loop as fl
    from mobile_osf.diagrams.report import PROFILES

    with _checking_input():
        profiles = tuple(dict.fromkeys(hardware)) or PROFILES
        for profile in profiles:
            if profile not in PROFILES:
                raise ScenarioError(
                    f"--hardware must be one of {', '.join(PROFILES)}, got {profile!r}"
                )
        scenario = build_scenario(name, overrides=list(overrides))
        _validate(scenario)
        if all(m > 0.5 for m in scenario.task.motion_mask_F):
            raise ScenarioError(f"scenario {name!r} has no force-controlled axis")
        _check_out_folder(out_dir)
    _warn(scenario)
    steps = ["measuring the contact (a 5 s simulation)"] if probe else []
    steps.append(f"the model and the tuner's search for {', '.join(profiles)}")
    if validate:
        steps.append("simulating the steps (about 20 s per profile)")
    print(f"{name}: {'; then '.join(steps)}: about a minute ...", flush=True)
    data = fl.analyse(
        name,
        overrides=list(overrides),
        probe=probe,
        validate=validate,
        hardware=profiles,
        out_dir=out_dir,
    )
    contact = data["contact"]
    print(
        f"{name}: contact stiffness {contact['stiffness_N_per_m']:.3g} N/m, effective mass "
        f"{contact['mass_kg']:.3g} kg, one encoder count along the force axis "
        f"{contact['encoder_count_m'] * 1e6:.3g} um"
    )
    header = (
        f"{'profile':8} {'gains':9} {'kp':>6} {'ki':>6} {'kv':>6} {'zeta':>7} {'ring Hz':>8} "
        f"{'GM dB':>6} {'PM deg':>6} {'overshoot true/sensor':>22} {'settle s true/sensor':>21}"
    )
    print(header)

    def number(value, spec: str) -> str:
        return "-" if value is None else format(value, spec)

    for profile, result in data["profiles"].items():
        for label in ("current", "tuned", "proposed"):
            row = result.get(label)
            if not row or (label == "proposed" and row.get("gains") == result["tuned"]["gains"]):
                continue
            g, m = row["gains"], row.get("margins", {})
            overshoot = f"{number(row.get('overshoot_true'), '.2f')}/" + number(
                row.get("overshoot_sensor"), ".2f"
            )
            settle = f"{number(row.get('settle_true_s'), '.3f')}/" + number(
                row.get("settle_sensor_s"), ".3f"
            )
            print(
                f"{profile:8} {label:9} {g['kp_force']:6.3g} {g['ki_force']:6.3g} "
                f"{g['kv_force']:6.3g} {number(row.get('zeta'), '7.3f')} "
                f"{number(row.get('ring_hz'), '8.1f')} {number(m.get('gain_margin_db'), '6.1f')} "
                f"{number(m.get('phase_margin_deg'), '6.0f')} {overshoot:>22} {settle:>21}"
            )
    for profile, result in data["profiles"].items():
        for label, measured in (result.get("measured") or {}).items():
            summary, predicted = measured.get("summary", {}), measured.get("predicted", {})

            def worst(key: str, spec: str, summary: dict = summary) -> str:
                return number((summary.get(key) or {}).get("worst"), spec)

            print(
                f"{profile:8} {label:9} simulated steps: overshoot true/sensor "
                f"{worst('overshoot_true', '.2f')}/{worst('overshoot_sensor', '.2f')} "
                f"(model {number(predicted.get('overshoot_true'), '.2f')}/"
                f"{number(predicted.get('overshoot_sensor'), '.2f')}), settle s "
                f"{worst('settle_true_s', '.3f')}/{worst('settle_sensor_s', '.3f')} "
                f"(worst of the steps; '-': one did not settle)"
            )
    print(f"written: {Path(out_dir) / f'force_loop_{name}.json'} and .png")
    return 0


def _port(text: str) -> int:
    value = int(text)
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"port must be in 0..65535, got {value}")
    return value


def _add_set_option(parser: argparse.ArgumentParser, set_help: str) -> None:
    """--set KEY=VALUE (repeatable), into ``overrides``."""
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=f"{set_help}; `mobile-osf settings` lists the fields and their ranges",
    )


def _add_layer_options(parser: argparse.ArgumentParser, set_help: str) -> None:
    """--scenario-file and --set: the layers over a named scenario (run, graph, sweep)."""
    parser.add_argument(
        "--scenario-file", metavar="F", help="YAML file layered over the named scenario"
    )
    _add_set_option(parser, set_help)


def _add_meshcat_options(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument(
        "--meshcat", action="store_true", help=f"serve a live 3D view of the {what} on localhost"
    )
    parser.add_argument(
        "--port",
        type=_port,
        default=None,
        help="Meshcat port (default: the first free one from 7000; 0: any free port)",
    )
    parser.add_argument(
        "--no-wait",
        dest="wait",
        action="store_false",
        help="with --meshcat, exit at once instead of waiting for Enter (never waits "
        "without a terminal)",
    )


def _study_names() -> list[str]:
    from mobile_osf.diagrams.study import study_names

    return study_names()


def _add_executor_options(parser: argparse.ArgumentParser, default: str) -> None:
    """--workers N and --scheduler ADDRESS (sweep, study)."""
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help=f"dask worker processes on this machine, one thread each (default {default})",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on the workers of an existing dask scheduler, e.g. tcp://host:8786",
    )


class _Parser(argparse.ArgumentParser):
    """argparse with its usage errors on one line, as every other bad input (the usage is
    in ``--help``); its subcommands' parsers are of this class too."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {_one_line(message)} (see {self.prog} --help)\n")


def make_parser() -> argparse.ArgumentParser:
    """The argument parser of ``mobile-osf``."""
    parser = _Parser(
        prog=PROG,
        description="Operational space control of a PUMA 560 on a Nomad XR4000 base, "
        "simulated in Drake: the paper's experiments.",
        epilog="Exit codes: 0 done, 1 a simulation stopped early, 2 bad input.",
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = commands.add_parser(
        "station",
        help="show the robot and scene, held passively at the default pose",
        description="Simulates the station (robot, tool, canopy) with the arm held by a "
        "joint-space controller and prints the tool position and the contact it makes.",
    )
    p.add_argument(
        "--duration",
        type=float,
        default=Scenario().duration_s,
        metavar="T",
        help="simulated time, s (default %(default)s)",
    )
    _add_meshcat_options(p, "station")

    p = commands.add_parser(
        "run",
        help="run one experiment and write its metrics, logs, figure and graph",
        description="Runs scenario NAME (see `mobile-osf list`) and writes DIR/NAME/: "
        "metrics.json, log.npz, figure.png, diagram.dot (and .svg), and replay.html with "
        "--replay.",
    )
    p.add_argument("name", metavar="NAME", help="scenario name")
    _add_layer_options(p, "override one field, e.g. gains.wn=20 or q0=[...] (repeatable)")
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="T",
        help="simulated time, s (default: the scenario's)",
    )
    p.add_argument("--out", default="out", metavar="DIR", help="output folder (default out)")
    _add_meshcat_options(p, "run")
    p.add_argument(
        "--replay", action="store_true", help="also save a Meshcat replay, DIR/NAME/replay.html"
    )
    p.add_argument(
        "--no-figure",
        dest="figure",
        action="store_false",
        help="skip figure.png (and coverage.png)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")

    p = commands.add_parser(
        "graph",
        help="write an experiment's diagram as Graphviz (.dot, and .svg with dot)",
        description="Builds scenario NAME's diagram and writes its Graphviz graph.",
    )
    p.add_argument("name", metavar="NAME", help="scenario name")
    _add_layer_options(p, "override one field, e.g. hardware=ideal (repeatable)")
    p.add_argument(
        "--out",
        default=None,
        metavar="FILE",
        help="FILE.dot (default out/graph/NAME.dot; FILE.svg beside it with Graphviz), "
        "FILE.svg, FILE.png or FILE.pdf (rendered by Graphviz; FILE.dot beside it), or a "
        "folder (FOLDER/NAME.dot)",
    )

    commands.add_parser(
        "list",
        help="list the built-in scenarios",
        description="The built-in scenarios (diagrams/scenarios.yaml), one line each.",
    )

    p = commands.add_parser(
        "settings",
        help="list every scenario field --set takes, with its default and valid range",
        description="Every field of a scenario (what --set FIELD=VALUE and a scenario file "
        "take), one line each: its dotted name, the default (Scenario(); a built-in scenario "
        "may set its own) and the range the validator enforces.",
    )
    p.add_argument(
        "prefix", nargs="?", default="", metavar="PREFIX", help="only fields under it, e.g. gains"
    )
    p.add_argument(
        "--scenario",
        metavar="NAME",
        help="show the values of built-in scenario NAME (its hardware profile beneath it) "
        "instead of the defaults",
    )

    p = commands.add_parser(
        "reproduce",
        help="run the paper's experiments under both hardware profiles, the realism "
        "ablation, and write DIR/report.md",
        description="Runs the six experiments (their full durations times S) under the "
        "`paper` and `ideal` hardware profiles into DIR/paper/NAME/ and DIR/ideal/NAME/; "
        "then the realism ablation of free_motion_high, force_moving and polish_moving (the "
        "`paper` profile with all its non-idealities, each one off in turn, the friction "
        "compensation off, and `ideal`: diagrams/ablation.py) into "
        "DIR/ablation/NAME/VARIANT/; and writes DIR/report.md: the paper's figures, the "
        "bounds checked on `paper`, PASS/FAIL, the trends and what each non-ideality causes. "
        "Every scenario is checked before the first run: bad input writes nothing.",
    )
    p.add_argument("--out", default="out", metavar="DIR", help="output folder (default out)")
    p.add_argument(
        "--duration-scale",
        type=float,
        default=1.0,
        metavar="S",
        help="multiply every scenario's duration by S (default 1.0)",
    )
    p.add_argument(
        "--only",
        action="extend",
        nargs="+",
        default=[],
        metavar="NAME",
        help="run only these scenarios (repeatable); the ablation runs those of them it covers",
    )
    p.add_argument(
        "--no-ablation", dest="ablation", action="store_false", help="skip the realism ablation"
    )
    p.add_argument(
        "--ablation-duration",
        type=float,
        default=None,
        metavar="T",
        help="simulated time of each ablation run, s (default 12 s times S)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bars")

    p = commands.add_parser(
        "bench",
        help="measure simulation speed and each system's cost; write DIR/bench.json",
        description="Times each scenario (real-time factor; full diagram over the plant "
        "alone; peak RSS) and each system's update callback against the Drake calls it "
        "cannot avoid, prints a table with the targets (PASS/MISS, not enforced) and writes "
        "DIR/bench.json. The default run is the figure to quote.",
    )
    p.add_argument("--out", default="out", metavar="DIR", help="output folder (default out)")
    p.add_argument(
        "--quick", action="store_true", help="a short span, for CI and tests (not to quote)"
    )
    p.add_argument(
        "--only",
        action="extend",
        nargs="+",
        default=[],
        metavar="NAME",
        help="measure only these scenarios (repeatable)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        dest="overrides",
        help="override one field of every benched scenario, as run's --set (repeatable): "
        "what a setting costs",
    )
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument(
        "--instructions",
        action="store_true",
        help="instead: executed instructions per step (valgrind's callgrind) of the diagram "
        "and the plant alone, free_motion_low and polish_moving unless --only; "
        "DIR/instructions.json; about 3 minutes a scenario",
    )

    p = commands.add_parser(
        "sweep",
        help="run one experiment over a range of settings; table and plot of the metrics",
        description="Runs scenario NAME once per value of each --vary (their cartesian "
        f"product, at most {SWEEP_MAX_RUNS} runs), each value applied exactly like --set "
        "KEY=VALUE, and writes DIR/sweep-NAME/: one folder per run (run's files, no "
        "figure), sweep.json, sweep.md (the table) and sweep.png (each metric against the "
        "first varied key, one line per value of the second). The paper could only show two "
        "base speeds; a sweep shows how the error grows with base speed "
        "(posture.ellipse_period_s), with the velocity loop's rate (velocity.period_s, "
        "base_servo.period_s), with the controller's model mismatch "
        "(controller_model.base_inertia=diagonal,full), with the force loop's gains. "
        "Every combination is checked before the first run: a bad value writes nothing.",
        epilog="example: mobile-osf sweep free_motion_high "
        "--vary posture.ellipse_period_s=40,20,10,5",
    )
    p.add_argument("name", metavar="NAME", help="scenario name")
    p.add_argument(
        "--vary",
        action="append",
        required=True,
        metavar="KEY=V1,V2,...",
        help="the values of one field (YAML, split on commas outside [...], {...} and quotes, "
        "so q0=[...],[...] gives two lists); repeatable: the runs are the product",
    )
    _add_layer_options(p, "override one field in every run, e.g. gains.wn=20 (repeatable)")
    p.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="T",
        help="simulated time of each run, s (default: the scenario's)",
    )
    p.add_argument(
        "--metric",
        dest="metrics",
        action="append",
        default=[],
        metavar="M",
        help="a metrics.json key to show: KEY, KEY.x|y|z or KEY.max for lists, e.g. "
        "position_error_max_m.x, torque_peak_fraction.max (repeatable; default: X position, "
        "motion and force errors, peak torque, base speed when the base moves, real-time "
        "factor, leaving out those null in every run)",
    )
    p.add_argument("--out", default="out", metavar="DIR", help="output folder (default out)")
    p.add_argument("--quiet", action="store_true", help="no progress bars (the line per run stays)")
    _add_executor_options(p, default="0: in this process, one run after another")

    p = commands.add_parser(
        "study",
        help="a study: scenarios x variants x a grid x seeds, run on dask; tables and plots",
        description="Runs study NAME (built-in: " + ", ".join(_study_names()) + ") or FILE "
        "(YAML: scenarios, set, variants, grid, seeds, metrics; see the README's Studies) on "
        "a dask LocalCluster of single-threaded worker processes, or on the workers of "
        "--scheduler. Every run is built and checked first: bad input writes nothing. Each "
        "run is written to DIR/study-NAME/runs/LABEL/ as it finishes; then study.json, "
        "study.csv, study.md (the tables, date, versions, machine, runs/hour) and one PNG "
        "per scenario. A run that fails is a row with its error.",
        epilog="cluster: `dask scheduler` on one machine, `dask worker tcp://HOST:8786` on "
        "each machine with mobile-osf installed, then mobile-osf study NAME --scheduler "
        "tcp://HOST:8786",
    )
    p.add_argument("name", metavar="NAME|FILE", help="a built-in study or a study file")
    _add_set_option(p, "override one field in every run, e.g. duration_s=2 (repeatable)")
    p.add_argument("--out", default="out", metavar="DIR", help="output folder (default out)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="keep DIR/study-NAME/ and skip the runs already in it (same settings hash); "
        "without it the folder is replaced",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar (the line per run stays)")
    _add_executor_options(p, default="the machine's cores")

    p = commands.add_parser(
        "force-loop",
        help="analyse a force scenario's normal force loop: poles, margins, step response",
        description="Builds the discrete-time linear model of scenario NAME's normal force "
        "loop (diagrams/force_loop.py: the arm's effective mass along the force axis, the "
        "contact stiffness, the JR3 stage, the encoders' velocity estimate, the sample "
        "delays) for each hardware profile, prints its damping ratio, ringing frequency, "
        "margins and step response with the scenario's gains and with tuned ones, and "
        "writes DIR/force_loop_NAME.json and .png (root locus against kv_force, step "
        "responses). The contact stiffness is measured in a 5 s run unless --no-probe.",
    )
    p.add_argument("name", metavar="NAME", help="a scenario with a force task")
    _add_set_option(p, "override one field for the model and every run, e.g. gains.kv_force=60")
    p.add_argument(
        "--hardware",
        action="extend",
        nargs="+",
        default=[],
        metavar="PROFILE",
        help="the profiles to analyse (default: paper ideal)",
    )
    p.add_argument(
        "--no-probe",
        dest="probe",
        action="store_false",
        help="use the hydroelastic stiffness estimate instead of measuring it",
    )
    p.add_argument(
        "--validate",
        action="store_true",
        help="also simulate the scenario's steps with the current and tuned gains and show "
        "the measured step response beside the model's (about 20 s of simulation per profile)",
    )
    p.add_argument("--out", default="out", metavar="DIR", help="output folder (default out)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Parses ``argv`` and runs the subcommand; returns the exit code."""
    args = make_parser().parse_args(argv)
    try:
        if args.command == "station":
            return station(
                duration_s=args.duration, meshcat=args.meshcat, port=args.port, wait=args.wait
            )
        if args.command == "run":
            return run_command(
                name=args.name,
                scenario_file=args.scenario_file,
                overrides=args.overrides,
                duration_s=args.duration,
                out_dir=args.out,
                meshcat=args.meshcat,
                port=args.port,
                replay=args.replay,
                figure=args.figure,
                quiet=args.quiet,
                wait=args.wait,
            )
        if args.command == "graph":
            return graph(
                name=args.name,
                out=args.out,
                scenario_file=args.scenario_file,
                overrides=args.overrides,
            )
        if args.command == "list":
            return list_scenarios()
        if args.command == "settings":
            return list_settings(args.prefix, args.scenario)
        if args.command == "reproduce":
            return reproduce(
                out_dir=args.out,
                duration_scale=args.duration_scale,
                only=args.only,
                ablation=args.ablation,
                ablation_duration_s=args.ablation_duration,
                quiet=args.quiet,
            )
        if args.command == "bench":
            return bench(
                out_dir=args.out,
                quick=args.quick,
                only=args.only,
                quiet=args.quiet,
                instructions=args.instructions,
                overrides=args.overrides,
            )
        if args.command == "sweep":
            return sweep(
                name=args.name,
                vary=args.vary,
                overrides=args.overrides,
                scenario_file=args.scenario_file,
                duration_s=args.duration,
                metrics=args.metrics,
                out_dir=args.out,
                quiet=args.quiet,
                workers=args.workers or 0,
                scheduler=args.scheduler,
            )
        if args.command == "study":
            return study(
                name=args.name,
                workers=args.workers,
                scheduler=args.scheduler,
                out_dir=args.out,
                resume=args.resume,
                overrides=args.overrides,
                quiet=args.quiet,
            )
        if args.command == "force-loop":
            return force_loop(
                name=args.name,
                overrides=args.overrides,
                hardware=args.hardware,
                probe=args.probe,
                validate=args.validate,
                out_dir=args.out,
            )
    except (InputError, ScenarioError) as e:
        print(f"{PROG}: error: {_one_line(str(e))}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader went away (`mobile-osf settings | head`): not an error. Later writes
        # to the closed stdout (at exit) go to /dev/null instead of raising again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    raise AssertionError(f"unhandled command {args.command!r}")


if __name__ == "__main__":
    sys.exit(main())
