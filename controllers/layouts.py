"""Vector layouts shared by the controllers' ports.

Ports carry plain vectors (cheap to log, fix and slice); these classes name the slices so
no caller indexes by hand. Conventions: spatial vectors are [rotational(3); translational(3)]
as Drake orders them; rotation matrices are flattened row-major.
"""

import functools
from dataclasses import dataclass

import numpy as np

# The sizes of the built-in robot, the PUMA 560 on the Nomad XR4000: q = [x, y, theta,
# q1..q6]. The controllers take theirs from their ControllerPlant (any robot); these size
# the PUMA's references, logs and tests.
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


@functools.cache
def posture_layout(num_joints: int) -> type[_Layout]:
    """The PostureReference layout of a robot with ``num_joints`` joints (n below).

    Null-space posture: ``V = 1/2 sum k_i (q_i - q_d_i)^2`` with a feed-forward velocity.

    - ``q_d`` desired joint positions (n); ``v_d`` their time derivative (n), the
      feed-forward of a posture that follows a trajectory (the base ellipse).
    - ``k`` weights (n, >= 0; 0 leaves the joint out), units 1/s in the velocity law.
    All three in the order of the robot's q.
    """
    n = _joint_count(num_joints)
    return type(
        f"PostureReference{n}",
        (_Layout,),
        {"FIELDS": (("q_d", n), ("v_d", n), ("k", n)), "__doc__": posture_layout.__doc__},
    )


@functools.cache
def osf_tick_layout(num_joints: int) -> type[_Layout]:
    """The OsfTick layout of a robot with ``num_joints`` joints (n below).

    What the torque controller computed at its last tick, for the velocity controller to
    reuse instead of recomputing (the OSF quantities are computed once per tick).

    ``p_WT``, ``R_WT`` pose of tool_tip; ``V_WT`` its spatial velocity; ``J`` (6 x n),
    ``Jbar`` (n x 6) and ``N`` (n x n) flattened row-major, columns and rows in the order of
    q; ``q`` the positions they were computed at.
    """
    n = _joint_count(num_joints)
    fields = (
        ("q", n),
        ("p_WT", 3),
        ("R_WT", 9),
        ("V_WT", 6),
        ("J", 6 * n),
        ("Jbar", n * 6),
        ("N", n * n),
    )
    return type(f"OsfTick{n}", (_Layout,), {"FIELDS": fields, "__doc__": osf_tick_layout.__doc__})


def _joint_count(num_joints: int) -> int:
    if isinstance(num_joints, bool) or not isinstance(num_joints, int | np.integer):
        raise TypeError(f"num_joints must be an integer, got {num_joints!r}")
    if num_joints < 1:
        raise ValueError(f"num_joints must be >= 1, got {num_joints}")
    return int(num_joints)


PostureReference = posture_layout(NUM_JOINTS)
"""The built-in robot's PostureReference (9 joints)."""

OsfTick = osf_tick_layout(NUM_JOINTS)
"""The built-in robot's OsfTick (9 joints)."""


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
