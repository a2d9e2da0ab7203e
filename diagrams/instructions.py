"""``mobile-osf bench --instructions``: executed instructions per simulated step, counted by
valgrind's callgrind, of the full diagram and of the station alone (the bench's "plant
alone"), for comparisons that a busy machine cannot move.

Wall-clock figures on a shared machine swing by tens of percent between runs minutes apart;
an instruction count is the same whatever else the machine does (for one build, inputs and
interpreter). It does not see cache misses, so a Python callback that runs three times
slower inside the diagram than standalone counts the same in both: it bounds what a change
saves, the wall clock says what it costs.

Each count runs in a child process under ``valgrind --tool=callgrind --instr-atstart=no``:
the child builds the scenario and runs its warm-up uninstrumented, then waits; the parent
switches instrumentation on (``callgrind_control -i on``), lets the child run the span,
switches it off, and reads callgrind's ``totals:`` line. About 90 s per count (3 minutes a
scenario) on the 2-core machines (the interpreter and Drake start under valgrind). Needs valgrind
(Debian: ``apt-get install valgrind``).
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from mobile_osf.diagrams.bench import BenchError, _plant_alone_start
from mobile_osf.diagrams.experiment import initialize_context, make_experiment, warm_up
from mobile_osf.diagrams.run import build_scenario

TARGETS = ("diagram", "plant")
"""What is counted: the full diagram, or the station alone at the diagram's state."""

DEFAULT_NAMES = ("free_motion_low", "polish_moving")
WARM_S = {"free_motion_low": 0.5}
"""Warm-up before the counted span, s, by scenario (default DEFAULT_WARM_S: past first
contact in the contact scenarios)."""
DEFAULT_WARM_S = 2.0
SPAN_S = 0.3
"""Counted span, s (300 steps at 1 ms)."""
TIMEOUT_S = 1800.0


def _log_tail(log_path: Path) -> str:
    lines = log_path.read_text(errors="replace").strip().splitlines() if log_path.exists() else []
    return lines[-1] if lines else "no output"


def _wait_for(path: Path, process: subprocess.Popen, what: str, log_path: Path) -> None:
    start = time.monotonic()
    while not path.exists():
        if process.poll() is not None:
            raise BenchError(
                f"instructions: the child exited before {what} (rc {process.returncode}): "
                f"{_log_tail(log_path)}"
            )
        if time.monotonic() - start > TIMEOUT_S:
            process.kill()
            raise BenchError(f"instructions: no {what} within {TIMEOUT_S:.0f} s")
        time.sleep(0.2)


def count(
    name: str,
    target: str,
    *,
    warm_s: float | None = None,
    span_s: float = SPAN_S,
    overrides: Sequence[str] = (),
) -> int:
    """Instructions executed over ``span_s`` of scenario ``name`` (with the ``--set``
    ``overrides``) after ``warm_s`` (default by :data:`WARM_S`), for ``target`` in
    :data:`TARGETS`."""
    if target not in TARGETS:
        raise ValueError(f"target must be one of {TARGETS}, got {target!r}")
    for tool in ("valgrind", "callgrind_control"):
        if shutil.which(tool) is None:
            raise BenchError(f"instructions: {tool} not found (Debian: apt-get install valgrind)")
    warm = WARM_S.get(name, DEFAULT_WARM_S) if warm_s is None else warm_s
    with tempfile.TemporaryDirectory(prefix="mobile-osf-callgrind-") as folder:
        sync = Path(folder)
        out = sync / "callgrind.out"
        command = [
            "valgrind", "--tool=callgrind", "--instr-atstart=no", f"--callgrind-out-file={out}",
            sys.executable, "-m", "mobile_osf.diagrams.instructions", "--child", name, target,
            str(warm), str(span_s), str(sync), *overrides,
        ]  # fmt: skip
        # A fixed hash seed: the same dict layouts, so the same count for the same build.
        env = {**os.environ, "PYTHONHASHSEED": "0"}
        log_path = sync / "child.log"  # a file, not a pipe: a full pipe would stall the child
        with open(log_path, "wb") as log:
            child = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env)
            try:
                _wait_for(sync / "ready", child, "the warm-up's end", log_path)
                subprocess.run(["callgrind_control", "-i", "on", str(child.pid)], check=True,
                               capture_output=True)  # fmt: skip
                (sync / "go").touch()
                _wait_for(sync / "done", child, "the span's end", log_path)
                subprocess.run(["callgrind_control", "-i", "off", str(child.pid)], check=True,
                               capture_output=True)  # fmt: skip
                (sync / "exit").touch()
                child.wait(timeout=TIMEOUT_S)
            except BaseException:
                child.kill()  # never leave it waiting for a signal that will not come
                child.wait()
                raise
        if child.returncode != 0:
            raise BenchError(
                f"instructions: the child failed (rc {child.returncode}): {_log_tail(log_path)}"
            )
        totals = [line for line in out.read_text().splitlines() if line.startswith("totals:")]
        if not totals:
            raise BenchError("instructions: callgrind wrote no totals line")
        return int(totals[-1].split()[1])


def _await(path: Path, parent: int) -> None:
    """Waits for the parent's signal file; if the parent is gone (killed: this process would
    otherwise spin under valgrind for ever) or after TIMEOUT_S, removes the parent's
    temporary folder and exits."""
    start = time.monotonic()
    while not path.exists():
        if os.getppid() != parent or time.monotonic() - start > TIMEOUT_S:
            shutil.rmtree(path.parent, ignore_errors=True)
            sys.exit(3)
        time.sleep(0.05)


def _child(
    name: str, target: str, warm_s: float, span_s: float, sync: Path, overrides: Sequence[str]
) -> None:
    parent = os.getppid()
    experiment = make_experiment(build_scenario(name, overrides=overrides))
    from pydrake.systems.analysis import Simulator

    simulator = Simulator(experiment.diagram)
    context = simulator.get_mutable_context()
    initialize_context(experiment, context)
    warm_up(experiment, context)
    simulator.Initialize()
    simulator.AdvanceTo(warm_s)
    start = warm_s
    if target == "plant":
        station, station_start = _plant_alone_start(experiment, simulator.get_context())
        simulator = Simulator(station, station_start)
        simulator.Initialize()
        start = warm_s + 0.02  # one untimed bit, as the bench's plant-alone runs
        simulator.AdvanceTo(start)
    (sync / "ready").touch()
    _await(sync / "go", parent)
    simulator.AdvanceTo(start + span_s)
    (sync / "done").touch()
    _await(sync / "exit", parent)


def measure(
    names: Sequence[str] = DEFAULT_NAMES, *, progress: bool = True, overrides: Sequence[str] = ()
) -> dict:
    """Per scenario (with the ``--set`` ``overrides``): instructions per step of the diagram
    and of the plant alone, and their ratio."""
    result = {}
    for name in names:
        step_s = build_scenario(name, overrides=overrides).plant.time_step
        record = {}
        for target in TARGETS:
            if progress:
                print(f"instructions: {name} {target} ...", file=sys.stderr, flush=True)
            record[f"{target}_per_step"] = count(name, target, overrides=overrides) / (
                SPAN_S / step_s
            )
        record["diagram_over_plant"] = record["diagram_per_step"] / record["plant_per_step"]
        record["overrides"] = list(overrides)
        result[name] = record
    return result


def format_table(result: dict) -> str:
    lines = [
        f"executed instructions per step (callgrind, {SPAN_S:g} s after the warm-up)",
        f"{'scenario':24s} {'diagram':>12s} {'plant alone':>12s} {'ratio':>7s}",
    ]
    settings = {tuple(r.get("overrides", ())) for r in result.values()}
    if settings and settings != {()}:
        lines[1:1] = [f"settings: --set {' --set '.join(o)}" for o in settings]
    for name, r in result.items():
        lines.append(
            f"{name:24s} {r['diagram_per_step'] / 1e6:10.3f} M {r['plant_per_step'] / 1e6:10.3f} M"
            f" {r['diagram_over_plant']:7.2f}"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mobile_osf.diagrams.instructions")
    parser.add_argument(
        "--child", nargs="+", metavar="ARG", help="NAME TARGET WARM SPAN SYNC [KEY=VALUE ...]"
    )
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("names", nargs="*")
    args = parser.parse_args(argv)
    if args.child:
        name, target, warm, span, sync, *overrides = args.child
        _child(name, target, float(warm), float(span), Path(sync), overrides)
        return 0
    result = measure(args.names or DEFAULT_NAMES, overrides=args.set)
    print(format_table(result))
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
