"""``mobile-osf station``: the robot and scene, passively held, to look at before any of the
paper's controllers run. A joint-space inverse-dynamics controller (Drake's) holds the arm at
its initial pose with the pad resting on the canopy; the base is held still."""

import time
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain

from mobile_osf.diagrams.ik import solve_tool_pose
from mobile_osf.diagrams.scenario import Scenario, validate_scenario
from mobile_osf.diagrams.station import (
    contact_summary,
    make_controller_plant,
    make_station,
    station_plant,
    tool_pose,
)
from mobile_osf.models import NUM_JOINTS


@dataclass
class StationSummary:
    """What the passive demo measured."""

    duration_s: float
    wall_s: float
    tool_position_W: np.ndarray
    contact_force_N: float
    num_contact_faces: int


# How far the hold target puts the pad into the surface below q0's tool pose, m: enough
# for a visible contact patch and a few newtons.
PRESS_DEPTH_M = 0.003


def hold_target(scenario: Scenario, model) -> np.ndarray:
    """Joint positions with the tool PRESS_DEPTH_M below its pose at q0 (base unchanged)."""
    q0 = np.asarray(scenario.q0, float)
    ctx = model.context.Clone()
    model.plant.SetPositions(ctx, q0)
    X_WT = model.plant.CalcRelativeTransform(ctx, model.plant.world_frame(), model.tool_tip)
    R = X_WT.rotation().matrix()
    ok, q = solve_tool_pose(
        model.plant,
        X_WT.translation() - [0.0, 0.0, PRESS_DEPTH_M],
        R[:, 2],
        q0,
        base_fixed=q0[:3],
        R_WT=R,
    )
    return q if ok else q0


def make_station_demo(scenario: Scenario, meshcat: Meshcat | None = None) -> Diagram:
    """Station + a joint PD with gravity compensation holding the tool pressed
    PRESS_DEPTH_M into whatever is under its pose at ``scenario.q0``. The scenario is
    validated once, here."""
    validate_scenario(scenario)
    builder = DiagramBuilder()
    station = builder.AddNamedSystem("station", make_station(scenario, meshcat, validated=True))
    model = make_controller_plant(scenario, validated=True)
    n = NUM_JOINTS
    hold = builder.AddNamedSystem(
        "hold",
        InverseDynamicsController(
            model.plant,
            kp=np.full(n, 400.0),
            ki=np.zeros(n),
            kd=np.full(n, 40.0),
            has_reference_acceleration=False,
        ),
    )
    desired = np.concatenate([hold_target(scenario, model), np.zeros(n)])
    target = builder.AddNamedSystem("target", ConstantVectorSource(desired))
    select_arm = builder.AddNamedSystem("select_arm", MatrixGain(np.eye(n)[3:, :]))
    base_hold = builder.AddNamedSystem(
        "base_hold", ConstantVectorSource(np.concatenate([scenario.q0[:3], np.zeros(3)]))
    )
    builder.Connect(station.GetOutputPort("state"), hold.get_input_port_estimated_state())
    builder.Connect(target.get_output_port(), hold.get_input_port_desired_state())
    builder.Connect(hold.get_output_port_control(), select_arm.get_input_port())
    builder.Connect(select_arm.get_output_port(), station.GetInputPort("arm_torque"))
    builder.Connect(base_hold.get_output_port(), station.GetInputPort("base_desired_state"))
    diagram = builder.Build()
    diagram.set_name("station_demo")
    return diagram


def run_station_demo(
    *, scenario: Scenario, duration_s: float, meshcat: Meshcat | None = None
) -> StationSummary:
    """Simulates the passive demo and returns what it saw."""
    diagram = make_station_demo(scenario, meshcat)
    simulator = Simulator(diagram)
    simulator.Initialize()
    if meshcat is not None:
        meshcat.StartRecording(frames_per_second=32.0)
    start = time.perf_counter()
    simulator.AdvanceTo(duration_s)
    wall = time.perf_counter() - start
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
    station = diagram.GetSubsystemByName("station")
    plant = station_plant(station)
    plant_context = plant.GetMyContextFromRoot(simulator.get_context())
    force, faces, _ = contact_summary(plant, plant_context)
    return StationSummary(
        duration_s=duration_s,
        wall_s=wall,
        tool_position_W=tool_pose(plant, plant_context).translation(),
        contact_force_N=force,
        num_contact_faces=faces,
    )
