"""Faults a real run meets, injected through ``faults.events`` (diagrams/faults.py), and
survived: each run is a few simulated seconds on the paper hardware (the ideal one where
said). Each checks: no exception, nothing non-finite in the logs or the fault metrics, the
ground-truth error (the plant's own contact force and state, not what the robot measures)
bounded while the fault lasts, and back within the paper's bounds (force +-2.5 N on the
table, +-2 N polishing; free motion 1 cm, here the norm of the motion error, which bounds
its X component) within the stated recovery time after the fault ends, and the
diagnostics or metrics saying what happened. The recovery times stated below are the
measured ones (2026-12-15, see the report's table) with a margin.

The first tests are the mechanism's parts on their own (no simulation). A known
limitation is a strict xfail: it passes when the controller is fixed."""

import functools
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from mobile_osf.controllers.base_velocity_servo import BaseServoConfig, BaseVelocityServo
from mobile_osf.controllers.layouts import TaskReference
from mobile_osf.controllers.osf_torque_controller import DIAGNOSTICS
from mobile_osf.controllers.references import TaskConfig, TaskReferenceSource
from mobile_osf.diagrams.base_drive import BaseDrive, BaseDriveConfig
from mobile_osf.diagrams.experiment import LOGGED
from mobile_osf.diagrams.faults import FAULT_STATUS, FaultEvent, FaultsConfig
from mobile_osf.diagrams.network_link import LinkDirectionConfig, NetworkLink
from mobile_osf.diagrams.run import RunResult, build_scenario, run
from mobile_osf.diagrams.scenario import Scenario, ScenarioError, load_scenario
from mobile_osf.diagrams.station import make_controller_plant

D = {name: i for i, name in enumerate(DIAGNOSTICS)}
TABLE_BOUND_N = 2.5
TABLE_TOP_M = 0.62  # models/table_scene.dmd.yaml: the table's top face
POLISH_BOUND_N = 2.0
MOTION_BOUND_M = 0.01


# --- the mechanism's parts -----------------------------------------------------------------


def test_events_load_from_one_set_and_name_a_bad_field():
    """A list of events is one ``--set`` (YAML flow syntax), replacing the list whole; a bad
    entry is refused naming it, before any work."""
    scenario = build_scenario(
        "force_moving",
        overrides=[
            "faults.events=[{kind: sensor_spike, start_s: 3.0, value: 50}, "
            "{kind: base_stall, start_s: 4.0, duration_s: 1.0}]"
        ],
    )
    assert scenario.faults.events == [
        FaultEvent(kind="sensor_spike", start_s=3.0, value=50.0),
        FaultEvent(kind="base_stall", start_s=4.0, duration_s=1.0),
    ]
    assert scenario.faults.windows("base_stall") == ((4.0, 5.0),)
    assert scenario.faults.valued("sensor_spike") == ((3.0, 3.0, 50.0),)
    bad = {
        "faults: {events: [{kind: base_stall, value: 1.0}]}": "faults.events[0].value",
        "faults: {events: [{kind: sensor_dropout}, {start_s: -1.0}]}": "faults.events[1].start_s",
        "faults: {events: {kind: base_stall}}": "faults.events must be a list",
        "faults: {events: [{kind: stall}]}": "faults.events[0].kind must be one of",
        "faults: {events: [{kind: link_stall}]}": "faults.events[0].kind link_stall needs",
    }
    for text, message in bad.items():
        with pytest.raises(ScenarioError, match=message.replace("[", r"\[").replace("]", r"\]")):
            load_scenario(data=text)


def _tick_at(system, context, t):
    context.SetTime(t)
    context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context))


def test_base_drive_stalls_in_its_window_and_counts_watchdog_trips():
    """In a base_stall window the drive's target is standstill (its ramp brakes the base),
    with new commands arriving all along (no watchdog); after it the command is followed
    again. Each time the watchdog trips, ``watchdog_trips`` counts one."""
    config = BaseDriveConfig(period_s=0.01, limp_timeout_s=0.05)
    drive = BaseDrive(config, stall_windows_s=[(0.5, 1.0)])
    context = drive.CreateDefaultContext()
    drive.GetInputPort("velocity_command").FixValue(context, [0.3, 0.0, 0.0])
    speeds, trips = [], []
    for k in range(200):
        t = 0.01 * k
        # A new command every tick, except in two gaps of 0.1 s (two watchdog trips).
        sequence = k if not (1.2 <= t < 1.3 or 1.6 <= t < 1.7) else -1
        if sequence >= 0:
            drive.GetInputPort("command_sequence").FixValue(context, [float(sequence)])
        _tick_at(drive, context, t)
        speeds.append(drive.GetOutputPort("velocity_reference").Eval(context)[0])
        trips.append(drive.GetOutputPort("watchdog_trips").Eval(context)[0])
    speeds = np.array(speeds)
    assert speeds[40] == pytest.approx(0.3)
    # 1.5 m/s^2 brakes 0.3 m/s in 0.2 s: standing from 0.7 s to the window's end.
    assert np.all(speeds[71:100] == 0.0)
    assert speeds[120] == pytest.approx(0.3)
    assert trips[119] == 0 and trips[-1] == 2


def test_ideal_servo_stalls_in_its_window_and_says_saturated():
    servo = BaseVelocityServo(BaseServoConfig(), stall_windows_s=[(0.2, 0.6)])
    context = servo.CreateDefaultContext()
    servo.GetInputPort("velocity_command").FixValue(context, [0.0, 0.2, 0.5])
    rows = []
    for k in range(160):
        _tick_at(servo, context, 0.005 * k)
        rows.append(
            [
                *servo.GetOutputPort("desired_state").Eval(context)[3:],
                servo.GetOutputPort("saturated").Eval(context)[0],
            ]
        )
    rows = np.array(rows)
    assert rows[39, :3] == pytest.approx([0.0, 0.2, 0.5])
    assert np.all(rows[100:120, :3] == 0.0) and np.all(rows[41:120, 3] == 1.0)
    assert rows[159, :3] == pytest.approx([0.0, 0.2, 0.5])


def _link_record(link: NetworkLink, times: np.ndarray) -> np.ndarray:
    """[delivered message (its send time), sequence, lost, dropped] at ``times``."""
    builder = DiagramBuilder()
    builder.AddNamedSystem("link", link)
    ramp = builder.AddSystem(
        TrajectorySource(PiecewisePolynomial.FirstOrderHold([0.0, 10.0], [[0.0, 10.0]]))
    )
    builder.Connect(ramp.get_output_port(), link.GetInputPort("message"))
    simulator = Simulator(builder.Build())
    context = link.GetMyContextFromRoot(simulator.get_mutable_context())
    out = []
    for t in times:
        simulator.AdvanceTo(t)
        out.append(
            [link.GetOutputPort(p).Eval(context)[0] for p in ("delivered", "sequence", "lost")]
            + [link.GetOutputPort("dropped").Eval(context)[0]]
        )
    return np.array(out)


def test_link_stall_window_delivers_nothing_then_everything_in_order():
    """An injected stall of its own length (not the config's stall_s): nothing is delivered
    in it, the newest message at its end, and the queue is sized for it (nothing dropped)."""
    config = LinkDirectionConfig(delay_s=0.0, jitter_s=0.0, stall_s=0.05)
    link = NetworkLink(
        1, config, send_period_s=0.005, receive_period_s=0.01, stall_windows_s=[(0.1, 0.4)]
    )
    rows = _link_record(link, np.arange(0.0025, 0.6, 0.01))
    during = rows[(np.arange(0.0025, 0.6, 0.01) > 0.105) & (np.arange(0.0025, 0.6, 0.01) < 0.4)]
    assert np.all(during[:, 0] == during[0, 0]) and during[0, 0] < 0.1
    after = rows[41]  # t = 0.4125: the tick at 0.41 read everything sent up to it
    assert after[0] == pytest.approx(0.41) and after[3] == 0.0


def test_command_loss_loses_the_messages_sampled_in_its_window():
    """Lost messages never arrive (``lost`` counts them) and use up their indices, so the
    next message after the window is delivered as if nothing had happened."""
    config = LinkDirectionConfig(delay_s=0.0, jitter_s=0.0)
    link = NetworkLink(
        1, config, send_period_s=0.005, receive_period_s=0.01, loss_windows_s=[(0.1, 0.3)]
    )
    rows = _link_record(link, np.arange(0.0025, 0.5, 0.01))
    times = np.arange(0.0025, 0.5, 0.01)
    during = rows[(times > 0.1) & (times < 0.3)]
    assert np.all(during[:, 0] == pytest.approx(0.095))
    assert rows[-1, 2] == 40.0  # 0.2 s at 5 ms
    k = np.searchsorted(times, 0.31)
    assert rows[k, 0] == pytest.approx(0.31) and rows[k, 1] == pytest.approx(0.31 / 0.005 + 1)


def test_force_setpoint_window_overrides_the_square_wave():
    task = TaskConfig(
        motion_mask_F=[1, 1, 1, 1, 1, 0], force_high_N=20.0, force_low_N=15.0, start_s=1.0
    )
    source = TaskReferenceSource(task, setpoint_windows=[(2.5, 3.0, -5.0)])
    axis = TaskReference.slices()["wrench_d_F"].start + 5
    for t, expected in ((2.0, 20.0), (2.5, -5.0), (2.99, -5.0), (3.0, 15.0)):
        assert source._vector(t)[axis] == expected
        assert np.array_equal(source._vector(t), source.value(t).pack())
    assert not source.is_constant


# --- faults in closed loop -----------------------------------------------------------------

# A one-sided excursion p0 + (A / 2)(1 - cos(2 pi tau / 4 s)) of the tool, 30 cm towards the
# base and 20 cm down, out and back in 4 s: it brings the wrist through q5 = 0 (IK: q5 from
# -0.74 at the start to +0.17 at the far end) with the base on its ellipse.
WRIST_PATH = [
    "task.sine_amplitude_W=[0.0, -0.15, -0.1]",
    "task.sine_period_s=4.0",
    "task.sine_phase_rad=-1.5707963267948966",
    "task.sine2_amplitude_W=[0.0, -0.15, -0.1]",
    "task.sine2_period_s=10000.0",
    "task.sine2_phase_rad=1.5707963267948966",
    "task.start_s=1.0",
    "task.ramp_s=0.5",
]

# The runs: (scenario, duration s, faults.events, more --set). Shared by the tests below.
CASES = {
    # A planned lift-off: the setpoint is -5 N (pull) for 0.5 s, so the pad leaves the
    # table and backs off at the approach speed, then re-approaches the 20/15 N task.
    "table_lift": (
        "force_stationary",
        5.5,
        "[{kind: force_setpoint, start_s: 3.0, duration_s: 0.5, value: -5.0}]",
        ["faults.force_bound_N=2.5"],
    ),
    # The same lift-off while polishing the canopy (strokes going on).
    "polish_lift": (
        "polish_moving",
        5.0,
        "[{kind: force_setpoint, start_s: 3.0, duration_s: 0.5, value: -5.0}]",
        [],
    ),
    # The pad slides off the table's near edge (y = -0.30; the pad's centre starts 5 cm
    # from it) and comes back: a stroke of -11 cm along world Y, 3 s.
    "table_edge": (
        "force_stationary",
        5.5,
        "[]",
        [
            "task.sine_amplitude_W=[0.0, -0.11, 0.0]",
            "task.sine_period_s=3.0",
            "task.ramp_s=0.5",
            "faults.force_bound_N=2.5",
        ],
    ),
    # The same, a -17 cm stroke: the pad crosses the edge at about 0.3 m/s.
    "table_edge_fast": (
        "force_stationary",
        5.5,
        "[]",
        [
            "task.sine_amplitude_W=[0.0, -0.17, 0.0]",
            "task.sine_period_s=3.0",
            "task.ramp_s=0.5",
            "faults.force_bound_N=2.5",
        ],
    ),
    # One sample at 50 N, then 100 ms of the sensor holding its last output, at the worst
    # of nine phases of the strokes tried (5.0 s: the Y stroke reversing, X at full speed).
    "sensor": (
        "polish_moving",
        5.6,
        "[{kind: sensor_spike, start_s: 2.5, value: 50.0},"
        " {kind: sensor_dropout, start_s: 5.0, duration_s: 0.1}]",
        [],
    ),
    "base_stall": (
        "free_motion_high",
        5.5,
        "[{kind: base_stall, start_s: 3.0, duration_s: 1.0}]",
        [],
    ),
    "base_stall_ideal": (
        "free_motion_high",
        5.5,
        "[{kind: base_stall, start_s: 3.0, duration_s: 1.0}]",
        ["hardware=ideal"],
    ),
    "wrist": ("free_motion_low", 5.5, "[]", WRIST_PATH),
    # 200 N asked of the pad on the canopy for 1 s, strokes going on.
    "saturation": (
        "polish_moving",
        5.0,
        "[{kind: force_setpoint, start_s: 2.5, duration_s: 1.0, value: 200.0}]",
        [],
    ),
    # A 200 ms stall of both directions with the base at 0.12 m/s, then 0.8 s of lost
    # commands (the watchdog's limp_timeout_s is 0.5 s).
    "link": (
        "free_motion_high",
        8.0,
        "[{kind: link_stall, start_s: 5.5, duration_s: 0.2},"
        " {kind: command_loss, start_s: 6.5, duration_s: 0.8}]",
        [],
    ),
}


@functools.cache
def _case(name: str) -> RunResult:
    scenario_name, duration, events, extra = CASES[name]
    scenario = build_scenario(
        scenario_name, duration_s=duration, overrides=[f"faults.events={events}", *extra]
    )
    return run(scenario=scenario, out_dir=None, figure=False)


def _survived(result: RunResult) -> dict:
    """No exception (we got here), the run complete, nothing non-finite in the logs or in
    the fault metrics; returns metrics.json's ``faults``."""
    assert result.metrics["status"] == "ok"
    assert set(result.log) == set(LOGGED) | {"t"}
    for key, values in result.log.items():
        assert np.all(np.isfinite(values)), key
    faults = result.metrics["faults"]
    for event in faults["events"]:
        for key, value in event.items():
            if key.endswith(("_max_N", "_max_m", "_after_N", "_after_m")):
                assert value is not None and math.isfinite(value), (event["kind"], key)
    assert np.all(result.log["osf_diagnostics"][D["nonfinite"]] == 0.0)
    return faults


def _window(result: RunResult, start: float, end: float) -> np.ndarray:
    t = result.log["t"]
    return (t >= start) & (t < end)


def _table_force_error(result: RunResult) -> np.ndarray:
    """Ground truth on the flat table, independent of the metrics' code: the pad's exact
    downward force minus the setpoint (tool Z is world -Z there)."""
    desired = result.log["task_reference"][TaskReference.slices()["wrench_d_F"]][5]
    return -result.log["contact_force_true_W"][2] - desired


def _contact_changes(result: RunResult) -> np.ndarray:
    flag = result.log["osf_diagnostics"][D["in_contact"]]
    return result.log["t"][1:][np.diff(flag) != 0]


def test_planned_lift_off_and_reapproach_on_the_table():
    """The pad leaves the table (contact flag off once, the exact force 0), backs away and
    re-approaches; within 0.8 s of the lift's end it is back within +-2.5 N and stays."""
    result = _case("table_lift")
    faults = _survived(result)
    (event,) = faults["events"]
    assert len(_contact_changes(result)) == 3  # made, lost, made again: no chatter
    lifted = _window(result, 3.1, 3.5)
    assert np.all(np.abs(result.log["contact_force_true_W"][:, lifted]) < 1e-6)
    assert event["force_recovery_s"] is not None and event["force_recovery_s"] <= 0.8
    error = _table_force_error(result)
    back = result.log["t"] > event["end_s"] + event["force_recovery_s"]
    assert np.abs(error[back]).max() <= TABLE_BOUND_N
    assert event["motion_error_true_max_m"] <= 0.002


def test_planned_lift_off_while_polishing_survives_and_recovers():
    """The same on the canopy: survived, bounded, no torque over a limit, and within +-2 N
    1.2 s after the lift's end (the pad backs away at approach_speed_mps while lifted and
    comes back at it: 1.00 s measured)."""
    result = _case("polish_lift")
    (event,) = _survived(result)["events"]
    assert event["force_error_true_max_N"] <= 20.0
    assert event["force_recovery_s"] is not None and event["force_recovery_s"] <= 1.2
    assert max(result.metrics["torque_peak_fraction"]) < 1.0
    # 10 N: the pad is still off the surface as the window ends.
    assert event["force_error_true_max_after_N"] <= 15.0
    assert event["motion_error_true_max_m"] <= MOTION_BOUND_M


def test_lift_off_while_polishing_does_not_throw_the_pad_back():
    """Out of contact after a lost contact the moment axes keep the surface's tilt (they
    used to snap back to the reference orientation at the full motion stiffness: joints 2,
    3 and 5 saturated, the pad was thrown onto the canopy at 48 N and the contact flag came
    back three times): made, lost, made again, and nothing touches while lifted."""
    result = _case("polish_lift")
    assert len(_contact_changes(result)) == 3
    lifted = _window(result, 3.05, 3.5)
    assert np.linalg.norm(result.log["contact_force_true_W"][:, lifted], axis=0).max() < 12.0


def _tool_height(result: RunResult) -> np.ndarray:
    """tool_tip's exact height (world z, m) at every logged sample, from the plant's state."""
    model = make_controller_plant(build_scenario("force_stationary"))
    context = model.context.Clone()
    world = model.plant.world_frame()
    heights = []
    for x in result.log["state"].T:
        model.plant.SetPositions(context, x[: model.plant.num_positions()])
        heights.append(
            model.plant.CalcRelativeTransform(context, world, model.tool_tip).translation()[2]
        )
    return np.array(heights)


def test_pad_sliding_off_the_table_edge_is_survived():
    """Over the edge the pad loses contact (the controller's flag says so); nothing goes
    non-finite and no torque leaves its limits. On the way the edge rule sees the centre of
    pressure reach the pad's rim and takes the setpoint to zero before the contact is lost."""
    result = _case("table_edge")
    _survived(result)
    assert len(_contact_changes(result)) >= 2
    assert result.metrics["contact_lost_s"] > 0.3
    assert max(result.metrics["torque_peak_fraction"]) < 1.0
    diag = result.log["osf_diagnostics"]
    going = _window(result, 2.0, 2.6)
    assert diag[D["edge_scale"]][going].min() == 0.0
    assert diag[D["edge_scale"]][_window(result, 1.0, 2.0)].min() == 1.0  # not on the table
    assert result.metrics["edge_rule_fraction_of_ticks"] > 0.0
    assert result.metrics["search_bounded_fraction_of_ticks"] > 0.0


def test_pad_back_over_the_table_makes_contact_again():
    """Off the edge the search goes at most search_depth_m (3 mm) past the last contact and
    holds there (it used to go on at 1.5 cm/s, 1.7 cm below the top once the force loop had
    pressed the pad into the edge, then strike the table's side at 55 N and pass under it).
    With the edge rule the contact is lost near the top; coming back, the pad lands on the
    table (true force under 25 N, sideways under 6 N), holds contact until the next stroke
    takes it over the edge again, and was never more than 7 mm below the table's top
    (measured 5.6 mm: 1.5 mm of it the pad's press at 20 N)."""
    result = _case("table_edge")
    diag = result.log["osf_diagnostics"]
    in_contact = diag[D["in_contact"]]
    off = _window(result, 2.6, 3.0)
    assert np.all(in_contact[off] == 0.0)
    assert np.all(diag[D["search_bounded"]][_window(result, 2.7, 3.0)] == 1.0)
    back = _window(result, 3.2, 5.3)
    assert np.all(in_contact[back] == 1.0)
    force = result.log["contact_force_true_W"]
    assert np.abs(force[2]).max() < 25.0
    assert np.abs(force[:2]).max() < 6.0
    height = _tool_height(result)
    assert TABLE_TOP_M - height.min() < 0.007


@pytest.mark.xfail(
    strict=True,
    reason="known limitation: crossing the edge fast (-17 cm stroke, about 0.3 m/s) the "
    "contact is lost before the edge rule has cut the setpoint, so the search is not "
    "bounded; the pad comes back 17 cm below the top and strikes the table's side (73 N "
    "sideways, a joint asked 1.8x its limit), as with neither mechanism",
)
def test_pad_crossing_the_edge_fast_comes_back_onto_the_table():
    result = _case("table_edge_fast")
    assert np.abs(result.log["contact_force_true_W"][:2]).max() < 10.0
    assert TABLE_TOP_M - _tool_height(result).min() < 0.01


def test_force_sensor_spike_and_dropout():
    """The controller sees one sample of 50 N (its measured force error 40 N for one tick)
    and then the sensor frozen for 100 ms; the exact force stays within +-2 N through the
    spike; through the dropout it leaves +-2 N (3.4 N at this phase: the controller
    cannot see the force change as the stroke reverses) and is back 50 ms after it."""
    result = _case("sensor")
    spike, dropout = _survived(result)["events"]
    measured_error = result.log["osf_diagnostics"][D["efz"]]
    near = _window(result, 2.49, 2.52)
    assert np.sort(measured_error[near])[-1] == pytest.approx(40.0, abs=1.5)
    assert np.sort(measured_error[near])[-2] < 5.0  # one tick only
    assert spike["force_recovery_s"] == 0.0
    assert spike["force_error_true_max_after_N"] <= POLISH_BOUND_N
    wrench = result.log["wrench_tool_tip"]
    held = _window(result, 5.0011, 5.1001)
    assert np.count_nonzero(held) == 99
    assert np.all(wrench[:, held] == wrench[:, np.flatnonzero(held)[0]][:, None])
    assert dropout["force_error_true_max_N"] <= 4.0
    assert dropout["force_recovery_s"] is not None and dropout["force_recovery_s"] <= 0.05


@pytest.mark.parametrize("case", ["base_stall", "base_stall_ideal"])
def test_base_stalled_for_a_second_while_the_arm_keeps_the_task(case):
    """The base stops (its speed under 5 mm/s by the window's end) and starts again; the
    tool's exact position error stays within 1 cm throughout (recovery time 0). (At the
    ellipse's fastest phase, 10 s in, the restart's catch-up reaches 10.6 mm: README.)"""
    result = _case(case)
    (event,) = _survived(result)["events"]
    assert event["base_speed_min_mps"] < 0.005
    assert event["motion_error_true_max_m"] <= MOTION_BOUND_M
    assert event["motion_error_true_max_after_m"] <= MOTION_BOUND_M
    assert event["motion_recovery_s"] == 0.0
    base_speed = np.linalg.norm(result.log["state"][9:11], axis=0)
    assert base_speed[_window(result, 5.0, 5.5)].max() > 0.05  # moving again


def test_wrist_singularity_crossed_during_motion():
    """q5 goes through 0 and back (twice through it) while the tool moves 36 cm: the
    singularity floor binds, no torque over its limit, nothing non-finite, and the exact
    motion error stays within 1 cm all along."""
    result = _case("wrist")
    _survived(result)
    q5 = result.log["state"][7]
    assert q5.min() < -0.5 and q5.max() > 0.05
    assert np.count_nonzero(np.diff(np.sign(q5)) != 0) == 2
    assert result.metrics["singularity_floor_fraction_of_ticks"] > 0.1
    assert max(result.metrics["torque_peak_fraction"]) < 1.0
    assert result.metrics["motion_error_true_max_m"] <= MOTION_BOUND_M
    assert result.metrics["orientation_error_true_max_rad"] <= 0.01


def test_torque_saturation_held_at_a_200_N_setpoint():
    """200 N on the canopy: the command asks for more than a joint has, the applied torques
    are clipped at the effort limits (and the diagnostics say so, with the force integral
    held), nothing non-finite, and after the window the force is back within +-2 N."""
    result = _case("saturation")
    (event,) = _survived(result)["events"]
    diag = result.log["osf_diagnostics"]
    window = _window(result, event["start_s"], event["end_s"])
    saturated = diag[D["sat1"] : D["sat6"] + 1].max(axis=0) > 0.5
    assert saturated[window].any()
    assert (diag[D["int_held_fz"]][window] > 0.5).any()
    assert max(result.metrics["torque_peak_fraction"]) > 1.0
    limits = make_controller_plant(Scenario()).effort_limits
    assert np.all(np.abs(result.log["arm_torque"]).max(axis=1) <= limits + 1e-9)
    true_force = np.linalg.norm(result.log["contact_force_true_W"][:, window], axis=0)
    assert np.median(true_force) > 150.0  # the arm really pushes
    assert event["force_recovery_s"] is not None and event["force_recovery_s"] <= 0.6


def test_link_stall_and_command_loss_trip_the_watchdog_once():
    """200 ms without the link: the base goes on at its last command (0.12 m/s) while the
    controller reads its last odometry, so the tool is off by about the base's travel
    (within 2 cm) and back within 1 cm 0.1 s after the stall; then 0.8 s without commands:
    the watchdog trips once (0.5 s in), stops the base for 0.3 s and lets it go at the next
    command, the tool within 1 cm throughout."""
    result = _case("link")
    faults = _survived(result)
    stall, loss = faults["events"]
    assert faults["watchdog_trips"] == 1
    assert faults["watchdog_tripped_s"] == pytest.approx(0.3, abs=0.02)
    assert faults["command_messages_lost"] == 160
    assert faults["messages_dropped"] == 0
    assert stall["base_speed_min_mps"] > 0.1  # the base went on
    assert stall["motion_error_true_max_m"] <= 0.02
    assert stall["motion_recovery_s"] is not None and stall["motion_recovery_s"] <= 0.1
    assert loss["base_speed_min_mps"] < 0.005  # the watchdog stopped it
    assert loss["motion_error_true_max_m"] <= MOTION_BOUND_M
    assert loss["motion_error_true_max_after_m"] <= MOTION_BOUND_M
    status = result.log["fault_status"]
    assert status.shape[0] == len(FAULT_STATUS)


def test_defaults_have_no_faults():
    assert FaultsConfig().events == []


def test_the_run_summary_prints_the_faults(tmp_path, capsys):
    """`mobile-osf run` with faults prints their totals and one line per event (the
    numbers are metrics.json's `faults`)."""
    from mobile_osf.diagrams.cli import main

    events = "faults.events=[{kind: command_loss, start_s: 1.0, duration_s: 0.8}]"
    args = ["run", "free_motion_high", "--duration", "2.5", "--quiet", "--no-figure"]
    assert main([*args, "--out", str(tmp_path), "--set", events]) == 0
    out = capsys.readouterr().out
    assert "faults: watchdog trips 1, commands lost" in out
    assert "command_loss 1-1.8 s; true motion error max" in out
