"""``study``: a scenario's runs over variants, a grid of settings and seeds, as tasks on
dask.distributed, each run written as it lands.

Why: a question like "how much does the dynamically consistent velocity command buy, and
where does the method break as the base gets faster or the link slower" is hundreds of
runs; they are independent, so they run side by side, on the machine's cores by default
(a LocalCluster of single-threaded worker processes) or on a cluster's workers
(``--scheduler tcp://host:8786``).

A study file (YAML, :class:`StudyFile` plus the ``set``, ``variants`` and ``grid``
mappings, see :func:`load_study`) names the built-in scenarios, the settings every run
gets, the variants, the grid (cartesian product) and the seeds per point. Every setting is
applied exactly like ``--set KEY=VALUE``; every run's scenario is built and checked before
the first run starts, so bad input costs no simulation and writes nothing.

The engine (:func:`run_study`) is the one ``mobile-osf sweep`` uses too: it sends each
:class:`RunSpec` to an executor (this process, a LocalCluster or a scheduler), and writes
each finished run (``run.json``, ``metrics.json``, ``log.npz``) as it lands, so an
interrupted study loses only the runs in flight; ``--resume`` skips the runs whose
``run.json`` holds the same key, a hash of the run's full settings. A run that raises or
stops early is a row with its error, not the end of the study.
"""

import contextlib
import copy
import hashlib
import itertools
import json
import logging
import math
import os
import re
import shutil
import signal
import socket
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load, yaml_load_typed

from mobile_osf.controllers.checks import check_value, leaves, rng, text
from mobile_osf.diagrams.experiment import make_experiment
from mobile_osf.diagrams.run import (
    build_scenario,
    override_keys,
    parse_override,
    run,
    scenario_names,
)
from mobile_osf.diagrams.scenario import (
    MAX_DURATION_S,
    Scenario,
    ScenarioError,
    check_yaml_fields,
    validate_scenario,
)
from mobile_osf.diagrams.sweep import DEFAULT_METRICS, parse_metric
from mobile_osf.diagrams.yaml_input import (
    is_exponent_number,
    read_scenario_file,
    reject_tags,
    yaml_problem,
)

STUDIES_DIR = Path(__file__).resolve().parent / "studies"

# A study is tens to a few hundred runs; past this it is almost surely a typo in the grid.
MAX_RUNS = 5000

# The sections whose ``seed`` field draws a run's noise; seed k adds k to each of them, so
# seed 0 is the scenario exactly as ``mobile-osf run`` simulates it.
SEEDED_SECTIONS = ("arm_friction", "base_drive", "link", "odometry", "force_sensor")

# The untyped sections of a study file: their values are any YAML, applied as --set text.
UNTYPED_SECTIONS = ("set", "variants", "grid")

# A study's log keeps every LOG_EVERY-th sample (100 Hz of the 1 kHz log): enough to plot a
# run, a tenth of the bytes to ship from a worker and keep.
LOG_EVERY = 10

_UNSAFE = re.compile(r"[^A-Za-z0-9._+=,-]+")
_MAX_LABEL = 150


@dataclass(kw_only=True)
class StudyFile:
    """The typed fields of a study file; ``set``, ``variants`` and ``grid`` are read beside
    them (:func:`load_study`)."""

    # What the study asks, a paragraph for study.md.
    description: str = text("")
    # The built-in scenarios every point runs (``mobile-osf list``), at least one.
    scenarios: list[str] = field(default_factory=list)
    # Simulated time of every run, s, in [0, 86400]; 0 keeps each scenario's own. Applied
    # first, like ``--set duration_s=...``, so a --set on the command line overrides it.
    duration_s: float = rng(0.0, low=0, high=MAX_DURATION_S, unit="s")
    # Runs per point, in [1, 100], seed k = 0, 1, ... adding k to every section's seed
    # (SEEDED_SECTIONS).
    seeds: int = rng(1, low=1, high=100)
    # The metrics tabulated and plotted (``mobile-osf sweep --metric`` syntax: KEY,
    # KEY.x|y|z, KEY.max); empty: sweep's defaults.
    metrics: list[str] = field(default_factory=list)
    # Values of the first grid key marked on its plots (the paper's own points), at most
    # 20, each in [-1e9, 1e9].
    marks: list[float] = rng([], low=-1e9, high=1e9, max_size=20)


@dataclass(frozen=True)
class RunSpec:
    """One run of a study, as sent to a worker: its settings (the whole Scenario as YAML)
    and what it is in the study."""

    key: str  # hash of ``settings``: the run's identity for --resume
    label: str  # its folder's name
    scenario: str
    variant: str | None
    point: dict  # grid key -> value
    seed: int
    settings: str  # yaml_dump_typed of the Scenario
    log_every: int = LOG_EVERY


@dataclass
class StudyPlan:
    """A checked study, ready to run."""

    name: str
    description: str
    scenarios: list[str]
    variants: list[str]  # empty: no variants
    grid: dict[str, list]  # key -> values (parsed YAML)
    seeds: int
    metrics: list[str]
    marks: list[float]
    runs: list[RunSpec]
    source: str  # the study file
    overrides: list[str] = field(default_factory=list)  # the command line's --set


def settings_key(settings: str) -> str:
    """The run's key: the first 16 hex digits of the SHA-256 of its settings' YAML."""
    return hashlib.sha256(settings.encode()).hexdigest()[:16]


def set_text(value: object) -> str:
    """A YAML value as ``--set KEY=text`` writes it (JSON is YAML's flow syntax; a number
    in exponent notation, which YAML 1.1 leaves as text, stays the number)."""
    if is_exponent_number(value):
        return str(value)
    return json.dumps(value)


def value_text(value: object) -> str:
    """A value as a label or a table shows it: text as it is, the rest as --set writes it."""
    return value if isinstance(value, str) else set_text(value)


def _safe(text_: str) -> str:
    return _UNSAFE.sub("_", text_).strip("_") or "v"


def study_path(name_or_file: str) -> Path:
    """The built-in study ``NAME`` (studies/NAME.yaml) or the file given; ScenarioError
    naming both kinds when it is neither."""
    builtin = STUDIES_DIR / f"{name_or_file}.yaml"
    if "/" not in name_or_file and builtin.is_file():
        return builtin
    path = Path(name_or_file)
    if path.suffix in (".yaml", ".yml") or path.exists():
        return path
    raise ScenarioError(
        f"unknown study {name_or_file!r}: a study file (.yaml) or one of: "
        + ", ".join(study_names())
    )


def study_names() -> list[str]:
    """The built-in studies, by name."""
    return sorted(p.stem for p in STUDIES_DIR.glob("*.yaml"))


def _read_document(path: Path) -> dict:
    """The study file's untyped mapping; one-line errors naming the file."""
    where = f"study file {str(path)!r}"
    try:
        content = read_scenario_file(path)
        reject_tags(content, where)
    except ValueError as e:
        raise ScenarioError(str(e).replace("scenario file", "study file")) from None
    try:
        raw = yaml_load(data=content)
    except (RuntimeError, OSError, yaml.YAMLError) as e:
        raise ScenarioError(f"cannot read {where}: {yaml_problem(e)}") from None
    if not isinstance(raw, dict):
        raise ScenarioError(f"{where} must be a mapping of study fields, got {raw!r}")
    return raw


def _typed_fields(raw: dict, where: str) -> StudyFile:
    """The typed part of the document, checked like a scenario's fields (names the field
    and its range)."""
    typed = {k: v for k, v in raw.items() if k not in UNTYPED_SECTIONS}
    known = sorted([*(leaf.name for leaf in leaves(StudyFile)), *UNTYPED_SECTIONS])
    for key in typed:
        if key not in known:
            raise ScenarioError(f"{where}: unknown field {key!r} (known: {', '.join(known)})")
    try:
        check_yaml_fields(typed, StudyFile)
        study = yaml_load_typed(schema=StudyFile, data=yaml.safe_dump(typed)) if typed else None
    except ScenarioError as e:
        raise ScenarioError(f"{where}: {e}") from None
    except (RuntimeError, ValueError, TypeError) as e:
        raise ScenarioError(f"{where}: {str(e).strip().splitlines()[0]}") from None
    study = study or StudyFile()
    for leaf in leaves(StudyFile):
        value = getattr(study, leaf.name)
        if leaf.kind == list[str]:
            bad = [v for v in value if not isinstance(v, str) or not v.strip()]
            message = f"{leaf.name} must be a list of names, got {bad[0]!r}" if bad else None
        else:
            message = check_value(leaf.name, value, leaf.kind, leaf.spec)
        if message is not None:
            raise ScenarioError(f"{where}: {message}")
    return study


def _settings(raw: object, section: str) -> list[str]:
    """A ``KEY: value`` mapping (``set``, a variant) as --set texts."""
    if raw is None:
        return []
    if not isinstance(raw, dict):
        raise ScenarioError(f"{section} must be a mapping of KEY: value, got {raw!r}")
    texts = []
    for key, value in raw.items():
        item = f"{key}={set_text(value)}"
        try:
            parse_override(item)
        except ScenarioError as e:
            raise ScenarioError(f"{section}: {e}") from None
        texts.append(item)
    return texts


def _grid(raw: object) -> dict[str, list]:
    """The grid: KEY -> a non-empty list of distinct values."""
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ScenarioError(f"grid must be a mapping of KEY: [values], got {raw!r}")
    grid = {}
    for key, values in raw.items():
        if not isinstance(values, list) or not values:
            raise ScenarioError(f"grid.{key} must be a non-empty list of values, got {values!r}")
        if key in ("name", "hardware"):
            raise ScenarioError(f"grid.{key}: {key} cannot be a grid key (use variants)")
        try:
            parse_override(f"{key}=0")
        except ScenarioError as e:
            raise ScenarioError(f"grid.{key}: {e}") from None
        for i, value in enumerate(values):
            # 10 and 10.0 are one value (as --vary has it); true and 1 are not.
            if any(
                v == value and isinstance(v, bool) == isinstance(value, bool) for v in values[:i]
            ):
                raise ScenarioError(f"grid.{key} lists {value_text(value)} twice")
        grid[str(key)] = values
    return grid


def load_study(name_or_file: str) -> tuple[str, StudyFile, list[str], dict, dict, Path]:
    """Reads a study: (name, typed fields, --set texts of ``set``, variants name -> --set
    texts, grid key -> values, its path). Raises ScenarioError, one line naming the file
    and the field."""
    path = study_path(name_or_file)
    where = f"study file {str(path)!r}"
    raw = _read_document(path)
    study = _typed_fields(raw, where)
    try:
        sets = _settings(raw.get("set"), "set")
        variants_raw = raw.get("variants") or {}
        if not isinstance(variants_raw, dict):
            raise ScenarioError(
                f"variants must be a mapping of NAME: {{KEY: value}}, got {variants_raw!r}"
            )
        variants = {str(n): _settings(v, f"variants.{n}") for n, v in variants_raw.items()}
        grid = _grid(raw.get("grid"))
    except ScenarioError as e:
        raise ScenarioError(f"{where}: {e}") from None
    if not study.scenarios:
        raise ScenarioError(f"{where}: scenarios must name at least one scenario")
    names = scenario_names()
    for scenario in study.scenarios:
        if scenario not in names:
            raise ScenarioError(
                f"{where}: scenarios: unknown scenario {scenario!r} (one of: {', '.join(names)})"
            )
    for spec in study.metrics:
        try:
            parse_metric(spec)
        except ScenarioError as e:
            raise ScenarioError(f"{where}: metrics: {str(e).removeprefix('--metric ')}") from None
    return path.stem, study, sets, variants, grid, path


def _label(scenario: str, variant: str | None, point: dict, seed: int, seeds: int) -> str:
    parts = [scenario]
    if variant is not None:
        parts.append(f"variant={variant}")
    parts += [f"{k}={value_text(v)}" for k, v in point.items()]
    if seeds > 1:
        parts.append(f"seed={seed}")
    return _safe(",".join(parts))[:_MAX_LABEL]


def with_seed(scenario: Scenario, seed: int) -> Scenario:
    """``scenario`` with ``seed`` added to each seeded section's seed (validated again: the
    sum must stay in the seed's range)."""
    for section in SEEDED_SECTIONS:
        config = getattr(scenario, section)
        config.seed += seed
    return validate_scenario(scenario)


def unique_labels(labels: Iterable[str]) -> list[str]:
    """The labels with a ``-2``, ``-3`` ... suffix on repeats (a long label cut short may
    meet another)."""
    seen: set[str] = set()
    out = []
    for label in labels:
        base, n = label, 2
        while label in seen:
            label, n = f"{base}-{n}", n + 1
        seen.add(label)
        out.append(label)
    return out


def spec_for(
    scenario: Scenario,
    *,
    label: str,
    variant: str | None,
    point: dict,
    seed: int,
    log_every: int,
) -> RunSpec:
    """The RunSpec of a built scenario: its settings' YAML and their key."""
    settings = yaml_dump_typed(scenario)
    return RunSpec(
        key=settings_key(settings),
        label=label,
        scenario=scenario.name,
        variant=variant,
        point=point,
        seed=seed,
        settings=settings,
        log_every=log_every,
    )


def plan_study(name_or_file: str, *, overrides: Sequence[str] = ()) -> StudyPlan:
    """Reads the study and builds and checks the scenario of every run (ranges, and once
    per point what make_experiment checks: IK reach, the start outside surfaces, wiring).
    Raises ScenarioError naming the first bad input; runs nothing, writes nothing."""
    name, study, sets, variants, grid, path = load_study(name_or_file)
    for text_ in overrides:
        parse_override(text_)
    clash = override_keys(overrides) & set(grid)
    if clash:
        raise ScenarioError(f"--set {sorted(clash)[0]} is a grid key of study {name}; keep one")
    for variant, texts in variants.items():
        clash = override_keys(texts) & set(grid)
        if clash:
            raise ScenarioError(
                f"variants.{variant} sets {sorted(clash)[0]}, a grid key of study {name}"
            )
    points = [dict(zip(grid, values, strict=True)) for values in itertools.product(*grid.values())]
    variant_names: list[str | None] = list(variants) or [None]
    count = len(study.scenarios) * len(variant_names) * len(points) * study.seeds
    if count > MAX_RUNS:
        raise ScenarioError(f"study {name} has {count} runs, more than the {MAX_RUNS} allowed")
    first = [f"duration_s={study.duration_s!r}"] if study.duration_s > 0 else []
    runs = []
    for scenario_name, variant, point in itertools.product(study.scenarios, variant_names, points):
        point_sets = [f"{k}={set_text(v)}" for k, v in point.items()]
        layers = [*first, *sets, *variants.get(variant, []), *point_sets, *overrides]
        where = ", ".join(
            [scenario_name]
            + ([f"variant {variant}"] if variant else [])
            + [f"{k}={value_text(v)}" for k, v in point.items()]
        )
        try:
            base = build_scenario(scenario_name, overrides=layers)
            make_experiment(base)  # builds on a copy; seeds change no structure
            for seed in range(study.seeds):
                scenario = with_seed(copy.deepcopy(base), seed)
                label = _label(scenario_name, variant, point, seed, study.seeds)
                runs.append(
                    spec_for(
                        scenario,
                        label=label,
                        variant=variant,
                        point=point,
                        seed=seed,
                        log_every=LOG_EVERY,
                    )
                )
        except ValueError as e:  # ScenarioError, and make_experiment's checks
            raise ScenarioError(f"study {name}, {where}: {e}") from None
    labels = unique_labels(r.label for r in runs)
    runs = [replace(r, label=label) for r, label in zip(runs, labels, strict=True)]
    return StudyPlan(
        name=name,
        description=study.description,
        scenarios=list(study.scenarios),
        variants=list(variants),
        grid=grid,
        seeds=study.seeds,
        metrics=list(dict.fromkeys(study.metrics)) or list(DEFAULT_METRICS),
        marks=list(study.marks),
        runs=runs,
        source=str(path),
        overrides=list(overrides),
    )


# ---------------------------------------------------------------------------------------
# The task and its executors.


def _one_line(text_: str) -> str:
    return " ".join(str(text_).split())[:500] or "no message"


def execute_run(spec: RunSpec) -> dict:
    """Runs one study run (on a worker, or in this process) and returns its record:
    status ``ok``, ``stopped`` (a non-finite state ended it early) or ``error`` (it
    raised), the error's one line, metrics.json's content and the log (every
    ``log_every``-th sample). Never raises: a failed run is a row, not the study's end."""
    start = time.perf_counter()
    record = {"key": spec.key, "host": socket.gethostname(), "pid": os.getpid()}
    try:
        scenario = validate_scenario(yaml_load_typed(schema=Scenario, data=spec.settings))
        result = run(scenario=scenario, out_dir=None)
        status = result.metrics.get("status")
        record.update(
            status="ok" if status == "ok" else "stopped",
            error=None if status == "ok" else _one_line(status),
            metrics=result.metrics,
            log={k: v[..., :: spec.log_every] for k, v in result.log.items()},
        )
    except Exception as e:  # a run's failure is its row; the study goes on
        record.update(
            status="error", error=_one_line(f"{type(e).__name__}: {e}"), metrics={}, log={}
        )
    record["task_wall_s"] = time.perf_counter() - start
    return record


def _error_record(spec: RunSpec, error: BaseException) -> dict:
    """The record of a run whose task never returned (its worker died, say)."""
    return {
        "key": spec.key,
        "status": "error",
        "error": _one_line(f"{type(error).__name__}: {error}"),
        "metrics": {},
        "log": {},
        "host": None,
        "pid": None,
        "task_wall_s": None,
    }


Submit = Callable[[Sequence[RunSpec]], Iterator[tuple[RunSpec, dict]]]


@dataclass
class Executor:
    """Where runs execute: ``submit(specs)`` yields (spec, record) as each finishes;
    ``workers`` is how many run at once; ``where`` says it for study.md."""

    submit: Submit
    workers: int
    where: str


def _in_process(specs: Sequence[RunSpec]) -> Iterator[tuple[RunSpec, dict]]:
    for spec in specs:
        yield spec, execute_run(spec)


def default_workers() -> int:
    """The machine's usable cores."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1


SCHEDULER_ADDRESS = re.compile(r"(tcp|tls|ucx|ws|wss)://[^\s/:]+:\d{1,5}")


def check_scheduler_address(address: str) -> None:
    """``--scheduler`` must be PROTOCOL://HOST:PORT (tcp://host:8786)."""
    if not SCHEDULER_ADDRESS.fullmatch(address):
        raise ScenarioError(f"--scheduler must be an address like tcp://host:8786, got {address!r}")


@contextlib.contextmanager
def executor(*, workers: int | None = None, scheduler: str | None = None) -> Iterator[Executor]:
    """An :class:`Executor`: ``workers=0`` runs in this process; otherwise a dask
    LocalCluster of ``workers`` (default: the cores) single-threaded worker processes, or
    the workers of the scheduler at ``scheduler``. Raises ScenarioError when the scheduler
    cannot be reached (nothing has run)."""
    if scheduler is None and workers == 0:
        yield Executor(submit=_in_process, workers=1, where="this process")
        return
    from distributed import Client, LocalCluster

    with contextlib.ExitStack() as stack:
        if scheduler is not None:
            try:
                client = stack.enter_context(Client(scheduler, timeout=10))
            except (OSError, TimeoutError) as e:
                raise ScenarioError(
                    f"--scheduler {scheduler!r}: cannot connect: {_one_line(e)}"
                ) from None
            count = len(client.scheduler_info()["workers"])
            where = f"the dask scheduler at {scheduler} ({count} workers when it started)"
        else:
            count = workers or default_workers()
            # Ctrl-C in a terminal reaches the whole process group: the local nannies and
            # workers are started with SIGINT ignored (inherited; Python then installs no
            # handler of its own), so only this process stops and cancels the runs,
            # instead of every worker printing its own traceback.
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
            try:
                cluster = stack.enter_context(
                    LocalCluster(
                        n_workers=count,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=None,
                        silence_logs=logging.ERROR,
                    )
                )
            finally:
                signal.signal(signal.SIGINT, previous)
            client = stack.enter_context(Client(cluster))
            where = f"a dask LocalCluster of {count} single-threaded worker processes"
        yield Executor(submit=lambda specs: _on_dask(client, specs), workers=count, where=where)


def _on_dask(client, specs: Sequence[RunSpec]) -> Iterator[tuple[RunSpec, dict]]:
    """Submits every run and yields each as it completes; a task that never returned (a
    worker lost) is an error record. Leaving early (Ctrl-C) cancels what is left."""
    from distributed import as_completed

    futures = {
        client.submit(
            execute_run, spec, key=f"mobile-osf-{spec.key}-{spec.label}"[:200], pure=False
        ): spec
        for spec in specs
    }
    try:
        for future in as_completed(futures):
            spec = futures[future]
            try:
                record = future.result()
            except Exception as e:
                record = _error_record(spec, e)
            future.release()
            yield spec, record
    finally:
        client.cancel(list(futures))


# ---------------------------------------------------------------------------------------
# The engine: run what is not done, write each run as it lands.


class StudyProgress:
    """A one-line bar on stderr: runs done / total, failed, elapsed and ETA (from the
    rate of the runs finished in this session). On a terminal it redraws in place; into a
    file, a line per run."""

    def __init__(self, title: str, total: int, done: int, enabled: bool):
        self._title, self._total, self._done = title, total, done
        self._enabled = enabled
        self._tty = sys.stderr.isatty()
        self._start = time.perf_counter()
        self._finished = 0  # in this session
        self._failed = 0

    def _line(self) -> str:
        fraction = self._done / self._total if self._total else 1.0
        bar = "#" * int(30 * fraction)
        elapsed = time.perf_counter() - self._start
        remaining = self._total - self._done
        eta = elapsed / self._finished * remaining if self._finished else None
        failed = f", {self._failed} failed" if self._failed else ""
        return (
            f"{self._title}: [{bar:<30}] {self._done}/{self._total} runs{failed}, "
            f"{_clock(elapsed)} elapsed, ETA {_clock(eta) if eta is not None else '--'}"
        )

    def draw(self) -> None:
        if self._enabled:
            sys.stderr.write(f"\r{self._line()}\033[K" if self._tty else f"{self._line()}\n")
            sys.stderr.flush()

    def clear(self) -> None:
        """Clears the bar's line on a terminal, before other output."""
        if self._enabled and self._tty:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()

    def finished(self, ok: bool) -> None:
        self._done += 1
        self._finished += 1
        self._failed += 0 if ok else 1
        self.draw()

    def close(self) -> None:
        if self._enabled and self._tty:
            sys.stderr.write("\n")
            sys.stderr.flush()


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}" if hours else f"{rest // 60}:{rest % 60:02d}"


def _jsonable(value: object) -> object:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value


def run_row(spec: RunSpec, record: dict) -> dict:
    """run.json: what the run is in the study and how it ended (metrics.json beside it)."""
    return {
        "key": spec.key,
        "label": spec.label,
        "scenario": spec.scenario,
        "variant": spec.variant,
        "point": _jsonable(spec.point),
        "seed": spec.seed,
        "status": record["status"],
        "error": record["error"],
        "wall_s": record["metrics"].get("wall_s"),
        "task_wall_s": record.get("task_wall_s"),
        "host": record.get("host"),
        "pid": record.get("pid"),
    }


def write_run(runs_dir: Path, spec: RunSpec, record: dict) -> None:
    """Writes ``runs_dir/<label>/``: metrics.json and log.npz (when the run produced them)
    and run.json, staged in a hidden folder and renamed, so a folder with a run.json is a
    whole run (what --resume trusts)."""
    target = runs_dir / spec.label
    staging = runs_dir / f".{spec.label}.partial"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    try:
        if record["metrics"]:
            (staging / "metrics.json").write_text(json.dumps(record["metrics"], indent=2) + "\n")
        if record["log"]:
            np.savez_compressed(staging / "log.npz", **record["log"])
        row = run_row(spec, record)
        (staging / "run.json").write_text(json.dumps(row, indent=2, default=str) + "\n")
        if target.exists():
            shutil.rmtree(target)
        staging.rename(target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def finished_runs(runs_dir: Path) -> dict[str, dict]:
    """The runs already written under ``runs_dir``, by key: run.json's row with its
    metrics.json as ``metrics``. Runs that raised (status ``error``) are left out, so
    --resume tries them again; a folder without a readable run.json is no run."""
    done = {}
    if not runs_dir.is_dir():
        return done
    for path in sorted(runs_dir.glob("*/run.json")):
        try:
            row = json.loads(path.read_text())
            metrics_path = path.parent / "metrics.json"
            metrics = json.loads(metrics_path.read_text()) if metrics_path.exists() else {}
        except (OSError, ValueError):
            continue
        if row.get("status") in ("ok", "stopped") and "key" in row:
            done[row["key"]] = {**row, "metrics": metrics, "folder": path.parent.name}
    return done


@dataclass
class StudyRun:
    """What a study's execution produced: a row (run.json's, with ``metrics``) per run in
    the plan's order, which of them came from an earlier session, and the timing."""

    rows: list[dict]
    resumed: int
    executed: int
    wall_s: float
    workers: int
    where: str
    interrupted: bool = False

    @property
    def runs_per_hour(self) -> float | None:
        """Runs finished in this session per wall-clock hour."""
        return 3600.0 * self.executed / self.wall_s if self.executed and self.wall_s > 0 else None


def run_study(
    runs: Sequence[RunSpec],
    *,
    title: str,
    runs_dir: Path,
    pool: Executor,
    resume: bool = False,
    progress: bool = False,
    on_run: Callable[[int, int, RunSpec, dict], None] | None = None,
) -> StudyRun:
    """Runs every spec not already done (with ``resume``: a run.json under ``runs_dir``
    with its key) on ``pool``, writing each as it lands (:func:`write_run`), with a
    progress bar headed ``title`` on stderr if ``progress``. ``on_run(i,
    total, spec, row)`` is called after each is written. Ctrl-C stops it: the runs written
    stay, ``interrupted`` says so, and the KeyboardInterrupt is not re-raised."""
    runs_dir.mkdir(parents=True, exist_ok=True)
    done = finished_runs(runs_dir) if resume else {}
    keys = {spec.key for spec in runs}
    rows = {key: row for key, row in done.items() if key in keys}
    todo = [spec for spec in runs if spec.key not in rows]
    bar = StudyProgress(title, len(runs), len(rows), progress)
    bar.draw()
    start = time.perf_counter()
    executed = 0
    interrupted = False
    try:
        for spec, record in pool.submit(todo):
            write_run(runs_dir, spec, record)
            rows[spec.key] = {**run_row(spec, record), "metrics": record["metrics"]}
            executed += 1
            bar.clear()
            if on_run is not None:
                on_run(len(rows), len(runs), spec, rows[spec.key])
            bar.finished(record["status"] == "ok")
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
    return StudyRun(
        rows=[rows[spec.key] for spec in runs if spec.key in rows],
        resumed=len(runs) - len(todo),
        executed=executed,
        wall_s=time.perf_counter() - start,
        workers=pool.workers,
        where=pool.where,
        interrupted=interrupted,
    )


def run_line(i: int, total: int, spec: RunSpec, row: dict) -> str:
    """The line a finished run prints: ``[i/total] label: status, T s simulated in W s
    wall`` (the error instead of the status when it failed)."""
    from mobile_osf.diagrams.report import fmt

    metrics = row["metrics"]
    status = "ok" if row["status"] == "ok" else row["error"]
    if not metrics:
        return f"[{i}/{total}] {spec.label}: {status}"
    return (
        f"[{i}/{total}] {spec.label}: {status}, {fmt(metrics.get('duration_s'), 's', 3)} "
        f"simulated in {fmt(metrics.get('wall_s'), 's', 3)} wall"
    )
