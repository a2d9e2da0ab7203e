"""Tests for diagrams/scenario.py: each test names the property of scenario loading and
validation it protects. A bad scenario must fail at load time with the field's name, not
deep inside a simulation."""

import math

import pytest
from numpy.testing import assert_allclose
from pydrake.common.yaml import yaml_dump_typed

from mobile_osf.diagrams.scenario import (
    DEFAULT_Q0,
    ControllerModelConfig,
    Scenario,
    ScenarioError,
    initial_velocities,
    load_scenario,
    validate_scenario,
)
from mobile_osf.diagrams.station import make_controller_plant, make_station
from mobile_osf.models import NUM_JOINTS


def dump(scenario: Scenario) -> str:
    """Every field as YAML: Drake's config structs compare by identity, their dumps by value."""
    return yaml_dump_typed(scenario)


def test_defaults_validate():
    """A default Scenario is valid, 1 ms lagged hydroelastic, canopy scene, 9-vector q0/v0."""
    scenario = validate_scenario(Scenario())
    assert scenario.plant.time_step == 1e-3
    assert scenario.plant.discrete_contact_approximation == "lagged"
    assert scenario.plant.contact_model == "hydroelastic_with_fallback"
    assert scenario.scene == "canopy"
    assert len(scenario.q0) == NUM_JOINTS
    assert scenario.v0 == []  # at rest (initial_velocities: one zero per joint)
    assert initial_velocities(scenario) == [0.0] * NUM_JOINTS
    assert scenario.controller_model.base_inertia == "diagonal"
    assert scenario.controller_model.base_mass_scale == 1.0


def test_empty_yaml_mapping_gives_the_defaults():
    """Loading '{}' is the default scenario, field for field."""
    assert dump(load_scenario(data="{}")) == dump(Scenario())


def test_yaml_overrides_layer_over_defaults():
    """Given keys change, all others (including siblings in a nested struct) keep defaults."""
    scenario = load_scenario(
        data="""
plant: {time_step: 0.0005}
scene: table
controller_model: {base_mass_scale: 1.2}
duration_s: 3.5
"""
    )
    default = Scenario()
    assert scenario.plant.time_step == 0.0005
    assert scenario.scene == "table"
    assert scenario.controller_model.base_mass_scale == 1.2
    assert scenario.duration_s == 3.5
    # Siblings inside the overridden structs keep the project's defaults (not Drake's).
    assert scenario.plant.discrete_contact_approximation == "lagged"
    assert scenario.plant.contact_model == "hydroelastic_with_fallback"
    assert scenario.controller_model.base_inertia == "diagonal"
    # Untouched fields keep the defaults.
    assert scenario.q0 == DEFAULT_Q0
    assert scenario.v0 == default.v0
    assert scenario.base_actuator == default.base_actuator


def test_yaml_layers_over_given_defaults_without_changing_them():
    """``defaults`` is the base layer; loading leaves the caller's object as it was."""
    base = Scenario(
        duration_s=7.0,
        controller_model=ControllerModelConfig(base_inertia="full", base_mass_scale=0.8),
    )
    before = dump(base)
    scenario = load_scenario(
        data="plant: {time_step: 0.0005}\ncontroller_model: {base_mass_scale: 1.5}",
        defaults=base,
    )
    assert scenario.duration_s == 7.0
    assert scenario.controller_model.base_inertia == "full"
    assert scenario.controller_model.base_mass_scale == 1.5
    assert scenario.plant.time_step == 0.0005
    assert dump(base) == before


def test_scenario_file_with_named_children(tmp_path):
    """A file of named scenarios: child_name picks one; a missing name is an error."""
    path = tmp_path / "scenarios.yaml"
    path.write_text(
        "slow:\n  duration_s: 30.0\n  q0: [1, 2, 3, 0, 0, 0, 0, 0, 0]\nfast:\n  duration_s: 10.0\n"
    )
    slow = load_scenario(filename=str(path), child_name="slow")
    fast = load_scenario(filename=str(path), child_name="fast")
    assert slow.duration_s == 30.0
    assert_allclose(slow.q0, [1, 2, 3, 0, 0, 0, 0, 0, 0])
    assert fast.duration_s == 10.0
    assert fast.q0 == DEFAULT_Q0
    with pytest.raises(ScenarioError, match="medium"):
        load_scenario(filename=str(path), child_name="medium")


@pytest.mark.parametrize(
    "data, field",
    [
        ("dureation_s: 1.0", "dureation_s"),
        ("plant: {time_stp: 0.001}", "plant.time_stp"),
        ("controller_model: {base_inerta: full}", "controller_model.base_inerta"),
        ("base_actuator: {kd: 1.0}", "base_actuator.kd"),
    ],
)
def test_unknown_key_is_an_error_naming_it(data, field):
    """A misspelt key, top-level or nested, raises ScenarioError with its dotted path."""
    with pytest.raises(ScenarioError, match=rf"\b{field}\b"):
        load_scenario(data=data)


@pytest.mark.parametrize(
    "data, field",
    [
        ("q0: [0.0, 0.0, 0.0]", "q0"),
        ("q0: [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]", "q0"),
        ("v0: [0.0, 0.0]", "v0"),
        ("q0: [.nan, 0, 0, 0, 0, 0, 0, 0, 0]", "q0"),
    ],
)
def test_wrong_vector_size_or_nonfinite_entry_names_the_vector(data, field):
    """q0 and v0 must be 9 finite values."""
    with pytest.raises(ScenarioError, match=rf"^{field}\b"):
        load_scenario(data=data)


@pytest.mark.parametrize("step", ["-0.001", "0.0", "0.002", ".inf", ".nan"])
def test_time_step_outside_zero_to_one_ms_names_plant_time_step(step):
    """The plant's time step must be in (0, 1 ms]."""
    with pytest.raises(ScenarioError, match=r"plant\.time_step"):
        load_scenario(data=f"plant: {{time_step: {step}}}")


@pytest.mark.parametrize("step", [1e-3, 5e-4, 1e-4])
def test_time_steps_up_to_one_ms_are_accepted(step):
    """The limit is inclusive: 1 ms and finer load."""
    assert load_scenario(data=f"plant: {{time_step: {step}}}").plant.time_step == step


def test_contact_approximation_must_honour_pd_actuators():
    """'tamsi' ignores the base's PD actuators, so it is refused by name."""
    with pytest.raises(ScenarioError, match=r"plant\.discrete_contact_approximation"):
        load_scenario(data="plant: {discrete_contact_approximation: tamsi}")


@pytest.mark.parametrize(
    "data, field",
    [
        ("duration_s: abc", "duration_s"),
        ("duration_s: [1.0]", "duration_s"),
        ("plant: {time_step: fast}", "plant.time_step"),
        ("scene: 3", "scene"),
        ("q0: 5", "q0"),
        ("q0: [0, 0, zero, 0, 0, 0, 0, 0, 0]", "q0"),
        ("base_actuator: {kd_rotation: x}", "base_actuator.kd_rotation"),
        ("controller_model: {base_mass_scale: true}", "controller_model.base_mass_scale"),
        ("controller_model: 3", "controller_model"),
    ],
)
def test_wrong_type_names_the_field(data, field):
    """A value of the wrong kind raises ScenarioError starting with the field's path."""
    with pytest.raises(ScenarioError, match=rf"^{field}\b"):
        load_scenario(data=data)


@pytest.mark.parametrize("scene", ["moon", "Canopy", ""])
def test_unknown_scene_is_refused(scene):
    """scene must be one of canopy, table, empty."""
    with pytest.raises(ScenarioError, match=r"^scene\b"):
        load_scenario(data=f"scene: '{scene}'")


@pytest.mark.parametrize("mode", ["round", "Diagonal", ""])
def test_unknown_base_inertia_mode_is_refused(mode):
    """controller_model.base_inertia must be 'diagonal' or 'full'."""
    with pytest.raises(ScenarioError, match=r"controller_model\.base_inertia"):
        load_scenario(data=f"controller_model: {{base_inertia: '{mode}'}}")


@pytest.mark.parametrize(
    "data, field",
    [
        ("controller_model: {base_mass_scale: 0.0}", "controller_model.base_mass_scale"),
        ("controller_model: {base_mass_scale: -1.0}", "controller_model.base_mass_scale"),
        ("base_actuator: {kd_translation: -1.0}", "base_actuator.kd_translation"),
        ("base_actuator: {kd_rotation: 0.0}", "base_actuator.kd_rotation"),
        ("duration_s: 0.0", "duration_s"),
    ],
)
def test_nonpositive_values_name_the_field(data, field):
    """Scales, gains and the duration must be > 0."""
    with pytest.raises(ScenarioError, match=rf"^{field}\b"):
        load_scenario(data=data)


def test_builders_refuse_an_invalid_scenario_object():
    """A Scenario built in code is validated too: the station and controller model refuse it
    before building anything."""
    with pytest.raises(ScenarioError, match=r"^q0\b"):
        make_station(Scenario(q0=[0.0] * 3))
    with pytest.raises(ScenarioError, match=r"^scene\b"):
        make_station(Scenario(scene="moon"))
    with pytest.raises(ScenarioError, match=r"controller_model\.base_inertia"):
        make_controller_plant(
            Scenario(controller_model=ControllerModelConfig(base_inertia="round"))
        )
    bad_step = Scenario()
    bad_step.plant.time_step = math.inf
    with pytest.raises(ScenarioError, match=r"plant\.time_step"):
        validate_scenario(bad_step)


@pytest.mark.parametrize(
    "data, message",
    [
        (
            "contact_mesh: {scene_resolution_hint_m: 0.005}",
            r"^contact_mesh\.scene_resolution_hint_m must be 0 \(the model file's\) or in "
            r"\[0\.025, 1\] m, got 0\.005$",
        ),
        (
            "contact_mesh: {tool_resolution_hint_m: 0.001}",
            r"^contact_mesh\.tool_resolution_hint_m must be 0 \(the model file's\) or in "
            r"\[0\.002, 0\.1\] m, got 0\.001$",
        ),
        ("contact_mesh: {scene_resolution_hint_m: -0.1}", r"^contact_mesh\.scene_resolution"),
        ("contact_mesh: {tool_resolution_hint_m: 0.2}", r"^contact_mesh\.tool_resolution"),
    ],
)
def test_contact_mesh_hints_are_zero_or_an_affordable_size(data, message):
    """A mesh hint is 0 (the model file's) or a size a run can afford: a hint below the
    floor (a dome of millions of tetrahedra) is refused naming the field and both ranges."""
    with pytest.raises(ScenarioError, match=message):
        load_scenario(data=data)
