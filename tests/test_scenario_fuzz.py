"""Bad values for every field of the scenario, found by walking its dataclasses (not a hand
list): each number, vector, integer, choice and flag is fed NaN, +-inf, a negative, zero, a
huge value and a wrong type wherever that is invalid per the field's declared range, and
validation must refuse it with one line that names the field and states the range. The
command line must then exit 2 with that one line and write nothing.

Which values are invalid is decided here, from the declared Range alone (an oracle written
independently of the walker in controllers/checks.py)."""

import math
import re
import typing

import pytest
from cli_runner import cli
from hypothesis import given, settings
from hypothesis import strategies as st

from mobile_osf.controllers.checks import Range, entry_class, walk_fields
from mobile_osf.diagrams.run import build_scenario, parse_override, scenario_names
from mobile_osf.diagrams.scenario import Scenario, ScenarioError, load_scenario, validate_scenario

LEAVES = list(walk_fields(Scenario))
FLOAT_VALUES = [math.nan, math.inf, -math.inf, -1.0, 0.0, 1e308, -1e308]


# A part of a dotted name that indexes a list of dataclasses: ``events[0]``.
_INDEXED = re.compile(r"^(\w+)\[(\d+)\]$")


def _step(owner: object, part: str, *, grow: bool) -> object:
    """``owner.part``; for ``events[i]`` the list's entry i, a default entry (appended to
    the list if ``grow``) where the list is shorter (the default scenario has no faults)."""
    match = _INDEXED.match(part)
    if match is None:
        return getattr(owner, part)
    entries, index = getattr(owner, match[1]), int(match[2])
    cls = entry_class(typing.get_type_hints(type(owner))[match[1]])
    if index < len(entries):
        return entries[index]
    if not grow:
        return cls()
    while len(entries) <= index:
        entries.append(cls())
    return entries[index]


def _value(scenario: Scenario, name: str) -> object:
    value = scenario
    for part in name.split("."):
        value = _step(value, part, grow=False)
    return value


def _is_list(kind: object) -> bool:
    return typing.get_origin(kind) is list


def _number_valid(value: object, spec: Range, integer: bool) -> bool:
    """The oracle: whether ``value`` is a valid entry of a field declared ``spec``."""
    if isinstance(value, bool):
        return False
    if integer and not isinstance(value, int):
        return False
    if not isinstance(value, int | float):
        return False
    if spec.choices is not None:
        return value in spec.choices
    if value == math.inf and spec.inf_ok:
        return True
    if not math.isfinite(value):
        return False
    if spec.low_open and not value > spec.low or not spec.low_open and not value >= spec.low:
        return False
    return value < spec.high if spec.high_open else value <= spec.high


def _valid(value: object, kind: object, spec: Range | None) -> bool:
    if kind is bool:
        return isinstance(value, bool)
    if kind is str:
        return isinstance(value, str) and (spec.choices is None or value in spec.choices)
    if _is_list(kind):
        if not isinstance(value, list):
            return False
        if spec.size is not None and len(value) != spec.size:
            return False
        integer = typing.get_args(kind) == (int,)
        return all(_number_valid(v, spec, integer) for v in value)
    return _number_valid(value, spec, kind is int)


def _candidates(name: str, kind: object, spec: Range | None) -> list[object]:
    """NaN, inf, -inf, a negative, zero, huge values and wrong types for one field."""
    if kind is bool:
        return [1, 0, "yes", None, [True]]
    if kind is str:
        return ["no_such_value", "", 3, 1.5, ["canopy"], None]
    if _is_list(kind):
        default = list(_value(Scenario(), name))
        size = spec.size if spec.size is not None else 2
        entry = default[0] if default else 0.0
        values = [0.5, "abc", None, default + [entry], default[:-1] if default else [math.nan]]
        for bad in [*FLOAT_VALUES, "x", True, [1.0]]:
            for index in sorted({0, size - 1}):
                row = list(default) if default else [0.0] * size
                row[index] = bad
                values.append(row)
        return values
    return [*FLOAT_VALUES, 1.5, -1, 0, 2**64, True, "abc", [1.0], None]


def _invalid_values(name: str, kind: object, spec: Range | None) -> list[object]:
    return [v for v in _candidates(name, kind, spec) if not _valid(v, kind, spec)]


# One case per leaf field; each tries all of that field's invalid values.
FIELDS = [
    pytest.param(name, kind, spec, id=name)
    for name, kind, spec in LEAVES
    if spec is not None or kind is bool
]


def _set(scenario: Scenario, name: str, value: object) -> None:
    *parents, last = name.split(".")
    owner = scenario
    for part in parents:
        owner = _step(owner, part, grow=True)
    setattr(owner, last, value)


def _assert_names(message: str, name: str, kind: object, spec: Range | None) -> None:
    """One line that starts with the field (or one of its entries) and states the range."""
    assert "\n" not in message, message
    assert message.startswith((f"{name} ", f"{name}[")), message
    if kind is bool:
        assert "true or false" in message, message
    elif spec is not None and (spec.low is not None or spec.choices is not None):
        assert spec.interval() in message, message


def test_every_leaf_field_declares_its_range():
    """Each number, integer, vector and string of the scenario tree declares its range
    beside it: a finite upper and lower bound (or choices) and, for a vector, its size. A new
    field without one fails here."""
    missing = []
    for name, kind, spec in LEAVES:
        if kind is bool:
            continue
        if kind not in (float, int, str) and not _is_list(kind):
            missing.append(f"{name}: unknown kind {kind!r}")
        elif spec is None:
            missing.append(f"{name}: no range")
        elif kind is not str and spec.choices is None:
            if spec.low is None or not (math.isfinite(spec.low) and math.isfinite(spec.high)):
                missing.append(f"{name}: no finite bounds")
            if _is_list(kind) and spec.size is None and spec.max_size is None:
                missing.append(f"{name}: no size")
    assert not missing, "\n".join(missing)
    assert len(LEAVES) > 150  # the walk reaches the nested sections and the plant's struct


@pytest.mark.parametrize("hardware", ["ideal", "paper"])
def test_the_defaults_and_the_built_in_scenarios_are_in_range(hardware):
    """Every default, and every value of the built-in scenarios on either hardware, lies in
    its declared range: the declarations fit the values the project ships."""
    validate_scenario(Scenario())
    scenarios = [Scenario()] + [
        build_scenario(name, overrides=[f"hardware={hardware}"]) for name in scenario_names()
    ]
    for scenario in scenarios:
        for name, kind, spec in LEAVES:
            assert _valid(_value(scenario, name), kind, spec), (scenario.name, name)


@pytest.mark.parametrize(("name", "kind", "spec"), FIELDS)
def test_an_invalid_value_is_refused_naming_the_field(name, kind, spec):
    """Set on a Scenario made in code: validate_scenario refuses each invalid value with
    one line naming the field and its range."""
    values = _invalid_values(name, kind, spec)
    assert values, name
    for value in values:
        scenario = Scenario()
        try:
            _set(scenario, name, value)
        except TypeError:
            # Drake's typed struct (plant) refuses a wrong type on assignment: it never
            # gets as far as validation (the YAML path is tested below).
            assert name.startswith("plant."), (name, value)
            continue
        if name.startswith("plant.") and type(_value(scenario, name)) is not type(value):
            continue  # Drake's struct converted it (true to 1.0): the YAML path refuses it
        with pytest.raises(ScenarioError) as error:
            validate_scenario(scenario)
        _assert_names(str(error.value), name, kind, spec)


def _yaml_text(value: object) -> str | None:
    """``value`` as a --set writes it, or None when YAML has no plain form for it."""
    if isinstance(value, float):
        return (
            ".nan"
            if math.isnan(value)
            else {math.inf: ".inf", -math.inf: "-.inf"}.get(value, repr(value))
        )
    if isinstance(value, bool) or value is None:
        return None
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return f"'{value}'"
    if isinstance(value, list):
        items = [_yaml_text(v) for v in value]
        return None if None in items else f"[{', '.join(items)}]"
    return None


@pytest.mark.parametrize(("name", "kind", "spec"), [f for f in FIELDS if f.id != "name"])
def test_an_invalid_value_in_yaml_is_refused_naming_the_field(name, kind, spec):
    """The same values through the loader, written as ``--set`` writes them: refused at
    load, with one line naming the field and its range."""
    texts = [
        text
        for value in _invalid_values(name, kind, spec)
        if (text := _yaml_text(value)) is not None
        and (not isinstance(value, list) or (value and isinstance(value[0], float)))
    ]
    assert texts, name
    for text in texts:
        with pytest.raises(ScenarioError) as error:
            load_scenario(data=_override(name, text))
        _assert_names(str(error.value), name, kind, spec)


def _override(name: str, text: str) -> str:
    """The YAML of ``--set name=text``; a field of a list's first entry,
    ``faults.events[0].start_s``, as the list of that one entry, ``faults.events=[{start_s:
    text}]`` (a --set replaces a list whole)."""
    if "[0]." not in name:
        return parse_override(f"{name}={text}")
    listed, field = name.split("[0].", 1)
    assert "." not in field, name
    return parse_override(f"{listed}=[{{{field}: {text}}}]")


NUMERIC = [(name, kind, spec) for name, kind, spec in LEAVES if kind in (float, int)]


# Derandomized (the same examples on every run, so CI cannot flake) and no example
# database (nothing written into the work tree).
@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(
    field=st.sampled_from(NUMERIC),
    value=st.one_of(st.floats(), st.integers(min_value=-(2**70), max_value=2**70)),
)
def test_any_number_out_of_range_is_refused_naming_the_field(field, value):
    """Random numbers, most far out of range: whatever the oracle calls invalid is refused
    with one line naming the field and its range; whatever it calls valid passes its range
    (a rule between fields may still refuse it, naming a field)."""
    name, kind, spec = field
    scenario = Scenario()
    try:
        _set(scenario, name, value)
    except TypeError:  # Drake's struct refuses the type itself (an int too big for it)
        assert name.startswith("plant."), name
        return
    if _valid(value, kind, spec):
        try:
            validate_scenario(scenario)
        except ScenarioError as e:  # a rule between fields: still one line
            assert "\n" not in str(e)
        return
    with pytest.raises(ScenarioError) as error:
        validate_scenario(scenario)
    _assert_names(str(error.value), name, kind, spec)


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (["--set", "gains.wn=1.0e+308"], "gains.wn"),
        (["--set", "force_sensor.period_s=1.0e+308"], "force_sensor.period_s"),
        (["--set", "gains.max_task_mass_kg=1e308"], "gains.max_task_mass_kg"),
        (["--set", "task.motion_mask_F=[1,1,1,1,1,0.5]"], "task.motion_mask_F[5]"),
        (["--set", "link.command.stalls_at_s=[0.5,-1.0]"], "link.command.stalls_at_s[1]"),
        (["--set", "odometry.seed=1.5"], "odometry.seed"),
        (["--set", "base_drive.limp_timeout_s=-.inf"], "base_drive.limp_timeout_s"),
        (["--duration", "1e308"], "--duration"),
    ],
)
def test_cli_refuses_a_bad_value_on_one_line_and_writes_nothing(args, field, tmp_path):
    """``run`` with a value out of its declared range exits 2 with exactly one stderr line
    naming the field (force_sensor.period_s itself, not the cutoff it bounds), before any
    work: nothing is written."""
    out = tmp_path / "out"
    result = cli("run", "force_stationary", *args, "--out", str(out), "--quiet")
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"mobile-osf: error: {field}"), lines[0]
    assert "cutoff_hz" not in lines[0]
    assert result.stdout == ""
    assert not out.exists()
