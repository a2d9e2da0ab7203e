"""Inverse kinematics of the tool: a joint configuration that puts ``tool_tip`` at a point
with its +Z along a given direction. Used to choose initial configurations and by the
reach tests; never by the controllers, which do not know the surface."""

import numpy as np
from pydrake.math import RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.plant import MultibodyPlant
from pydrake.solvers import Solve


def solve_tool_pose(
    plant: MultibodyPlant,
    p_WT: np.ndarray,
    z_W: np.ndarray,
    q_guess: np.ndarray,
    *,
    base_fixed: np.ndarray | None = None,
    R_WT: np.ndarray | None = None,
    position_tolerance: float = 1e-4,
    angle_tolerance: float = 1e-3,
) -> tuple[bool, np.ndarray]:
    """Solves for q with tool_tip at ``p_WT`` and tool +Z along ``z_W``.

    ``base_fixed`` pins the base's joints, the first of q ([x, y, theta] for a planar
    base); otherwise the base is free. ``R_WT``, if given, fixes
    the whole orientation (then ``z_W`` must be its third column). Returns (success, q).
    """
    ik = InverseKinematics(plant, with_joint_limits=True)
    tool = plant.GetFrameByName("tool_tip")
    world = plant.world_frame()
    tol = np.full(3, position_tolerance)
    ik.AddPositionConstraint(tool, np.zeros(3), world, p_WT - tol, p_WT + tol)
    ik.AddAngleBetweenVectorsConstraint(
        tool, np.array([0.0, 0.0, 1.0]), world, np.asarray(z_W, float), 0.0, angle_tolerance
    )
    if R_WT is not None:
        ik.AddOrientationConstraint(
            tool, RotationMatrix(), world, RotationMatrix(np.asarray(R_WT)), angle_tolerance
        )
    q = ik.q()
    prog = ik.get_mutable_prog()
    if base_fixed is not None:
        base_fixed = np.asarray(base_fixed, float)
        prog.AddBoundingBoxConstraint(base_fixed, base_fixed, q[: len(base_fixed)])
    # Stay near the guess: picks one branch (elbow up, wrist flip) out of many.
    prog.AddQuadraticErrorCost(np.eye(len(q_guess)), q_guess, q)
    prog.SetInitialGuess(q, q_guess)
    result = Solve(prog)
    return result.is_success(), result.GetSolution(q)
