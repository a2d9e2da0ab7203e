"""``mobile-osf bench``: how fast the experiments run and what our systems cost on top of
Drake, measured as ratios within one run so that a busy machine does not change the verdict.

Per scenario, in a fresh process (so its peak RSS is its own):

- ``realtime_factor``: simulated seconds per wall second of the full diagram over a fixed
  span after a warm-up (past first contact), Meshcat off.
- ``diagram_over_plant``: wall time of the full diagram over the wall time of the same
  station alone (the arm held by the plant's own implicit PD at the diagram's state, fed
  the torque the OSF was applying, the base fed the servo's last desired state, so the same
  contact is pressed), over the same span, back to back; the median over ``repeats`` pairs.
- ``contact_force_N``: the contact force at the end of both runs, to show the contact was
  reproduced.

Per system, on a standalone context copied from the diagram at the end of the warm-up:
``tick_us`` (median, p95) of the update callback the system registered, ``floor_us`` the
Drake calls it cannot avoid (see :data:`FLOOR_CONTAINS`), and ``tick_over_floor``.
"""

import argparse
import ast
import importlib
import inspect
import json
import math
import os
import resource
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, replace
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, LeafSystem, PortDataType

from mobile_osf.diagrams.environment import machine
from mobile_osf.diagrams.experiment import Experiment, initialize_context, make_experiment
from mobile_osf.diagrams.run import batch_scenario_names, build_scenario
from mobile_osf.diagrams.station import (
    contact_summary,
    make_controller_plant,
    make_station,
    station_plant,
)


@dataclass(kw_only=True)
class BenchSettings:
    """How long and how often the benchmark measures."""

    # Simulated time run before any timing, s, > 0: past first contact in the force and
    # polishing scenarios (0.4-1.2 s), so the timed span is in contact.
    warm_s: float = 2.0
    # Simulated span timed after the warm-up, s, > 0.
    span_s: float = 3.0
    # Diagram/plant pairs timed back to back, >= 1; ratios are their median.
    repeats: int = 3
    # Timed calls per update callback and per floor, >= 1.
    ticks: int = 2000
    # True for the short CI run (its figures are not the ones to quote).
    quick: bool = False
    # `--set KEY=VALUE` overrides applied to every benched scenario, as `mobile-osf run
    # --set` applies them: a setting's cost, e.g. a contact mesh. Not to the start-up
    # figure, which is always STARTUP_SCENARIO as built (a setting valid for the benched
    # scenarios need not be for it, and what it measures, the kernels' load, is the same).
    overrides: tuple[str, ...] = ()

    def validate(self) -> "BenchSettings":
        """Raises ValueError naming the first field out of range; returns self."""
        for name in ("warm_s", "span_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"bench {name} must be > 0 s, got {value!r}")
        for name in ("repeats", "ticks"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"bench {name} must be an integer >= 1, got {value!r}")
        return self


DEFAULT_SETTINGS = BenchSettings()
QUICK_SETTINGS = BenchSettings(warm_s=1.5, span_s=0.3, repeats=1, ticks=200, quick=True)

# The plant's implicit PD on the arm in the plant-alone run: kp N m/rad, kd N m s/rad. Stiff
# enough that the fed-forward torque's mismatch with a static hold (it was a dynamic torque)
# moves a joint by well under a milliradian, so the tool stays pressed where it was.
PLANT_ALONE_ARM_PD = (2000.0, 100.0)

# Untimed calls before each timed series (first-call allocations, branch warm-up).
WARMUP_CALLS = 50

# The systems timed: class name -> subsystem name in the experiment's diagram.
SYSTEMS = {
    "OsfTorqueController": "osf_torque_controller",
    "NullSpaceVelocityController": "null_space_velocity_controller",
    "BaseVelocityServo": "base_velocity_servo",
    "BaseDrive": "base_drive",
    "ForceSensor": "force_sensor",
}
"""The controllers' systems the bench times, where the diagram has them: the ideal hardware
has the BaseVelocityServo, the paper hardware the XR4000's BaseDrive instead."""

# The system ticks reported at top level come from this scenario when it is run (the
# headline one: 9-joint OSF, base moving, in contact), else from the first scenario run.
TICK_SCENARIO = "polish_moving"

OSF_FLOOR_CALLS = (
    "CalcMassMatrix",
    "CalcJacobianSpatialVelocity",
    "CalcBiasSpatialAcceleration",
    "CalcBiasTerm",
    "CalcGravityGeneralizedForces",
    "CalcRelativeTransform",
)

FLOOR_CONTAINS = {
    "OsfTorqueController": "on the controller plant: SetPositionsAndVelocities + CalcMassMatrix "
    "+ CalcJacobianSpatialVelocity(kV, tool_tip, world) + CalcBiasSpatialAcceleration + "
    "CalcBiasTerm + CalcGravityGeneralizedForces + CalcRelativeTransform(world, tool_tip), "
    "each call timed alone after a fresh SetPositionsAndVelocities (no cache reuse); "
    "the medians summed",
    "NullSpaceVelocityController": "Eval of its 4 input ports (state, task_reference, "
    "posture_reference, osf_tick)",
    "BaseVelocityServo": "Eval of its input port (velocity_command)",
    "BaseDrive": "Eval of its 2 input ports (velocity_command, command_sequence)",
    "ForceSensor": "Eval of its 2 abstract input ports (reaction_forces, body_poses)",
}


@dataclass(frozen=True)
class Target:
    """A figure the issue sets a bound on; ``key`` "*" means every scenario."""

    figure: str
    key: str
    op: str
    limit: float

    def holds(self, value: float) -> bool:
        ops = {"<=": value <= self.limit, ">=": value >= self.limit, "<": value < self.limit}
        return ops[self.op]


TARGETS = (
    # Issue 11's targets.
    Target("tick_over_floor", "OsfTorqueController", "<=", 2.0),
    Target("diagram_over_plant", "force_stationary", "<=", 1.3),
    Target("diagram_over_plant", "force_moving", "<=", 1.3),
    Target("diagram_over_plant", "polish_stationary", "<=", 1.3),
    Target("diagram_over_plant", "polish_moving", "<=", 1.3),
    Target("diagram_over_plant", "polish_sweep", "<=", 1.3),
    Target("diagram_over_plant", "free_motion_low", "<=", 2.0),
    Target("diagram_over_plant", "free_motion_high", "<=", 2.0),
    Target("realtime_factor", "polish_moving", ">=", 2.0),
    Target("realtime_factor", "free_motion_low", ">=", 6.0),
    Target("osf_step_us", "*", "<=", 50.0),
    Target("startup_s", "cold_extra", "<=", 15.0),
    Target("startup_s", "warm", "<=", 3.0),
    Target("peak_rss_mib", "*", "<", 500.0),
)

STARTUP_SCENARIO = "free_motion_low"
_OSF_STEP_LIMIT = next(t.limit for t in TARGETS if t.figure == "osf_step_us")

# Run in a fresh interpreter: the wall time from the parent's start of the process to the
# end of the first simulated step (build, IK, diagram, compiled kernel, one step), through
# the same run.simulate every command uses.
_STARTUP_CHILD = """
import os, sys, time
from mobile_osf.diagrams.experiment import make_experiment, resolve_initial_configuration
from mobile_osf.diagrams.run import build_scenario, simulate
scenario = resolve_initial_configuration(build_scenario(sys.argv[1], duration_s=0.001))
simulate(make_experiment(scenario))
print(time.time() - float(os.environ["MOBILE_OSF_T0"]))
"""


def measure_startup(name: str = STARTUP_SCENARIO) -> dict:
    """Seconds from starting a process to its first simulated step of ``name``: ``cold``
    with an empty compilation cache (numba's, in a fresh NUMBA_CACHE_DIR: the first run
    after an install), then ``warm`` (the same cache, now filled: every later run), and
    ``cold_extra`` = cold - warm."""
    import tempfile

    times = {}
    with tempfile.TemporaryDirectory(prefix="mobile-osf-cache-") as cache:
        for label in ("cold", "warm"):
            env = {**os.environ, "NUMBA_CACHE_DIR": cache, "MOBILE_OSF_T0": repr(time.time())}
            result = subprocess.run(
                [sys.executable, "-c", _STARTUP_CHILD, name],
                capture_output=True, text=True, env=env, stdin=subprocess.DEVNULL,
            )  # fmt: skip
            if result.returncode != 0:
                tail = " | ".join(result.stderr.strip().splitlines()[-3:])
                raise BenchError(f"start-up of {name} failed (exit {result.returncode}): {tail}")
            times[label] = float(result.stdout.strip().splitlines()[-1])
    times["cold_extra"] = times["cold"] - times["warm"]
    return times


class BenchError(RuntimeError):
    """A scenario's measurement failed (its process exited with an error)."""


def update_callback(system: LeafSystem) -> Callable:
    """The bound method ``system`` registered with DeclarePeriodicDiscreteUpdateEvent, found
    in its class's source (``update=self._name``), so a renamed callback is still found."""
    source = textwrap.dedent(inspect.getsource(type(system)))
    for node in ast.walk(ast.parse(source)):
        if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)):
            continue
        if node.func.attr != "DeclarePeriodicDiscreteUpdateEvent":
            continue
        for keyword in node.keywords:
            value = keyword.value
            if keyword.arg == "update" and isinstance(value, ast.Attribute):
                return getattr(system, value.attr)
    raise BenchError(f"no periodic discrete update callback found in {type(system).__name__}")


def _time_calls(call: Callable[[], object], n: int, before: Callable[[], object] | None = None):
    """Wall time of each of ``n`` calls, µs; ``before`` runs untimed ahead of each call."""
    for _ in range(min(WARMUP_CALLS, n)):
        if before is not None:
            before()
        call()
    out = np.empty(n)
    clock = time.perf_counter_ns
    for k in range(n):
        if before is not None:
            before()
        t0 = clock()
        call()
        out[k] = clock() - t0
    return out * 1e-3


def _stats(samples_us: np.ndarray) -> dict[str, float]:
    return {"median": float(np.median(samples_us)), "p95": float(np.percentile(samples_us, 95))}


def standalone_context(system: LeafSystem, sub_context: Context) -> Context:
    """A root context of ``system`` with the time, state and parameters of its context in a
    diagram and every input port fixed to the value it evaluates to there."""
    context = system.CreateDefaultContext()
    context.SetTimeStateAndParametersFrom(sub_context)
    for i in range(system.num_input_ports()):
        port = system.get_input_port(i)
        if not port.HasValue(sub_context):
            continue
        if port.get_data_type() == PortDataType.kVectorValued:
            port.FixValue(context, port.Eval(sub_context).copy())
        else:
            port.FixValue(context, port.EvalAbstract(sub_context))
    return context


def _inputs_floor(system: LeafSystem, context: Context, n: int) -> np.ndarray:
    """Time to Eval every fixed input port once, as the callback must, µs per call."""
    ports = [
        system.get_input_port(i)
        for i in range(system.num_input_ports())
        if system.get_input_port(i).HasValue(context)
    ]

    def evaluate():
        for port in ports:
            port.Eval(context)

    return _time_calls(evaluate, n)


def _osf_floor(experiment: Experiment, x: np.ndarray, n: int) -> dict[str, float]:
    """The Drake calls of the OSF tick on its controller plant at state ``x``: each call's
    median after a fresh SetPositionsAndVelocities, the state set itself, their sum
    (``total``) and, for comparison, the tick's own sequence (one set, then all six calls
    sharing the plant's cache: ``sequence``)."""
    model = make_controller_plant(experiment.scenario)
    plant, ctx = model.plant, model.context.Clone()
    W, T, origin = plant.world_frame(), model.tool_tip, np.zeros(3)
    kV = JacobianWrtVariable.kV
    calls = {
        "CalcMassMatrix": lambda: plant.CalcMassMatrix(ctx),
        "CalcJacobianSpatialVelocity": lambda: plant.CalcJacobianSpatialVelocity(
            ctx, kV, T, origin, W, W
        ),
        "CalcBiasSpatialAcceleration": lambda: plant.CalcBiasSpatialAcceleration(
            ctx, kV, T, origin, W, W
        ),
        "CalcBiasTerm": lambda: plant.CalcBiasTerm(ctx),
        "CalcGravityGeneralizedForces": lambda: plant.CalcGravityGeneralizedForces(ctx),
        "CalcRelativeTransform": lambda: plant.CalcRelativeTransform(ctx, W, T),
    }
    assert tuple(calls) == OSF_FLOOR_CALLS

    def set_state():
        plant.SetPositionsAndVelocities(ctx, x)

    out = {"SetPositionsAndVelocities": float(np.median(_time_calls(set_state, n)))}
    for name, call in calls.items():
        out[name] = float(np.median(_time_calls(call, n, before=set_state)))
    out["total"] = float(sum(out.values()))

    def sequence():
        set_state()
        for call in calls.values():
            call()

    out["sequence"] = float(np.median(_time_calls(sequence, n)))
    return out


def measure_ticks(experiment: Experiment, root_context: Context, n: int) -> dict:
    """``tick_us``, ``floor_us`` and the OSF's floor breakdown at ``root_context``."""
    diagram = experiment.diagram
    ticks, floors = {}, {}
    osf_detail = None
    for label, subsystem in SYSTEMS.items():
        if not diagram.HasSubsystemNamed(subsystem):
            continue  # e.g. the ideal servo, which the paper hardware replaces by its drive
        system = diagram.GetSubsystemByName(subsystem)
        sub_context = system.GetMyContextFromRoot(root_context)
        context = standalone_context(system, sub_context)
        discrete_state = system.AllocateDiscreteVariables()
        callback = update_callback(system)
        ticks[label] = _stats(
            _time_calls(lambda c=callback, x=context, d=discrete_state: c(x, d), n)
        )
        if label == "OsfTorqueController":
            x = system.GetInputPort("state").Eval(context)
            osf_detail = _osf_floor(experiment, x, n)
            floors[label] = osf_detail["total"]
        else:
            floors[label] = float(np.median(_inputs_floor(system, context, n)))
    return {"tick_us": ticks, "floor_us": floors, "osf_floor_detail_us": osf_detail}


def _plant_alone_start(experiment: Experiment, root_context: Context):
    """The station alone (arm on the plant's PD) and a context at the diagram's state in
    ``root_context``, its inputs fixed to what the controllers were applying."""
    diagram = experiment.diagram
    station = make_station(experiment.scenario, arm_pd_gains=PLANT_ALONE_ARM_PD)
    context = station.CreateDefaultContext()
    # Time and [q; v] only: geometry ids differ between the two stations, so the plant's
    # sampled outputs and SceneGraph's state cannot be copied (they are recomputed at the
    # first step).
    plant = experiment.plant
    x = plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(root_context))
    context.SetTime(root_context.get_time())
    alone = station_plant(station)
    alone.SetPositionsAndVelocities(alone.GetMyMutableContextFromRoot(context), x)
    torque = diagram.GetSubsystemByName(SYSTEMS["OsfTorqueController"])
    tau = torque.GetOutputPort("arm_torque").Eval(torque.GetMyContextFromRoot(root_context))
    # What the station's base input carries, whichever system (servo or drive) feeds it.
    full_station = diagram.GetSubsystemByName("station")
    base = full_station.GetInputPort("base_desired_state").Eval(
        full_station.GetMyContextFromRoot(root_context)
    )
    n = alone.num_positions()  # the arm's joints are the last of q (the base first)
    arm_desired = np.concatenate([x[n - len(tau) : n], np.zeros(len(tau))])
    station.GetInputPort("arm_torque").FixValue(context, tau.copy())
    station.GetInputPort("base_desired_state").FixValue(context, base.copy())
    station.GetInputPort("arm_desired_state").FixValue(context, arm_desired)
    return station, context


# The Python callbacks a step runs, by the system they belong to (class, method name).
STEP_CALLBACKS = {
    "OsfTorqueController": (
        "mobile_osf.controllers.osf_torque_controller",
        "OsfTorqueController",
        "_update",
    ),
    "ForceSensor": ("mobile_osf.controllers.force_sensor", "ForceSensor", "_update"),
    "NullSpaceVelocityController": (
        "mobile_osf.controllers.null_space_velocity_controller",
        "NullSpaceVelocityController",
        "_update",
    ),
    "BaseVelocityServo": (
        "mobile_osf.controllers.base_velocity_servo",
        "BaseVelocityServo",
        "_update",
    ),
    "BaseDrive": ("mobile_osf.diagrams.base_drive", "BaseDrive", "_update"),
    "Odometry": ("mobile_osf.diagrams.odometry", "Odometry", "_update"),
    "NetworkLink (send)": ("mobile_osf.diagrams.network_link", "NetworkLink", "_on_send"),
    "NetworkLink (receive)": ("mobile_osf.diagrams.network_link", "NetworkLink", "_on_receive"),
    "TaskReferenceSource": (
        "mobile_osf.controllers.references",
        "TaskReferenceSource",
        "_calc_task_reference",
    ),
    "PostureReferenceSource": (
        "mobile_osf.controllers.references",
        "PostureReferenceSource",
        "_calc_posture_reference",
    ),
}


@contextmanager
def _timed_callbacks():
    """Within the block, the classes' step callbacks accumulate their exclusive wall time
    (time in nested callbacks, e.g. a reference evaluated from inside a controller's update,
    is charged to the nested one). Only for systems built inside the block: Drake holds the
    bound method it was given at construction. Restores the classes on exit."""
    totals = dict.fromkeys(STEP_CALLBACKS, 0.0)
    stack: list[float] = []  # time spent in nested callbacks, per open frame
    originals = []
    for label, (module_name, class_name, method) in STEP_CALLBACKS.items():
        cls = getattr(importlib.import_module(module_name), class_name)
        original = getattr(cls, method)
        originals.append((cls, method, original))

        def timed(self, *args, _f=original, _label=label):
            stack.append(0.0)
            start = time.perf_counter()
            try:
                return _f(self, *args)
            finally:
                elapsed = time.perf_counter() - start
                nested = stack.pop()
                totals[_label] += elapsed - nested
                if stack:
                    stack[-1] += elapsed

        setattr(cls, method, timed)
    try:
        yield totals
    finally:
        for cls, method, original in originals:
            setattr(cls, method, original)


def step_breakdown(name: str, settings: BenchSettings) -> dict[str, float]:
    """µs per plant step spent in each system's callbacks (exclusive) while the whole
    diagram runs the timed span, and the rest: the plant, Drake's framework and the logs.
    This is the profile that explains diagram_over_plant."""
    with _timed_callbacks() as totals:
        experiment = make_experiment(build_scenario(name, overrides=settings.overrides))
        simulator = Simulator(experiment.diagram)
        initialize_context(experiment, simulator.get_mutable_context())
        simulator.Initialize()
        simulator.AdvanceTo(settings.warm_s)
        for key in totals:
            totals[key] = 0.0
        wall = _timed_advance(simulator, settings.warm_s + settings.span_s)
    steps = settings.span_s / experiment.scenario.plant.time_step
    out = {key: 1e6 * value / steps for key, value in totals.items()}
    out["plant, framework and logs"] = 1e6 * (wall - sum(totals.values())) / steps
    out["total"] = 1e6 * wall / steps
    return out


def _timed_advance(simulator: Simulator, until_s: float) -> float:
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(until_s)
    return time.perf_counter() - start


def measure_scenario(name: str, settings: BenchSettings) -> dict:
    """Every per-scenario figure for ``name``, in this process."""
    settings.validate()
    experiment = make_experiment(build_scenario(name, overrides=settings.overrides))
    simulator = Simulator(experiment.diagram)
    initialize_context(experiment, simulator.get_mutable_context())
    simulator.Initialize()
    simulator.AdvanceTo(settings.warm_s)
    warm = simulator.get_context().Clone()
    end_s = settings.warm_s + settings.span_s

    station, station_start = _plant_alone_start(experiment, warm)
    # One short untimed plant-alone run first, so both sides of the first pair are warm.
    Simulator(station, station_start.Clone()).AdvanceTo(settings.warm_s + 0.02)

    walls_d, walls_p, ratios = [], [], []
    for _ in range(settings.repeats):
        full = Simulator(experiment.diagram, warm.Clone())
        walls_d.append(_timed_advance(full, end_s))
        alone = Simulator(station, station_start.Clone())
        walls_p.append(_timed_advance(alone, end_s))
        ratios.append(walls_d[-1] / walls_p[-1])

    plant = experiment.plant
    force_0, faces_0, contacts_0 = contact_summary(plant, plant.GetMyContextFromRoot(warm))
    force_d, faces_d, contacts_d = contact_summary(
        plant, plant.GetMyContextFromRoot(full.get_context())
    )
    station_plant_ = station_plant(station)
    force_p, faces_p, contacts_p = contact_summary(
        station_plant_, station_plant_.GetMyContextFromRoot(alone.get_context())
    )
    ticks = measure_ticks(experiment, warm, settings.ticks)
    breakdown = step_breakdown(name, settings)
    # ru_maxrss is KiB on Linux, bytes on macOS.
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    rss_mib = rss / 2**20 if sys.platform == "darwin" else rss / 2**10
    return {
        "scenario": name,
        "hardware": experiment.scenario.hardware,
        "realtime_factor": settings.span_s / float(np.median(walls_d)),
        "diagram_over_plant": float(np.median(ratios)),
        "wall_s": {"diagram": walls_d, "plant": walls_p},
        # At the end of both timed runs, and where both started (the diagram at warm_s).
        "contact_force_N": {"start": force_0, "diagram": force_d, "plant": force_p},
        "contact_faces": {"start": faces_0, "diagram": faces_d, "plant": faces_p},
        "contacts": {"start": contacts_0, "diagram": contacts_d, "plant": contacts_p},
        **ticks,
        "step_us": breakdown,
        "peak_rss_mib": rss_mib,
    }


def _run_child(name: str, settings: BenchSettings) -> dict:
    """``measure_scenario`` in a fresh interpreter: its peak RSS is this scenario's alone."""
    command = [
        sys.executable, "-m", "mobile_osf.diagrams.bench", "--one", name, "--json",
        "--warm", repr(settings.warm_s), "--span", repr(settings.span_s),
        "--repeats", str(settings.repeats), "--ticks", str(settings.ticks),
    ]  # fmt: skip
    if settings.quick:
        command.append("--quick")
    for text in settings.overrides:
        command += ["--set", text]
    result = subprocess.run(command, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    if result.returncode != 0:
        tail = " | ".join(result.stderr.strip().splitlines()[-3:])
        raise BenchError(f"{name}: measurement failed (exit {result.returncode}): {tail}")
    return json.loads(result.stdout)


def merge(records: Sequence[dict], settings: BenchSettings, startup: dict | None = None) -> dict:
    """bench.json from the per-scenario records (and the start-up times, if measured)."""
    names = [r["scenario"] for r in records]
    tick_record = next((r for r in records if r["scenario"] == TICK_SCENARIO), records[0])
    tick_us = tick_record["tick_us"]
    floor_us = tick_record["floor_us"]
    osf = tick_record["osf_floor_detail_us"]
    result = {
        "realtime_factor": {r["scenario"]: r["realtime_factor"] for r in records},
        "diagram_over_plant": {r["scenario"]: r["diagram_over_plant"] for r in records},
        "contact_force_N": {r["scenario"]: r["contact_force_N"] for r in records},
        "tick_us": tick_us,
        "floor_us": floor_us,
        "tick_over_floor": {k: tick_us[k]["median"] / floor_us[k] for k in tick_us},
        "peak_rss_mib": {r["scenario"]: r["peak_rss_mib"] for r in records},
        # The OSF's exclusive cost per 1 ms step inside the running diagram, µs.
        "osf_step_us": {r["scenario"]: r["step_us"]["OsfTorqueController"] for r in records},
        "startup_s": dict(startup or {}),
        # Where one plant step's wall time goes in the full diagram (exclusive µs).
        "step_us": {r["scenario"]: r["step_us"] for r in records},
        "floor_contains": dict(FLOOR_CONTAINS),
        # The OSF's floor call by call, and the ratio against the tick's own call sequence
        # (one state set, shared cache): the stricter floor.
        "osf_floor_detail_us": osf,
        "osf_tick_over_sequence_floor": tick_us["OsfTorqueController"]["median"] / osf["sequence"],
        "targets": [],
        "settings": {
            **asdict(settings),
            "scenarios": names,
            "tick_scenario": tick_record["scenario"],
            "plant_alone_arm_pd_gains": list(PLANT_ALONE_ARM_PD),
        },
        "machine": machine(),
        "date": datetime.now(UTC).isoformat(timespec="seconds"),
        "by_scenario": {
            r["scenario"]: {
                k: r[k]
                for k in ("hardware", "wall_s", "contact_faces", "contacts", "tick_us", "floor_us")
            }
            for r in records
        },
    }
    for target in TARGETS:
        values = result[target.figure]
        keys = list(values) if target.key == "*" else [target.key]
        for key in keys:
            if key not in values:
                continue
            value = values[key]
            result["targets"].append(
                {
                    "figure": target.figure,
                    "key": key,
                    "op": target.op,
                    "limit": target.limit,
                    "value": value,
                    "pass": bool(target.holds(value)),
                }
            )
    return result


def _verdict(result: dict, figure: str, key: str) -> str:
    for t in result["targets"]:
        if t["figure"] == figure and t["key"] == key:
            return f"{t['op']} {t['limit']:g} {'PASS' if t['pass'] else 'MISS'}"
    return "-"


def format_report(result: dict) -> str:
    """The printed table: one row per scenario, one per system, targets with PASS/MISS."""
    s = result["settings"]
    m = result["machine"]
    kind = "quick run (not the figure to quote)" if s["quick"] else "default run"
    load = m["load_average"]
    lines = [
        f"mobile-osf bench: {kind}: warm-up {s['warm_s']:g} s, span {s['span_s']:g} s "
        f"simulated, {s['repeats']} diagram/plant pair(s), {s['ticks']} calls per tick",
        f"machine: {m['platform']}; {m['cpu']}; {m['cpu_count']} CPUs "
        f"({m['cpus_usable']} usable); Python {m['python']}, drake {m['drake']}, "
        f"numpy {m['numpy']}" + (f"; load {load[0]:.2f}" if load else ""),
        f"date: {result['date']}",
        *([f"settings: --set {' --set '.join(s['overrides'])}"] if s.get("overrides") else []),
        "",
        f"{'scenario':<18} {'RTF':>6}  {'target':<12} {'diag/plant':>10}  {'target':<13} "
        f"{'contact N start > diag / plant':>30}  {'RSS MiB':>7}  {'target'}",
    ]
    for name in s["scenarios"]:
        force = result["contact_force_N"][name]
        lines.append(
            f"{name:<18} {result['realtime_factor'][name]:>6.2f}  "
            f"{_verdict(result, 'realtime_factor', name):<12} "
            f"{result['diagram_over_plant'][name]:>10.2f}  "
            f"{_verdict(result, 'diagram_over_plant', name):<13} "
            f"{force['start']:>10.2f} > {force['diagram']:>6.2f} / {force['plant']:<8.2f}  "
            f"{result['peak_rss_mib'][name]:>7.0f}  {_verdict(result, 'peak_rss_mib', name)}"
        )
    lines += [
        "",
        f"system ticks at {s['tick_scenario']}, t = {s['warm_s']:g} s (standalone context, "
        "update callback only)",
        f"{'system':<28} {'median us':>9} {'p95 us':>8} {'floor us':>9} {'tick/floor':>10}  target",
    ]
    for name, tick in result["tick_us"].items():
        lines.append(
            f"{name:<28} {tick['median']:>9.1f} {tick['p95']:>8.1f} "
            f"{result['floor_us'][name]:>9.1f} {result['tick_over_floor'][name]:>10.2f}  "
            f"{_verdict(result, 'tick_over_floor', name)}"
        )
    osf = result["osf_floor_detail_us"]
    calls = ", ".join(f"{k} {osf[k]:.1f}" for k in ("SetPositionsAndVelocities", *OSF_FLOOR_CALLS))
    lines += [
        "",
        "floors:",
        *(f"  {name}: {text}" for name, text in result["floor_contains"].items()),
        f"  OSF floor by call, us: {calls}; as the tick calls them (one set, shared cache): "
        f"{osf['sequence']:.1f} us, tick/that = {result['osf_tick_over_sequence_floor']:.2f}",
        "plant alone: the same station, arm on the plant's implicit PD "
        f"(kp, kd = {s['plant_alone_arm_pd_gains'][0]:g}, {s['plant_alone_arm_pd_gains'][1]:g}) "
        "at the diagram's state, fed the OSF torque and the servo's desired state at "
        f"t = {s['warm_s']:g} s",
    ]
    columns = list(next(iter(result["step_us"].values())))
    short = {
        "OsfTorqueController": "osf",
        "ForceSensor": "sensor",
        "NullSpaceVelocityController": "velocity",
        "BaseVelocityServo": "servo",
        "TaskReferenceSource": "task ref",
        "PostureReferenceSource": "posture",
        "plant, framework and logs": "plant+rest",
        "total": "total",
    }
    lines += [
        "",
        "where a 1 ms step goes in the full diagram (us per step, exclusive; callbacks timed "
        "while the diagram runs):",
        f"{'scenario':<18} " + " ".join(f"{short.get(c, c):>10}" for c in columns),
    ]
    for name in s["scenarios"]:
        row = result["step_us"][name]
        lines.append(f"{name:<18} " + " ".join(f"{row[c]:>10.0f}" for c in columns))
    startup = result.get("startup_s") or {}
    if startup:
        lines.append(
            f"start-up of {STARTUP_SCENARIO} to its first simulated step: cold cache "
            f"{startup['cold']:.1f} s (+{startup['cold_extra']:.1f} s over warm; target "
            f"{_verdict(result, 'startup_s', 'cold_extra')}), warm {startup['warm']:.1f} s "
            f"(target {_verdict(result, 'startup_s', 'warm')})"
        )
    osf = result.get("osf_step_us") or {}
    if osf:
        lines.append(
            "OSF per step inside the diagram: "
            + ", ".join(
                f"{k} {v:.0f} us {'PASS' if v <= _OSF_STEP_LIMIT else 'MISS'}"
                for k, v in osf.items()
            )
            + f" (target <= {_OSF_STEP_LIMIT:g})"
        )
    passed = sum(t["pass"] for t in result["targets"])
    lines.append(f"targets: {passed}/{len(result['targets'])} met (reported, not enforced)")
    return "\n".join(lines)


def run_bench(
    *,
    names: Sequence[str] = (),
    settings: BenchSettings = DEFAULT_SETTINGS,
    out_dir: str | Path | None = "out",
    progress: bool = True,
) -> dict:
    """Measures ``names`` (all scenarios if empty), one fresh process each, one after the
    other; writes ``out_dir/bench.json`` (unless None) and returns its content."""
    settings.validate()
    names = list(dict.fromkeys(names)) or batch_scenario_names()
    for name in names:
        # An unknown name or a bad --set fails here, before anything runs.
        build_scenario(name, overrides=settings.overrides)
    records = []
    for i, name in enumerate(names, 1):
        start = time.perf_counter()
        if progress:
            print(f"bench: [{i}/{len(names)}] {name} ...", file=sys.stderr, flush=True)
        records.append(_run_child(name, settings))
        if progress:
            print(
                f"bench: [{i}/{len(names)}] {name} done in {time.perf_counter() - start:.1f} s",
                file=sys.stderr,
                flush=True,
            )
    if progress:
        print("bench: start-up (cold cache, then warm) ...", file=sys.stderr, flush=True)
    startup = measure_startup()
    result = merge(records, settings, startup=startup)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "bench.json").write_text(json.dumps(result, indent=2) + "\n")
    return result


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m mobile_osf.diagrams.bench``: the whole bench, or ``--one NAME`` in this process
    (what :func:`run_bench` runs in each child)."""
    parser = argparse.ArgumentParser(
        prog="python -m mobile_osf.diagrams.bench", description=__doc__
    )
    parser.add_argument("--one", metavar="NAME", help="measure one scenario in this process")
    parser.add_argument("--json", action="store_true", help="print JSON, not the table")
    parser.add_argument("--quick", action="store_true", help="the short CI settings")
    parser.add_argument("--out", default=None, metavar="DIR", help="write DIR/bench.json")
    parser.add_argument("--warm", type=float, default=None, metavar="S")
    parser.add_argument("--span", type=float, default=None, metavar="S")
    parser.add_argument("--repeats", type=int, default=None, metavar="N")
    parser.add_argument("--ticks", type=int, default=None, metavar="N")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args(argv)
    settings = QUICK_SETTINGS if args.quick else DEFAULT_SETTINGS
    overrides = {
        k: v
        for k, v in (
            ("warm_s", args.warm),
            ("span_s", args.span),
            ("repeats", args.repeats),
            ("ticks", args.ticks),
        )
        if v is not None
    }
    settings = replace(settings, **overrides, overrides=tuple(args.set)).validate()
    if args.one is not None:
        record = measure_scenario(args.one, settings)
        result = record if args.json else merge([record], settings)
    else:
        result = run_bench(settings=settings, out_dir=args.out)
    print(json.dumps(result, indent=2) if args.json else format_report(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
