"""OsfTorqueController on the controller's model at fixed states (no simulator)."""

import dataclasses

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable, JointIndex

from mobile_osf.controllers import osf
from mobile_osf.controllers.layouts import PostureReference, TaskReferenceValue
from mobile_osf.controllers.osf_torque_controller import (
    CONTACT_STATE_SIZE,
    DIAGNOSTICS,
    EDGE_ARMED,
    EDGE_RELEASE_S,
    SEARCH_GAIN,
    SEARCH_HOLD_S,
    OsfGains,
    OsfTorqueController,
    diagnostics_index,
)
from mobile_osf.diagrams.scenario import Scenario
from mobile_osf.diagrams.station import make_controller_plant

N = 9


@pytest.fixture(scope="module")
def model():
    scenario = Scenario()
    scenario.controller_model.base_inertia = "full"
    return make_controller_plant(scenario)


def _tool_pose(model, q):
    ctx = model.context.Clone()
    model.plant.SetPositions(ctx, q)
    X = model.plant.CalcRelativeTransform(ctx, model.plant.world_frame(), model.tool_tip)
    return X.translation(), X.rotation().matrix()


def _law_gains(**fields) -> OsfGains:
    """Gains for testing the law itself in one tick: no torque-rate limit (a first tick
    starts from zero torque), no force ramp after contact, contact at the first sample
    above contact_on_N (no debounce) and no cap on the approach's acceleration."""
    return OsfGains(
        **{
            "torque_rise_s": 0.0, "force_ramp_s": 0.0, "contact_debounce_s": 0.0,
            "approach_accel_mps2": 0.0, **fields,
        }
    )  # fmt: skip


def _dut(model, gains=None):
    dut = OsfTorqueController(model, gains if gains is not None else _law_gains())
    ctx = dut.CreateDefaultContext()
    return dut, ctx


def _fix(dut, ctx, x, ref, wrench=None, posture=None):
    dut.GetInputPort("state").FixValue(ctx, x)
    dut.GetInputPort("wrench").FixValue(ctx, np.zeros(6) if wrench is None else wrench)
    dut.GetInputPort("task_reference").FixValue(ctx, ref.pack())
    if posture is not None:
        dut.GetInputPort("posture_reference").FixValue(ctx, posture)


def _tick(dut, ctx):
    """One periodic update applied to ``ctx``; returns (arm torque, full Gamma, diagnostics)
    read from the output ports."""
    ctx.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(ctx))
    return [
        dut.GetOutputPort(name).Eval(ctx).copy()
        for name in ("arm_torque", "full_torque", "diagnostics")
    ]


def _dynamics(model, x):
    ctx = model.context.Clone()
    model.plant.SetPositionsAndVelocities(ctx, x)
    plant = model.plant
    M = plant.CalcMassMatrix(ctx)
    J = plant.CalcJacobianSpatialVelocity(
        ctx, JacobianWrtVariable.kV, model.tool_tip, np.zeros(3), plant.world_frame(),
        plant.world_frame(),
    )  # fmt: skip
    Jdot_v = plant.CalcBiasSpatialAcceleration(
        ctx, JacobianWrtVariable.kV, model.tool_tip, np.zeros(3), plant.world_frame(),
        plant.world_frame(),
    ).get_coeffs()  # fmt: skip
    # The model's forward dynamics include its viscous joint damping: M qddot + Cv + Dv + g.
    damping = np.zeros(N)
    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        if joint.num_velocities() == 1:
            damping[joint.velocity_start()] = joint.GetDampingVector(ctx)[0]
    b = plant.CalcBiasTerm(ctx) + damping * x[N:]
    g = -plant.CalcGravityGeneralizedForces(ctx)
    return M, J, Jdot_v, b, g


def test_zero_error_gives_gravity_compensation_only(model):
    """At rest on the reference, Gamma is exactly the model's gravity torque."""
    q = np.array(Scenario().q0)
    p, R = _tool_pose(model, q)
    dut, ctx = _dut(model)
    _fix(dut, ctx, np.concatenate([q, np.zeros(N)]), TaskReferenceValue.hold(p, R))
    tau, gamma, diag = _tick(dut, ctx)
    _, _, _, _, g = _dynamics(model, np.concatenate([q, np.zeros(N)]))
    np.testing.assert_allclose(gamma, g, atol=1e-9)
    np.testing.assert_allclose(tau, g[3:], atol=1e-9)
    assert diag[diagnostics_index("nonfinite")] == 0


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_position_error_gives_decoupled_pd_task_acceleration(model, seed):
    """With the full model, the task acceleration J qddot + Jdot v that Gamma causes equals
    the unit-mass PD command, axis by axis (a pure error on one axis moves only that axis)."""
    rng = np.random.default_rng(seed)
    q = np.array(Scenario().q0) + 0.05 * rng.standard_normal(N)
    v = 0.1 * rng.standard_normal(N)
    x = np.concatenate([q, v])
    p, R = _tool_pose(model, q)
    gains = _law_gains()
    M, J, Jdot_v, b, g = _dynamics(model, x)
    V = J @ v
    offset = np.zeros(3)
    offset[seed % 3] = 0.01
    ref = TaskReferenceValue.hold(p - offset, R)
    dut, ctx = _dut(model, gains)
    _fix(dut, ctx, x, ref)
    _, gamma, _ = _tick(dut, ctx)
    qddot = np.linalg.solve(M, gamma - b - g)
    task_accel = J @ qddot + Jdot_v
    expected = -gains.kv * V - gains.kp * np.concatenate([np.zeros(3), offset])
    np.testing.assert_allclose(task_accel, expected, atol=1e-6)


def test_force_axes_apply_setpoint_plus_pi(model):
    """On a force-controlled axis the operational force is Lambda (-kpf e - kif int e)
    plus the desired force and gravity; the motion axes get the PD."""
    q = np.array(Scenario().q0)
    x = np.concatenate([q, np.zeros(N)])
    p, R = _tool_pose(model, q)
    gains = _law_gains()
    ref = TaskReferenceValue(
        p_WD=p, R_WD=R, V_WD=np.zeros(6), A_WD=np.zeros(6), position_mask_W=np.ones(3),
        wrench_d_F=np.array([0, 0, 0, 0, 0, -15.0]),
        motion_mask_F=np.array([1, 1, 1, 1, 1, 0.0]), task_frame_is_tool=False,
    )  # fmt: skip
    measured = np.array([0, 0, 0, 0, 0, -12.0])  # in contact, 3 N short of the setpoint
    dut, ctx = _dut(model, gains)
    _fix(dut, ctx, x, ref, wrench=measured)
    _, gamma, diag = _tick(dut, ctx)
    M, J, _, _, g = _dynamics(model, x)
    terms = osf.osf_terms(M, J, eig_floor=gains.eig_floor, length_m=gains.task_length_m)
    F = terms.Jbar.T @ gamma  # Jbar^T N^T = 0: the operational force alone
    e = -12.0 - -15.0
    integral = e * gains.period_s
    f_star = np.zeros(6)
    f_star[5] = -gains.kp_force * e - gains.ki_force * integral
    F_d = np.array([0, 0, 0, 0, 0, -15.0])
    expected = terms.Lambda @ f_star + terms.Jbar.T @ g + F_d
    np.testing.assert_allclose(F, expected, atol=1e-6)
    assert diag[diagnostics_index("in_contact")] == 1
    assert diag[diagnostics_index("efz")] == pytest.approx(3.0)


def test_lost_contact_resets_integral_and_approaches_at_bounded_speed(model):
    """Below contact_off_N the integral is zero and the force axis is a velocity loop toward
    the surface at approach_speed_mps: at that speed, the force-axis command is gravity only."""
    q = np.array(Scenario().q0)
    p, R = _tool_pose(model, q)
    gains = _law_gains()
    M, J, _, _, _ = _dynamics(model, np.concatenate([q, np.zeros(N)]))
    # A joint velocity that moves the tool straight down at the approach speed.
    V_des = np.array([0, 0, 0, 0, 0, -gains.approach_speed_mps])
    v = np.linalg.lstsq(J, V_des, rcond=None)[0]
    x = np.concatenate([q, v])
    ref = TaskReferenceValue(
        p_WD=p, R_WD=R, V_WD=np.zeros(6), A_WD=np.zeros(6), position_mask_W=np.ones(3),
        wrench_d_F=np.array([0, 0, 0, 0, 0, -10.0]),
        motion_mask_F=np.array([1, 1, 1, 1, 1, 0.0]), task_frame_is_tool=False,
    )  # fmt: skip
    dut, ctx = _dut(model, gains)
    dut.set_force_integral(ctx, np.full(6, 0.5))  # a stale integral
    _fix(dut, ctx, x, ref, wrench=np.zeros(6))
    _, gamma, diag = _tick(dut, ctx)
    np.testing.assert_array_equal(dut.force_integral(ctx), 0)
    Mfull, J, Jdot_v, b, g = _dynamics(model, x)
    qddot = np.linalg.solve(Mfull, gamma - b - g)
    task_accel = J @ qddot + Jdot_v
    assert abs(task_accel[5]) < 1e-6  # already at the approach speed: no push
    assert diag[diagnostics_index("in_contact")] == 0


def test_torques_never_exceed_limits(model):
    """A huge error saturates at the effort limits and says so."""
    q = np.array(Scenario().q0)
    p, R = _tool_pose(model, q)
    dut, ctx = _dut(model)
    _fix(dut, ctx, np.concatenate([q, np.zeros(N)]), TaskReferenceValue.hold(p + 0.5, R))
    tau, _, diag = _tick(dut, ctx)
    assert np.all(np.abs(tau) <= model.effort_limits + 1e-12)
    sat = diag[diagnostics_index("sat1") : diagnostics_index("sat6") + 1]
    assert sat.any()
    np.testing.assert_array_equal(np.abs(tau[sat > 0]), model.effort_limits[sat > 0])


def test_wrist_singularity_gives_finite_bounded_output(model):
    """With q5 = 0 and the forearm upright, joints 4 and 6 and the base yaw share one axis:
    J loses rank. The output is finite and the floor is reported."""
    q = np.array([0, 0, 0, 0, 0.3, -0.3, 0.2, 0.0, 0])
    p, R = _tool_pose(model, q)
    dut, ctx = _dut(model)
    _fix(dut, ctx, np.concatenate([q, np.zeros(N)]), TaskReferenceValue.hold(p + 0.01, R))
    tau, gamma, diag = _tick(dut, ctx)
    assert np.all(np.isfinite(gamma))
    assert diag[diagnostics_index("floored")] == 1


def test_nonfinite_input_gives_zero_torque_and_flag(model):
    q = np.array(Scenario().q0)
    p, R = _tool_pose(model, q)
    dut, ctx = _dut(model)
    x = np.concatenate([q, np.zeros(N)])
    x[4] = np.nan
    _fix(dut, ctx, x, TaskReferenceValue.hold(p, R))
    tau, _, diag = _tick(dut, ctx)
    np.testing.assert_array_equal(tau, 0)
    assert diag[diagnostics_index("nonfinite")] == 1


def test_null_space_posture_torque_causes_no_task_acceleration(model):
    """Posture stiffness acts through N^T: it changes Gamma but not J qddot + Jdot v."""
    q = np.array(Scenario().q0)
    x = np.concatenate([q, np.zeros(N)])
    p, R = _tool_pose(model, q)
    ref = TaskReferenceValue.hold(p, R)
    posture = np.zeros(PostureReference.size())
    s = PostureReference.slices()
    posture[s["q_d"]] = q + 0.3
    posture[s["k"]] = 1.0
    dut, ctx = _dut(model)
    _fix(dut, ctx, x, ref, posture=posture)
    _, gamma, _ = _tick(dut, ctx)
    M, J, Jdot_v, b, g = _dynamics(model, x)
    assert np.linalg.norm(gamma - g) > 1.0  # the posture torque is there...
    np.testing.assert_allclose(J @ np.linalg.solve(M, gamma - b - g) + Jdot_v, 0, atol=1e-8)


@pytest.mark.parametrize("joint, end", [(6, "low"), (6, "high"), (4, "low"), (7, "high")])
def test_joint_limit_potential_pushes_back_through_the_null_space(model, joint, end):
    """An arm joint inside joint_limit_margin_rad of a position limit gets -k x its depth
    into the margin in Gamma0, through N^T: Gamma changes (joint_limit_Nm reports the
    largest arm-joint share of it), the task acceleration of the 9-joint model does not
    (away from the singularity floor, where N is a projector); outside the margin nothing;
    off by default."""
    q = np.array(Scenario().q0)
    low = model.plant.GetPositionLowerLimits()[joint]
    high = model.plant.GetPositionUpperLimits()[joint]
    depth = 0.1  # into the 0.3 rad margin
    q[joint] = low + 0.3 - depth if end == "low" else high - 0.3 + depth
    x = np.concatenate([q, np.zeros(N)])
    p, R = _tool_pose(model, q)
    ref = TaskReferenceValue.hold(p, R)
    on = _law_gains(joint_limit_margin_rad=0.3, joint_limit_stiffness=50.0)
    dut, ctx = _dut(model, on)
    _fix(dut, ctx, x, ref)
    _, gamma, diag = _tick(dut, ctx)
    assert diag[diagnostics_index("floored")] == 0
    dut0, ctx0 = _dut(model)
    _fix(dut0, ctx0, x, ref)
    _, gamma0, diag0 = _tick(dut0, ctx0)
    assert diag0[diagnostics_index("joint_limit_Nm")] == 0.0
    delta = gamma - gamma0  # N^T (the potential's Gamma0), all nine joints
    reported = diag[diagnostics_index("joint_limit_Nm")]
    assert reported == pytest.approx(np.abs(delta[3:]).max(), rel=1e-9, abs=1e-12)
    assert reported > 0.0
    M, J, Jdot_v, b, g = _dynamics(model, x)
    assert np.linalg.norm(delta) > 1e-3  # the potential's torque is there...
    np.testing.assert_allclose(J @ np.linalg.solve(M, delta), 0, atol=1e-9)  # ...no task accel
    # Through N^T it still accelerates the joint away from its limit: the acceleration it
    # causes is M^-1 N^T Gamma0 = (M^-1 - Jbar Lambda^-1 Jbar^T) Gamma0 (Jbar = M^-1 J^T
    # Lambda), a positive semi-definite matrix, whose diagonal cannot flip a single joint's
    # term.
    accel = np.linalg.solve(M, delta)[joint]
    assert accel > 0 if end == "low" else accel < 0
    # Outside the margin: no potential at all.
    q[joint] = low + 0.31 if end == "low" else high - 0.31
    x = np.concatenate([q, np.zeros(N)])
    p, R = _tool_pose(model, q)
    _fix(dut, ctx, x, TaskReferenceValue.hold(p, R))
    _, _, diag = _tick(dut, ctx)
    assert diag[diagnostics_index("joint_limit_Nm")] == 0.0


def test_period_and_held_output(model):
    """Updates every 1 ms; outputs are state (no direct feedthrough)."""
    dut, _ = _dut(model)
    assert dut.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == pytest.approx(1e-3)
    for i in range(dut.num_input_ports()):
        for o in range(dut.num_output_ports()):
            assert not dut.HasDirectFeedthrough(i, o)
    assert len(DIAGNOSTICS) == dut.GetOutputPort("diagnostics").size()


@pytest.mark.parametrize(
    "field, value",
    [
        ("wn", -1.0),
        ("period_s", 0.0),
        ("kp_force", -0.1),
        ("contact_off_N", 5.0),
        ("torque_rise_s", 1e9),
        ("force_ramp_s", 5.0),
        ("max_task_accel_mps2", 1e-9),
        ("max_task_accel_mps2", 1e300),
        ("max_task_mass_kg", 1e-9),
        ("task_length_m", 0.0),
    ],
)
def test_bad_gains_name_the_field(model, field, value):
    gains = _law_gains()
    setattr(gains, field, value)
    with pytest.raises(ValueError, match=field):
        OsfTorqueController(model, gains)


def test_locked_base_runs_the_arm_alone(model):
    """With base_locked, the law is the 6-joint OSF of the arm alone: with the base fixed,
    the arm's task acceleration equals the PD command, and the base gets no torque."""
    q = np.array(Scenario().q0)
    x = np.concatenate([q, np.zeros(N)])
    p, R = _tool_pose(model, q)
    gains = _law_gains()
    dut = OsfTorqueController(model, gains, base_locked=True)
    ctx = dut.CreateDefaultContext()
    offset = np.array([0.0, 0.01, 0.0])
    _fix(dut, ctx, x, TaskReferenceValue.hold(p - offset, R))
    _, gamma, _ = _tick(dut, ctx)
    M, J, Jdot_v, b, g = _dynamics(model, x)
    arm = slice(3, 9)
    qddot_arm = np.linalg.solve(M[arm, arm], gamma[arm] - b[arm] - g[arm])
    task_accel = J[:, arm] @ qddot_arm + Jdot_v
    np.testing.assert_allclose(task_accel, -gains.kp * np.r_[0, 0, 0, offset], atol=1e-6)
    np.testing.assert_array_equal(gamma[:3], 0)


def _compensated(model, compensation, x, ref, wrench=None):
    dut = OsfTorqueController(model, _law_gains(), friction_compensation=compensation)
    ctx = dut.CreateDefaultContext()
    _fix(dut, ctx, x, ref, wrench=wrench)
    return _tick(dut, ctx)


def test_joint_friction_feed_forward_cancels_the_plants_friction(model):
    """With the controller's friction model equal to the simulated arm's (no mismatch, same
    smoothing), the feed-forward added to the arm torque is exactly minus the plant's
    friction torque (JointFriction, factors 1) at the same joint speeds: they cancel, and
    the feed-forward pushes each joint along its motion."""
    from mobile_osf.controllers.friction import FrictionModelConfig, friction_torque
    from mobile_osf.controllers.osf_torque_controller import FrictionCompensationConfig
    from mobile_osf.diagrams.joint_friction import ArmFrictionConfig, JointFriction

    q = np.array(Scenario().q0)
    v = np.zeros(N)
    v[3:] = [0.3, -0.2, 0.25, -0.4, 0.5, -0.6]
    x = np.concatenate([q, v])
    p, R = _tool_pose(model, q)
    ref = TaskReferenceValue.hold(p, R)
    shape = FrictionModelConfig(viscous_scale=0.0, stiction_ratio=1.3, smoothing_radps=0.05)
    off = _compensated(model, FrictionCompensationConfig(), x, ref)
    on = _compensated(model, FrictionCompensationConfig(joint=True, joint_model=shape), x, ref)
    feed_forward = on[1][3:] - off[1][3:]
    plant_friction = JointFriction(
        ArmFrictionConfig(enabled=True, mismatch_spread=0.0, stiction_ratio=1.3)
    )
    ctx = plant_friction.CreateDefaultContext()
    plant_friction.GetInputPort("state").FixValue(ctx, x)
    tau_plant = plant_friction.GetOutputPort("generalized_force").Eval(ctx)[3:]
    np.testing.assert_allclose(feed_forward, -tau_plant, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(feed_forward, -friction_torque(v[3:], shape), rtol=1e-12)
    assert np.all(feed_forward * v[3:] > 0)
    assert on[2][diagnostics_index("joint_ff_Nm")] == pytest.approx(np.abs(feed_forward).max())


def test_surface_friction_feed_forward_pushes_along_the_desired_sliding(model):
    """In contact on a force axis, the surface feed-forward adds mu_hat |F_n| along the
    tool's desired tangential velocity (motion-controlled axes only; the force axis's part
    is ignored) to the operational force: the torque difference is J^T [0; mu_hat F_n v_t /
    |v_t|] at a speed far above the smoothing; with no desired sliding it adds nothing,
    whatever the tool's measured velocity."""
    from mobile_osf.controllers.osf_torque_controller import FrictionCompensationConfig

    q = np.array(Scenario().q0)
    p, R = _tool_pose(model, q)
    V_WD = np.array([0, 0, 0, 0.06, -0.08, 0.02])
    # A world-frame task: z is force-controlled, the rest motion-controlled.
    ref = TaskReferenceValue(
        p_WD=p, R_WD=R, V_WD=V_WD, A_WD=np.zeros(6), position_mask_W=np.array([1, 1, 0.0]),
        wrench_d_F=np.array([0, 0, 0, 0, 0, 10.0]), motion_mask_F=np.array([1, 1, 1, 1, 1, 0.0]),
        task_frame_is_tool=False,
    )  # fmt: skip
    still_ref = TaskReferenceValue(**{**ref.__dict__, "V_WD": np.zeros(6)})
    wrench = np.array([0, 0, 0, 0, 0, 12.0])
    mu = 0.3
    ctx = model.context.Clone()
    model.plant.SetPositions(ctx, q)
    J = model.plant.CalcJacobianSpatialVelocity(
        ctx, JacobianWrtVariable.kV, model.tool_tip, np.zeros(3), model.plant.world_frame(),
        model.plant.world_frame(),
    )  # fmt: skip
    # The measured motion slides the other way: the feed-forward must not follow it.
    v = np.linalg.lstsq(J, -V_WD, rcond=None)[0]
    x = np.concatenate([q, v])
    config = FrictionCompensationConfig(surface=True, mu_hat=mu, surface_smoothing_mps=1e-6)
    off = _compensated(model, FrictionCompensationConfig(), x, ref, wrench)
    on = _compensated(model, config, x, ref, wrench)
    v_t = np.array([V_WD[3], V_WD[4], 0.0])
    F = np.zeros(6)
    F[3:] = mu * 12.0 * v_t / np.linalg.norm(v_t)
    np.testing.assert_allclose(on[1] - off[1], J.T @ F, rtol=1e-5, atol=1e-6)
    assert on[2][diagnostics_index("surface_ff_N")] == pytest.approx(mu * 12.0, rel=1e-5)
    still = _compensated(model, config, x, still_ref, wrench)
    base = _compensated(model, FrictionCompensationConfig(), x, still_ref, wrench)
    np.testing.assert_allclose(still[1], base[1], atol=1e-9)


def _force_task(model, q):
    p, R = _tool_pose(model, q)
    return TaskReferenceValue(
        p_WD=p, R_WD=R, V_WD=np.zeros(6), A_WD=np.zeros(6), position_mask_W=np.array([1, 1, 0.0]),
        wrench_d_F=np.array([0, 0, 0, 0, 0, 10.0]), motion_mask_F=np.array([1, 1, 1, 1, 1, 0.0]),
        task_frame_is_tool=False,
    )  # fmt: skip


def test_contact_is_made_only_after_the_debounce_time(model):
    """With contact_debounce_s = 5 ms at a 1 ms tick, a force above contact_on_N counts as
    contact at the sixth consecutive sample (0 ms, ..., 5 ms above), not before; a sample
    below the threshold restarts the count."""
    q = np.array(Scenario().q0)
    ref = _force_task(model, q)
    dut, ctx = _dut(model, _law_gains(contact_debounce_s=0.005))
    x = np.concatenate([q, np.zeros(N)])
    flags = []
    for force in [3.0, 3.0, 0.0] + [3.0] * 6:
        _fix(dut, ctx, x, ref, wrench=np.array([0, 0, 0, 0, 0, force]))
        flags.append(_tick(dut, ctx)[2][diagnostics_index("in_contact")])
    assert flags == [0, 0, 0, 0, 0, 0, 0, 0, 1]


def test_approach_acceleration_is_capped(model):
    """Out of contact the force axis approaches at approach_speed_mps; with
    approach_accel_mps2 the commanded acceleration along it is capped: the operational force
    along z differs from the uncapped law's by Lambda_zz (kv_force v_approach - cap)."""
    q = np.array(Scenario().q0)
    ref = _force_task(model, q)
    x = np.concatenate([q, np.zeros(N)])
    gains = _law_gains()
    capped = _law_gains(approach_accel_mps2=0.2)
    free = _dut(model, gains)
    limited = _dut(model, capped)
    for dut, ctx in (free, limited):
        _fix(dut, ctx, x, ref)
    gamma_free = _tick(*free)[1]
    gamma_capped = _tick(*limited)[1]
    M, J, _, _, _ = _dynamics(model, x)
    Lambda = np.linalg.inv(J @ np.linalg.solve(M, J.T))
    dF = np.zeros(6)
    assert gains.kv_force * gains.approach_speed_mps > 0.2
    dF[5] = gains.kv_force * gains.approach_speed_mps - 0.2
    np.testing.assert_allclose(gamma_free - gamma_capped, J.T @ (Lambda @ dF), rtol=1e-6, atol=1e-6)


def test_joint_feed_forward_can_follow_the_commanded_joint_speed(model):
    """With use_command and the joint_velocity_command input connected, the joint friction
    feed-forward is -friction_torque of the commanded arm speeds, not the measured ones;
    without the input it falls back to the measured speeds."""
    from mobile_osf.controllers.friction import friction_torque
    from mobile_osf.controllers.osf_torque_controller import FrictionCompensationConfig

    q = np.array(Scenario().q0)
    v = np.zeros(N)
    v[3:] = [0.3, -0.2, 0.25, -0.4, 0.5, -0.6]
    command = np.zeros(N)
    command[3:] = -v[3:]
    x = np.concatenate([q, v])
    p, R = _tool_pose(model, q)
    ref = TaskReferenceValue.hold(p, R)
    config = FrictionCompensationConfig(joint=True, use_command=True)
    plain = _compensated(model, FrictionCompensationConfig(), x, ref)
    dut = OsfTorqueController(model, _law_gains(), friction_compensation=config)
    ctx = dut.CreateDefaultContext()
    _fix(dut, ctx, x, ref)
    fallback = _tick(dut, ctx)
    np.testing.assert_allclose(
        fallback[1][3:] - plain[1][3:], -friction_torque(v[3:], config.joint_model), rtol=1e-9
    )
    dut.GetInputPort("joint_velocity_command").FixValue(ctx, command)
    commanded = _tick(dut, ctx)
    np.testing.assert_allclose(
        commanded[1][3:] - plain[1][3:],
        -friction_torque(command[3:], config.joint_model),
        rtol=1e-9,
    )


def test_a_velocity_along_an_untracked_world_axis_changes_nothing(model):
    """With the world height untracked (position_mask_W [1, 1, 0]) and the task frame the
    tool's, tilted by joint 5 so that tool X has a world-z component: a desired velocity (or
    acceleration) along world z changes no torque, exactly as a desired height would not.
    Unmasked, it leaked onto the motion-controlled tool X as a drag."""
    q = np.array(Scenario().q0)
    q[7] += 0.5  # joint 5 tilts the pad
    p, R = _tool_pose(model, q)
    assert abs(R[2, 0]) > 0.1  # tool X has a world-z component
    x = np.concatenate([q, np.zeros(N)])

    def reference(v_z: float, a_z: float, z: float) -> TaskReferenceValue:
        return TaskReferenceValue(
            p_WD=p + np.array([0, 0, z]), R_WD=R, V_WD=np.array([0, 0, 0, 0, 0, v_z]),
            A_WD=np.array([0, 0, 0, 0, 0, a_z]), position_mask_W=np.array([1, 1, 0.0]),
            wrench_d_F=np.array([0, 0, 0, 0, 0, 10.0]),
            motion_mask_F=np.array([0, 0, 1, 1, 1, 0.0]), task_frame_is_tool=True,
        )  # fmt: skip

    wrench = np.zeros(6)
    wrench[3:] = R @ np.array([0, 0, 10.0])  # in contact, at the setpoint
    results = []
    for v_z, a_z, z in ((0.0, 0.0, 0.0), (0.1, 0.0, 0.0), (0.0, 2.0, 0.0), (0.0, 0.0, 0.05)):
        dut, ctx = _dut(model)
        _fix(dut, ctx, x, reference(v_z, a_z, z), wrench=wrench)
        results.append(_tick(dut, ctx)[1])
    for other in results[1:]:
        np.testing.assert_allclose(other, results[0], rtol=0, atol=1e-9)


def test_torque_rate_is_limited_and_counted(model):
    """From zero torque, a large command moves each arm torque by at most its effort limit
    times period / torque_rise_s per tick, reports how many joints were held back, and
    reaches the unlimited command once the ramp has had time."""
    q = np.array(Scenario().q0)
    x = np.concatenate([q, np.zeros(N)])
    p, R = _tool_pose(model, q)
    ref = TaskReferenceValue.hold(p, R)
    unlimited = _tick(*_fixed(model, _law_gains(), x, ref))[0]
    gains = _law_gains(torque_rise_s=0.01)
    dut, ctx = _fixed(model, gains, x, ref)
    step = model.effort_limits * gains.period_s / gains.torque_rise_s
    previous = np.zeros(6)
    for _ in range(10):
        tau, _, diag = _tick(dut, ctx)
        assert np.all(np.abs(tau - previous) <= step * (1 + 1e-12))
        previous = tau
        if diag[diagnostics_index("rate_limited")] == 0:
            break
    first_count = None
    dut2, ctx2 = _fixed(model, gains, x, ref)
    first_count = _tick(dut2, ctx2)[2][diagnostics_index("rate_limited")]
    assert first_count == np.count_nonzero(np.abs(unlimited) > step)
    np.testing.assert_allclose(tau, unlimited, atol=1e-9)


def _fixed(model, gains, x, ref, wrench=None):
    dut, ctx = _dut(model, gains)
    _fix(dut, ctx, x, ref, wrench=wrench)
    return dut, ctx


def _in_contact(dut, ctx, seconds=1.0):
    """Puts the controller in contact (flag set) for ``seconds`` already."""
    dut.set_in_contact(ctx, seconds)


def test_integral_is_held_where_the_torque_it_drives_saturates(model):
    """Anti-windup: with a force error small enough that no torque is limited the integral
    grows by error * dt; with one so large that the torques it drives saturate, the
    integral on that axis is held (and flagged)."""
    q = np.array(Scenario().q0)
    x = np.concatenate([q, np.zeros(N)])
    ref = _force_task(model, q)
    gains = _law_gains()
    small = _fixed(model, gains, x, ref, wrench=np.array([0, 0, 0, 0, 0, 12.0]))
    _in_contact(*small)
    diag = _tick(*small)[2]
    assert diag[diagnostics_index("sat1") : diagnostics_index("sat6") + 1].sum() == 0
    np.testing.assert_allclose(small[0].force_integral(small[1])[5], 2.0 * gains.period_s)
    assert diag[diagnostics_index("int_held_fz")] == 0
    large = _fixed(model, gains, x, ref, wrench=np.array([0, 0, 0, 0, 0, 3000.0]))
    _in_contact(*large)
    diag = _tick(*large)[2]
    assert diag[diagnostics_index("sat1") : diagnostics_index("sat6") + 1].sum() > 0
    assert diag[diagnostics_index("int_held_fz")] == 1
    assert large[0].force_integral(large[1])[5] == 0.0


def test_force_setpoint_ramps_from_the_contact_threshold(model):
    """At the tick contact is made the force axis tracks the force measured then (6 N of
    10), and the setpoint rises smoothly to its value over force_ramp_s (half-way at half
    the time)."""
    q = np.array(Scenario().q0)
    x = np.concatenate([q, np.zeros(N)])
    ref = _force_task(model, q)  # 10 N
    gains = _law_gains(force_ramp_s=0.1)
    measured = 6.0
    dut, ctx = _fixed(model, gains, x, ref, wrench=np.array([0, 0, 0, 0, 0, measured]))
    diag = _tick(dut, ctx)[2]  # contact made now (no debounce)
    assert diag[diagnostics_index("in_contact")] == 1
    start = measured / 10.0
    assert diag[diagnostics_index("force_ramp")] == pytest.approx(start)
    assert diag[diagnostics_index("efz")] == pytest.approx(0.0)
    state = ctx.get_discrete_state(4).get_value().copy()
    state[2] = 0.05
    ctx.SetDiscreteState(4, state)
    diag = _tick(dut, ctx)[2]
    assert diag[diagnostics_index("force_ramp")] == pytest.approx(start + 0.5 * (1 - start))
    state[2] = 0.2
    ctx.SetDiscreteState(4, state)
    diag = _tick(dut, ctx)[2]
    assert diag[diagnostics_index("force_ramp")] == 1.0
    assert diag[diagnostics_index("efz")] == pytest.approx(measured - 10.0)


def test_commanded_acceleration_is_bounded(model):
    """A position error whose PD acceleration exceeds max_task_accel_mps2 is clipped to it,
    along the error, and flagged: the task acceleration the torques cause has that norm."""
    q = np.array(Scenario().q0)
    x = np.concatenate([q, np.zeros(N)])
    p, R = _tool_pose(model, q)
    gains = _law_gains(max_task_accel_mps2=5.0)
    offset = np.array([0.01, 0.0, 0.0])  # kp * 1 cm = 20 m/s^2
    dut, ctx = _fixed(model, gains, x, TaskReferenceValue.hold(p - offset, R))
    _, gamma, diag = _tick(dut, ctx)
    assert diag[diagnostics_index("accel_clipped")] == 1
    M, J, Jdot_v, b, g = _dynamics(model, x)
    task_accel = J @ np.linalg.solve(M, gamma - b - g) + Jdot_v
    np.testing.assert_allclose(task_accel, [0, 0, 0, -5.0, 0, 0], atol=1e-6)


def test_crossing_the_wrist_singularity_is_bounded_and_continuous(model):
    """Joint 5 swept through 0 (joints 4 and 6 align) with a fixed 1 cm, 0.05 rad error:
    the singularity floor engages near q5 = 0 and nowhere else on the sweep, Lambda stays
    within its unit-consistent bounds, every torque is finite and within its limits, and
    the command changes smoothly from one sample to the next (no jump at the floor)."""
    gains = _law_gains()
    base = np.array(Scenario().q0)
    ctx = model.context.Clone()
    previous, jumps, floored = None, [], []
    for q5 in np.linspace(0.3, -0.3, 121):
        q = base.copy()
        q[7] = q5
        x = np.concatenate([q, np.zeros(N)])
        p, R = _tool_pose(model, q)
        R_err = np.array(
            [[1, 0, 0], [0, np.cos(0.05), -np.sin(0.05)], [0, np.sin(0.05), np.cos(0.05)]]
        )
        dut, dctx = _fixed(model, gains, x, TaskReferenceValue.hold(p - 0.01, R_err @ R))
        tau, gamma, diag = _tick(dut, dctx)
        assert np.all(np.isfinite(gamma))
        assert np.all(np.abs(tau) <= model.effort_limits + 1e-12)
        floored.append(diag[diagnostics_index("floored")] == 1)
        model.plant.SetPositions(ctx, q)
        M = model.plant.CalcMassMatrix(ctx)
        J = model.plant.CalcJacobianSpatialVelocity(
            ctx, JacobianWrtVariable.kV, model.tool_tip, np.zeros(3), model.plant.world_frame(),
            model.plant.world_frame(),
        )  # fmt: skip
        terms = osf.osf_terms(M, J, eig_floor=gains.eig_floor, length_m=gains.task_length_m)
        assert np.linalg.norm(terms.Lambda[3:, 3:], 2) <= gains.max_task_mass_kg * (1 + 1e-9)
        assert np.linalg.norm(terms.Lambda[:3, :3], 2) <= (
            gains.max_task_mass_kg * gains.task_length_m**2 * (1 + 1e-9)
        )
        if previous is not None:
            jumps.append(np.abs(tau - previous).max())
        previous = tau
    floored = np.array(floored)
    q5s = np.linspace(0.3, -0.3, 121)
    assert floored[np.abs(q5s) < 0.02].all() and not floored[np.abs(q5s) > 0.25].any()
    # 5 mrad per sample: the torque moves by a small fraction of the wrist's limits.
    assert max(jumps) < 0.1 * model.effort_limits[3:].min()


def test_integral_is_not_held_when_its_growth_relieves_the_saturation(model):
    """A large stale integral (ki 300, -2 N s) saturates the torques downward into the
    surface, while the error (2 N over the setpoint) makes the integral grow the other way:
    that growth unwinds the saturation, so the integral is not held."""
    q = np.array(Scenario().q0)
    x = np.concatenate([q, np.zeros(N)])
    ref = _force_task(model, q)
    gains = _law_gains(ki_force=300.0)
    dut, ctx = _fixed(model, gains, x, ref, wrench=np.array([0, 0, 0, 0, 0, 12.0]))
    _in_contact(dut, ctx)
    dut.set_force_integral(ctx, np.array([0, 0, 0, 0, 0, -2.0]))
    diag = _tick(dut, ctx)[2]
    assert diag[diagnostics_index("sat1") : diagnostics_index("sat6") + 1].sum() > 0
    assert diag[diagnostics_index("int_held_fz")] == 0
    assert dut.force_integral(ctx)[5] == pytest.approx(-2.0 + 2.0 * gains.period_s)


def test_after_a_lost_contact_the_moment_axes_keep_their_tilt(model):
    """Out of contact with moment axes (polishing's mask) and the pad tilted 0.18 rad from
    the reference at rest: before first contact the approach turns it back to the reference
    (the orientation PD on the moment axes); after a lost contact (contact made once:
    contact state's ramp_start > 0) there is no orientation stiffness there, so the
    commands differ by exactly that PD's torque, J^T Lambda [kp e_R on the moment axes]."""
    q = np.array(Scenario().q0)
    x = np.concatenate([q, np.zeros(N)])
    p, R = _tool_pose(model, q)
    tilt = RotationMatrix.MakeXRotation(0.18).matrix()
    ref = TaskReferenceValue(
        p_WD=p, R_WD=R @ tilt, V_WD=np.zeros(6), A_WD=np.zeros(6),
        position_mask_W=np.array([1, 1, 0.0]), wrench_d_F=np.array([0, 0, 0, 0, 0, 10.0]),
        motion_mask_F=np.array([0, 0, 1, 1, 1, 0.0]), task_frame_is_tool=False,
    )  # fmt: skip
    gains = _law_gains()
    first, ctx_first = _dut(model, gains)
    lost, ctx_lost = _dut(model, gains)
    for dut, ctx in ((first, ctx_first), (lost, ctx_lost)):
        _fix(dut, ctx, x, ref)
    lost_state = np.zeros(CONTACT_STATE_SIZE)
    lost_state[3] = 1.0  # contact was made, then lost (no search anchor)
    ctx_lost.SetDiscreteState(lost._contact_index, lost_state)
    _, gamma_first, diag_first = _tick(first, ctx_first)
    _, gamma_lost, diag_lost = _tick(lost, ctx_lost)
    assert diag_first[diagnostics_index("in_contact")] == 0
    assert diag_lost[diagnostics_index("in_contact")] == 0
    M, J, _, _, _ = _dynamics(model, x)
    terms = osf.osf_terms(M, J, eig_floor=gains.eig_floor, length_m=gains.task_length_m)
    e_R = osf.orientation_error(R, R @ tilt)
    assert np.linalg.norm(e_R) == pytest.approx(0.18, rel=1e-6)
    stiffness = np.zeros(6)
    stiffness[:2] = -gains.kp * e_R[:2]  # the moment axes (world x, y here)
    F_first, F_lost = (terms.Jbar.T @ g for g in (gamma_first, gamma_lost))
    np.testing.assert_allclose(F_first - F_lost, terms.Lambda @ stiffness, atol=1e-6)


def test_a_force_against_the_desired_one_is_no_contact(model):
    """Contact is the force along the desired force: 5 N the other way (a pull, or the
    tool's inertia read as one) does not make contact, 5 N along it does; and once in
    contact a reversal to -5 N loses it."""
    q = np.array(Scenario().q0)
    ref = _force_task(model, q)  # 10 N along world z
    x = np.concatenate([q, np.zeros(N)])
    gains = _law_gains()
    assert gains.contact_on_N < 5.0
    index = diagnostics_index("in_contact")
    for fz, expected in ((-5.0, 0.0), (5.0, 1.0)):
        dut, ctx = _dut(model, gains)
        _fix(dut, ctx, x, ref, wrench=np.array([0, 0, 0, 0, 0, fz]))
        assert _tick(dut, ctx)[2][index] == expected, fz
    dut, ctx = _dut(model, gains)
    dut.set_in_contact(ctx, 1.0)
    _fix(dut, ctx, x, ref, wrench=np.array([0, 0, 0, 0, 0, -5.0]))
    assert _tick(dut, ctx)[2][index] == 0.0


def test_edge_rule_scales_the_setpoint_by_the_centre_of_pressure(model):
    """A normal force f_n along the desired force with the moment of its centre of pressure
    at r from tool_tip (m = r x f): the diagnostics read |r| back, and the setpoint is
    scaled by the smoothstep from 1 at edge_start * pad_radius_m (3.5 cm) to 0 at
    edge_end * pad_radius_m (4.5 cm): 1 at 2 cm, 0.5 at 4 cm, 0 at 4.6 cm. With
    pad_radius_m = 0 the estimate is still reported and the setpoint left alone."""
    q = np.array(Scenario().q0)
    x = np.concatenate([q, np.zeros(N)])
    ref = _force_task(model, q)  # 10 N along world z
    f = np.array([0.0, 0.0, 10.0])
    for radius_m, rho, expected in (
        (0.05, 0.02, 1.0), (0.05, 0.04, 0.5), (0.05, 0.046, 0.0), (0.0, 0.046, 1.0),
    ):  # fmt: skip
        r = rho * np.array([0.6, 0.8, 0.0])
        wrench = np.concatenate([np.cross(r, f), f])
        dut, ctx = _fixed(model, _law_gains(pad_radius_m=radius_m), x, ref, wrench=wrench)
        _in_contact(dut, ctx)
        diag = _tick(dut, ctx)[2]
        assert diag[diagnostics_index("cop_m")] == pytest.approx(rho, abs=1e-12)
        assert diag[diagnostics_index("edge_scale")] == pytest.approx(expected, abs=1e-12)
        assert diag[diagnostics_index("efz")] == pytest.approx(10.0 - 10.0 * expected, abs=1e-9)
        # The search's anchor is armed only over an edge (the cut at least EDGE_ARMED).
        state = ctx.get_discrete_state(dut._contact_index).get_value()
        assert state[4] == (1.0 if 1.0 - expected >= EDGE_ARMED else 0.0)
    # Far below the setpoint (3 N of 10: under EDGE_TRUST of it) the estimate is not
    # trusted (a pad leaving, its inertia read as a moment): the scale is held, at 1 from
    # a fresh contact, at the last tick's (0.7, a 7 N setpoint, here) once the rule has cut
    # the setpoint; under a setpoint cut to 3 N, 3 N is trusted again.
    f = np.array([0.0, 0.0, 3.0])
    wrench = np.concatenate([np.cross([0.046, 0.0, 0.0], f), f])
    for held_cut, expected in ((0.0, 1.0), (0.3, 0.7), (0.7, 0.0)):
        dut, ctx = _fixed(model, _law_gains(), x, ref, wrench=wrench)
        _in_contact(dut, ctx)
        state = ctx.get_discrete_state(dut._contact_index).get_value().copy()
        state[11] = held_cut
        ctx.SetDiscreteState(dut._contact_index, state)
        diag = _tick(dut, ctx)[2]
        assert diag[diagnostics_index("cop_m")] == pytest.approx(0.046, abs=1e-12)
        assert diag[diagnostics_index("edge_scale")] == pytest.approx(expected, abs=1e-12)
    # A held cut of 0.5 with the centre of pressure back at 2 cm (10 N) is released by one
    # tick's period / EDGE_RELEASE_S only; under moment control (the tilts force axes, as
    # on the canopy) the rule does not act; during the force ramp neither.
    f = np.array([0.0, 0.0, 10.0])
    for mask, ramp_s, held_cut, expected in (
        ([1, 1, 1, 1, 1, 0], 0.0, 0.5, 0.5 + 0.001 / EDGE_RELEASE_S),
        ([0, 0, 1, 1, 1, 0], 0.0, 0.0, 1.0),
        ([1, 1, 1, 1, 1, 0], 0.1, 0.0, 1.0),
    ):
        rho = 0.02 if held_cut else 0.046
        wrench = np.concatenate([np.cross([rho, 0.0, 0.0], f), f])
        task = dataclasses.replace(ref, motion_mask_F=np.array(mask, float))
        dut, ctx = _fixed(model, _law_gains(force_ramp_s=ramp_s), x, task, wrench=wrench)
        state = np.zeros(CONTACT_STATE_SIZE)
        state[:4] = [1.0, 0.0, 0.05, 0.2]  # in contact for 50 ms, the ramp from 2 N
        state[11] = held_cut
        ctx.SetDiscreteState(dut._contact_index, state)
        diag = _tick(dut, ctx)[2]
        assert diag[diagnostics_index("edge_scale")] == pytest.approx(expected, abs=1e-12)


def _lost_at(model, gains, x, ref, depth_m, across_m=0.0, age_s=0.0):
    """A controller out of contact after a loss ``age_s`` ago, the last contact ``depth_m``
    behind the tool along the desired force (world +z) and ``across_m`` beside it (world
    x); returns the tick's tool Z acceleration, its diagnostics and the contact state after
    it."""
    p, _ = _tool_pose(model, x[:N])
    u = np.array([0.0, 0.0, 1.0])
    dut, ctx = _fixed(model, gains, x, ref)
    state = np.zeros(CONTACT_STATE_SIZE)
    state[3] = 1.0  # contact was made
    state[4:11] = [1.0, *(p - depth_m * u - [across_m, 0.0, 0.0]), *u]
    state[12] = age_s
    ctx.SetDiscreteState(dut._contact_index, state)
    _, gamma, diag = _tick(dut, ctx)
    M, J, Jdot_v, b, g = _dynamics(model, x)
    accel = J @ np.linalg.solve(M, gamma - b - g) + Jdot_v
    return accel[5], diag, ctx.get_discrete_state(dut._contact_index).get_value().copy()


def test_search_after_a_lost_contact_is_bounded_past_the_last_contact(model):
    """Out of contact, at rest: 1 mm past the last contact the search goes on at
    approach_speed_mps (its velocity loop asks kv_force times it); 2.5 mm past it slows to
    SEARCH_GAIN times the 0.5 mm left; 5 mm past, with search_depth_m = 3 mm, it stops
    there (asks nothing: it never backs away) and says so, however far the motion axes
    have carried the pad (20 cm here: not depth); with no bound it goes on. The anchor is
    cleared by a desired force turned away from the last contact's (a commanded lift-off)
    or none, and expires SEARCH_HOLD_S after the loss (its age counted per tick)."""
    q = np.array(Scenario().q0)
    x = np.concatenate([q, np.zeros(N)])
    ref = _force_task(model, q)
    gains = _law_gains(search_depth_m=0.003)
    kv, speed = gains.kv_force, gains.approach_speed_mps
    bounded = diagnostics_index("search_bounded")
    accel, diag, _ = _lost_at(model, gains, x, ref, 0.001)
    assert accel == pytest.approx(kv * speed, rel=1e-6) and diag[bounded] == 0
    accel, diag, _ = _lost_at(model, gains, x, ref, 0.0025)
    assert accel == pytest.approx(kv * SEARCH_GAIN * 0.0005, rel=1e-6) and diag[bounded] == 1
    accel, diag, state = _lost_at(model, gains, x, ref, 0.005, age_s=1.0)
    assert accel == pytest.approx(0.0, abs=1e-6)
    assert diag[bounded] == 1 and state[4] == 1.0
    assert state[12] == pytest.approx(1.0 + gains.period_s)
    accel, diag, state = _lost_at(model, gains, x, ref, 0.005, across_m=0.2)
    assert accel == pytest.approx(0.0, abs=1e-6) and state[4] == 1.0
    accel, diag, state = _lost_at(model, gains, x, ref, 0.005, age_s=SEARCH_HOLD_S)
    assert accel == pytest.approx(kv * speed, rel=1e-6) and np.all(state[4:11] == 0.0)
    assert state[12] == 0.0
    accel, diag, _ = _lost_at(model, _law_gains(search_depth_m=0.0), x, ref, 0.005)
    assert accel == pytest.approx(kv * speed, rel=1e-6) and diag[bounded] == 0
    for f_d in (-10.0, 0.0):
        lift = dataclasses.replace(ref, wrench_d_F=np.array([0, 0, 0, 0, 0, f_d]))
        accel, diag, state = _lost_at(model, gains, x, lift, 0.005)
        assert accel == pytest.approx(np.sign(f_d) * kv * speed, abs=1e-6)
        assert diag[bounded] == 0 and np.all(state[4:11] == 0.0)


def test_torque_controlled_base_gets_the_full_law_and_a_null_space_velocity_loop(model):
    """With base_torque, all nine joints take Gamma: applied whole, the task acceleration is
    exactly the PD command (the 9-joint law), and the base's null-space velocity loop,
    Gamma0_b = -base_null_rate m_i (v_i - v_d_i + k_i (q_i - q_d_i)), changes Gamma by
    N^T Gamma0_b alone, causing no task acceleration."""
    q = np.array(Scenario().q0)
    v = np.zeros(N)
    v[:3] = [0.05, -0.02, 0.01]
    x = np.concatenate([q, v])
    p, R = _tool_pose(model, q)
    offset = np.array([0.0, 0.01, 0.0])
    ref = TaskReferenceValue.hold(p - offset, R)
    s = PostureReference.slices()
    posture = np.zeros(PostureReference.size())
    posture[s["q_d"]] = q + np.r_[0.2, -0.1, 0.05, np.zeros(6)]
    posture[s["v_d"]][:3] = [0.01, 0.0, 0.0]
    posture[s["k"]] = np.r_[2.0, 2.0, 1.0, np.zeros(6)]
    gains = _law_gains(null_damping=0.0)
    gammas = []
    for base_torque in (True, False):
        dut = OsfTorqueController(model, gains, base_torque=base_torque)
        ctx = dut.CreateDefaultContext()
        _fix(dut, ctx, x, ref, posture=posture)
        gammas.append(_tick(dut, ctx)[1])
    gamma, gamma_velocity = gammas
    M, J, Jdot_v, b, g = _dynamics(model, x)
    task_accel = J @ np.linalg.solve(M, gamma - b - g) + Jdot_v
    e_v = J @ v
    expected = -gains.kp * np.r_[0, 0, 0, offset] - gains.kv * e_v
    np.testing.assert_allclose(task_accel, expected, atol=1e-6)
    post_b = posture[s["v_d"]][:3], posture[s["k"]][:3], posture[s["q_d"]][:3]
    e_b = v[:3] - post_b[0] + post_b[1] * (q[:3] - post_b[2])
    Gamma0 = np.zeros(N)
    Gamma0[:3] = -gains.base_null_rate * np.diag(M)[:3] * e_b
    Minv = np.linalg.inv(M)
    Lambda = np.linalg.inv(J @ Minv @ J.T)
    N_T = np.eye(N) - J.T @ (Minv @ J.T @ Lambda).T
    np.testing.assert_allclose(gamma - gamma_velocity, N_T @ Gamma0, atol=1e-6)
    assert np.abs(gamma[:3]).max() > 1.0
    with pytest.raises(ValueError, match="base_torque needs the whole-robot law"):
        OsfTorqueController(model, gains, base_torque=True, base_locked=True)
