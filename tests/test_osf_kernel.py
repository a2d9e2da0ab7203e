"""The compiled tick (controllers/osf_kernel.py) against the numpy reference.

Both paths of OsfTorqueController (``compiled=True``: osf_kernel.tick after the Drake calls;
``compiled=False``: _update_reference) run on the same random states, references, wrenches,
contact states and previous torques; every output and state entry must agree to 1e-10
(relative, absolute below 1). The random cases are drawn so that each branch of the law is
taken (asserted): in and out of contact, debounce, force ramp, saturation, torque-rate
limit, anti-windup hold, F* clipping, the singularity floor near q5 = 0, both base_locked
values, with and without posture, each friction feed-forward on and off.
"""

import zlib

import numpy as np
import pytest

from mobile_osf.controllers import osf, osf_kernel
from mobile_osf.controllers.compiled import COMPILED_ENV, compiled_default
from mobile_osf.controllers.friction import FrictionModelConfig
from mobile_osf.controllers.layouts import NUM_JOINTS, PostureReference, TaskReference
from mobile_osf.controllers.osf_torque_controller import (
    DIAGNOSTICS,
    FrictionCompensationConfig,
    OsfGains,
    OsfTorqueController,
    diagnostics_index,
)
from mobile_osf.diagrams.scenario import Scenario
from mobile_osf.diagrams.station import make_controller_plant

N = NUM_JOINTS
TOL = 1e-10
GROUPS = ("arm_torque", "diagnostics", "osf_tick", "integral", "contact", "full_torque")
# A pose of the polishing scenarios (tool above the canopy, pad down).
Q0 = np.array([0.0, -0.72, 1.5707963267948966, 0.21, 0.63, -2.759, 0.0, -1.013, -1.36])
WRIST = 7  # q5, the PUMA's wrist bend: singular at 0


@pytest.fixture(scope="module")
def model():
    scenario = Scenario()
    scenario.controller_model.base_inertia = "full"
    return make_controller_plant(scenario)


def _assert_close(actual, expected, what):
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.shape == expected.shape, what
    bound = TOL * np.maximum(1.0, np.abs(expected))
    bad = ~(np.abs(actual - expected) <= bound)
    bad &= ~(np.isnan(actual) & np.isnan(expected))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise AssertionError(
            f"{what}[{i}]: compiled {actual.flat[i]!r} != reference {expected.flat[i]!r} "
            f"({int(bad.sum())} entries differ beyond {TOL:g})"
        )


def _groups(dut):
    return (
        dut._torque_index,
        dut._diag_index,
        dut._tick_index,
        dut._integral_index,
        dut._contact_index,
        dut._gamma_index,
    )


def _pair(model, gains, compensation, base_locked):
    """The numpy and the compiled controller; ``base_locked`` True, False, or "torque" (the
    9-joint law with a torque-controlled base)."""
    pair = [
        OsfTorqueController(
            model,
            gains,
            base_locked=base_locked is True,
            base_torque=base_locked == "torque",
            friction_compensation=compensation,
            compiled=compiled,
        )
        for compiled in (False, True)
    ]
    assert [dut.compiled for dut in pair] == [False, True]
    return pair, [dut.CreateDefaultContext() for dut in pair]


def _random_rotation(rng, angle_max):
    axis = rng.standard_normal(3)
    axis /= np.linalg.norm(axis)
    angle = rng.uniform(0.0, angle_max)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _draw(rng, model, effort):
    """One random tick: inputs, previous state, and which optional inputs are connected."""
    q = Q0 + rng.normal(0.0, 0.15, N)
    kind = rng.integers(4)
    if kind == 0:
        q[WRIST] = rng.uniform(-0.05, 0.05)  # at the wrist singularity: floored
    elif kind == 1:
        # An arm joint near, at or past one of its position limits (the joint-limit band).
        i = 3 + rng.integers(6)
        low = model.plant.GetPositionLowerLimits()[i]
        high = model.plant.GetPositionUpperLimits()[i]
        q[i] = (
            low + rng.uniform(-0.05, 0.5) if rng.random() < 0.5 else high - rng.uniform(-0.05, 0.5)
        )
    v = rng.normal(0.0, 0.3, N) * (rng.random() < 0.9)
    ctx = model.context.Clone()
    model.plant.SetPositions(ctx, q)
    X = model.plant.CalcRelativeTransform(ctx, model.plant.world_frame(), model.tool_tip)
    s = TaskReference.slices()
    ref = np.zeros(TaskReference.size())
    # Position errors up to several cm (F* is clipped beyond about 2.5 cm).
    ref[s["p_WD"]] = X.translation() + rng.normal(0.0, rng.choice([0.002, 0.03]), 3)
    angle = rng.choice([0.05, 0.5, 3.1])  # near pi too
    ref[s["R_WD"]] = (_random_rotation(rng, angle) @ X.rotation().matrix()).reshape(9)
    ref[s["V_WD"]] = rng.normal(0.0, 0.1, 6) * (rng.random() < 0.7)
    ref[s["A_WD"]] = rng.normal(0.0, 0.5, 6) * (rng.random() < 0.5)
    ref[s["position_mask_W"]] = rng.random(3) < 0.7
    masks = ([1, 1, 1, 1, 1, 1], [0, 0, 1, 1, 1, 0], [1, 1, 1, 1, 1, 0], [0, 0, 0, 1, 1, 1])
    mask = np.array(masks[rng.integers(len(masks))], float)
    if rng.random() < 0.3:
        mask = (rng.random(6) < 0.5).astype(float)
    ref[s["motion_mask_F"]] = mask
    wrench_d = rng.normal(0.0, 1.0, 6)
    wrench_d[3:] = rng.normal(0.0, 10.0, 3)
    if rng.random() < 0.2:
        wrench_d[5] = 0.0  # np.sign(0) in the approach
    ref[s["wrench_d_F"]] = wrench_d
    ref[s["task_frame_is_tool"]] = float(rng.random() < 0.6)
    # Measured wrench: near the thresholds, a contact, or an impact that saturates.
    scale = rng.choice([0.3, 1.5, 10.0, 30.0, 2000.0], p=[0.2, 0.2, 0.3, 0.2, 0.1])
    wrench = rng.normal(0.0, scale, 6)
    wrench[:3] *= 0.05
    integral = rng.uniform(-1.0, 1.0, 6) * np.array([0.2] * 3 + [2.0] * 3)
    contact = np.array(
        [
            float(rng.random() < 0.5),
            rng.choice([0.0, 0.002, 0.01]),
            rng.choice([0.0, 0.03, 0.08, 1.0]),
            # 0: before first contact (the approach holds the reference orientation);
            # > 0: contact was made (after a loss the moment axes only damp).
            rng.choice([0.0, 0.2, 0.6, 1.0], p=[0.4, 0.2, 0.2, 0.2]),
        ]
    )
    # The search bound's anchor: none, or the last contact a few mm from the tool along a
    # direction near the desired force's or against it (a commanded lift-off clears it).
    anchor = np.zeros(7)
    if rng.random() < 0.6:
        R_WF = X.rotation().matrix() if ref[s["task_frame_is_tool"]][0] else np.eye(3)
        f_d = wrench_d[3:] * (mask[3:] < 0.5)
        u = rng.normal(0.0, 1.0, 3)
        if np.linalg.norm(f_d) > 0 and rng.random() < 0.7:
            u = R_WF @ f_d * rng.choice([1.0, -1.0], p=[0.6, 0.4])
        u /= np.linalg.norm(u)
        anchor = np.concatenate([[1.0], X.translation() - u * rng.uniform(-0.002, 0.01), u])
    # The edge rule's cut held from the last tick (read only in contact).
    cut = rng.choice([0.0, 0.4, 1.0])
    # The anchor's age: fresh, or about to expire (SEARCH_HOLD_S = 3 s).
    age = rng.choice([0.0, 1.0, 2.9995, 3.5], p=[0.5, 0.3, 0.1, 0.1]) if anchor[0] else 0.0
    contact = np.concatenate([contact, anchor, [cut, age]])
    # The torque applied now: near the command (no limit) or far from it (rate-limited).
    tau_prev = rng.uniform(-0.5, 0.5, 6) * effort
    posture = None
    if rng.random() < 0.7:
        p = PostureReference.slices()
        posture = np.zeros(PostureReference.size())
        posture[p["q_d"]] = Q0 + rng.normal(0.0, 0.1, N)
        posture[p["v_d"]] = rng.normal(0.0, 0.1, N)
        posture[p["k"]] = rng.uniform(0.0, 2.0, N)
    command = rng.normal(0.0, 0.3, N) if rng.random() < 0.6 else None
    x = np.concatenate([q, v])
    return x, wrench, ref, integral, contact, tau_prev, posture, command


def _set(dut, ctx, case):
    x, wrench, ref, integral, contact, tau_prev, posture, command = case
    dut.GetInputPort("state").FixValue(ctx, x)
    dut.GetInputPort("wrench").FixValue(ctx, wrench)
    dut.GetInputPort("task_reference").FixValue(ctx, ref)
    if posture is not None:
        dut.GetInputPort("posture_reference").FixValue(ctx, posture)
    if command is not None:
        dut.GetInputPort("joint_velocity_command").FixValue(ctx, command)
    ctx.SetDiscreteState(dut._integral_index, integral)
    ctx.SetDiscreteState(dut._contact_index, contact)
    ctx.SetDiscreteState(dut._torque_index, tau_prev)


def _compare(pair, contexts, what):
    """One tick of each path from its context; asserts every state group agrees and returns
    the reference's diagnostics."""
    updates = [
        dut.EvalUniquePeriodicDiscreteUpdate(ctx) for dut, ctx in zip(pair, contexts, strict=True)
    ]
    reference, compiled = updates
    for name, i_ref, i_cmp in zip(GROUPS, _groups(pair[0]), _groups(pair[1]), strict=True):
        _assert_close(compiled.get_value(i_cmp), reference.get_value(i_ref), f"{what}: {name}")
    return updates


GAINS = {
    "default": OsfGains(),
    "law": OsfGains(torque_rise_s=0.0, force_ramp_s=0.0),
    "debounce": OsfGains(contact_debounce_s=0.005, approach_accel_mps2=0.2, force_ramp_s=0.05),
    "limits": OsfGains(joint_limit_margin_rad=0.3, joint_limit_stiffness=80.0),
}
COMPENSATION = {
    "off": FrictionCompensationConfig(),
    "joint": FrictionCompensationConfig(joint=True),
    "all": FrictionCompensationConfig(joint=True, use_command=True, surface=True, mu_hat=0.3),
    "model": FrictionCompensationConfig(
        joint=True,
        surface=True,
        joint_model=FrictionModelConfig(
            coulomb_scale=1.3, stiction_ratio=1.4, smoothing_radps=0.05
        ),
    ),
}
SEEN = (
    "in_contact",
    "out_of_contact",
    "floored",
    "saturated",
    "rate_limited",
    "held",
    "accel_clipped",
    "ramping",
    "joint_ff",
    "surface_ff",
    "posture",
    "no_posture",
    "approach_first",
    "approach_after_loss",
    "search_bounded",
    "anchor_cleared",
    "joint_limit",
)


@pytest.mark.parametrize("base_locked", [False, True, "torque"])
@pytest.mark.parametrize("compensation", list(COMPENSATION))
@pytest.mark.parametrize("gains", list(GAINS))
def test_compiled_tick_matches_the_numpy_reference(model, gains, compensation, base_locked):
    """80 random ticks per configuration, every output and state entry to 1e-10."""
    comp = COMPENSATION[compensation]
    pair, _ = _pair(model, GAINS[gains], comp, base_locked)
    effort = model.effort_limits
    rng = np.random.default_rng(zlib.crc32(f"{gains} {compensation} {base_locked}".encode()))
    seen = dict.fromkeys(SEEN, False)
    d = diagnostics_index
    for k in range(80):
        case = _draw(rng, model, effort)
        contexts = [dut.CreateDefaultContext() for dut in pair]
        for dut, ctx in zip(pair, contexts, strict=True):
            _set(dut, ctx, case)
        reference, _ = _compare(pair, contexts, f"case {k}")
        diag = reference.get_value(pair[0]._diag_index)
        seen["in_contact"] |= diag[d("in_contact")] == 1
        seen["out_of_contact"] |= diag[d("in_contact")] == 0
        seen["floored"] |= diag[d("floored")] == 1
        seen["saturated"] |= diag[d("sat1") : d("sat6") + 1].any()
        seen["rate_limited"] |= diag[d("rate_limited")] > 0
        seen["held"] |= diag[d("int_held_mx") : d("int_held_fz") + 1].any()
        seen["accel_clipped"] |= diag[d("accel_clipped")] == 1
        seen["ramping"] |= 0 < diag[d("force_ramp")] < 1
        seen["joint_ff"] |= diag[d("joint_ff_Nm")] > 0
        seen["surface_ff"] |= diag[d("surface_ff_N")] > 0
        seen["posture" if case[6] is not None else "no_posture"] = True
        seen["search_bounded"] |= diag[d("search_bounded")] == 1
        seen["joint_limit"] |= diag[d("joint_limit_Nm")] > 0
        contact_after = reference.get_value(pair[0]._contact_index)
        seen["anchor_cleared"] |= case[4][4] == 1 and contact_after[4] == 0
        mask = case[2][TaskReference.slices()["motion_mask_F"]]
        if diag[d("in_contact")] == 0 and (mask[:3] < 0.5).any() and (mask[3:] < 0.5).any():
            seen["approach_first" if case[4][3] == 0 else "approach_after_loss"] = True
    expected = set(SEEN)
    if not comp.joint:
        expected.discard("joint_ff")
    if not comp.surface:
        expected.discard("surface_ff")
    if GAINS[gains].torque_rise_s == 0:
        expected.discard("rate_limited")
    if GAINS[gains].force_ramp_s == 0:
        expected.discard("ramping")
    if GAINS[gains].joint_limit_stiffness == 0:
        expected.discard("joint_limit")
    missing = sorted(name for name in expected if not seen[name])
    assert not missing, f"branches not exercised: {missing}"


@pytest.mark.parametrize("base_locked", [False, True, "torque"])
def test_a_run_of_ticks_stays_equal(model, base_locked):
    """40 consecutive ticks, each path carrying its own state (integral, contact, torque)
    forward, with the inputs changing every tick: the states never drift apart."""
    comp = COMPENSATION["all"]
    pair, contexts = _pair(model, GAINS["debounce"], comp, base_locked)
    rng = np.random.default_rng(7)
    x, wrench, ref, integral, contact, tau_prev, posture, command = _draw(
        rng, model, model.effort_limits
    )
    ref[TaskReference.slices()["motion_mask_F"]] = [0, 0, 1, 1, 1, 0]
    for dut, ctx in zip(pair, contexts, strict=True):
        _set(dut, ctx, (x, wrench, ref, integral, contact, tau_prev, posture, command))
    for k in range(40):
        # Approach, touch (above contact_on_N after the debounce), press, lose contact.
        force = [0.0, 3.0, 12.0, 0.1][min(k // 10, 3)] + rng.normal(0.0, 0.2)
        wrench = np.concatenate([rng.normal(0.0, 0.05, 3), [0.0, 0.0, force]])
        x = x + np.concatenate([x[N:] * 1e-3, rng.normal(0.0, 0.01, N)])
        for dut, ctx in zip(pair, contexts, strict=True):
            dut.GetInputPort("state").FixValue(ctx, x)
            dut.GetInputPort("wrench").FixValue(ctx, wrench)
        updates = _compare(pair, contexts, f"tick {k}")
        for ctx, update in zip(contexts, updates, strict=True):
            ctx.SetDiscreteState(update)


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")
def test_nonfinite_inputs_take_the_same_path(model):
    """A NaN or inf in the state, wrench or reference gives zero torque and the nonfinite
    flag on both paths; a NaN in the posture reference (which the tick does not check)
    gives the same saturated, flagged torque on both."""
    pair, _ = _pair(model, GAINS["default"], COMPENSATION["off"], False)
    rng = np.random.default_rng(3)
    for where in ("state", "wrench", "task_reference", "posture"):
        for bad in (np.nan, np.inf):
            case = list(_draw(rng, model, model.effort_limits))
            posture = np.zeros(PostureReference.size())
            case[6] = posture
            target = {"state": case[0], "wrench": case[1], "task_reference": case[2]}
            # An arm joint's q_d (the base's posture torque is zeroed before it matters).
            (target.get(where, posture))[5] = bad
            contexts = [dut.CreateDefaultContext() for dut in pair]
            for dut, ctx in zip(pair, contexts, strict=True):
                _set(dut, ctx, case)
            reference, _ = _compare(pair, contexts, f"{where} = {bad}")
            diag = reference.get_value(pair[0]._diag_index)
            if where != "posture":
                assert diag[diagnostics_index("nonfinite")] == 1
                assert not reference.get_value(pair[0]._torque_index).any()
            else:
                assert diag[diagnostics_index("sat1") : diagnostics_index("sat6") + 1].any()


def test_cholesky_solve_matches_numpy(model):
    """M^-1 J^T on random SPD matrices of both sizes, as conditioned as the PUMA's."""
    rng = np.random.default_rng(11)
    for n in (6, 9):
        for _ in range(200):
            Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
            M = (Q * 10 ** rng.uniform(-2.5, 2.5, n)) @ Q.T
            M = np.asfortranarray(0.5 * (M + M.T))
            J = rng.standard_normal((6, n))
            X = np.empty((n, 6))
            osf_kernel._cholesky_solve(M, J, X)
            expected = np.linalg.solve(M, J.T)
            np.testing.assert_allclose(X, expected, rtol=0, atol=TOL * np.abs(expected).max())


def test_symmetric_eigh_matches_numpy():
    """Eigenvalues and the floored recomposition V diag(1/max(w, floor)) V^T of random
    symmetric 6 x 6 matrices, with spread, repeated and nearly repeated eigenvalues."""
    rng = np.random.default_rng(12)
    w = np.empty(6)
    V = np.empty((6, 6))
    for k in range(2000):
        Q, _ = np.linalg.qr(rng.standard_normal((6, 6)))
        lam = 10 ** rng.uniform(-6, 1, 6)
        if k % 3 == 0:
            lam[1] = lam[0] * (1 + 1e-9)
        if k % 5 == 0:
            lam[2:4] = lam[4]
        if k % 7 == 0:
            lam[0] = -lam[0]
        A = (Q * lam) @ Q.T
        A = 0.5 * (A + A.T)
        osf_kernel._symmetric_eigh(A.copy(), w, V)
        w_np, V_np = np.linalg.eigh(A)
        np.testing.assert_allclose(w, w_np, rtol=0, atol=TOL * np.abs(w_np).max())
        np.testing.assert_allclose(V.T @ V, np.eye(6), atol=1e-13)
        floor = 1e-3
        L = (V * (1 / np.maximum(w, floor))) @ V.T
        L_np = (V_np * (1 / np.maximum(w_np, floor))) @ V_np.T
        np.testing.assert_allclose(L, L_np, rtol=0, atol=TOL * np.abs(L_np).max())


def test_orientation_error_matches_numpy():
    """Rotation vectors at small angles, generic angles and near pi (each Shepperd case)."""
    rng = np.random.default_rng(13)
    out = np.empty(3)
    for angle in (0.0, 1e-9, 1e-4, 0.3, 1.5, 3.0, np.pi - 1e-6, np.pi):
        for _ in range(50):
            R_WD = _random_rotation(rng, np.pi)
            R_WA = _random_rotation(rng, 0.0)
            axis = rng.standard_normal(3)
            axis /= np.linalg.norm(axis)
            K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            R_WA = (np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K) @ R_WD
            osf_kernel._orientation_error(R_WA, R_WD, out)
            expected = osf.orientation_error(R_WA, R_WD)
            if angle > np.pi - 1e-3:  # either sign of the axis at pi
                if np.dot(out, expected) < 0:
                    out = -out
            np.testing.assert_allclose(out, expected, rtol=0, atol=TOL)


def test_the_switch_and_the_parameter_layout(model, monkeypatch):
    """MOBILE_OSF_COMPILED=0 selects the numpy reference by default, an explicit argument
    wins, and the packed parameters hold what the controller was built with."""
    monkeypatch.setenv(COMPILED_ENV, "0")
    assert not compiled_default()
    assert not OsfTorqueController(model).compiled
    assert OsfTorqueController(model, compiled=True).compiled
    monkeypatch.setenv(COMPILED_ENV, "1")
    assert compiled_default()
    monkeypatch.delenv(COMPILED_ENV)
    assert compiled_default()
    gains = OsfGains(wn=30.0, max_task_mass_kg=500.0)
    dut = OsfTorqueController(model, gains, base_locked=True, compiled=True)
    P = osf_kernel.P
    at, size = osf_kernel.robot_offsets(9, 6, 6)  # the law on the arm's 6 joints alone
    assert dut._params.shape == (size,)
    assert dut._params[P["kp"]] == gains.kp
    assert dut._params[P["eig_floor"]] == gains.eig_floor
    assert dut._params[P["base_locked"]] == 1.0
    assert tuple(dut._params[[P["num_joints"], P["num_torque"], P["num_law"]]]) == (9, 6, 6)
    effort = dut._params[at["effort_limits"] : at["effort_limits"] + 6]
    np.testing.assert_array_equal(effort, model.effort_limits)
    law = dut._params[at["law_index"] : at["law_index"] + 6]
    np.testing.assert_array_equal(law, np.arange(3, 9))
    assert osf_kernel.num_diagnostics(6) == len(DIAGNOSTICS)


def test_a_stale_cached_layout_recompiles_the_kernel(monkeypatch):
    """The cached kernel's frozen layout constants are checked against layouts.py at import;
    when they differ (a layout changed while the cache kept the old code) every kernel
    function is recompiled."""
    from mobile_osf.controllers import osf_kernel as k

    assert tuple(k._frozen_layout()) == k._LAYOUT
    assert k._recompile_if_stale() is False
    recompiled = []
    for name in ("_frozen_layout", "inputs_finite", "_orientation_error", "_cholesky_solve",
                 "_symmetric_eigh", "tick"):  # fmt: skip
        function = getattr(k, name)
        if hasattr(function, "recompile"):
            monkeypatch.setattr(function, "recompile", lambda n=name: recompiled.append(n))
    monkeypatch.setattr(k, "_LAYOUT", (*k._LAYOUT[:-1], k._LAYOUT[-1] + 1))
    assert k._recompile_if_stale() is True
    assert "tick" in recompiled or not hasattr(k.tick, "recompile")


@pytest.mark.parametrize("base_locked", [False, True])
def test_the_edge_rule_matches_the_numpy_reference(model, base_locked):
    """The edge rule's branches, which random draws rarely reach (in contact, no moment
    axis, past the force ramp): centres of pressure across the smoothstep, forces below and
    above the trust gate, held cuts to release, a cut below contact_on_N; both paths agree
    and every branch is taken."""
    pair, _ = _pair(model, GAINS["default"], COMPENSATION["off"], base_locked)
    rng = np.random.default_rng(11)
    seen = {"partial": False, "full": False, "held": False, "released": False}
    d = diagnostics_index
    for k in range(80):
        x, _, ref, integral, contact, tau_prev, posture, command = _draw(
            rng, model, model.effort_limits
        )
        s = TaskReference.slices()
        ref[s["motion_mask_F"]] = [1, 1, 1, 1, 1, 0]
        f_d = rng.choice([3.0, 10.0, 20.0])
        ref[s["wrench_d_F"]] = [0, 0, 0, 0, 0, f_d]
        R_WF = ref[s["R_WD"]].reshape(3, 3) if ref[s["task_frame_is_tool"]][0] else np.eye(3)
        u = R_WF[:, 2] if ref[s["task_frame_is_tool"]][0] else np.array([0.0, 0.0, 1.0])
        # Below the trust gate (the cut held) or above it.
        f_n = f_d * (rng.uniform(0.1, 0.3) if rng.random() < 0.4 else rng.uniform(0.5, 1.5))
        r = rng.uniform(0.0, 0.06) * np.cross(u, rng.normal(size=3))
        wrench = np.concatenate([np.cross(r, f_n * u), f_n * u])
        contact[:4] = [1.0, 0.0, 1.0, 1.0]  # in contact, past the ramp
        contact[11] = rng.choice([0.0, 0.3, 0.9, 1.0])
        case = (x, wrench, ref, integral, contact, tau_prev, posture, command)
        contexts = [dut.CreateDefaultContext() for dut in pair]
        for dut, ctx in zip(pair, contexts, strict=True):
            _set(dut, ctx, case)
        reference, _ = _compare(pair, contexts, f"edge case {k}")
        diag = reference.get_value(pair[0]._diag_index)
        cut = 1.0 - diag[d("edge_scale")]
        if diag[d("in_contact")] == 1:
            seen["partial"] |= 0 < cut < 1
            seen["full"] |= cut == 1
            seen["held"] |= abs(cut - contact[11]) < 1e-12 and 0 < cut < 1
            seen["released"] |= 0 < cut < contact[11] - 1e-12
    assert all(seen.values()), seen
