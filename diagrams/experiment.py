"""The full diagram of one experiment: station, force sensor, both controllers, base servo
and references, wired as the paper's figure 1 (torque to the arm at 1 kHz, velocity to the
base at 200 Hz through a zero-order hold)."""

import copy
import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, OutputPort
from pydrake.systems.primitives import (
    ConstantVectorSource,
    LogVectorOutput,
    MatrixGain,
    Multiplexer,
    Saturation,
    VectorLogSink,
)

from mobile_osf.controllers.base_velocity_servo import BASE_DOF, BaseVelocityServo
from mobile_osf.controllers.force_sensor import ForceSensor
from mobile_osf.controllers.layouts import TaskReference
from mobile_osf.controllers.null_space_velocity_controller import NullSpaceVelocityController
from mobile_osf.controllers.osf import orientation_error
from mobile_osf.controllers.osf_torque_controller import OsfTorqueController
from mobile_osf.controllers.references import (
    PostureJoints,
    PostureReferenceSource,
    TaskReferenceSource,
)
from mobile_osf.diagrams.base_drive import add_base_drive, seed_base_disturbance
from mobile_osf.diagrams.contact_force import ContactForce
from mobile_osf.diagrams.encoders import add_arm_encoders
from mobile_osf.diagrams.faults import add_fault_status
from mobile_osf.diagrams.ik import solve_tool_pose
from mobile_osf.diagrams.network_link import BaseStatePredictor, NetworkLink
from mobile_osf.diagrams.odometry import Odometry
from mobile_osf.diagrams.polishing_dose import add_polishing_dose
from mobile_osf.diagrams.scenario import (
    Scenario,
    ScenarioError,
    initial_velocities,
    scenario_path,
    scenario_robot,
    validate_scenario,
)
from mobile_osf.diagrams.station import make_controller_plant, make_station, station_plant
from mobile_osf.models import NUM_JOINTS

# What each log records (system, output port), at every torque tick. "measured_state" and
# "base_desired_state" come from whichever system produces them in this diagram (see
# make_experiment): with ideal hardware the first is the plant's state itself.
LOGGED = {
    "state": ("station", "state"),
    "measured_state": None,
    "wrench_tool_tip": ("force_sensor", "wrench_tool_tip"),
    "wrench_sensor": ("force_sensor", "wrench_sensor"),
    "contact_force_true_W": ("contact_force", "force_W"),
    "arm_torque": ("osf_torque_controller", "arm_torque"),
    "full_torque": ("osf_torque_controller", "full_torque"),
    "osf_diagnostics": ("osf_torque_controller", "diagnostics"),
    "joint_velocity_command": ("null_space_velocity_controller", "joint_velocity"),
    "base_desired_state": None,
    "task_reference": ("task_reference", "task_reference"),
    "posture_reference": ("posture_reference", "posture_reference"),
    "fault_status": None,
}


def _base_dof(scenario: Scenario) -> int:
    """The number of the base's joints, first in q (station.check_station_robot)."""
    return len(scenario_robot(scenario).velocity_joints)


def _measured_order(n: int, nb: int) -> np.ndarray:
    """The controllers' state [q_base; q_arm; v_base; v_arm] from [q_base; v_base; q_arm;
    v_arm], for a robot of n joints, the first nb its base's."""
    na = n - nb
    return np.concatenate(
        [np.arange(0, nb), np.arange(2 * nb, 2 * nb + na), np.arange(nb, 2 * nb),
         np.arange(2 * nb + na, 2 * n)]
    )  # fmt: skip


@dataclass
class Experiment:
    """A built experiment: the diagram, its logs, and the scenario it was built from (with
    ``q0`` as actually used)."""

    diagram: Diagram
    scenario: Scenario
    # One logger of every logged signal side by side (a Multiplexer in front: one sink at
    # 1 kHz costs a twelfth of twelve), and where each signal sits in its rows.
    log: VectorLogSink
    log_rows: dict[str, slice]
    # Sets the initial state of the hardware stand-ins this diagram has (odometry, links,
    # encoders, the base disturbance), given the root context.
    initializers: list[Callable[[Context], None]] = field(default_factory=list)

    @property
    def plant(self) -> MultibodyPlant:
        return station_plant(self.diagram.GetSubsystemByName("station"))


def resolve_initial_configuration(scenario: Scenario, *, validated: bool = False) -> Scenario:
    """With ``solve_q0``, replaces the arm joints of ``q0`` by an IK solution that puts the
    tool at the task's nominal pose (base fixed at its joints' ``q0``, ``q0`` as the seed). The
    scenario is validated unless ``validated`` says the caller just did."""
    if not scenario.solve_q0:
        return scenario
    model = make_controller_plant(scenario, validated=validated)
    task = scenario.task
    R_WT = RollPitchYaw(task.rpy0_W).ToRotationMatrix().matrix()
    q_seed = np.asarray(scenario.q0, float)
    ok, q = solve_tool_pose(
        model.plant,
        np.asarray(task.p0_W, float),
        R_WT[:, 2],
        q_seed,
        base_fixed=q_seed[: _base_dof(scenario)],
        R_WT=R_WT,
    )
    ctx = model.context.Clone()
    model.plant.SetPositions(ctx, q)
    X = model.plant.CalcRelativeTransform(ctx, model.plant.world_frame(), model.tool_tip)
    if not ok or np.linalg.norm(X.translation() - task.p0_W) > 1e-3:
        raise ScenarioError(
            f"task.p0_W {[float(v) for v in task.p0_W]} is out of the arm's reach from base "
            f"q0[:{_base_dof(scenario)}] = "
            f"{[round(float(v), 4) for v in q_seed[: _base_dof(scenario)]]}"
        )
    scenario.q0 = [float(v) for v in q]
    return scenario


# How far inside a surface the pad may start, m: resting on it (the pad's contact under a
# few newtons is a fraction of a millimetre); deeper, the first step meets the surface's
# full pressure (2 cm into the table: a 298 N impact at t = 0).
MAX_START_PENETRATION_M = 0.5e-3


def start_penetration(station: Diagram) -> tuple[float, str, str] | None:
    """The deepest overlap of the station's collision geometries at its default state
    (``q0``): (depth m, the tool's geometry, the surface's), or None when nothing overlaps.
    Drake's signed distance (the shapes themselves, not their hydroelastic meshes; the pad's
    cylinder against the table's box and the canopy's ellipsoid)."""
    plant = station_plant(station)
    context = plant.GetMyContextFromRoot(station.CreateDefaultContext())
    query = plant.get_geometry_query_input_port().Eval(context)
    inspector = query.inspector()
    tool = set(plant.GetCollisionGeometriesForBody(plant.GetBodyByName("tool")))
    deepest = None
    for pair in query.ComputeSignedDistancePairwiseClosestPoints(max_distance=0.0):
        if pair.distance >= 0.0 or deepest is not None and -pair.distance <= deepest[0]:
            continue
        if pair.id_A not in tool and pair.id_B not in tool:
            continue
        ours, theirs = (pair.id_A, pair.id_B) if pair.id_A in tool else (pair.id_B, pair.id_A)
        deepest = (-pair.distance, inspector.GetName(ours), inspector.GetName(theirs))
    return deepest


def check_start_outside_surfaces(station: Diagram, scenario: Scenario) -> None:
    """Raises ScenarioError when the pad starts more than MAX_START_PENETRATION_M inside a
    surface, naming the depth and the surface."""
    found = start_penetration(station)
    if found is None or found[0] <= MAX_START_PENETRATION_M:
        return
    depth, _, surface = found
    where = (
        f"task.p0_W = {[float(v) for v in scenario.task.p0_W]} by IK" if scenario.solve_q0 else "q0"
    )
    raise ScenarioError(
        f"the tool starts {depth * 1e3:.1f} mm inside {surface} (at {where}); a start may "
        f"be at most {MAX_START_PENETRATION_M * 1e3:g} mm in: move it out of the surface"
    )


def _fill_defaults_from_q0(scenario: Scenario) -> None:
    """Posture targets that follow the initial configuration unless the scenario gave them."""
    if scenario.posture_from_q0:
        scenario.posture.q_d = list(scenario.q0)


def _add_measured_state(
    builder: DiagramBuilder, scenario: Scenario, station: Diagram, initializers: list
) -> OutputPort:
    """What the controllers read: the plant's state (ideal), or the base from odometry over
    the link and the arm from its encoders, in the plant's [q; v] layout."""
    q0, v0 = np.asarray(scenario.q0), np.asarray(initial_velocities(scenario))
    n, nb = len(q0), _base_dof(scenario)
    if not (scenario.odometry.enabled or scenario.link.enabled or scenario.encoders.enabled):
        return station.GetOutputPort("state")
    base = station.GetOutputPort("base_state")
    if scenario.odometry.enabled:
        config = scenario.odometry
        if scenario.path.enabled and scenario.path.register_after_side_change:
            # The base is re-registered at the end of each drive around the part's end.
            trajectory, _ = scenario_path(scenario)
            arounds = [seg.t1_s for seg in trajectory.segments if seg.side_change]
            config = dataclasses.replace(
                config, registration_times_s=[*config.registration_times_s, *arounds]
            )
        odometry = builder.AddNamedSystem("odometry", Odometry(config))
        builder.Connect(base, odometry.GetInputPort("base_state"))
        base = odometry.GetOutputPort("odometry")
        initializers.append(
            lambda root: odometry.set_initial_pose(
                odometry.GetMyMutableContextFromRoot(root), q0[:nb]
            )
        )
    if scenario.link.enabled:
        link = scenario.link
        send_period = (
            scenario.odometry.period_s if scenario.odometry.enabled else scenario.plant.time_step
        )
        uplink = builder.AddNamedSystem(
            "link_odometry",
            NetworkLink(
                2 * nb,
                link.odometry,
                send_period_s=send_period,
                receive_period_s=link.receive_period_s,
                seed=link.seed + 1,
                stall_windows_s=scenario.faults.windows("link_stall"),
            ),
        )
        builder.Connect(base, uplink.GetInputPort("message"))
        base = uplink.GetOutputPort("delivered")
        start = np.concatenate([q0[:nb], v0[:nb]])
        initializers.append(
            lambda root: uplink.set_initial_message(uplink.GetMyMutableContextFromRoot(root), start)
        )
        if link.predict_base_state:
            predictor = builder.AddNamedSystem("base_state_predictor", BaseStatePredictor())
            builder.Connect(base, predictor.GetInputPort("base_state"))
            builder.Connect(
                uplink.GetOutputPort("sent_time_s"), predictor.GetInputPort("sent_time_s")
            )
            base = predictor.GetOutputPort("predicted_base_state")
    arm = station.GetOutputPort("arm_state")
    if scenario.encoders.enabled:
        arm_in, arm, encoders = add_arm_encoders(builder, scenario.encoders)
        builder.Connect(station.GetOutputPort("arm_state"), arm_in)
        initializers.append(lambda root: encoders.set_initial_state(root, q0[nb:]))
    mux = builder.AddNamedSystem("measured_mux", Multiplexer([2 * nb, 2 * (n - nb)]))
    builder.Connect(base, mux.GetInputPort("u0"))
    builder.Connect(arm, mux.GetInputPort("u1"))
    order = builder.AddNamedSystem(
        "measured_state", MatrixGain(np.eye(2 * n)[_measured_order(n, nb)])
    )
    builder.Connect(mux.get_output_port(), order.get_input_port())
    return order.get_output_port()


def _add_base_command(
    builder: DiagramBuilder,
    scenario: Scenario,
    command: OutputPort,
    station: Diagram,
    initializers: list,
) -> OutputPort:
    """From the velocity controller's base command to the plant's base desired state: over
    the link (if any) to the XR4000's drive (if modelled) or the ideal servo. Returns the
    desired-state port connected to the station."""
    sequence = None
    if scenario.link.enabled:
        link = scenario.link
        downlink = builder.AddNamedSystem(
            "link_command",
            NetworkLink(
                _base_dof(scenario),
                link.command,
                send_period_s=scenario.velocity.period_s,
                receive_period_s=link.receive_period_s,
                seed=link.seed,
                stall_windows_s=scenario.faults.windows("link_stall"),
                loss_windows_s=scenario.faults.windows("command_loss"),
            ),
        )
        builder.Connect(command, downlink.GetInputPort("message"))
        command = downlink.GetOutputPort("delivered")
        sequence = downlink.GetOutputPort("sequence")
    if scenario.base_drive.enabled:
        drive = add_base_drive(
            builder, scenario.base_drive, stall_windows_s=scenario.faults.windows("base_stall")
        )
        builder.Connect(command, drive.velocity_command)
        if sequence is not None:
            builder.Connect(sequence, drive.command_sequence)
        desired = drive.desired_state
        q_start = np.asarray(scenario.q0[: _base_dof(scenario)])

        def start_drive(root: Context) -> None:
            context = drive.drive.GetMyMutableContextFromRoot(root)
            drive.drive.set_initial_position(context, q_start)
            seed_base_disturbance(station, root, scenario.base_drive)

        initializers.append(start_drive)
    else:
        servo = builder.AddNamedSystem(
            "base_velocity_servo",
            BaseVelocityServo(
                scenario.base_servo,
                stall_windows_s=scenario.faults.windows("base_stall"),
                joints=scenario_robot(scenario).velocity_joints,
            ),
        )
        builder.Connect(command, servo.GetInputPort("velocity_command"))
        desired = servo.GetOutputPort("desired_state")
        q_base = np.asarray(scenario.q0[: _base_dof(scenario)])
        initializers.append(
            lambda root: servo.set_initial_base_position(
                servo.GetMyMutableContextFromRoot(root), q_base
            )
        )
    builder.Connect(desired, station.GetInputPort("base_desired_state"))
    return desired


def _add_base_torque(
    builder: DiagramBuilder, torque: OsfTorqueController, station: Diagram, plant: MultibodyPlant
) -> None:
    """The ideal torque-controlled base (``base_actuator.mode: torque``): the OSF's own base
    torques Gamma[0:3], clipped at the base actuators' effort limits, to the plant."""
    n = plant.num_velocities()
    select = builder.AddNamedSystem("base_torque_select", MatrixGain(np.eye(BASE_DOF, n)))
    limits = np.array([plant.GetJointActuatorByName(j).effort_limit() for j in ("x", "y", "theta")])
    assert np.all(limits > 0), limits
    clip = builder.AddNamedSystem("base_torque_limit", Saturation(-limits, limits))
    builder.Connect(torque.GetOutputPort("full_torque"), select.get_input_port())
    builder.Connect(select.get_output_port(), clip.get_input_port())
    builder.Connect(clip.get_output_port(), station.GetInputPort("base_torque"))


def posture_joints(scenario: Scenario) -> PostureJoints:
    """The posture's joint roles on the scenario's robot (its planar base first in q, the
    facing joint by name)."""
    robot = scenario_robot(scenario)
    return PostureJoints.of(robot.velocity_joints, robot.torque_joints, robot.facing_joint)


def arm_only_law(scenario: Scenario) -> bool:
    """Whether the torque loop runs the OSF on the arm's six joints: a still base under the
    arm law (the paper's stand-alone PUMA), or the uncoordinated scheme
    (``velocity.base_inverse: none``), where the base drives its own path and the arm meets
    its motion only through the measured state."""
    still_arm = not scenario.move_base and scenario.still_base_law == "arm"
    return still_arm or scenario.velocity.base_inverse == "none"


def make_experiment(scenario: Scenario, meshcat: Meshcat | None = None) -> Experiment:
    """Builds the experiment's Diagram (named after the scenario) with its logs. The
    argument is not modified: the returned Experiment holds the scenario as used (IK-solved
    q0, posture target). The scenario is validated here, once, for everything built from it
    (the station and the controller's model do not check it again)."""
    validate_scenario(scenario)
    scenario = resolve_initial_configuration(copy.deepcopy(scenario), validated=True)
    _fill_defaults_from_q0(scenario)
    builder = DiagramBuilder()
    station = make_station(scenario, meshcat, validated=True)
    # A start inside the canopy or the table would be an impact at t = 0: refused.
    check_start_outside_surfaces(station, scenario)
    station = builder.AddNamedSystem("station", station)
    plant = station_plant(station)
    model = make_controller_plant(scenario, validated=True)
    initializers: list[Callable[[Context], None]] = []
    faults = scenario.faults
    sensor = builder.AddNamedSystem(
        "force_sensor",
        ForceSensor(
            plant,
            scenario.force_sensor,
            spikes=faults.valued("sensor_spike"),
            dropouts=faults.windows("sensor_dropout"),
            fault_axis=scenario.task.wrench_axis_F,
            fault_axis_in_tool_frame=scenario.task.task_frame_is_tool,
        ),
    )
    torque = builder.AddNamedSystem(
        "osf_torque_controller",
        OsfTorqueController(
            model,
            scenario.gains,
            base_locked=arm_only_law(scenario),
            base_torque=scenario.base_actuator.mode == "torque",
            friction_compensation=scenario.friction_compensation,
        ),
    )
    velocity = builder.AddNamedSystem(
        "null_space_velocity_controller", NullSpaceVelocityController(model, scenario.velocity)
    )
    planned = scenario_path(scenario)
    trajectory = planned[0] if planned is not None else None
    task = builder.AddNamedSystem(
        "task_reference",
        TaskReferenceSource(
            scenario.task, setpoint_windows=faults.valued("force_setpoint"), path=trajectory
        ),
    )
    posture = builder.AddNamedSystem(
        "posture_reference",
        PostureReferenceSource(
            scenario.posture, base_path=trajectory, joints=posture_joints(scenario)
        ),
    )

    builder.Connect(
        station.GetOutputPort("reaction_forces"), sensor.GetInputPort("reaction_forces")
    )
    builder.Connect(station.GetOutputPort("body_poses"), sensor.GetInputPort("body_poses"))
    builder.Connect(sensor.GetOutputPort("wrench_tool_tip"), torque.GetInputPort("wrench"))
    # Ground truth only (the log): the plant's exact contact force on the tool.
    truth = builder.AddNamedSystem("contact_force", ContactForce(plant))
    builder.Connect(station.GetOutputPort("contact_results"), truth.GetInputPort("contact_results"))
    if scenario.coverage.enabled:
        # Ground truth only, like contact_force: the map of what the pad polished.
        add_polishing_dose(builder, station, scenario.coverage, scenario.scene)
    measured = _add_measured_state(builder, scenario, station, initializers)
    for controller in (torque, velocity):
        builder.Connect(measured, controller.GetInputPort("state"))
        builder.Connect(
            task.GetOutputPort("task_reference"), controller.GetInputPort("task_reference")
        )
        builder.Connect(
            posture.GetOutputPort("posture_reference"), controller.GetInputPort("posture_reference")
        )
    builder.Connect(torque.GetOutputPort("osf_tick"), velocity.GetInputPort("osf_tick"))
    builder.Connect(
        velocity.GetOutputPort("joint_velocity"), torque.GetInputPort("joint_velocity_command")
    )
    builder.Connect(torque.GetOutputPort("arm_torque"), station.GetInputPort("arm_torque"))
    if scenario.base_actuator.mode == "torque":
        _add_base_torque(builder, torque, station, plant)
        # No base command exists: its log rows are zero.
        desired = builder.AddNamedSystem(
            "base_no_command", ConstantVectorSource(np.zeros(2 * BASE_DOF))
        ).get_output_port()
    else:
        if scenario.move_base:
            command = velocity.GetOutputPort("base_velocity")
        else:
            # A stationary base: commanded zero velocity (the paper's stand-alone arm).
            still = builder.AddNamedSystem(
                "base_still", ConstantVectorSource(np.zeros(_base_dof(scenario)))
            )
            command = still.get_output_port()
        desired = _add_base_command(builder, scenario, command, station, initializers)

    sources = {
        "measured_state": measured,
        "base_desired_state": desired,
        "fault_status": add_fault_status(builder),
    }
    ports = {
        name: sources[name]
        if source is None
        else builder.GetSubsystemByName(source[0]).GetOutputPort(source[1])
        for name, source in LOGGED.items()
    }
    sizes = [port.size() for port in ports.values()]
    mux = builder.AddNamedSystem("log_signals", Multiplexer(sizes))
    rows, start = {}, 0
    for i, (name, port) in enumerate(ports.items()):
        builder.Connect(port, mux.get_input_port(i))
        rows[name] = slice(start, start + sizes[i])
        start += sizes[i]
    log = LogVectorOutput(mux.get_output_port(), builder, publish_period=scenario.gains.period_s)
    log.set_name("log")
    diagram = builder.Build()
    diagram.set_name(scenario.name or "experiment")
    return Experiment(
        diagram=diagram, scenario=scenario, log=log, log_rows=rows, initializers=initializers
    )


def initialize_context(experiment: Experiment, root_context: Context) -> None:
    """Sets the initial state: plant at q0, v0; base servo reference at the base's start;
    the force sensor's filter at the tool's weight in its initial orientation."""
    scenario = experiment.scenario
    plant = experiment.plant
    plant_context = plant.GetMyMutableContextFromRoot(root_context)
    plant.SetPositions(plant_context, np.asarray(scenario.q0))
    plant.SetVelocities(plant_context, np.asarray(initial_velocities(scenario)))
    for initialize in experiment.initializers:
        initialize(root_context)
    # The arm starts held (gravity compensated), not falling for the first torque period.
    torque = experiment.diagram.GetSubsystemByName("osf_torque_controller")
    torque.set_initial_torque(
        torque.GetMyMutableContextFromRoot(root_context), torque.gravity_torque(scenario.q0)
    )
    # A sensor switched on with the tool already mounted: its filter starts at the tool's
    # weight, not at zero (which would read as a 15 N contact for the first few ms).
    sensor = experiment.diagram.GetSubsystemByName("force_sensor")
    sensor.set_filter_to_tool_weight(sensor.GetMyMutableContextFromRoot(root_context))


COMPILED_SYSTEMS = ("osf_torque_controller", "force_sensor", "null_space_velocity_controller")
"""The experiment's systems whose ticks run through numba-compiled kernels."""


def kernels_cold(experiment: Experiment) -> bool:
    """True when a compiled system of the experiment will compile its kernel at its first
    tick (the first run after an install, or after the kernels' source changed). Imports
    numba only if a system is compiled."""
    systems = [experiment.diagram.GetSubsystemByName(name) for name in COMPILED_SYSTEMS]
    if not any(system.compiled for system in systems):
        return False
    from mobile_osf.controllers import osf_kernel, tick_kernels

    return osf_kernel.cache_is_cold() or tick_kernels.cache_is_cold()


def warm_up(experiment: Experiment, root_context: Context) -> None:
    """Computes one update of each compiled system from ``root_context`` and discards it:
    their kernels load (or, once after an install, compile) before a simulation's clock
    starts. The context is unchanged."""
    for name in COMPILED_SYSTEMS:
        system = experiment.diagram.GetSubsystemByName(name)
        if system.compiled:
            system.EvalUniquePeriodicDiscreteUpdate(system.GetMyContextFromRoot(root_context))


def tool_poses(plant: MultibodyPlant, q: np.ndarray) -> list[RigidTransform]:
    """X_WT at each column of ``q`` (joints x samples)."""
    return frame_poses(plant, plant.GetFrameByName("tool_tip"), q)


def frame_poses(plant: MultibodyPlant, frame, q: np.ndarray) -> list[RigidTransform]:
    """X_W<frame> at each column of ``q`` (joints x samples)."""
    context = plant.CreateDefaultContext()
    out = []
    for k in range(q.shape[1]):
        plant.SetPositions(context, q[:, k])
        out.append(plant.CalcRelativeTransform(context, plant.world_frame(), frame))
    return out


def reference_used(ref: np.ndarray) -> np.ndarray:
    """The task reference (TaskReference x samples) each logged torque tick used: the logs
    at sample k hold the state of sample k and the reference of sample k-1 (the tick's
    update ran before the log's publish), so it is the log shifted by one tick."""
    return np.concatenate([ref[:, :1], ref[:, :-1]], axis=1)


def pose_errors(poses: list[RigidTransform], ref: np.ndarray) -> np.ndarray:
    """[orientation; position] error (6 x samples, world) of tool poses against a reference
    (TaskReference x samples), masked as the controller masks its own."""
    s = TaskReference.slices()
    p_WD = ref[s["p_WD"]]
    R_WD = ref[s["R_WD"]]
    mask_W = ref[s["position_mask_W"]]
    out = np.empty((6, len(poses)))
    for k, X in enumerate(poses):
        out[:3, k] = orientation_error(X.rotation().matrix(), R_WD[:, k].reshape(3, 3))
        out[3:, k] = mask_W[:, k] * (X.translation() - p_WD[:, k])
    return out


def task_frame_rotations(task_frame_is_tool: bool, poses: list[RigidTransform]) -> np.ndarray:
    """R_WF at each pose (samples x 3 x 3): the tool's orientation, or identity for a task
    in the world frame."""
    if not task_frame_is_tool:
        return np.broadcast_to(np.eye(3), (len(poses), 3, 3))
    return np.array([X.rotation().matrix() for X in poses])


def in_task_frame(R_WF: np.ndarray, vectors_W: np.ndarray) -> np.ndarray:
    """[rot; trans] 6-vectors (6 x samples, world) re-expressed in the task frame at each
    sample: R_WF^T applied to each 3-vector half."""
    rot = np.einsum("nji,jn->in", R_WF, vectors_W[:3])
    trans = np.einsum("nji,jn->in", R_WF, vectors_W[3:])
    return np.concatenate([rot, trans])


__all__ = [
    "Experiment",
    "LOGGED",
    "NUM_JOINTS",
    "in_task_frame",
    "initialize_context",
    "make_experiment",
    "task_frame_rotations",
]
