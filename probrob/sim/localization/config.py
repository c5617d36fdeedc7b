"""The ``[localization]`` table of a world file: grid, moves, actuator noise, test base, lights.

Schema (see ``worlds/pca_room.toml`` for a commented example; lengths in metres, angles in
degrees where the key ends in ``_deg``)::

    [localization]
    grid_origin_m = [0, 0]       # world (x, y) of the grid's corner (cell (0, 0)'s lower left)
    rows = 3                     # required
    cols = 6                     # required
    cell_size_m = 1.0
    n_orientations = 8           # must be 8 (probrob.localization.GridStateSpace)
    blocked = [[1, 2], ...]      # (row, col) of cells the robot cannot occupy
    robot = "robot"
    forward_camera = "forward"
    side_camera = "side"         # "" for a robot with one camera
    side_heading_offset = 2      # 45 deg steps from the forward to the side camera's axis
    n_components = 20
    n_steps = 60
    pose_model = "grid"          # "grid" | "continuous" (see PoseModel)
    actions = ["forward", "turn_left", "turn_right"]
    forward_m = 1.0
    forward_diagonal_m = 1.4142136
    turn_deg = 45.0
    p_forward = 0.6
    clearance_m = 0.27
    transition_samples = 60
    transition_seed = 0
    [localization.actuator_noise]   # ActuatorNoise fields
    [localization.test_base]        # shift_m, turn_deg, seed
    [localization.lights.NAME]      # any number of named lights; keys as in [lights]

``training`` and ``changed`` lights are required (the database and the lighting experiment).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, fields
from enum import Enum
from typing import Any, Mapping

import numpy as np

from probrob.localization import Action, GridStateSpace
from probrob.sim.schema import Field, check_table, world_error
from probrob.sim.worldfile import WorldSpec


class PoseModel(Enum):
    """How the scenario keeps the robot's true pose between moves.

    ``GRID``: after each executed move the pose is discretised to the nearest state and the
    robot is put at that state's centre plus a fresh test-base offset (the paper's protocol:
    moves drawn from the executed-move statistics, images from shifted positions).
    ``CONTINUOUS``: the executed pose is kept; drift accumulates as on a real robot.
    """

    GRID = "grid"
    CONTINUOUS = "continuous"


@dataclass(frozen=True)
class ActuatorNoise:
    """How :class:`~probrob.sim.localization.motion.PyBulletExecutor` executes a move.

    Forward: distance ``D (1 + N(0, forward_std_frac))``, or with ``slip_probability`` only
    ``U(0, slip_max_fraction) D``; heading change ``N(0, heading_drift_std_deg)``; sideways
    ``N(0, lateral_std_m)``. Turns: ``turn (1 + N(0, turn_std_frac)) + N(0, turn_std_deg)``;
    with ``under_turn_probability`` no turn, with ``over_turn_probability`` twice the turn.
    """

    forward_std_frac: float = 0.06
    slip_probability: float = 0.04
    slip_max_fraction: float = 0.4
    lateral_std_m: float = 0.16
    heading_drift_std_deg: float = 7.0
    turn_std_frac: float = 0.08
    turn_std_deg: float = 3.0
    under_turn_probability: float = 0.03
    over_turn_probability: float = 0.04


@dataclass(frozen=True)
class TestBase:
    """Offsets of the test base: positions shifted within the cells, headings turned.

    ``x, y`` offsets uniform in ``[-shift_m, shift_m]``, heading uniform in
    ``[-turn_deg, turn_deg]``; ``seed`` draws the packaged test base.
    """

    __test__ = False          # not a pytest class

    shift_m: float = 0.25
    turn_deg: float = 8.0
    seed: int = 1

    def draw(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` offsets ``(dx, dy, dheading)``, shape (n, 3), metres and radians."""
        u = rng.uniform(-1.0, 1.0, size=(n, 3))
        return u * np.array([self.shift_m, self.shift_m, np.deg2rad(self.turn_deg)])


_FIELDS = {
    "grid_origin_m": Field("vector", (0.0, 0.0), length=2),
    "rows": Field("int", minimum=1),
    "cols": Field("int", minimum=1),
    "cell_size_m": Field("float", 1.0, minimum=1e-6),
    "n_orientations": Field("int", 8),
    "robot": Field("str", "robot"),
    "forward_camera": Field("str", "forward"),
    "side_camera": Field("str", ""),
    "side_heading_offset": Field("int", 2),
    "n_components": Field("int", 20, minimum=1),
    "n_steps": Field("int", 60, minimum=0),
    "pose_model": Field("str", "grid", choices=tuple(m.value for m in PoseModel)),
    "actions": Field("str_list", tuple(a.value for a in Action)),
    "forward_m": Field("float", 1.0, minimum=0.0),
    "forward_diagonal_m": Field("float", float(np.sqrt(2.0)), minimum=0.0),
    "turn_deg": Field("float", 45.0, minimum=0.0),
    "p_forward": Field("float", 0.6, minimum=0.0),
    "clearance_m": Field("float", 0.27, minimum=0.0),
    "transition_samples": Field("int", 60, minimum=1),
    "transition_seed": Field("int", 0, minimum=0),
    "actuator_noise": Field("table", None),
    "test_base": Field("table", None),
    "lights": Field("table"),
}
_NOISE_FIELDS = {f.name: Field("float", f.default, minimum=0.0) for f in fields(ActuatorNoise)}
_TEST_FIELDS = {"shift_m": Field("float", 0.25, minimum=0.0),
                "turn_deg": Field("float", 8.0, minimum=0.0),
                "seed": Field("int", 1, minimum=0)}
_LIGHT_FIELDS = {
    "direction": Field("vector", None, length=3), "color": Field("vector", None, length=3, minimum=0.0),
    "distance": Field("float", None, minimum=0.0), "ambient": Field("float", None, minimum=0.0),
    "diffuse": Field("float", None, minimum=0.0), "specular": Field("float", None, minimum=0.0),
    "shadow": Field("bool", None),
}


@dataclass(frozen=True, eq=False)
class LocalizationConfig:
    """The checked ``[localization]`` table (attributes as the keys, see the module doc)."""

    grid_origin_m: tuple[float, float]
    rows: int
    cols: int
    cell_size_m: float
    blocked: tuple[tuple[int, int], ...]
    robot: str
    forward_camera: str
    side_camera: str
    side_heading_offset: int
    n_components: int
    n_steps: int
    pose_model: PoseModel
    actions: tuple[Action, ...]
    forward_m: float
    forward_diagonal_m: float
    turn_deg: float
    p_forward: float
    clearance_m: float
    transition_samples: int
    transition_seed: int
    actuator_noise: ActuatorNoise
    test_base: TestBase
    lights: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    @property
    def cameras(self) -> tuple[str, ...]:
        """The forward camera and, if there is one, the side camera."""
        return (self.forward_camera,) + ((self.side_camera,) if self.side_camera else ())

    def state_space(self) -> GridStateSpace:
        """The grid of states (cell, orientation) in the map frame."""
        blocked = np.array(self.blocked, dtype=np.int64).reshape(-1, 2)
        return GridStateSpace(self.rows, self.cols, blocked, self.cell_size_m)

    def light(self, name: str) -> dict[str, Any]:
        """The light settings called ``name`` (keys of ``World.set_light``)."""
        if name not in self.lights:
            raise ValueError(f"light: expected one of {sorted(self.lights)}, got {name!r}")
        return dict(self.lights[name])


def _blocked(value: Any, rows: int, cols: int, file: os.PathLike) -> tuple[tuple[int, int], ...]:
    ok = isinstance(value, list) and all(
        isinstance(v, list) and len(v) == 2 and all(isinstance(i, int) and not isinstance(i, bool)
                                                    for i in v) for v in value)
    if not ok or any(not (0 <= r < rows and 0 <= c < cols) for r, c in value):
        raise world_error(file, "localization.blocked", f"expected [[row, col], ...] inside the "
                                                        f"{rows} x {cols} grid, got {value!r}")
    return tuple((int(r), int(c)) for r, c in value)


def read_localization_config(spec: WorldSpec) -> LocalizationConfig:
    """Check the ``[localization]`` table of a world file.

    Raises
    ------
    probrob.core.WorldError
        The world's scenario is not ``"localization"``, a key is unknown or of the wrong
        type, a camera or the robot does not exist, or the ``training``/``changed`` lights
        are missing; the message names the file and the key.
    """
    file = spec.path
    if spec.scenario != "localization":
        raise world_error(file, "world.scenario", f"expected 'localization', got {spec.scenario!r}")
    table = dict(spec.scenario_table)
    blocked_value = table.pop("blocked", [])
    cfg = check_table(table, _FIELDS, where="localization", file=file)
    if cfg["n_orientations"] != 8:
        raise world_error(file, "localization.n_orientations", "expected 8 (GridStateSpace)")
    if not 0 <= cfg["p_forward"] <= 1:
        raise world_error(file, "localization.p_forward", f"expected a probability, got {cfg['p_forward']}")
    try:
        actions = tuple(Action.parse(a, "localization.actions") for a in cfg["actions"])
    except ValueError as err:
        raise world_error(file, "localization.actions", str(err)) from None
    cameras = {c.name for c in spec.cameras}
    for key in ("forward_camera", "side_camera"):
        if cfg[key] and cfg[key] not in cameras:
            raise world_error(file, f"localization.{key}", f"no camera named {cfg[key]!r} "
                                                           f"(cameras: {sorted(cameras)})")
    if cfg["robot"] not in {r.name for r in spec.robots}:
        raise world_error(file, "localization.robot", f"no robot named {cfg['robot']!r}")
    noise = check_table(cfg["actuator_noise"] or {}, _NOISE_FIELDS,
                        where="localization.actuator_noise", file=file)
    test = check_table(cfg["test_base"] or {}, _TEST_FIELDS, where="localization.test_base", file=file)
    lights = {}
    for name, light in cfg["lights"].items():
        checked = check_table(light, _LIGHT_FIELDS, where=f"localization.lights.{name}", file=file)
        lights[name] = {k: v for k, v in checked.items() if v is not None}
    for name in ("training", "changed"):
        if name not in lights:
            raise world_error(file, f"localization.lights.{name}", "missing required light")
    return LocalizationConfig(
        grid_origin_m=cfg["grid_origin_m"], rows=cfg["rows"], cols=cfg["cols"],
        cell_size_m=cfg["cell_size_m"], blocked=_blocked(blocked_value, cfg["rows"], cfg["cols"], file),
        robot=cfg["robot"], forward_camera=cfg["forward_camera"], side_camera=cfg["side_camera"],
        side_heading_offset=cfg["side_heading_offset"], n_components=cfg["n_components"],
        n_steps=cfg["n_steps"], pose_model=PoseModel(cfg["pose_model"]), actions=actions,
        forward_m=cfg["forward_m"], forward_diagonal_m=cfg["forward_diagonal_m"],
        turn_deg=cfg["turn_deg"], p_forward=cfg["p_forward"], clearance_m=cfg["clearance_m"],
        transition_samples=cfg["transition_samples"], transition_seed=cfg["transition_seed"],
        actuator_noise=ActuatorNoise(**noise), test_base=TestBase(**test), lights=lights)
