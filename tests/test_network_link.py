"""Tests for diagrams/network_link.py: each test names the property of NetworkLink (one
direction of the arm-base TCP/IP link) it protects.

Simulations observe the outputs on a grid of times offset from every event (a quarter of
0.5 ms), so a reading is never taken at the instant of an update."""

import math
from dataclasses import dataclass

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, System
from pydrake.systems.primitives import TrajectorySource, ZeroOrderHold
from pydrake.trajectories import PiecewisePolynomial

from mobile_osf.diagrams.network_link import (
    TIME_TOLERANCE_S,
    LinkDirectionConfig,
    NetworkLink,
    StallSchedule,
    link_queue_capacity,
    message_jitter,
)

OUTPUTS = ("delivered", "sequence", "sent_time_s", "dropped")
GRID_STEP_S = 0.0005
GRID_OFFSET_S = 0.000125


def ideal() -> LinkDirectionConfig:
    return LinkDirectionConfig(delay_s=0.0, jitter_s=0.0)


def grid(t_end: float) -> np.ndarray:
    """Observation times in (0, t_end), none on a multiple of 0.5 ms."""
    return np.arange(GRID_OFFSET_S, t_end, GRID_STEP_S)


def ramp_source() -> TrajectorySource:
    """Message [t, -t]: each message's value is its own send time."""
    knots = np.array([[0.0, 10.0], [0.0, -10.0]])
    return TrajectorySource(PiecewisePolynomial.FirstOrderHold([0.0, 10.0], knots))


def with_ramp(dut: NetworkLink) -> Diagram:
    builder = DiagramBuilder()
    builder.AddNamedSystem("link", dut)
    source = builder.AddNamedSystem("ramp", ramp_source())
    builder.Connect(source.get_output_port(), dut.GetInputPort("message"))
    return builder.Build()


@dataclass
class Record:
    """Outputs of a link at the observation times."""

    times: np.ndarray
    delivered: np.ndarray
    sequence: np.ndarray
    sent_time_s: np.ndarray
    dropped: np.ndarray


def observe(root: System, dut: NetworkLink, times: np.ndarray) -> Record:
    """Simulates ``root`` (the link, or a diagram holding it) and reads the link's outputs at
    each of ``times``."""
    simulator = Simulator(root)
    context = dut.GetMyContextFromRoot(simulator.get_mutable_context())
    values = {name: [] for name in OUTPUTS}
    for t in times:
        simulator.AdvanceTo(t)
        for name in OUTPUTS:
            values[name].append(dut.GetOutputPort(name).Eval(context).copy())
    return Record(
        times=np.asarray(times),
        delivered=np.array(values["delivered"]),
        sequence=np.array(values["sequence"])[:, 0],
        sent_time_s=np.array(values["sent_time_s"])[:, 0],
        dropped=np.array(values["dropped"])[:, 0],
    )


def receiver_ticks(period_s: float, offset_s: float, t_end: float) -> np.ndarray:
    """Receiver tick times as Drake schedules them, offset + n * period."""
    return offset_s + np.arange(0, int((t_end - offset_s) / period_s) + 1) * period_s


def reference_sequence(
    dut: NetworkLink,
    config: LinkDirectionConfig,
    *,
    seed: int,
    send_period_s: float,
    ticks: np.ndarray,
) -> np.ndarray:
    """``sequence`` after each receiver tick, from the model's definition alone: arrival of
    message k = max(release(t_k + delay + jitter_k), arrival of k - 1); a tick at r shows
    the newest k with arrival <= r."""
    n_messages = int(ticks[-1] / send_period_s) + 1
    arrivals = np.empty(n_messages)
    previous = -math.inf
    for k in range(n_messages):
        due = k * send_period_s + config.delay_s + message_jitter(seed, k, config.jitter_s)
        previous = max(dut.stall_schedule.release_time(due), previous)
        arrivals[k] = previous
    return np.searchsorted(arrivals, ticks + TIME_TOLERANCE_S, side="right").astype(float)


def after_each_tick(record: Record, ticks: np.ndarray) -> np.ndarray:
    """Row of the record just after each tick (the observation before the next)."""
    return np.searchsorted(record.times, ticks, side="right")


# --- configuration and construction ------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"delay_s": -1}, r"^link\.command\.delay_s must be in \[0, 10\] s, got -1$"),
        ({"delay_s": math.nan}, r"^link\.command\.delay_s must be in \[0, 10\] s, got nan"),
        ({"jitter_s": math.inf}, r"^link\.command\.jitter_s must be in \[0, 10\] s, got inf"),
        ({"jitter_s": "1"}, r"^link\.command\.jitter_s must be a number in \[0, 10\] s"),
        ({"stall_rate_hz": -0.5}, r"^link\.command\.stall_rate_hz must be in \[0, 1000\] Hz"),
        ({"stall_s": -0.2}, r"^link\.command\.stall_s must be in \[0, 3600\] s"),
        ({"stall_s": True}, r"^link\.command\.stall_s must be a number in \[0, 3600\] s"),
        ({"stalls_at_s": [0.1, -1.0]}, r"^link\.command\.stalls_at_s\[1\] must be in \[0, "),
        ({"stalls_at_s": [math.nan]}, r"^link\.command\.stalls_at_s\[0\] must be in \[0, "),
        ({"stalls_at_s": 0.5}, r"^link\.command\.stalls_at_s must be a list of numbers"),
    ],
)
def test_bad_config_raises_naming_the_field(changes: dict, message: str) -> None:
    """A config field out of range is rejected by validate(prefix) with a message that
    starts with the dotted field name, and by the constructor (prefix "link")."""
    config = LinkDirectionConfig(**changes)
    with pytest.raises(ValueError, match=message):
        config.validate("link.command")
    with pytest.raises(ValueError, match=message.replace(r"link\.command", "link")):
        NetworkLink(3, config, send_period_s=0.005, receive_period_s=0.01)


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        ({"size": 0}, r"^size must be an integer >= 1, got 0"),
        ({"size": 1.5}, r"^size must be an integer >= 1"),
        ({"send_period_s": 0.0}, r"^send_period_s must be a finite number > 0 s, got 0.0"),
        ({"send_period_s": math.nan}, r"^send_period_s must be a finite number > 0 s"),
        ({"receive_period_s": -0.01}, r"^receive_period_s must be a finite number > 0 s"),
        ({"receive_offset_s": -0.001}, r"^receive_offset_s must be a finite number >= 0 s"),
        ({"receive_offset_s": math.inf}, r"^receive_offset_s must be a finite number >= 0 s"),
        ({"seed": -1}, r"^seed must be an integer in \[0, 2\*\*64\)"),
        ({"seed": 1.5}, r"^seed must be an integer in \[0, 2\*\*64\)"),
        (
            {"config": LinkDirectionConfig(stall_rate_hz=150.0)},
            r"^link\.stall_rate_hz times receive_period_s must be <= 1",
        ),
    ],
)
def test_bad_constructor_arguments_raise(arguments: dict, message: str) -> None:
    """Sizes, periods, offset and seed out of range, and a stall rate above one stall per
    receiver tick, are rejected with a message naming the argument."""
    kwargs = {
        "size": 3,
        "config": LinkDirectionConfig(),
        "send_period_s": 0.005,
        "receive_period_s": 0.01,
    } | arguments
    with pytest.raises(ValueError, match=message):
        NetworkLink(
            kwargs.pop("size"),
            kwargs.pop("config"),
            **kwargs,
        )


def test_defaults_are_the_modelling_choices() -> None:
    """Defaults: 5 ms delay, 2 ms jitter, no random stalls, 200 ms stall length, no injected
    stalls; they validate and validate() returns the config."""
    config = LinkDirectionConfig()
    assert config.validate("link.command") is config
    assert (config.delay_s, config.jitter_s, config.stall_rate_hz, config.stall_s) == (
        0.005,
        0.002,
        0.0,
        0.2,
    )
    assert config.stalls_at_s == []


def test_queue_capacity_covers_the_longest_flight() -> None:
    """The queue holds the messages sent over delay + jitter (+ two chained stalls when
    stalls can happen), plus two."""
    assert link_queue_capacity(LinkDirectionConfig(), 0.005) == math.ceil(0.007 / 0.005) + 2
    stalling = LinkDirectionConfig(stalls_at_s=[1.0])
    assert link_queue_capacity(stalling, 0.005) == math.ceil(0.407 / 0.005) + 2
    dut = NetworkLink(3, stalling, send_period_s=0.005, receive_period_s=0.01)
    assert dut.queue_capacity == link_queue_capacity(stalling, 0.005)


def test_ports_initial_outputs_and_no_direct_feedthrough() -> None:
    """Ports by name and size; outputs are state, so no direct feedthrough; before any
    delivery the outputs are zero, or the initial message set on the context."""
    dut = NetworkLink(3, LinkDirectionConfig(), send_period_s=0.005, receive_period_s=0.01)
    assert dut.num_input_ports() == 1
    assert dut.GetInputPort("message").size() == 3
    sizes = {name: dut.GetOutputPort(name).size() for name in OUTPUTS}
    assert sizes == {"delivered": 3, "sequence": 1, "sent_time_s": 1, "dropped": 1}
    assert not dut.HasAnyDirectFeedthrough()

    context = dut.CreateDefaultContext()
    for name in OUTPUTS:
        assert_array_equal(dut.GetOutputPort(name).Eval(context), 0.0)
    dut.set_initial_message(context, [1.0, -2.0, 0.5])
    assert_array_equal(dut.GetOutputPort("delivered").Eval(context), [1.0, -2.0, 0.5])
    assert_array_equal(dut.GetOutputPort("sequence").Eval(context), [0.0])
    with pytest.raises(ValueError, match="value must be 3 finite numbers"):
        dut.set_initial_message(context, [1.0, 2.0])
    with pytest.raises(ValueError, match="value must be 3 finite numbers"):
        dut.set_initial_message(context, [1.0, 2.0, math.nan])


# --- the ideal link ----------------------------------------------------------------------


def test_ideal_link_delivers_in_the_same_update() -> None:
    """With zero delay and jitter, no stalls and equal periods and offsets, the two events
    have one timing, and one update both samples and delivers: zero periods late."""
    dut = NetworkLink(2, ideal(), send_period_s=0.01, receive_period_s=0.01)
    attribute = dut.GetUniquePeriodicDiscreteUpdateAttribute()
    assert (attribute.period_sec(), attribute.offset_sec()) == (0.01, 0.0)
    context = dut.CreateDefaultContext()
    context.SetTime(0.03)
    dut.GetInputPort("message").FixValue(context, [4.0, -5.0])
    context.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(context))
    assert_array_equal(dut.GetOutputPort("delivered").Eval(context), [4.0, -5.0])
    assert_array_equal(dut.GetOutputPort("sequence").Eval(context), [1.0])
    assert_array_equal(dut.GetOutputPort("sent_time_s").Eval(context), [0.03])


def test_ideal_link_is_a_zero_order_hold() -> None:
    """The ideal link's output equals a ZeroOrderHold of the same period at every time, and
    the sequence counts one message per period."""
    period = 0.005
    builder = DiagramBuilder()
    source = builder.AddNamedSystem("ramp", ramp_source())
    dut = builder.AddNamedSystem(
        "link", NetworkLink(2, ideal(), send_period_s=period, receive_period_s=period)
    )
    hold = builder.AddNamedSystem("hold", ZeroOrderHold(period, 2))
    builder.Connect(source.get_output_port(), dut.GetInputPort("message"))
    builder.Connect(source.get_output_port(), hold.get_input_port())
    diagram = builder.Build()

    times = grid(0.3)
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    link_context = dut.GetMyContextFromRoot(root)
    hold_context = hold.GetMyContextFromRoot(root)
    for t in times:
        simulator.AdvanceTo(t)
        held = hold.get_output_port().Eval(hold_context)
        assert_array_equal(dut.GetOutputPort("delivered").Eval(link_context), held)
        n = math.floor(t / period)
        assert dut.GetOutputPort("sequence").Eval(link_context)[0] == n + 1
        assert_allclose(dut.GetOutputPort("sent_time_s").Eval(link_context), [n * period])


@pytest.mark.parametrize(
    ("config", "instants"),
    [
        (ideal(), (0.0, 0.05)),
        (
            LinkDirectionConfig(delay_s=0.005, jitter_s=0.003, stalls_at_s=[0.1, 0.3, 0.5]),
            (0.05, 0.6, 0.7),
        ),
    ],
)
def test_result_does_not_depend_on_handler_order(
    config: LinkDirectionConfig, instants: tuple[float, ...]
) -> None:
    """At an instant with both a sample and a receiver tick, running the receiver's handler
    first or second gives the same state: for the ideal link (the sample is read at once)
    and for a full queue dropping messages. (Drake happens to run them in declaration
    order; the result must not rely on it.)"""
    dut = NetworkLink(2, config, send_period_s=0.005, receive_period_s=0.01, seed=7)
    diagram = with_ramp(dut)
    for t_event in instants:
        simulator = Simulator(diagram)
        simulator.AdvanceTo(max(t_event - 0.001, 0.0))
        root = simulator.get_mutable_context()
        root.SetTime(t_event)
        context = dut.GetMyContextFromRoot(root)
        states = []
        for first, second in ((dut._on_send, dut._on_receive), (dut._on_receive, dut._on_send)):
            state = context.get_discrete_state().Clone()
            first(context, state)
            second(context, state)
            states.append(state)
        for group in range(states[0].num_groups()):
            assert_array_equal(states[0].get_value(group), states[1].get_value(group))
        context.SetDiscreteState(states[1])
        if config.delay_s == 0:
            # Zero delay: the sample taken at this instant is the one read.
            assert_allclose(dut.GetOutputPort("sent_time_s").Eval(context), [t_event])
    if config.stalls_at_s:
        assert dut.GetOutputPort("dropped").Eval(context)[0] > 0, (
            "the last instant must test a full queue"
        )


# --- timing --------------------------------------------------------------------------------


@pytest.mark.parametrize("delay_s", [0.0, 0.003, 0.007, 0.0123])
def test_delay_is_exact_in_receiver_ticks(delay_s: float) -> None:
    """A step in the input between samples is sent at the next sample t_s and appears at the
    first receiver tick >= t_s + delay_s, not earlier and not later, carried by the newest
    message due by that tick."""
    send, receive, offset = 0.005, 0.01, 0.002
    dut = NetworkLink(
        1,
        LinkDirectionConfig(delay_s=delay_s, jitter_s=0.0),
        send_period_s=send,
        receive_period_s=receive,
        receive_offset_s=offset,
    )
    simulator = Simulator(dut)
    context = simulator.get_mutable_context()
    port = dut.GetInputPort("message")
    port.FixValue(context, [0.0])
    simulator.AdvanceTo(0.0123)
    port.FixValue(context, [1.0])
    t_send = 0.015
    expected_tick = offset + math.ceil((t_send + delay_s - offset) / receive - 1e-9) * receive
    first_seen = None
    for t in grid(0.06):
        if t <= 0.0123:
            continue
        simulator.AdvanceTo(t)
        if dut.GetOutputPort("delivered").Eval(context)[0] == 1.0 and first_seen is None:
            first_seen = t
            newest = math.floor((expected_tick - delay_s) / send + 1e-9) * send
            assert_allclose(dut.GetOutputPort("sent_time_s").Eval(context), [newest])
    assert first_seen is not None
    assert expected_tick < first_seen < expected_tick + GRID_STEP_S


@pytest.mark.parametrize(
    ("send", "receive", "offset"),
    [(0.005, 0.01, 0.003), (0.01, 0.004, 0.0015)],
)
def test_outputs_change_only_on_receiver_ticks_and_carry_samples(
    send: float, receive: float, offset: float
) -> None:
    """The outputs change only at receiver ticks (offset + n receive); each delivered message
    is the input sampled at a multiple of the send period, the newest sent by the tick
    (zero delay); so the sequence grows by receive / send per tick on average."""
    dut = NetworkLink(
        2, ideal(), send_period_s=send, receive_period_s=receive, receive_offset_s=offset
    )
    record = observe(with_ramp(dut), dut, grid(0.5))
    ticks = receiver_ticks(receive, offset, 0.5)

    changed = np.flatnonzero(np.diff(record.sequence) != 0)
    for i in changed:
        t0, t1 = record.times[i], record.times[i + 1]
        assert np.any((ticks > t0) & (ticks < t1)), f"change between {t0} and {t1}, no tick"
    assert_array_equal(np.diff(record.sequence) >= 0, True)
    seen = record.sequence > 0
    # The value is the ramp at the send time, and the send time is on the sender's grid.
    assert_allclose(record.delivered[seen, 0], record.sent_time_s[seen], atol=1e-12)
    assert_allclose(record.delivered[seen, 1], -record.sent_time_s[seen], atol=1e-12)
    assert_allclose(
        record.sent_time_s[seen] / send, np.round(record.sent_time_s[seen] / send), atol=1e-9
    )
    assert_allclose(record.sent_time_s[seen], (record.sequence[seen] - 1) * send, atol=1e-12)
    # Zero delay: after each tick, the newest message sent by that tick.
    rows = after_each_tick(record, ticks)
    assert_allclose(record.sequence[rows], np.floor(ticks / send + 1e-9) + 1)


# --- jitter, order, seeds ----------------------------------------------------------------


def test_jitter_is_uniform_in_its_range_and_keyed_by_seed_and_index() -> None:
    """Jitter of each message lies in [0, jitter_s), spreads over the whole range with mean
    jitter_s / 2, repeats for the same (seed, index) and differs for another seed."""
    jitter_s = 0.004
    draws = np.array([message_jitter(5, k, jitter_s) for k in range(20000)])
    assert np.all((draws >= 0) & (draws < jitter_s))
    assert draws.min() < 0.001 * jitter_s and draws.max() > 0.999 * jitter_s
    assert abs(draws.mean() - jitter_s / 2) < 0.02 * jitter_s
    assert message_jitter(5, 123, jitter_s) == draws[123]
    other = np.array([message_jitter(6, k, jitter_s) for k in range(100)])
    assert np.all(other != draws[:100])
    assert message_jitter(5, 3, 0.0) == 0.0


def test_jitter_larger_than_send_period_keeps_delivery_in_order() -> None:
    """With jitter larger than the send period, messages still arrive in order: sequence and
    send time never decrease, and every message is read no earlier than send + delay and no
    later than send + delay + jitter + one receiver period."""
    config = LinkDirectionConfig(delay_s=0.004, jitter_s=0.012)
    send, receive = 0.005, 0.001
    dut = NetworkLink(2, config, send_period_s=send, receive_period_s=receive, seed=11)
    record = observe(with_ramp(dut), dut, grid(1.0))
    assert np.all(np.diff(record.sequence) >= 0)
    assert np.all(np.diff(record.sent_time_s) >= 0)
    new = np.flatnonzero(np.diff(record.sequence) > 0) + 1
    age = record.times[new] - record.sent_time_s[new]
    assert np.all(age >= config.delay_s)
    assert np.all(age <= config.delay_s + config.jitter_s + receive + GRID_STEP_S)
    # Jitter reorders nothing but does skip: some ticks read more than one message.
    assert np.any(np.diff(record.sequence) > 1)
    assert record.dropped[-1] == 0


def test_outputs_match_the_model_with_jitter_and_random_stalls() -> None:
    """After every receiver tick, sequence equals the definition: message k arrives at
    max(release(t_k + delay + jitter_k), arrival of k - 1) and a tick shows the newest
    arrived; the value and send time are that message's."""
    config = LinkDirectionConfig(delay_s=0.003, jitter_s=0.008, stall_rate_hz=2.0, stall_s=0.05)
    send, receive, offset, seed = 0.005, 0.01, 0.004, 21
    dut = NetworkLink(
        2, config, send_period_s=send, receive_period_s=receive, receive_offset_s=offset, seed=seed
    )
    t_end = 3.0
    record = observe(with_ramp(dut), dut, grid(t_end))
    assert len(dut.stall_schedule.windows(0.0, t_end)) >= 2, "the run must meet stalls"
    ticks = receiver_ticks(receive, offset, t_end - GRID_STEP_S)
    expected = reference_sequence(dut, config, seed=seed, send_period_s=send, ticks=ticks)
    rows = after_each_tick(record, ticks)
    assert_array_equal(record.sequence[rows], expected)
    seen = record.sequence > 0
    assert_allclose(record.sent_time_s[seen], (record.sequence[seen] - 1) * send, atol=1e-12)
    assert_allclose(record.delivered[seen, 0], record.sent_time_s[seen], atol=1e-12)


def test_same_seed_same_outputs_different_seed_different() -> None:
    """Two runs with one seed give identical outputs, also when the simulator is advanced in
    other steps; another seed gives other jitter and so other outputs."""
    config = LinkDirectionConfig(delay_s=0.002, jitter_s=0.009, stall_rate_hz=1.0, stall_s=0.04)

    def run(seed: int, times: np.ndarray) -> Record:
        dut = NetworkLink(2, config, send_period_s=0.005, receive_period_s=0.002, seed=seed)
        return observe(with_ramp(dut), dut, times)

    times = grid(1.0)
    first, again, other = run(3, times), run(3, times), run(4, times)
    coarse = run(3, times[::7])
    for name in OUTPUTS:
        assert_array_equal(getattr(first, name), getattr(again, name))
        assert_array_equal(getattr(first, name)[::7], getattr(coarse, name))
    assert np.any(first.sequence != other.sequence)


# --- stalls --------------------------------------------------------------------------------


def test_stall_schedule_chains_windows_and_releases_at_the_end() -> None:
    """A time inside overlapping windows is released at the end of the whole chain; a time
    at a window's end is not stalled; times outside any window release at once."""
    schedule = StallSchedule(
        seed=0, slot_s=0.01, start_probability=0.0, stall_s=0.2, starts_s=(0.1, 0.25, 0.7)
    )
    assert_allclose(schedule.windows(0.0, 1.0), [(0.1, 0.3), (0.25, 0.45), (0.7, 0.9)])
    assert schedule.windows(0.46, 0.69) == []
    assert schedule.release_time(0.05) == 0.05
    assert schedule.release_time(0.1) == pytest.approx(0.45)
    assert schedule.release_time(0.15) == pytest.approx(0.45)
    assert schedule.release_time(0.45) == 0.45
    assert schedule.is_stalled(0.05 + 0.05)
    assert schedule.is_stalled(0.44) and not schedule.is_stalled(0.45)
    assert schedule.release_time(0.75) == pytest.approx(0.9)


def test_injected_stall_holds_the_output_then_delivers_the_newest() -> None:
    """A stall injected at 0.1 s for 0.2 s holds the outputs at the last message read before
    it for exactly the stall, then the first tick after it reads the newest message sent
    (the one due at the stall's end); afterwards the link is back to its plain delay."""
    config = LinkDirectionConfig(delay_s=0.005, jitter_s=0.0, stall_s=0.2, stalls_at_s=[0.1])
    send, receive = 0.005, 0.01
    dut = NetworkLink(2, config, send_period_s=send, receive_period_s=receive)
    record = observe(with_ramp(dut), dut, grid(0.5))
    stalled = (record.times > 0.1) & (record.times < 0.3)
    # Sent at 0.09, arrived at 0.095, read at the tick at 0.1: the last before the stall.
    assert_allclose(record.sent_time_s[stalled], 0.09, atol=1e-12)
    held = record.times[np.flatnonzero(np.diff(record.sequence) != 0) + 1]
    gaps = np.diff(held)
    assert gaps.max() == pytest.approx(0.2, abs=GRID_STEP_S)
    just_after = np.flatnonzero(record.times > 0.3)[0]
    assert record.sent_time_s[just_after] == pytest.approx(0.295, abs=1e-12)
    assert record.sequence[just_after] == 60
    assert_allclose(record.delivered[just_after], [0.295, -0.295], atol=1e-12)
    later = np.flatnonzero(record.times > 0.41)[0]
    assert record.sent_time_s[later] == pytest.approx(0.405, abs=1e-12)
    assert record.dropped[-1] == 0


def test_random_stalls_cover_the_expected_fraction_of_time() -> None:
    """Random stalls at 0.5 Hz of 0.2 s cover about 1 - exp(-rate * stall) of a long run
    (within 20 %), start about rate * T times (within 15 %), and is_stalled agrees with
    the windows."""
    rate, stall, slot, t_end = 0.5, 0.2, 0.01, 2000.0
    schedule = StallSchedule(
        seed=9, slot_s=slot, start_probability=rate * slot, stall_s=stall, starts_s=()
    )
    windows = schedule.windows(0.0, t_end)
    assert abs(len(windows) / (rate * t_end) - 1.0) < 0.15
    covered, end = 0.0, -math.inf
    for start, stop in windows:
        covered += max(0.0, stop - max(start, end))
        end = max(end, stop)
    expected = 1.0 - math.exp(-rate * stall)
    assert abs(covered / t_end / expected - 1.0) < 0.2
    samples = np.random.default_rng(0).uniform(1.0, 200.0, 2000)
    inside = [any(a <= t < b for a, b in windows) for t in samples]
    assert [schedule.is_stalled(t) for t in samples] == inside
    assert any(inside)


# --- queue overflow ----------------------------------------------------------------------


def test_queue_overflow_drops_the_oldest_and_keeps_the_newest() -> None:
    """Three injected stalls back to back (0.6 s, more than the two the queue is sized for)
    overflow it: the oldest messages in flight are dropped and counted, while the messages
    due after the chain, in flight at the same time, are kept; so every tick still reads
    the newest message due by it, and the link then runs normally."""
    config = LinkDirectionConfig(
        delay_s=0.05, jitter_s=0.0, stall_s=0.2, stalls_at_s=[0.5, 0.1, 0.3]
    )
    send, receive = 0.005, 0.002
    dut = NetworkLink(2, config, send_period_s=send, receive_period_s=receive)
    t_end = 0.9
    record = observe(with_ramp(dut), dut, grid(t_end))
    # Sent at 0.05 ... 0.645: due in the chain [0.1, 0.7), so due at 0.7; sent at 0.65 ...
    # 0.695: due at 0.7 ... 0.745. At the sample at 0.695, 130 messages are in flight.
    assert dut.queue_capacity < 130
    during = (record.times > 0.1) & (record.times < 0.7)
    # Sent at 0.045, due at 0.095, read at the tick at 0.096: held through the chain.
    assert_allclose(record.sent_time_s[during], 0.045, atol=1e-12)
    ticks = receiver_ticks(receive, 0.0, t_end - GRID_STEP_S)
    expected = reference_sequence(dut, config, seed=0, send_period_s=send, ticks=ticks)
    assert_array_equal(record.sequence[after_each_tick(record, ticks)], expected)
    just_after = np.flatnonzero(record.times > 0.7)[0]
    assert record.sequence[just_after] == 131
    assert_allclose(record.delivered[just_after], [0.65, -0.65], atol=1e-12)
    assert record.dropped[just_after] == 130 - dut.queue_capacity
    assert record.dropped[-1] == record.dropped[just_after]
