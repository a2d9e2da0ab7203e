"""Faults a real run meets, injected on a timeline declared in the scenario (``faults``).

One mechanism: ``faults.events`` is a list of timed events, each a ``kind``, a ``start_s``,
a ``duration_s`` and, where the kind has one, a ``value``. The experiment's builder hands
each hardware stand-in the windows ``[start_s, start_s + duration_s)`` of its kinds, and the
stand-in acts on its own ticks inside them (:mod:`mobile_osf.controllers.time_windows`):

==================  ==================================  ==========================================
kind                where                               what happens in the window
==================  ==================================  ==========================================
``sensor_spike``    ForceSensor (the JR3)               its output on the task's force axis reads
                                                        ``value`` (N, N m on a moment axis) for
                                                        every sample in the window, at least one
``sensor_dropout``  ForceSensor                         its outputs hold their last value (its
                                                        filter runs on: the DSP keeps sampling,
                                                        the reading stops coming)
``base_stall``      BaseDrive (paper), BaseVelocity-    the speed caps are 0: the base brakes at
                    Servo (ideal)                       its ramp and stands; the arm keeps its
                                                        task on the still base
``link_stall``      NetworkLink, both directions        nothing is delivered; what was sent in
                                                        the window arrives at its end (TCP)
``command_loss``    NetworkLink, command direction      the commands sampled in the window are
                                                        lost (never delivered): longer than
                                                        ``base_drive.limp_timeout_s``, the base's
                                                        watchdog trips and stops the base
``force_setpoint``  TaskReferenceSource (the plan)      the task's force setpoint is ``value``:
                                                        a planned lift-off (``value`` < 0: the pad
                                                        leaves the surface and backs away at
                                                        ``gains.approach_speed_mps``, then
                                                        re-approaches), or one the arm cannot
                                                        reach (200 N: its torques saturate)
==================  ==================================  ==========================================

The link's kinds need ``link.enabled`` (the paper hardware); the others work on both
profiles. What happened is in the log (``fault_status``: the base drive's watchdog and its
trips, the link's lost and dropped messages) and in ``metrics.json`` (``faults``: per event
the worst ground-truth error in the window and after it, and the time after its end until
the error is back within ``force_bound_N`` / ``motion_bound_m`` for good).
"""

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import ConstantVectorSource, Multiplexer

from mobile_osf.controllers.checks import Config, rng

FAULT_KINDS = (
    "sensor_spike",
    "sensor_dropout",
    "base_stall",
    "link_stall",
    "command_loss",
    "force_setpoint",
)
"""The kinds of :class:`FaultEvent`, in the order of the module's table."""

LINK_KINDS = ("link_stall", "command_loss")
"""Kinds that act on the arm-base link (they need ``link.enabled``)."""

VALUE_KINDS = ("sensor_spike", "force_setpoint")
"""Kinds that read ``value``; the others must leave it 0."""

# A time into a run, s: at most a day of simulated time (Scenario.duration_s's bound).
_TIME_S = {"low": 0.0, "high": 86400.0, "unit": "s"}


@dataclass(kw_only=True)
class FaultEvent(Config, prefix="faults.events"):
    """One injected event: what, when and how long. Each field's range is declared beside
    it; ``validate(prefix)`` checks them and that ``value`` is given only where read."""

    # One of sensor_spike, sensor_dropout, base_stall, link_stall, command_loss,
    # force_setpoint (the module's table).
    kind: str = rng("sensor_spike", choices=FAULT_KINDS)
    # Start of the window, s into the run, in [0, 86400].
    start_s: float = rng(0.0, **_TIME_S)
    # Length of the window, s, in [0, 3600]; a sensor_spike lasts at least one sample (0:
    # exactly one), a window kind of length 0 does nothing.
    duration_s: float = rng(0.0, low=0.0, high=3600.0, unit="s")
    # sensor_spike: the reading on the task's force axis, N (N m on a moment axis);
    # force_setpoint: the setpoint, N or N m; in [-1e3, 1e3] (the task's setpoint range);
    # 0 for the other kinds.
    value: float = rng(0.0, low=-1e3, high=1e3, unit="N or N m")

    @property
    def end_s(self) -> float:
        """End of the window, s."""
        return self.start_s + self.duration_s

    def _cross_checks(self) -> None:
        if self.kind not in VALUE_KINDS and self.value != 0.0:
            raise ValueError(
                f"value must be 0 for a {self.kind} (only {' and '.join(VALUE_KINDS)} read "
                f"it), got {self.value!r}"
            )


@dataclass(kw_only=True)
class FaultsConfig(Config, prefix="faults"):
    """The run's injected faults and the bounds their recovery is measured against. Each
    field's range is declared beside it; ``validate(prefix)`` checks them."""

    # The events, in any order, at most 1000; empty (the default): no faults.
    events: list[FaultEvent] = rng([], max_size=1000)
    # Recovery bound on the ground-truth force error on the task's force axis, N, in
    # (0, 1e3]: the paper's +-2 N for polishing (+-2.5 N on the table).
    force_bound_N: float = rng(2.0, low=0.0, low_open=True, high=1e3, unit="N")
    # Recovery bound on the ground-truth motion error (norm over the motion-controlled
    # translational axes), m, in (0, 10]: the paper's free-motion X bound, 1 cm.
    motion_bound_m: float = rng(0.01, low=0.0, low_open=True, high=10.0, unit="m")

    def windows(self, *kinds: str) -> tuple[tuple[float, float], ...]:
        """``(start, end)`` of every event of these kinds, sorted, s."""
        return tuple(sorted((e.start_s, e.end_s) for e in self.events if e.kind in kinds))

    def valued(self, kind: str) -> tuple[tuple[float, float, float], ...]:
        """``(start, end, value)`` of every event of ``kind``, sorted."""
        return tuple(sorted((e.start_s, e.end_s, e.value) for e in self.events if e.kind == kind))


def check_fault_hardware(scenario) -> None:
    """Raises ValueError (naming the event) if an event needs hardware the scenario does not
    simulate: the link's kinds without ``link.enabled``, a base stall without a velocity
    command to stall (``base_actuator.mode`` torque)."""
    for i, event in enumerate(scenario.faults.events):
        if event.kind == "base_stall" and scenario.base_actuator.mode == "torque":
            raise ValueError(
                f"faults.events[{i}].kind base_stall needs a velocity-commanded base "
                "(base_actuator.mode: velocity)"
            )
        if event.kind in LINK_KINDS and not scenario.link.enabled:
            raise ValueError(
                f"faults.events[{i}].kind {event.kind} needs the arm-base link "
                "(link.enabled: true, as on hardware=paper)"
            )


# ---------------------------------------------------------------------------------------
# What happened: the log's fault_status and the metrics.

FAULT_STATUS = (
    # 1 while the base drive's watchdog holds the base (no new command for limp_timeout_s).
    "watchdog_tripped",
    # Trips of that watchdog so far.
    "watchdog_trips",
    # Command messages lost on the link (command_loss) so far.
    "command_lost",
    # Messages dropped by the link's full in-flight queue so far, command and odometry.
    "command_dropped",
    "odometry_dropped",
)
"""Rows of the log's ``fault_status`` (0 where the run has no such system)."""

_STATUS_SOURCES = {
    "watchdog_tripped": ("base_drive", "watchdog_tripped"),
    "watchdog_trips": ("base_drive", "watchdog_trips"),
    "command_lost": ("link_command", "lost"),
    "command_dropped": ("link_command", "dropped"),
    "odometry_dropped": ("link_odometry", "dropped"),
}


def add_fault_status(builder: DiagramBuilder) -> OutputPort:
    """A :data:`FAULT_STATUS` vector (Multiplexer) of the stand-ins ``builder`` holds
    (``base_drive``, ``link_command``, ``link_odometry``), 0 for those it does not."""
    mux = builder.AddNamedSystem("fault_status", Multiplexer(len(FAULT_STATUS)))
    zero = None
    for i, name in enumerate(FAULT_STATUS):
        system, port = _STATUS_SOURCES[name]
        if builder.HasSubsystemNamed(system):
            source = builder.GetSubsystemByName(system).GetOutputPort(port)
        else:
            if zero is None:
                zero = builder.AddNamedSystem("fault_status_none", ConstantVectorSource([0.0]))
            source = zero.get_output_port()
        builder.Connect(source, mux.get_input_port(i))
    return mux.get_output_port()


def _recovery(t: np.ndarray, error: np.ndarray, end: float, horizon: float, bound: float):
    """(worst |error| in (end, horizon], time after ``end`` until |error| <= bound for
    good over that span or None if it never is)."""
    after = (t > end) & (t <= horizon)
    if not after.any():
        return None, None
    e = np.abs(error[after])
    outside = np.flatnonzero(e > bound)
    if outside.size == 0:
        return float(e.max()), 0.0
    if outside[-1] == e.size - 1:
        return float(e.max()), None
    return float(e.max()), float(t[after][outside[-1] + 1] - end)


def fault_metrics(
    faults: FaultsConfig,
    t: np.ndarray,
    *,
    force_error_N: np.ndarray | None,
    motion_error_m: np.ndarray | None,
    base_speed_mps: np.ndarray,
    status: np.ndarray,
) -> dict:
    """``metrics.json``'s ``faults``: totals of the log's ``fault_status`` and, per event,
    the ground-truth errors (force on the task's axis minus its setpoint; motion norm)
    in its window and after it, up to the next event's start or the run's end, and the
    recovery time after its end to within the bounds for good (0: never outside; None:
    not back by the horizon)."""
    ix = {name: i for i, name in enumerate(FAULT_STATUS)}
    dt = np.diff(t, prepend=t[0]) if t.size else t
    out = {
        "watchdog_trips": int(status[ix["watchdog_trips"], -1]) if t.size else 0,
        "watchdog_tripped_s": float(np.sum(dt[status[ix["watchdog_tripped"]] > 0.5])),
        "command_messages_lost": int(status[ix["command_lost"], -1]) if t.size else 0,
        "messages_dropped": int(
            status[ix["command_dropped"], -1] + status[ix["odometry_dropped"], -1]
        )
        if t.size
        else 0,
        "events": [],
    }
    events = sorted(faults.events, key=lambda e: e.start_s)
    end_of_run = float(t[-1]) if t.size else 0.0
    for k, event in enumerate(events):
        start, end = event.start_s, event.end_s
        later = [e.start_s for e in events[k + 1 :] if e.start_s >= end]
        horizon = min(later) if later else end_of_run
        during = (t >= start) & (t <= end)
        row = {
            "kind": event.kind,
            "start_s": start,
            "end_s": end,
            "value": event.value if event.kind in VALUE_KINDS else None,
            "horizon_s": horizon,
            "base_speed_min_mps": float(base_speed_mps[during].min()) if during.any() else None,
        }
        for name, error, bound in (
            ("force", force_error_N, faults.force_bound_N),
            ("motion", motion_error_m, faults.motion_bound_m),
        ):
            unit = "N" if name == "force" else "m"
            if error is None:
                continue
            worst = float(np.abs(error[during]).max()) if during.any() else None
            after, recovery = _recovery(t, error, end, horizon, bound)
            row[f"{name}_error_true_max_{unit}"] = worst
            row[f"{name}_error_true_max_after_{unit}"] = after
            row[f"{name}_recovery_s"] = recovery
        out["events"].append(row)
    return out
