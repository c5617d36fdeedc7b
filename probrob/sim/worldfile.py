"""Reading a world file (TOML, :mod:`tomllib`) into frozen specification dataclasses.

Schema (every key optional unless marked *required*; lengths in metres, angles in radians
unless the key ends in ``_deg``, colours RGB or RGBA in ``[0, 1]``)::

    [world]                      # required
    name = "corridor"            # required
    description = "..."
    gravity = [0, 0, -9.81]
    time_step_s = 0.004166       # physics step used by World.step
    scenario = "corridor"        # names the scenario table below, read by that scenario

    [[bodies]]                   # any number
    name = "wall_left"           # required, unique
    shape = "box"                # "box" | "cylinder" | "sphere", or give urdf instead
    urdf = "pybullet_data:table/table.urdf"   # or a path relative to this file
    size = [25.0, 0.1, 2.5]      # box: full extents
    radius = 0.1                 # cylinder, sphere
    length = 0.3                 # cylinder
    color = [0.8, 0.8, 0.8]      # primitives; urdf bodies keep their own unless given
    texture = "assets/poster.png"
    mass = 0.0                   # 0 = static
    scale = 1.0                  # urdf global scaling
    fixed_base = false           # urdf
    group = "door"               # free label a scenario may use
    position = [0, 0, 0]
    rpy = [0, 0, 0]              # or rpy_deg, or quaternion = [x, y, z, w]

    [robot]                      # one robot; or [[robots]] for several
    name = "robot"
    urdf = "assets/mobile_base.urdf"   # required
    position, rpy | rpy_deg | quaternion, fixed_base, scale

    [[cameras]]
    name = "side"                # required, unique
    width = 128                  # required
    height = 96                  # required
    hfov_deg = 80                # or vfov_deg, or fx (+ fy, cx, cy)
    near = 0.05
    far = 20.0
    mount = "world"              # "world" | "base" | "link"
    robot = "robot"              # base/link mounts; default: the only robot
    link = "panda_hand"          # link mounts
    position = [0, 0.1, 0.9]     # camera origin in the mount frame
    look_at = [0, 1.1, 0.9]      # or rpy | rpy_deg | quaternion of the OpenCV camera frame
    up = [0, 0, 1]               # with look_at
    segmentation = "body"        # "body": body id per pixel; "link": body + (link + 1) << 24
    [cameras.noise]              # all off by default
    pixel_std = 0.0              # Gaussian pixel noise, 0-255 units
    blur_sigma_px = 0.0          # cv2.GaussianBlur sigma
    gain = 1.0                   # exposure gain (multiplies RGB)
    gain_std = 0.0               # per-frame log-normal gain jitter
    depth_std_m = 0.0            # Gaussian depth noise
    [cameras.sensor]             # a realistic Kinect v2: the fields of RGBDSensorModel
    model = "kinect_v2"          # (probrob.sim.rgbd_sensor), their defaults when absent

    [lights]
    direction = [0.3, -1.0, 1.5]
    color = [1, 1, 1]
    distance = 10.0
    ambient = 0.6
    diffuse = 0.35
    specular = 0.05
    shadow = false

Any other top-level table is an error unless ``[world] scenario`` names it; that table is
kept unchecked in :attr:`WorldSpec.scenario_table` for the scenario to check.
"""

from __future__ import annotations

import math
import os
try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the same parser as the tomli package
    import tomli as tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from probrob.core.errors import WorldError
from probrob.geometry.camera import intrinsics_parts
from probrob.sim.assets import check_texture, check_urdf_assets
from probrob.sim.paths import resolve_asset
from probrob.sim.rgbd_sensor import SENSOR_FIELDS, RGBDSensorModel, read_sensor_table
from probrob.sim.schema import Field, check_table, check_table_list, world_error
from probrob.sim.transforms import pose_matrix, quaternion_from_rpy, rotation_look_at

_POSE_FIELDS = {
    "position": Field("vector", (0.0, 0.0, 0.0), length=3),
    "rpy": Field("vector", None, length=3),
    "rpy_deg": Field("vector", None, length=3),
    "quaternion": Field("vector", None, length=4),
}

_WORLD_FIELDS = {
    "name": Field("str"),
    "description": Field("str", ""),
    "gravity": Field("vector", (0.0, 0.0, -9.81), length=3),
    "time_step_s": Field("float", 1.0 / 240.0, minimum=1e-6),
    "scenario": Field("str", None),
}

_BODY_FIELDS = {
    "name": Field("str"),
    "shape": Field("str", None, choices=("box", "cylinder", "sphere")),
    "urdf": Field("str", None),
    "size": Field("vector", None, length=3, minimum=0.0),
    "radius": Field("float", None, minimum=0.0),
    "length": Field("float", None, minimum=0.0),
    "color": Field("vector", None, length=(3, 4), minimum=0.0),
    "texture": Field("str", None),
    "mass": Field("float", 0.0, minimum=0.0),
    "scale": Field("float", 1.0, minimum=1e-9),
    "fixed_base": Field("bool", False),
    "group": Field("str", ""),
    **_POSE_FIELDS,
}

_ROBOT_FIELDS = {
    "name": Field("str", "robot"),
    "urdf": Field("str"),
    "fixed_base": Field("bool", False),
    "scale": Field("float", 1.0, minimum=1e-9),
    **_POSE_FIELDS,
}

_CAMERA_FIELDS = {
    "name": Field("str"),
    "width": Field("int", minimum=1),
    "height": Field("int", minimum=1),
    "hfov_deg": Field("float", None, minimum=1e-3),
    "vfov_deg": Field("float", None, minimum=1e-3),
    "fx": Field("float", None, minimum=1e-9),
    "fy": Field("float", None, minimum=1e-9),
    "cx": Field("float", None),
    "cy": Field("float", None),
    "near": Field("float", 0.05, minimum=1e-6),
    "far": Field("float", 20.0, minimum=1e-6),
    "mount": Field("str", "world", choices=("world", "base", "link")),
    "robot": Field("str", None),
    "link": Field("str", None),
    "look_at": Field("vector", None, length=3),
    "up": Field("vector", (0.0, 0.0, 1.0), length=3),
    "segmentation": Field("str", "body", choices=("body", "link")),
    "noise": Field("table", None),
    "sensor": Field("table", None),
    **_POSE_FIELDS,
}

_NOISE_FIELDS = {
    "pixel_std": Field("float", 0.0, minimum=0.0),
    "blur_sigma_px": Field("float", 0.0, minimum=0.0),
    "gain": Field("float", 1.0, minimum=0.0),
    "gain_std": Field("float", 0.0, minimum=0.0),
    "depth_std_m": Field("float", 0.0, minimum=0.0),
}

_LIGHT_FIELDS = {
    "direction": Field("vector", (0.3, -1.0, 1.5), length=3),
    "color": Field("vector", (1.0, 1.0, 1.0), length=3, minimum=0.0),
    "distance": Field("float", 10.0, minimum=0.0),
    "ambient": Field("float", 0.6, minimum=0.0),
    "diffuse": Field("float", 0.35, minimum=0.0),
    "specular": Field("float", 0.05, minimum=0.0),
    "shadow": Field("bool", False),
}

_TOP_LEVEL = ("world", "bodies", "robot", "robots", "cameras", "lights")
#: The keys of each table of a world file, by the table's name (``bodies`` for each entry).
TABLE_FIELDS = {"world": _WORLD_FIELDS, "bodies": _BODY_FIELDS, "robot": _ROBOT_FIELDS,
                "cameras": _CAMERA_FIELDS, "cameras.noise": _NOISE_FIELDS, "cameras.sensor": SENSOR_FIELDS,
                "lights": _LIGHT_FIELDS}


@dataclass(frozen=True)
class NoiseSpec:
    """Camera noise parameters (all off by default); see :class:`probrob.sim.camera.Camera`."""

    pixel_std: float = 0.0
    blur_sigma_px: float = 0.0
    gain: float = 1.0
    gain_std: float = 0.0
    depth_std_m: float = 0.0

    @property
    def is_off(self) -> bool:
        return (self.pixel_std == 0 and self.blur_sigma_px == 0 and self.gain == 1
                and self.gain_std == 0 and self.depth_std_m == 0)


@dataclass(frozen=True)
class LightSpec:
    """TinyRenderer light: passed to ``getCameraImage`` as ``lightDirection`` etc."""

    direction: tuple[float, float, float] = (0.3, -1.0, 1.5)
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    distance: float = 10.0
    ambient: float = 0.6
    diffuse: float = 0.35
    specular: float = 0.05
    shadow: bool = False


@dataclass(frozen=True)
class BodySpec:
    """One ``[[bodies]]`` entry. ``kind`` is ``"urdf"``, ``"box"``, ``"cylinder"`` or ``"sphere"``."""

    name: str
    kind: str
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    urdf: Path | None = None
    size: tuple[float, float, float] | None = None
    radius: float | None = None
    length: float | None = None
    color: tuple[float, float, float, float] | None = None
    texture: Path | None = None
    mass: float = 0.0
    scale: float = 1.0
    fixed_base: bool = False
    group: str = ""

    @property
    def pose(self) -> NDArray[np.float64]:
        """``T_world_body`` of shape (4, 4)."""
        return pose_matrix(self.position, self.orientation)


@dataclass(frozen=True)
class RobotSpec:
    """One robot (``[robot]`` or an entry of ``[[robots]]``), loaded from a URDF."""

    name: str
    urdf: Path
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    fixed_base: bool = False
    scale: float = 1.0


@dataclass(frozen=True)
class CameraSpec:
    """One ``[[cameras]]`` entry with intrinsics resolved to ``fx, fy, cx, cy`` (pixels).

    ``position``/``orientation`` are the OpenCV camera frame (z forward, x right, y down)
    in the mount frame: the world, the robot's base or the robot's link ``link``.
    """

    name: str
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    near: float
    far: float
    mount: str
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    robot: str | None = None
    link: str | None = None
    segmentation: str = "body"
    noise: NoiseSpec = field(default_factory=NoiseSpec)
    sensor: RGBDSensorModel | None = None

    @property
    def K(self) -> NDArray[np.float64]:
        """Intrinsic matrix of shape (3, 3): ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True, eq=False)
class WorldSpec:
    """A whole world file, checked; ``path`` is the file's absolute path."""

    path: Path
    name: str
    description: str
    gravity: tuple[float, float, float]
    time_step_s: float
    bodies: tuple[BodySpec, ...]
    robots: tuple[RobotSpec, ...]
    cameras: tuple[CameraSpec, ...]
    light: LightSpec
    scenario: str | None = None
    scenario_table: dict[str, Any] = field(default_factory=dict)


def _orientation(values: dict, where: str, file: Path, *, up_key: bool = False) -> tuple[float, ...]:
    given = [k for k in ("rpy", "rpy_deg", "quaternion", "look_at") if values.get(k) is not None]
    if len(given) > 1:
        raise world_error(file, f"{where}.{given[1]}", f"give only one of {', '.join(given)}")
    if not given:
        return (0.0, 0.0, 0.0, 1.0)
    key = given[0]
    if key == "rpy":
        return quaternion_from_rpy(values["rpy"])
    if key == "rpy_deg":
        return quaternion_from_rpy(np.deg2rad(values["rpy_deg"]))
    if key == "quaternion":
        q = np.asarray(values["quaternion"])
        if abs(np.linalg.norm(q) - 1.0) > 1e-6:
            raise world_error(file, f"{where}.quaternion", f"expected a unit quaternion [x, y, z, w], "
                                                           f"got norm {np.linalg.norm(q):.6g}")
        return tuple(float(v) for v in q / np.linalg.norm(q))
    try:
        R = rotation_look_at(values["position"], values["look_at"], values["up"])
    except ValueError as err:
        raise world_error(file, f"{where}.look_at", str(err)) from None
    return tuple(float(v) for v in Rotation.from_matrix(R).as_quat())


def _read_body(values: dict, where: str, file: Path) -> BodySpec:
    if (values["shape"] is None) == (values["urdf"] is None):
        raise world_error(file, f"{where}.shape", "give exactly one of 'shape' or 'urdf'")
    kind = values["shape"] or "urdf"
    needed = {"box": ("size",), "cylinder": ("radius", "length"), "sphere": ("radius",), "urdf": ()}[kind]
    for key in needed:
        if values[key] is None:
            raise world_error(file, f"{where}.{key}", f"missing required key for a {kind}")
    not_for = {"box": ("radius", "length", "scale", "fixed_base"),
               "cylinder": ("size", "scale", "fixed_base"),
               "sphere": ("size", "length", "scale", "fixed_base"),
               "urdf": ("size", "radius", "length", "mass")}[kind]
    defaults = {"scale": 1.0, "fixed_base": False, "mass": 0.0}
    for key in not_for:
        if values[key] is not None and values[key] != defaults.get(key):
            raise world_error(file, f"{where}.{key}", f"not used by a {kind} body")
    urdf = None
    if kind == "urdf":
        urdf = resolve_asset(values["urdf"], file.parent)
        check_urdf_assets(urdf, file=file, key=f"{where}.urdf")
    texture = None
    if values["texture"] is not None:
        texture = resolve_asset(values["texture"], file.parent)
        check_texture(texture, file=file, key=f"{where}.texture")
    color = values["color"]
    if color is not None:
        if any(c > 1.0 for c in color):
            raise world_error(file, f"{where}.color", f"expected components in [0, 1], got {list(color)}")
        color = tuple(color) + ((1.0,) if len(color) == 3 else ())
    return BodySpec(
        name=values["name"], kind=kind, position=values["position"],
        orientation=_orientation(values, where, file), urdf=urdf, size=values["size"],
        radius=values["radius"], length=values["length"], color=color, texture=texture,
        mass=values["mass"], scale=values["scale"], fixed_base=values["fixed_base"],
        group=values["group"])


def _read_robot(values: dict, where: str, file: Path) -> RobotSpec:
    urdf = resolve_asset(values["urdf"], file.parent)
    check_urdf_assets(urdf, file=file, key=f"{where}.urdf")
    return RobotSpec(name=values["name"], urdf=urdf, position=values["position"],
                     orientation=_orientation(values, where, file),
                     fixed_base=values["fixed_base"], scale=values["scale"])


def _intrinsics(values: dict, where: str, file: Path) -> tuple[float, float, float, float]:
    w, h = values["width"], values["height"]
    given = [k for k in ("hfov_deg", "vfov_deg", "fx") if values[k] is not None]
    if len(given) != 1:
        raise world_error(file, f"{where}.hfov_deg",
                          "give exactly one of 'hfov_deg', 'vfov_deg' or 'fx' (+ fy, cx, cy)")
    key = given[0]
    if key != "fx":
        for other in ("fy", "cx", "cy"):
            if values[other] is not None:
                raise world_error(file, f"{where}.{other}", f"not used with '{key}'")
        fov = values[key]
        if not fov < 180.0:
            raise world_error(file, f"{where}.{key}", f"expected an angle in (0, 180) degrees, got {fov}")
        half = (w if key == "hfov_deg" else h) / 2.0
        fx = fy = half / math.tan(math.radians(fov) / 2.0)
    else:
        fx = values["fx"]
        fy = values["fy"] if values["fy"] is not None else fx
    cx = values["cx"] if values["cx"] is not None else (w - 1) / 2.0
    cy = values["cy"] if values["cy"] is not None else (h - 1) / 2.0
    try:
        return intrinsics_parts([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]], "intrinsics")
    except ValueError as err:       # the schema's bounds already exclude this; kept as the one rule
        raise world_error(file, where, str(err)) from None


def _read_camera(values: dict, where: str, file: Path, robot_names: list[str]) -> CameraSpec:
    fx, fy, cx, cy = _intrinsics(values, where, file)
    if not values["far"] > values["near"]:
        raise world_error(file, f"{where}.far", f"expected far > near ({values['near']}), got {values['far']}")
    mount, robot, link = values["mount"], values["robot"], values["link"]
    if mount == "world":
        for key in ("robot", "link"):
            if values[key] is not None:
                raise world_error(file, f"{where}.{key}", "not used by a world-mounted camera")
    else:
        if robot is None:
            if len(robot_names) != 1:
                raise world_error(file, f"{where}.robot",
                                  f"a {mount}-mounted camera needs 'robot' (robots: {robot_names})")
            robot = robot_names[0]
        if robot not in robot_names:
            raise world_error(file, f"{where}.robot", f"no robot named {robot!r} (robots: {robot_names})")
        if mount == "link" and link is None:
            raise world_error(file, f"{where}.link", "missing required key for a link-mounted camera")
        if mount == "base" and link is not None:
            raise world_error(file, f"{where}.link", "not used by a base-mounted camera")
    noise = NoiseSpec()
    if values["noise"] is not None:
        noise = NoiseSpec(**check_table(values["noise"], _NOISE_FIELDS, where=f"{where}.noise", file=file))
    sensor = None if values["sensor"] is None else \
        read_sensor_table(values["sensor"], f"{where}.sensor", file)
    return CameraSpec(name=values["name"], width=values["width"], height=values["height"],
                      fx=fx, fy=fy, cx=cx, cy=cy, near=values["near"], far=values["far"],
                      mount=mount, position=values["position"],
                      orientation=_orientation(values, where, file), robot=robot, link=link,
                      segmentation=values["segmentation"], noise=noise, sensor=sensor)


def _check_unique(names: list[tuple[str, str]], file: Path) -> None:
    seen: dict[str, str] = {}
    for key, name in names:
        if name in seen:
            raise world_error(file, key, f"name {name!r} already used by {seen[name]}")
        seen[name] = key


def read_world_file(path: str | os.PathLike) -> WorldSpec:
    """Parse and check a world file.

    Parameters
    ----------
    path : path-like
        The TOML file.

    Returns
    -------
    WorldSpec

    Raises
    ------
    probrob.core.WorldError
        The file is missing or not valid TOML, a key is unknown or of the wrong type, or an
        asset (URDF, mesh, texture) does not exist; the message names the file and the key
        or the missing path.
    """
    file = Path(path).expanduser().resolve()
    if not file.is_file():
        raise WorldError(f"world file not found: {file}")
    try:
        with file.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as err:
        raise WorldError(f"{file}: not valid TOML: {err}") from None
    except UnicodeDecodeError as err:
        raise WorldError(f"{file}: not valid TOML: not UTF-8 text ({err.reason} at byte "
                         f"{err.start})") from None
    if "world" not in data:
        raise world_error(file, "world", "missing required table [world]")
    world = check_table(data["world"], _WORLD_FIELDS, where="world", file=file)
    allowed = set(_TOP_LEVEL) | ({world["scenario"]} if world["scenario"] else set())
    for key in data:
        if key not in allowed:
            raise world_error(file, key, "unknown top-level table; expected one of: "
                              f"{', '.join(_TOP_LEVEL)} (a scenario table must be named by "
                              "[world] scenario)")
    if "robot" in data and "robots" in data:
        raise world_error(file, "robots", "give either [robot] or [[robots]], not both")
    if "robot" in data:
        robot_values = [check_table(data["robot"], _ROBOT_FIELDS, where="robot", file=file)]
        robot_where = ["robot"]
    else:
        robot_values = check_table_list(data.get("robots", []), _ROBOT_FIELDS, where="robots", file=file)
        robot_where = [f"robots[{i}]" for i in range(len(robot_values))]
    body_values = check_table_list(data.get("bodies", []), _BODY_FIELDS, where="bodies", file=file)
    camera_values = check_table_list(data.get("cameras", []), _CAMERA_FIELDS, where="cameras", file=file)
    _check_unique([(f"bodies[{i}].name", v["name"]) for i, v in enumerate(body_values)]
                  + [(f"{w}.name", v["name"]) for w, v in zip(robot_where, robot_values)], file)
    _check_unique([(f"cameras[{i}].name", v["name"]) for i, v in enumerate(camera_values)], file)
    robots = tuple(_read_robot(v, w, file) for w, v in zip(robot_where, robot_values))
    bodies = tuple(_read_body(v, f"bodies[{i}]", file) for i, v in enumerate(body_values))
    robot_names = [r.name for r in robots]
    cameras = tuple(_read_camera(v, f"cameras[{i}]", file, robot_names)
                    for i, v in enumerate(camera_values))
    light = LightSpec(**check_table(data.get("lights", {}), _LIGHT_FIELDS, where="lights", file=file))
    scenario_table = data.get(world["scenario"], {}) if world["scenario"] else {}
    if not isinstance(scenario_table, dict):
        raise world_error(file, world["scenario"], "expected a table")
    return WorldSpec(path=file, name=world["name"], description=world["description"],
                     gravity=world["gravity"], time_step_s=world["time_step_s"], bodies=bodies,
                     robots=robots, cameras=cameras, light=light, scenario=world["scenario"],
                     scenario_table=scenario_table)
