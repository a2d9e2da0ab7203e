"""Declared ranges of the configuration dataclasses, and the one walker that checks them.

Each field of a configuration dataclass declares its valid values once, beside its default::

    kv_force: float = rng(40.0, low=0, high=1e4, unit="1/s")

:func:`rng` returns a ``dataclasses.field`` whose metadata holds a :class:`Range`: bounds
(closed unless ``low_open`` / ``high_open``), the unit, ``choices`` (a string's, or each
entry's of a 0/1 mask), ``size`` (a list's length) and whether ``inf`` is a value. The kind
(number, integer, list of numbers, string, bool) is the field's type annotation; a bool
needs no declaration. :func:`check_config` walks a configuration, nested dataclasses
included, checks every field against its declaration and then calls each class's
``_cross_checks()`` (the rules one range cannot state: an order between two fields, a bound
that depends on another field), and raises one error naming the full dotted field::

    gains.kv_force must be in [0, 1e4] 1/s, got -1.0

A non-dataclass struct (Drake's ``MultibodyPlantConfig``) is declared where it is used, with
:func:`struct`. A list of configuration dataclasses (``list[FaultEvent]``) declares its
length with ``rng([], max_size=...)``; the walker checks each entry as a dataclass and names
it ``events[0].start_s``. Every number has an upper bound: a value far outside what the field means
(``1e308``) must not reach the arithmetic of a run.
"""

import copy
import dataclasses
import functools
import math
import typing
from collections.abc import Callable, Iterator
from typing import Any, Self

import numpy as np

RANGE_KEY = "mobile_osf.range"
"""Key of a field's :class:`Range` in its ``dataclasses.field`` metadata."""

STRUCT_KEY = "mobile_osf.struct"
"""Key of a non-dataclass struct's ranges (field name -> Range) in a field's metadata."""


def is_real(value: object) -> bool:
    """True for a Python or numpy int or float (not bool): a number a range can apply to."""
    return isinstance(value, int | float | np.floating | np.integer) and not isinstance(value, bool)


def is_integer(value: object) -> bool:
    """True for a Python or numpy integer (not bool)."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def format_number(x: float) -> str:
    """A bound as it reads in a message: 0.005, 86400, 1e4, 5e-9, 2**64, inf."""
    if is_integer(x):
        x = int(x)
        for offset, tail in ((0, ""), (1, " - 1")):
            y = x + offset
            if y >= 2**16 and y & (y - 1) == 0:
                return f"2**{y.bit_length() - 1}{tail}"
        return str(x)
    x = float(x)
    if x == 0:
        return "0"
    if not math.isfinite(x):
        return repr(x)
    mantissa, exponent = f"{x:.6e}".split("e")
    mantissa = mantissa.rstrip("0").rstrip(".")
    scientific = f"{mantissa}e{int(exponent)}"
    if 1e-3 <= abs(x) < 1e4:
        return f"{x:.6g}"
    if abs(x) < 1e15 and x.is_integer() and "." in mantissa:
        return str(int(x))  # 86400, not 8.64e4; but 1e4, not 10000
    return scientific


@dataclasses.dataclass(frozen=True, kw_only=True)
class Range:
    """The valid values of one field (or, for a list, of each of its entries)."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    unit: str = ""
    # Allowed values: a string's, or each entry's (a mask's 0, 1). None: any in the bounds.
    choices: tuple | None = None
    # A list's exact length; None: any length up to max_size.
    size: int | None = None
    max_size: int | None = None
    # True: +inf is a value too (e.g. a watchdog timeout, inf to disable it).
    inf_ok: bool = False

    def __post_init__(self) -> None:
        numeric = self.low is not None or self.high is not None
        if numeric and (self.low is None or self.high is None):
            raise TypeError("a Range needs both bounds: every number gets a physical range")
        if numeric and not (math.isfinite(self.low) and math.isfinite(self.high)):
            raise TypeError("a Range's bounds must be finite (inf_ok=True admits inf)")

    def interval(self) -> str:
        """``[0, 1e4] 1/s``, ``(0, 1] s or inf``, ``one of a, b``."""
        if self.choices is not None:
            return "one of " + ", ".join(
                format_number(c) if is_real(c) else str(c) for c in self.choices
            )
        if self.low is None:
            return self.unit or "any text"  # a text field's unit describes its values
        text = (
            f"{'(' if self.low_open else '['}{format_number(self.low)}, "
            f"{format_number(self.high)}{')' if self.high_open else ']'}"
        )
        if self.unit:
            text += f" {self.unit}"
        if self.inf_ok:
            text += " or inf"
        return text

    def contains(self, x: float) -> bool:
        """Whether the real number ``x`` lies in the bounds (NaN never does)."""
        if self.choices is not None:
            return x in self.choices
        if self.inf_ok and x == math.inf:
            return True
        if not math.isfinite(x):
            return False
        above = x > self.low if self.low_open else x >= self.low
        below = x < self.high if self.high_open else x <= self.high
        return above and below


def _copying(default: object) -> Callable[[], object]:
    return lambda: copy.deepcopy(default)


def rng(
    default: object = dataclasses.MISSING,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "",
    choices: tuple | None = None,
    size: int | None = None,
    max_size: int | None = None,
    inf_ok: bool = False,
) -> Any:
    """A dataclass field with ``default`` (a list is copied for each instance) and its
    declared :class:`Range`."""
    spec = Range(
        low=low,
        high=high,
        low_open=low_open,
        high_open=high_open,
        unit=unit,
        choices=tuple(choices) if choices is not None else None,
        size=size,
        max_size=max_size,
        inf_ok=inf_ok,
    )
    metadata = {RANGE_KEY: spec}
    if isinstance(default, list | dict):
        return dataclasses.field(default_factory=_copying(default), metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def text(default: str, valid: str = "") -> Any:
    """A string field that takes any text (a name); ``valid`` says what it may be (shown
    by ``mobile-osf settings``; the field's own check enforces it)."""
    return rng(default, unit=valid) if valid else rng(default)


def struct(default_factory: Callable[[], object], **ranges: Range) -> Any:
    """A field holding a non-dataclass struct (a Drake config with ``__fields__``) with the
    :class:`Range` of each of its fields, which the walker checks like a dataclass's."""
    return dataclasses.field(default_factory=default_factory, metadata={STRUCT_KEY: ranges})


def span(**kwargs: Any) -> Range:
    """A :class:`Range` on its own (for :func:`struct` and for function arguments)."""
    if "choices" in kwargs and kwargs["choices"] is not None:
        kwargs["choices"] = tuple(kwargs["choices"])
    return Range(**kwargs)


# ---------------------------------------------------------------------------------------
# The walker.


_DATACLASS, _STRUCT, _VALUE, _ENTRIES = "dataclass", "struct", "value", "entries"


def entry_class(kind: object) -> type | None:
    """The dataclass ``C`` of a ``list[C]`` annotation, else None."""
    if typing.get_origin(kind) is list:
        args = typing.get_args(kind)
        if len(args) == 1 and dataclasses.is_dataclass(args[0]):
            return args[0]
    return None


@dataclasses.dataclass(frozen=True)
class Leaf:
    """One field of a configuration class as the walker sees it."""

    name: str
    kind: object  # the annotation: float, int, bool, str, list[float], a class
    spec: Range | None
    # _DATACLASS (walked), _STRUCT (a Drake struct: its fields in ``fields``), _ENTRIES (a
    # list of dataclasses: ``kind`` is the entry's class, each entry walked) or _VALUE.
    shape: str = _VALUE
    fields: tuple["Leaf", ...] = ()


def _leaf(f: dataclasses.Field, kind: object) -> Leaf:
    if dataclasses.is_dataclass(kind):
        return Leaf(f.name, kind, None, _DATACLASS)
    entry = entry_class(kind)
    if entry is not None:
        return Leaf(f.name, entry, f.metadata.get(RANGE_KEY), _ENTRIES)
    if hasattr(kind, "__fields__"):  # a Drake struct, e.g. MultibodyPlantConfig
        ranges = f.metadata.get(STRUCT_KEY, {})
        fields = tuple(Leaf(g.name, g.type, ranges.get(g.name)) for g in kind.__fields__)
        return Leaf(f.name, kind, None, _STRUCT, fields)
    return Leaf(f.name, kind, f.metadata.get(RANGE_KEY))


@functools.cache
def leaves(cls: type) -> tuple[Leaf, ...]:
    """The fields of a configuration dataclass, with their types and declared ranges."""
    hints = typing.get_type_hints(cls)
    return tuple(_leaf(f, hints[f.name]) for f in dataclasses.fields(cls))


def walk_fields(cls: type, prefix: str = "") -> Iterator[tuple[str, object, Range | None]]:
    """Every leaf of the configuration tree of ``cls``: (dotted name, type, Range or None),
    nested dataclasses and declared structs expanded; the fields of a list of dataclasses
    as those of its first entry, ``events[0].start_s``."""
    for leaf in leaves(cls):
        name = f"{prefix}.{leaf.name}" if prefix else leaf.name
        if leaf.shape == _DATACLASS:
            yield from walk_fields(leaf.kind, name)
        elif leaf.shape == _ENTRIES:
            yield from walk_fields(leaf.kind, f"{name}[0]")
        elif leaf.shape == _STRUCT:
            for sub in leaf.fields:
                yield f"{name}.{sub.name}", sub.kind, sub.spec
        else:
            yield name, leaf.kind, leaf.spec


def range_of(cls: type, name: str) -> Range:
    """The declared Range of field ``name`` of ``cls``."""
    for leaf in leaves(cls):
        if leaf.name == name and leaf.spec is not None:
            return leaf.spec
    raise KeyError(f"{cls.__name__}.{name} declares no range")


_NO_RANGE = Range()


def _real(value: object) -> bool:
    kind = type(value)
    return kind is float or kind is int or (kind is not bool and is_real(value))


def _number_ok(value: object, spec: Range, integer: bool) -> bool:
    if integer:
        return is_integer(value) and (spec.low is None or spec.contains(int(value)))
    if not _real(value):
        return False
    if spec.low is None and spec.choices is None:
        return math.isfinite(value)
    return spec.contains(value)


def _number_message(name: str, value: object, spec: Range, integer: bool) -> str:
    if integer:
        valid = "an integer" + (f" in {spec.interval()}" if spec.low is not None else "")
        return f"{name} must be {valid}, got {value!r}"
    if spec.choices is not None:
        return f"{name} must be {spec.interval()}, got {value!r}"
    if spec.low is None:
        return f"{name} must be a finite number, got {value!r}"
    article = "" if is_real(value) else "a number "
    return f"{name} must be {article}in {spec.interval()}, got {value!r}"


def check_value(name: str, value: object, kind: object, spec: Range | None) -> str | None:
    """The one-line message for ``value`` of a field ``name`` of type ``kind`` declared
    ``spec`` (None: only its type and finiteness are checked), or None if it is valid."""
    spec = _NO_RANGE if spec is None else spec
    if kind is float or kind is int:
        if _number_ok(value, spec, kind is int):
            return None
        return _number_message(name, value, spec, kind is int)
    if kind is bool:
        return None if isinstance(value, bool) else f"{name} must be true or false, got {value!r}"
    if kind is str:
        if isinstance(value, str) and (spec.choices is None or value in spec.choices):
            return None
        if spec.choices is not None:
            return f"{name} must be {spec.interval()}, got {value!r}"
        return f"{name} must be a string, got {value!r}"
    if typing.get_origin(kind) is list:
        integer = typing.get_args(kind) == (int,)
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if isinstance(value, list | tuple):
            size_ok = len(value) == spec.size if spec.size is not None else True
            if size_ok and spec.max_size is not None and len(value) > spec.max_size:
                return f"{name} must be a list of at most {spec.max_size} numbers, got {len(value)}"
            if size_ok:
                for i, entry in enumerate(value):
                    if not _number_ok(entry, spec, integer):
                        return _number_message(f"{name}[{i}]", entry, spec, integer)
                return None
        count = f"{spec.size} numbers" if spec.size is not None else "a list of numbers"
        each = ""
        if spec.choices is not None:
            each = f", each {spec.interval()}"
        elif spec.low is not None:
            each = f", each in {spec.interval()}"
        return f"{name} must be {count}{each}, got {value!r}"
    return None


def _check_entries(value: object, name: str, leaf: Leaf) -> str | None:
    """The first message of a list of dataclasses ``value`` (field ``name``), or None: its
    length against the declared ``max_size``, then each entry, named ``name[i]``."""
    cls = leaf.kind
    spec = leaf.spec if leaf.spec is not None else _NO_RANGE
    if not isinstance(value, list):
        return f"{name} must be a list of {cls.__name__} mappings, got {value!r}"
    if spec.max_size is not None and len(value) > spec.max_size:
        return f"{name} must be a list of at most {spec.max_size} entries, got {len(value)}"
    for i, entry in enumerate(value):
        entry_name = f"{name}[{i}]"
        if not isinstance(entry, cls):
            return f"{entry_name} must be a {cls.__name__} mapping, got {entry!r}"
        message = _check(entry, entry_name)
        if message is not None:
            return message
    return None


def _check(config: object, prefix: str) -> str | None:
    """The first message of ``config`` (a dataclass instance), or None."""
    for leaf in leaves(type(config)):
        value = getattr(config, leaf.name)
        shape = leaf.shape
        if shape == _VALUE:
            kind, spec = leaf.kind, leaf.spec
            # The common case first, without building a name: a float in its range.
            if kind is float and type(value) is float and spec is not None and spec.contains(value):
                continue
            message = check_value(
                f"{prefix}.{leaf.name}" if prefix else leaf.name, value, kind, spec
            )
        elif shape == _ENTRIES:
            name = f"{prefix}.{leaf.name}" if prefix else leaf.name
            message = _check_entries(value, name, leaf)
        else:
            name = f"{prefix}.{leaf.name}" if prefix else leaf.name
            if not isinstance(value, leaf.kind):
                return f"{name} must be a {leaf.kind.__name__} mapping, got {value!r}"
            if shape == _DATACLASS:
                message = _check(value, name)
            else:
                message = None
                for sub in leaf.fields:
                    message = check_value(
                        f"{name}.{sub.name}", getattr(value, sub.name), sub.kind, sub.spec
                    )
                    if message is not None:
                        break
        if message is not None:
            return message
    cross = getattr(config, "_cross_checks", None)
    if cross is not None:
        try:
            cross()
        except ValueError as e:
            return f"{prefix}.{e}" if prefix else str(e)
    return None


def check_config(config: object, prefix: str = "", *, error: type[Exception] = ValueError) -> None:
    """Checks every field of the configuration dataclass ``config`` (recursively) against
    its declared range, then each class's ``_cross_checks``; raises ``error`` with one line
    naming the first bad field as ``prefix.field``."""
    message = _check(config, prefix)
    if message is not None:
        raise error(message)


class Config:
    """Base of the configuration dataclasses: ``validate(prefix)`` runs :func:`check_config`
    (the default prefix is the class's section name, ``class X(Config, prefix="gains")``)
    and returns the config. A subclass may define ``_cross_checks(self)``, raising
    ValueError with a message that starts with the field's name relative to the class; it
    runs after every field of the class is in range."""

    _prefix = ""

    def __init_subclass__(cls, *, prefix: str | None = None, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if prefix is not None:
            cls._prefix = prefix

    def validate(self, prefix: str | None = None) -> Self:
        """Raises ValueError naming the first field out of range (``prefix.field``);
        returns self."""
        check_config(self, self._prefix if prefix is None else prefix)
        return self
