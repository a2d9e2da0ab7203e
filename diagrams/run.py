"""``run``: one experiment end to end, its logs, metrics, figure, graph and replay."""

import dataclasses
import json
import math
import os
import re
import shutil
import sys
import tempfile
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, EventStatus

from mobile_osf.controllers.base_velocity_servo import base_axes
from mobile_osf.controllers.checks import check_value, range_of
from mobile_osf.controllers.layouts import TaskReference
from mobile_osf.diagrams.environment import versions
from mobile_osf.diagrams.experiment import (
    Experiment,
    in_task_frame,
    initialize_context,
    kernels_cold,
    make_experiment,
    pose_errors,
    reference_used,
    task_frame_rotations,
    tool_poses,
    warm_up,
)
from mobile_osf.diagrams.faults import fault_metrics
from mobile_osf.diagrams.graph import write_graph
from mobile_osf.diagrams.polishing_dose import CoverageMap, read_coverage_map, show_coverage_map
from mobile_osf.diagrams.scenario import (
    HINTED_SCENES,
    Layer,
    Scenario,
    ScenarioError,
    load_layers,
    scenario_path,
    scenario_robot,
)
from mobile_osf.diagrams.station import contact_meshes
from mobile_osf.diagrams.step_response import (
    mean_step_settle_s,
    setpoint_switches,
    step_response_metrics,
)
from mobile_osf.diagrams.yaml_input import reject_tags

SCENARIOS_FILE = Path(__file__).resolve().parent / "scenarios.yaml"


def scenario_names() -> list[str]:
    """Names of the built-in scenarios, in file order."""
    return list(yaml_load(filename=str(SCENARIOS_FILE)).keys())


LONG_SCENARIOS = ("polish_canopy",)
"""Built-in scenarios too long for ``reproduce`` and ``bench`` by default (each has its own
make target; name them with ``--only`` to include them)."""


def batch_scenario_names() -> list[str]:
    """The built-in scenarios ``reproduce`` and ``bench`` run by default: all but
    :data:`LONG_SCENARIOS`."""
    return [n for n in scenario_names() if n not in LONG_SCENARIOS]


# A number in exponent notation that YAML 1.1 reads as text (1e9, 1.0e-3, 2E5: it needs a
# dot and a signed exponent); --set rewrites it as a float YAML reads.
_EXPONENT = re.compile(r"(?<![\w.'\"])([-+]?(?:\d+\.?\d*|\.\d+)[eE][-+]?\d+)(?![\w.'\"])")


def _yaml_float(value: float) -> str:
    """``value`` as YAML 1.1 reads a float: repr, with a dot before any exponent."""
    text = repr(value)
    mantissa, e, exponent = text.partition("e")
    if e and "." not in mantissa:
        text = f"{mantissa}.0e{exponent}"
    return text


def parse_override(text: str) -> str:
    """Turns ``a.b.c=value`` into the YAML mapping ``{a: {b: {c: value}}}``; numbers in
    exponent notation (``1e-3``) are read as numbers."""
    if "=" not in text:
        raise ScenarioError(f"--set expects key=value, got {text!r}")
    key, value = text.split("=", 1)
    parts = key.strip().split(".")
    if not all(parts):
        raise ScenarioError(f"--set key must be a dotted field name, got {key!r}")
    try:
        reject_tags(value, f"--set {text!r}")
    except ValueError as e:
        raise ScenarioError(str(e)) from None
    yaml = _EXPONENT.sub(lambda m: _yaml_float(float(m.group(1))), value.strip())
    for part in reversed(parts):
        yaml = f"{{{part}: {yaml}}}"
    return yaml


def override_keys(texts: Iterable[str]) -> set[str]:
    """The dotted field names that ``--set`` texts (``key=value``) set."""
    return {text.split("=", 1)[0].strip() for text in texts}


DEFAULT_HARDWARE = "paper"
"""The hardware profile of a built-in scenario unless a layer names another."""


def build_scenario(
    name: str,
    *,
    scenario_file: str | None = None,
    overrides: list[str] = (),
    duration_s: float | None = None,
) -> Scenario:
    """The named built-in scenario, then the user's YAML file, then ``--set`` overrides, all
    over the hardware profile's defaults (``paper`` unless a layer sets ``hardware``)."""
    names = scenario_names()
    if name not in names:
        raise ScenarioError(f"unknown scenario {name!r} (one of: {', '.join(names)})")
    layers = [Layer(filename=str(SCENARIOS_FILE), child_name=name)]
    if scenario_file is not None:
        path = Path(scenario_file)
        if path.is_dir():
            raise ScenarioError(
                f"--scenario-file {scenario_file!r} is a directory, not a YAML file"
            )
        if not path.exists():
            raise ScenarioError(f"--scenario-file {scenario_file!r} does not exist")
        layers.append(Layer(filename=scenario_file))
    layers += [Layer(data=parse_override(text)) for text in overrides]
    scenario = load_layers(layers, hardware=DEFAULT_HARDWARE)
    if duration_s is not None:
        # The range declared for duration_s (a day at most), so --duration 1e308 is refused.
        message = check_value("--duration", duration_s, float, range_of(Scenario, "duration_s"))
        if message is not None:
            raise ScenarioError(message)
        scenario.duration_s = float(duration_s)
    scenario.name = name
    return scenario


def setting_warnings(scenario: Scenario) -> list[str]:
    """Settings that are valid but do nothing in this scenario (a layer may set them for
    another, so they are not errors): one line each, for stderr."""
    warnings = []
    if scenario.move_base and scenario.still_base_law != "arm":
        warnings.append(
            f"still_base_law={scenario.still_base_law} has no effect with move_base true (a "
            "moving base always runs the 9-joint law); it applies only with move_base false"
        )
    if scenario.posture.k_anchor != 0.0 and scenario.posture.mode != "facing":
        warnings.append(
            f"posture.k_anchor={scenario.posture.k_anchor:g} has no effect in posture mode "
            f"{scenario.posture.mode!r}; it applies only in facing mode"
        )
    hint = scenario.contact_mesh.scene_resolution_hint_m
    if hint != 0 and scenario.scene not in HINTED_SCENES:
        warnings.append(
            f"contact_mesh.scene_resolution_hint_m={hint:g} has no effect in scene "
            f"{scenario.scene!r} (no geometry of it is meshed from a resolution hint); it "
            f"applies to the scene {' or '.join(map(repr, HINTED_SCENES))}"
        )
    if scenario.coverage.enabled and scenario.coverage.period_s < scenario.plant.time_step:
        warnings.append(
            f"coverage.period_s={scenario.coverage.period_s:g} is shorter than the plant's "
            f"step ({scenario.plant.time_step:g} s): the map reads each contact result "
            "more than once, at more cost and no more detail"
        )
    return warnings


def has_force_task(task) -> bool:
    """Whether the task pushes (a non-zero force setpoint): its metrics start at contact."""
    return task.force_high_N != 0.0 or task.force_low_N != 0.0


def run_warnings(scenario: Scenario, metrics: dict, label: str | None = None) -> list[str]:
    """What a finished run (its scenario, metrics.json and ``label``, default its name)
    should say on stderr although its status is ok: a force task whose pad never touched
    the surface, by the controller's flag or in truth (the plant's contact force below
    0.1 N for most of the force window: the flag read something else as contact), the
    edge rule cutting the force setpoint, and commands past a joint's effort limit."""
    if metrics.get("status") != "ok":
        return []
    name = label or scenario.name
    warnings = []
    first = metrics.get("first_contact_s")
    if has_force_task(scenario.task) and first is None:
        warnings.append(
            f"{name}: the pad never touched the surface in {scenario.duration_s:g} s "
            "(first_contact_s is null): the force task never started and its force metrics "
            "are empty"
        )
    elif has_force_task(scenario.task):
        window = scenario.duration_s - first - scenario.metrics.settle_s
        lost = metrics.get("contact_lost_true_s")
        if window > 0 and lost is not None and lost > 0.5 * window:
            warnings.append(
                f"{name}: the controller read contact from {first:g} s but the plant's "
                f"contact force was below 0.1 N for {lost:g} s of the {window:g} s force "
                "window (contact_lost_true_s): its force metrics measure no contact"
            )
    cut = metrics.get("edge_rule_fraction_of_ticks")
    if cut:
        warnings.append(
            f"{name}: the edge rule cut the force setpoint on {100 * cut:.1f} % of ticks "
            "(edge_rule_fraction_of_ticks; the force error then is by design): the centre of "
            f"pressure neared the pad's rim (gains.pad_radius_m {scenario.gains.pad_radius_m:g} "
            "m); with no edge under the pad, pad_radius_m may be smaller than the tool's pad"
        )
    peaks = metrics.get("torque_peak_fraction") or []
    if peaks and max(peaks) > 1.0:
        joint = int(np.argmax(peaks)) + 1
        warnings.append(
            f"{name}: the commanded torque reached {max(peaks):.2f}x joint {joint}'s effort "
            "limit (torque_peak_fraction; applied torques are clipped at the limit)"
        )
    return warnings


class _Progress:
    """A one-line progress bar on stderr, updated a few times per simulated second."""

    def __init__(self, name: str, duration_s: float, enabled: bool):
        self._name, self._duration, self._enabled = name, duration_s, enabled
        self._tty = sys.stderr.isatty()
        # Redraw 50 times on a terminal; 10 lines into a log file.
        self._step = duration_s / (50 if self._tty else 10)
        self._next = 0.0
        self._finished = False
        self._start = time.perf_counter()

    def __call__(self, t: float) -> None:
        if not self._enabled or t < self._next:
            return
        self._next = t + self._step
        fraction = min(t / self._duration, 1.0)
        self._finished = t >= self._duration
        bar = "#" * int(30 * fraction)
        wall = time.perf_counter() - self._start
        line = f"{self._name}: [{bar:<30}] {t:6.2f}/{self._duration:.2f} s sim, {wall:6.1f} s wall"
        sys.stderr.write(f"\r{line}" if self._tty else f"{line}\n")
        sys.stderr.flush()

    def close(self) -> None:
        if self._enabled:
            # Draw the final 100 % once (the last periodic line may already have been it).
            if not self._finished:
                self._next = 0.0
                self(self._duration)
            if self._tty:
                sys.stderr.write("\n")


@dataclass
class RunResult:
    """What a run produced."""

    scenario: Scenario
    metrics: dict
    log: dict[str, np.ndarray]
    out_dir: Path | None


def simulate(
    experiment: Experiment, *, progress: bool = False, meshcat: Meshcat | None = None
) -> tuple[dict[str, np.ndarray], float, str]:
    """Runs the experiment's diagram to its duration. Returns (log arrays, wall time, status)
    where status is "ok" or why the run stopped early (a non-finite state)."""
    logs, wall, status, _ = _simulate(experiment, progress=progress, meshcat=meshcat)
    return logs, wall, status


def _simulate(
    experiment: Experiment, *, progress: bool = False, meshcat: Meshcat | None = None
) -> tuple[dict[str, np.ndarray], float, str, Context]:
    """:func:`simulate`, and the final root context (the state the logs do not keep: the
    polished-area map)."""
    scenario = experiment.scenario
    simulator = Simulator(experiment.diagram)
    context = simulator.get_mutable_context()
    initialize_context(experiment, context)
    # The compiled controller ticks load (or compile, once after an install) here, before
    # the wall clock of the run starts: their time is not the simulation's.
    if kernels_cold(experiment):
        print(
            "mobile-osf: compiling the controllers' kernels (once per install or checkout, "
            "10-20 s; cached for later runs)",
            file=sys.stderr,
            flush=True,
        )
    warm_up(experiment, context)
    bar = _Progress(scenario.name, scenario.duration_s, progress)
    plant = experiment.plant
    plant_context = plant.GetMyContextFromRoot(context)
    stopped = []

    def monitor(root_context):
        bar(root_context.get_time())
        x = plant.GetPositionsAndVelocities(plant_context)
        if not np.all(np.isfinite(x)):
            stopped.append(f"non-finite plant state at t = {root_context.get_time():.3f} s")
            return EventStatus.ReachedTermination(experiment.diagram, stopped[-1])
        return EventStatus.Succeeded()

    simulator.set_monitor(monitor)
    simulator.Initialize()
    if meshcat is not None:
        meshcat.StartRecording(frames_per_second=32.0, set_visualizations_while_recording=True)
    start = time.perf_counter()
    simulator.AdvanceTo(scenario.duration_s)
    wall = time.perf_counter() - start
    bar.close()
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
    log = experiment.log.FindLog(context)
    data = log.data()
    logs = {name: data[rows].copy() for name, rows in experiment.log_rows.items()}
    logs["t"] = log.sample_times().copy()
    return logs, wall, (stopped[0] if stopped else "ok"), context


def _masked_stats(values: np.ndarray, keep: np.ndarray) -> tuple[float | None, float | None]:
    if values.size == 0 or not keep.any():
        return None, None
    v = np.abs(values[..., keep])
    return float(v.max()), float(np.sqrt(np.mean(v**2)))


TRUE_CONTACT_N = 0.1
"""The exact normal force below which the pad is off the surface (a physical threshold for
ground truth, independent of the controller's contact_off_N)."""


def released_times(
    t: np.ndarray,
    true_normal_N: np.ndarray,
    first_contact_s: float,
    t0: float,
    exclude: np.ndarray | None = None,
) -> tuple[float, float]:
    """(contact_lost_true_s, landing_bounce_s): the time the pad is off the surface for
    real, its exact normal force below TRUE_CONTACT_N whatever the controller's (filtered,
    hysteretic) flag says, from t0 (first contact + settle_s, the force windows' start) to
    the end; and the same between first contact and t0 (the landing's bounce). Each sample
    counts the time since the one before; samples where ``exclude`` is True (planned
    lift-offs) do not count."""
    dt = np.diff(t, prepend=t[0])
    released = np.abs(true_normal_N) < TRUE_CONTACT_N
    if exclude is not None:
        released &= ~exclude
    window = t >= t0
    after_contact = t >= first_contact_s
    return float(np.sum(dt[window & released])), float(
        np.sum(dt[after_contact & ~window & released])
    )


def planned_liftoff_windows(
    scenario: Scenario, t: np.ndarray, in_contact: np.ndarray
) -> tuple[list[tuple[float, float]], np.ndarray]:
    """The planned lift-offs of ``scenario.path`` that started in the run: each from its
    lift's start to the first contact after its transfer (the run's end if none) plus
    ``metrics.settle_s``; and the mask of the samples inside any of them (all False
    without a path)."""
    mask = np.zeros(t.shape, bool)
    planned = scenario_path(scenario)
    if planned is None or not t.size:
        return [], mask
    out = []
    for start, end in planned[0].windows(("lift", "transfer")):
        if start > t[-1]:
            break
        after = np.flatnonzero((t >= end) & in_contact)
        landed = float(t[after[0]]) if after.size else float(t[-1])
        stop = landed + scenario.metrics.settle_s
        out.append((float(start), stop))
        mask |= (t >= start) & (t < stop)
    return out, mask


def compute_metrics(
    experiment: Experiment,
    logs: dict[str, np.ndarray],
    wall_s: float,
    status: str,
    *,
    coverage: CoverageMap | None = None,
) -> dict:
    """metrics.json for one run (SI units; windows as stated in the keys' docs, README);
    ``coverage``, the run's polished-area map if it has one, gives coverage_fraction and
    dose_cv (null without)."""
    scenario = experiment.scenario
    t = logs["t"]
    diag = logs["osf_diagnostics"]
    controller = experiment.diagram.GetSubsystemByName("osf_torque_controller")
    ix = {name: i for i, name in enumerate(controller.diagnostic_names)}
    robot = scenario_robot(scenario)
    n = len(robot.joints)
    ref = logs["task_reference"]
    s = TaskReference.slices()
    task = scenario.task
    settle = scenario.metrics.settle_s
    has_force = has_force_task(task)
    in_contact = diag[ix["in_contact"]] > 0.5
    touched = np.flatnonzero(in_contact) if has_force else np.array([0])
    first_contact_s = float(t[touched[0]]) if has_force and touched.size else None
    liftoffs, planned_off = planned_liftoff_windows(scenario, t, in_contact)

    # Motion metrics: after settle_s (counted from first contact when there is a force task).
    # The errors the robot measures (the controller's own, from what it reads: encoders and
    # odometry, what the paper could plot) and the ground truth beside them: the plant's
    # exact state against the reference the controller used for that sample (the log of the
    # torque tick at sample k holds the state of sample k and the reference of sample k-1).
    t0 = settle + (first_contact_s if has_force and first_contact_s is not None else 0.0)
    window = t >= t0
    mask_W = ref[s["position_mask_W"]][:, 0] > 0.5
    mask = np.asarray(task.motion_mask_F, float)
    poses = tool_poses(experiment.plant, logs["state"][:n])
    measured_poses = tool_poses(experiment.plant, logs["measured_state"][:n])
    e_measured = np.concatenate([diag[ix["erx"] : ix["erz"] + 1], diag[ix["ex"] : ix["ez"] + 1]])
    e_true = pose_errors(poses, reference_used(ref))

    def motion_stats(e: np.ndarray, task_poses) -> dict:
        pos_max, pos_rms = [], []
        for axis in range(3):
            m, r = _masked_stats(e[3 + axis], window) if mask_W[axis] else (None, None)
            pos_max.append(m)
            pos_rms.append(r)
        # Errors projected on the motion-controlled axes of the task frame:
        # |Omega e| = |mask * (R_WF^T e)| for the orthonormal R_WF of each sample.
        R = task_frame_rotations(task.task_frame_is_tool, task_poses)
        e_F = in_task_frame(R, e)
        rot_norm = np.linalg.norm(mask[:3, None] * e_F[:3], axis=0)
        motion_norm = np.linalg.norm(mask[3:, None] * e_F[3:], axis=0)
        rot_max, rot_rms = _masked_stats(rot_norm, window)
        return {
            "position_max": pos_max,
            "position_rms": pos_rms,
            "motion_max": _masked_stats(motion_norm, window)[0],
            "rot_max": rot_max,
            "rot_rms": rot_rms,
            "motion_norm": motion_norm,
        }

    seen = motion_stats(e_measured, measured_poses)
    true = motion_stats(e_true, poses)
    R_WF = task_frame_rotations(task.task_frame_is_tool, poses)

    # Force metrics: in steady contact, switch_settle_s after each setpoint switch excluded.
    force = dict.fromkeys(
        (
            "force_error_max_N", "force_error_rms_N", "force_error_p95_N",
            "force_error_max_all_N", "force_error_true_max_N", "force_error_true_rms_N",
            "force_error_true_p95_N", "force_step_overshoot_fraction",
            "force_step_overshoot_true_fraction", "force_settle_s", "force_settle_true_s",
            "force_settle_mean_s", "force_settle_mean_true_s",
        )
    )  # fmt: skip
    moment_max = None
    true_error = None
    contact_lost_s = None
    contact_lost_true_s = None
    landing_bounce_s = None
    if has_force and first_contact_s is not None:
        wrench_W = logs["wrench_tool_tip"]
        axis = task.wrench_axis_F
        wrench_F = in_task_frame(R_WF, wrench_W)
        measured = wrench_F[axis]
        moments_F = wrench_F[:2]
        desired = ref[s["wrench_d_F"]][axis]
        error = measured - desired
        switches = setpoint_switches(desired)
        steady = window & in_contact & ~planned_off
        for k in switches:
            steady &= ~((t >= t[k]) & (t < t[k] + scenario.metrics.switch_settle_s))
        after_contact = t >= first_contact_s
        if steady.any():
            e = np.abs(error[steady])
            force["force_error_max_N"] = float(e.max())
            force["force_error_rms_N"] = float(np.sqrt(np.mean(e**2)))
            force["force_error_p95_N"] = float(np.percentile(e, 95))
        force["force_error_max_all_N"] = float(np.abs(error[after_contact]).max())
        if (mask[:2] < 0.5).any() and steady.any():
            moment_max = [float(np.abs(moments_F[i, steady]).max()) for i in range(2)]
        dt = np.diff(t, prepend=t[0])
        contact_lost_s = float(np.sum(dt[after_contact & ~in_contact & ~planned_off]))
        # Step responses: every switch from settle_s after first contact, no window cut.
        step = dict(
            t=t, desired=desired, switches=switches, t_start=t0,
            half_period_s=task.force_switch_period_s,
            overshoot_window_s=scenario.metrics.switch_settle_s,
        )  # fmt: skip
        overshoot, settle_s = step_response_metrics(force=measured, **step)
        force["force_step_overshoot_fraction"] = overshoot
        force["force_settle_s"] = settle_s
        mean_step = {k: v for k, v in step.items() if k != "overshoot_window_s"}
        force["force_settle_mean_s"] = mean_step_settle_s(force=measured, **mean_step)
        if axis >= 3:
            # Ground truth: the plant's exact contact force on the task's force axis, over
            # the same windows (the sensor's filter and counts hide a ripple above ~25 Hz).
            true_force_F = np.einsum("nji,jn->in", R_WF, logs["contact_force_true_W"])
            true_error = true_force_F[axis - 3] - desired
            if steady.any():
                e = np.abs(true_error[steady])
                force["force_error_true_max_N"] = float(e.max())
                force["force_error_true_rms_N"] = float(np.sqrt(np.mean(e**2)))
                force["force_error_true_p95_N"] = float(np.percentile(e, 95))
            contact_lost_true_s, landing_bounce_s = released_times(
                t, true_force_F[axis - 3], first_contact_s, t0, planned_off
            )
            overshoot, settle_s = step_response_metrics(force=true_force_F[axis - 3], **step)
            force["force_step_overshoot_true_fraction"] = overshoot
            force["force_settle_true_s"] = settle_s
            force["force_settle_mean_true_s"] = mean_step_settle_s(
                force=true_force_F[axis - 3], **mean_step
            )

    limits = np.array(
        [experiment.plant.GetJointActuatorByName(j).effort_limit() for j in robot.torque_joints]
    )
    # What the controller asked for, before the clip at the effort limits: the applied torque
    # is clipped by construction, so only the command can show a limit being exceeded.
    arm = [experiment.plant.GetJointByName(j).velocity_start() for j in robot.torque_joints]
    torque_peak = np.abs(logs["full_torque"][arm]).max(axis=1) / limits
    # How fast the applied torque changes, per joint: the largest step between two samples
    # (one torque tick) divided by the tick in ms, from the first tick on (the jump from
    # the held start torque to the first command included).
    tick_ms = 1e3 * scenario.gains.period_s
    arm_torque = logs["arm_torque"]
    torque_rate = (
        np.abs(np.diff(arm_torque, axis=1)).max(axis=1) / tick_ms
        if arm_torque.shape[1] > 1
        else np.zeros(arm_torque.shape[0])
    )
    # The base's translational speed: of its x and y joints (a rail's x alone).
    translational = [n + i for i in base_axes(robot.velocity_joints)[0]]
    base_speed = np.linalg.norm(logs["state"][translational], axis=0)
    # How far along world x and y the pad travelled while in contact: the surface covered.
    contact_extent = None
    if has_force and in_contact.any():
        p_contact = np.array([X.translation()[:2] for X in poses])[in_contact]
        contact_extent = [float(v) for v in p_contact.max(axis=0) - p_contact.min(axis=0)]
    faults = fault_metrics(
        scenario.faults,
        t,
        force_error_N=true_error,
        motion_error_m=true["motion_norm"] if mask[3:].any() else None,
        base_speed_mps=base_speed,
        status=logs["fault_status"],
    )
    covered = coverage.metrics() if coverage is not None else {}
    settings = yaml_load(data=yaml_dump_typed(scenario))
    return {
        "scenario": scenario.name,
        "status": status,
        "duration_s": float(t[-1]) if t.size else 0.0,
        "settle_s": settle,
        "switch_settle_s": scenario.metrics.switch_settle_s if has_force else None,
        "first_contact_s": first_contact_s,
        "position_error_max_m": seen["position_max"],
        "position_error_rms_m": seen["position_rms"],
        "motion_error_max_m": seen["motion_max"],
        "orientation_error_max_rad": seen["rot_max"],
        "orientation_error_rms_rad": seen["rot_rms"],
        "position_error_true_max_m": true["position_max"],
        "position_error_true_rms_m": true["position_rms"],
        "motion_error_true_max_m": true["motion_max"],
        "orientation_error_true_max_rad": true["rot_max"],
        **force,
        "moment_error_max_Nm": moment_max,
        "torque_peak_fraction": [float(v) for v in torque_peak],
        "torque_rate_peak_Nm_per_ms": [float(v) for v in torque_rate],
        "torque_saturated_fraction_of_ticks": float(
            np.mean(diag[ix["sat1"] : ix[f"sat{len(robot.torque_joints)}"] + 1].max(axis=0) > 0.5)
        ),
        "singularity_floor_fraction_of_ticks": float(np.mean(diag[ix["floored"]] > 0.5)),
        # The edge rule cutting the force setpoint, and the search after a lost contact held
        # at its bound (OsfGains.pad_radius_m, search_depth_m).
        "edge_rule_fraction_of_ticks": float(np.mean(diag[ix["edge_scale"]][1:] < 1.0)),
        "search_bounded_fraction_of_ticks": float(np.mean(diag[ix["search_bounded"]] > 0.5)),
        # The joint-limit potential pushing an arm joint back (OsfGains.joint_limit_*).
        "joint_limit_fraction_of_ticks": float(np.mean(diag[ix["joint_limit_Nm"]] > 0.0)),
        "base_speed_max_mps": float(base_speed.max()),
        "contact_extent_m": contact_extent,
        "coverage_fraction": covered.get("coverage_fraction"),
        "dose_cv": covered.get("dose_cv"),
        "contact_lost_s": contact_lost_s,
        "contact_lost_true_s": contact_lost_true_s,
        "planned_liftoffs": len(liftoffs) if scenario.path.enabled else None,
        "planned_liftoff_windows_s": [list(w) for w in liftoffs] if scenario.path.enabled else None,
        "landing_bounce_s": landing_bounce_s,
        "registrations": registration_metrics(experiment, t, logs),
        "faults": faults,
        "realtime_factor": float(scenario.duration_s / wall_s) if wall_s > 0 else None,
        "wall_s": wall_s,
        "settings": settings,
        # The hydroelastic meshes as built (contact_mesh's hints snap to Drake's levels).
        "contact_meshes": contact_meshes(experiment.diagram.GetSubsystemByName("station")),
        # The robot as loaded (a robot YAML's files resolved), so that a result names what
        # ran even when the YAML it came from changes or moves.
        "robot_description": json.loads(json.dumps(dataclasses.asdict(robot))),
        "environment": versions(),
    }


def registration_metrics(experiment: Experiment, t: np.ndarray, logs: dict) -> list[dict]:
    """Per re-registration of the base (odometry.registration_times_s, and the path's after
    its side change) that started in the run: its time and the error of the base estimate
    the controllers read (odometry over the link) against the true base pose, just before
    it and once its blend is over (m in x-y, rad in heading); [] with none."""
    diagram = experiment.diagram
    if not diagram.HasSubsystemNamed("odometry"):
        return []
    odometry = diagram.GetSubsystemByName("odometry")
    blend = odometry.registration_blend_s
    out = []
    measured, true = logs["measured_state"][:3], logs["state"][:3]

    def error(k):
        e = measured[:, k] - true[:, k]
        return float(math.hypot(e[0], e[1])), float(abs(e[2]))

    for time_s in odometry.registration_times:
        if not t.size or time_s > t[-1]:
            continue
        before = error(max(0, int(np.searchsorted(t, time_s)) - 1))
        done = time_s + blend
        after = error(int(np.searchsorted(t, done))) if done <= t[-1] else (None, None)
        out.append(
            {
                "time_s": float(time_s),
                "error_before_m": before[0],
                "heading_error_before_rad": before[1],
                "error_after_m": after[0],
                "heading_error_after_rad": after[1],
            }
        )
    return out


def _finite_or_none(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, list):
        return [_finite_or_none(v) for v in value]
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    return value


def run(
    *,
    scenario: Scenario,
    meshcat: Meshcat | None = None,
    out_dir: str | Path | None,
    replay: bool = False,
    progress: bool = False,
    figure: bool = True,
) -> RunResult:
    """Builds and simulates ``scenario``; writes ``out_dir/<name>/`` (metrics.json, log.npz,
    figure.png, diagram.dot/.svg, replay.html with ``replay``, coverage.npz and
    coverage.png with ``coverage.enabled``) all at once at the end, so a
    failed run leaves nothing half-written; a run that stopped early (non-finite state)
    goes to ``out_dir/<name>.failed/`` instead. ``out_dir=None`` writes nothing."""
    if replay and meshcat is None:
        meshcat = Meshcat(MeshcatParams(host="localhost", port=0))
    experiment = make_experiment(scenario, meshcat)
    logs, wall, status, context = _simulate(experiment, progress=progress, meshcat=meshcat)
    coverage = None
    if experiment.scenario.coverage.enabled:
        coverage = read_coverage_map(experiment.diagram, context, experiment.scenario.coverage)
        if meshcat is not None:
            show_coverage_map(meshcat, coverage)
    metrics = _finite_or_none(compute_metrics(experiment, logs, wall, status, coverage=coverage))
    target = None
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        # A run that stopped early is kept for inspection but never replaces good results.
        target = out_dir / (scenario.name if status == "ok" else f"{scenario.name}.failed")
        staging = Path(tempfile.mkdtemp(prefix=f".{scenario.name}-", dir=out_dir))
        # mkdtemp makes the folder private (0700); the results are ordinary files.
        umask = os.umask(0)
        os.umask(umask)
        staging.chmod(0o777 & ~umask)
        try:
            (staging / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
            np.savez_compressed(staging / "log.npz", **logs)
            write_graph(experiment.diagram, staging / "diagram")
            if coverage is not None:
                coverage.save(staging / "coverage.npz")
            if figure:
                from mobile_osf.diagrams.figures import plot_coverage, plot_run

                plot_run(experiment, logs, metrics, staging / "figure.png")
                if coverage is not None:
                    planned = scenario_path(experiment.scenario)
                    plot_coverage(
                        experiment,
                        logs,
                        coverage,
                        staging / "coverage.png",
                        planned=planned[1] if planned is not None else None,
                    )
            if replay:
                (staging / "replay.html").write_text(meshcat.StaticHtml())
            if target.exists():
                shutil.rmtree(target)
            staging.rename(target)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
    return RunResult(scenario=experiment.scenario, metrics=metrics, log=logs, out_dir=target)
