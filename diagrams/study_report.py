"""A study's tables and figures: ``study.json``, ``study.csv``, ``study.md`` and one PNG per
scenario (each metric against the first grid key, mean and min-max spread over the seeds;
variants without a grid as grouped bars).

Why a module of its own: the engine (study.py) runs and records; this turns the records
into what a reader compares, and is re-run from the records alone.
"""

import csv
import json
import math
import statistics
from datetime import UTC, datetime
from pathlib import Path

from mobile_osf.diagrams.environment import describe, machine
from mobile_osf.diagrams.report import fmt
from mobile_osf.diagrams.study import StudyPlan, StudyRun, value_text
from mobile_osf.diagrams.sweep import metric_value


def _point_text(point: dict) -> str:
    return ", ".join(f"{k}={value_text(v)}" for k, v in point.items())


def _group_key(row: dict) -> tuple:
    return (row["scenario"], row["variant"], json.dumps(row["point"], sort_keys=True))


def shown_metrics(plan: StudyPlan, rows: list[dict], scenario: str) -> list[str]:
    """The study's metrics that some run of ``scenario`` has a number for (force errors
    are null in free motion, say)."""
    mine = [r for r in rows if r["scenario"] == scenario]
    return [m for m in plan.metrics if any(metric_value(r["metrics"], m) is not None for r in mine)]


def summarize(plan: StudyPlan, rows: list[dict]) -> list[dict]:
    """One entry per (scenario, variant, grid point), in the plan's order: its runs, how
    many ended ok, and per metric the mean, sample standard deviation, min and max over
    the seeds that ended ok with a value (None with no such seed)."""
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault(_group_key(row), []).append(row)
    out = []
    for (scenario, variant, _), members in groups.items():
        ok = [r for r in members if r["status"] == "ok"]
        stats = {}
        for spec in plan.metrics:
            values = [v for r in ok if (v := metric_value(r["metrics"], spec)) is not None]
            stats[spec] = {
                "n": len(values),
                "mean": statistics.fmean(values) if values else None,
                "std": statistics.stdev(values) if len(values) > 1 else None,
                "min": min(values) if values else None,
                "max": max(values) if values else None,
            }
        out.append(
            {
                "scenario": scenario,
                "variant": variant,
                "point": members[0]["point"],
                "runs": len(members),
                "ok": len(ok),
                "errors": [f"{r['label']}: {r['error']}" for r in members if r["status"] != "ok"],
                "metrics": stats,
            }
        )
    return out


def _cell(stat: dict) -> str:
    if stat["mean"] is None:
        return "n/a"
    if stat["std"] is None:
        return fmt(stat["mean"])
    return f"{fmt(stat['mean'], digits=3)} ± {fmt(stat['std'], digits=2)}"


def markdown_table(plan: StudyPlan, summary: list[dict], scenario: str, metrics: list[str]) -> str:
    """The scenario's table: one row per variant and grid point, mean ± standard deviation
    over the seeds of each metric (with ``(n=K)`` where only K of the runs that ended ok
    have a value), and how many runs ended ok."""
    keys = list(plan.grid)
    header = [*(["variant"] if plan.variants else []), *keys, "ok/runs", *metrics]
    lines = ["| " + " | ".join(header) + " |"]
    rule = ["---"] * (len(header) - len(metrics)) + ["---:"] * len(metrics)
    lines.append("|" + "|".join(rule) + "|")
    for entry in summary:
        if entry["scenario"] != scenario:
            continue
        cells = [entry["variant"]] if plan.variants else []
        cells += [value_text(entry["point"][k]) for k in keys]
        cells.append(f"{entry['ok']}/{entry['runs']}")
        # A metric with fewer values than runs that ended ok (null in some) says how many.
        cells += [
            _cell(entry["metrics"][m])
            + (f" (n={n})" if 0 < (n := entry["metrics"][m]["n"]) < entry["ok"] else "")
            for m in metrics
        ]
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines)


def paired_differences(plan: StudyPlan, rows: list[dict], scenario: str, metrics: list[str]):
    """Per variant after the first (the reference) and grid point of ``scenario``: per
    metric the mean and sample standard deviation over the seeds of (variant - reference),
    each seed's run against the reference's run of the same seed and point (both ended ok
    with a value), and the reference's mean over those seeds. The seeds' noise is common to
    both runs of a pair, so a difference smaller than the table's spread can still be
    consistent across seeds; with one seed it is that one pair's difference (no spread: a
    convergence check on one draw of the noise). Returns
    [(variant, point, {metric: (mean, std, n, reference_mean)})]; empty without two
    variants."""
    variants = list(plan.variants)
    if len(variants) < 2:
        return []
    by = {
        (r["variant"], json.dumps(r["point"], sort_keys=True), r["seed"]): r
        for r in rows
        if r["scenario"] == scenario and r["status"] == "ok"
    }
    points = []
    for r in rows:
        if r["scenario"] == scenario and r["point"] not in points:
            points.append(r["point"])
    out = []
    for variant in variants[1:]:
        for point in points:
            key = json.dumps(point, sort_keys=True)
            stats = {}
            for spec in metrics:
                diffs, references = [], []
                for seed in range(plan.seeds):
                    a, b = by.get((variant, key, seed)), by.get((variants[0], key, seed))
                    if a is None or b is None:
                        continue
                    va, vb = metric_value(a["metrics"], spec), metric_value(b["metrics"], spec)
                    if va is not None and vb is not None:
                        diffs.append(va - vb)
                        references.append(vb)
                stats[spec] = (
                    statistics.fmean(diffs) if diffs else None,
                    statistics.stdev(diffs) if len(diffs) > 1 else None,
                    len(diffs),
                    statistics.fmean(references) if references else None,
                )
            out.append((variant, point, stats))
    return out


def paired_table(plan: StudyPlan, rows: list[dict], scenario: str, metrics: list[str]) -> str:
    """:func:`paired_differences` as a markdown table ("" when there is none); each cell
    also gives the mean difference as a percentage of the reference's mean (where that is
    not 0)."""
    entries = paired_differences(plan, rows, scenario, metrics)
    if not entries:
        return ""
    keys = list(plan.grid)
    reference = list(plan.variants)[0]
    header = [f"variant - {reference}", *keys, *metrics]
    lines = ["| " + " | ".join(header) + " |"]
    lines.append("|" + "|".join(["---"] * (1 + len(keys)) + ["---:"] * len(metrics)) + "|")
    for variant, point, stats in entries:
        cells = [variant, *(value_text(point[k]) for k in keys)]
        for spec in metrics:
            mean, std, n, reference = stats[spec]
            if mean is None:
                cells.append("n/a")
            else:
                text = f"{fmt(mean, digits=3)}" + (f" ± {fmt(std, digits=2)}" if std else "")
                if reference:
                    text += f" ({100 * mean / abs(reference):+.1f} %)"
                cells.append(text + (f" (n={n})" if n < plan.seeds else ""))
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines)


def write_csv(plan: StudyPlan, rows: list[dict], path: Path) -> None:
    """study.csv: a row per run: what it is, how it ended, each metric, its wall time."""
    keys = list(plan.grid)
    header = ["scenario", "variant", *keys, "seed", "status", "error", *plan.metrics]
    header += ["wall_s", "host", "key", "label"]
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        for r in rows:
            values = [metric_value(r["metrics"], m) for m in plan.metrics]
            writer.writerow(
                [r["scenario"], r["variant"] or "", *(value_text(r["point"][k]) for k in keys)]
                + [r["seed"], r["status"], r["error"] or ""]
                + ["" if v is None else repr(v) for v in values]
                + [r.get("wall_s") or "", r.get("host") or "", r["key"], r["label"]]
            )


def _numeric(values: list) -> bool:
    return all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)


def plot_scenario(
    plan: StudyPlan, summary: list[dict], scenario: str, metrics: list[str], path: Path
) -> None:
    """Writes ``path`` (PNG) for one scenario: with a grid, each metric against its first
    key, a line per variant and value of the other keys, the mean over the seeds with
    their min-max band and the study's marks; without one, a bar per variant (mean, the
    whisker min to max)."""
    import matplotlib

    matplotlib.use("Agg")  # files only; never needs a display
    import matplotlib.pyplot as plt

    entries = [e for e in summary if e["scenario"] == scenario]
    cols = min(3, max(1, len(metrics)))
    rows = max(1, math.ceil(len(metrics) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.6 * rows), squeeze=False)
    against = f"against {next(iter(plan.grid))}" if plan.grid else "by variant"
    fig.suptitle(f"study {plan.name}: {scenario}, {against} (mean, min-max over seeds)")
    for ax, spec in zip(axes.flat, metrics, strict=False):
        if plan.grid:
            _plot_lines(ax, plan, entries, spec)
        else:
            _plot_bars(ax, entries, spec)
        ax.set_title(spec, fontsize=9)
        ax.grid(alpha=0.3, which="both")
    if not metrics:
        axes.flat[0].text(0.5, 0.5, "no metric to plot", ha="center", va="center")
    for ax in list(axes.flat)[len(metrics) or 1 :]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _plot_lines(ax, plan: StudyPlan, entries: list[dict], spec: str) -> None:
    first, *others = list(plan.grid)
    xs_all = plan.grid[first]
    numeric = _numeric(xs_all)
    lines: dict[tuple, list[dict]] = {}
    for e in entries:
        lines.setdefault((e["variant"], *(value_text(e["point"][k]) for k in others)), []).append(e)
    for (variant, *rest), members in lines.items():
        members.sort(key=lambda e: xs_all.index(e["point"][first]))
        xs = [e["point"][first] if numeric else xs_all.index(e["point"][first]) for e in members]
        stat = [e["metrics"][spec] for e in members]
        mean = [math.nan if s["mean"] is None else s["mean"] for s in stat]
        low = [math.nan if s["min"] is None else s["min"] for s in stat]
        high = [math.nan if s["max"] is None else s["max"] for s in stat]
        label = ", ".join([v for v in [variant, *rest] if v]) or None
        (line,) = ax.plot(xs, mean, marker="o", ms=4, label=label)
        ax.fill_between(xs, low, high, color=line.get_color(), alpha=0.2, lw=0)
        failed = [x for x, e in zip(xs, members, strict=True) if e["ok"] < e["runs"]]
        if failed:
            ax.plot(failed, [0.0] * len(failed), "x", color="red", ms=8, label="a run failed")
    for mark in plan.marks if numeric else []:
        ax.axvline(mark, color="k", ls=":", lw=1)
    if numeric and min(xs_all) > 0 and max(xs_all) > 100 * min(xs_all):
        ax.set_xscale("log")
    if not numeric:
        texts = [value_text(v) for v in xs_all]
        ax.set_xticks(range(len(texts)), texts, rotation=30 if len(texts) > 4 else 0)
    ax.set_xlabel(first + (" (dotted: the study's marks)" if plan.marks and numeric else ""))
    if ax.get_legend_handles_labels()[1]:
        ax.legend(fontsize=7)


def _plot_bars(ax, entries: list[dict], spec: str) -> None:
    names = [e["variant"] or "base" for e in entries]
    stat = [e["metrics"][spec] for e in entries]
    mean = [0.0 if s["mean"] is None else s["mean"] for s in stat]
    err = [
        [0.0 if s["mean"] is None else s["mean"] - s["min"] for s in stat],
        [0.0 if s["mean"] is None else s["max"] - s["mean"] for s in stat],
    ]
    colors = [f"C{i}" for i in range(len(entries))]
    ax.bar(range(len(entries)), mean, yerr=err, color=colors, capsize=3)
    ax.set_xticks(range(len(entries)), names, rotation=30, ha="right", fontsize=7)
    for i, s in enumerate(stat):
        if s["mean"] is None:
            ax.text(i, 0, "n/a", ha="center", va="bottom", fontsize=7)


def write_outputs(plan: StudyPlan, result: StudyRun, folder: Path, command: str) -> list[str]:
    """Writes study.json, study.csv, study.md and a PNG per scenario into ``folder``;
    returns the files' names."""
    now = datetime.now(UTC)
    summary = summarize(plan, result.rows)
    per_scenario = {s: shown_metrics(plan, result.rows, s) for s in plan.scenarios}
    counts = {
        "planned": len(plan.runs),
        "recorded": len(result.rows),
        "ok": sum(r["status"] == "ok" for r in result.rows),
        "stopped": sum(r["status"] == "stopped" for r in result.rows),
        "error": sum(r["status"] == "error" for r in result.rows),
        "resumed": result.resumed,
        "executed": result.executed,
    }
    document = {
        "study": plan.name,
        "description": plan.description,
        "source": plan.source,
        "command": command,
        "date_utc": now.isoformat(timespec="seconds"),
        "environment": machine(),
        "executor": result.where,
        "workers": result.workers,
        "wall_s": result.wall_s,
        "runs_per_hour": result.runs_per_hour,
        "interrupted": result.interrupted,
        "counts": counts,
        "scenarios": plan.scenarios,
        "variants": plan.variants,
        "grid": plan.grid,
        "seeds": plan.seeds,
        "set": plan.overrides,
        "metrics": plan.metrics,
        "summary": summary,
        # Per scenario: each variant after the first minus the first, paired by seed.
        "paired": {
            scenario: [
                {
                    "variant": variant,
                    "point": point,
                    "metrics": {
                        spec: dict(
                            zip(("mean", "std", "n", "reference_mean"), stats[spec], strict=True)
                        )
                        for spec in per_scenario[scenario]
                    },
                }
                for variant, point, stats in paired_differences(
                    plan, result.rows, scenario, per_scenario[scenario]
                )
            ]
            for scenario in plan.scenarios
        },
        "runs": [
            {k: v for k, v in r.items() if k not in ("metrics", "folder")}
            | {"metrics": {m: metric_value(r["metrics"], m) for m in plan.metrics}}
            for r in result.rows
        ],
    }
    (folder / "study.json").write_text(json.dumps(document, indent=2, default=str) + "\n")
    write_csv(plan, result.rows, folder / "study.csv")
    files = ["study.json", "study.csv", "study.md"]
    for scenario in plan.scenarios:
        plot_scenario(plan, summary, scenario, per_scenario[scenario], folder / f"{scenario}.png")
        files.append(f"{scenario}.png")
    _write_markdown(plan, result, summary, per_scenario, counts, folder / "study.md", command, now)
    return files


def _write_markdown(plan, result, summary, per_scenario, counts, path, command, now) -> None:
    rate = result.runs_per_hour
    lines = [f"# Study {plan.name}", ""]
    if plan.description:
        lines += [plan.description.strip(), ""]
    lines += [
        f"`{command}` (study file `{plan.source}`)",
        "",
        f"Run {now:%Y-%m-%d %H:%M} UTC on {describe()}, on {result.where}: "
        f"{counts['executed']} runs in {result.wall_s:.0f} s wall"
        + (f" ({rate:.0f} runs/hour with {result.workers} workers)" if rate else "")
        + (
            f"; {counts['resumed']} runs from an earlier session (--resume)"
            if counts["resumed"]
            else ""
        )
        + ".",
        "",
        f"{counts['recorded']} of {counts['planned']} runs recorded: {counts['ok']} ok, "
        f"{counts['stopped']} stopped early, {counts['error']} failed"
        + (" (interrupted: --resume runs the rest)" if result.interrupted else "")
        + f". Each cell is the mean ± sample standard deviation over {plan.seeds} seed(s) "
        "of the runs that ended ok; each run's files are under `runs/`.",
        "",
    ]
    for scenario in plan.scenarios:
        metrics = per_scenario[scenario]
        lines += [f"## {scenario}", "", markdown_table(plan, summary, scenario, metrics), ""]
        paired = paired_table(plan, result.rows, scenario, metrics)
        if paired and plan.seeds == 1:
            lines += [
                "Paired: each variant's run minus the reference's run (one seed: the same "
                "draws of the hardware's noise, though not the same trajectory, so a "
                "difference includes how the run's events moved; no spread to judge it "
                "by), and in brackets as a percentage of the reference:",
                "",
                paired,
                "",
            ]
        elif paired:
            lines += [
                "Paired by seed: each variant's run minus the reference's run of the same "
                "seed, mean ± sample standard deviation over the seeds (the seeds' noise "
                "is common to a pair, so this separates the variants more sharply than the "
                "spread above), and in brackets as a percentage of the reference's mean:",
                "",
                paired,
                "",
            ]
        skipped = [m for m in plan.metrics if m not in metrics]
        if skipped:
            lines += [f"Not applicable (null in every run): {', '.join(skipped)}.", ""]
        lines += [f"![{scenario}]({scenario}.png)", ""]
    errors = [e for entry in summary for e in entry["errors"]]
    if errors:
        lines += ["## Runs that did not end ok", ""] + [f"- {e}" for e in errors] + [""]
    path.write_text("\n".join(lines))
