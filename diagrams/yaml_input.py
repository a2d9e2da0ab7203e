"""The text of a scenario layer, checked before any YAML is loaded from it.

A scenario file must be a readable regular file of UTF-8 text, and no layer (file,
``--set`` or ``--vary`` value) may carry a YAML tag (``!!python/object:...``, ``!Foo``):
the tags are found in the parser's event stream, before a loader constructs anything.
Each check raises ValueError with one line that names the file and what is wrong.
"""

import re
from pathlib import Path

import yaml

# A number in exponent notation, as YAML 1.2 and Python read it (4.5e1, 1e3, 5e-3, .5E+2);
# YAML 1.1, which PyYAML (and so Drake's loader) follows, reads it as text unless it has a
# dot and a signed exponent (4.5e+1).
EXPONENT_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)[eE][-+]?\d+")

_CORE_TAG = "tag:yaml.org,2002:"

try:  # libyaml's parser when PyYAML has it (ten times faster), else PyYAML's own
    _Loader = yaml.CSafeLoader
except AttributeError:  # pragma: no cover
    _Loader = yaml.SafeLoader


def is_exponent_number(value: object) -> bool:
    """Whether ``value`` is text that YAML 1.1 left unread but is a number in exponent
    notation (plain ``4.5e1`` in a file, which Drake's typed loader reads as 45.0)."""
    return isinstance(value, str) and EXPONENT_NUMBER.fullmatch(value.strip()) is not None


def read_scenario_file(filename: str | Path) -> str:
    """The file's text; raises ValueError when it is not a readable regular file of UTF-8
    text, or is empty."""
    path = Path(filename)
    name = repr(str(filename))
    if path.is_dir():
        raise ValueError(f"scenario file {name} is a directory, not a YAML file")
    if not path.exists():
        raise ValueError(f"scenario file {name} does not exist")
    if not path.is_file():
        raise ValueError(f"scenario file {name} is not a regular file")
    try:
        data = path.read_bytes()
    except OSError as e:
        raise ValueError(f"cannot read scenario file {name}: {e.strerror}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        raise ValueError(
            f"scenario file {name} is not UTF-8 text: byte 0x{data[e.start]:02x} at offset "
            f"{e.start} (line {line})"
        ) from None
    if not text.strip():
        raise ValueError(
            f"scenario file {name} is empty: write the fields it changes, e.g. gains: {{wn: 40.0}}"
        )
    return text


def reject_tags(text: str, source: str) -> None:
    """Raises ValueError naming the first YAML tag in ``text`` (``source`` says where the
    text came from); parses events only, so nothing is constructed. A text that is not
    YAML at all is left for the loader to report."""
    try:
        for event in yaml.parse(text, Loader=_Loader):
            tag = getattr(event, "tag", None)
            if tag is not None:
                written = "!!" + tag[len(_CORE_TAG) :] if tag.startswith(_CORE_TAG) else tag
                line = event.start_mark.line + 1 if event.start_mark is not None else "?"
                raise ValueError(
                    f"{source}: YAML tags are not allowed, got {written!r} (line {line}); "
                    "write plain values"
                )
    except yaml.YAMLError:
        return


def yaml_problem(error: Exception) -> str:
    """One line for a YAML syntax error: what is wrong and its line, e.g. "did not find
    expected ',' or ']' (line 2)"."""
    problem = getattr(error, "problem", None)
    mark = getattr(error, "problem_mark", None)
    if problem:
        return f"{problem} (line {mark.line + 1})" if mark is not None else problem
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__
