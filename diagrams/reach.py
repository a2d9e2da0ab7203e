"""Which part of a workpiece's upper surface the pad can reach at all: per cell of the
polished-area map's grid, an IK solution (diagrams/ik.py) with the pad on the surface
along its inward normal, the base free but on the cell's side of the part, clear of the
stand. Ground truth for the report (it uses the surface, which the controllers never
see): the coverage of the reachable part is reported beside the whole's."""

import math

import numpy as np
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.solvers import Solve

from mobile_osf import models
from mobile_osf.diagrams.coverage import DoseGrid
from mobile_osf.diagrams.scenario import DEFAULT_Q0

# The base's centre stays this far beside the footprint's centre line (y), m: the
# stand's half width (0.25, models/canopy.sdf) plus the chassis radius (0.30) plus 5 cm.
BASE_CLEARANCE_Y_M = 0.60


def ik_plant() -> MultibodyPlant:
    """The robot alone on a continuous plant (no scene: the reach, not collisions)."""
    plant = MultibodyPlant(time_step=0.0)
    models.add_mobile_puma(plant, Parser(plant))
    plant.Finalize()
    return plant


def _pad_at(plant, p_W: np.ndarray, z_W: np.ndarray):
    """The IK program with the pad centre at ``p_W`` (0.1 mm) and its +Z along ``z_W``
    (1 mrad), joint limits kept: ``(prog, q)``, for the callers to add their own terms."""
    ik = InverseKinematics(plant, with_joint_limits=True)
    tool = plant.GetFrameByName("tool_tip")
    world = plant.world_frame()
    tol = np.full(3, 1e-4)
    ik.AddPositionConstraint(tool, np.zeros(3), world, p_W - tol, p_W + tol)
    ik.AddAngleBetweenVectorsConstraint(tool, [0.0, 0.0, 1.0], world, z_W, 0.0, 1e-3)
    return ik.get_mutable_prog(), ik.q()


def reachable(
    plant: MultibodyPlant,
    p_WT: np.ndarray,
    z_W: np.ndarray,
    side: float,
    q_guess: np.ndarray,
    *,
    clearance_y_m: float = BASE_CLEARANCE_Y_M,
) -> tuple[bool, np.ndarray]:
    """Whether the pad reaches ``p_WT`` with its +Z along ``z_W`` (the inward normal) from
    some base pose with ``side * y >= clearance_y_m`` (joint limits kept); and that q."""
    prog, q = _pad_at(plant, p_WT, z_W)
    if side < 0:
        prog.AddBoundingBoxConstraint(-100.0, -clearance_y_m, q[1])
    else:
        prog.AddBoundingBoxConstraint(clearance_y_m, 100.0, q[1])
    prog.AddQuadraticErrorCost(np.eye(len(q_guess)), q_guess, q)
    prog.SetInitialGuess(q, q_guess)
    result = Solve(prog)
    return result.is_success(), result.GetSolution(q)


def reachability_map(grid: DoseGrid, X_WB_translation: np.ndarray) -> np.ndarray:
    """(ny x nx) bool: the upper-surface cells of ``grid`` (the workpiece's body frame B,
    translated by ``X_WB_translation`` in the world) whose centre the pad reaches from the
    base on the cell's side (y <= 0: the -y side)."""
    plant = ik_plant()
    xc, yc = grid.centers()
    surface = grid.surface
    out = np.zeros(grid.upper.shape, bool)
    seed = np.array(DEFAULT_Q0, float)
    for j, i in zip(*np.nonzero(grid.upper), strict=True):
        x, y = xc[j, i], yc[j, i]
        p_B = np.array([x, y, float(surface.height(np.array(x), np.array(y)))])
        n_B = surface.normal(np.array(x), np.array(y))
        side = -1.0 if y <= surface.center_B[1] else 1.0
        p_W = p_B + X_WB_translation
        guess = seed.copy()
        # Facing the cell from its side: the near side's start pose, mirrored for the far.
        guess[0] = p_W[0]
        guess[1] = p_W[1] + side * 0.7
        guess[2] = -side * math.pi / 2
        ok, _ = reachable(plant, p_W, -np.asarray(n_B, float), side, guess)
        out[j, i] = ok
    return out


def _base_xy_ik(plant, p_W, z_W, base_xy, guess) -> tuple[bool, np.ndarray]:
    """IK for the pad at ``p_W`` along ``z_W`` with the base's x-y pinned (heading free)."""
    prog, qv = _pad_at(plant, p_W, z_W)
    prog.AddBoundingBoxConstraint(base_xy, base_xy, qv[:2])
    prog.AddQuadraticErrorCost(np.eye(len(guess)), guess, qv)
    prog.SetInitialGuess(qv, guess)
    result = Solve(prog)
    return result.is_success(), result.GetSolution(qv)


def path_reach(trajectory, grid: DoseGrid, X_WB_translation: np.ndarray, step_s: float = 2.0):
    """Along the planned path (every ``step_s`` on strokes and turns): whether the pad
    reaches the surface below its planned x-y, along the normal, with the base's x-y at its
    planned target (its heading free). Returns (times, pad x-y (N x 2), ok (N))."""
    plant = ik_plant()
    surface = grid.surface
    times, points, oks = [], [], []
    q = np.array(DEFAULT_Q0, float)
    for t in np.arange(trajectory.start_s, trajectory.end_s + 1e-9, step_s):
        s = trajectory.sample(float(t))
        if s.kind not in ("stroke", "turn"):
            continue
        x, y = np.array(s.pad) - X_WB_translation[:2]
        p_W = np.array([x, y, float(surface.height(np.array(x), np.array(y)))])
        p_W = p_W + X_WB_translation
        n = -np.asarray(surface.normal(np.array(x), np.array(y)), float)
        heading = math.atan2(s.pad[1] - s.base[1], s.pad[0] - s.base[0])
        seeds = [q.copy(), np.array(DEFAULT_Q0, float)]
        ok = False
        for guess in seeds:
            # The default arm joints face the tool along +y from the base: turned to face it.
            guess[:2] = s.base
            if guess is seeds[1]:
                guess[2] = heading
            ok, q_try = _base_xy_ik(plant, p_W, n, np.array(s.base), guess)
            if ok:
                q = q_try
                break
        if not ok:
            # The canopy is symmetric under a half turn about its vertical axis: a solution
            # at the point's image, turned back, seeds the point's own.
            c = X_WB_translation
            image = np.array([2 * c[0] - p_W[0], 2 * c[1] - p_W[1], p_W[2]])
            n_image = np.array([-n[0], -n[1], n[2]])
            base_image = 2 * c[:2] - np.array(s.base)
            guess = np.array(DEFAULT_Q0, float)
            guess[:2] = base_image
            guess[2] = heading + math.pi
            found, q_image = _base_xy_ik(plant, image, n_image, base_image, guess)
            if found:
                guess = q_image.copy()
                guess[:2] = s.base
                guess[2] = q_image[2] + math.pi
                ok, q_try = _base_xy_ik(plant, p_W, n, np.array(s.base), guess)
                if ok:
                    q = q_try
        times.append(float(t))
        points.append(s.pad)
        oks.append(ok)
    return np.array(times), np.array(points), np.array(oks)
