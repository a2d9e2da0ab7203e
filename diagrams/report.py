"""``report.md``: each experiment under the ``paper`` and ``ideal`` hardware profiles against
the figure the paper reports, the bound that stands for it (checked on ``paper``), PASS/FAIL,
the trends, and the realism ablation (which non-ideality causes which error)."""

import datetime
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from mobile_osf.diagrams.ablation import (
    ABLATION_SCENARIOS,
    ALL_ON,
    COLUMNS,
    COMPENSATION_OFF,
    IDEAL,
    REMOVED,
    SINGLE_EFFECTS,
    VARIANTS,
    Column,
)
from mobile_osf.diagrams.environment import describe

# The paper's experiments (SPEC section 4), then ours: scenarios not in the paper, reported
# after them and marked as ours.
PAPERS_EXPERIMENTS = (
    "free_motion_low",
    "free_motion_high",
    "force_stationary",
    "force_moving",
    "polish_stationary",
    "polish_moving",
)
OURS = (
    "polish_sweep",
    "free_motion_panda",
    "polish_moving_panda",
    "polish_sweep_panda",
    "polish_sweep_rail",
)
EXPERIMENTS = PAPERS_EXPERIMENTS + OURS

# The hardware profiles a report compares (diagrams/profiles.yaml); bounds are checked on
# the first.
PROFILES = ("paper", "ideal")
CHECKED = PROFILES[0]

# What the paper reports for each experiment (its section 5); for ours, the paper's figure
# whose bound they are held to.
PAPER = {
    "free_motion_low": "X error within +-1 cm; Z error very small",
    "free_motion_high": "X error barely within 2 cm",
    "force_stationary": "reference for force_moving",
    "force_moving": "force error within +-2.5 N",
    "polish_stationary": "force within +-2 N of 10 N",
    "polish_moving": "force within +-2 N; motion error within 7 cm",
    # The paper's +-2 N is what polishing needs ("sufficiently accurate for the task"), not
    # a property of its base motion: the sweep is held to polish_moving's bounds.
    "polish_sweep": "ours, not the paper's; held to polish_moving's: force within +-2 N; "
    "motion error within 7 cm",
    # The second robot (a Panda-class arm on a Ridgeback-class base), held to the bounds of
    # the PUMA's runs of the same task.
    "free_motion_panda": "ours, the second robot; held to free_motion_low's: X error within +-1 cm",
    "polish_moving_panda": "ours, the second robot; held to polish_moving's: force within "
    "+-2 N; motion error within 7 cm",
    "polish_sweep_panda": "ours, the second robot; held to polish_moving's: force within "
    "+-2 N; motion error within 7 cm",
    "polish_sweep_rail": "ours, the PUMA on a linear rail; held to polish_moving's: force "
    "within +-2 N; motion error within 7 cm",
}

# The experiments with a force task: their contact must never be lost after first contact.
FORCE_TASKS = (
    "force_stationary",
    "force_moving",
    "polish_stationary",
    "polish_moving",
    "polish_sweep",
    "polish_moving_panda",
    "polish_sweep_panda",
    "polish_sweep_rail",
)

# The still-base runs repeated under the 9-joint law (``still_base_law: full``, the base
# commanded to zero velocity), so that a still -> moving trend can change only the base's
# motion: their results are keyed by these names (``<profile>/<name>/`` on disk).
FULL_LAW_RUNS = {
    "force_stationary": "force_stationary_full_law",
    "polish_stationary": "polish_stationary_full_law",
}

# The trends the paper shows, as ratios of one run to another of the same profile.
HIGH_OVER_LOW = 1.5  # free_motion_high's X error max >= this times free_motion_low's
MOVING_OVER_STILL = 1.1  # force_moving's force error RMS >= this times force_stationary's

# A measured error's ground truth in metrics.json (the plant's exact state); a key that a
# run does not have reads "n/a".
TRUE_KEYS = {
    "position_error_max_m": "position_error_true_max_m",
    "position_error_rms_m": "position_error_true_rms_m",
    "motion_error_max_m": "motion_error_true_max_m",
    "orientation_error_max_rad": "orientation_error_true_max_rad",
    "force_error_max_N": "force_error_true_max_N",
    "force_error_rms_N": "force_error_true_rms_N",
    "force_error_p95_N": "force_error_true_p95_N",
    "contact_lost_s": "contact_lost_true_s",
    "force_step_overshoot_fraction": "force_step_overshoot_true_fraction",
    "force_settle_s": "force_settle_true_s",
    "force_settle_mean_s": "force_settle_mean_true_s",
}

# The force loop's step response on the still table (ours): a damping ratio of about 0.5
# or more, as overshoot (a fraction of the step) and the mean step's settling time, s.
STEP_OVERSHOOT_MAX = 0.2
STEP_SETTLE_MAX_S = 0.3

# An ablation's removal "changes" an error when it moves it by more than this factor.
CHANGE_FACTOR = 1.05


@dataclass
class Check:
    """One row of an experiment's table."""

    what: str
    paper: str
    bound: str
    measured: str
    passed: bool | None  # None: not decidable (a value is missing)
    true: str = "-"  # the ground truth beside the measured value; "-": there is none

    @property
    def result(self) -> str:
        if self.passed is None and self.bound == "(reference)":
            return "ref"
        return {True: "PASS", False: "FAIL", None: "n/a"}[self.passed]


def _number(value: object) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    return float(value) if math.isfinite(value) else None


def metric(metrics: dict | None, key: str, index: int | None = None) -> float | None:
    """``metrics[key]`` (or its ``index``-th entry) as a finite float, else None."""
    if not metrics:
        return None
    value = metrics.get(key)
    if index is not None:
        if not isinstance(value, list) or index >= len(value):
            return None
        value = value[index]
    return _number(value)


def true_metric(metrics: dict | None, key: str, index: int | None = None) -> float | None:
    """The ground truth of measured ``key`` (:data:`TRUE_KEYS`), else None."""
    return metric(metrics, TRUE_KEYS[key], index) if key in TRUE_KEYS else None


def torque_peak(metrics: dict | None) -> float | None:
    """Largest peak |torque| / limit over the arm joints."""
    values = (metrics or {}).get("torque_peak_fraction")
    if not isinstance(values, list):
        return None
    numbers = [v for v in (_number(x) for x in values) if v is not None]
    return max(numbers) if numbers else None


def fmt(value: float | None, unit: str = "", digits: int = 4) -> str:
    """``value`` with its unit, or "n/a"."""
    if value is None:
        return "n/a"
    return f"{value:.{digits}g}{' ' + unit if unit else ''}"


def _ratio(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or b == 0:
        return None
    return a / b


def _fmt_ratio(ratio: float | None) -> str:
    return "n/a" if ratio is None else f"{ratio:.3g}x"


def _error_bound(
    what: str,
    paper: str,
    m: dict | None,
    key: str,
    unit: str,
    limit: float,
    index: int | None = None,
) -> Check:
    """``metrics[key] <= limit``, with the key's ground truth beside it."""
    value = metric(m, key, index)
    return Check(
        what,
        paper,
        f"<= {limit:g} {unit}",
        fmt(value, unit),
        None if value is None else value <= limit,
        true=fmt(true_metric(m, key, index), unit),
    )


def _step_bound(what: str, m: dict | None, key: str, unit: str, limit: float) -> Check:
    """A step-response figure within ``limit`` on the sensor and in truth (the larger
    decides); when the run had steps (an overshoot was measured) a figure that is None (a
    response that never settled) fails."""
    value, true = metric(m, key), true_metric(m, key)
    had_steps = metric(m, "force_step_overshoot_fraction") is not None
    if not had_steps:
        passed = None
    elif value is None or true is None:
        passed = False
    else:
        passed = max(value, true) <= limit
    return Check(
        what,
        "-",
        f"<= {limit:g} {unit}".rstrip() + " (sensor and true)",
        "not settled" if had_steps and value is None else fmt(value, unit),
        passed,
        true="not settled" if had_steps and true is None else fmt(true, unit),
    )


def _trend(
    what: str,
    m: dict | None,
    other: dict | None,
    other_name: str,
    key: str,
    unit: str,
    factor: float,
    index: int | None = None,
) -> Check:
    """``metrics[key] >= factor * other[key]``: the trend the paper shows."""
    value, base = metric(m, key, index), metric(other, key, index)
    passed = None if value is None or base is None else value >= factor * base
    return Check(
        what,
        "(trend)",
        f">= {factor:g}x {other_name}'s ({fmt(base, unit)})",
        fmt(value, unit),
        passed,
        true=fmt(true_metric(m, key, index), unit),
    )


def _simple(
    what: str, bound: str, value: float | None, unit: str, test: Callable[[float], bool]
) -> Check:
    return Check(what, "-", bound, fmt(value, unit), None if value is None else test(value))


def experiment_checks(name: str, results: dict[str, dict]) -> list[Check]:
    """The rows of ``name``'s table from one profile's metrics (keyed by scenario name): the
    paper's figure as a bound, then the checks every run must pass. The rows depend on
    ``name`` only, never on the values."""
    m = results.get(name)
    paper = PAPER.get(name, "-")
    checks = []
    if name in ("free_motion_low", "free_motion_panda"):
        checks.append(
            _error_bound("X position error, max", paper, m, "position_error_max_m", "m", 0.01, 0)
        )
    elif name == "free_motion_high":
        checks.append(
            _error_bound("X position error, max", paper, m, "position_error_max_m", "m", 0.02, 0)
        )
        checks.append(
            _trend(
                "X error grows with base speed",
                m,
                results.get("free_motion_low"),
                "free_motion_low",
                "position_error_max_m",
                "m",
                HIGH_OVER_LOW,
                0,
            )
        )
    elif name == "force_stationary":
        for key, label in (("force_error_max_N", "max"), ("force_error_rms_N", "RMS")):
            checks.append(
                Check(
                    f"force error, {label}",
                    paper,
                    "(reference)",
                    fmt(metric(m, key), "N"),
                    None,
                    true=fmt(true_metric(m, key), "N"),
                )
            )
        # The force loop's step response (ours, not the paper's: issue 10's target for a
        # damping ratio of 0.5), on the still base where the steps are all there is.
        checks.append(
            _step_bound(
                "force step overshoot / step", m, "force_step_overshoot_fraction", "",
                STEP_OVERSHOOT_MAX,
            )
        )  # fmt: skip
        checks.append(
            _step_bound(
                "mean force step settling (5 %)", m, "force_settle_mean_s", "s",
                STEP_SETTLE_MAX_S,
            )
        )  # fmt: skip
    elif name == "force_moving":
        checks.append(_error_bound("force error, max", paper, m, "force_error_max_N", "N", 2.5))
        checks.append(
            _trend(
                "force error RMS vs base still",
                m,
                results.get("force_stationary"),
                "force_stationary",
                "force_error_rms_N",
                "N",
                MOVING_OVER_STILL,
            )
        )
    elif name == "polish_stationary":
        checks.append(_error_bound("force error, max", paper, m, "force_error_max_N", "N", 2.0))
    elif name in (
        "polish_moving",
        "polish_sweep",
        "polish_moving_panda",
        "polish_sweep_panda",
        "polish_sweep_rail",
    ):
        checks.append(_error_bound("force error, max", paper, m, "force_error_max_N", "N", 2.0))
        checks.append(_error_bound("motion error, max", paper, m, "motion_error_max_m", "m", 0.07))
    checks.append(
        _simple("peak torque / limit, max joint", "<= 1", torque_peak(m), "", lambda v: v <= 1.0)
    )
    if name in FORCE_TASKS:
        lost = _simple(
            "contact lost after first contact",
            "== 0 s",
            metric(m, "contact_lost_s"),
            "s",
            lambda v: v == 0.0,
        )
        lost.true = fmt(true_metric(m, "contact_lost_s"), "s")
        # The pad really leaving the surface fails it too, even where the controller's
        # filtered, hysteretic contact flag did not notice.
        lost_true = true_metric(m, "contact_lost_s")
        if lost.passed and lost_true is not None and lost_true > 0.0:
            lost.passed = False
        if m and lost.passed is None and (m.get("first_contact_s") is None):
            lost.measured = "n/a (no contact)"
        checks.append(lost)
    status = (m or {}).get("status")
    checks.append(
        Check(
            "status",
            "-",
            "ok",
            str(status) if status is not None else "n/a",
            None if status is None else status == "ok",
        )
    )
    return checks


def _verdict(checks: list[Check]) -> str:
    decided = [c.passed for c in checks if c.passed is not None]
    if any(p is False for p in decided):
        return "FAIL"
    bounds = [c for c in checks if c.bound != "(reference)"]
    if decided and all(c.passed is not None for c in bounds):
        return "PASS"
    return "n/a"


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _table(header: tuple[str, ...], rows: list[tuple[str, ...]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(cell) for cell in row) + " |" for row in rows]
    return lines


def _headline(name: str, m: dict | None) -> str:
    """The first row of ``name``'s checks as "what: value", or "not run"."""
    if m is None:
        return "not run"
    first = experiment_checks(name, {name: m})[0]
    return f"{first.what}: {first.measured}"


def _summary(results: dict[str, dict[str, dict]], names: list[str]) -> list[str]:
    checked = results.get(CHECKED, {})
    rows = []
    for name in names:
        m = checked.get(name)
        if m is None:
            verdict = "not run"
        else:
            checks = experiment_checks(name, checked)
            passed = sum(c.passed is True for c in checks)
            decided = sum(c.passed is not None for c in checks)
            verdict = f"{_verdict(checks)} ({passed}/{decided})"
        headlines = tuple(_headline(name, results.get(p, {}).get(name)) for p in PROFILES)
        rows.append((name, PAPER.get(name, "-"), *headlines, verdict))
    header = ("experiment", "the paper reports", *(f"`{p}` profile" for p in PROFILES))
    return _table((*header, f"result on `{CHECKED}` (checks passed)"), rows)


def _figure_links(name: str, out_dir: Path) -> list[str]:
    links, images = [], []
    for profile in PROFILES:
        relative = f"{profile}/{name}/figure.png"
        if (out_dir / relative).exists():
            links.append(f"[`{profile}`]({relative})")
            images.append(f"![{name}, {profile} profile]({relative})")
        else:
            links.append(f"`{profile}`: none written")
    lines = ["Figures: " + ", ".join(links) + ".", ""]
    for image in images:
        lines += [image, ""]
    return lines


def _section(name: str, results: dict[str, dict[str, dict]], out_dir: Path) -> list[str]:
    checked = results.get(CHECKED, {})
    m = checked.get(name)
    lines = [f"## {name}", ""]
    if m is None:
        return lines + [f"Not run on the `{CHECKED}` profile.", ""]
    checks = experiment_checks(name, checked)
    others = {p: results.get(p, {}) for p in PROFILES[1:]}
    other_checks = {p: experiment_checks(name, r) if name in r else None for p, r in others.items()}
    rows = []
    for i, c in enumerate(checks):
        extra = tuple("not run" if oc is None else oc[i].measured for oc in other_checks.values())
        rows.append((c.what, c.paper, c.bound, c.measured, c.true, c.result, *extra))
    lines += _table(
        (
            "quantity",
            "the paper reports",
            f"bound checked on `{CHECKED}`",
            "measured",
            "true",
            "result",
            *(f"`{p}`: measured" for p in others),
        ),
        rows,
    )
    lines.append("")
    for profile in PROFILES:
        run = results.get(profile, {}).get(name)
        if run is None:
            lines += [f"`{profile}`: not run.", ""]
            continue

        def both(key: str, unit: str, index: int | None = None, run: dict = run) -> str:
            measured, true = metric(run, key, index), true_metric(run, key, index)
            return f"{fmt(measured, unit)} (true {fmt(true, unit)})"

        lines.append(
            f"`{profile}`: position error RMS x, y, z "
            f"{', '.join(both('position_error_rms_m', 'm', i) for i in range(3))}; "
            f"orientation error max {both('orientation_error_max_rad', 'rad')}; "
            f"force error p95 {both('force_error_p95_N', 'N')}; "
            f"peak base speed {fmt(metric(run, 'base_speed_max_mps'), 'm/s')}; "
            f"real-time factor {fmt(metric(run, 'realtime_factor'), '', 3)}."
        )
        if metric(run, "force_step_overshoot_fraction") is not None:
            # A step that never settles has no settling time: say so, not "n/a".
            def settle(key: str, run: dict = run) -> str:
                value = metric(run, key)
                return "not settled" if value is None else fmt(value, "s")

            lines[-1] += (
                f" Force steps: worst overshoot {both('force_step_overshoot_fraction', '', None)} "
                f"of the step (within `switch_settle_s` of each switch); worst settling to "
                f"5 % {settle('force_settle_s')} (true {settle('force_settle_true_s')}); "
                f"the mean step settles in {settle('force_settle_mean_s')} (true "
                f"{settle('force_settle_mean_true_s')})."
            )
        lines.append("")
    return lines + _figure_links(name, out_dir)


def _trends(results: dict[str, dict[str, dict]]) -> list[str]:
    """The paper's trends, one row each, the profiles side by side."""

    def pair(profile: str, a: str, b: str, key: str, unit: str, index: int | None = None):
        r = results.get(profile, {})
        va, vb = metric(r.get(a), key, index), metric(r.get(b), key, index)
        return f"{fmt(va, unit)} -> {fmt(vb, unit)} ({_fmt_ratio(_ratio(vb, va))})"

    trends = (
        ("free motion, X error max: 30 s -> 10 s ellipse", "free_motion_low", "free_motion_high",
         "position_error_max_m", "m", 0),
        ("free motion, true X error max: 30 s -> 10 s ellipse", "free_motion_low",
         "free_motion_high", "position_error_true_max_m", "m", 0),
        ("free motion, peak base speed", "free_motion_low", "free_motion_high",
         "base_speed_max_mps", "m/s", None),
        ("force tracking, force error RMS: base still -> moving", "force_stationary",
         "force_moving", "force_error_rms_N", "N", None),
        ("force tracking, force error max: base still -> moving", "force_stationary",
         "force_moving", "force_error_max_N", "N", None),
        ("polishing, force error max: base still -> moving", "polish_stationary",
         "polish_moving", "force_error_max_N", "N", None),
        ("polishing, motion error max: base still -> moving", "polish_stationary",
         "polish_moving", "motion_error_max_m", "m", None),
        ("force tracking, force error RMS: still under the 9-joint law -> moving",
         FULL_LAW_RUNS["force_stationary"], "force_moving", "force_error_rms_N", "N", None),
        ("force tracking, force error max: still under the 9-joint law -> moving",
         FULL_LAW_RUNS["force_stationary"], "force_moving", "force_error_max_N", "N", None),
        ("polishing, force error max: still under the 9-joint law -> moving",
         FULL_LAW_RUNS["polish_stationary"], "polish_moving", "force_error_max_N", "N", None),
        ("polishing, motion error max: still under the 9-joint law -> moving",
         FULL_LAW_RUNS["polish_stationary"], "polish_moving", "motion_error_max_m", "m", None),
    )  # fmt: skip
    rows = [
        (what, *(pair(p, a, b, key, unit, index) for p in PROFILES))
        for what, a, b, key, unit, index in trends
    ]
    lines = [
        "## Trends",
        "",
        "The paper's trends: errors grow with base speed, and with a moving base. Each cell "
        "is the first run -> the second (their ratio). A still base runs the arm-only law "
        "(the paper's stand-alone PUMA), so its -> moving rows change the law as well as the "
        "base's motion; the rows 'still under the 9-joint law' repeat the still run with "
        "`still_base_law=full` (the base commanded to zero velocity), so that only the "
        "base's motion differs.",
        "",
    ]
    return lines + _table(("trend", *(f"`{p}` profile" for p in PROFILES)), rows) + [""]


def _column_value(m: dict | None, column: Column) -> float | None:
    return metric(m, column.key, column.index)


def ablation_findings(name: str, variants: dict[str, dict]) -> list[str]:
    """One sentence per headline error of ``name``'s ablation: which non-ideality's removal
    changes it most (as a ratio to "all on"), and whether the friction compensation helps."""
    columns = COLUMNS.get(name, ())
    base_metrics = variants.get(ALL_ON)
    lines = []
    for column in columns:
        base = _column_value(base_metrics, column)
        ratios = {
            v: r
            for v in SINGLE_EFFECTS
            if (r := _ratio(_column_value(variants.get(v), column), base)) is not None and r > 0
        }
        label = f"**{column.label}** ({fmt(base, column.unit)} all on)"
        if not ratios:
            lines.append(f"- {label}: n/a (missing runs or values).")
            continue
        ranked = sorted(ratios, key=lambda v: -abs(math.log(ratios[v])))
        top = ranked[0]
        if abs(math.log(ratios[top])) <= math.log(CHANGE_FACTOR):
            text = (
                f"no single removal changes it by more than {CHANGE_FACTOR - 1:.0%} "
                f"(largest: {REMOVED[top]}, {_fmt_ratio(ratios[top])})"
            )
        else:
            direction = "down" if ratios[top] < 1 else "up"
            value = _column_value(variants[top], column)
            text = (
                f"removing {REMOVED[top]} changes it most, {direction} to "
                f"{fmt(value, column.unit)} ({_fmt_ratio(ratios[top])})"
            )
            if len(ranked) > 1:
                text += f"; next {REMOVED[ranked[1]]} ({_fmt_ratio(ratios[ranked[1]])})"
        ideal = _ratio(_column_value(variants.get(IDEAL), column), base)
        text += f"; the ideal profile gives {_fmt_ratio(ideal)}"
        lines.append(f"- {label}: {text}.")
    if columns:
        lines.append(f"- {_compensation_finding(columns, base_metrics, variants)}")
    return lines


def _compensation_finding(
    columns: tuple[Column, ...], base_metrics: dict | None, variants: dict[str, dict]
) -> str:
    off = variants.get(COMPENSATION_OFF)
    ratios = [_ratio(_column_value(off, c), _column_value(base_metrics, c)) for c in columns]
    parts = ", ".join(f"{c.label} {_fmt_ratio(r)}" for c, r in zip(columns, ratios, strict=True))
    # Off over on above 1: the compensation lowers that error.
    lowers = [c.label for c, r in zip(columns, ratios, strict=True) if r and r > CHANGE_FACTOR]
    raises = [c.label for c, r in zip(columns, ratios, strict=True) if r and r < 1 / CHANGE_FACTOR]
    if all(r is None for r in ratios):
        verdict = "n/a (missing runs or values)"
    elif lowers and raises:
        verdict = f"mixed: it lowers the {', '.join(lowers)} but raises the {', '.join(raises)}"
    elif lowers:
        verdict = f"it helps (it lowers the {', '.join(lowers)})"
    elif raises:
        verdict = f"it does not help here (it raises the {', '.join(raises)})"
    else:
        verdict = f"no clear effect (each within {CHANGE_FACTOR - 1:.0%})"
    return f"**Friction compensation** off, against all on: {parts}: {verdict}."


def _with_ratio(m: dict, base_metrics: dict | None, column: Column) -> str:
    value = _column_value(m, column)
    ratio = _ratio(value, _column_value(base_metrics, column))
    if value is None or ratio is None:
        return fmt(value, column.unit)
    return f"{fmt(value, column.unit)} ({_fmt_ratio(ratio)})"


def _ablation(ablation: dict[str, dict[str, dict]] | None) -> list[str]:
    lines = ["## Realism ablation", ""]
    if ablation is None:
        return lines + ["Not run (`--no-ablation`).", ""]
    if not ablation:
        return lines + [
            f"Not run: it covers {', '.join(ABLATION_SCENARIOS)}, none of them selected.",
            "",
        ]
    durations = sorted(
        {d for variants in ablation.values() for m in variants.values()
         if (d := metric(m, "duration_s")) is not None}
    )  # fmt: skip
    lines += [
        "The `paper` profile with every non-ideality on (all on), then with each one off in "
        "turn, then without the friction compensation, and the `ideal` profile last "
        "(diagrams/ablation.py, `VARIANTS`: each row's `--set` overrides over the built-in "
        f"scenario). Each run lasts {', '.join(fmt(d, 's') for d in durations) or 'n/a'}, "
        "so the values are not those of the full-length runs above. Each value is followed "
        "by its ratio to all on. Turning one effect off leaves the rest as they are, except "
        "that `no_arm_friction` also turns off the joint friction feed-forward (with no "
        "friction to cancel it would push against nothing).",
        "",
    ]
    for name, variants in ablation.items():
        columns = COLUMNS.get(name, ())
        base_metrics = variants.get(ALL_ON)
        rows = []
        for variant, sets in VARIANTS.items():
            m = variants.get(variant)
            sets_text = " ".join(f"`{s}`" for s in sets) or "(none)"
            cells = tuple(
                "not run" if m is None else _with_ratio(m, base_metrics, c) for c in columns
            )
            status = "not run" if m is None else str(m.get("status", "n/a"))
            rows.append((variant, sets_text, *cells, status))
        lines += [f"### {name}", ""]
        lines += _table(("variant", "--set", *(c.label for c in columns), "status"), rows)
        lines += [""] + ablation_findings(name, variants) + [""]
    return lines


def _settings(
    results: dict[str, dict[str, dict]], names: list[str], duration_scale: float | None
) -> list[str]:
    lines = ["## Settings", ""]
    if duration_scale is not None:
        lines.append(
            f"Durations are the scenarios' (diagrams/scenarios.yaml) times {duration_scale:g}."
        )
    lines.append(
        "Metrics ignore the first settle_s (after first contact for force tasks) and, "
        "for force errors, switch_settle_s after each setpoint switch. Measured errors are "
        "what the robot measures (its encoders and odometry: what the paper plotted); true "
        "ones are the plant's exact state against the same reference."
    )
    lines.append("")
    rows = []
    for profile in PROFILES:
        for name in names:
            m = results.get(profile, {}).get(name)
            if m is None:
                continue
            rows.append(
                (
                    f"{profile}/{name}",
                    fmt(metric(m, "duration_s"), "s"),
                    fmt(metric(m, "settle_s"), "s"),
                    fmt(metric(m, "switch_settle_s"), "s"),
                    fmt(metric((m.get("settings") or {}).get("plant"), "time_step"), "s"),
                    fmt(metric(m, "wall_s"), "s", 3),
                )
            )
    lines += _table(("run", "duration", "settle_s", "switch_settle_s", "time step", "wall"), rows)
    lines.append("")
    lines.append(
        "Each run's full settings are in `<profile>/<name>/metrics.json` under `settings` "
        "(the ablation's in `ablation/<name>/<variant>/metrics.json`)."
    )
    return lines


def write_report(
    results: dict[str, dict[str, dict]],
    out_dir: Path,
    *,
    duration_scale: float | None = None,
    ablation: dict[str, dict[str, dict]] | None = None,
) -> Path:
    """Writes ``out_dir/report.md`` and returns its path, from each run's metrics
    (``metrics.json`` contents): ``results[profile][name]`` for the profiles ``paper`` and
    ``ideal``, ``ablation[name][variant]`` for the realism ablation (None: not run). Missing
    runs read "not run", missing values "n/a". Figures are linked relative to ``out_dir``
    (``<profile>/<name>/figure.png``, when written)."""
    out_dir = Path(out_dir)
    now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    extra = {n for runs in results.values() for n in runs if n not in EXPERIMENTS}
    names = list(EXPERIMENTS) + sorted(extra)
    lines = [
        "# mobile-osf: the paper's experiments",
        "",
        f"Generated {now} on {describe()}.",
        "",
        "Each experiment runs under two hardware profiles (diagrams/profiles.yaml): `paper`, "
        "the lab's robot with its non-idealities (base drive, TCP/IP link, odometry, "
        "encoders, arm friction, JR3 sensor model, the friction compensation), and `ideal`, "
        "exact state, no delays, no friction. The bounds are checked on `paper`.",
        "",
        "## Summary",
        "",
    ]
    lines += _summary(results, names) + [""]
    for name in names:
        lines += _section(name, results, out_dir)
    lines += _trends(results)
    lines += _ablation(ablation)
    lines += _settings(results, names, duration_scale)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
