"""One direction of the TCP/IP link between the arm's computer and the base's computer.

The paper's arm and base were run by separate computers joined by "high speed TCP/IP". The
control runs on the arm's computer: the base velocity command crosses the link one way and
odometry comes back the other. A :class:`NetworkLink` is one of those two directions: the
sender samples a message on its own tick, the message travels for a delay plus a seeded
jitter, may be held up by a stall (Nagle's algorithm with delayed ACKs), arrives in order
(TCP), and is read on the receiver's kernel tick. Figures and their sources:
``notes/hardware-realism.md``, section "The arm-base link".
"""

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydrake.systems.framework import BasicVector, Context, DiscreteValues, LeafSystem

from mobile_osf.controllers import time_windows
from mobile_osf.controllers.checks import Config, is_real, rng
from mobile_osf.controllers.counter_rng import CounterRng

FloatArray = NDArray[np.float64]

TIME_TOLERANCE_S = 1e-9
"""Times closer than this are one instant, s: an arrival computed as 0.1 + 0.2 is due at the
receiver tick that Drake schedules at 30 * 0.01, and a stall starting at 0.1 s covers a
message due at 0.05 + 0.05."""

SIZED_CHAINED_STALLS = 2
"""Stall windows back to back that the in-flight queue is sized to ride out without a drop."""

MAX_CHAINED_STALLS = 100_000
"""A chain of more stall windows than this means the link never recovers: an error."""

_QUEUE_MARGIN = 2
"""Queue rows beyond the in-flight worst case: the message being pushed, and rounding."""

_SLOTS_PER_BLOCK = 64
"""Random-stall slots drawn from one Philox counter value (one generator per 64 slots)."""

# Third word of the Philox counter: keeps the jitter and the stall draws of one seed apart.
_JITTER_STREAM = 0
_STALL_STREAM = 1


@dataclass(kw_only=True)
class LinkDirectionConfig(Config, prefix="link"):
    """Settings of one direction of the arm-base link (:class:`NetworkLink`). Each field's
    range is declared beside it (:func:`mobile_osf.controllers.checks.rng`);
    ``validate(prefix)`` checks them."""

    # One-way transport delay, s, in [0, 10] (a link slower than that is down, not slow).
    # Modelling choice (notes: 1-10 ms, not sourced).
    delay_s: float = rng(0.005, low=0, high=10, unit="s")
    # Extra delay of each message, uniform in [0, jitter_s], drawn from the link's seed and
    # the message's index, s, in [0, 10]. Modelling choice (not sourced).
    jitter_s: float = rng(0.002, low=0, high=10, unit="s")
    # Mean rate of random stalls, Hz (1/s), in [0, 1e3]; 0 turns them off. Each slot of
    # receive_period_s from t = 0 starts one with probability stall_rate_hz *
    # receive_period_s (a Bernoulli approximation of a Poisson process), which must be
    # <= 1 (LinkConfig and NetworkLink check it). Modelling choice (notes: rare stalls as
    # the stress case).
    stall_rate_hz: float = rng(0.0, low=0, high=1e3, unit="Hz")
    # Length of every stall window, random or injected, s, in [0, 3600]; 0 makes stalls
    # empty. Nagle's algorithm with delayed ACKs stalls a small-message stream up to ~200 ms
    # (notes); the length itself is a modelling choice (notes: 40-200 ms).
    stall_s: float = rng(0.2, low=0, high=3600, unit="s")
    # Start times of extra stalls (fault injection), s, each in [0, 86400] (a day of
    # simulated time), each stall_s long, in any order, at most 10000; empty for none.
    stalls_at_s: list[float] = rng([], low=0, high=86400, unit="s", max_size=10_000)


@dataclass(kw_only=True)
class LinkConfig(Config, prefix="link"):
    """The arm-base link, both directions: the control runs on the arm's computer (the
    paper), the velocity command crosses to the base's computer and the base's odometry
    comes back. Each field's range is declared beside it; ``validate(prefix)`` checks them
    and each direction's stall rate against the receiver's tick."""

    # True: both directions go through a NetworkLink; False: the ideal, instantaneous link.
    enabled: bool = False
    # Tick of the receiving computers, on which messages are delivered, s, in (0, 1]: a
    # Linux 2.4 kernel ran its timers at HZ = 100 (hardware-realism notes).
    receive_period_s: float = rng(0.01, low=0, low_open=True, high=1, unit="s")
    # Arm's computer -> base's computer: the base velocity command.
    command: LinkDirectionConfig = field(default_factory=LinkDirectionConfig)
    # Base's computer -> arm's computer: the base's odometry.
    odometry: LinkDirectionConfig = field(default_factory=LinkDirectionConfig)
    # True: between deliveries the arm's computer predicts the base pose from the last
    # odometry velocity (q + v (t - t_sent)), a compensation; False: it uses the last pose.
    predict_base_state: bool = False
    # Key of the jitter and stall draws, integer in [0, 2**64 - 1); the odometry direction
    # uses seed + 1.
    seed: int = rng(0, low=0, high=2**64 - 1, high_open=True)

    def _cross_checks(self) -> None:
        """Each direction's stall rate against the receiver's tick."""
        for name in ("command", "odometry"):
            rate = getattr(self, name).stall_rate_hz
            if rate * self.receive_period_s > 1:
                raise ValueError(
                    f"{name}.stall_rate_hz must be <= 1 / receive_period_s "
                    f"({1 / self.receive_period_s:g} Hz), got {rate!r}"
                )


def _is_seed(value: object) -> bool:
    return (
        isinstance(value, int | np.integer)
        and not isinstance(value, bool)
        and 0 <= int(value) < 2**64
    )


def link_queue_capacity(
    config: LinkDirectionConfig, send_period_s: float, injected_s: float = 0.0
) -> int:
    """Rows of the in-flight queue of a :class:`NetworkLink`.

    A message is in flight for at most delay_s + jitter_s + the stalls it meets, and in-order
    delivery holds it no longer than its predecessor, which obeys the same bound. The queue
    holds the messages sent over that time with up to :data:`SIZED_CHAINED_STALLS` stall
    windows chained (none if the config has no stalls), plus :data:`_QUEUE_MARGIN`.
    ``injected_s``: the longest injected stall window of the link (faults), s, sized for
    like the config's."""
    stalls_possible = config.stall_s > 0 and (config.stall_rate_hz > 0 or config.stalls_at_s)
    longest = max(config.stall_s if stalls_possible else 0.0, float(injected_s))
    stall_allowance = SIZED_CHAINED_STALLS * longest
    in_flight_s = config.delay_s + config.jitter_s + stall_allowance
    return math.ceil(in_flight_s / send_period_s) + _QUEUE_MARGIN


def message_jitter(seed: int, index: int, jitter_s: float) -> float:
    """The extra delay of message ``index``, s, uniform in [0, jitter_s).

    A function of (seed, index) only, so runs repeat whatever the simulator's steps."""
    if jitter_s == 0:
        return 0.0
    # The index goes in the counter's second word: the generator advances the first word
    # as it draws, so messages never share a stream.
    return jitter_s * float(_counter_rng(seed).at(index, _JITTER_STREAM).random())


@functools.lru_cache(maxsize=256)
def _block_slots(seed: int, block: int, start_probability: float) -> tuple[int, ...]:
    """The slots of ``block`` (``_SLOTS_PER_BLOCK`` of them from block x _SLOTS_PER_BLOCK)
    whose draw falls below ``start_probability``: a pure function of its arguments, kept
    for the blocks a run is in (each send asks for the one or two around its time)."""
    draws = _counter_rng(seed).at(block, _STALL_STREAM).random(_SLOTS_PER_BLOCK)
    first = block * _SLOTS_PER_BLOCK
    return tuple(first + int(i) for i in np.flatnonzero(draws < start_probability))


@functools.lru_cache(maxsize=16)
def _counter_rng(seed: int) -> CounterRng:
    """One re-keyable generator per seed (the draws are functions of seed and counter)."""
    return CounterRng(seed)


@dataclass(frozen=True, kw_only=True)
class StallSchedule:
    """The stall windows of one link direction, fixed by the seed: whether time t is stalled
    is computed from t alone, without history.

    Time from 0 is cut into slots of ``slot_s``; slot j starts a random window
    [j slot_s, j slot_s + stall_s) when its draw, a function of (seed, j), falls below
    ``start_probability``. Each time in ``starts_s`` starts one more window of ``stall_s``,
    and each pair in ``extra_s`` is one more window ``[start, end)`` of its own length (an
    injected ``link_stall``). Windows may overlap or touch: they then form one chain."""

    # Key of the slot draws, integer in [0, 2**64).
    seed: int
    # Slot length, s, > 0 (the receiver's period in NetworkLink).
    slot_s: float
    # Probability that a slot starts a window, in [0, 1].
    start_probability: float
    # Length of every window, s, >= 0.
    stall_s: float
    # Start times of the injected windows, s.
    starts_s: tuple[float, ...] = ()
    # Injected windows of their own lengths, (start, end) s.
    extra_s: tuple[tuple[float, float], ...] = ()

    def _random_slots(self, first_slot: int, last_slot: int) -> list[int]:
        """The slots first_slot..last_slot (inclusive) that start a random window."""
        first_slot = max(first_slot, 0)
        if self.start_probability <= 0 or last_slot < first_slot:
            return []
        slots: list[int] = []
        for block in range(first_slot // _SLOTS_PER_BLOCK, last_slot // _SLOTS_PER_BLOCK + 1):
            slots.extend(
                slot
                for slot in _block_slots(self.seed, block, self.start_probability)
                if first_slot <= slot <= last_slot
            )
        return slots

    def _random_starts(self, first_slot: int, last_slot: int) -> FloatArray:
        """Start times of the random windows of slots first_slot..last_slot (inclusive)."""
        slots = np.array(self._random_slots(first_slot, last_slot), dtype=np.int64)
        return slots * self.slot_s

    def windows(self, t0: float, t1: float) -> list[tuple[float, float]]:
        """The windows [start, end) that overlap [t0, t1), sorted by start, s."""
        if t1 <= t0:
            return []
        extra = [(s, e) for s, e in self.extra_s if e > s and s < t1 and e > t0]
        if self.stall_s <= 0:
            return sorted(extra)
        random = self._random_starts(
            math.floor((t0 - self.stall_s) / self.slot_s), math.floor(t1 / self.slot_s) + 1
        )
        starts = np.concatenate((random, np.asarray(self.starts_s, dtype=np.float64)))
        starts = np.sort(starts[(starts < t1) & (starts + self.stall_s > t0)])
        return sorted([(float(s), float(s) + self.stall_s) for s in starts] + extra)

    def _ends_of_windows_containing(self, t: float) -> list[float]:
        """Ends of the windows with start <= t < end, to within TIME_TOLERANCE_S (on floats:
        the link asks this for every message it sends)."""
        ends = [e for s, e in self.extra_s if s - TIME_TOLERANCE_S <= t < e - TIME_TOLERANCE_S]
        if self.stall_s <= 0:
            return ends
        slots = self._random_slots(
            math.floor((t - self.stall_s) / self.slot_s) - 1, math.floor(t / self.slot_s) + 1
        )
        for start in [slot * self.slot_s for slot in slots] + list(self.starts_s):
            end = start + self.stall_s
            if start - TIME_TOLERANCE_S <= t < end - TIME_TOLERANCE_S:
                ends.append(end)
        return ends

    def is_stalled(self, t: float) -> bool:
        """Whether time t lies in a stall window."""
        if self.stall_s <= 0 and not self.extra_s:
            return False
        return len(self._ends_of_windows_containing(t)) > 0

    def release_time(self, t: float) -> float:
        """The end of the chain of windows that contains t; t itself if t is not stalled."""
        if self.stall_s <= 0 and not self.extra_s:
            return t
        for _ in range(MAX_CHAINED_STALLS):
            ends = self._ends_of_windows_containing(t)
            if not ends:
                return t
            t = float(max(ends))
        raise RuntimeError(
            f"more than {MAX_CHAINED_STALLS} stall windows chained at t = {t} s: the link "
            "never recovers; lower stall_rate_hz or stall_s"
        )


# Columns of a row of the in-flight queue, before the message's values.
_ARRIVAL, _SENT, _INDEX = range(3)
_ROW_HEADER = 3

# Entries of the bookkeeping state.
(
    _HEAD,  # row of the oldest message in flight
    _COUNT,  # messages in flight
    _NEXT_INDEX,  # index of the next message to send
    _LAST_ARRIVAL,  # arrival time of the last message sent, s (-inf before any)
    _LAST_RECEIVE,  # time of the last receiver tick, s (-inf before any)
    _MAILBOX_FULL,  # 1.0 when a message has arrived that the receiver has not read yet
    _MAILBOX_INDEX,  # index of that message
    _MAILBOX_SENT,  # its send time, s
) = range(8)
_BOOK_SIZE = 8


class NetworkLink(LeafSystem):
    """One direction of the arm-base TCP/IP link: a sampled, delayed, jittered, stalling,
    in-order message stream read on the receiver's tick.

    .. pydrake_system::

        name: NetworkLink
        input_ports:
        - message
        output_ports:
        - delivered
        - sequence
        - sent_time_s
        - dropped
        - lost

    ``message`` (``size``), in whatever units the message carries, is sampled by the sender
    every ``send_period_s`` from t = 0: sample k, at t_k, is message k. It arrives at
    t_k + delay_s + jitter_k (:func:`message_jitter`), moved to the end of the stall chain
    it falls in (:class:`StallSchedule`, from ``stall_rate_hz``, ``stall_s`` and
    ``stalls_at_s``) and never before message k - 1 (TCP delivers in order). The receiver
    ticks every ``receive_period_s`` from ``receive_offset_s`` (a 10 ms tick is a Linux 2.4
    kernel at HZ=100); each tick reads every message that has arrived (arrival <= tick, to
    within :data:`TIME_TOLERANCE_S`) and the outputs take the newest of them, held until a
    later tick reads something:

    - ``delivered`` (``size``): the newest message read; before the first, zero or the value
      of :meth:`set_initial_message`.
    - ``sequence`` (1): index + 1 of that message, 0 before any: a watchdog on the receiving
      side compares it between its ticks to see whether a new message came.
    - ``sent_time_s`` (1): when that message was sampled, s (0 before any), so that a
      consumer can compute its staleness, now - sent_time_s, at any time.
    - ``dropped`` (1): messages dropped because the in-flight queue was full.
    - ``lost`` (1): messages lost in a loss window (below).

    Injected faults (:mod:`mobile_osf.diagrams.faults`), windows ``(start, end)`` of
    simulated time: ``stall_windows_s`` are stall windows of their own lengths beside the
    config's (a ``link_stall``: what is sent in one arrives at its end, in order), and a
    message sampled in one of ``loss_windows_s`` is lost (a ``command_loss``: never
    delivered, counted in ``lost``; its index is used up, so the jitter of the messages
    after it is the run's without the loss).

    All outputs are discrete state (no direct feedthrough). All draws are functions of
    ``seed`` and the message index or slot, so a run repeats exactly; give the two
    directions of a link different seeds.

    Timing at one instant: a sample and a receiver tick at the same time are handled in one
    discrete update as if the sample came first, so a message with zero delay sent at a
    receiver tick is read at that tick. (Both handlers read and write the same in-progress
    discrete state, and each makes the result the same whichever of them Drake runs
    first.) Hence
    the ideal link, delay_s = jitter_s = 0, no stalls, receive_period_s == send_period_s
    and receive_offset_s = 0, is exactly a ``ZeroOrderHold(send_period_s)``: the outputs
    over [t_k, t_k+1) hold the message sampled at t_k, zero periods late. As anywhere in
    Drake, the value sampled at t_k is the sending system's output before that system's
    own update at t_k.

    The in-flight queue has :func:`link_queue_capacity` rows (:attr:`queue_capacity`),
    enough for :data:`SIZED_CHAINED_STALLS` stalls back to back. A send into a full queue
    drops the oldest message in flight and counts it in ``dropped``. The queue fills only
    under longer chains, whose messages in flight share the chain's end as arrival time, so
    a drop loses a message that would have been read together with newer ones; then only
    ``dropped`` shows it.
    """

    def __init__(
        self,
        size: int,
        config: LinkDirectionConfig,
        *,
        send_period_s: float,
        receive_period_s: float,
        receive_offset_s: float = 0.0,
        seed: int = 0,
        stall_windows_s: tuple[tuple[float, float], ...] = (),
        loss_windows_s: tuple[tuple[float, float], ...] = (),
    ) -> None:
        super().__init__()
        config.validate("link")
        extra = time_windows.windows(stall_windows_s, "stall_windows_s")
        self._losses = time_windows.windows(loss_windows_s, "loss_windows_s")
        if not (isinstance(size, int | np.integer) and not isinstance(size, bool) and size >= 1):
            raise ValueError(f"size must be an integer >= 1, got {size!r}")
        for name, value in (
            ("send_period_s", send_period_s),
            ("receive_period_s", receive_period_s),
        ):
            if not (is_real(value) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0 s, got {value!r}")
        if not (
            is_real(receive_offset_s) and math.isfinite(receive_offset_s) and receive_offset_s >= 0
        ):
            raise ValueError(
                f"receive_offset_s must be a finite number >= 0 s, got {receive_offset_s!r}"
            )
        if not _is_seed(seed):
            raise ValueError(f"seed must be an integer in [0, 2**64), got {seed!r}")
        start_probability = config.stall_rate_hz * receive_period_s
        if start_probability > 1:
            raise ValueError(
                "link.stall_rate_hz times receive_period_s must be <= 1 (at most one stall "
                f"starts per receiver tick), got {config.stall_rate_hz!r} Hz * "
                f"{receive_period_s!r} s"
            )

        self._size = int(size)
        self._delay_s = float(config.delay_s)
        self._jitter_s = float(config.jitter_s)
        self._seed = int(seed)
        self._stalls = StallSchedule(
            seed=self._seed,
            slot_s=float(receive_period_s),
            start_probability=float(start_probability),
            stall_s=float(config.stall_s),
            starts_s=tuple(sorted(float(s) for s in config.stalls_at_s)),
            extra_s=extra,
        )
        self._capacity = link_queue_capacity(
            config, send_period_s, max((e - s for s, e in extra), default=0.0)
        )

        self._message_port = self.DeclareVectorInputPort(name="message", size=self._size)
        # In-flight queue, a ring of rows [arrival s, send time s, index, value (size)].
        self._queue_state = self.DeclareDiscreteState(self._capacity * (_ROW_HEADER + self._size))
        book = np.zeros(_BOOK_SIZE)
        book[_LAST_ARRIVAL] = -math.inf
        book[_LAST_RECEIVE] = -math.inf
        self._book_state = self.DeclareDiscreteState(book)
        # The newest message that has arrived and not been read yet.
        self._mailbox_state = self.DeclareDiscreteState(self._size)
        self._delivered_state = self.DeclareDiscreteState(self._size)
        self._sequence_state = self.DeclareDiscreteState(1)
        self._sent_time_state = self.DeclareDiscreteState(1)
        self._dropped_state = self.DeclareDiscreteState(1)
        self._lost_state = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=send_period_s, offset_sec=0.0, update=self._on_send
        )
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=receive_period_s, offset_sec=receive_offset_s, update=self._on_receive
        )
        self._delivered_port = self.DeclareStateOutputPort(
            name="delivered", state_index=self._delivered_state
        )
        self._sequence_port = self.DeclareStateOutputPort(
            name="sequence", state_index=self._sequence_state
        )
        self._sent_time_port = self.DeclareStateOutputPort(
            name="sent_time_s", state_index=self._sent_time_state
        )
        self._dropped_port = self.DeclareStateOutputPort(
            name="dropped", state_index=self._dropped_state
        )
        self._lost_port = self.DeclareStateOutputPort(name="lost", state_index=self._lost_state)

    @property
    def queue_capacity(self) -> int:
        """Rows of the in-flight queue (:func:`link_queue_capacity`)."""
        return self._capacity

    @property
    def stall_schedule(self) -> StallSchedule:
        """The stall windows of this link (immutable)."""
        return self._stalls

    def set_initial_message(self, context: Context, value: ArrayLike) -> None:
        """Sets what ``delivered`` holds before the first delivery in this link's
        ``context`` (``size`` finite numbers), e.g. a zero command or the true initial
        odometry. ``sequence`` stays 0 and ``sent_time_s`` 0."""
        value = np.asarray(value, dtype=np.float64)
        if value.shape != (self._size,) or not np.all(np.isfinite(value)):
            raise ValueError(f"value must be {self._size} finite numbers, got {value!r}")
        context.SetDiscreteState(self._delivered_state, value)

    # The handlers work on the in-progress discrete_state, not the context: when the sample
    # and the receiver tick fall at one instant, the second handler sees the first's work.
    # They write in place through views of its groups (get_mutable_value), fetching a group
    # only when they change it: each fetch is a call into Drake, and a send changes only the
    # queue and the book unless a message lands or drops.

    def _queue_and_book(self, discrete_state: DiscreteValues) -> tuple[FloatArray, FloatArray]:
        queue = discrete_state.get_mutable_value(self._queue_state)
        book = discrete_state.get_mutable_value(self._book_state)
        return queue.reshape(self._capacity, _ROW_HEADER + self._size), book

    def _land(
        self, discrete_state: DiscreteValues, queue: FloatArray, book: FloatArray, now: float
    ) -> None:
        """Moves every message in flight that has arrived by ``now`` to the mailbox, which
        keeps the newest. Depends on ``now`` only, so it may run any number of times."""
        while book[_COUNT] > 0:
            row = queue[int(book[_HEAD])]
            if row[_ARRIVAL] > now + TIME_TOLERANCE_S:
                break
            discrete_state.get_mutable_value(self._mailbox_state)[:] = row[_ROW_HEADER:]
            book[_MAILBOX_FULL] = 1.0
            book[_MAILBOX_INDEX] = row[_INDEX]
            book[_MAILBOX_SENT] = row[_SENT]
            book[_HEAD] = (book[_HEAD] + 1) % self._capacity
            book[_COUNT] -= 1

    def _push(
        self,
        discrete_state: DiscreteValues,
        queue: FloatArray,
        book: FloatArray,
        now: float,
        value: FloatArray,
    ) -> None:
        """Puts the message sampled at ``now`` in flight, dropping the oldest if full."""
        index = int(book[_NEXT_INDEX])
        due = now + self._delay_s + message_jitter(self._seed, index, self._jitter_s)
        # In order (TCP): never before the message ahead. This keeps the queue sorted by
        # arrival, which _land relies on when it stops at the first message not yet due.
        arrival = max(self._stalls.release_time(due), float(book[_LAST_ARRIVAL]))
        if book[_COUNT] == self._capacity:
            book[_HEAD] = (book[_HEAD] + 1) % self._capacity
            book[_COUNT] -= 1
            discrete_state.get_mutable_value(self._dropped_state)[0] += 1.0
        row = int((book[_HEAD] + book[_COUNT]) % self._capacity)
        queue[row, :_ROW_HEADER] = (arrival, now, index)
        queue[row, _ROW_HEADER:] = value
        book[_COUNT] += 1
        book[_NEXT_INDEX] = index + 1
        book[_LAST_ARRIVAL] = arrival

    def _read_mailbox(self, discrete_state: DiscreteValues, book: FloatArray) -> None:
        """The receiver reads: the outputs take the mailbox's message, if any."""
        if book[_MAILBOX_FULL]:
            mailbox = discrete_state.get_mutable_value(self._mailbox_state)
            discrete_state.get_mutable_value(self._delivered_state)[:] = mailbox
            discrete_state.get_mutable_value(self._sequence_state)[0] = book[_MAILBOX_INDEX] + 1.0
            discrete_state.get_mutable_value(self._sent_time_state)[0] = book[_MAILBOX_SENT]
            book[_MAILBOX_FULL] = 0.0

    def _on_send(self, context: Context, discrete_state: DiscreteValues) -> None:
        now = context.get_time()
        queue, book = self._queue_and_book(discrete_state)
        # Landing first leaves only messages due after now in the queue, so whether a push
        # drops depends on time alone, not on whether the receiver's tick ran first.
        self._land(discrete_state, queue, book, now)
        if self._losses and time_windows.active(now, self._losses) >= 0:
            book[_NEXT_INDEX] += 1.0
            discrete_state.get_mutable_value(self._lost_state)[0] += 1.0
        else:
            self._push(discrete_state, queue, book, now, self._message_port.Eval(context))
        self._land(discrete_state, queue, book, now)
        if book[_LAST_RECEIVE] == now:
            # The receiver's tick at this instant ran before this sample: read again.
            self._read_mailbox(discrete_state, book)

    def _on_receive(self, context: Context, discrete_state: DiscreteValues) -> None:
        now = context.get_time()
        queue, book = self._queue_and_book(discrete_state)
        self._land(discrete_state, queue, book, now)
        book[_LAST_RECEIVE] = now
        self._read_mailbox(discrete_state, book)


class BaseStatePredictor(LeafSystem):
    """The arm computer's prediction of the base between odometry deliveries.

    .. pydrake_system::

        name: BaseStatePredictor
        input_ports:
        - base_state
        - sent_time_s
        output_ports:
        - predicted_base_state

    ``base_state`` (6) is the last delivered odometry [x, y, theta; xdot, ydot, thetadot]
    and ``sent_time_s`` (1) when it was sampled (a NetworkLink's outputs). The output is
    ``[q + v (t - t_sent); v]``: the pose extrapolated at the last velocity to the current
    time, a compensation for the link's delay (``link.predict_base_state``). Direct
    feedthrough; evaluated whenever a controller reads it.
    """

    def __init__(self) -> None:
        super().__init__()
        self._state_port = self.DeclareVectorInputPort(name="base_state", size=6)
        self._sent_port = self.DeclareVectorInputPort(name="sent_time_s", size=1)
        self.DeclareVectorOutputPort(name="predicted_base_state", size=6, calc=self._calc_predicted)

    def _calc_predicted(self, context: Context, output: BasicVector) -> None:
        x = self._state_port.Eval(context)
        age = max(context.get_time() - float(self._sent_port.Eval(context)[0]), 0.0)
        output.SetFromVector(np.concatenate([x[:3] + age * x[3:], x[3:]]))
