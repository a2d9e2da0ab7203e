"""Tests for NullSpaceVelocityController: each names the property of dq = Jbar dx + N dq0
(SPEC section 2) or of the system's timing that it protects."""

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from mobile_osf.controllers.layouts import OsfTick, PostureReference, TaskReferenceValue
from mobile_osf.controllers.null_space_velocity_controller import (
    DIAGNOSTICS,
    NullSpaceVelocityController,
    VelocityControllerConfig,
)
from mobile_osf.controllers.osf import osf_terms, selection_matrices
from mobile_osf.controllers.references import TaskConfig, TaskReferenceSource
from mobile_osf.diagrams.scenario import DEFAULT_Q0, Scenario
from mobile_osf.diagrams.station import make_controller_plant

# J Jbar = I and J N = 0 hold exactly in exact arithmetic; J A^-1 J^T at DEFAULT_Q0 has
# condition ~3e2, so rounding stays far below this.
ATOL = 1e-9
DIAG = {name: i for i, name in enumerate(DIAGNOSTICS)}


@pytest.fixture(scope="module")
def controller_plant():
    return make_controller_plant(Scenario())


def kinematics(controller_plant, q):
    """Independent of the DUT: (p_WT, R_WT, J, M) at q from a fresh context."""
    plant = controller_plant.plant
    context = controller_plant.context.Clone()
    plant.SetPositions(context, q)
    world = plant.world_frame()
    X_WT = plant.CalcRelativeTransform(context, world, controller_plant.tool_tip)
    J = plant.CalcJacobianSpatialVelocity(
        context, JacobianWrtVariable.kV, controller_plant.tool_tip, np.zeros(3), world, world
    )
    return X_WT.translation(), X_WT.rotation().matrix(), J, plant.CalcMassMatrix(context)


def posture(q_d=None, v_d=None, k=None):
    vector = np.zeros(PostureReference.size())
    s = PostureReference.slices()
    vector[s["q_d"]] = np.zeros(9) if q_d is None else q_d
    vector[s["v_d"]] = np.zeros(9) if v_d is None else v_d
    vector[s["k"]] = np.zeros(9) if k is None else k
    return vector


def make_dut(controller_plant, **config):
    return NullSpaceVelocityController(controller_plant, VelocityControllerConfig(**config))


def tick(dut, *, state, task, posture_vector, osf_tick=None):
    """Runs one periodic update with fixed inputs; returns (dq, base, diagnostics)."""
    context = dut.CreateDefaultContext()
    dut.GetInputPort("state").FixValue(context, state)
    dut.GetInputPort("task_reference").FixValue(context, task)
    dut.GetInputPort("posture_reference").FixValue(context, posture_vector)
    if osf_tick is not None:
        dut.GetInputPort("osf_tick").FixValue(context, osf_tick)
    context.SetDiscreteState(dut.EvalUniquePeriodicDiscreteUpdate(context))
    return (
        dut.GetOutputPort("joint_velocity").Eval(context),
        dut.GetOutputPort("base_velocity").Eval(context),
        dut.GetOutputPort("diagnostics").Eval(context),
    )


def state_at(q, v=None):
    return np.concatenate([q, np.zeros(9) if v is None else v])


Q0 = np.array(DEFAULT_Q0)
V0 = np.array([0.05, -0.02, 0.1, 0.2, -0.1, 0.3, 0.1, -0.2, 0.4])


def build_tick(controller_plant, q, v):
    """An OsfTick vector as the torque controller would publish it at (q, v)."""
    p_WT, R_WT, J, M = kinematics(controller_plant, q)
    terms = osf_terms(M, J)
    vector = np.zeros(OsfTick.size())
    s = OsfTick.slices()
    vector[s["q"]] = q
    vector[s["p_WT"]] = p_WT
    vector[s["R_WT"]] = R_WT.reshape(9)
    vector[s["V_WT"]] = J @ v
    vector[s["J"]] = J.reshape(-1)
    vector[s["Jbar"]] = terms.Jbar.reshape(-1)
    vector[s["N"]] = terms.N.reshape(-1)
    return vector


def test_task_velocity_alone_is_realised_exactly(controller_plant):
    """Zero pose error and no posture: J dq = V_WD, the commanded twist."""
    dut = make_dut(controller_plant)
    p_WT, R_WT, J, _ = kinematics(controller_plant, Q0)
    task = TaskReferenceValue.hold(p_WT, R_WT)
    V_WD = np.array([0.1, -0.2, 0.05, 0.03, -0.04, 0.02])
    task = dataclasses.replace(task, V_WD=V_WD).pack()
    dq, base, diagnostics = tick(
        dut, state=state_at(Q0, V0), task=task, posture_vector=posture(q_d=Q0)
    )
    assert_allclose(J @ dq, V_WD, rtol=0, atol=ATOL)
    assert_array_equal(base, dq[:3])
    assert diagnostics[DIAG["position_error_m"]] < 1e-12
    assert diagnostics[DIAG["orientation_error_rad"]] < 1e-7
    assert diagnostics[DIAG["nonfinite"]] == 0.0
    assert diagnostics[DIAG["osf_tick_used"]] == 0.0


def test_pose_error_is_corrected_at_the_configured_rates(controller_plant):
    """With all six axes motion-controlled, J dq = [-kp_R e_R; -kp_p e_p] for a pose error."""
    dut = make_dut(controller_plant, kp_position=7.0, kp_orientation=3.0)
    p_WT, R_WT, J, _ = kinematics(controller_plant, Q0)
    offset = np.array([0.01, -0.02, 0.005])
    task = TaskReferenceValue.hold(p_WT - offset, R_WT).pack()
    dq, _, diagnostics = tick(dut, state=state_at(Q0), task=task, posture_vector=posture())
    assert_allclose(J @ dq, np.concatenate([np.zeros(3), -7.0 * offset]), rtol=0, atol=ATOL)
    assert_allclose(diagnostics[DIAG["position_error_m"]], np.linalg.norm(offset))


def test_position_mask_ignores_masked_world_components(controller_plant):
    """A world axis with position_mask_W = 0 gets no position feedback."""
    dut = make_dut(controller_plant)
    p_WT, R_WT, J, _ = kinematics(controller_plant, Q0)
    task = TaskReferenceValue.hold(p_WT + np.array([0.0, 0.0, 0.05]), R_WT)
    task = dataclasses.replace(task, position_mask_W=np.array([1.0, 1.0, 0.0])).pack()
    dq, _, _ = tick(dut, state=state_at(Q0), task=task, posture_vector=posture())
    assert_allclose(J @ dq, np.zeros(6), rtol=0, atol=ATOL)


def test_posture_alone_moves_only_in_the_null_space_toward_the_target(controller_plant):
    """Zero task error, k on base x, y: J dq = 0 and the base heads for q_d."""
    dut = make_dut(controller_plant)
    p_WT, R_WT, J, _ = kinematics(controller_plant, Q0)
    task = TaskReferenceValue.hold(p_WT, R_WT).pack()
    q_d = Q0 + np.array([0.3, -0.2, 0, 0, 0, 0, 0, 0, 0])
    k = np.array([2.0, 2.0, 0, 0, 0, 0, 0, 0, 0])
    dq, _, _ = tick(dut, state=state_at(Q0), task=task, posture_vector=posture(q_d=q_d, k=k))
    assert_allclose(J @ dq, np.zeros(6), rtol=0, atol=ATOL)
    assert np.linalg.norm(dq[:2]) > 1e-3
    assert dq[:2] @ (q_d - Q0)[:2] > 0.0


def test_posture_feed_forward_only_on_weighted_joints(controller_plant):
    """dq0 = (k > 0) v_d - k (q - q_d): v_d on a joint with k = 0 has no effect."""
    dut = make_dut(controller_plant)
    p_WT, R_WT, _, M = kinematics(controller_plant, Q0)
    task = TaskReferenceValue.hold(p_WT, R_WT).pack()
    v_d = np.array([0.1, 0.05, 0, 0, 0, 0, 0, 0, 0])
    weighted = posture(q_d=Q0, v_d=v_d, k=np.array([2.0, 2.0, 0, 0, 0, 0, 0, 0, 0]))
    unweighted = posture(q_d=Q0, v_d=v_d)
    dq_weighted, _, _ = tick(dut, state=state_at(Q0), task=task, posture_vector=weighted)
    dq_unweighted, _, _ = tick(dut, state=state_at(Q0), task=task, posture_vector=unweighted)
    _, _, J, _ = kinematics(controller_plant, Q0)
    N = osf_terms(M, J).N
    assert_allclose(dq_weighted, N @ v_d, rtol=0, atol=ATOL)
    assert_array_equal(dq_unweighted, np.zeros(9))


def test_force_controlled_axes_get_no_velocity(controller_plant):
    """Polishing mask in the tool frame: Omegabar J dq = 0 and Omega J dq = Omega dx_full,
    even with a pose error, a full twist and a posture pulling on the base."""
    dut = make_dut(controller_plant)
    p_WT, R_WT, J, _ = kinematics(controller_plant, Q0)
    mask = np.array([0.0, 0.0, 1.0, 1.0, 1.0, 0.0])
    V_WD = np.array([0.1, -0.2, 0.05, 0.03, -0.04, 0.02])
    task = dataclasses.replace(
        TaskReferenceValue.hold(p_WT + np.array([0.01, 0.02, 0.03]), R_WT),
        V_WD=V_WD,
        motion_mask_F=mask,
        task_frame_is_tool=True,
    ).pack()
    k = np.array([2.0, 2.0, 0, 1.0, 0, 0, 0, 0, 0])
    dq, _, _ = tick(dut, state=state_at(Q0), task=task, posture_vector=posture(q_d=Q0 + 0.1, k=k))
    Omega, Omegabar = selection_matrices(R_WT, mask)
    config = dut.config
    dx_full = np.concatenate(
        [V_WD[:3], V_WD[3:] - config.kp_position * np.array([-0.01, -0.02, -0.03])]
    )
    assert_allclose(Omegabar @ J @ dq, np.zeros(6), rtol=0, atol=ATOL)
    assert_allclose(Omega @ J @ dq, Omega @ dx_full, rtol=0, atol=ATOL)


def test_osf_tick_gives_the_self_computed_command(controller_plant):
    """A tick computed at the current state reproduces the self-computed command."""
    dut = make_dut(controller_plant)
    p_WT, R_WT, _, _ = kinematics(controller_plant, Q0)
    task = dataclasses.replace(
        TaskReferenceValue.hold(p_WT + 0.01, R_WT), V_WD=np.full(6, 0.05)
    ).pack()
    k = np.array([2.0, 2.0, 0.5, 1.0, 0, 0, 0, 0, 0])
    inputs = dict(state=state_at(Q0, V0), task=task, posture_vector=posture(q_d=Q0 + 0.1, k=k))
    dq_self, _, diagnostics_self = tick(dut, **inputs)
    dq_tick, _, diagnostics_tick = tick(
        dut, **inputs, osf_tick=build_tick(controller_plant, Q0, V0)
    )
    assert_allclose(dq_tick, dq_self, rtol=0, atol=1e-12)
    assert diagnostics_self[DIAG["osf_tick_used"]] == 0.0
    assert diagnostics_tick[DIAG["osf_tick_used"]] == 1.0
    assert diagnostics_tick[DIAG["osf_tick_q_offset"]] == 0.0


def test_osf_tick_terms_are_used_not_recomputed(controller_plant):
    """A tick from another configuration is obeyed: J_tick dq = dx, and the command differs
    from the self-computed one (so the port is not silently ignored)."""
    dut = make_dut(controller_plant)
    q_tick = Q0 + np.array([0, 0, 0, 0.05, -0.05, 0.05, 0.1, 0.05, 0.1])
    p_WT, R_WT, J_tick, _ = kinematics(controller_plant, q_tick)
    V_WD = np.array([0.1, -0.2, 0.05, 0.03, -0.04, 0.02])
    task = dataclasses.replace(TaskReferenceValue.hold(p_WT, R_WT), V_WD=V_WD).pack()
    inputs = dict(state=state_at(Q0), task=task, posture_vector=posture())
    dq_tick, _, diagnostics = tick(
        dut, **inputs, osf_tick=build_tick(controller_plant, q_tick, np.zeros(9))
    )
    dq_self, _, _ = tick(dut, **inputs)
    assert_allclose(J_tick @ dq_tick, V_WD, rtol=0, atol=ATOL)
    assert np.abs(dq_tick - dq_self).max() > 1e-3
    assert_allclose(diagnostics[DIAG["osf_tick_q_offset"]], 0.1)


def test_unticked_osf_tick_falls_back_to_self_computation(controller_plant):
    """The publisher's all-zero initial tick (read at t = 0) is not used: the command is the
    self-computed one, also with a tool task frame (which needs a real R_WT)."""
    dut = make_dut(controller_plant)
    p_WT, R_WT, _, _ = kinematics(controller_plant, Q0)
    task = dataclasses.replace(
        TaskReferenceValue.hold(p_WT + 0.01, R_WT),
        V_WD=np.full(6, 0.05),
        motion_mask_F=np.array([0.0, 0.0, 1.0, 1.0, 1.0, 0.0]),
        task_frame_is_tool=True,
    ).pack()
    inputs = dict(state=state_at(Q0), task=task, posture_vector=posture())
    dq_self, _, _ = tick(dut, **inputs)
    dq_zero_tick, _, diagnostics = tick(dut, **inputs, osf_tick=np.zeros(OsfTick.size()))
    assert_array_equal(dq_zero_tick, dq_self)
    assert np.abs(dq_self).max() > 1e-3
    assert diagnostics[DIAG["osf_tick_used"]] == 0.0


@pytest.mark.parametrize("bad_input", ["state", "task_reference", "posture_reference", "osf_tick"])
def test_nonfinite_input_gives_zero_command_and_flag(controller_plant, bad_input):
    """A NaN anywhere in the inputs zeroes the command and raises the flag."""
    dut = make_dut(controller_plant)
    p_WT, R_WT, _, _ = kinematics(controller_plant, Q0)
    inputs = dict(
        state=state_at(Q0),
        task=dataclasses.replace(TaskReferenceValue.hold(p_WT, R_WT), V_WD=np.full(6, 0.1)).pack(),
        posture_vector=posture(q_d=Q0),
        osf_tick=build_tick(controller_plant, Q0, np.zeros(9)),
    )
    key = {"task_reference": "task", "posture_reference": "posture_vector"}.get(
        bad_input, bad_input
    )
    inputs[key] = inputs[key].copy()
    inputs[key][1] = np.nan
    dq, base, diagnostics = tick(dut, **inputs)
    assert_array_equal(dq, np.zeros(9))
    assert_array_equal(base, np.zeros(3))
    assert diagnostics[DIAG["nonfinite"]] == 1.0


def test_period_and_no_direct_feedthrough(controller_plant):
    """The update is periodic at period_s and no output depends directly on an input."""
    dut = make_dut(controller_plant, period_s=0.005)
    assert dut.GetUniquePeriodicDiscreteUpdateAttribute().period_sec() == 0.005
    assert dut.GetUniquePeriodicDiscreteUpdateAttribute().offset_sec() == 0.0
    assert not dut.HasAnyDirectFeedthrough()
    for name in ("base_velocity", "joint_velocity", "diagnostics"):
        port = dut.GetOutputPort(name)
        for input_name in ("state", "task_reference", "posture_reference", "osf_tick"):
            assert not dut.HasDirectFeedthrough(
                dut.GetInputPort(input_name).get_index(), port.get_index()
            )
    assert dut.GetOutputPort("diagnostics").size() == len(DIAGNOSTICS)


def test_outputs_start_at_zero_before_the_first_tick(controller_plant):
    dut = make_dut(controller_plant)
    context = dut.CreateDefaultContext()
    assert_array_equal(dut.GetOutputPort("base_velocity").Eval(context), np.zeros(3))
    assert_array_equal(dut.GetOutputPort("joint_velocity").Eval(context), np.zeros(9))


def test_command_changes_only_every_period(controller_plant):
    """Under a moving reference, the held command changes only at multiples of 5 ms."""
    builder = DiagramBuilder()
    dut = builder.AddNamedSystem("velocity_controller", make_dut(controller_plant, period_s=0.005))
    p_WT, R_WT, _, _ = kinematics(controller_plant, Q0)
    task_config = TaskConfig(
        p0_W=list(p_WT),
        rpy0_W=[0.0, 0.0, 0.0],
        sine_amplitude_W=[0.05, 0.02, 0.0],
        sine_period_s=0.2,
        ramp_s=0.0,
    )
    task_source = builder.AddNamedSystem("task", TaskReferenceSource(task_config))
    state_source = builder.AddNamedSystem("state", ConstantVectorSource(state_at(Q0)))
    posture_source = builder.AddNamedSystem("posture", ConstantVectorSource(posture()))
    builder.Connect(task_source.GetOutputPort("task_reference"), dut.GetInputPort("task_reference"))
    builder.Connect(state_source.get_output_port(), dut.GetInputPort("state"))
    builder.Connect(posture_source.get_output_port(), dut.GetInputPort("posture_reference"))
    log = builder.AddNamedSystem("log", VectorLogSink(3, publish_period=0.001))
    builder.Connect(dut.GetOutputPort("base_velocity"), log.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.1)
    data = log.FindLog(simulator.get_context())
    times, values = data.sample_times(), data.data()
    changed = np.any(np.abs(np.diff(values, axis=1)) > 0.0, axis=0)
    # A step publishes at its end and updates discrete state at its start, so an update at
    # t = 5k ms is first logged at 5k + 1 ms: every change must start from a sample at 5k ms.
    change_from = times[:-1][changed]
    assert len(change_from) >= 15  # the reference moves, so the command must too
    steps = change_from / 0.005
    assert_allclose(steps, np.round(steps), rtol=0, atol=1e-6)


@pytest.mark.parametrize(
    "field, value",
    [
        ("period_s", 0.0),
        ("period_s", float("nan")),
        ("period_s", 2.0),
        ("kp_position", -1.0),
        ("kp_position", float("inf")),
        ("kp_orientation", -0.1),
        ("max_task_mass_kg", 0.0),
    ],
)
def test_bad_config_raises_naming_the_field(controller_plant, field, value):
    with pytest.raises(ValueError, match=field):
        make_dut(controller_plant, **{field: value})


# velocity.base_inverse (the ablation's schemes (a) and (b)).


@pytest.mark.parametrize("from_tick", [False, True])
def test_pseudo_inverse_command_is_the_minimum_norm_solution(controller_plant, from_tick):
    """base_inverse=pseudo_inverse: with no posture, dq = pinv(J) dx, the least-norm joint
    velocity that realises the twist (J dq = dx, dq in the row space of J), where the
    paper's Jbar gives another solution of J dq = dx; with a posture, J dq still equals
    the twist and the posture moves through the paper's dynamically consistent N, exactly
    as under Jbar (only the task's inverse changes). Computed here or from an OSF tick alike
    (the tick's J is used, not its Jbar)."""
    p_WT, R_WT, J, M = kinematics(controller_plant, Q0)
    V_WD = np.array([0.1, -0.2, 0.05, 0.03, -0.04, 0.02])
    task = dataclasses.replace(TaskReferenceValue.hold(p_WT, R_WT), V_WD=V_WD).pack()
    extra = {"osf_tick": build_tick(controller_plant, Q0, V0)} if from_tick else {}
    dut = make_dut(controller_plant, base_inverse="pseudo_inverse")
    dq, base, _ = tick(dut, state=state_at(Q0), task=task, posture_vector=posture(), **extra)
    assert_allclose(dq, np.linalg.pinv(J) @ V_WD, rtol=0, atol=ATOL)
    assert_array_equal(base, dq[:3])
    paper, _, _ = tick(
        make_dut(controller_plant), state=state_at(Q0), task=task, posture_vector=posture(), **extra
    )
    assert_allclose(J @ paper, V_WD, rtol=0, atol=ATOL)
    assert np.abs(paper - dq).max() > 1e-3  # the two inverses differ at this pose
    q_d = Q0 + np.array([0.3, -0.2, 0, 0, 0, 0, 0, 0, 0])
    k = np.array([2.0, 2.0, 0, 0, 0, 0, 0, 0, 0])
    moved, _, _ = tick(
        dut, state=state_at(Q0), task=task, posture_vector=posture(q_d=q_d, k=k), **extra
    )
    assert_allclose(J @ moved, V_WD, rtol=0, atol=ATOL)
    paper_moved, _, _ = tick(
        make_dut(controller_plant),
        state=state_at(Q0),
        task=task,
        posture_vector=posture(q_d=q_d, k=k),
        **extra,
    )
    assert_allclose(moved - dq, paper_moved - paper, rtol=0, atol=ATOL)
    assert (moved - dq)[:2] @ (q_d - Q0)[:2] > 0.0
    # Not the orthogonal projector: the base follows its posture almost whole.
    projector = np.eye(9) - np.linalg.pinv(J) @ J
    assert np.abs((moved - dq) - projector @ (k * (q_d - Q0))).max() > 1e-2


def test_no_base_inverse_gives_the_base_its_posture_path_alone(controller_plant):
    """base_inverse=none (uncoordinated): the base's command is v_d - k (q - q_d) on its
    own joints whatever the task asks (a twist and a pose error change nothing), and the
    arm gets no velocity command."""
    dut = make_dut(controller_plant, base_inverse="none")
    p_WT, R_WT, _, _ = kinematics(controller_plant, Q0)
    q_d = Q0 + np.array([0.3, -0.2, 0.1, 0.5, 0, 0, 0, 0, 0])
    v_d = np.array([0.1, 0.05, 0.02, 0.3, 0, 0, 0, 0, 0])
    k = np.array([2.0, 2.0, 1.0, 1.0, 0, 0, 0, 0, 0])
    expected = v_d[:3] - k[:3] * (Q0 - q_d)[:3]
    for task in (
        TaskReferenceValue.hold(p_WT, R_WT).pack(),
        dataclasses.replace(
            TaskReferenceValue.hold(p_WT + 0.02, R_WT), V_WD=np.full(6, 0.1)
        ).pack(),
    ):
        dq, base, _ = tick(
            dut, state=state_at(Q0), task=task, posture_vector=posture(q_d=q_d, v_d=v_d, k=k)
        )
        assert_allclose(base, expected, rtol=0, atol=1e-15)
        assert_array_equal(dq[3:], np.zeros(6))


def test_no_base_inverse_runs_the_arm_only_torque_law():
    """The diagram of the uncoordinated scheme runs the torque loop on the arm's six joints
    (as for a still base under the arm law), and the paper's scheme on all nine."""
    from mobile_osf.diagrams.experiment import arm_only_law
    from mobile_osf.diagrams.run import build_scenario

    assert arm_only_law(
        build_scenario("free_motion_high", overrides=["velocity.base_inverse=none"])
    )
    assert not arm_only_law(build_scenario("free_motion_high"))
    assert not arm_only_law(
        build_scenario("free_motion_high", overrides=["velocity.base_inverse=pseudo_inverse"])
    )
    assert arm_only_law(build_scenario("force_stationary"))


def test_uncoordinated_scheme_refuses_a_feed_forward_on_the_arm_command():
    """base_inverse=none sends the arm no velocity command: a joint feed-forward that would
    follow it is refused, naming the field, instead of silently doing nothing."""
    from mobile_osf.diagrams.run import build_scenario
    from mobile_osf.diagrams.scenario import ScenarioError

    with pytest.raises(ScenarioError, match="friction_compensation.use_command"):
        build_scenario(
            "free_motion_high",
            overrides=["velocity.base_inverse=none", "friction_compensation.use_command=true"],
        )
    build_scenario(
        "free_motion_high",
        overrides=["velocity.base_inverse=none", "friction_compensation.use_command=false"],
    )


@pytest.mark.parametrize("tool_frame", [False, True])
def test_compiled_law_matches_the_numpy_reference(controller_plant, tool_frame):
    """The ticks through osf_tick run tick_kernels.velocity_command; it gives the numpy
    reference's command and diagnostics to 1e-12 on random configurations, ticks taken
    elsewhere, references, masks and posture terms (and the reference itself when not
    compiled)."""
    rng = np.random.default_rng(11)
    fast = NullSpaceVelocityController(controller_plant, VelocityControllerConfig(), compiled=True)
    slow = NullSpaceVelocityController(controller_plant, VelocityControllerConfig(), compiled=False)
    assert fast.compiled and not slow.compiled
    worst = worst_e_R = 0.0
    for _ in range(40):
        q = Q0 + rng.normal(scale=0.3, size=9)
        q_tick = q + rng.normal(scale=0.02, size=9)
        p_WT, R_WT, _, _ = kinematics(controller_plant, q_tick)
        mask = rng.integers(0, 2, size=6).astype(float)
        task = dataclasses.replace(
            TaskReferenceValue.hold(
                p_WT + rng.normal(scale=0.02, size=3),
                RotationMatrix(RollPitchYaw(rng.normal(scale=0.2, size=3))).matrix() @ R_WT,
            ),
            V_WD=rng.normal(scale=0.1, size=6),
            motion_mask_F=mask,
            task_frame_is_tool=tool_frame,
            position_mask_W=rng.integers(0, 2, size=3).astype(float),
        ).pack()
        k = np.where(rng.random(9) < 0.5, rng.uniform(0.1, 3.0, 9), 0.0)
        inputs = dict(
            state=state_at(q, rng.normal(scale=0.1, size=9)),
            task=task,
            posture_vector=posture(
                q_d=q + rng.normal(scale=0.1, size=9), v_d=rng.normal(size=9), k=k
            ),
            osf_tick=build_tick(controller_plant, q_tick, rng.normal(scale=0.1, size=9)),
        )
        dq_fast, _, diagnostics_fast = tick(fast, **inputs)
        dq_slow, _, diagnostics_slow = tick(slow, **inputs)
        assert_allclose(dq_fast, dq_slow, rtol=0, atol=1e-12)
        assert_allclose(diagnostics_fast, diagnostics_slow, rtol=0, atol=1e-12)
        assert diagnostics_fast[DIAG["osf_tick_used"]] == 1.0
        worst = max(worst, np.abs(dq_slow).max())
        worst_e_R = max(worst_e_R, diagnostics_slow[DIAG["orientation_error_rad"]])
    assert worst > 0.1 and worst_e_R > 0.1  # not all near zero


@pytest.mark.parametrize("compiled", [True, False])
def test_nonfinite_feed_forward_on_an_unweighted_joint_is_flagged(controller_plant, compiled):
    """A non-finite v_d where k = 0 (a term the law multiplies by zero) still makes the
    tick's inputs non-finite: zero command and the flag, compiled or not."""
    dut = NullSpaceVelocityController(
        controller_plant, VelocityControllerConfig(), compiled=compiled
    )
    p_WT, R_WT, _, _ = kinematics(controller_plant, Q0)
    task = TaskReferenceValue.hold(p_WT, R_WT).pack()
    v_d = np.zeros(9)
    v_d[5] = np.nan
    k = np.array([1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    dq, _, diagnostics = tick(
        dut,
        state=state_at(Q0),
        task=task,
        posture_vector=posture(q_d=Q0, v_d=v_d, k=k),
        osf_tick=build_tick(controller_plant, Q0, np.zeros(9)),
    )
    assert_array_equal(dq, np.zeros(9))
    assert diagnostics[DIAG["nonfinite"]] == 1.0
