"""Typed scenario: everything a run is made of, loaded from YAML over defaults.

Scenarios are read with ``pydrake.common.yaml.yaml_load_typed``, so an unknown key is an
error; :func:`validate_scenario` then checks every field against the range declared beside
it (``rng(...)``: :mod:`mobile_osf.controllers.checks`) and names the bad field. A loaded
scenario is validated once, at load; the builders validate a Scenario made in code.

The dataclass defaults are the ideal hardware (exact state, no delays, no friction). A
hardware profile (``hardware: ideal | paper``) is a YAML layer of its own
(``profiles.yaml``) applied beneath the scenario's layers, so every value it sets stays
overridable.
"""

import copy
import dataclasses
import typing
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load, yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig

from mobile_osf.controllers.base_velocity_servo import BaseServoConfig, base_axes
from mobile_osf.controllers.checks import (
    Config,
    Leaf,
    check_config,
    check_value,
    entry_class,
    leaves,
    rng,
    span,
    struct,
    text,
)
from mobile_osf.controllers.force_sensor import ForceSensorConfig
from mobile_osf.controllers.null_space_velocity_controller import VelocityControllerConfig
from mobile_osf.controllers.osf_torque_controller import FrictionCompensationConfig, OsfGains
from mobile_osf.controllers.references import PostureConfig, TaskConfig
from mobile_osf.diagrams.base_drive import BaseDriveConfig
from mobile_osf.diagrams.coverage import PathConfig, path_trajectory
from mobile_osf.diagrams.encoders import EncoderConfig
from mobile_osf.diagrams.faults import FaultsConfig, check_fault_hardware
from mobile_osf.diagrams.joint_friction import ArmFrictionConfig
from mobile_osf.diagrams.network_link import LinkConfig
from mobile_osf.diagrams.odometry import OdometryConfig
from mobile_osf.diagrams.polishing_dose import WORKPIECES, CoverageConfig
from mobile_osf.diagrams.yaml_input import (
    is_exponent_number,
    read_scenario_file,
    reject_tags,
    yaml_problem,
)
from mobile_osf.models import SCENES, RobotDescription, robot_description
from mobile_osf.models import check_robot as check_robot_description


class ScenarioError(ValueError):
    """A scenario field is missing, unknown, mistyped or out of range."""


PROFILES_FILE = Path(__file__).resolve().parent / "profiles.yaml"
HARDWARE_PROFILES = ("ideal", "paper")


def _default_plant_config() -> MultibodyPlantConfig:
    # 'lagged' honours PD-controlled actuators ('tamsi' silently ignores them) and is the
    # cheapest approximation that does; hydroelastic contact with point fallback.
    return MultibodyPlantConfig(
        time_step=1e-3,
        discrete_contact_approximation="lagged",
        contact_model="hydroelastic_with_fallback",
    )


BASE_MODES = ("velocity", "torque")


@dataclass(kw_only=True)
class BaseActuatorConfig(Config, prefix="base_actuator"):
    """The base's actuators: PD-controlled, used as velocity loops (p = 0), or (mode
    torque) torque actuators driven by the OSF itself."""

    # "velocity": the base takes the velocity controller's command (the paper's system, and
    # almost every commercial base); "torque": an ideal torque-controlled base, all nine
    # joints taking the OSF's torques Gamma (the system the paper says it would ideally
    # want), clipped at the base actuators' effort limits. Torque needs base_drive and link
    # off (they model a velocity-commanded base on its own computer) and move_base true.
    mode: str = rng("velocity", choices=BASE_MODES)

    # Velocity gain of the x and y actuators, N s/m, in (0, 1e7]. Implicit in the plant's
    # solver, so stiff gains stay stable.
    kd_translation: float = rng(2.0e4, low=0, low_open=True, high=1e7, unit="N s/m")
    # Velocity gain of the theta actuator, N m s/rad, in (0, 1e6].
    kd_rotation: float = rng(2.0e3, low=0, low_open=True, high=1e6, unit="N m s/rad")


BASE_INERTIA_MODES = ("diagonal", "full")
STILL_BASE_LAWS = ("arm", "full")


@dataclass(kw_only=True)
class ControllerModelConfig(Config, prefix="controller_model"):
    """How the controller's own model of the robot differs from the simulated one."""

    # "diagonal": the base contributes only diag(m, m, I_zz about the yaw axis) to the
    # joint-space inertia, as in the paper; "full": the base's inertia as simulated.
    base_inertia: str = rng("diagonal", choices=BASE_INERTIA_MODES)
    # Scale on the base (chassis) mass in the controller's model, in (0, 100]; 1 is the
    # true mass.
    base_mass_scale: float = rng(1.0, low=0, low_open=True, high=100)
    # A payload error: mass the controller's model adds to the tool (1.5 kg, COM 7 cm out
    # along the sensor's Z), its rotational inertia scaled with it, kg, in [-1, 20]
    # (negative: the model's tool is lighter than the real one; 0: the true tool). The
    # force sensor's weight removal keeps the true tool: this is the model's error only.
    payload_mass_kg: float = rng(0.0, low=-1.0, high=20.0, unit="kg")


@dataclass(kw_only=True)
class BaseDriveSection(BaseDriveConfig):
    """The XR4000's own drive on the base's computer (diagrams/base_drive.py)."""

    # True: the velocity command is executed as the XR4000 does (acceleration ramp, a lag,
    # watchdog, finite drive force, caster scrub and wheel slip); False: base_servo feeds
    # the plant's stiff velocity loop (ideal).
    enabled: bool = False


@dataclass(kw_only=True)
class OdometrySection(OdometryConfig):
    """What the controllers read of the base (diagrams/odometry.py)."""

    # True: the base pose and velocity come from odometry that drifts with distance; False:
    # the plant's exact base state.
    enabled: bool = False


@dataclass(kw_only=True)
class EncoderSection(EncoderConfig):
    """What the controllers read of the arm (diagrams/encoders.py)."""

    # True: joint angles quantized to the encoder counts and velocities estimated from them;
    # False: the plant's exact arm state.
    enabled: bool = False


# A pose with the pad resting on the canopy's crown, facing it from -Y (see README).
DEFAULT_Q0 = [0.0, -0.72, 1.5707963267948966, 0.21, 0.63, -2.759, 0.0, -1.013, -1.36]

# A time into a run or a run's length, s: at most a day of simulated time (the longest
# run, the soak, is minutes; --duration 1e308 must not start simulating).
MAX_DURATION_S = 86400.0


@dataclass(kw_only=True)
class MetricsConfig(Config, prefix="metrics"):
    """Evaluation windows of metrics.json."""

    # Metrics ignore the first settle_s seconds (after first contact, for force metrics), s,
    # in [0, 86400].
    settle_s: float = rng(1.0, low=0, high=MAX_DURATION_S, unit="s")
    # Force metrics also ignore this long after each setpoint switch, s, in [0, 86400]; the
    # step overshoot (force_step_overshoot_fraction) is taken within it.
    switch_settle_s: float = rng(0.5, low=0, high=MAX_DURATION_S, unit="s")


# The finest contact meshes a run may ask for: the dome at 2.5 cm is 32 768 tetrahedra
# (each level of refinement quadruples them: 2 cm is 131 072, 1 cm 524 288, 11 s to build
# and 2.5 GB), the pad at 2 mm about 160 edges around its rim.
MIN_SCENE_RESOLUTION_M = 0.025
MIN_TOOL_RESOLUTION_M = 0.002
# The scenes with a geometry Drake meshes from its resolution hint (the canopy's
# ellipsoid); the table's compliant box is meshed the same whatever its hint.
HINTED_SCENES = ("canopy",)


@dataclass(kw_only=True)
class ContactMeshConfig(Config, prefix="contact_mesh"):
    """The resolution of the hydroelastic contact meshes, over the model files' (README,
    "Contact meshes"): a convergence check, or a cheaper contact, without editing a
    model."""

    # Mesh resolution hint of the scene's compliant geometry (the canopy's dome: 0.1 m in
    # canopy.sdf; the table's box mesh does not depend on it), m: 0 (the default) keeps the
    # model file's, else in [0.025, 1]. Drake refines the dome's mesh in levels, so hints
    # between levels give the same mesh; the levels change at pi x 1 m / 2^k (the dome's
    # 1 m semi-axis): above 0.196 m 512 tetrahedra or fewer, 0.098-0.196 m 2048, 0.049-0.098
    # m 8192, 0.025-0.049 m 32 768; each level about doubles the polygons of the pad's
    # contact surface. metrics.json's contact_meshes records the meshes built.
    scene_resolution_hint_m: float = rng(
        0.0, low=0, high=1, unit="m (0: the model file's, else at least 0.025)"
    )
    # Mesh resolution hint of the tool's hydroelastic geometry (the pad: 0.02 m in
    # polishing_tool.sdf: a 16-sided disc; 0.04 m an octagon), m: 0 (the default) keeps
    # the model file's, else in [0.002, 0.1]. It replaces the hint of every collision
    # geometry of the tool that declares one; Drake uses it for spheres, ellipsoids,
    # cylinders and capsules (a box or a mesh file is meshed without it).
    tool_resolution_hint_m: float = rng(
        0.0, low=0, high=0.1, unit="m (0: the model file's, else at least 0.002)"
    )

    def _cross_checks(self) -> None:
        """A hint is 0 or within the mesh sizes a run can afford."""
        for name, low in (
            ("scene_resolution_hint_m", MIN_SCENE_RESOLUTION_M),
            ("tool_resolution_hint_m", MIN_TOOL_RESOLUTION_M),
        ):
            value = getattr(self, name)
            if 0 < value < low:
                high = 1 if name.startswith("scene") else 0.1
                raise ValueError(
                    f"{name} must be 0 (the model file's) or in [{low:g}, {high:g}] m, "
                    f"got {value!r}"
                )


ALLOWED_APPROXIMATIONS = ("lagged", "sap", "similar")
ALLOWED_CONTACT_MODELS = ("hydroelastic_with_fallback", "hydroelastic", "point")
ALLOWED_SURFACES = ("polygon", "triangle")

# The ranges of Drake's MultibodyPlantConfig fields (a struct of Drake's, so they are
# declared here, where the Scenario uses it).
PLANT_RANGES = {
    # At most 1 ms: the 1 kHz torque loop's period.
    "time_step": span(low=0, low_open=True, high=1e-3, unit="s"),
    # Drake's default is 1 mm; at 1 m the pad would sink through the table unopposed.
    "penetration_allowance": span(low=0, low_open=True, high=1, unit="m"),
    # Drake's default is 1e-4 m/s; above 1 m/s every sliding contact would stick.
    "stiction_tolerance": span(low=0, low_open=True, high=1, unit="m/s"),
    "contact_model": span(choices=ALLOWED_CONTACT_MODELS),
    # Approximations that honour PD-controlled actuators ('tamsi' ignores them).
    "discrete_contact_approximation": span(choices=ALLOWED_APPROXIMATIONS),
    # Drake: dimensionless, typically in [0, 1] (its default, 1, is used); larger values
    # are allowed there but uncommon.
    "sap_near_rigid_threshold": span(low=0, low_open=True, high=100),
    "contact_surface_representation": span(choices=ALLOWED_SURFACES),
}

# Joint positions [x m, y m, theta rad, q1..q6 rad] (the robot's q): the lab is metres
# across, and an angle past 100 rad is not a configuration anyone means. Their number is the
# robot's (checked in Scenario._cross_checks).
MAX_JOINTS = 64
_JOINT_POSITIONS = {"low": -100.0, "high": 100.0, "unit": "m or rad", "max_size": MAX_JOINTS}
# Joint velocities [m/s, rad/s]: the base tops out at 1.5 m/s, the PUMA's joints at a few rad/s.
_JOINT_VELOCITIES = {"low": -100.0, "high": 100.0, "unit": "m/s or rad/s", "max_size": MAX_JOINTS}


@dataclass(kw_only=True)
class Scenario(Config):
    """One simulated run: plant, scene, initial state, the station's settings, the
    controllers' gains and rates, and the task.

    Every field declares its valid values beside it (``rng(...)``, or its section's
    class); :func:`validate_scenario` checks them all and the rules between sections
    (:meth:`_cross_checks`)."""

    # Name of the run (the scenario it came from), used for the diagram and output folder.
    name: str = text("")
    # The hardware the run simulates: "ideal" (these dataclass defaults: exact state, no
    # delays, no friction) or "paper" (the lab's non-idealities, diagrams/profiles.yaml).
    # The built-in scenarios default to "paper".
    hardware: str = rng("ideal", choices=HARDWARE_PROFILES)

    # The robot: one of models.ROBOTS, "puma_xr4000" (the paper's PUMA 560 on the Nomad
    # XR4000, q = [x, y, theta, q1..q6]), "panda_ridgeback" (a Franka Panda-class 7-DOF arm
    # on a Ridgeback-class base, q = [x, y, theta, q1..q7]) or "puma_rail" (the PUMA on a
    # linear rail, q = [x, q1..q6]); or a robot YAML file (a path ending in .yaml: README,
    # "Bringing your own robot"). Every joint vector below (q0, v0, posture.q_d) has the
    # robot's joints, in its order.
    robot: str = text(
        "puma_xr4000", "one of puma_xr4000, panda_ridgeback, puma_rail, or a robot .yaml file"
    )
    # MultibodyPlant settings (ranges: PLANT_RANGES); time_step in (0, 1e-3] s, a discrete
    # approximation that honours PD actuators (lagged, sap or similar).
    plant: MultibodyPlantConfig = struct(_default_plant_config, **PLANT_RANGES)
    # The hydroelastic contact meshes' resolution (0: the model files').
    contact_mesh: ContactMeshConfig = field(default_factory=ContactMeshConfig)
    # Environment: "canopy", "table" or "empty".
    scene: str = rng("canopy", choices=tuple(SCENES))
    # Initial positions, one per joint of the robot (the PUMA's [x m, y m, theta rad, q1..q6
    # rad]: 9 values), each in [-100, 100].
    q0: list[float] = rng(DEFAULT_Q0, **_JOINT_POSITIONS)
    # Initial velocities, one per joint of the robot, each in [-100, 100], SI units; empty
    # (the default): at rest.
    v0: list[float] = rng([], **_JOINT_VELOCITIES)
    base_actuator: BaseActuatorConfig = field(default_factory=BaseActuatorConfig)
    # Friction on the simulated arm's joints (never in the controller's model).
    arm_friction: ArmFrictionConfig = field(default_factory=ArmFrictionConfig)
    # The base's drive, the arm-base link, and what the controllers measure.
    base_drive: BaseDriveSection = field(default_factory=BaseDriveSection)
    link: LinkConfig = field(default_factory=LinkConfig)
    odometry: OdometrySection = field(default_factory=OdometrySection)
    encoders: EncoderSection = field(default_factory=EncoderSection)
    # The torque controller's friction feed-forward (paper section 5.3).
    friction_compensation: FrictionCompensationConfig = field(
        default_factory=FrictionCompensationConfig
    )
    controller_model: ControllerModelConfig = field(default_factory=ControllerModelConfig)
    # Simulated time, s, in (0, 86400].
    duration_s: float = rng(2.0, low=0, low_open=True, high=MAX_DURATION_S, unit="s")
    # True: replace q0's arm joints by IK so the tool starts at task.p0_W / task.rpy0_W
    # (base fixed at q0[:3]); False: use q0 as given.
    solve_q0: bool = False
    # True: posture.q_d is set to the (solved) q0, so the posture holds the start.
    posture_from_q0: bool = True
    # True: the base takes the OSF velocity command; False: it is held still (the paper's
    # stand-alone arm).
    move_base: bool = True
    # With move_base false, the law the torque controller runs: "arm", the OSF on the arm's
    # six joints (the paper's stand-alone PUMA); "full", the 9-joint law as with a moving
    # base (the base then simply commanded zero velocity), so that a moving-vs-still
    # comparison changes only the base's motion.
    still_base_law: str = rng("arm", choices=STILL_BASE_LAWS)
    gains: OsfGains = field(default_factory=OsfGains)
    velocity: VelocityControllerConfig = field(default_factory=VelocityControllerConfig)
    base_servo: BaseServoConfig = field(default_factory=BaseServoConfig)
    force_sensor: ForceSensorConfig = field(default_factory=ForceSensorConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    posture: PostureConfig = field(default_factory=PostureConfig)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    # Injected faults, a timeline of events (diagrams/faults.py); none by default.
    faults: FaultsConfig = field(default_factory=FaultsConfig)
    # The polished-area map (diagrams/polishing_dose.py); off by default.
    coverage: CoverageConfig = field(default_factory=CoverageConfig)
    # A planned coverage path the task follows and the base carries the arm along
    # (diagrams/coverage.py); off by default.
    path: PathConfig = field(default_factory=PathConfig)

    def _cross_checks(self) -> None:
        """The rules between sections (each field already in its range)."""
        check_robot(self)
        check_fault_hardware(self)
        if self.duration_s < self.gains.period_s:
            raise ValueError(
                f"duration_s must be at least one torque tick (gains.period_s "
                f"{self.gains.period_s:g} s), got {self.duration_s!r}"
            )
        if self.posture.mode == "path_facing" and not self.path.enabled:
            raise ValueError("posture.mode path_facing needs path.enabled true")

        if self.coverage.enabled and self.scene not in WORKPIECES:
            raise ValueError(
                f"coverage.enabled needs a workpiece to map: scene {' or '.join(WORKPIECES)}, "
                f"got scene {self.scene!r}"
            )
        comp = self.friction_compensation
        if self.base_actuator.mode == "torque":
            # The ideal torque-controlled base: the OSF's own base torques, nothing between.
            # Every conflict at once, each with what it must be.
            conflicts = [
                text
                for text, bad in (
                    ("base_drive.enabled false (the XR4000's drive takes velocity)",
                     self.base_drive.enabled),
                    ("link.enabled false (no base computer to link to)", self.link.enabled),
                    ("move_base true (a still base needs no torque)", not self.move_base),
                    ("velocity.base_inverse dynamically_consistent (the torque law is eq. 1)",
                     self.velocity.base_inverse != "dynamically_consistent"),
                    ("friction_compensation.use_command false (the arm's command assumes the "
                     "base executes its velocity share)", comp.joint and comp.use_command),
                )
                if bad
            ]  # fmt: skip
            if conflicts:
                raise ValueError("base_actuator.mode torque needs " + "; ".join(conflicts))
            base_period = self.odometry.period_s if self.odometry.enabled else self.plant.time_step
            if self.gains.base_null_rate * base_period > 1.0:
                raise ValueError(
                    f"gains.base_null_rate must be <= {1.0 / base_period:g} 1/s with the base "
                    f"measured every {base_period:g} s (base_actuator.mode torque), got "
                    f"{self.gains.base_null_rate!r}"
                )
        if self.velocity.base_inverse == "none" and comp.joint and comp.use_command:
            # The uncoordinated scheme sends the arm no velocity command, so a feed-forward
            # that follows the command would silently be off.
            raise ValueError(
                "friction_compensation.use_command needs the velocity controller's arm "
                "command: not with velocity.base_inverse=none (set use_command=false)"
            )
        drive, link = self.base_drive, self.link
        if drive.enabled:
            # The disturbance is sampled at the plant's step (add_base_disturbance).
            nyquist = 0.5 / self.plant.time_step
            if not drive.disturbance_bandwidth_hz < nyquist:
                raise ValueError(
                    f"base_drive.disturbance_bandwidth_hz must be below the Nyquist frequency "
                    f"{nyquist:g} Hz of plant.time_step, got {drive.disturbance_bandwidth_hz!r}"
                )
        if drive.enabled and link.enabled:
            # A healthy link delivers a command at least this often: a watchdog shorter
            # than that trips on every gap and the base never does its task.
            gap = (
                link.receive_period_s
                + link.command.jitter_s
                + max(self.velocity.period_s, drive.period_s)
            )
            timeout = drive.limp_timeout_s
            if timeout <= gap:
                raise ValueError(
                    f"base_drive.limp_timeout_s must be > {gap:g} s (the longest gap between "
                    f"commands on a healthy link), got {timeout!r}"
                )


def _joint_list(robot: RobotDescription) -> str:
    joints = robot.joints
    return ", ".join(joints) if len(joints) <= 4 else f"{joints[0]} ... {joints[-1]}"


def check_robot(self: Scenario) -> None:
    """The joint vectors against the robot's joints, and its friction table where a field
    needs it (Scenario._cross_checks)."""
    try:
        robot = robot_description(self.robot)
    except ValueError as e:
        raise ValueError(str(e) if str(e).startswith("robot") else f"robot: {e}") from None
    # The description itself first (its files, welds, split, facing joint, base body), then
    # the station's shape: the base's joints some of x, y, theta in that order.
    where = f"robot {self.robot!r}" if self.robot == robot.name else f"robot file {self.robot!r}"
    try:
        check_robot_description(robot)
        base_axes(robot.velocity_joints)
    except ValueError as e:
        raise ValueError(f"{where}: {e}") from None
    n = len(robot.joints)
    na = len(robot.torque_joints)
    joints = f"robot {robot.name}'s {n} joints ({_joint_list(robot)})"
    vectors = [("q0", self.q0, False), ("v0", self.v0, True)]
    if not self.posture_from_q0:
        vectors.append(("posture.q_d", self.posture.q_d, False))
    for name, value, may_be_empty in vectors:
        if len(value) != n and not (may_be_empty and not value):
            empty = " (or empty: at rest)" if may_be_empty else ""
            raise ValueError(
                f"{name} must be {n} numbers{empty}, one per joint of {joints}, got {len(value)}"
            )
    if self.encoders.enabled and len(self.encoders.counts_per_degree) != na:
        raise ValueError(
            f"encoders.counts_per_degree must be {na} numbers, one per torque-controlled "
            f"joint of robot {robot.name}, got {len(self.encoders.counts_per_degree)}"
        )
    if tuple(robot.velocity_joints) != ("x", "y", "theta"):
        # The XR4000's drive, odometry, the base-state predictor, the torque base and the
        # coverage path act on a planar base's x, y and theta.
        base = ", ".join(robot.velocity_joints)
        on = [
            name
            for name, enabled in (
                ("base_drive.enabled", self.base_drive.enabled),
                ("odometry.enabled", self.odometry.enabled),
                ("link.predict_base_state", self.link.enabled and self.link.predict_base_state),
                ("base_actuator.mode torque", self.base_actuator.mode == "torque"),
                ("path.enabled", self.path.enabled),
            )
            if enabled
        ]
        if on:
            raise ValueError(
                f"{' and '.join(on)} need{'s' if len(on) == 1 else ''} a planar base (x, y, "
                f"theta); robot {robot.name}'s base has {base}: turn "
                f"{'it' if len(on) == 1 else 'them'} off"
            )
    if not robot.friction:
        on = [
            name
            for name, enabled in (
                ("arm_friction.enabled", self.arm_friction.enabled),
                ("friction_compensation.joint", self.friction_compensation.joint),
            )
            if enabled
        ]
        if on:
            raise ValueError(
                f"{' and '.join(on)} need{'s' if len(on) == 1 else ''} the arm's joint "
                f"friction table; robot {robot.name} has none: set "
                f"{'it' if len(on) == 1 else 'them'} false"
            )


def scenario_robot(scenario: Scenario) -> RobotDescription:
    """The robot a scenario runs (models.robot_description(scenario.robot))."""
    return robot_description(scenario.robot)


def initial_velocities(scenario: Scenario) -> list[float]:
    """``v0``, or zeros for each of the robot's joints when it is empty (at rest)."""
    if scenario.v0:
        return list(scenario.v0)
    robot = scenario_robot(scenario)
    return [0.0] * len(robot.joints)


def scenario_path(scenario: Scenario):
    """``(PathTrajectory, CoveragePath)`` of ``scenario.path``: from ``task.start_s``, led
    in from ``task.p0_W``'s x-y (where the pad lands), the strokes at
    ``task.force_high_N``; None when the path is off."""
    if not scenario.path.enabled:
        return None
    task = scenario.task
    return path_trajectory(
        scenario.path,
        start_s=task.start_s,
        force_N=task.force_high_N,
        start_xy=(task.p0_W[0], task.p0_W[1]),
    )


def validate_scenario(scenario: Scenario) -> Scenario:
    """Checks every field of ``scenario`` against its declared range (recursively, one
    walker: :func:`mobile_osf.controllers.checks.check_config`) and the rules between
    fields; raises ScenarioError naming the first bad field. Returns the scenario."""
    check_config(scenario, error=ScenarioError)
    return scenario


def _schema_fields(schema: type) -> dict[str, object] | None:
    if dataclasses.is_dataclass(schema):
        return typing.get_type_hints(schema)
    if hasattr(schema, "__fields__"):  # Drake's bound structs, e.g. MultibodyPlantConfig
        return {f.name: f.type for f in schema.__fields__}
    return None


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _schema_ranges(schema: type) -> dict[str, Leaf]:
    """The declared leaves of a dataclass schema by name (a struct's come from its parent)."""
    return {leaf.name: leaf for leaf in leaves(schema)} if dataclasses.is_dataclass(schema) else {}


def _within(leaf: Leaf | None) -> str:
    """`` in [low, high] unit`` of a declared number, else nothing."""
    spec = leaf.spec if leaf is not None else None
    return f" in {spec.interval()}" if spec is not None and spec.low is not None else ""


def check_yaml_fields(
    raw: object, schema: type, path: str = "", declared: dict[str, Leaf] | None = None
) -> None:
    """Walks untyped YAML against ``schema``; raises ScenarioError naming the first field
    that is unknown or of the wrong kind (Drake's own messages do not say where), with its
    declared range. ``declared``: the leaves of a struct (from its parent's field)."""
    fields = _schema_fields(schema)
    if fields is None:
        return
    if not isinstance(raw, dict):
        raise ScenarioError(f"{path or 'scenario'} must be a mapping, got {raw!r}")
    declared = _schema_ranges(schema) if declared is None else declared
    for key, value in raw.items():
        name = f"{path}.{key}" if path else str(key)
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise ScenarioError(f"unknown field {name!r} (known here: {known})")
        kind = fields[key]
        leaf = declared.get(key)
        origin = typing.get_origin(kind)
        # 4.5e1, 1e3, 5e-3: YAML 1.1 leaves them as text, which Drake's typed loader reads
        # as the number (Python's float()), so they are numbers here too.
        if kind is float and not (_is_number(value) or is_exponent_number(value)):
            hint = ""
            if isinstance(value, str) and value.strip().lower().lstrip("+-") in (
                "nan",
                "inf",
                "infinity",
            ):
                hint = " (every number must be finite)"
            elif isinstance(value, str):
                try:
                    float(value)
                    hint = " (quoted text: write the number without quotes)"
                except ValueError:
                    pass
            raise ScenarioError(f"{name} must be a number{_within(leaf)}, got {value!r}{hint}")
        if kind is int and not (isinstance(value, int) and not isinstance(value, bool)):
            hint = " (write it without an exponent)" if is_exponent_number(value) else ""
            if isinstance(value, float) and value.is_integer():
                hint = " (write it as an integer: no exponent, no decimal point)"
            raise ScenarioError(f"{name} must be an integer{_within(leaf)}, got {value!r}{hint}")
        if kind is bool and not isinstance(value, bool):
            raise ScenarioError(f"{name} must be true or false, got {value!r}")
        if kind is str and not isinstance(value, str):
            spec = leaf.spec if leaf is not None else None
            valid = spec.interval() if spec is not None and spec.choices else "a string"
            raise ScenarioError(f"{name} must be {valid}, got {value!r}")
        if origin is list and typing.get_args(kind) == (float,):
            numbers = isinstance(value, list) and all(
                _is_number(v) or is_exponent_number(v) for v in value
            )
            if not numbers:
                message = check_value(name, value, kind, leaf.spec if leaf else None)
                raise ScenarioError(message or f"{name} must be a list of numbers, got {value!r}")
        entry = entry_class(kind)
        if entry is not None:  # a list of mappings, each checked as its dataclass
            if not isinstance(value, list):
                raise ScenarioError(f"{name} must be a list of mappings, got {value!r}")
            for i, item in enumerate(value):
                check_yaml_fields(item, entry, f"{name}[{i}]")
        if _schema_fields(kind) is not None:
            sub = None
            if leaf is not None and leaf.fields:
                sub = {f.name: f for f in leaf.fields}
            check_yaml_fields(value, kind, name, sub)


@dataclass(frozen=True)
class Layer:
    """One YAML source of a scenario: a file (or one named entry of it) or a string."""

    filename: str | None = None
    data: str | None = None
    child_name: str | None = None


def _read_layer(layer: Layer) -> dict:
    """The layer's untyped mapping, checked against the schema (names a bad field). A file
    must be UTF-8 text, not empty, and no layer may hold a YAML tag (yaml_input.py): checked
    before anything is loaded from it."""
    source = "scenario YAML" if layer.filename is None else f"scenario file {layer.filename!r}"
    try:
        text = layer.data if layer.filename is None else read_scenario_file(layer.filename)
        reject_tags(text, source)
    except ValueError as e:
        raise ScenarioError(str(e)) from None
    try:
        raw = yaml_load(data=text) if text.strip() else None
    except (RuntimeError, OSError, yaml.YAMLError) as e:
        raise ScenarioError(f"cannot read {source}: {yaml_problem(e)}") from None
    if raw is None:
        only = " (nothing but comments)" if text.strip() else ""
        raise ScenarioError(f"{source} is empty{only}: write the fields it changes")
    if not isinstance(raw, dict):
        kind = "list" if isinstance(raw, list) else f"single value ({raw!r})"
        raise ScenarioError(
            f"{source} must be a mapping of fields (e.g. gains: {{wn: 40.0}}), got a YAML {kind}"
        )
    if layer.child_name is not None:
        if not isinstance(raw, dict) or layer.child_name not in raw:
            raise ScenarioError(f"no scenario named {layer.child_name!r}")
        raw = raw[layer.child_name]
    raw = raw or {}
    check_yaml_fields(raw, Scenario)
    return raw


def _apply_layer(layer: Layer, base: Scenario) -> Scenario:
    try:
        return yaml_load_typed(
            schema=Scenario,
            filename=layer.filename,
            data=layer.data,
            child_name=layer.child_name,
            defaults=copy.deepcopy(base),
        )
    except (RuntimeError, ValueError, TypeError) as e:
        raise ScenarioError(str(e).strip().splitlines()[0]) from None


def profile_scenario(hardware: str, base: Scenario | None = None) -> Scenario:
    """``base`` (default: the dataclass defaults) with the hardware profile's layer applied
    (``profiles.yaml``; ``ideal`` changes nothing)."""
    if hardware not in HARDWARE_PROFILES:
        raise ScenarioError(
            f"hardware must be one of {', '.join(HARDWARE_PROFILES)}, got {hardware!r}"
        )
    layer = Layer(filename=str(PROFILES_FILE), child_name=hardware)
    _read_layer(layer)
    scenario = _apply_layer(layer, base if base is not None else Scenario())
    scenario.hardware = hardware
    return scenario


def load_layers(layers: list[Layer], *, hardware: str = "ideal") -> Scenario:
    """A Scenario from YAML layers applied in order over the hardware profile's defaults.

    The profile is the last ``hardware`` any layer names (else ``hardware``) and is applied
    first, beneath every layer, so each value a layer sets wins over the profile's.
    Validated once, at the end; raises ScenarioError naming the bad field.
    """
    raws = [_read_layer(layer) for layer in layers]
    for raw in raws:
        if isinstance(raw, dict) and "hardware" in raw:
            hardware = raw["hardware"]
    if not isinstance(hardware, str):
        raise ScenarioError(f"hardware must be one of {', '.join(HARDWARE_PROFILES)}")
    scenario = profile_scenario(hardware)
    for layer in layers:
        scenario = _apply_layer(layer, scenario)
    return validate_scenario(scenario)


def load_scenario(
    *,
    filename: str | None = None,
    data: str | None = None,
    defaults: Scenario | None = None,
    child_name: str | None = None,
) -> Scenario:
    """Loads a Scenario from a YAML file or string, layered over ``defaults`` (the dataclass
    defaults if None). If the YAML names a ``hardware`` profile other than the defaults',
    that profile's layer goes between the defaults and the YAML.

    Unknown keys and mistyped values raise ScenarioError naming the field.
    """
    layer = Layer(filename=filename, data=data, child_name=child_name)
    raw = _read_layer(layer)
    base = defaults if defaults is not None else Scenario()
    if "hardware" in raw and raw["hardware"] != base.hardware:
        base = profile_scenario(str(raw["hardware"]), base)
    return validate_scenario(_apply_layer(layer, base))
