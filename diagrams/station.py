"""The simulated station (plant + scene graph + scene) and the controller's own model.

``make_station`` builds the hardware stand-in: everything the controllers talk to.
``make_controller_plant`` builds the robot model the controllers compute with: the same
files, no scene, and a base inertia chosen by configuration so model mismatch is a setting.
"""

import numpy as np
from pydrake.geometry import (
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    ProximityProperties,
    Role,
    RoleAssign,
    SceneGraph,
    VolumeMesh,
)
from pydrake.math import RigidTransform
from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import (
    JointIndex,
    PdControllerGains,
    RigidBody,
    RotationalInertia,
    SpatialInertia,
)
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, MatrixGain

from mobile_osf import models
from mobile_osf.controllers.base_velocity_servo import BASE_DOF, PLANAR_JOINTS, base_axes
from mobile_osf.controllers.controller_plant import ControllerPlant
from mobile_osf.controllers.friction import FRICTION_TABLES
from mobile_osf.diagrams.base_drive import (
    add_base_disturbance,
    apply_drive_limits,
    drive_servo_gains,
)
from mobile_osf.diagrams.joint_friction import JointFriction
from mobile_osf.diagrams.scenario import Scenario, scenario_robot, validate_scenario

PLANAR_BASE_JOINTS = PLANAR_JOINTS
"""A planar base's joints x, y, theta (the XR4000's drive, odometry and caster scrub act on
all three); the station's base has some of them, first in q (a rail: x alone)."""


def _base_inertia_diagonal(robot: models.RobotDescription, q0: np.ndarray) -> np.ndarray:
    """The robot's joint-space inertia on x, y, theta at ``q0`` (kg, kg, kg m^2)."""
    plant = MultibodyPlant(time_step=0.0)
    models.add_robot(plant, Parser(plant), robot)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q0)
    return np.diag(plant.CalcMassMatrix(context))[:BASE_DOF]


def check_station_robot(
    plant: MultibodyPlant, robot: models.RobotDescription, instances: models.RobotInstances
) -> None:
    """The station's shape: the robot's velocity joints are a base's (some of x, y,
    theta, in that order), first in q, and its torque joints the arm part's actuated joints,
    in actuator order (arm_torque is that part's actuation). The controllers alone take any
    split."""
    try:
        base_axes(robot.velocity_joints)
    except ValueError as e:
        raise ValueError(f"robot {robot.name}: the station's base: {e}") from None
    order = [plant.GetJointByName(name).velocity_start() for name in robot.velocity_joints]
    order += [plant.GetJointByName(name).velocity_start() for name in robot.torque_joints]
    if order != list(range(plant.num_velocities())):
        q = sorted(
            (plant.get_joint(JointIndex(i)) for i in range(plant.num_joints())),
            key=lambda joint: joint.velocity_start(),
        )
        in_q = [joint.name() for joint in q if joint.num_velocities() > 0]
        raise ValueError(
            f"robot {robot.name}: the station needs q = [velocity_joints, torque_joints] in "
            f"that order; the plant's q is [{', '.join(in_q)}]"
        )
    actuated = [
        plant.get_joint_actuator(i).joint().name()
        for i in plant.GetJointActuatorIndices(instances.arm)
    ]
    if actuated != list(robot.torque_joints):
        raise ValueError(
            f"robot {robot.name}: torque_joints must be the arm part's actuated joints in "
            f"actuator order ({', '.join(actuated)})"
        )


def _configure_base_actuators(
    plant: MultibodyPlant,
    base: models.ModelInstanceIndex,
    scenario: Scenario,
    robot: models.RobotDescription,
) -> None:
    """Makes the base actuators velocity loops (PD with p = 0); must precede Finalize. The
    XR4000's drive (``base_drive.enabled``) makes them its position servo instead, with
    gains from its lag (:func:`drive_servo_gains`); otherwise ``base_actuator`` gives them
    (a stiff velocity loop)."""
    gains = scenario.base_actuator
    if scenario.base_drive.enabled:
        kp_xyt, kd_xyt = drive_servo_gains(
            _base_inertia_diagonal(robot, np.asarray(scenario.q0)), scenario.base_drive
        )
    else:
        kp_xyt = (0.0, 0.0, 0.0)
        kd_xyt = (gains.kd_translation, gains.kd_translation, gains.kd_rotation)
    # By joint name: a base with fewer joints (a rail's x) takes its joints' gains.
    by_joint = dict(zip(PLANAR_BASE_JOINTS, zip(kp_xyt, kd_xyt, strict=True), strict=True))
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        if actuator.model_instance() != base:
            continue
        kp, kd = by_joint[actuator.joint().name()]
        actuator.set_controller_gains(PdControllerGains(p=float(kp), d=float(kd)))


def _configure_arm_actuators(
    plant: MultibodyPlant, arm: models.ModelInstanceIndex, gains: tuple[float, float]
) -> None:
    """Gives every arm actuator the plant's implicit PD (kp N m/rad, kd N m s/rad); must
    precede Finalize."""
    kp, kd = (float(g) for g in gains)
    if not (np.isfinite(kp) and np.isfinite(kd) and kp >= 0 and kd >= 0):
        raise ValueError(f"arm_pd_gains must be two finite numbers >= 0, got {gains!r}")
    # All actuators, filtered by instance: GetJointActuatorIndices(arm) is empty before
    # Finalize, which left the arm without its PD.
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        if actuator.model_instance() == arm:
            actuator.set_controller_gains(PdControllerGains(p=kp, d=kd))


def set_resolution_hint(
    plant: MultibodyPlant, scene_graph: SceneGraph, instances: list, hint_m: float
) -> int:
    """Replaces the hydroelastic mesh resolution hint of every collision geometry of the
    model ``instances`` that declares one (before Finalize; the hydroelastic mesh is
    rebuilt from the new hint). Returns how many geometries changed; ``hint_m`` 0 changes
    none (the model files' hints stay). Drake meshes only spheres, ellipsoids, cylinders
    and capsules from the hint: a box's or a mesh file's hint changes nothing."""
    if hint_m == 0:
        return 0
    inspector = scene_graph.model_inspector()
    changed = 0
    for instance in instances:
        for body_index in plant.GetBodyIndices(instance):
            for geometry in plant.GetCollisionGeometriesForBody(plant.get_body(body_index)):
                old = inspector.GetProximityProperties(geometry)
                if old is None or not old.HasProperty("hydroelastic", "resolution_hint"):
                    continue
                new = ProximityProperties(old)
                new.UpdateProperty("hydroelastic", "resolution_hint", float(hint_m))
                scene_graph.AssignRole(plant.get_source_id(), geometry, new, RoleAssign.kReplace)
                changed += 1
    return changed


def contact_meshes(station: Diagram) -> dict[str, dict]:
    """The hydroelastic meshes the station's scene graph built, per collision geometry
    (scoped name): its resolution hint (None if it declares none) and its mesh's size,
    ``tetrahedra`` of a compliant volume mesh or ``triangles`` of a rigid surface mesh.
    What a run's ``contact_mesh`` hints became (hints between Drake's refinement levels
    give the same mesh)."""
    inspector = station.GetSubsystemByName("scene_graph").model_inspector()
    out = {}
    for geometry in inspector.GetAllGeometryIds(Role.kProximity):
        mesh = inspector.maybe_get_hydroelastic_mesh(geometry)
        if mesh is None:
            continue
        props = inspector.GetProximityProperties(geometry)
        hint = (
            props.GetProperty("hydroelastic", "resolution_hint")
            if props.HasProperty("hydroelastic", "resolution_hint")
            else None
        )
        size = (
            {"tetrahedra": mesh.num_elements()}
            if isinstance(mesh, VolumeMesh)
            else {"triangles": mesh.num_triangles()}
        )
        out[inspector.GetName(geometry)] = {"resolution_hint_m": hint, **size}
    return out


def make_station(
    scenario: Scenario,
    meshcat: Meshcat | None = None,
    *,
    arm_pd_gains: tuple[float, float] | None = None,
    validated: bool = False,
) -> Diagram:
    """The simulated robot and scene as a Diagram named ``station``.

    Exported ports: inputs ``arm_torque`` (6, N m) and ``base_desired_state``
    ([x, y, theta, xdot, ydot, thetadot]; with p = 0 gains only the velocities act), or,
    with ``base_actuator.mode`` torque, ``base_torque`` (3: N, N, N m; no PD);
    outputs ``state`` (18, [q; v]), ``base_state`` (6) and ``arm_state`` (12), each model
    instance's own [q; v], ``reaction_forces``, ``contact_results``, ``body_poses`` and
    ``body_spatial_velocities``. With ``scenario.arm_friction.enabled`` the arm joints get
    friction (a JointFriction system on the plant's applied generalized force); with
    ``scenario.base_drive.enabled`` the base actuators get the drive's effort limits and
    the base a seeded caster-scrub and wheel-slip force. With a
    Meshcat, the illustration geometry, the collision geometry
    (hidden by default) and contact forces are drawn.

    ``arm_pd_gains`` (kp, kd) makes the arm actuators PD-controlled by the plant itself
    (implicit, as the base's) and exports their ``arm_desired_state`` input ([q1..q6;
    v1..v6]); ``arm_torque`` is then a feed-forward added to the PD. Without it (the
    default) the arm takes torque only. The benchmark uses it to run the plant alone.

    The scenario is validated (:func:`validate_scenario`) unless ``validated`` says the
    caller just did (make_experiment validates once for everything it builds).
    """
    if not validated:
        validate_scenario(scenario)
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(scenario.plant, builder)
    parser = Parser(plant)
    description = scenario_robot(scenario)
    robot = models.add_robot(plant, parser, description)
    scene = parser.AddModels(url=models.SCENES[scenario.scene])
    meshes = scenario.contact_mesh
    set_resolution_hint(plant, scene_graph, scene, meshes.scene_resolution_hint_m)
    set_resolution_hint(plant, scene_graph, [robot.tool], meshes.tool_resolution_hint_m)
    torque_base = scenario.base_actuator.mode == "torque"
    if not torque_base:
        _configure_base_actuators(plant, robot.base, scenario, description)
    if scenario.base_drive.enabled:
        # The drive's force is finite: the velocity loop saturates at the drive's limits.
        apply_drive_limits(plant, robot.base, scenario.base_drive)
    if arm_pd_gains is not None:
        _configure_arm_actuators(plant, robot.arm, arm_pd_gains)
    plant.Finalize()
    check_station_robot(plant, description, robot)
    n = plant.num_velocities()
    plant.SetDefaultPositions(np.asarray(scenario.q0))

    # Forces the controller knows nothing of, on the plant's applied generalized force: the
    # arm's joint friction and the base's caster scrub and wheel slip.
    applied = []
    if scenario.arm_friction.enabled:
        friction = builder.AddNamedSystem(
            "joint_friction",
            JointFriction(
                scenario.arm_friction,
                table=FRICTION_TABLES[description.friction],
                num_base=len(description.velocity_joints),
            ),
        )
        builder.Connect(plant.get_state_output_port(), friction.GetInputPort("state"))
        applied.append(friction.GetOutputPort("generalized_force"))
    if scenario.base_drive.enabled:
        disturbance = add_base_disturbance(
            builder,
            scenario.base_drive,
            base_state=plant.get_state_output_port(robot.base),
            period_s=scenario.plant.time_step,
        )
        # [Fx, Fy, Mz] on the base joints, zero on the arm's.
        to_joints = builder.AddNamedSystem(
            "base_disturbance_to_joints",
            MatrixGain(np.eye(n, BASE_DOF)),
        )
        builder.Connect(disturbance, to_joints.get_input_port())
        applied.append(to_joints.get_output_port())
    if len(applied) == 1:
        builder.Connect(applied[0], plant.get_applied_generalized_force_input_port())
    elif applied:
        adder = builder.AddNamedSystem("applied_forces", Adder(len(applied), n))
        for i, port in enumerate(applied):
            builder.Connect(port, adder.GetInputPort(f"u{i}"))
        builder.Connect(adder.get_output_port(), plant.get_applied_generalized_force_input_port())
    builder.ExportInput(plant.get_actuation_input_port(robot.arm), "arm_torque")
    if torque_base:
        # An ideal torque-controlled base: its actuators take torque, no PD.
        builder.ExportInput(plant.get_actuation_input_port(robot.base), "base_torque")
    else:
        builder.ExportInput(plant.get_desired_state_input_port(robot.base), "base_desired_state")
    if arm_pd_gains is not None:
        builder.ExportInput(plant.get_desired_state_input_port(robot.arm), "arm_desired_state")
    builder.ExportOutput(plant.get_state_output_port(), "state")
    # The base's and the arm's own states, for the sensors that read them.
    builder.ExportOutput(plant.get_state_output_port(robot.base), "base_state")
    builder.ExportOutput(plant.get_state_output_port(robot.arm), "arm_state")
    builder.ExportOutput(plant.get_reaction_forces_output_port(), "reaction_forces")
    builder.ExportOutput(plant.get_contact_results_output_port(), "contact_results")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(plant.get_body_spatial_velocities_output_port(), "body_spatial_velocities")

    if meshcat is not None:
        # A three-quarter view of robot and canopy instead of Meshcat's default.
        meshcat.SetCameraPose(
            camera_in_world=np.array([1.4, -1.9, 1.5]), target_in_world=np.array([0.0, -0.3, 0.7])
        )
        MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat, MeshcatVisualizerParams(publish_period=1 / 32)
        )
        MeshcatVisualizer.AddToBuilder(
            builder,
            scene_graph,
            meshcat,
            MeshcatVisualizerParams(
                role=Role.kProximity,
                prefix="collision",
                visible_by_default=False,
                show_hydroelastic=True,
                publish_period=1 / 32,
            ),
        )
        ContactVisualizer.AddToBuilder(
            builder,
            plant,
            meshcat,
            ContactVisualizerParams(publish_period=1 / 32, newtons_per_meter=100.0),
        )
    diagram = builder.Build()
    diagram.set_name("station")
    return diagram


def station_plant(station: Diagram) -> MultibodyPlant:
    """The MultibodyPlant inside a station diagram."""
    return station.GetSubsystemByName("plant")


def diagonal_base_inertia(M_BBo_B: SpatialInertia) -> SpatialInertia:
    """The base inertia the paper's controller assumes: COM moved onto the yaw axis (same
    height), principal axes aligned, the yaw inertia about the axis kept. The chassis then
    adds exactly diag(m, m, I_zz) to the base block of the joint-space inertia."""
    mass = M_BBo_B.get_mass()
    p_BoBcm = M_BBo_B.get_com()
    I_BBcm = M_BBo_B.CalcRotationalInertia().ShiftToCenterOfMass(mass, p_BoBcm)
    Izz_axis = I_BBcm.get_moments()[2] + mass * (p_BoBcm[0] ** 2 + p_BoBcm[1] ** 2)
    Ixx, Iyy, _ = I_BBcm.get_moments()
    p_new = np.array([0.0, 0.0, p_BoBcm[2]])
    return SpatialInertia.MakeFromCentralInertia(mass, p_new, RotationalInertia(Ixx, Iyy, Izz_axis))


def controller_plant_of(
    plant: MultibodyPlant, context: Context, robot: models.RobotDescription
) -> ControllerPlant:
    """The ControllerPlant of ``robot`` on a finalized continuous ``plant`` that holds it
    (:func:`models.add_robot`): its tool_tip frame, joint split and friction table."""
    if robot.friction and robot.friction not in FRICTION_TABLES:
        raise ValueError(
            f"robot {robot.name!r}: friction {robot.friction!r} is not one of "
            f"{', '.join(FRICTION_TABLES)} (or empty for none)"
        )
    return ControllerPlant(
        plant=plant,
        context=context,
        tool_tip=plant.GetFrameByName("tool_tip"),
        velocity_joints=robot.velocity_joints,
        torque_joints=robot.torque_joints,
        friction=FRICTION_TABLES[robot.friction] if robot.friction else None,
    )


def make_controller_plant(scenario: Scenario, *, validated: bool = False) -> ControllerPlant:
    """The robot model the controllers compute with (no scene, no contact, no SceneGraph).

    Built from the same model files as the station; ``scenario.controller_model`` chooses
    the base inertia (``diagonal`` as in the paper, or ``full``), a base mass scale and a
    payload error (mass added to the tool).
    The scenario is validated unless ``validated`` says the caller just did.
    """
    if not validated:
        validate_scenario(scenario)
    plant = MultibodyPlant(time_step=0.0)
    parser = Parser(plant)
    description = scenario_robot(scenario)
    robot = models.add_robot(plant, parser, description)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    config = scenario.controller_model
    part, body = description.base_body.split(":", 1)
    chassis: RigidBody = plant.GetBodyByName(body, robot.parts[part])
    M_BBo_B = chassis.default_spatial_inertia()
    if config.base_inertia == "diagonal":
        M_BBo_B = diagonal_base_inertia(M_BBo_B)
    if config.base_mass_scale != 1.0:
        s = config.base_mass_scale
        M_BBo_B = SpatialInertia(
            s * M_BBo_B.get_mass(), M_BBo_B.get_com(), M_BBo_B.get_unit_inertia()
        )
    chassis.SetSpatialInertiaInBodyFrame(context, M_BBo_B)
    if config.payload_mass_kg != 0.0:
        tool = plant.GetBodyByName("tool", robot.tool)
        M_TTo_T = tool.default_spatial_inertia()
        mass = M_TTo_T.get_mass() + config.payload_mass_kg
        tool.SetSpatialInertiaInBodyFrame(
            context, SpatialInertia(mass, M_TTo_T.get_com(), M_TTo_T.get_unit_inertia())
        )
    plant.SetPositions(context, np.asarray(scenario.q0))
    return controller_plant_of(plant, context, description)


def tool_pose(plant: MultibodyPlant, context: Context) -> RigidTransform:
    """X_WT of the operational point ``tool_tip``."""
    return plant.CalcRelativeTransform(
        context, plant.world_frame(), plant.GetFrameByName("tool_tip")
    )


def contact_summary(plant: MultibodyPlant, plant_context: Context) -> tuple[float, int, int]:
    """(|net contact force| N, hydroelastic faces, contacts) from the plant's contact
    results (hydroelastic plus point-pair fallback)."""
    results = plant.get_contact_results_output_port().Eval(plant_context)
    force = np.zeros(3)
    faces = 0
    for i in range(results.num_hydroelastic_contacts()):
        info = results.hydroelastic_contact_info(i)
        force += info.F_Ac_W().translational()
        faces += info.contact_surface().num_faces()
    for i in range(results.num_point_pair_contacts()):
        force += results.point_pair_contact_info(i).contact_force()
    contacts = results.num_hydroelastic_contacts() + results.num_point_pair_contacts()
    return float(np.linalg.norm(force)), faces, contacts
