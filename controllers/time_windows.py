"""Time windows ``[start, end)`` in which a system behaves otherwise: the injected faults of
a run (``mobile_osf.diagrams.faults``), as the hardware stand-ins read them.

A window is a pair of simulated times, s. The systems that take windows (ForceSensor,
BaseVelocityServo, BaseDrive, NetworkLink, TaskReferenceSource) check ``t`` against them
on their own ticks, so a window acts on the ticks with ``start <= t < end`` (to within
:data:`TIME_TOLERANCE_S`: a tick Drake schedules at ``300 * 0.01`` is in a window that
starts at 3.0).
"""

import math
from collections.abc import Iterable

TIME_TOLERANCE_S = 1e-9
"""Times closer than this are one instant, s."""

Window = tuple[float, float]


def windows(pairs: Iterable[Iterable[float]], name: str = "windows") -> tuple[Window, ...]:
    """``pairs`` as sorted ``(start, end)`` floats; raises ValueError unless each is
    finite with ``0 <= start <= end``."""
    out = []
    for pair in pairs:
        start, end = (float(x) for x in pair)
        if not (math.isfinite(start) and math.isfinite(end) and 0.0 <= start <= end):
            raise ValueError(f"{name} must be (start, end) with 0 <= start <= end, got {pair!r}")
        out.append((start, end))
    return tuple(sorted(out))


def active(t: float, spans: tuple[Window, ...]) -> int:
    """Index of the first window containing ``t`` (``start <= t < end``, to within
    :data:`TIME_TOLERANCE_S`), or -1."""
    for i, (start, end) in enumerate(spans):
        if start - TIME_TOLERANCE_S <= t < end - TIME_TOLERANCE_S:
            return i
    return -1


def sample_windows(spans: tuple[Window, ...], period_s: float) -> tuple[Window, ...]:
    """Each window widened, where it holds no tick of a system ticking every ``period_s``
    from 0, to hold the first tick at or after its start: a window always acts on at least
    one sample (a one-sample spike is ``(t, t)``)."""
    out = []
    for start, end in spans:
        first = math.ceil(start / period_s - 1e-9) * period_s
        out.append((start, max(end, first + 0.5 * period_s)))
    return tuple(out)
