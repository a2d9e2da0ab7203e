"""Tests for models/linear_rail.sdf and models/torso_lift.sdf: each test names the property of
the two 1-DOF velocity-controlled axes it protects.

The references are written here from the choices stated at the top of each SDF file (masses,
limits, heights), never read back from Drake, so a wrong number in either file shows up as a
mismatch. The PUMA's masses are SPEC section 1's (as in test_models.py).
"""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.geometry import Box, Ellipsoid
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import LoadModelDirectives, Parser, ProcessModelDirectives
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import BodyIndex, PrismaticJoint, WeldJoint
from pydrake.systems.framework import DiagramBuilder

from mobile_osf import models

SEED = 20250301
N_CONFIGS = 20

# --- linear_rail.sdf (choices stated in the file). -------------------------------------------
RAIL_TRAVEL = (-1.5, 1.5)  # m
RAIL_SPEED = 1.0  # m/s
RAIL_EFFORT = 3000.0  # N
CARRIAGE_MASS = 80.0  # kg
RAIL_MASS = 150.0  # kg, welded to the world
DECK_HEIGHT = 0.35  # m, the XR4000's
DECK_YAW = math.pi / 2  # the arm's x axis along world +y
# Where the rail goes in the canopy cell: the scenario's default base y (DEFAULT_Q0), so the
# PUMA stands as on the XR4000 at (x, -0.72, pi/2).
RAIL_Y_IN_CANOPY_CELL = -0.72  # m
XR4000_DEFAULT_THETA = math.pi / 2

# --- torso_lift.sdf (choices stated in the file). --------------------------------------------
TORSO_TRAVEL = (0.0, 0.4)  # m
TORSO_SPEED = 0.1  # m/s
TORSO_EFFORT = 2000.0  # N
LIFT_BASE_MASS = 5.0  # kg
LIFT_CARRIAGE_MASS = 10.0  # kg
LIFT_COLLAPSED_HEIGHT = 0.30  # m, `top` above `bottom` at torso = 0

# --- SPEC section 1: the PUMA 560 (base_link 20 kg plus links 1-6) and the XR4000. ----------
PUMA_MASS = 20.0 + 10.0 + 17.4 + 4.8 + 0.82 + 0.34 + 0.09
XR4000_MASS = 150.0
ARM_JOINTS = [f"joint{i}" for i in range(1, 7)]
ARM_LOWER = np.deg2rad([-160.0, -45.0, -225.0, -110.0, -100.0, -266.0])
ARM_UPPER = np.deg2rad([160.0, 225.0, 45.0, 170.0, 100.0, 266.0])


def random_arm_q(rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(ARM_LOWER, ARM_UPPER)


def strict_parser(plant: MultibodyPlant) -> Parser:
    """A parser that raises on any warning (unknown tags, ignored elements)."""
    parser = Parser(plant)
    models.configure_parser(parser)
    parser.SetStrictParsing()
    return parser


def add_model(parser: Parser, filename: str):
    (instance,) = parser.AddModels(url=models.package_url(filename))
    return instance


def add_welded_rail(parser: Parser, X_WR: RigidTransform | None = None):
    """linear_rail.sdf with its frame `rail` welded to the world at X_WR (default: the
    origin) in code, the file itself not welding it, as models.add_robot's
    Part(weld_to="world", weld_frame="rail")."""
    plant = parser.plant()
    rail = add_model(parser, "linear_rail.sdf")
    X_WR = RigidTransform() if X_WR is None else X_WR
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("rail", rail), X_WR)
    return rail


# Where the rail is welded in the canopy cell: y = RAIL_Y_IN_CANOPY_CELL, unrotated.
X_W_RAIL_IN_CANOPY_CELL = RigidTransform([0.0, RAIL_Y_IN_CANOPY_CELL, 0.0])


# --- Fixtures. -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def rail_alone() -> MultibodyPlant:
    """linear_rail.sdf alone, `rail` welded to the world at the origin."""
    plant = MultibodyPlant(time_step=0.0)
    add_welded_rail(strict_parser(plant))
    plant.Finalize()
    return plant


@pytest.fixture(scope="module")
def rail_puma() -> MultibodyPlant:
    """linear_rail.sdf (`rail` welded to the world at the origin), then puma560.sdf with
    base_link welded at the deck."""
    plant = MultibodyPlant(time_step=0.0)
    parser = strict_parser(plant)
    rail = add_welded_rail(parser)
    arm = add_model(parser, "puma560.sdf")
    plant.WeldFrames(plant.GetFrameByName("deck", rail), plant.GetFrameByName("base_link", arm))
    plant.Finalize()
    return plant


@pytest.fixture(scope="module")
def torso_robot() -> MultibodyPlant:
    """The test robot: XR4000, PUMA, then the torso lift (added last), welded deck -> bottom
    and top -> base_link."""
    plant = MultibodyPlant(time_step=0.0)
    parser = strict_parser(plant)
    base = add_model(parser, "nomad_xr4000.sdf")
    arm = add_model(parser, "puma560.sdf")
    lift = add_model(parser, "torso_lift.sdf")
    plant.WeldFrames(plant.GetFrameByName("deck", base), plant.GetFrameByName("bottom", lift))
    plant.WeldFrames(plant.GetFrameByName("top", lift), plant.GetFrameByName("base_link", arm))
    plant.Finalize()
    return plant


# --- The rail: structure, limits, mass. ------------------------------------------------------


@pytest.mark.parametrize("filename", ["linear_rail.sdf", "torso_lift.sdf"])
def test_model_parses_without_warnings(filename):
    """Strict parsing (every warning an error) accepts the file: no unknown or ignored tags."""
    plant = MultibodyPlant(time_step=0.0)
    add_model(strict_parser(plant), filename)


def test_rail_has_one_actuated_prismatic_joint_x_along_world_x(rail_alone):
    """One position: the prismatic joint `x` from the rail to the carriage along world x (the
    rail welded unrotated), with exactly one actuator (on x); every other joint is a weld."""
    assert rail_alone.num_positions() == 1
    assert rail_alone.num_velocities() == 1
    joints = [rail_alone.get_joint(i) for i in rail_alone.GetJointIndices()]
    prismatic = [j for j in joints if isinstance(j, PrismaticJoint)]
    assert [j.name() for j in prismatic] == ["x"]
    (x,) = prismatic
    assert x.parent_body().name() == "rail"
    assert x.child_body().name() == "carriage"
    assert x.position_start() == 0
    context = rail_alone.CreateDefaultContext()
    assert_allclose(
        x.frame_on_parent().CalcPoseInWorld(context).rotation().matrix() @ x.translation_axis(),
        [1.0, 0.0, 0.0],
        atol=0,
    )
    assert all(isinstance(j, WeldJoint) for j in joints if j.num_positions() == 0)
    assert rail_alone.num_actuators() == 1
    (index,) = rail_alone.GetJointActuatorIndices()
    actuator = rail_alone.get_joint_actuator(index)
    assert actuator.joint().name() == "x"
    assert actuator.effort_limit() == RAIL_EFFORT


def test_rail_body_is_welded_to_the_world_in_code(rail_alone):
    """The file has no joint to the world (the loader welds `rail`); after the code weld the
    plant has exactly one position (x), no floating body, and the rail body's only joint is a
    weld from the world."""
    plant = MultibodyPlant(time_step=0.0)
    add_model(strict_parser(plant), "linear_rail.sdf")
    assert [plant.get_joint(i).name() for i in plant.GetJointIndices()] == ["x"]
    rail = rail_alone.GetBodyByName("rail")
    assert rail_alone.num_positions() == 1  # no floating joint added for it
    bodies = [rail_alone.get_body(BodyIndex(i)) for i in range(rail_alone.num_bodies())]
    assert not any(body.is_floating_base_body() for body in bodies)
    welds = [
        rail_alone.get_joint(i)
        for i in rail_alone.GetJointIndices()
        if rail_alone.get_joint(i).child_body().index() == rail.index()
    ]
    assert len(welds) == 1
    assert isinstance(welds[0], WeldJoint)
    assert welds[0].parent_body().index() == rail_alone.world_body().index()
    assert welds[0].child_body().name() == "rail"


def test_rail_travel_speed_and_masses_are_the_files_choices(rail_alone):
    """x in [-1.5, 1.5] m, |v| <= 1.0 m/s, carriage 80 kg, rail 150 kg."""
    assert_allclose(rail_alone.GetPositionLowerLimits(), [RAIL_TRAVEL[0]], atol=0)
    assert_allclose(rail_alone.GetPositionUpperLimits(), [RAIL_TRAVEL[1]], atol=0)
    assert_allclose(rail_alone.GetVelocityUpperLimits(), [RAIL_SPEED], atol=0)
    assert_allclose(rail_alone.GetVelocityLowerLimits(), [-RAIL_SPEED], atol=0)
    assert rail_alone.GetBodyByName("carriage").default_mass() == CARRIAGE_MASS
    assert rail_alone.GetBodyByName("rail").default_mass() == RAIL_MASS
    context = rail_alone.CreateDefaultContext()
    assert_allclose(rail_alone.CalcMassMatrix(context), [[CARRIAGE_MASS]], atol=1e-12)


def test_deck_is_at_the_xr4000_height_turned_to_face_plus_y(rail_alone):
    """At x the deck frame is at (x, 0, 0.35) in the model frame, its x axis along world +y."""
    context = rail_alone.CreateDefaultContext()
    deck = rail_alone.GetFrameByName("deck")
    assert deck.body().name() == "carriage"
    for x in (RAIL_TRAVEL[0], 0.0, 0.7, RAIL_TRAVEL[1]):
        rail_alone.SetPositions(context, [x])
        X_WD = deck.CalcPoseInWorld(context)
        expected = RigidTransform(RotationMatrix.MakeZRotation(DECK_YAW), [x, 0.0, DECK_HEIGHT])
        assert_allclose(X_WD.GetAsMatrix4(), expected.GetAsMatrix4(), atol=1e-15)


# --- A PUMA on the rail. ---------------------------------------------------------------------


def test_rail_puma_positions_are_x_then_joint1_to_joint6(rail_puma):
    """7 positions and velocities in the order [x, joint1..joint6]; 7 actuators, x first."""
    assert rail_puma.num_positions() == 7
    assert rail_puma.num_velocities() == 7
    for index, name in enumerate(["x", *ARM_JOINTS]):
        joint = rail_puma.GetJointByName(name)
        assert joint.position_start() == index, name
        assert joint.velocity_start() == index, name
    actuators = [rail_puma.get_joint_actuator(i) for i in rail_puma.GetJointActuatorIndices()]
    assert [a.joint().name() for a in actuators] == ["x", *ARM_JOINTS]


def test_puma_base_link_sits_on_the_deck(rail_puma):
    """base_link (DH frame 0) is at (x, 0, 0.35) turned by the deck's yaw, at any q."""
    rng = np.random.default_rng(SEED)
    context = rail_puma.CreateDefaultContext()
    for _ in range(5):
        x = rng.uniform(*RAIL_TRAVEL)
        rail_puma.SetPositions(context, np.concatenate([[x], random_arm_q(rng)]))
        X_W0 = rail_puma.GetFrameByName("base_link").CalcPoseInWorld(context)
        expected = RigidTransform(RotationMatrix.MakeZRotation(DECK_YAW), [x, 0.0, DECK_HEIGHT])
        assert_allclose(X_W0.GetAsMatrix4(), expected.GetAsMatrix4(), atol=1e-14)


def test_moving_x_by_d_translates_link6_by_d_along_world_x(rail_puma):
    """FK: at a random arm pose, x -> x + d moves link6 by exactly (d, 0, 0), orientation kept."""
    rng = np.random.default_rng(SEED + 1)
    context = rail_puma.CreateDefaultContext()
    link6 = rail_puma.GetFrameByName("link6")
    for _ in range(N_CONFIGS):
        q = np.concatenate([[rng.uniform(-1.0, 1.0)], random_arm_q(rng)])
        d = rng.uniform(-0.5, 0.5)
        rail_puma.SetPositions(context, q)
        X0 = link6.CalcPoseInWorld(context)
        q[0] += d
        rail_puma.SetPositions(context, q)
        X1 = link6.CalcPoseInWorld(context)
        assert_allclose(X1.translation() - X0.translation(), [d, 0.0, 0.0], rtol=0, atol=1e-12)
        assert_allclose(X1.rotation().matrix(), X0.rotation().matrix(), rtol=0, atol=1e-14)


def test_rail_in_the_cell_stands_the_puma_as_on_the_xr4000_default_pose():
    """With the rail welded at y = -0.72 (in code), the PUMA at (x, q_arm) has link6
    exactly where the XR4000's PUMA has it at (x, -0.72, pi/2, q_arm): same reach over the
    canopy."""
    rail_plant = MultibodyPlant(time_step=0.0)
    parser = strict_parser(rail_plant)
    rail = add_welded_rail(parser, X_W_RAIL_IN_CANOPY_CELL)
    arm = add_model(parser, "puma560.sdf")
    rail_plant.WeldFrames(
        rail_plant.GetFrameByName("deck", rail), rail_plant.GetFrameByName("base_link", arm)
    )
    rail_plant.Finalize()
    xr_plant = MultibodyPlant(time_step=0.0)
    parser = strict_parser(xr_plant)
    base = add_model(parser, "nomad_xr4000.sdf")
    arm = add_model(parser, "puma560.sdf")
    xr_plant.WeldFrames(
        xr_plant.GetFrameByName("deck", base), xr_plant.GetFrameByName("base_link", arm)
    )
    xr_plant.Finalize()
    rng = np.random.default_rng(SEED + 2)
    rail_context, xr_context = rail_plant.CreateDefaultContext(), xr_plant.CreateDefaultContext()
    for _ in range(5):
        x, q_arm = rng.uniform(*RAIL_TRAVEL), random_arm_q(rng)
        rail_plant.SetPositions(rail_context, np.concatenate([[x], q_arm]))
        xr_plant.SetPositions(
            xr_context, np.concatenate([[x, RAIL_Y_IN_CANOPY_CELL, XR4000_DEFAULT_THETA], q_arm])
        )
        X_rail = rail_plant.GetFrameByName("link6").CalcPoseInWorld(rail_context)
        X_xr = xr_plant.GetFrameByName("link6").CalcPoseInWorld(xr_context)
        assert_allclose(X_rail.GetAsMatrix4(), X_xr.GetAsMatrix4(), rtol=0, atol=1e-12)


def world_aabb(inspector, X_WB: RigidTransform, geometry):
    """Axis-aligned (lower, upper) corners in world of a Box or Ellipsoid geometry."""
    shape = inspector.GetShape(geometry)
    if isinstance(shape, Box):
        half = np.array(shape.size()) / 2
    elif isinstance(shape, Ellipsoid):
        half = np.array([shape.a(), shape.b(), shape.c()])
    else:
        pytest.fail(f"unexpected shape {shape} in {inspector.GetName(geometry)}")
    X_WG = X_WB @ inspector.GetPoseInFrame(geometry)
    extent = np.abs(X_WG.rotation().matrix()) @ half
    return X_WG.translation() - extent, X_WG.translation() + extent


def test_rail_beside_the_canopy_clears_it_over_the_whole_travel():
    """In the canopy scene with the rail welded at y = -0.72: no box drawn on the rail or carriage
    overlaps any canopy geometry (dome, frame rail, stand; visual or collision) at any x in the
    travel, with 0.10 m to spare, and the rail adds no collision geometry."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    parser = strict_parser(plant)
    ProcessModelDirectives(
        LoadModelDirectives(parser.package_map().ResolveUrl(models.SCENES["canopy"])),
        parser,
    )
    rail = add_welded_rail(parser, X_W_RAIL_IN_CANOPY_CELL)
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    context = plant.CreateDefaultContext()
    canopy_body = plant.GetBodyByName("canopy")
    X_WC = plant.EvalBodyPoseInWorld(context, canopy_body)
    canopy_geometries = plant.GetVisualGeometriesForBody(
        canopy_body
    ) + plant.GetCollisionGeometriesForBody(canopy_body)
    canopy_boxes = [world_aabb(inspector, X_WC, g) for g in canopy_geometries]
    assert len(canopy_boxes) == 4  # dome, frame rail, stand; dome collision
    rail_bodies = [plant.get_body(i) for i in plant.GetBodyIndices(rail)]
    assert {b.name() for b in rail_bodies} == {"rail", "carriage"}
    margin = 0.10
    for x in np.linspace(*RAIL_TRAVEL, 7):
        plant.SetPositions(context, rail, [x])
        for body in rail_bodies:
            assert plant.GetCollisionGeometriesForBody(body) == []
            X_WB = plant.EvalBodyPoseInWorld(context, body)
            for geometry in plant.GetVisualGeometriesForBody(body):
                lo, hi = world_aabb(inspector, X_WB, geometry)
                for c_lo, c_hi in canopy_boxes:
                    gap = np.max(np.maximum(c_lo - hi, lo - c_hi))
                    assert gap >= margin - 1e-12, (x, inspector.GetName(geometry))


# --- The torso lift. -------------------------------------------------------------------------


def test_torso_lift_joint_limits_masses_and_actuator():
    """torso: prismatic lift_base -> lift_carriage along +z, [0, 0.4] m, 0.1 m/s, one actuator
    of 2000 N; lift_base 5 kg, lift_carriage 10 kg; `top` 0.30 m above `bottom` at torso = 0."""
    plant = MultibodyPlant(time_step=0.0)
    add_model(strict_parser(plant), "torso_lift.sdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("bottom"))
    plant.Finalize()
    torso = plant.GetJointByName("torso")
    assert isinstance(torso, PrismaticJoint)
    assert torso.parent_body().name() == "lift_base"
    assert torso.child_body().name() == "lift_carriage"
    assert plant.num_positions() == 1
    assert_allclose(plant.GetPositionLowerLimits(), [TORSO_TRAVEL[0]], atol=0)
    assert_allclose(plant.GetPositionUpperLimits(), [TORSO_TRAVEL[1]], atol=0)
    assert_allclose(plant.GetVelocityUpperLimits(), [TORSO_SPEED], atol=0)
    assert plant.num_actuators() == 1
    (index,) = plant.GetJointActuatorIndices()
    assert plant.get_joint_actuator(index).joint().name() == "torso"
    assert plant.get_joint_actuator(index).effort_limit() == TORSO_EFFORT
    assert plant.GetBodyByName("lift_base").default_mass() == LIFT_BASE_MASS
    assert plant.GetBodyByName("lift_carriage").default_mass() == LIFT_CARRIAGE_MASS
    assert plant.GetFrameByName("bottom").body().name() == "lift_base"
    assert plant.GetFrameByName("top").body().name() == "lift_carriage"
    context = plant.CreateDefaultContext()
    for z in (0.0, 0.25, TORSO_TRAVEL[1]):
        plant.SetPositions(context, [z])
        X = plant.CalcRelativeTransform(
            context, plant.GetFrameByName("bottom"), plant.GetFrameByName("top")
        )
        expected = RigidTransform([0.0, 0.0, LIFT_COLLAPSED_HEIGHT + z])
        assert_allclose(X.GetAsMatrix4(), expected.GetAsMatrix4(), atol=1e-15)


def test_torso_robot_q_follows_the_tree_not_the_model_order(torso_robot):
    """The lift is added after the PUMA, yet Drake 1.58 numbers positions along the kinematic
    tree: q = v = [x, y, theta, torso, joint1..joint6] (torso at 3, not 9), while the
    actuators keep the order they were added: u = [x, y, theta, joint1..joint6, torso]. So
    code must map joints to q and u by name (or by the actuation matrix), never assume that
    a joint's q index is its actuator's index."""
    assert torso_robot.num_positions() == 10
    assert torso_robot.num_velocities() == 10
    q_order = ["x", "y", "theta", "torso", *ARM_JOINTS]
    for index, name in enumerate(q_order):
        joint = torso_robot.GetJointByName(name)
        assert joint.position_start() == index, name
        assert joint.velocity_start() == index, name
    actuators = [torso_robot.get_joint_actuator(i) for i in torso_robot.GetJointActuatorIndices()]
    u_order = ["x", "y", "theta", *ARM_JOINTS, "torso"]
    assert [a.joint().name() for a in actuators] == u_order
    assert [a.input_start() for a in actuators] == list(range(10))
    B = torso_robot.MakeActuationMatrix()  # v = B u
    expected = np.zeros((10, 10))
    for u_index, name in enumerate(u_order):
        expected[q_order.index(name), u_index] = 1.0
    assert_allclose(B, expected, atol=0)


def test_moving_torso_by_d_raises_link6_by_d(torso_robot):
    """FK: at a random pose, torso -> torso + d moves link6 by exactly (0, 0, d)."""
    rng = np.random.default_rng(SEED + 3)
    context = torso_robot.CreateDefaultContext()
    link6 = torso_robot.GetFrameByName("link6")
    torso = torso_robot.GetJointByName("torso").position_start()
    for _ in range(N_CONFIGS):
        q = random_torso_robot_q(rng)
        q[torso] = rng.uniform(0.0, 0.2)
        d = rng.uniform(0.0, 0.2)
        torso_robot.SetPositions(context, q)
        X0 = link6.CalcPoseInWorld(context)
        q[torso] += d
        torso_robot.SetPositions(context, q)
        X1 = link6.CalcPoseInWorld(context)
        assert_allclose(X1.translation() - X0.translation(), [0.0, 0.0, d], rtol=0, atol=1e-12)
        assert_allclose(X1.rotation().matrix(), X0.rotation().matrix(), rtol=0, atol=1e-14)


def test_torso_robot_puma_base_is_deck_plus_lift_height(torso_robot):
    """base_link is at (x, y, 0.35 + 0.30 + torso), turned by theta."""
    rng = np.random.default_rng(SEED + 4)
    context = torso_robot.CreateDefaultContext()
    for _ in range(5):
        q = random_torso_robot_q(rng)
        torso_robot.SetPositions(context, q)
        x, y, theta, z = q[:4]
        X_W0 = torso_robot.GetFrameByName("base_link").CalcPoseInWorld(context)
        expected = RigidTransform(
            RotationMatrix.MakeZRotation(theta), [x, y, DECK_HEIGHT + LIFT_COLLAPSED_HEIGHT + z]
        )
        assert_allclose(X_W0.GetAsMatrix4(), expected.GetAsMatrix4(), atol=1e-14)


def random_torso_robot_q(rng: np.random.Generator) -> np.ndarray:
    """q = [x, y, theta, torso, q1..q6] (the tree order the test above checks)."""
    base = rng.uniform([-2.0, -2.0, -math.pi], [2.0, 2.0, math.pi])
    return np.concatenate([base, [rng.uniform(*TORSO_TRAVEL)], random_arm_q(rng)])


def random_rail_puma_q(rng: np.random.Generator) -> np.ndarray:
    return np.concatenate([[rng.uniform(*RAIL_TRAVEL)], random_arm_q(rng)])


@pytest.mark.parametrize("which", ["rail_puma", "torso_robot"])
def test_mass_matrix_is_spd_and_carries_the_stated_masses(which, rail_puma, torso_robot):
    """M(q) is symmetric positive definite at random q; its prismatic diagonal entries are the
    masses they carry: rail x-x = carriage + PUMA; torso-torso = lift carriage + PUMA and
    XR4000 x-x = chassis + lift + PUMA, at every q."""
    plant = {"rail_puma": rail_puma, "torso_robot": torso_robot}[which]
    sample = {"rail_puma": random_rail_puma_q, "torso_robot": random_torso_robot_q}[which]
    rng = np.random.default_rng(SEED + 5)
    context = plant.CreateDefaultContext()
    for _ in range(N_CONFIGS):
        plant.SetPositions(context, sample(rng))
        M = plant.CalcMassMatrix(context)
        assert_allclose(M, M.T, rtol=0, atol=1e-12)
        assert np.linalg.eigvalsh(M).min() > 1e-4
        if which == "rail_puma":
            assert M[0, 0] == pytest.approx(CARRIAGE_MASS + PUMA_MASS, abs=1e-9)
        else:
            lift = LIFT_BASE_MASS + LIFT_CARRIAGE_MASS
            assert M[3, 3] == pytest.approx(LIFT_CARRIAGE_MASS + PUMA_MASS, abs=1e-9)
            assert M[0, 0] == pytest.approx(XR4000_MASS + lift + PUMA_MASS, abs=1e-9)
            assert M[1, 1] == pytest.approx(XR4000_MASS + lift + PUMA_MASS, abs=1e-9)
