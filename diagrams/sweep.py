"""``sweep``: one scenario run once per value of one or more settings, the chosen metrics of
every run side by side in a table and a plot.

Why: the paper could only show two base speeds (a 30 s and a 10 s ellipse); a sweep shows
how the error grows with the base speed (``posture.ellipse_period_s``), with the velocity
loop's rate (``velocity.period_s``, ``base_servo.period_s``), with the controller's model
mismatch (``controller_model.base_inertia=diagonal,full``), with the force loop's gains
(``gains.*``), and so on.

Each value is applied exactly like ``--set KEY=VALUE`` (after the scenario file and the
``--set`` overrides); several ``--vary`` give their cartesian product (at most
:data:`MAX_RUNS` runs). Every combination is built and checked before the first run, so a
bad value fails fast and nothing is written. The runs execute on the study engine
(diagrams/study.py), in this process unless workers or a scheduler are given.
``DIR/sweep-NAME/`` holds one folder per run (run.json, metrics.json, the full log.npz),
``sweep.json``, ``sweep.md`` and ``sweep.png``; it is staged in a hidden folder next to it
and renamed at the end, so an interrupted sweep leaves nothing half-written.
"""

import contextlib
import itertools
import json
import math
import os
import re
import shlex
import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

import yaml
from pydrake.common.yaml import yaml_load

from mobile_osf.diagrams.environment import describe, versions
from mobile_osf.diagrams.experiment import make_experiment
from mobile_osf.diagrams.report import fmt
from mobile_osf.diagrams.run import build_scenario, override_keys, parse_override
from mobile_osf.diagrams.scenario import Scenario, ScenarioError
from mobile_osf.diagrams.yaml_input import reject_tags

if TYPE_CHECKING:  # study.py imports this module; the engine is imported where it runs
    from mobile_osf.diagrams.study import Executor

# A sweep is a handful to a few dozen runs; more is almost always a typo in a --vary.
MAX_RUNS = 50

# The numeric keys of metrics.json (diagrams/run.py, compute_metrics): None for a number,
# else the length of the list (planned_liftoff_windows_s, a list of [start, end] pairs of
# any length, and registrations, one record per re-registration of the base, are not).
METRIC_KEYS: dict[str, int | None] = {
    "duration_s": None,
    "settle_s": None,
    "switch_settle_s": None,
    "first_contact_s": None,
    "position_error_max_m": 3,
    "position_error_rms_m": 3,
    "motion_error_max_m": None,
    "position_error_true_max_m": 3,
    "position_error_true_rms_m": 3,
    "motion_error_true_max_m": None,
    "orientation_error_true_max_rad": None,
    "orientation_error_max_rad": None,
    "orientation_error_rms_rad": None,
    "force_error_max_N": None,
    "force_error_rms_N": None,
    "force_error_p95_N": None,
    "force_error_max_all_N": None,
    "moment_error_max_Nm": 2,
    "torque_peak_fraction": 6,
    "torque_rate_peak_Nm_per_ms": 6,
    "torque_saturated_fraction_of_ticks": None,
    "singularity_floor_fraction_of_ticks": None,
    "edge_rule_fraction_of_ticks": None,
    "search_bounded_fraction_of_ticks": None,
    "joint_limit_fraction_of_ticks": None,
    "base_speed_max_mps": None,
    "contact_extent_m": 2,
    "coverage_fraction": None,
    "dose_cv": None,
    "contact_lost_s": None,
    "contact_lost_true_s": None,
    "planned_liftoffs": None,
    "landing_bounce_s": None,
    "force_error_true_max_N": None,
    "force_error_true_rms_N": None,
    "force_error_true_p95_N": None,
    "force_step_overshoot_fraction": None,
    "force_step_overshoot_true_fraction": None,
    "force_settle_s": None,
    "force_settle_true_s": None,
    "force_settle_mean_s": None,
    "force_settle_mean_true_s": None,
    "realtime_factor": None,
    "wall_s": None,
}

# Entries of a list metric: key.x, key.y, key.z (its first three), key.max (its largest).
COMPONENTS = {"x": 0, "y": 1, "z": 2}

# Without --metric: these, less the ones that are null in every run (force errors in free
# motion, say); base_speed_max_mps only when the base moves.
DEFAULT_METRICS = (
    "position_error_max_m.x",
    "motion_error_max_m",
    "force_error_max_N",
    "force_error_rms_N",
    "torque_peak_fraction.max",
    "base_speed_max_mps",
    "realtime_factor",
)

# Characters kept in a run's folder name; the rest of a value becomes "_".
_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")
_MAX_LABEL = 120


def split_values(text: str) -> list[str]:
    """Splits ``V1,V2,...`` on the commas outside brackets, braces and quotes, so a YAML list
    or mapping (``[0, 1, 2]``) or a quoted string stays one value. Raises ScenarioError on an
    empty value or unbalanced brackets or quotes."""
    items, depth, quote, start, previous = [], 0, None, 0, None
    for i, c in enumerate(text):
        if quote is not None:
            if c == quote:
                quote = None
        elif c in "'\"" and previous in (None, "[", "{", ",", ":"):
            quote = c  # a quote opens a YAML scalar only where a scalar starts
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
            if depth < 0:
                raise ScenarioError(f"unbalanced {c!r} in {text!r}")
        elif c == "," and depth == 0:
            items.append(text[start:i])
            start = i + 1
        if not c.isspace():
            previous = c
    if quote is not None:
        raise ScenarioError(f"unclosed quote in {text!r}")
    if depth != 0:
        raise ScenarioError(f"unclosed bracket in {text!r}")
    items.append(text[start:])
    items = [item.strip() for item in items]
    if not all(items):
        raise ScenarioError(f"empty value in {text!r}")
    return items


def yaml_value(text: str) -> object:
    """The value ``--set KEY=text`` would give (as YAML reads it, before the field's type;
    exponent notation, 1e2, is a number as with --set; a YAML tag is refused)."""
    try:
        reject_tags(text, f"value {text!r}")
    except ValueError as e:
        raise ScenarioError(str(e)) from None
    try:
        return yaml_load(data=parse_override(f"v={text}"))["v"]
    except (yaml.YAMLError, RuntimeError, ValueError, KeyError, TypeError) as e:
        why = getattr(e, "problem", None) or str(e).strip().split("\n")[0]
        raise ScenarioError(f"{text!r} is not a YAML value: {why}") from None


def parse_vary(text: str) -> tuple[str, list[str]]:
    """``KEY=V1,V2,...`` as (KEY, [V1, V2, ...]) (the values' text, see :func:`split_values`).
    Raises ScenarioError naming the --vary when it is malformed or lists a value twice."""
    if "=" not in text:
        raise ScenarioError(f"--vary expects KEY=V1,V2,..., got {text!r}")
    key, values = text.split("=", 1)
    key = key.strip()
    try:
        parse_override(f"{key}=0")
        if key == "name":
            raise ScenarioError("the scenario's name cannot be varied")
        items = split_values(values)
        parsed = [yaml_value(v) for v in items]
    except ScenarioError as e:
        raise ScenarioError(f"--vary {text!r}: {str(e).removeprefix('--set ')}") from None
    for i, value in enumerate(parsed):
        for j in range(i):
            if parsed[j] == value and isinstance(parsed[j], bool) == isinstance(value, bool):
                raise ScenarioError(f"--vary {key} lists {items[i]!r} twice")
    return key, items


def _safe(text: str) -> str:
    return _UNSAFE.sub("_", text).strip("_") or "v"


def run_label(values: dict[str, str]) -> str:
    """A run's folder name: ``key=value`` for each varied key, joined by commas (characters
    other than letters, digits and ``._+-`` in a value become ``_``)."""
    return ",".join(f"{key}={_safe(text)}" for key, text in values.items())[:_MAX_LABEL]


def parse_metric(spec: str) -> tuple[str, str | None]:
    """``key``, ``key.x|y|z`` or ``key.max`` as (key, component); ScenarioError if it is not
    a metric of metrics.json or the component does not fit it."""
    key, _, component = spec.strip().partition(".")
    if key not in METRIC_KEYS:
        raise ScenarioError(f"--metric {spec!r}: no such metric (one of: {', '.join(METRIC_KEYS)})")
    size = METRIC_KEYS[key]
    if size is None:
        if component:
            raise ScenarioError(f"--metric {spec!r}: {key} is a number, use {key!r}")
        return key, None
    allowed = [c for c, i in COMPONENTS.items() if i < size] + ["max"]
    if component not in allowed:
        raise ScenarioError(
            f"--metric {spec!r}: {key} is a list of {size}, use "
            + " or ".join(f"{key}.{c}" for c in allowed)
        )
    return key, component


def metric_value(metrics: dict, spec: str) -> float | None:
    """The value of metric ``spec`` (see :func:`parse_metric`) in ``metrics``, None when it
    is missing or not a finite number."""

    def number(v: object) -> float | None:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            return None
        return float(v)

    key, component = parse_metric(spec)
    value = metrics.get(key)
    if component is None:
        return number(value)
    if not isinstance(value, list):
        return None
    if component == "max":
        numbers = [n for n in map(number, value) if n is not None]
        return max(numbers) if numbers else None
    index = COMPONENTS[component]
    return number(value[index]) if index < len(value) else None


@dataclass
class Combination:
    """One run of the sweep: the varied values (their text) and the scenario they make."""

    label: str
    texts: dict[str, str]
    scenario: Scenario

    @property
    def values(self) -> dict[str, object]:
        return {key: yaml_value(text) for key, text in self.texts.items()}


@dataclass
class SweepPlan:
    """A checked sweep, ready to run."""

    name: str
    vary: dict[str, list[str]]
    combinations: list[Combination]
    metrics: list[str]
    default_metrics: bool
    overrides: list[str] = field(default_factory=list)
    scenario_file: str | None = None
    duration_s: float | None = None

    def command(self) -> str:
        """The command line that makes this sweep (for sweep.md)."""
        args = ["mobile-osf", "sweep", self.name]
        for key, texts in self.vary.items():
            args += ["--vary", f"{key}={','.join(texts)}"]
        for text in self.overrides:
            args += ["--set", text]
        if self.scenario_file is not None:
            args += ["--scenario-file", self.scenario_file]
        if self.duration_s is not None:
            args += ["--duration", f"{self.duration_s:g}"]
        if not self.default_metrics:
            for spec in self.metrics:
                args += ["--metric", spec]
        return shlex.join(args)


def plan_sweep(
    name: str,
    *,
    vary: Sequence[str],
    overrides: Sequence[str] = (),
    scenario_file: str | None = None,
    duration_s: float | None = None,
    metrics: Sequence[str] = (),
) -> SweepPlan:
    """Parses the ``--vary`` and ``--metric`` options and builds and checks the scenario of
    every combination (what ``make_experiment`` checks too: ranges, IK reach, wiring).
    Raises ScenarioError naming the first bad input; runs nothing, writes nothing."""
    if not vary:
        raise ScenarioError("sweep needs at least one --vary KEY=V1,V2,...")
    table: dict[str, list[str]] = {}
    for text in vary:
        key, texts = parse_vary(text)
        if key in table:
            raise ScenarioError(f"--vary {key} is given twice; list all its values in one")
        table[key] = texts
    set_keys = override_keys(overrides)
    for key in table:
        if key in set_keys:
            raise ScenarioError(f"--vary {key} is also given with --set; keep one")
    if "duration_s" in table and duration_s is not None:
        raise ScenarioError("--vary duration_s and --duration both set the duration; keep one")
    count = math.prod(len(texts) for texts in table.values())
    if count > MAX_RUNS:
        sizes = " x ".join(str(len(texts)) for texts in table.values())
        raise ScenarioError(
            f"--vary gives {count} runs ({sizes}), more than the {MAX_RUNS} a sweep allows"
        )
    specs = [s.strip() for text in metrics for s in split_values(text)] if metrics else []
    for spec in specs:
        parse_metric(spec)
    specs = list(dict.fromkeys(specs))

    combinations = []
    labels: set[str] = set()
    for texts in itertools.product(*table.values()):
        chosen = dict(zip(table, texts, strict=True))
        sets = [f"{key}={text}" for key, text in chosen.items()]
        try:
            scenario = build_scenario(
                name,
                scenario_file=scenario_file,
                overrides=[*overrides, *sets],
                duration_s=duration_s,
            )
            make_experiment(scenario)  # builds on a copy
        except ValueError as e:  # ScenarioError, and make_experiment's checks (IK reach, ...)
            raise ScenarioError(f"{', '.join(sets)}: {e}") from None
        label = run_label(chosen)
        base, n = label, 2
        while label in labels:
            label, n = f"{base}-{n}", n + 1
        labels.add(label)
        combinations.append(Combination(label=label, texts=chosen, scenario=scenario))

    default = not specs
    if default:
        moves = any(c.scenario.move_base for c in combinations)
        specs = [s for s in DEFAULT_METRICS if moves or s != "base_speed_max_mps"]
    return SweepPlan(
        name=name,
        vary=table,
        combinations=combinations,
        metrics=specs,
        default_metrics=default,
        overrides=list(overrides),
        scenario_file=scenario_file,
        duration_s=duration_s,
    )


@dataclass
class SweepResult:
    """What a sweep produced: per run its metrics.json, and the metrics shown."""

    plan: SweepPlan
    runs: list[dict]  # label, values, texts, status, metrics (all of metrics.json)
    metrics: list[str]  # the metrics shown (defaults null in every run left out)
    skipped: list[str]
    out_dir: Path

    def rows(self) -> list[dict]:
        """sweep.json's runs: label, the values, the chosen metrics, status."""
        return [
            {
                "label": r["label"],
                "values": r["values"],
                "status": r["status"],
                "metrics": {spec: metric_value(r["metrics"], spec) for spec in self.metrics},
                "wall_s": r["metrics"].get("wall_s"),
            }
            for r in self.runs
        ]

    def stopped(self) -> list[str]:
        return [r["label"] for r in self.runs if r["status"] != "ok"]


def format_table(result: SweepResult) -> str:
    """The sweep's table in Markdown, its columns padded so it also reads as plain text:
    the varied values, then the metrics, then the status."""
    keys = list(result.plan.vary)
    header = [*keys, *result.metrics, "status"]
    body = []
    for r in result.runs:
        row = [r["texts"][k] for k in keys]
        row += [fmt(metric_value(r["metrics"], spec)) for spec in result.metrics]
        row.append(str(r["status"]))
        body.append([cell.replace("|", "\\|") for cell in row])
    widths = [max(len(row[i]) for row in [header, *body]) for i in range(len(header))]
    numeric = [i >= len(keys) and i < len(header) - 1 for i in range(len(header))]

    def line(cells: list[str]) -> str:
        padded = [
            c.rjust(w) if right else c.ljust(w)
            for c, w, right in zip(cells, widths, numeric, strict=True)
        ]
        return "| " + " | ".join(padded) + " |"

    dashes = [
        "-" * (w + 1) + ":" if right else "-" * (w + 2)
        for w, right in zip(widths, numeric, strict=True)
    ]
    rule = "|" + "|".join(dashes) + "|"
    return "\n".join([line(header), rule, *(line(row) for row in body)])


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _spans_decades(values: list[float]) -> bool:
    """True when every value is > 0 and the largest is over 100 times the smallest."""
    return bool(values) and min(values) > 0 and max(values) > 100 * min(values)


def plot_sweep(result: SweepResult, path: Path) -> None:
    """Writes ``path`` (PNG): each metric against the first varied key, one line per value of
    the other varied keys; a log axis where the values span more than two decades."""
    import matplotlib

    matplotlib.use("Agg")  # files only; never needs a display
    import matplotlib.pyplot as plt

    keys = list(result.plan.vary)
    first, others = keys[0], keys[1:]
    xs_text = result.plan.vary[first]
    xs_value = [yaml_value(t) for t in xs_text]
    numeric_x = all(_is_number(v) for v in xs_value)
    specs = result.metrics
    if not specs:  # nothing to plot: an empty figure says so
        fig, ax = plt.subplots(figsize=(4.6, 3.4))
        ax.text(0.5, 0.5, "no metric to plot", ha="center", va="center")
        ax.set_axis_off()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return
    cols = min(3, len(specs))
    rows = math.ceil(len(specs) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.4 * rows), squeeze=False)
    fig.suptitle(f"sweep of {result.plan.name}: against {first}")
    groups: dict[tuple[str, ...], list[dict]] = {}
    for r in result.runs:
        groups.setdefault(tuple(r["texts"][k] for k in others), []).append(r)

    def x_of(r: dict) -> float:
        text = r["texts"][first]
        return float(yaml_value(text)) if numeric_x else float(xs_text.index(text))

    for ax, spec in zip(axes.flat, specs, strict=False):
        ys_all = []
        for group, runs in groups.items():
            runs = sorted(runs, key=x_of)
            points = [(x_of(r), metric_value(r["metrics"], spec), r["status"]) for r in runs]
            xs = [x for x, _, _ in points]
            ys = [math.nan if y is None else y for _, y, _ in points]
            ys_all += [y for y in ys if not math.isnan(y)]
            label = ", ".join(group) or None
            ax.plot(xs, ys, marker="o", ms=4, label=label)
            bad = [(x, y) for x, y, s in points if s != "ok" and y is not None]
            if bad:
                ax.plot(*zip(*bad, strict=True), "x", color="red", ms=8, label="stopped early")
        if not ys_all:
            ax.text(0.5, 0.5, "n/a in every run", ha="center", va="center", transform=ax.transAxes)
        if _spans_decades(ys_all):
            ax.set_yscale("log")
        else:
            ax.ticklabel_format(axis="y", useOffset=False)
        if numeric_x and _spans_decades([float(v) for v in xs_value]):
            ax.set_xscale("log")
        if not numeric_x:
            ax.set_xticks(range(len(xs_text)), xs_text, rotation=30 if len(xs_text) > 4 else 0)
        ax.set(xlabel=first, title=spec)
        ax.grid(alpha=0.3, which="both")
        if others or ax.get_legend_handles_labels()[1]:
            ax.legend(fontsize=7, title=", ".join(others) or None, title_fontsize=7)
    for ax in list(axes.flat)[len(specs) :]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _write_markdown(result: SweepResult, path: Path) -> None:
    plan = result.plan
    lines = [
        f"# Sweep of {plan.name}",
        "",
        f"`{plan.command()}`",
        "",
        f"Run {datetime.now(UTC):%Y-%m-%d %H:%M} UTC on {describe()}.",
        "",
        f"{len(result.runs)} runs, each with the scenario's settings and the values below "
        "applied as `--set KEY=VALUE`; each run's files (run.json, metrics.json, log.npz) are "
        "in its folder, named after its values.",
        "",
        format_table(result),
        "",
    ]
    if result.skipped:
        lines += [f"Not shown (null in every run): {', '.join(result.skipped)}.", ""]
    lines += ["![sweep](sweep.png)", "", "Runs:", ""]
    lines += [f"- [{r['label']}]({r['label']}/metrics.json)" for r in result.runs]
    path.write_text("\n".join(lines) + "\n")


def run_sweep(
    plan: SweepPlan,
    *,
    out_dir: str | Path = "out",
    progress: bool = False,
    pool: "Executor | None" = None,
) -> SweepResult:
    """Runs every combination of ``plan`` on the study engine (diagrams/study.py), on
    ``pool`` (default: in this process, one run after another), and writes
    ``out_dir/sweep-NAME/`` at the end (staged in a hidden folder beside it; removed if the
    sweep is interrupted, so a sweep is all or nothing). A run that raises is a row with
    its error. Prints one line per run on stdout; ``progress`` adds a bar on stderr."""
    from mobile_osf.diagrams.study import executor, run_line, run_study, spec_for

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"sweep-{plan.name}"
    staging = Path(tempfile.mkdtemp(prefix=f".sweep-{plan.name}-", dir=out_dir))
    # mkdtemp makes the folder private (0700); the results are ordinary files.
    umask = os.umask(0)
    os.umask(umask)
    staging.chmod(0o777 & ~umask)
    specs = [
        spec_for(c.scenario, label=c.label, variant=None, point=c.values, seed=0, log_every=1)
        for c in plan.combinations
    ]
    try:
        with contextlib.ExitStack() as stack:
            if pool is None:
                pool = stack.enter_context(executor(workers=0))
            done = run_study(
                specs,
                title=f"sweep {plan.name}",
                runs_dir=staging,
                pool=pool,
                progress=progress,
                on_run=lambda *args: print(run_line(*args), flush=True),
            )
        if done.interrupted:
            raise KeyboardInterrupt
        runs = [
            {
                "label": combination.label,
                "texts": combination.texts,
                "values": combination.values,
                "status": row["metrics"].get("status") or f"error: {row['error']}",
                "metrics": row["metrics"],
            }
            for combination, row in zip(plan.combinations, done.rows, strict=True)
        ]
        shown = [
            spec
            for spec in plan.metrics
            if not plan.default_metrics
            or any(metric_value(r["metrics"], spec) is not None for r in runs)
        ]
        skipped = [s for s in plan.metrics if s not in shown]
        result = SweepResult(plan=plan, runs=runs, metrics=shown, skipped=skipped, out_dir=target)
        document = {
            "scenario": plan.name,
            "command": plan.command(),
            "vary": {k: [yaml_value(t) for t in texts] for k, texts in plan.vary.items()},
            "set": plan.overrides,
            "scenario_file": plan.scenario_file,
            "duration_s": plan.duration_s,
            "metrics": shown,
            "skipped_metrics": skipped,
            "runs": result.rows(),
            "environment": versions(),
            "executor": done.where,
        }
        (staging / "sweep.json").write_text(json.dumps(document, indent=2, default=str) + "\n")
        _write_markdown(result, staging / "sweep.md")
        plot_sweep(result, staging / "sweep.png")
        if target.exists():
            shutil.rmtree(target)
        staging.rename(target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return result
