"""The controllers on every robot of the package, and on a test robot whose velocity-controlled
joints are not the first of q.

What the OSF guarantees whatever the robot (paper eq. 1, 3, 7; SPEC section 2): J Jbar = I;
null-space torques cause no task acceleration; with no error Gamma is gravity; a position
error gives the unit-mass PD task acceleration; the locked-base law is the torque joints'
OSF alone; the velocity law realises the commanded twist and moves a posture only in the
null space. The compiled kernel equals the numpy reference on each robot. The joint split's
bad inputs are one-line errors.
"""

import dataclasses
import zlib
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    JacobianWrtVariable,
    JointIndex,
    RevoluteJoint,
    SpatialInertia,
    UnitInertia,
)

from mobile_osf import models
from mobile_osf.controllers.controller_plant import ControllerPlant
from mobile_osf.controllers.layouts import TaskReferenceValue, osf_tick_layout, posture_layout
from mobile_osf.controllers.null_space_velocity_controller import (
    NullSpaceVelocityController,
    VelocityControllerConfig,
)
from mobile_osf.controllers.osf import osf_terms
from mobile_osf.controllers.osf_torque_controller import (
    FrictionCompensationConfig,
    OsfGains,
    OsfTorqueController,
    diagnostic_names,
)
from mobile_osf.diagrams.experiment import make_experiment
from mobile_osf.diagrams.run import build_scenario
from mobile_osf.diagrams.scenario import ScenarioError, load_scenario
from mobile_osf.diagrams.station import controller_plant_of

TOL = 1e-10


def _waist_torso_robot() -> ControllerPlant:
    """The XR4000 (x, y, theta: velocity), a torque-controlled waist (revolute z), a
    velocity-controlled torso lift (models/torso_lift.sdf) and the PUMA on it:
    q = [x, y, theta, waist, torso, q1..q6], the velocity joints at 0, 1, 2 and 4."""
    plant = MultibodyPlant(time_step=0.0)
    parser = Parser(plant)
    models.configure_parser(parser)
    (base,) = parser.AddModels(url=models.package_url("nomad_xr4000.sdf"))
    waist_instance = plant.AddModelInstance("waist")
    waist = plant.AddRigidBody(
        "waist",
        waist_instance,
        SpatialInertia(8.0, np.zeros(3), UnitInertia.SolidCylinder(0.12, 0.1, [0, 0, 1])),
    )
    joint = plant.AddJoint(
        RevoluteJoint(
            "waist", plant.GetFrameByName("deck", base), waist.body_frame(), [0.0, 0.0, 1.0]
        )
    )
    plant.AddJointActuator("waist", joint, effort_limit=300.0)
    (lift,) = parser.AddModels(url=models.package_url("torso_lift.sdf"))
    (arm,) = parser.AddModels(url=models.package_url("puma560.sdf"))
    (tool,) = parser.AddModels(url=models.package_url("polishing_tool.sdf"))
    plant.WeldFrames(waist.body_frame(), plant.GetFrameByName("bottom", lift))
    plant.WeldFrames(plant.GetFrameByName("top", lift), plant.GetFrameByName("base_link", arm))
    plant.WeldFrames(
        plant.GetFrameByName("link6", arm), plant.GetBodyByName("tool", tool).body_frame()
    )
    plant.Finalize()
    context = plant.CreateDefaultContext()
    return ControllerPlant(
        plant=plant,
        context=context,
        tool_tip=plant.GetFrameByName("tool_tip", tool),
        velocity_joints=("x", "y", "theta", "torso"),
        torque_joints=("waist", *(f"joint{i}" for i in range(1, 7))),
        friction=None,
    )


def _robot_plant(robot: models.RobotDescription) -> ControllerPlant:
    plant = MultibodyPlant(time_step=0.0)
    models.add_robot(plant, Parser(plant), robot)
    plant.Finalize()
    return controller_plant_of(plant, plant.CreateDefaultContext(), robot)


def _waist_torso_shuffled() -> ControllerPlant:
    """The waist-torso robot with both joint lists out of q's order: the commands follow the
    lists' order, not q's (base_velocity = [torso, theta, x, y], arm_torque = [joint3,
    waist, ...])."""
    robot = _waist_torso_robot()
    return ControllerPlant(
        plant=robot.plant,
        context=robot.context,
        tool_tip=robot.tool_tip,
        velocity_joints=("torso", "theta", "x", "y"),
        torque_joints=("joint3", "waist", "joint1", "joint2", "joint6", "joint5", "joint4"),
        friction=None,
    )


ROBOTS = {name: (lambda r=robot: _robot_plant(r)) for name, robot in models.ROBOTS.items()}
ROBOTS["waist_torso_test"] = _waist_torso_robot
ROBOTS["waist_torso_shuffled"] = _waist_torso_shuffled


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request) -> ControllerPlant:
    return ROBOTS[request.param]()


def _random_state(robot: ControllerPlant, rng) -> np.ndarray:
    """A random [q; v] with every limited joint inside its limits by 0.2 (rad or m) or more."""
    plant = robot.plant
    low = np.maximum(plant.GetPositionLowerLimits(), -2.5)
    high = np.minimum(plant.GetPositionUpperLimits(), 2.5)
    margin = np.minimum(0.2, 0.25 * (high - low))
    q = rng.uniform(low + margin, high - margin)
    v = 0.2 * rng.standard_normal(robot.num_joints)
    return np.concatenate([q, v])


def _regular_state(robot: ControllerPlant, rng, *, still: bool = False) -> np.ndarray:
    """A random state (as :func:`_random_state`) away from every singularity: the smallest
    length-scaled eigenvalue of J A^-1 J^T above the default floor (1e-3) by 2x, so that the
    law is the exact OSF there (N a projector, Lambda unbounded by the floor)."""
    gains = OsfGains()
    for _ in range(200):
        x = _random_state(robot, rng)
        if still:
            x[robot.num_joints :] = 0.0
        M, J, *_ = _dynamics(robot, x)
        terms = osf_terms(M, J, eig_floor=gains.eig_floor, length_m=gains.task_length_m)
        if terms.eigenvalues[0] > 2 * gains.eig_floor:
            return x
    raise AssertionError(f"no regular pose of {robot.torque_joints} in 200 draws")


def _dynamics(robot: ControllerPlant, x):
    plant, ctx = robot.plant, robot.context.Clone()
    plant.SetPositionsAndVelocities(ctx, x)
    world = plant.world_frame()
    M = plant.CalcMassMatrix(ctx)
    J = plant.CalcJacobianSpatialVelocity(
        ctx, JacobianWrtVariable.kV, robot.tool_tip, np.zeros(3), world, world
    )
    Jdot_v = plant.CalcBiasSpatialAcceleration(
        ctx, JacobianWrtVariable.kV, robot.tool_tip, np.zeros(3), world, world
    ).get_coeffs()
    damping = np.zeros(robot.num_joints)
    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        if joint.num_velocities() == 1:
            damping[joint.velocity_start()] = joint.GetDampingVector(ctx)[0]
    b = plant.CalcBiasTerm(ctx) + damping * x[robot.num_joints :]
    g = -plant.CalcGravityGeneralizedForces(ctx)
    X = plant.CalcRelativeTransform(ctx, world, robot.tool_tip)
    return M, J, Jdot_v, b, g, X


def _gains(**fields) -> OsfGains:
    # The law in one tick: no rate limit (the first tick starts from zero torque), no ramp,
    # no debounce, no cap on the approach.
    return OsfGains(
        torque_rise_s=0.0, force_ramp_s=0.0, contact_debounce_s=0.0, approach_accel_mps2=0.0,
        **fields,
    )  # fmt: skip


def _tick(dut, x, ref, posture=None, wrench=None):
    ctx = dut.CreateDefaultContext()
    dut.GetInputPort("state").FixValue(ctx, x)
    dut.GetInputPort("wrench").FixValue(ctx, np.zeros(6) if wrench is None else wrench)
    dut.GetInputPort("task_reference").FixValue(ctx, ref.pack())
    if posture is not None:
        dut.GetInputPort("posture_reference").FixValue(ctx, posture)
    ctx.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(ctx))
    return {
        name: dut.GetOutputPort(name).Eval(ctx).copy()
        for name in ("arm_torque", "full_torque", "diagnostics", "osf_tick")
    }


def _posture(robot, q_d, k, v_d=None):
    layout = posture_layout(robot.num_joints)
    s = layout.slices()
    vector = np.zeros(layout.size())
    vector[s["q_d"]] = q_d
    vector[s["k"]] = k
    if v_d is not None:
        vector[s["v_d"]] = v_d
    return vector


@pytest.mark.parametrize("compiled", [False, True])
def test_ports_and_layouts_are_sized_by_the_robot(robot, compiled):
    """Every port of both controllers is sized from the robot: 2n state, 3n posture, one
    torque and one saturation flag per torque joint, one base command per velocity joint."""
    n, na, nb = robot.num_joints, robot.num_torque_joints, robot.num_velocity_joints
    torque = OsfTorqueController(robot, compiled=compiled)
    assert torque.GetInputPort("state").size() == 2 * n
    assert torque.GetInputPort("posture_reference").size() == 3 * n
    assert torque.GetInputPort("joint_velocity_command").size() == n
    assert torque.GetOutputPort("arm_torque").size() == na
    assert torque.GetOutputPort("full_torque").size() == n
    assert torque.GetOutputPort("osf_tick").size() == n + 18 + 12 * n + n * n
    names = torque.diagnostic_names
    assert torque.GetOutputPort("diagnostics").size() == len(names)
    assert [name for name in names if name.startswith("sat")] == [
        f"sat{i}" for i in range(1, na + 1)
    ]
    velocity = NullSpaceVelocityController(robot)
    assert velocity.GetInputPort("state").size() == 2 * n
    assert velocity.GetInputPort("osf_tick").size() == torque.GetOutputPort("osf_tick").size()
    assert velocity.GetOutputPort("base_velocity").size() == nb
    assert velocity.GetOutputPort("joint_velocity").size() == n


@pytest.mark.parametrize("seed", [0, 1])
def test_zero_error_gives_gravity_and_jbar_is_a_right_inverse(robot, seed):
    """At rest on the reference Gamma is the model's gravity, the arm torque its torque
    joints' share; the tick's J Jbar = I and J N = 0 (away from the singularity floor)."""
    rng = np.random.default_rng(seed)
    x = _regular_state(robot, rng, still=True)
    M, J, _, _, g, X = _dynamics(robot, x)
    out = _tick(OsfTorqueController(robot, _gains()), x, _hold(X))
    np.testing.assert_allclose(out["full_torque"], g, atol=1e-9)
    np.testing.assert_allclose(out["arm_torque"], g[robot.torque_indices], atol=1e-9)
    n = robot.num_joints
    s = _tick_slices(n)
    Jbar = out["osf_tick"][s["Jbar"]].reshape(n, 6)
    N = out["osf_tick"][s["N"]].reshape(n, n)
    assert out["diagnostics"][list(_names(robot)).index("floored")] == 0
    np.testing.assert_allclose(J @ Jbar, np.eye(6), atol=1e-8)
    np.testing.assert_allclose(J @ N, 0.0, atol=1e-8)
    gains = _gains()
    terms = osf_terms(M, J, eig_floor=gains.eig_floor, length_m=gains.task_length_m)
    np.testing.assert_allclose(Jbar, terms.Jbar, rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_position_error_gives_the_unit_mass_pd_task_acceleration(robot, seed):
    """With the full model, J qddot + Jdot v caused by Gamma is the PD command -kv V - kp e."""
    rng = np.random.default_rng(100 + seed)
    x = _regular_state(robot, rng)
    x[robot.num_joints :] *= 0.1  # slow enough that F* is not clipped
    M, J, Jdot_v, b, g, X = _dynamics(robot, x)
    offset = np.zeros(3)
    offset[seed] = 0.01
    ref = _hold(X, offset)
    gains = _gains()
    out = _tick(OsfTorqueController(robot, gains), x, ref)
    diag = dict(zip(_names(robot), out["diagnostics"], strict=True))
    # The law is the PD only where neither bound acts (the floor near a singularity, the
    # clip on large errors).
    assert diag["accel_clipped"] == 0 and diag["floored"] == 0
    qddot = np.linalg.solve(M, out["full_torque"] - b - g)
    expected = -gains.kv * (J @ x[robot.num_joints :]) - gains.kp * np.r_[0, 0, 0, offset]
    np.testing.assert_allclose(J @ qddot + Jdot_v, expected, atol=1e-6)


def test_null_space_torques_cause_no_task_acceleration(robot):
    """A posture pulling on every joint changes Gamma, not the task acceleration."""
    rng = np.random.default_rng(7)
    x = _regular_state(robot, rng, still=True)
    M, J, Jdot_v, b, g, X = _dynamics(robot, x)
    q = x[: robot.num_joints]
    posture = _posture(robot, q + 0.3, np.ones(robot.num_joints))
    out = _tick(OsfTorqueController(robot, _gains()), x, _hold(X), posture=posture)
    gamma = out["full_torque"]
    assert np.linalg.norm(gamma - g) > 1.0
    np.testing.assert_allclose(J @ np.linalg.solve(M, gamma - b - g) + Jdot_v, 0.0, atol=1e-8)
    # The velocity-controlled joints take no torque: none of it is theirs to apply.
    np.testing.assert_allclose(
        out["arm_torque"],
        np.clip(
            gamma[robot.torque_indices], -robot.effort_limits, robot.effort_limits
        ),  # fmt: skip
        atol=1e-12,
    )


@pytest.mark.parametrize("compiled", [False, True])
def test_a_posture_on_the_velocity_joints_does_not_reach_the_torques(robot, compiled):
    """The velocity joints keep only their gravity in Gamma0: a posture pulling on them
    (weights, targets, feed-forward) changes no torque at all, their joint damping (5 N m
    s/rad here, on a moving state) none either; the same posture on the torque joints
    does."""
    rng = np.random.default_rng(21)
    x = _regular_state(robot, rng)
    n = robot.num_joints
    _, _, _, _, _, X = _dynamics(robot, x)
    base, arm = robot.velocity_indices, robot.torque_indices
    k = np.zeros(n)
    k[arm] = 1.0
    q_d = x[:n] + rng.normal(0.0, 0.2, n)
    v_d = rng.normal(0.0, 0.1, n)
    dut = OsfTorqueController(robot, _gains(null_damping=5.0), compiled=compiled)
    plain = _tick(dut, x, _hold(X, np.array([0.01, 0.0, 0.0])), _posture(robot, q_d, k, v_d))
    k_base = k.copy()
    k_base[base] = 3.0
    q_d_base, v_d_base = q_d.copy(), v_d.copy()
    q_d_base[base] += 0.3
    v_d_base[base] += 0.2  # the damping's reference on the velocity joints moves too
    pulled = _tick(dut, x, _hold(X, np.array([0.01, 0.0, 0.0])),
                   _posture(robot, q_d_base, k_base, v_d_base))  # fmt: skip
    np.testing.assert_array_equal(pulled["full_torque"], plain["full_torque"])
    k_arm = k.copy()
    k_arm[arm] = 3.0
    arm_pulled = _tick(dut, x, _hold(X, np.array([0.01, 0.0, 0.0])),
                       _posture(robot, q_d, k_arm, v_d))  # fmt: skip
    assert np.abs(arm_pulled["arm_torque"] - plain["arm_torque"]).max() > 1e-3


def test_the_locked_base_law_is_the_torque_joints_osf_alone(robot):
    """base_locked: the law runs on the torque joints alone; with the velocity joints held,
    the torque joints' task acceleration is the PD command, the velocity joints get none."""
    rng = np.random.default_rng(11)
    x = _regular_state(robot, rng, still=True)
    M, J, Jdot_v, b, g, X = _dynamics(robot, x)
    arm = robot.torque_indices
    offset = np.array([0.0, 0.01, 0.0])
    gains = _gains()
    out = _tick(OsfTorqueController(robot, gains, base_locked=True), x, _hold(X, offset))
    gamma = out["full_torque"]
    block = np.ix_(arm, arm)
    qddot = np.linalg.solve(M[block], gamma[arm] - b[arm] - g[arm])
    np.testing.assert_allclose(J[:, arm] @ qddot + Jdot_v, -gains.kp * np.r_[0, 0, 0, offset],
                               atol=1e-6)  # fmt: skip
    np.testing.assert_array_equal(gamma[robot.velocity_indices], 0.0)


def test_the_velocity_law_realises_the_twist_and_moves_the_posture_in_the_null_space(robot):
    """dq = Jbar dx + N dq0: J dq is the commanded twist whatever the posture; a posture
    alone gives J dq = 0; base_velocity is dq on the velocity joints, in their order."""
    rng = np.random.default_rng(3)
    x = _regular_state(robot, rng)
    n = robot.num_joints
    q = x[:n]
    _, J, _, _, _, X = _dynamics(robot, x)
    dut = NullSpaceVelocityController(robot, VelocityControllerConfig())
    twist = np.array([0.1, -0.2, 0.05, 0.03, -0.04, 0.02])
    k = np.zeros(n)
    k[robot.velocity_indices] = 2.0
    posture = _posture(robot, q + 0.2, k)
    for V_WD, expected in ((twist, twist), (np.zeros(6), np.zeros(6))):
        ref = TaskReferenceValue(
            p_WD=X.translation(), R_WD=X.rotation().matrix(), V_WD=V_WD, A_WD=np.zeros(6),
            position_mask_W=np.ones(3), wrench_d_F=np.zeros(6), motion_mask_F=np.ones(6),
            task_frame_is_tool=False,
        )  # fmt: skip
        ctx = dut.CreateDefaultContext()
        dut.GetInputPort("state").FixValue(ctx, x)
        dut.GetInputPort("task_reference").FixValue(ctx, ref.pack())
        dut.GetInputPort("posture_reference").FixValue(ctx, posture)
        ctx.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(ctx))
        dq = dut.GetOutputPort("joint_velocity").Eval(ctx)
        np.testing.assert_allclose(J @ dq, expected, atol=1e-9)
        np.testing.assert_array_equal(
            dut.GetOutputPort("base_velocity").Eval(ctx), dq[robot.velocity_indices]
        )
    assert np.abs(dq[robot.velocity_indices]).max() > 1e-3  # the posture moved the base


@pytest.mark.parametrize("base_locked", [False, True, "torque"])
def test_the_compiled_kernel_equals_the_numpy_reference(robot, base_locked):
    """Random ticks (in and out of contact, a posture, saturation likely with large
    errors), every output and state group to 1e-10 relative."""
    pair = [
        OsfTorqueController(
            robot,
            OsfGains(joint_limit_margin_rad=0.3, joint_limit_stiffness=50.0),
            base_locked=base_locked is True,
            base_torque=base_locked == "torque",
            friction_compensation=FrictionCompensationConfig(
                joint=robot.friction is not None, surface=True
            ),
            compiled=compiled,
        )
        for compiled in (False, True)
    ]
    rng = np.random.default_rng(zlib.crc32(f"{robot.torque_joints} {base_locked}".encode()))
    n = robot.num_joints
    seen_contact = set()
    for case in range(30):
        x = _random_state(robot, rng)
        _, _, _, _, _, X = _dynamics(robot, x)
        polishing = rng.random() < 0.6
        tilt = RollPitchYaw(rng.normal(0, 0.1, 3)).ToRotationMatrix().matrix()
        ref = TaskReferenceValue(
            p_WD=X.translation() + rng.normal(0, 0.02, 3),
            R_WD=X.rotation().matrix() @ tilt,
            V_WD=rng.normal(0, 0.05, 6), A_WD=rng.normal(0, 0.1, 6),
            position_mask_W=np.array([1.0, 1.0, 0.0 if polishing else 1.0]),
            wrench_d_F=np.array([0, 0, 0, 0, 0, 10.0]) if polishing else np.zeros(6),
            motion_mask_F=np.array([0, 0, 1, 1, 1, 0.0]) if polishing else np.ones(6),
            task_frame_is_tool=polishing,
        )  # fmt: skip
        wrench = np.r_[rng.normal(0, 0.3, 3), rng.normal(0, 2, 2), rng.uniform(0, 20)]
        posture = _posture(robot, x[:n] + rng.normal(0, 0.2, n), rng.uniform(0, 2, n),
                           rng.normal(0, 0.05, n))  # fmt: skip
        command = rng.normal(0, 0.1, n)
        in_contact = rng.random() < 0.5
        outputs = []
        for dut in pair:
            ctx = dut.CreateDefaultContext()
            dut.GetInputPort("state").FixValue(ctx, x)
            dut.GetInputPort("wrench").FixValue(ctx, wrench)
            dut.GetInputPort("task_reference").FixValue(ctx, ref.pack())
            dut.GetInputPort("posture_reference").FixValue(ctx, posture)
            dut.GetInputPort("joint_velocity_command").FixValue(ctx, command)
            if in_contact:
                dut.set_in_contact(ctx, 1.0)
            update = dut.EvalUniquePeriodicDiscreteUpdate(ctx)
            outputs.append(
                [update.get_vector(i).CopyToVector() for i in range(update.num_groups())]
            )
        for group, (reference, compiled) in enumerate(zip(*outputs, strict=True)):
            bound = TOL * np.maximum(1.0, np.abs(reference))
            assert np.all(np.abs(compiled - reference) <= bound), (case, group)
        seen_contact.add(outputs[0][1][list(pair[0].diagnostic_names).index("in_contact")])
    assert seen_contact == {0.0, 1.0}


def _hold(X, offset=None):
    p = X.translation() - (np.zeros(3) if offset is None else offset)
    return TaskReferenceValue.hold(p, X.rotation().matrix())


def _tick_slices(n):
    return osf_tick_layout(n).slices()


def _names(robot):
    return diagnostic_names(robot.num_torque_joints)


def test_a_split_listed_out_of_q_order_commands_in_the_lists_order():
    """The shuffled waist-torso robot: the indices follow the names' order (not q's), and
    arm_torque[i] is Gamma of torque_joints[i] clipped at that joint's own effort limit."""
    robot = _waist_torso_shuffled()
    plant = robot.plant
    start = {n: plant.GetJointByName(n).velocity_start() for n in robot.torque_joints}
    assert robot.torque_indices.tolist() == [start[n] for n in robot.torque_joints]
    assert robot.velocity_indices.tolist() == [
        plant.GetJointByName(n).velocity_start() for n in robot.velocity_joints
    ]
    assert robot.velocity_indices.tolist() == [4, 2, 0, 1]
    limits = [plant.GetJointActuatorByName(n).effort_limit() for n in robot.torque_joints]
    np.testing.assert_array_equal(robot.effort_limits, limits)
    rng = np.random.default_rng(5)
    x = _regular_state(robot, rng)
    _, _, _, _, _, X = _dynamics(robot, x)
    for compiled in (False, True):
        out = _tick(OsfTorqueController(robot, _gains(), compiled=compiled), x,
                    _hold(X, np.array([0.05, -0.05, 0.05])))  # fmt: skip
        gamma = out["full_torque"][robot.torque_indices]
        np.testing.assert_allclose(out["arm_torque"], np.clip(gamma, -robot.effort_limits,
                                   robot.effort_limits), rtol=0, atol=1e-12)  # fmt: skip
        assert len(set(np.round(np.abs(out["arm_torque"]), 6))) == len(limits)


def test_the_test_robots_velocity_joints_are_not_first_in_q():
    """The waist-torso robot's split is what it is for: velocity joints at 0, 1, 2, 4."""
    robot = _waist_torso_robot()
    assert robot.velocity_indices.tolist() == [0, 1, 2, 4]
    assert robot.torque_indices.tolist() == [3, 5, 6, 7, 8, 9, 10]


# --- The joint split's bad input ----------------------------------------------------------


def _puma_plant():
    plant = MultibodyPlant(time_step=0.0)
    models.add_robot(plant, Parser(plant), models.PUMA_XR4000)
    plant.Finalize()
    return plant


@pytest.mark.parametrize(
    "change, message",
    [
        ({"velocity_joints": ("x", "y", "yaw")}, "velocity_joints: no joint named 'yaw'"),
        (
            {"torque_joints": ("x",) + tuple(f"joint{i}" for i in range(1, 7))},
            "joint 'x' is in both velocity_joints and torque_joints",
        ),  # fmt: skip
        ({"velocity_joints": ("x", "y")}, "joint 'theta' is in neither"),
        (
            {"velocity_joints": ("x", "y", "theta", "x")},
            "velocity_joints: joint 'x' is named twice",
        ),
        ({"torque_joints": ()}, "joint 'joint1' is in neither"),
    ],
)
def test_a_bad_joint_split_is_a_one_line_error(change, message):
    plant = _puma_plant()
    fields = {
        "plant": plant,
        "context": plant.CreateDefaultContext(),
        "tool_tip": plant.GetFrameByName("tool_tip"),
        **change,
    }
    with pytest.raises(ValueError, match=message) as error:
        ControllerPlant(**fields)
    assert "\n" not in str(error.value)


def test_an_operational_frame_not_on_the_robot_is_a_one_line_error():
    plant, other = _puma_plant(), _puma_plant()
    with pytest.raises(ValueError, match="tool_tip: frame 'tool_tip' is not a frame of the "
                       "controller plant") as error:  # fmt: skip
        ControllerPlant(plant, plant.CreateDefaultContext(), other.GetFrameByName("tool_tip"))
    assert "\n" not in str(error.value)


def test_a_torque_joint_without_an_actuator_is_a_one_line_error():
    plant = MultibodyPlant(time_step=0.0)
    models.add_robot(plant, Parser(plant), models.PUMA_XR4000)
    body = plant.AddRigidBody(
        "pendulum", plant.AddModelInstance("extra"), SpatialInertia.SolidSphereWithMass(1.0, 0.1)
    )
    plant.AddJoint(RevoluteJoint("swing", plant.world_frame(), body.body_frame(), [1.0, 0.0, 0.0]))
    plant.Finalize()
    with pytest.raises(ValueError, match="torque_joints: joint 'swing' has no actuator"):
        ControllerPlant(
            plant,
            plant.CreateDefaultContext(),
            plant.GetFrameByName("tool_tip"),
            torque_joints=(*models.PUMA_XR4000.torque_joints, "swing"),
            friction=None,
        )


def test_a_floating_body_is_refused():
    plant = MultibodyPlant(time_step=0.0)
    models.add_robot(plant, Parser(plant), models.PUMA_XR4000)
    plant.AddRigidBody(
        "loose", plant.AddModelInstance("extra"), SpatialInertia.SolidSphereWithMass(1.0, 0.1)
    )
    plant.Finalize()
    with pytest.raises(ValueError, match="the controllers take 1-DOF joints only"):
        ControllerPlant(plant, plant.CreateDefaultContext(), plant.GetFrameByName("tool_tip"))


def test_the_joint_friction_feed_forward_needs_a_table():
    robot = _waist_torso_robot()
    with pytest.raises(ValueError, match="friction_compensation.joint: the robot has no joint "
                       "friction table"):  # fmt: skip
        OsfTorqueController(robot, friction_compensation=FrictionCompensationConfig(joint=True))


def test_a_robot_description_welds_what_it_names():
    """add_robot refuses a weld to a part not listed before, or to a frame a part lacks."""
    bad = models.RobotDescription(
        name="bad",
        parts=(
            models.Part(
                name="arm", file="puma560.sdf", weld_to="base:deck", weld_frame="base_link"
            ),  # fmt: skip
        ),
        flange="arm:link6",
        velocity_joints=(),
        torque_joints=models.PUMA_XR4000.torque_joints,
        base_body="arm:link1",
        facing_joint="joint1",
    )
    plant = MultibodyPlant(time_step=0.0)
    with pytest.raises(ValueError, match="parts.arm.weld_to: no part 'base' before it"):
        models.add_robot(plant, Parser(plant), bad)
    plant = MultibodyPlant(time_step=0.0)
    flange = models.RobotDescription(**{**models.PUMA_XR4000.__dict__, "flange": "arm:link9"})
    with pytest.raises(ValueError, match="flange: part 'arm' has no frame 'link9'"):
        models.add_robot(plant, Parser(plant), flange)


# --- Robot YAML files (README, "Bringing your own robot") ---------------------------------

README = Path(__file__).resolve().parent.parent / "README.md"


def _readme_robot_yaml() -> str:
    text = README.read_text()
    block = text.split("<!-- robot-yaml -->", 1)[1].split("<!-- /robot-yaml -->", 1)[0]
    return block.split("```yaml", 1)[1].split("```", 1)[0]


def test_the_readmes_robot_yaml_is_the_built_in_rail_robot(tmp_path):
    """The README's example loads and is puma_rail field for field (but its name), and a
    scenario naming the file builds the station and both controllers for q = [x, q1..q6]."""
    path = tmp_path / "my_rail_puma.yaml"
    path.write_text(_readme_robot_yaml())
    robot = models.load_robot(path)
    assert robot.name == "my_rail_puma"
    assert dataclasses.replace(robot, name="puma_rail") == models.PUMA_RAIL
    scenario = build_scenario("polish_sweep_rail", overrides=[f"robot={path}"])
    experiment = make_experiment(scenario)
    torque = experiment.diagram.GetSubsystemByName("osf_torque_controller")
    velocity = experiment.diagram.GetSubsystemByName("null_space_velocity_controller")
    assert torque.GetInputPort("state").size() == 14
    assert velocity.GetOutputPort("base_velocity").size() == 1


@pytest.mark.parametrize(
    "change, message",
    [
        (("parts:", "parts: []\nold_parts:"), "old_parts is not a field"),
        (("name: my_rail_puma", "nam: my_rail_puma"), "nam is not a field"),
        (("weld_frame: rail,", "weld_frame: rail, weld: 1,"), r"parts\[0\].weld is not a field"),
        (('flange: "arm:link6"\n', ""), "flange is missing"),
        (("velocity_joints: [x]", "velocity_joints: x"), "velocity_joints must be a list"),
        (("[0.0, -0.72, 0.0, 0.0, 0.0, 0.0]", "[0.0, -0.72]"), "weld_xyz_rpy must be 6 numbers"),
    ],
)
def test_a_bad_robot_file_is_a_one_line_error_naming_the_field(tmp_path, change, message):
    path = tmp_path / "robot.yaml"
    good = _readme_robot_yaml()
    assert change[0] in good
    path.write_text(good.replace(*change))
    with pytest.raises(ValueError, match=message) as error:
        models.load_robot(path)
    assert "\n" not in str(error.value) and "robot.yaml" in str(error.value)


def test_a_robot_file_that_is_not_a_mapping_is_refused(tmp_path):
    path = tmp_path / "robot.yaml"
    path.write_text("- 1\n")
    with pytest.raises(ValueError, match="must be a mapping"):
        models.load_robot(path)


def test_a_scenario_names_an_unknown_robot_in_one_line():
    with pytest.raises(ScenarioError, match="robot must be one of puma_xr4000, panda_ridgeback"):
        load_scenario(data="robot: kuka\n")


def test_a_joint_vector_of_the_wrong_robot_names_the_robots_joints():
    """The PUMA's 9-joint q0 on the Panda (10 joints) names q0, the count and the joints."""
    with pytest.raises(ScenarioError, match=r"^q0 must be 10 numbers, one per joint of robot "
                       "panda_ridgeback's 10 joints"):  # fmt: skip
        load_scenario(data="robot: panda_ridgeback\n")


def test_a_rail_refuses_the_planar_bases_hardware_by_name():
    with pytest.raises(ScenarioError, match=r"^odometry.enabled needs a planar base \(x, y, "
                       r"theta\); robot puma_rail's base has x"):  # fmt: skip
        build_scenario("polish_sweep_rail", overrides=["odometry.enabled=true"])


@pytest.mark.parametrize(
    "change, message",
    [
        (("puma560.sdf", "puma650.sdf"), r"parts.arm.file: no file '.*puma650.sdf'"),
        (
            ('"base:carriage"', '"base:chassis"'),
            "base_body: part 'base' has no body 'chassis' "
            r"\(its bodies: rail, carriage\)",
        ),  # fmt: skip
        (("facing_joint: joint1", "facing_joint: joint0"), "facing_joint: 'joint0' is not one"),
        (("name: arm", "name: puma"), "parts: a robot needs a part named 'arm'"),
        (
            ('weld_to: "base:deck"', 'weld_to: "base:top"'),
            "parts.arm.weld_to: part 'base' has no frame 'top' \\(its frames: ",
        ),  # fmt: skip
        (("joint5, joint6]", "joint5]"), "joint 'joint6' is in neither"),
        (("friction: puma560", "friction: abb"), "friction: 'abb' is not one of puma560"),
    ],
)
def test_a_robot_that_does_not_build_is_a_one_line_error_naming_the_field(tmp_path, change,
                                                                         message):  # fmt: skip
    """check_robot builds the description: each mistake a user makes in it names its field
    (the scenario prefixes the robot file)."""
    path = tmp_path / "robot.yaml"
    good = _readme_robot_yaml()
    assert change[0] in good
    path.write_text(good.replace(*change))
    with pytest.raises(ValueError, match=message) as error:
        models.check_robot(models.load_robot(path))
    assert "\n" not in str(error.value)
    with pytest.raises(ScenarioError, match=rf"^robot file '.*robot.yaml': {message}"):
        build_scenario("polish_sweep_rail", overrides=[f"robot={path}"])


def test_a_friction_of_none_in_yaml_means_no_table(tmp_path):
    path = tmp_path / "robot.yaml"
    path.write_text(_readme_robot_yaml().replace("friction: puma560", "friction: null"))
    assert models.load_robot(path).friction == ""


@pytest.mark.parametrize("name", ["polish_moving_panda", "polish_sweep_rail"])
def test_the_force_loops_encoder_noise_is_taken_over_the_robots_torque_joints(name):
    """force_loop.encoder_noise_along_axis (the force-loop model's encoder term): the
    quantisation of every torque joint through the tool-z row of J, on the 7-DOF arm and on
    the rail (it used the PUMA's J[:, 3:9])."""
    from mobile_osf.diagrams.encoders import resolution_rad
    from mobile_osf.diagrams.force_loop import encoder_noise_along_axis
    from mobile_osf.diagrams.station import make_controller_plant

    scenario = build_scenario(name)
    model = make_controller_plant(scenario)
    q = np.array(scenario.q0)
    noise = encoder_noise_along_axis(scenario, q)
    _, J, _, _, _, X = _dynamics(model, np.concatenate([q, np.zeros(len(q))]))
    row = (X.rotation().matrix().T @ J[3:, model.torque_indices])[2]
    expected = np.sqrt(np.sum((row * resolution_rad(scenario.encoders)) ** 2) / 12.0)
    assert noise == pytest.approx(expected, rel=1e-12) and 0.0 < noise < 1e-3
