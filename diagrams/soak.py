"""Soak: one scenario run for a long simulated time, in chunks, checking that nothing drifts.

``python -m mobile_osf.diagrams.soak [NAME] [--duration S] [--set key=value ...]`` (``make
soak``: polish_moving for 10 simulated minutes). The run is the one ``mobile-osf run``
builds (:func:`mobile_osf.diagrams.run.build_scenario`, ``make_experiment``), advanced
``chunk_s`` at a time; after each chunk the log is read, folded into per-window statistics
and cleared, so memory stays flat however long the run (a whole 10 minute log at 1 kHz
would be about 900 MB). It reports:

- the normal force error in steady contact (from first contact + ``metrics.settle_s``,
  in contact), ground truth (the plant's contact force on the task's force axis minus the
  setpoint) and measured (the controller's own, diagnostics ``efz``), per window of
  ``window_s``: RMS, mean and maximum, and the drift of the last window against the first;
- whether any logged value was non-finite, and the run's status;
- the process's resident memory (VmRSS) after the first chunk and at the end.

The command exits 1 if the run stopped early, a value was non-finite, or a window's
ground-truth maximum exceeds ``--bound`` (default 2 N, the paper's polishing bound).
"""

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from mobile_osf.controllers.layouts import TaskReference
from mobile_osf.controllers.osf_torque_controller import DIAGNOSTICS
from mobile_osf.diagrams.experiment import (
    in_task_frame,
    initialize_context,
    make_experiment,
    task_frame_rotations,
    tool_poses,
    warm_up,
)
from mobile_osf.diagrams.run import build_scenario


def rss_mib() -> float | None:
    """The process's resident set size now, MiB (Linux ``/proc/self/status``), or None."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


class _Windows:
    """Running statistics of an error per window of time (sum, sum of squares, max); the
    last window, ``last``, also takes the run's final sample (at t = duration)."""

    def __init__(self, window_s: float, last: int):
        self.window_s = window_s
        self.last = last
        self.bins: dict[int, list[float]] = {}

    def add(self, t: np.ndarray, error: np.ndarray) -> None:
        index = np.minimum(np.floor(t / self.window_s).astype(int), self.last)
        for k in np.unique(index):
            e = error[index == k]
            row = self.bins.setdefault(int(k), [0, 0.0, 0.0, 0.0])
            row[0] += e.size
            row[1] += float(e.sum())
            row[2] += float(e @ e)
            row[3] = max(row[3], float(np.abs(e).max()))

    def summary(self, k: int) -> dict | None:
        if k not in self.bins or self.bins[k][0] == 0:
            return None
        n, s, s2, worst = self.bins[k]
        return {
            "from_s": k * self.window_s,
            "samples": n,
            "rms_N": math.sqrt(s2 / n),
            "mean_N": s / n,
            "max_N": worst,
        }


def soak(
    name: str = "polish_moving",
    *,
    duration_s: float = 600.0,
    chunk_s: float = 10.0,
    window_s: float = 60.0,
    overrides: list[str] = (),
    progress: bool = True,
) -> dict:
    """Runs scenario ``name`` for ``duration_s`` in chunks of ``chunk_s`` and returns the
    soak's summary (module docstring). The first window starts at first contact +
    ``metrics.settle_s``; the last is the final ``window_s`` of the run."""
    scenario = build_scenario(name, overrides=list(overrides), duration_s=duration_s)
    task = scenario.task
    if task.force_high_N == 0.0 and task.force_low_N == 0.0:
        raise ValueError(f"{name} has no force task: the soak measures the force error")
    experiment = make_experiment(scenario)
    scenario = experiment.scenario
    simulator = Simulator(experiment.diagram)
    context = simulator.get_mutable_context()
    initialize_context(experiment, context)
    warm_up(experiment, context)
    plant = experiment.plant
    plant_context = plant.GetMyContextFromRoot(context)
    stopped: list[str] = []

    def monitor(root_context):
        if not np.all(np.isfinite(plant.GetPositionsAndVelocities(plant_context))):
            stopped.append(f"non-finite plant state at t = {root_context.get_time():.3f} s")
            return EventStatus.ReachedTermination(experiment.diagram, stopped[-1])
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    simulator.Initialize()
    log = experiment.log.FindMutableLog(context)
    rows = experiment.log_rows
    s = TaskReference.slices()
    axis = task.wrench_axis_F
    i_contact = DIAGNOSTICS.index("in_contact")
    i_measured = DIAGNOSTICS.index(("emx", "emy", "emz", "efx", "efy", "efz")[axis])
    last_window = int(math.floor((scenario.duration_s - 1e-9) / window_s))
    true_windows = _Windows(window_s, last_window)
    measured_windows = _Windows(window_s, last_window)
    first_contact_s = None
    nonfinite = []
    rss_first = None
    base_start = None
    base_wander = []  # (chunk end, s; max distance of the base's x, y from its start, m)
    start = time.perf_counter()
    t = 0.0
    while t < scenario.duration_s - 1e-9 and not stopped:
        t = min(t + chunk_s, scenario.duration_s)
        simulator.AdvanceTo(t)
        data, times = log.data(), log.sample_times()
        log.Clear()
        if not np.all(np.isfinite(data)):
            bad = [key for key, r in rows.items() if not np.all(np.isfinite(data[r]))]
            nonfinite.append({"until_s": t, "signals": bad})
        base_xy = data[rows["state"]][0:2]
        if base_start is None:
            base_start = base_xy[:, 0].copy()
        wander = np.linalg.norm(base_xy - base_start[:, None], axis=0)
        base_wander.append((t, float(wander.max()) if wander.size else 0.0))
        diag = data[rows["osf_diagnostics"]]
        contact = diag[i_contact] > 0.5
        if first_contact_s is None and contact.any():
            first_contact_s = float(times[np.flatnonzero(contact)[0]])
        if first_contact_s is not None:
            steady = contact & (times >= first_contact_s + scenario.metrics.settle_s)
            if steady.any():
                state = data[rows["state"]]
                poses = tool_poses(plant, state[:9, steady])
                R_WF = task_frame_rotations(task.task_frame_is_tool, poses)
                true_W = data[rows["contact_force_true_W"]][:, steady]
                true_F = in_task_frame(R_WF, np.concatenate([np.zeros_like(true_W), true_W]))
                desired = data[rows["task_reference"]][s["wrench_d_F"]][axis, steady]
                true_windows.add(times[steady], true_F[axis] - desired)
                measured_windows.add(times[steady], diag[i_measured, steady])
        rss = rss_mib()
        if rss_first is None:
            rss_first = rss
        if progress:
            wall = time.perf_counter() - start
            print(
                f"soak {name}: {t:7.1f}/{scenario.duration_s:g} s sim, {wall:7.1f} s wall, "
                f"RSS {rss if rss is not None else float('nan'):.0f} MiB",
                file=sys.stderr,
                flush=True,
            )
    wall = time.perf_counter() - start
    rss_end = rss_mib()
    first_window = None
    if first_contact_s is not None:
        first_window = int(math.floor((first_contact_s + scenario.metrics.settle_s) / window_s))

    def compare(windows: _Windows) -> dict:
        first = windows.summary(first_window) if first_window is not None else None
        last = windows.summary(last_window)
        drift = None
        if first is not None and last is not None:
            drift = {key: last[key] - first[key] for key in ("rms_N", "mean_N", "max_N")}
        every = [windows.summary(k) for k in sorted(windows.bins)]
        return {"first": first, "last": last, "drift": drift, "windows": every}

    return {
        "scenario": name,
        "status": stopped[0] if stopped else "ok",
        "duration_s": scenario.duration_s,
        "window_s": window_s,
        "first_contact_s": first_contact_s,
        "force_error_true": compare(true_windows),
        "force_error_measured": compare(measured_windows),
        "nonfinite": nonfinite,
        # How far the base strayed from where it started (nothing holds it but the
        # posture): the most over the run, and the most within each chunk.
        "base_wander_max_m": max((w for _, w in base_wander), default=0.0),
        "base_wander_m": [{"until_s": until, "max_m": w} for until, w in base_wander],
        "rss_mib_start": rss_first,
        "rss_mib_end": rss_end,
        "wall_s": wall,
        "realtime_factor": scenario.duration_s / wall if wall > 0 else None,
    }


def _line(label: str, result: dict) -> str:
    first, last, drift = result["first"], result["last"], result["drift"]
    if first is None or last is None:
        return f"{label}: no steady contact in the first or last window"
    return (
        f"{label}: first window RMS {first['rms_N']:.3f} N, mean {first['mean_N']:+.3f} N, "
        f"max {first['max_N']:.3f} N; last window RMS {last['rms_N']:.3f} N, mean "
        f"{last['mean_N']:+.3f} N, max {last['max_N']:.3f} N; drift RMS "
        f"{drift['rms_N']:+.3f} N, mean {drift['mean_N']:+.3f} N, max {drift['max_N']:+.3f} N"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m mobile_osf.diagrams.soak",
        description="A long run in chunks: force error drift, non-finite values, memory.",
    )
    parser.add_argument("name", nargs="?", default="polish_moving")
    parser.add_argument("--duration", type=float, default=600.0, help="simulated s (600)")
    parser.add_argument("--chunk", type=float, default=10.0, help="s per chunk (10)")
    parser.add_argument("--window", type=float, default=60.0, help="s per window (60)")
    parser.add_argument(
        "--bound", type=float, default=2.0, help="N: a window's true maximum above it fails (2)"
    )
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--out", help="also write the summary as JSON to this file")
    args = parser.parse_args(argv)
    result = soak(
        args.name,
        duration_s=args.duration,
        chunk_s=args.chunk,
        window_s=args.window,
        overrides=args.set,
    )
    print(f"soak {result['scenario']}: {result['duration_s']:g} s simulated in "
          f"{result['wall_s']:.0f} s ({result['realtime_factor']:.2f}x real time), "
          f"status {result['status']}")  # fmt: skip
    print(_line("force error (true)", result["force_error_true"]))
    print(_line("force error (measured)", result["force_error_measured"]))
    print(f"non-finite values: {'none' if not result['nonfinite'] else result['nonfinite']}")
    wander = result["base_wander_m"]
    last = f" ({wander[-1]['max_m'] * 100:.1f} cm in the last chunk)" if wander else ""
    print(f"base wander: at most {result['base_wander_max_m'] * 100:.1f} cm from its start{last}")
    print(f"RSS: {result['rss_mib_start']:.1f} MiB after the first chunk, "
          f"{result['rss_mib_end']:.1f} MiB at the end")  # fmt: skip
    over = [w for w in result["force_error_true"]["windows"] if w["max_N"] > args.bound]
    print(
        f"windows with a true force error over {args.bound:g} N: "
        + (", ".join(f"{w['from_s']:g} s ({w['max_N']:.2f} N)" for w in over) if over else "none")
    )
    if args.out:
        import json

        Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    return 0 if result["status"] == "ok" and not result["nonfinite"] and not over else 1


if __name__ == "__main__":
    raise SystemExit(main())
