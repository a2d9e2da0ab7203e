"""The mobile_osf Drake package: SDFormat models and scene directives.

Every model is reached as ``package://mobile_osf/<file>``; call :func:`configure_parser`
on a Parser before loading any of them.
"""

import functools
from dataclasses import MISSING, dataclass, fields
from pathlib import Path

import yaml
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex, WeldJoint

MODELS_DIR = Path(__file__).resolve().parent
PACKAGE_XML = MODELS_DIR / "package.xml"
PACKAGE_NAME = "mobile_osf"

# Joint order everywhere (SPEC section 1): q = [x, y, theta, q1 ... q6].
BASE_JOINTS = ("x", "y", "theta")
ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 7))
JOINT_NAMES = BASE_JOINTS + ARM_JOINTS
NUM_JOINTS = len(JOINT_NAMES)

SCENES = {
    "canopy": "package://mobile_osf/canopy_scene.dmd.yaml",
    "table": "package://mobile_osf/table_scene.dmd.yaml",
    "empty": "package://mobile_osf/empty_scene.dmd.yaml",
}


def package_url(filename: str) -> str:
    """The package:// URL of a file in this package."""
    return f"package://{PACKAGE_NAME}/{filename}"


def configure_parser(parser: Parser) -> None:
    """Registers the mobile_osf package with ``parser`` (idempotent)."""
    package_map = parser.package_map()
    if not package_map.Contains(PACKAGE_NAME):
        package_map.AddPackageXml(str(PACKAGE_XML))


@dataclass(frozen=True)
class MobilePuma:
    """Model instances of the mobile manipulator in one plant."""

    base: ModelInstanceIndex
    arm: ModelInstanceIndex
    tool: ModelInstanceIndex


def add_mobile_puma(plant: MultibodyPlant, parser: Parser) -> MobilePuma:
    """Adds the Nomad base, the PUMA 560 on its deck and the polishing tool
    (:data:`PUMA_XR4000` through :func:`add_robot`).

    The PUMA's DH frame 0 (``base_link``) is welded at the deck centre; the tool is welded
    to ``link6`` by the weld joint ``ft_sensor`` whose reaction force is the F/T reading.
    The plant's positions are [x, y, theta, q1..q6].
    """
    robot = add_robot(plant, parser, PUMA_XR4000)
    return MobilePuma(base=robot.base, arm=robot.arm, tool=robot.tool)


# --- Robots: any arm on any velocity-controlled base ----------------------------------------


@dataclass(frozen=True)
class Part:
    """One model file of a robot and where it is welded.

    - ``name``: the part's name in the description ("base", "arm", ...), unique.
    - ``file``: a file of this package ("puma560.sdf"), a ``package://`` URL, or a path to an
      SDFormat or URDF file.
    - ``weld_to``: "<part>:<frame>", a frame of a part listed before this one, or "world";
      empty for a part whose own joints start at the world (a planar base's x joint).
    - ``weld_frame``: this part's frame welded there (with ``weld_to``).
    - ``weld_xyz_rpy``: the weld's pose, the child frame in the parent frame: x y z (m),
      roll pitch yaw (rad).
    """

    name: str
    file: str
    weld_to: str = ""
    weld_frame: str = ""
    weld_xyz_rpy: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class RobotDescription:
    """What the package needs to know about a mobile manipulator.

    - ``parts``: its model files, welded in order (:class:`Part`).
    - ``flange``: "<part>:<frame>" the tool is welded to, through the weld joint
      ``ft_sensor`` whose reaction force is the F/T reading.
    - ``velocity_joints``: the joints that take only a velocity command (the base's), in the
      order of the base velocity command; ``torque_joints``: the torque-controlled ones (the
      arm's), in the order of the arm torque command. Together they name every moving joint
      once (1-DOF joints only); they may sit anywhere in q.
    - ``base_body``: "<part>:<body>", the body whose inertia ``controller_model`` may
      simplify (the paper's diagonal base model) or scale.
    - ``facing_joint``: the arm joint the facing posture potential turns (the arm's first).
    - ``friction``: the torque joints' friction table, a key of
      :data:`mobile_osf.controllers.friction.FRICTION_TABLES`, or "" for none.
    - ``tool``: the tool's model file; its frame ``tool_tip`` is the operational point and
      its body ``tool`` is welded at ``flange``.
    """

    name: str
    parts: tuple[Part, ...]
    flange: str
    velocity_joints: tuple[str, ...]
    torque_joints: tuple[str, ...]
    base_body: str
    facing_joint: str
    friction: str = ""
    tool: str = "polishing_tool.sdf"

    @property
    def joints(self) -> tuple[str, ...]:
        """Every moving joint, velocity- then torque-controlled (q's order on the station)."""
        return self.velocity_joints + self.torque_joints


@dataclass(frozen=True)
class RobotInstances:
    """Model instances of a robot added to a plant, by part name, and the tool's."""

    parts: dict[str, ModelInstanceIndex]
    tool: ModelInstanceIndex

    @property
    def base(self) -> ModelInstanceIndex:
        return self.parts["base"]

    @property
    def arm(self) -> ModelInstanceIndex:
        return self.parts["arm"]


def _model_url(file: str) -> dict[str, str]:
    """Parser.AddModels' keyword for a part's file."""
    if file.startswith("package://"):
        return {"url": file}
    path = Path(file)
    if not path.is_absolute() and (MODELS_DIR / path).is_file():
        return {"url": package_url(file)}
    return {"file_name": str(path)}


def _split_ref(ref: str, what: str) -> tuple[str, str]:
    part, sep, name = ref.partition(":")
    if not sep or not part or not name:
        raise ValueError(f"{what}: {ref!r} must be '<part>:<name>'")
    return part, name


def _frame_names(plant: MultibodyPlant, instance: ModelInstanceIndex) -> list[str]:
    return [
        plant.get_frame(i).name()
        for i in plant.GetFrameIndices(instance)
        if not plant.get_frame(i).name().startswith("__")
    ]


def _add_models(parser: Parser, file: str, what: str):
    """Parser.AddModels for a part's file; a file that cannot be found or parsed is a
    one-line error naming the field."""
    source = _model_url(file)
    if "file_name" in source and not Path(source["file_name"]).is_file():
        raise ValueError(f"{what}: no file {file!r}")
    try:
        return parser.AddModels(**source)
    except RuntimeError as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ValueError(f"{what}: cannot load {file!r} ({first})") from None


def add_robot(plant: MultibodyPlant, parser: Parser, robot: RobotDescription) -> RobotInstances:
    """Adds ``robot``'s parts and its tool to ``plant`` (before Finalize), welded as its
    description says, the tool through the weld joint ``ft_sensor``."""
    configure_parser(parser)
    parts: dict[str, ModelInstanceIndex] = {}

    def frame(ref: str, what: str):
        if ref == "world":
            return plant.world_frame()
        part, name = _split_ref(ref, what)
        if part not in parts:
            raise ValueError(f"{what}: no part {part!r} before it (parts: {', '.join(parts)})")
        if not plant.HasFrameNamed(name, parts[part]):
            raise ValueError(
                f"{what}: part {part!r} has no frame {name!r} (its frames: "
                f"{', '.join(_frame_names(plant, parts[part]))})"
            )
        return plant.GetFrameByName(name, parts[part])

    for part in robot.parts:
        if part.name in parts:
            raise ValueError(f"parts: the name {part.name!r} is used twice")
        instances = _add_models(parser, part.file, f"parts.{part.name}.file")
        if len(instances) != 1:
            raise ValueError(f"parts.{part.name}: {part.file} holds {len(instances)} models, not 1")
        parts[part.name] = instances[0]
        if part.weld_to:
            if not plant.HasFrameNamed(part.weld_frame, instances[0]):
                raise ValueError(
                    f"parts.{part.name}.weld_frame: {part.file} has no frame "
                    f"{part.weld_frame!r} (its frames: "
                    f"{', '.join(_frame_names(plant, instances[0]))})"
                )
            x, y, z, roll, pitch, yaw = (float(v) for v in part.weld_xyz_rpy)
            plant.WeldFrames(
                frame(part.weld_to, f"parts.{part.name}.weld_to"),
                plant.GetFrameByName(part.weld_frame, instances[0]),
                RigidTransform(RollPitchYaw(roll, pitch, yaw), [x, y, z]),
            )
    (tool,) = _add_models(parser, robot.tool, "tool")
    plant.AddJoint(
        WeldJoint(
            name="ft_sensor",
            frame_on_parent_F=frame(robot.flange, "flange"),
            frame_on_child_M=plant.GetBodyByName("tool", tool).body_frame(),
            X_FM=RigidTransform(),
        )
    )
    return RobotInstances(parts=parts, tool=tool)


PUMA_XR4000 = RobotDescription(
    name="puma_xr4000",
    parts=(
        Part(name="base", file="nomad_xr4000.sdf"),
        Part(name="arm", file="puma560.sdf", weld_to="base:deck", weld_frame="base_link"),
    ),
    flange="arm:link6",
    velocity_joints=("x", "y", "theta"),
    torque_joints=tuple(f"joint{i}" for i in range(1, 7)),
    base_body="base:chassis",
    facing_joint="joint1",
    friction="puma560",
)
"""The paper's robot: a PUMA 560 on a Nomad XR4000, q = [x, y, theta, q1..q6]."""

PANDA_RIDGEBACK = RobotDescription(
    name="panda_ridgeback",
    parts=(
        Part(name="base", file="ridgeback.sdf"),
        Part(name="arm", file="panda.sdf", weld_to="base:deck", weld_frame="panda_link0"),
    ),
    flange="arm:flange",
    velocity_joints=("x", "y", "theta"),
    torque_joints=tuple(f"panda_joint{i}" for i in range(1, 8)),
    base_body="base:chassis",
    facing_joint="panda_joint1",
)
"""A Franka Panda-class 7-DOF arm on a Ridgeback-class holonomic base (models/panda.sdf,
models/ridgeback.sdf): q = [x, y, theta, q1..q7]. No joint friction table."""

PUMA_RAIL = RobotDescription(
    name="puma_rail",
    parts=(
        # The rail beside the canopy, at the XR4000's default y: the PUMA on its carriage
        # stands as on the XR4000 at (x, -0.72, pi/2) (models/linear_rail.sdf).
        Part(
            name="base",
            file="linear_rail.sdf",
            weld_to="world",
            weld_frame="rail",
            weld_xyz_rpy=(0.0, -0.72, 0.0, 0.0, 0.0, 0.0),
        ),
        Part(name="arm", file="puma560.sdf", weld_to="base:deck", weld_frame="base_link"),
    ),
    flange="arm:link6",
    velocity_joints=("x",),
    torque_joints=tuple(f"joint{i}" for i in range(1, 7)),
    base_body="base:carriage",
    facing_joint="joint1",
    friction="puma560",
)
"""The PUMA 560 on a 1-DOF velocity-controlled linear rail along world x (a polishing
cell's "7th axis", models/linear_rail.sdf) beside the canopy: q = [x, q1..q6]."""

ROBOTS = {robot.name: robot for robot in (PUMA_XR4000, PANDA_RIDGEBACK, PUMA_RAIL)}
"""The robots of this package, by name."""


_PART_KEYS = tuple(f.name for f in fields(Part))
_ROBOT_KEYS = tuple(f.name for f in fields(RobotDescription))


def load_robot(path: str | Path) -> RobotDescription:
    """A RobotDescription from a YAML file with :class:`RobotDescription`'s fields (``parts``
    a list of mappings with :class:`Part`'s). A part's or the tool's relative ``file`` is
    taken from the YAML's folder (unless it names a file of this package). Raises ValueError
    naming the bad field."""
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
        raise ValueError(
            f"robot file {str(path)!r}: cannot read it ({e.__class__.__name__})"
        ) from None
    if not isinstance(raw, dict):
        raise ValueError(f"robot file {str(path)!r} must be a mapping of RobotDescription's fields")

    def where(name: str) -> str:
        return f"robot file {str(path)!r}: {name}"

    def strings(name: str, value: object) -> tuple[str, ...]:
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise ValueError(f"{where(name)} must be a list of joint names")
        return tuple(value)

    def local(file: str) -> str:
        # A file beside the YAML wins over this package's file of the same name.
        candidate = Path(file)
        beside = candidate if candidate.is_absolute() else path.parent / candidate
        if file.startswith("package://") or (
            not beside.is_file() and (MODELS_DIR / file).is_file()
        ):
            return file
        return str(beside)

    unknown = sorted(set(raw) - set(_ROBOT_KEYS))
    if unknown:
        raise ValueError(f"{where(unknown[0])} is not a field (fields: {', '.join(_ROBOT_KEYS)})")
    required = [f.name for f in fields(RobotDescription) if f.default is MISSING]
    missing = [name for name in required if name not in raw]
    if missing:
        raise ValueError(f"{where(missing[0])} is missing")
    if "friction" in raw and raw["friction"] in (None, "none"):
        raw["friction"] = ""  # none
    for name in ("name", "flange", "base_body", "facing_joint", "friction", "tool"):
        if name in raw and not isinstance(raw[name], str):
            raise ValueError(f"{where(name)} must be text, got {raw[name]!r}")
    if not isinstance(raw["parts"], list) or not raw["parts"]:
        raise ValueError(f"{where('parts')} must be a non-empty list of parts")
    parts = []
    for i, item in enumerate(raw["parts"]):
        name = f"parts[{i}]"
        if not isinstance(item, dict):
            raise ValueError(f"{where(name)} must be a mapping of {', '.join(_PART_KEYS)}")
        bad = sorted(set(item) - set(_PART_KEYS))
        if bad:
            raise ValueError(f"{where(name + '.' + bad[0])} is not a field of a part")
        for key in ("name", "file"):
            if not isinstance(item.get(key), str):
                raise ValueError(f"{where(name + '.' + key)} must be text")
        pose = item.get("weld_xyz_rpy", [0.0] * 6)
        if not (
            isinstance(pose, list)
            and len(pose) == 6
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in pose)
        ):
            raise ValueError(f"{where(name + '.weld_xyz_rpy')} must be 6 numbers")
        parts.append(
            Part(
                name=item["name"],
                file=local(item["file"]),
                weld_to=str(item.get("weld_to", "")),
                weld_frame=str(item.get("weld_frame", "")),
                weld_xyz_rpy=tuple(float(v) for v in pose),
            )
        )
    values = {key: raw[key] for key in raw if key != "parts"}
    values["velocity_joints"] = strings("velocity_joints", raw["velocity_joints"])
    values["torque_joints"] = strings("torque_joints", raw["torque_joints"])
    if "tool" in values:
        values["tool"] = local(values["tool"])
    return RobotDescription(parts=tuple(parts), **values)


def check_robot(robot: RobotDescription) -> None:
    """Builds ``robot`` on a plant and checks what the package needs of it, each failure a
    one-line ValueError naming the field: its files load and weld, a part named ``base``
    (the velocity-controlled base) and one named ``arm`` (whose actuators take the arm
    torque), the joint split (every moving joint in velocity_joints or torque_joints, once:
    :class:`mobile_osf.controllers.controller_plant.ControllerPlant`), the facing joint a
    torque joint, the base body a body of its part, the friction table a known one."""
    _check_robot_cached(robot)


@functools.lru_cache(maxsize=32)
def _check_robot_cached(robot: RobotDescription) -> None:
    from mobile_osf.controllers.controller_plant import ControllerPlant
    from mobile_osf.controllers.friction import FRICTION_TABLES

    names = [part.name for part in robot.parts]
    for needed, role in (("base", "the velocity-controlled base"), ("arm", "the arm")):
        if needed not in names:
            raise ValueError(
                f"parts: a robot needs a part named {needed!r} ({role}); its parts: "
                f"{', '.join(names)}"
            )
    if robot.friction and robot.friction not in FRICTION_TABLES:
        raise ValueError(
            f"friction: {robot.friction!r} is not one of {', '.join(FRICTION_TABLES)} "
            "(or empty: none)"
        )
    if robot.facing_joint not in robot.torque_joints:
        raise ValueError(
            f"facing_joint: {robot.facing_joint!r} is not one of the torque joints "
            f"({', '.join(robot.torque_joints)})"
        )
    plant = MultibodyPlant(time_step=0.0)
    instances = add_robot(plant, Parser(plant), robot)
    part, body = _split_ref(robot.base_body, "base_body")
    if part not in instances.parts:
        raise ValueError(f"base_body: no part {part!r} (parts: {', '.join(names)})")
    bodies = [plant.get_body(i).name() for i in plant.GetBodyIndices(instances.parts[part])]
    if body not in bodies:
        raise ValueError(
            f"base_body: part {part!r} has no body {body!r} (its bodies: {', '.join(bodies)})"
        )
    plant.Finalize()
    ControllerPlant(
        plant,
        plant.CreateDefaultContext(),
        plant.GetFrameByName("tool_tip"),
        velocity_joints=robot.velocity_joints,
        torque_joints=robot.torque_joints,
        friction=None,
    )


@functools.lru_cache(maxsize=32)
def _load_robot_cached(path: str) -> RobotDescription:
    # A run asks for its robot many times; the file is read once per process.
    return load_robot(path)


def robot_description(robot: str) -> RobotDescription:
    """A built-in robot by name (:data:`ROBOTS`), or a robot YAML file (a name ending in
    .yaml or .yml: :func:`load_robot`)."""
    if robot in ROBOTS:
        return ROBOTS[robot]
    if robot.endswith((".yaml", ".yml")):
        return _load_robot_cached(str(Path(robot).resolve()))
    raise ValueError(
        f"robot must be one of {', '.join(ROBOTS)} or a robot YAML file (.yaml), got {robot!r}"
    )
