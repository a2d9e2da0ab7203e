"""Vector layouts shared by the controllers' ports.

Ports carry plain vectors (cheap to log, fix and slice); these classes name the slices so
no caller indexes by hand. Conventions: spatial vectors are [rotational(3); translational(3)]
as Drake orders them; rotation matrices are flattened row-major.
"""

from dataclasses import dataclass

import numpy as np

NUM_JOINTS = 9
NUM_BASE = 3
NUM_ARM = 6


class _Layout:
    """A named sequence of slices into one vector."""

    FIELDS: tuple[tuple[str, int], ...] = ()

    @classmethod
    def size(cls) -> int:
        return sum(n for _, n in cls.FIELDS)

    @classmethod
    def slices(cls) -> dict[str, slice]:
        out, start = {}, 0
        for name, n in cls.FIELDS:
            out[name] = slice(start, start + n)
            start += n
        return out


class TaskReference(_Layout):
    """The operational-space task: desired motion of ``tool_tip``, desired wrench, and which
    task-frame axes are motion- or force-controlled.

    - ``p_WD`` desired position in world, m; ``R_WD`` desired orientation (row-major).
    - ``V_WD`` desired spatial velocity [w; v] in world; ``A_WD`` its derivative.
    - ``position_mask_W`` which world components of ``p_WD`` are meaningful (1) or ignored (0):
      polishing an unknown surface gives a path in x, y only, never a height.
    - ``wrench_d_F`` desired wrench [m; f] the tool applies to the environment, in the task
      frame F, N m and N.
    - ``motion_mask_F`` 1 for motion-controlled, 0 for force-controlled axes
      [rx, ry, rz, x, y, z] of F.
    - ``task_frame_is_tool`` 0: F is the world frame; 1: F is the tool frame (moves with it).
    """

    FIELDS = (
        ("p_WD", 3),
        ("R_WD", 9),
        ("V_WD", 6),
        ("A_WD", 6),
        ("position_mask_W", 3),
        ("wrench_d_F", 6),
        ("motion_mask_F", 6),
        ("task_frame_is_tool", 1),
    )


class PostureReference(_Layout):
    """Null-space posture: ``V = 1/2 sum k_i (q_i - q_d_i)^2`` with a feed-forward velocity.

    - ``q_d`` desired joint positions (9); ``v_d`` their time derivative (9), the feed-forward
      of a posture that follows a trajectory (the base ellipse).
    - ``k`` weights (9, >= 0; 0 leaves the joint out), units 1/s in the velocity law.
    """

    FIELDS = (("q_d", NUM_JOINTS), ("v_d", NUM_JOINTS), ("k", NUM_JOINTS))


class OsfTick(_Layout):
    """What the torque controller computed at its last tick, for the velocity controller to
    reuse instead of recomputing (the OSF quantities are computed once per tick).

    ``p_WT``, ``R_WT`` pose of tool_tip; ``V_WT`` its spatial velocity; ``J`` (6x9),
    ``Jbar`` (9x6) and ``N`` (9x9) flattened row-major; ``q`` the positions they were
    computed at.
    """

    FIELDS = (
        ("q", NUM_JOINTS),
        ("p_WT", 3),
        ("R_WT", 9),
        ("V_WT", 6),
        ("J", 6 * NUM_JOINTS),
        ("Jbar", NUM_JOINTS * 6),
        ("N", NUM_JOINTS * NUM_JOINTS),
    )


@dataclass(frozen=True)
class TaskReferenceValue:
    """An unpacked TaskReference, for building and reading reference vectors."""

    p_WD: np.ndarray
    R_WD: np.ndarray
    V_WD: np.ndarray
    A_WD: np.ndarray
    position_mask_W: np.ndarray
    wrench_d_F: np.ndarray
    motion_mask_F: np.ndarray
    task_frame_is_tool: bool

    def pack(self) -> np.ndarray:
        """The reference as a TaskReference vector."""
        return np.concatenate(
            [
                self.p_WD,
                np.asarray(self.R_WD).reshape(9),
                self.V_WD,
                self.A_WD,
                self.position_mask_W,
                self.wrench_d_F,
                self.motion_mask_F,
                [1.0 if self.task_frame_is_tool else 0.0],
            ]
        ).astype(float)

    @staticmethod
    def unpack(vector: np.ndarray) -> "TaskReferenceValue":
        """Reads a TaskReference vector."""
        s = TaskReference.slices()
        return TaskReferenceValue(
            p_WD=vector[s["p_WD"]],
            R_WD=vector[s["R_WD"]].reshape(3, 3),
            V_WD=vector[s["V_WD"]],
            A_WD=vector[s["A_WD"]],
            position_mask_W=vector[s["position_mask_W"]],
            wrench_d_F=vector[s["wrench_d_F"]],
            motion_mask_F=vector[s["motion_mask_F"]],
            task_frame_is_tool=bool(vector[s["task_frame_is_tool"]][0] > 0.5),
        )

    @staticmethod
    def hold(p_WD: np.ndarray, R_WD: np.ndarray) -> "TaskReferenceValue":
        """Hold a pose with all six axes motion-controlled (world task frame)."""
        return TaskReferenceValue(
            p_WD=np.asarray(p_WD, float),
            R_WD=np.asarray(R_WD, float),
            V_WD=np.zeros(6),
            A_WD=np.zeros(6),
            position_mask_W=np.ones(3),
            wrench_d_F=np.zeros(6),
            motion_mask_F=np.ones(6),
            task_frame_is_tool=False,
        )
