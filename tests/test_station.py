"""Tests for diagrams/station.py and diagrams/station_demo.py: each test names the property
of the simulated station or of the controller's model that it protects."""

import base64
import math
import re

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ContactResults
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import PortDataType

from mobile_osf import models
from mobile_osf.diagrams.scenario import (
    DEFAULT_Q0,
    ContactMeshConfig,
    ControllerModelConfig,
    Scenario,
)
from mobile_osf.diagrams.station import (
    contact_meshes,
    make_controller_plant,
    make_station,
    station_plant,
)
from mobile_osf.diagrams.station_demo import make_station_demo, run_station_demo

SEED = 4711
N_CONFIGS = 10

# The chassis as models/nomad_xr4000.sdf states it (mass, COM in the chassis frame, yaw
# inertia about the COM): the controller-model tests compute the base block from these.
CHASSIS_MASS = 150.0
CHASSIS_COM = np.array([0.04, -0.03, 0.16])
CHASSIS_IZZ_COM = 6.75

# A start pose off the origin, arm in the default polishing posture, no scene.
Q_START = np.array([0.3, -0.2, 0.4, *DEFAULT_Q0[3:]])
BASE_VELOCITY = np.array([0.2, -0.1, 0.3])  # xdot m/s, ydot m/s, thetadot rad/s
SETTLE_S = 0.5
PUSH_S = 0.1
JOINT1_PUSH = 2.0  # N m: small enough that the base's yaw loop (2e3 N m s/rad) barely sees it


def random_q(rng: np.random.Generator) -> np.ndarray:
    base = rng.uniform([-2.0, -2.0, -math.pi], [2.0, 2.0, math.pi])
    return np.concatenate([base, rng.uniform(-1.5, 1.5, 6)])


def chassis_base_block(theta: float, mass: float, com_xy: np.ndarray, izz_com: float):
    """The chassis' contribution to the [x, y, theta] block of the joint-space inertia.

    Its COM moves with v = (xdot, ydot) + thetadot e_z x p (p = R(theta) com_xy) and it
    spins at thetadot about world Z.
    """
    c, s = math.cos(theta), math.sin(theta)
    px, py = np.array([[c, -s], [s, c]]) @ com_xy
    return np.array(
        [
            [mass, 0.0, -mass * py],
            [0.0, mass, mass * px],
            [-mass * py, mass * px, izz_com + mass * (px**2 + py**2)],
        ]
    )


@pytest.fixture(scope="module")
def sim_plant():
    """The simulated plant (scene empty) and a context for it."""
    plant = station_plant(make_station(Scenario(scene="empty")))
    return plant, plant.CreateDefaultContext()


# --- The base: a velocity loop; the arm: torque-driven. --------------------------------------


def run_base_motion(arm_torque_extra: np.ndarray):
    """Base commanded at BASE_VELOCITY, arm at gravity compensation of the start pose;
    after SETTLE_S the arm torque gets ``arm_torque_extra`` for PUSH_S.
    Returns (v after settling, v at the end, arm-block inertia at the end of settling)."""
    station = make_station(Scenario(scene="empty", q0=list(Q_START)))
    plant = station_plant(station)
    context = station.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    gravity_compensation = -plant.CalcGravityGeneralizedForces(plant_context)[3:]
    station.GetInputPort("base_desired_state").FixValue(
        context, np.concatenate([Q_START[:3], BASE_VELOCITY])
    )
    station.GetInputPort("arm_torque").FixValue(context, gravity_compensation)
    simulator = Simulator(station, context)
    simulator.AdvanceTo(SETTLE_S)
    v_settled = plant.GetVelocities(plant_context).copy()
    M_arm = plant.CalcMassMatrix(plant_context)[3:, 3:]
    station.GetInputPort("arm_torque").FixValue(context, gravity_compensation + arm_torque_extra)
    simulator.AdvanceTo(SETTLE_S + PUSH_S)
    return v_settled, plant.GetVelocities(plant_context).copy(), M_arm


@pytest.fixture(scope="module")
def base_runs():
    push = np.zeros(6)
    push[0] = JOINT1_PUSH
    return {"plain": run_base_motion(np.zeros(6)), "push": run_base_motion(push)}


def test_base_tracks_commanded_velocity(base_runs):
    """After 0.5 s the base joint velocities equal the commanded ones within 1 %."""
    v_settled, _, _ = base_runs["plain"]
    assert_allclose(v_settled[:3], BASE_VELOCITY, rtol=0.01)


def test_arm_torque_on_joint1_accelerates_joint1_while_base_holds_its_velocity(base_runs):
    """A torque on joint 1 adds M_arm^-1 tau to the arm's acceleration (the base, servoed,
    acts as locked), within 10 % (joint damping, finite servo gain); the base still moves
    at its commanded velocity within 1 %."""
    _, v_plain, M_arm = base_runs["plain"]
    _, v_push, _ = base_runs["push"]
    push = np.zeros(6)
    push[0] = JOINT1_PUSH
    expected_dv1 = np.linalg.solve(M_arm, push)[0] * PUSH_S
    measured_dv1 = v_push[3] - v_plain[3]
    assert measured_dv1 == pytest.approx(expected_dv1, rel=0.10)
    assert abs(measured_dv1) > 0.02  # far above the runs' numerical noise
    assert_allclose(v_push[:3], BASE_VELOCITY, rtol=0.01)


# --- The controller's model. -----------------------------------------------------------------


def test_diagonal_controller_chassis_has_com_on_the_yaw_axis():
    """With `diagonal`, the controller's chassis has its COM on the yaw axis (same height),
    the same mass, and the same yaw inertia about the axis as the simulated chassis."""
    model = make_controller_plant(Scenario())
    chassis = model.plant.GetBodyByName("chassis")
    M = chassis.CalcSpatialInertiaInBodyFrame(model.context)
    assert M.get_mass() == pytest.approx(CHASSIS_MASS, abs=0)
    assert_allclose(M.get_com(), [0.0, 0.0, CHASSIS_COM[2]], atol=1e-15)
    izz_axis = CHASSIS_IZZ_COM + CHASSIS_MASS * (CHASSIS_COM[0] ** 2 + CHASSIS_COM[1] ** 2)
    assert M.CalcRotationalInertia().get_moments()[2] == pytest.approx(izz_axis, rel=1e-14)
    products = M.CalcRotationalInertia().get_products()
    assert_allclose(products, 0.0, atol=1e-15)


def test_diagonal_controller_mass_matrix_differs_only_in_the_base_block(sim_plant):
    """M_ctrl - M_sim is zero outside the [x, y, theta] block, and inside it equals
    diag(m, m, Izz_axis) minus the full chassis' contribution (from the SDF's numbers)."""
    plant, context = sim_plant
    model = make_controller_plant(Scenario())
    ctrl_context = model.context.Clone()
    rng = np.random.default_rng(SEED)
    izz_axis = CHASSIS_IZZ_COM + CHASSIS_MASS * (CHASSIS_COM[0] ** 2 + CHASSIS_COM[1] ** 2)
    for _ in range(N_CONFIGS):
        q = random_q(rng)
        plant.SetPositions(context, q)
        model.plant.SetPositions(ctrl_context, q)
        D = model.plant.CalcMassMatrix(ctrl_context) - plant.CalcMassMatrix(context)
        full = chassis_base_block(q[2], CHASSIS_MASS, CHASSIS_COM[:2], CHASSIS_IZZ_COM)
        expected = np.diag([CHASSIS_MASS, CHASSIS_MASS, izz_axis]) - full
        assert_allclose(D[:3, :3], expected, rtol=0, atol=1e-12)
        assert_allclose(D[3:, :], 0.0, atol=1e-12)
        assert_allclose(D[:, 3:], 0.0, atol=1e-12)
        assert np.abs(expected).max() > 1.0  # the mismatch is real, not a rounding


def test_full_controller_mass_matrix_equals_the_simulated_one(sim_plant):
    """With `full`, the controller's model is the simulated robot: same M(q) to 1e-12."""
    plant, context = sim_plant
    model = make_controller_plant(
        Scenario(controller_model=ControllerModelConfig(base_inertia="full"))
    )
    ctrl_context = model.context.Clone()
    rng = np.random.default_rng(SEED + 1)
    for _ in range(N_CONFIGS):
        q = random_q(rng)
        plant.SetPositions(context, q)
        model.plant.SetPositions(ctrl_context, q)
        assert_allclose(
            model.plant.CalcMassMatrix(ctrl_context),
            plant.CalcMassMatrix(context),
            rtol=0,
            atol=1e-12,
        )


@pytest.mark.parametrize("scale", [0.5, 1.3])
def test_base_mass_scale_scales_the_chassis(sim_plant, scale):
    """base_mass_scale s makes the controller's chassis s times the true one (mass and
    inertia): M_ctrl - M_sim = (s - 1) x the chassis' base block, nothing else."""
    plant, context = sim_plant
    model = make_controller_plant(
        Scenario(controller_model=ControllerModelConfig(base_inertia="full", base_mass_scale=scale))
    )
    chassis = model.plant.GetBodyByName("chassis")
    assert chassis.get_mass(model.context) == pytest.approx(scale * CHASSIS_MASS, rel=1e-15)
    ctrl_context = model.context.Clone()
    rng = np.random.default_rng(SEED + 2)
    for _ in range(3):
        q = random_q(rng)
        plant.SetPositions(context, q)
        model.plant.SetPositions(ctrl_context, q)
        D = model.plant.CalcMassMatrix(ctrl_context) - plant.CalcMassMatrix(context)
        full = chassis_base_block(q[2], CHASSIS_MASS, CHASSIS_COM[:2], CHASSIS_IZZ_COM)
        assert_allclose(D[:3, :3], (scale - 1.0) * full, rtol=0, atol=1e-11)
        assert_allclose(D[3:, :], 0.0, atol=1e-12)


@pytest.mark.parametrize("payload", [-1.0, 2.0])
def test_payload_error_adds_mass_at_the_tools_com(sim_plant, payload):
    """payload_mass_kg m adds m at the tool's COM (its unit inertia kept): the controller's
    gravity torques differ from the true ones by exactly those of a point-like m there
    (plus its inertia), and its mass matrix by a positive semidefinite (m > 0) or negative
    semidefinite (m < 0) term; the base block's chassis part is untouched."""
    plant, context = sim_plant
    model = make_controller_plant(
        Scenario(
            controller_model=ControllerModelConfig(base_inertia="full", payload_mass_kg=payload)
        )
    )
    tool = model.plant.GetBodyByName("tool")
    assert tool.get_mass(model.context) == pytest.approx(1.5 + payload, rel=1e-15)
    chassis = model.plant.GetBodyByName("chassis")
    true_chassis = plant.GetBodyByName("chassis").default_spatial_inertia()
    assert chassis.get_mass(model.context) == true_chassis.get_mass()
    assert_allclose(
        chassis.CalcSpatialInertiaInBodyFrame(model.context).CopyToFullMatrix6(),
        true_chassis.CopyToFullMatrix6(),
        atol=1e-12,
    )
    ctrl_context = model.context.Clone()
    rng = np.random.default_rng(SEED + 3)
    for _ in range(3):
        q = random_q(rng)
        plant.SetPositions(context, q)
        model.plant.SetPositions(ctrl_context, q)
        D = model.plant.CalcMassMatrix(ctrl_context) - plant.CalcMassMatrix(context)
        eig = np.linalg.eigvalsh(0.5 * (D + D.T))
        if payload > 0:
            assert eig.min() > -1e-9 and eig.max() > 1e-3
        else:
            assert eig.max() < 1e-9 and eig.min() < -1e-3
        # Gravity: the extra weight m g at the tool's COM, through its Jacobian.
        Jv = plant.CalcJacobianTranslationalVelocity(
            context,
            JacobianWrtVariable.kV,
            tool.body_frame(),
            np.array([0.0, 0.0, 0.07]),
            plant.world_frame(),
            plant.world_frame(),
        )
        g_ctrl = model.plant.CalcGravityGeneralizedForces(ctrl_context)
        g_sim = plant.CalcGravityGeneralizedForces(context)
        assert_allclose(g_ctrl - g_sim, Jv.T @ np.array([0.0, 0.0, -9.81 * payload]), atol=1e-9)


def test_controller_plant_starts_at_q0_and_names_the_tool_tip():
    """The controller's template context holds q0 and its tool_tip frame is the tool's."""
    q0 = Q_START
    model = make_controller_plant(Scenario(q0=list(q0)))
    assert_allclose(model.plant.GetPositions(model.context), q0, atol=0)
    assert model.tool_tip.name() == "tool_tip"
    assert model.tool_tip.body().name() == "tool"
    assert model.plant.time_step() == 0.0
    assert model.plant.num_positions() == models.NUM_JOINTS


# --- Ports, names and visualization. ---------------------------------------------------------


def test_station_exports_named_ports_of_the_right_size():
    """Inputs arm_torque (6) and base_desired_state (6); outputs state (18) and the abstract
    reaction_forces (one per joint), contact_results and body_poses (one per body)."""
    station = make_station(Scenario())
    assert station.get_name() == "station"
    plant = station_plant(station)
    assert station.num_input_ports() == 2
    assert station.GetInputPort("arm_torque").size() == 6
    assert station.GetInputPort("base_desired_state").size() == 6
    assert station.GetOutputPort("state").size() == 18
    context = station.CreateDefaultContext()
    for name in ("reaction_forces", "contact_results", "body_poses"):
        port = station.GetOutputPort(name)
        assert port.get_data_type() == PortDataType.kAbstractValued, name
    station.GetInputPort("arm_torque").FixValue(context, np.zeros(6))
    station.GetInputPort("base_desired_state").FixValue(context, np.zeros(6))
    reactions = station.GetOutputPort("reaction_forces").Eval(context)
    assert len(reactions) == plant.num_joints()
    assert all(isinstance(f, SpatialForce) for f in reactions)
    assert isinstance(station.GetOutputPort("contact_results").Eval(context), ContactResults)
    poses = station.GetOutputPort("body_poses").Eval(context)
    assert len(poses) == plant.num_bodies()
    assert all(isinstance(X, RigidTransform) for X in poses)
    assert_allclose(station.GetOutputPort("state").Eval(context)[:9], DEFAULT_Q0, atol=0)


def _msgpack_str(text: str) -> bytes:
    data = text.encode()
    assert len(data) < 32
    return bytes([0xA0 | len(data)]) + data


def _set_visible_command(path: str, visible: bool) -> bytes:
    """The msgpack bytes of Meshcat's set_property(path, 'visible', visible)."""
    return (
        b"\x84"
        + _msgpack_str("type")
        + _msgpack_str("set_property")
        + _msgpack_str("path")
        + _msgpack_str(path)
        + _msgpack_str("property")
        + _msgpack_str("visible")
        + _msgpack_str("value")
        + (b"\xc3" if visible else b"\xc2")
    )


def test_station_with_meshcat_hides_the_collision_layer():
    """With a Meshcat the station builds, draws both geometry layers, and hides the
    collision layer by default."""
    meshcat = Meshcat(MeshcatParams(host="localhost", show_stats_plot=False))
    station = make_station(Scenario(scene="empty"), meshcat)
    assert station.get_name() == "station"
    context = station.CreateDefaultContext()
    station.ForcedPublish(context)
    assert meshcat.HasPath("/drake/visualizer")
    assert meshcat.HasPath("/drake/collision")
    html = meshcat.StaticHtml()
    commands = [base64.b64decode(m) for m in re.findall(r"base64,([A-Za-z0-9+/=]+)", html)]
    assert _set_visible_command("/drake/collision", False) in commands
    assert _set_visible_command("/drake/collision", True) not in commands
    assert _set_visible_command("/drake/visualizer", False) not in commands


# --- The demo. -------------------------------------------------------------------------------


def test_station_demo_holds_the_pad_pressed_on_the_canopy():
    """The passive demo simulates 0.3 s with a finite state near q0 (the hold target is the
    tool PRESS_DEPTH_M lower) and the pad pressing on the crown with a few newtons."""
    scenario = Scenario()
    summary = run_station_demo(scenario=scenario, duration_s=0.3)
    assert np.all(np.isfinite(summary.tool_position_W))
    assert summary.num_contact_faces > 0
    assert 1.0 < summary.contact_force_N < 20.0
    diagram = make_station_demo(scenario)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.3)
    station = diagram.GetSubsystemByName("station")
    x = station.GetOutputPort("state").Eval(station.GetMyContextFromRoot(simulator.get_context()))
    assert np.all(np.isfinite(x))
    assert_allclose(x[:9], scenario.q0, atol=2e-2)
    assert_allclose(x[9:], 0.0, atol=1e-2)


@pytest.mark.parametrize(
    "name, arm_model", [("free_motion_low", "puma560"), ("free_motion_panda", "panda")]
)
def test_arm_pd_gains_give_every_arm_actuator_the_plants_pd(name, arm_model):
    """make_station(arm_pd_gains=...) (the bench's plant alone) puts the plant's implicit PD
    on every arm actuator (it once set none: GetJointActuatorIndices of an instance is empty
    before Finalize), and with zero torque it pulls every arm joint from 0.05 rad off its
    desired state to within 0.04 (the PUMA's shoulder sags 0.025 rad under gravity at kp
    2000 N m/rad; without the PD the joints would stay put on their friction or fall)."""
    from mobile_osf.diagrams.run import build_scenario

    station = make_station(build_scenario(name), arm_pd_gains=(2000.0, 100.0))
    plant = station_plant(station)
    arm = plant.GetModelInstanceByName(arm_model)
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices(arm)]
    assert len(actuators) == station.GetInputPort("arm_torque").size()
    for actuator in actuators:
        assert actuator.has_controller(), actuator.name()
        gains = actuator.get_controller_gains()
        assert (gains.p, gains.d) == (2000.0, 100.0)
    context = station.CreateDefaultContext()
    na = len(actuators)
    target = plant.GetPositions(plant.GetMyContextFromRoot(context), arm) + 0.05
    station.GetInputPort("arm_torque").FixValue(context, np.zeros(na))
    station.GetInputPort("arm_desired_state").FixValue(
        context, np.concatenate([target, np.zeros(na)])
    )
    base_port = station.GetInputPort("base_desired_state")
    base = plant.GetPositions(plant.GetMyContextFromRoot(context))[: base_port.size() // 2]
    base_port.FixValue(context, np.concatenate([base, np.zeros(base_port.size() // 2)]))
    simulator = Simulator(station, context)
    simulator.AdvanceTo(0.3)
    q_end = plant.GetPositions(plant.GetMyContextFromRoot(simulator.get_context()), arm)
    assert np.all(np.abs(q_end - target) < 0.04), q_end - target


# --- Contact meshes. ---------------------------------------------------------------------


def _hydroelastic_meshes(scenario: Scenario) -> dict[str, tuple[float, int]]:
    """Per collision geometry with a resolution hint: (its hint, its hydroelastic mesh's
    element count: tetrahedra of a compliant mesh, triangles of a rigid one)."""
    station = make_station(scenario)
    inspector = station.GetSubsystemByName("scene_graph").model_inspector()
    out = {}
    for geometry in inspector.GetAllGeometryIds():
        props = inspector.GetProximityProperties(geometry)
        if props is None or not props.HasProperty("hydroelastic", "resolution_hint"):
            continue
        mesh = inspector.maybe_get_hydroelastic_mesh(geometry)
        size = mesh.num_elements() if hasattr(mesh, "num_elements") else mesh.num_triangles()
        out[inspector.GetName(geometry)] = (
            props.GetProperty("hydroelastic", "resolution_hint"),
            size,
        )
    return out


def test_contact_mesh_hints_rebuild_the_scenes_and_the_tools_meshes():
    """contact_mesh's hints replace the model files' (0 keeps them: the dome's 0.1 m, the
    pad's 0.02 m) and the hydroelastic meshes are rebuilt from them: half the dome's hint,
    one more refinement level, four times the tetrahedra; a coarser pad, fewer triangles;
    each hint touches only its own geometry. The table's box mesh does not depend on its
    hint (Drake meshes a compliant box the same whatever the hint)."""
    dome, pad = "canopy::dome", "polishing_tool::pad"
    model = _hydroelastic_meshes(Scenario())
    assert model[dome][0] == 0.1 and model[pad][0] == 0.02
    finer = _hydroelastic_meshes(
        Scenario(contact_mesh=ContactMeshConfig(scene_resolution_hint_m=0.05))
    )
    assert finer[dome] == (0.05, 4 * model[dome][1])
    assert finer[pad] == model[pad]
    coarse_pad = _hydroelastic_meshes(
        Scenario(contact_mesh=ContactMeshConfig(tool_resolution_hint_m=0.04))
    )
    assert coarse_pad[pad][0] == 0.04 and coarse_pad[pad][1] < model[pad][1]
    assert coarse_pad[dome] == model[dome]
    table = _hydroelastic_meshes(Scenario(scene="table"))
    table_fine = _hydroelastic_meshes(
        Scenario(scene="table", contact_mesh=ContactMeshConfig(scene_resolution_hint_m=0.05))
    )
    assert table_fine["table::top"] == (0.05, table["table::top"][1])
    # What metrics.json records of the meshes built (contact_meshes) says the same.
    built = contact_meshes(
        make_station(Scenario(contact_mesh=ContactMeshConfig(scene_resolution_hint_m=0.05)))
    )
    assert built[dome] == {"resolution_hint_m": 0.05, "tetrahedra": finer[dome][1]}
    assert built[pad] == {"resolution_hint_m": 0.02, "triangles": finer[pad][1]}
