"""The controller's own model of the robot, as the controllers receive it."""

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, ModelInstanceIndex
from pydrake.systems.framework import Context


@dataclass
class ControllerPlant:
    """A continuous MultibodyPlant of the robot (no scene, no contact), a context holding
    its parameters (e.g. the simplified base inertia), and the frames the controllers use.
    The context is a template: each controller clones it once and keeps the clone as scratch.
    """

    plant: MultibodyPlant
    context: Context
    tool_tip: Frame
    arm: ModelInstanceIndex

    @property
    def effort_limits(self) -> np.ndarray:
        """Arm effort limits (6, N m) from the model."""
        return np.array(
            [
                self.plant.get_joint_actuator(i).effort_limit()
                for i in self.plant.GetJointActuatorIndices(self.arm)
            ]
        )
