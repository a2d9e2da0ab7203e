"""PolishingDose: the polished-area map against the physics it integrates, on a real Drake
plant (the pad on the project's compliant table, hydroelastic contact, the project's plant
settings): pressed still, the Preston dose stays zero and the dwell is the normal force's
impulse; sliding at a known speed and force, the dose is F v t; moving only along the
surface's normal is no sliding."""

import json

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    PdControllerGains,
    PrismaticJoint,
    SpatialInertia,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource, Sine

from mobile_osf import models
from mobile_osf.diagrams.coverage import make_dose_grid
from mobile_osf.diagrams.polishing_dose import (
    CoverageConfig,
    PolishingDose,
    face_contributions,
    workpiece_surface,
)
from mobile_osf.diagrams.run import build_scenario, run
from mobile_osf.diagrams.scenario import Scenario, ScenarioError

TABLE_TOP_Z = 0.62  # models/table_scene.dmd.yaml
PAD_RADIUS_M = 0.05  # models/polishing_tool.sdf
TOOL_TIP_Z = 0.18  # tool_tip (the pad's face) along the tool's Z
START_X = -0.15
CONFIG = CoverageConfig(enabled=True, period_s=0.01, cell_m=0.02, preston_coefficient=2.0)


def pad_on_table(
    *,
    speed_mps: float = 0.0,
    lift_N: float = 0.0,
    wobble_N: float = 0.0,
    representation: str = "polygon",
):
    """The polishing tool on two prismatic joints above the table: x driven at
    ``speed_mps`` by a stiff velocity loop, z free (the pad face down, resting on the table
    under its weight less ``lift_N``, plus a 5 Hz force of amplitude ``wobble_N`` along z),
    the contact surfaces made of polygons or triangles (``representation``). Returns
    (diagram, plant, dut, normal force N)."""
    builder = DiagramBuilder()
    config = Scenario().plant
    config.contact_surface_representation = representation
    plant, scene_graph = AddMultibodyPlant(config, builder)
    parser = Parser(plant)
    models.configure_parser(parser)
    parser.AddModels(url=models.SCENES["table"])
    (tool,) = parser.AddModels(url=models.package_url("polishing_tool.sdf"))
    carriage = plant.AddRigidBody(
        "carriage", tool, SpatialInertia.SolidBoxWithMass(1.0, 0.1, 0.1, 0.1)
    )
    x = plant.AddJoint(PrismaticJoint("x", plant.world_frame(), carriage.body_frame(), [1, 0, 0]))
    # Pad down: the tool's Z (out of the pad) along -world z; the joint's axis is world up.
    flipped = plant.AddFrame(
        FixedOffsetFrame(
            "flipped", carriage.body_frame(), RigidTransform(RollPitchYaw(np.pi, 0, 0), [0, 0, 0])
        )
    )
    z = plant.AddJoint(
        PrismaticJoint("z", flipped, plant.GetBodyByName("tool").body_frame(), [0, 0, -1])
    )
    plant.AddJointActuator("x", x).set_controller_gains(PdControllerGains(p=0.0, d=1e4))
    plant.AddJointActuator("z", z)
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    grid = make_dose_grid(workpiece_surface(plant, inspector, "table"), CONFIG.cell_m, 60.0)
    dut = builder.AddNamedSystem(
        "polishing_dose", PolishingDose(plant, grid, CONFIG, workpiece_body_name="table")
    )
    builder.Connect(plant.get_contact_results_output_port(), dut.GetInputPort("contact_results"))
    builder.Connect(plant.get_body_poses_output_port(), dut.GetInputPort("body_poses"))
    builder.Connect(
        plant.get_body_spatial_velocities_output_port(),
        dut.GetInputPort("body_spatial_velocities"),
    )
    desired = builder.AddSystem(ConstantVectorSource([0.0, 0.0, speed_mps, 0.0]))
    builder.Connect(desired.get_output_port(), plant.get_desired_state_input_port(tool))
    push = builder.AddSystem(Sine([0.0, wobble_N], [1.0, 2 * np.pi * 5.0], [0.0, 0.0]))
    offset = builder.AddSystem(ConstantVectorSource([0.0, lift_N]))
    add = builder.AddSystem(Adder(2, 2))
    builder.Connect(push.GetOutputPort("y0"), add.GetInputPort("u0"))
    builder.Connect(offset.get_output_port(), add.GetInputPort("u1"))
    builder.Connect(add.get_output_port(), plant.get_actuation_input_port(tool))
    diagram = builder.Build()
    weight = plant.GetBodyByName("tool").default_mass() * -plant.gravity_field().gravity_vector()[2]
    return diagram, plant, dut, weight - lift_N


def simulate(diagram, plant, times):
    """Simulates from the pad resting about at its equilibrium depth; returns the
    (dose, dwell) integrals at each of ``times`` and the simulator."""
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositions(plant_context, [START_X, TABLE_TOP_Z + TOOL_TIP_Z - 1.0e-3])
    simulator.Initialize()
    dut = diagram.GetSubsystemByName("polishing_dose")
    out = []
    for t in times:
        simulator.AdvanceTo(t)
        dut_context = dut.GetMyContextFromRoot(context)
        out.append(
            (
                dut.GetOutputPort("dose_integral").Eval(dut_context).copy(),
                dut.GetOutputPort("dwell_integral").Eval(dut_context).copy(),
            )
        )
    return out, simulator


def test_period_and_no_feedthrough():
    """The map updates every period_s and its outputs are state (no direct feedthrough)."""
    diagram, plant, dut, _ = pad_on_table()
    attribute = dut.GetUniquePeriodicDiscreteUpdateAttribute()
    assert attribute.period_sec() == CONFIG.period_s
    assert attribute.offset_sec() == 0.0
    assert not dut.HasAnyDirectFeedthrough()
    for name in ("dose_integral", "dwell_integral"):
        assert dut.GetOutputPort(name).size() == dut.grid.num_cells


@pytest.mark.parametrize("representation", ["polygon", "triangle"])
def test_pressed_still_gives_dwell_equal_to_the_force_impulse_and_no_dose(representation):
    """The pad pressed still for 1 s (after 1 s to settle): the dwell over the map sums to
    the normal force times 1 s within 0.5 %, all of it under the pad; the Preston dose is
    zero: below what sliding at 1 um/s would give (the pad creeps at 0.5-0.8 um/s, the
    regularised friction of Drake's discrete contact, which the map duly counts). Either
    of Drake's contact-surface representations."""
    diagram, plant, dut, force = pad_on_table(lift_N=4.7, representation=representation)
    ((dose0, dwell0), (dose1, dwell1)), _ = simulate(diagram, plant, [1.0, 2.0])
    dwell = dwell1 - dwell0
    assert dwell.sum() == pytest.approx(force * 1.0, rel=5e-3)
    assert np.abs(dose1 - dose0).sum() < CONFIG.preston_coefficient * force * 1e-6
    xc, yc = dut.grid.centers()
    cell = dut.grid.x_edges[1] - dut.grid.x_edges[0]
    # A load on the pad is shared among the cells whose centres are within a cell along
    # each axis.
    under = np.hypot(xc - START_X, yc).ravel() <= PAD_RADIUS_M + cell * np.sqrt(2)
    assert dwell[~under].sum() == 0.0
    assert (dwell[under] > 0).sum() >= 15  # the pad's 79 cm^2 over 4 cm^2 cells


def test_sliding_gives_p_v_t():
    """Sliding at 0.1 m/s under 14.7 N (the tool's weight) for 2 s: the dose sums to
    k_p F v t within 1 % (the velocity loop lags 0.3 % behind its command under the
    friction), the dwell to F t within 0.5 %; both lie in the band the pad swept, and the
    cells the whole pad passed over along the centre line got k_p p c (the mean pressure
    times the pad's chord over the cell) within 2 %."""
    speed, window = 0.1, 2.0
    diagram, plant, dut, force = pad_on_table(speed_mps=speed)
    ((dose0, dwell0), (dose1, dwell1)), _ = simulate(diagram, plant, [1.0, 1.0 + window])
    dose = dose1 - dose0
    k_p = CONFIG.preston_coefficient
    assert dose.sum() == pytest.approx(k_p * force * speed * window, rel=1e-2)
    assert (dwell1 - dwell0).sum() == pytest.approx(force * window, rel=5e-3)
    grid = dut.grid
    xc, yc = (c.ravel() for c in grid.centers())
    cell = grid.x_edges[1] - grid.x_edges[0]
    reach = PAD_RADIUS_M + cell * np.sqrt(2)
    x_start = START_X + speed * 1.0
    x_end = x_start + speed * window
    band = (np.abs(yc) <= reach) & (xc >= x_start - reach) & (xc <= x_end + reach)
    assert dose[~band].sum() == 0.0
    # The two rows of cells beside the centre line (y in [0, 2] cm and [-2, 0] cm) where
    # the pad passed in full: the chord 2 sqrt(r^2 - y^2) averaged over the cell's y.
    full = (np.abs(yc) < cell) & (xc > x_start + PAD_RADIUS_M) & (xc < x_end - PAD_RADIUS_M)
    assert full.sum() >= 8
    y = np.linspace(0.0, cell, 201)
    chord = np.mean(2.0 * np.sqrt(PAD_RADIUS_M**2 - y**2))
    pressure = force / (np.pi * PAD_RADIUS_M**2)
    area = grid.cell_area_m2.ravel()[full]
    np.testing.assert_allclose(dose[full] / area, k_p * pressure * chord, rtol=2e-2)


def test_moving_along_the_normal_is_not_sliding():
    """The pad pressed with a 5 Hz, 5 N wobble along the table's normal (no sliding): the
    dwell still sums to the mean force's impulse within 1 %, the dose stays zero (below
    what sliding at 1 um/s would give, while the pad moves along the normal at up to
    1.4 cm/s, 8 mm/s on average: counted, 8000 times the bound)."""
    diagram, plant, dut, force = pad_on_table(wobble_N=5.0)
    ((dose0, dwell0), (dose1, dwell1)), simulator = simulate(diagram, plant, [1.0, 2.0])
    assert (dwell1 - dwell0).sum() == pytest.approx(force * 1.0, rel=1e-2)
    assert np.abs(dose1 - dose0).sum() < CONFIG.preston_coefficient * force * 1e-6


def test_one_update_adds_the_period_times_the_contact_force():
    """One update from a context in contact adds period x (the normal force Drake reports
    for the contact, F_Ac_W) to the dwell, within 0.5 %; the dose by k_p p |v| too."""
    speed = 0.1
    diagram, plant, dut, _ = pad_on_table(speed_mps=speed)
    _, simulator = simulate(diagram, plant, [1.0])
    root = simulator.get_context()
    context = dut.GetMyContextFromRoot(root)
    before_dose = dut.GetOutputPort("dose_integral").Eval(context)
    before_dwell = dut.GetOutputPort("dwell_integral").Eval(context)
    update = dut.EvalUniquePeriodicDiscreteUpdate(context)
    plant_context = plant.GetMyContextFromRoot(root)
    results = plant.get_contact_results_output_port().Eval(plant_context)
    normal_force = abs(results.hydroelastic_contact_info(0).F_Ac_W().translational()[2])
    speed_now = plant.GetVelocities(plant_context)[0]
    added_dwell = update.get_vector(1).get_value() - before_dwell
    added_dose = update.get_vector(0).get_value() - before_dose
    assert added_dwell.sum() == pytest.approx(CONFIG.period_s * normal_force, rel=5e-3)
    assert added_dose.sum() == pytest.approx(
        CONFIG.preston_coefficient * CONFIG.period_s * normal_force * speed_now, rel=5e-3
    )


def test_face_contributions_take_the_tangential_velocity_of_the_pads_point():
    """The sliding speed is that of the pad's material point at each centroid relative to
    the workpiece (angular velocity included), with the part along the surface's normal
    removed; a face across the surface counts no area."""
    _, plant, dut, _ = pad_on_table()
    grid = dut.grid
    p_WB = np.array([0.0, 0.0, TABLE_TOP_Z])
    X_WB = RigidTransform(p_WB)
    p_WC = p_WB + np.array([[0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.0]])
    n_W = np.array([[0, 0, -1.0], [0, 0, -1.0], [1.0, 0, 0]])
    area = np.array([1e-4, 2e-4, 3e-4])
    pressure = np.array([1e3, 2e3, 3e3])
    X_WP = RigidTransform(p_WB + [0, 0, 0.1])
    # Spinning about world z at 2 rad/s and sinking at 0.3 m/s.
    V_WP = SpatialVelocity(w=[0, 0, 2.0], v=[0, 0, -0.3])
    V_WB = SpatialVelocity(w=[0, 0, 0], v=[0, 0, 0])
    p_BC, force, speed = face_contributions(
        grid, p_WC, area, n_W, pressure, X_WB=X_WB, V_WB=V_WB, X_WP=X_WP, V_WP=V_WP
    )
    np.testing.assert_allclose(force, [0.1, 0.4, 0.0], atol=1e-12)
    np.testing.assert_allclose(speed, [0.2, 0.2, 0.0], atol=1e-12)
    np.testing.assert_allclose(p_BC, [[0.1, 0.0], [0.0, 0.1], [0.0, 0.0]], atol=1e-12)


def test_a_short_run_writes_the_map(tmp_path):
    """``coverage.enabled`` in an ordinary run: coverage.npz holds the grid, maps and mask,
    the dose lies where the pad polished (around the crown, where it landed), coverage.png
    is written and metrics.json has the coverage metrics (a 0.4 s touch covers under 2 %
    of the upper surface)."""
    scenario = build_scenario(
        "polish_moving", overrides=["coverage.enabled=true", "hardware=ideal"], duration_s=3.0
    )
    result = run(scenario=scenario, out_dir=tmp_path)
    folder = tmp_path / "polish_moving"
    data = np.load(folder / "coverage.npz")
    for key in ("x_edges", "y_edges", "dose", "dwell", "mask", "cell_area_m2", "X_WB"):
        assert key in data
    dose = data["dose"]
    assert dose.shape == data["mask"].shape == (data["y_edges"].size - 1, data["x_edges"].size - 1)
    x = 0.5 * (data["x_edges"][:-1] + data["x_edges"][1:])
    y = 0.5 * (data["y_edges"][:-1] + data["y_edges"][1:])
    X, Y = np.meshgrid(x, y)
    assert dose.max() > 0
    assert np.hypot(X, Y)[dose > 0].max() < 0.2
    png = (folder / "coverage.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    metrics = json.loads((folder / "metrics.json").read_text())
    assert metrics == result.metrics
    assert 0.0 < metrics["coverage_fraction"] < 0.05
    assert metrics["dose_cv"] > 0


def test_coverage_needs_a_workpiece():
    """The map is drawn over the scene's workpiece: coverage on the empty scene is refused,
    naming the field."""
    with pytest.raises(ScenarioError, match="coverage.enabled needs a workpiece"):
        build_scenario("free_motion_low", overrides=["coverage.enabled=true"])
