"""The controller's own model of the robot, as the controllers receive it, and its joint split.

The paper's method needs only to know which joints take torque (typically the arm's) and
which take only a velocity command (typically the base's): the split may be any partition
of the robot's one-degree-of-freedom joints, in any order in q. Every port size and layout
of the controllers is derived from it (:attr:`ControllerPlant.num_joints`,
:attr:`ControllerPlant.torque_indices`, :attr:`ControllerPlant.velocity_indices`).
"""

from dataclasses import dataclass, field

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JointIndex
from pydrake.systems.framework import Context

from mobile_osf.controllers.friction import PUMA560_FRICTION, FrictionTable

# The PUMA 560 on the Nomad XR4000 (SPEC section 1): q = [x, y, theta, q1..q6].
PUMA_XR4000_VELOCITY_JOINTS = ("x", "y", "theta")
PUMA_XR4000_TORQUE_JOINTS = tuple(f"joint{i}" for i in range(1, 7))


def _moving_joints(plant: MultibodyPlant) -> dict[str, object]:
    """The plant's joints with at least one velocity, by name (each name once)."""
    joints = {}
    for index in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(index))
        if joint.num_velocities() == 0:
            continue
        if joint.num_velocities() != 1 or joint.num_positions() != 1:
            raise ValueError(
                f"joint {joint.name()!r} has {joint.num_positions()} positions and "
                f"{joint.num_velocities()} velocities: the controllers take 1-DOF joints only "
                "(prismatic or revolute)"
            )
        if joint.name() in joints:
            raise ValueError(
                f"joint name {joint.name()!r} appears in more than one model instance: "
                "the joint split names joints, so each name must be unique"
            )
        joints[joint.name()] = joint
    return joints


@dataclass
class ControllerPlant:
    """A continuous MultibodyPlant of the robot (no scene, no contact), a context holding
    its parameters (e.g. the simplified base inertia), the operational frame, and the joint
    split. The context is a template: each controller clones it once and keeps the clone as
    scratch.

    - ``velocity_joints``: names of the joints that take only a velocity command (the
      base's), in the order of the velocity controller's ``base_velocity`` output.
    - ``torque_joints``: names of the torque-controlled joints (the arm's), in the order of
      the torque controller's ``arm_torque`` output; each needs an actuator (its effort
      limit bounds the torque).
    Together they name every moving joint of the plant exactly once, 1-DOF joints only.
    - ``friction``: the torque joints' friction table for the joint friction feed-forward
      (FrictionCompensationConfig.joint), one entry per torque joint; None if the robot has
      none (the feed-forward is then refused).

    Bad input (an unknown joint, a joint in both lists or in neither, a frame not on the
    plant, a torque joint without an actuator) raises ValueError with a one-line message.
    """

    plant: MultibodyPlant
    context: Context
    tool_tip: Frame
    velocity_joints: tuple[str, ...] = PUMA_XR4000_VELOCITY_JOINTS
    torque_joints: tuple[str, ...] = PUMA_XR4000_TORQUE_JOINTS
    friction: FrictionTable | None = PUMA560_FRICTION
    # Derived in __post_init__.
    velocity_indices: np.ndarray = field(init=False, repr=False)
    torque_indices: np.ndarray = field(init=False, repr=False)
    effort_limits: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        plant = self.plant
        self.velocity_joints = tuple(self.velocity_joints)
        self.torque_joints = tuple(self.torque_joints)
        if self.tool_tip.GetParentPlant() is not plant:
            raise ValueError(
                f"tool_tip: frame {self.tool_tip.name()!r} is not a frame of the controller plant"
            )
        joints = _moving_joints(plant)
        if plant.num_positions() != len(joints) or plant.num_velocities() != len(joints):
            raise ValueError(
                f"the controller plant has {plant.num_positions()} positions and "
                f"{plant.num_velocities()} velocities for {len(joints)} joints: 1-DOF "
                "joints only"
            )
        for field_name, names in (
            ("velocity_joints", self.velocity_joints),
            ("torque_joints", self.torque_joints),
        ):
            for name in names:
                if name not in joints:
                    raise ValueError(
                        f"{field_name}: no joint named {name!r} in the controller plant (its "
                        f"joints: {', '.join(joints)})"
                    )
            repeated = sorted({n for n in names if names.count(n) > 1})
            if repeated:
                raise ValueError(f"{field_name}: joint {repeated[0]!r} is named twice")
        both = [n for n in self.velocity_joints if n in self.torque_joints]
        if both:
            raise ValueError(
                f"joint {both[0]!r} is in both velocity_joints and torque_joints: a joint "
                "takes either a velocity or a torque command"
            )
        neither = [n for n in joints if n not in self.velocity_joints + self.torque_joints]
        if neither:
            raise ValueError(
                f"joint {neither[0]!r} is in neither velocity_joints nor torque_joints: "
                "every moving joint of the controller plant takes one of the two"
            )
        if not self.torque_joints:
            raise ValueError("torque_joints: at least one joint must take torque")
        self.velocity_indices = np.array(
            [joints[n].velocity_start() for n in self.velocity_joints], dtype=np.int64
        )
        self.torque_indices = np.array(
            [joints[n].velocity_start() for n in self.torque_joints], dtype=np.int64
        )
        for array in (self.velocity_indices, self.torque_indices):
            array.flags.writeable = False
        actuated = {}
        for index in plant.GetJointActuatorIndices():
            actuator = plant.get_joint_actuator(index)
            actuated[actuator.joint().name()] = actuator.effort_limit()
        missing = [n for n in self.torque_joints if n not in actuated]
        if missing:
            raise ValueError(
                f"torque_joints: joint {missing[0]!r} has no actuator in the controller plant "
                "(its effort limit bounds the torque)"
            )
        self.effort_limits = np.array([actuated[n] for n in self.torque_joints])
        self.effort_limits.flags.writeable = False
        if self.friction is not None and self.friction.size != len(self.torque_joints):
            raise ValueError(
                f"friction: the table has {self.friction.size} joints, the robot "
                f"{len(self.torque_joints)} torque joints"
            )

    @property
    def num_joints(self) -> int:
        """Number of joints (= positions = velocities) of the controller plant."""
        return self.plant.num_velocities()

    @property
    def num_torque_joints(self) -> int:
        return len(self.torque_joints)

    @property
    def num_velocity_joints(self) -> int:
        return len(self.velocity_joints)

    @property
    def is_velocity_joint(self) -> np.ndarray:
        """One flag per joint of q: True for a velocity-controlled joint."""
        flags = np.zeros(self.num_joints, dtype=bool)
        flags[self.velocity_indices] = True
        return flags
