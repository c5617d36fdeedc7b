"""A PyBullet world built from a TOML world file, with its own physics client.

Example
-------
>>> from probrob.sim import load_world
>>> with load_world("corridor") as world:          # doctest: +SKIP
...     frame = world.cameras["side"].render()
...     frame.rgb.shape
(96, 128, 3)
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any

import numpy as np
import pybullet as p

from probrob.core.errors import ClosedError
from probrob.sim.camera import Camera, Mount
from probrob.sim.loading import load_texture, load_urdf
from probrob.sim.paths import resolve_world_path
from probrob.sim.robots import BaseMount, LinkMount, Robot, WorldMount
from probrob.sim.schema import world_error
from probrob.sim.worldfile import BodySpec, LightSpec, WorldSpec, read_world_file


class World:
    """A simulated world: one pybullet physics client, its bodies, robots, cameras and light.

    Parameters
    ----------
    spec : WorldSpec
        A checked world file (see :func:`probrob.sim.worldfile.read_world_file`).
    gui : bool, default False
        Connect with ``p.GUI`` instead of the headless ``p.DIRECT``.

    Attributes
    ----------
    spec : WorldSpec
    path : pathlib.Path
        The world file.
    bodies : dict of str to int
        Body name -> pybullet unique id (robots included).
    robots : dict of str to Robot
    cameras : dict of str to Camera
    groups : dict of str to list of str
        ``group`` label of ``[[bodies]]`` -> body names.

    Notes
    -----
    Every pybullet call passes ``physicsClientId``, so several worlds live side by side in
    one process. ``close()`` disconnects and is safe to call twice; any use after it raises
    :class:`probrob.core.ClosedError`.
    """

    def __init__(self, spec: WorldSpec, *, gui: bool = False) -> None:
        if not isinstance(spec, WorldSpec):
            raise ValueError(f"spec: expected a WorldSpec, got {type(spec).__name__}")
        self.spec = spec
        self.path = spec.path
        self.name = spec.name
        self._light = spec.light
        self._client: int | None = None
        client = p.connect(p.GUI if gui else p.DIRECT)
        if client < 0:
            raise RuntimeError("pybullet: could not connect a physics client")
        self._client = client
        try:
            self._build()
        except BaseException:
            self.close()
            raise

    @classmethod
    def from_file(cls, path: str | os.PathLike, *, gui: bool = False) -> "World":
        """Build a world from a TOML file (or a bare packaged name such as ``"corridor"``)."""
        return cls(read_world_file(resolve_world_path(path)), gui=gui)

    # -- building ---------------------------------------------------------------------
    def _build(self) -> None:
        c = self._client
        spec = self.spec
        p.setGravity(*spec.gravity, physicsClientId=c)
        p.setTimeStep(spec.time_step_s, physicsClientId=c)
        self.bodies: dict[str, int] = {}
        self.groups: dict[str, list[str]] = {}
        for i, body in enumerate(spec.bodies):
            self.bodies[body.name] = self._load_body(body, f"bodies[{i}]")
            if body.group:
                self.groups.setdefault(body.group, []).append(body.name)
        self.robots: dict[str, Robot] = {}
        for i, robot in enumerate(spec.robots):
            key = f"robots[{i}].urdf" if len(spec.robots) > 1 else "robot.urdf"
            body_id = load_urdf(robot.urdf, robot.position, robot.orientation,
                                useFixedBase=robot.fixed_base, globalScaling=robot.scale,
                                physicsClientId=c, file=spec.path, key=key)
            self.bodies[robot.name] = body_id
            self.robots[robot.name] = Robot(robot.name, body_id, self)
        self.cameras: dict[str, Camera] = {}
        for i, cam in enumerate(spec.cameras):
            mount: Mount
            if cam.mount == "world":
                mount = WorldMount()
            elif cam.mount == "base":
                mount = BaseMount(self.robots[cam.robot])
            else:
                robot = self.robots[cam.robot]
                if cam.link not in robot.link_names:
                    raise world_error(spec.path, f"cameras[{i}].link",
                                      f"robot {cam.robot!r} has no link {cam.link!r} "
                                      f"(links: {sorted(robot.link_names)})")
                mount = LinkMount(robot, cam.link)
            self.cameras[cam.name] = Camera(cam, mount, self)

    def _load_body(self, body: BodySpec, where: str) -> int:
        c = self._client
        if body.kind == "urdf":
            body_id = load_urdf(body.urdf, body.position, body.orientation,
                                useFixedBase=body.fixed_base, globalScaling=body.scale,
                                physicsClientId=c, file=self.spec.path, key=f"{where}.urdf")
            if body.color is not None:
                for link in range(-1, p.getNumJoints(body_id, physicsClientId=c)):
                    p.changeVisualShape(body_id, link, rgbaColor=body.color, physicsClientId=c)
        else:
            color = body.color if body.color is not None else (0.8, 0.8, 0.8, 1.0)
            if body.kind == "box":
                half = [s / 2.0 for s in body.size]
                col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
                vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=color,
                                          physicsClientId=c)
            elif body.kind == "cylinder":
                col = p.createCollisionShape(p.GEOM_CYLINDER, radius=body.radius,
                                             height=body.length, physicsClientId=c)
                vis = p.createVisualShape(p.GEOM_CYLINDER, radius=body.radius, length=body.length,
                                          rgbaColor=color, physicsClientId=c)
            else:
                col = p.createCollisionShape(p.GEOM_SPHERE, radius=body.radius, physicsClientId=c)
                vis = p.createVisualShape(p.GEOM_SPHERE, radius=body.radius, rgbaColor=color,
                                          physicsClientId=c)
            body_id = p.createMultiBody(baseMass=body.mass, baseCollisionShapeIndex=col,
                                        baseVisualShapeIndex=vis, basePosition=body.position,
                                        baseOrientation=body.orientation, physicsClientId=c)
        if body.texture is not None:
            texture = load_texture(body.texture, physicsClientId=c, file=self.spec.path,
                                   key=f"{where}.texture")
            p.changeVisualShape(body_id, -1, textureUniqueId=texture, physicsClientId=c)
        return body_id

    # -- state --------------------------------------------------------------------------
    def _check_open(self) -> None:
        if self._client is None:
            raise ClosedError(f"world {self.name!r} ({self.path}) was closed")

    @property
    def client(self) -> int:
        """The pybullet physics client id (raises :class:`ClosedError` after ``close()``)."""
        self._check_open()
        return self._client  # type: ignore[return-value]

    @property
    def closed(self) -> bool:
        return self._client is None

    @property
    def light(self) -> LightSpec:
        """Current TinyRenderer light settings."""
        self._check_open()
        return self._light

    def set_light(self, **changes: Any) -> LightSpec:
        """Change the light for later renders; keys as in ``[lights]`` of the world file.

        Parameters
        ----------
        direction, color : sequence of 3 floats
        distance, ambient, diffuse, specular : float (non-negative)
        shadow : bool

        Returns
        -------
        LightSpec
            The new settings (all-or-nothing: on a bad value nothing changes).
        """
        self._check_open()
        fields = {f.name for f in dataclasses.fields(LightSpec)}
        checked: dict[str, Any] = {}
        for key, value in changes.items():
            if key not in fields:
                raise ValueError(f"{key}: unknown light setting; expected one of {sorted(fields)}")
            if key in ("direction", "color"):
                arr = np.asarray(value, dtype=float)
                if arr.shape != (3,) or not np.all(np.isfinite(arr)) or (key == "color" and np.any(arr < 0)):
                    raise ValueError(f"{key}: expected 3 finite numbers, got {value!r}")
                checked[key] = tuple(float(v) for v in arr)
            elif key == "shadow":
                if not isinstance(value, (bool, np.bool_)):
                    raise ValueError(f"shadow: expected a bool, got {value!r}")
                checked[key] = bool(value)
            else:
                if isinstance(value, bool) or not isinstance(value, (int, float, np.number)) \
                        or not math.isfinite(value) or value < 0:
                    raise ValueError(f"{key}: expected a non-negative number, got {value!r}")
                checked[key] = float(value)
        self._light = dataclasses.replace(self._light, **checked)
        return self._light

    def reset_cameras(self, seed: int | np.random.SeedSequence | None) -> None:
        """Give every camera its own noise generator, spawned from ``seed`` in file order."""
        self._check_open()
        root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        for i, camera in enumerate(self.cameras.values()):
            camera.reset(np.random.SeedSequence(root.entropy, spawn_key=(*root.spawn_key, i)))

    def camera(self, name: str) -> Camera:
        """The camera called ``name``."""
        self._check_open()
        if name not in self.cameras:
            raise ValueError(f"name: expected one of {sorted(self.cameras)}, got {name!r}")
        return self.cameras[name]

    def robot(self, name: str | None = None) -> Robot:
        """The robot called ``name`` (the only robot if ``None``)."""
        self._check_open()
        if name is None:
            if len(self.robots) != 1:
                raise ValueError(f"name: expected one of {sorted(self.robots)} (the world has "
                                 f"{len(self.robots)} robots)")
            return next(iter(self.robots.values()))
        if name not in self.robots:
            raise ValueError(f"name: expected one of {sorted(self.robots)}, got {name!r}")
        return self.robots[name]

    def step(self, n: int = 1) -> None:
        """Advance the physics ``n`` steps of ``time_step_s``."""
        self._check_open()
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"n: expected a non-negative number of steps, got {n!r}")
        for _ in range(int(n)):
            p.stepSimulation(physicsClientId=self._client)

    def close(self) -> None:
        """Disconnect the physics client; safe to call more than once."""
        if self._client is not None:
            client, self._client = self._client, None
            try:
                p.disconnect(physicsClientId=client)
            except p.error:  # already gone (interpreter shutting down)
                pass

    def __enter__(self) -> "World":
        self._check_open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

    def __repr__(self) -> str:
        state = "closed" if self.closed else f"client={self._client}"
        return f"World({self.name!r}, {state}, path={str(self.path)!r})"


def load_world(name_or_path: str | os.PathLike, *, gui: bool = False) -> World:
    """Load a world by bare name (``"corridor"`` -> ``worlds/corridor.toml``) or by path."""
    return World.from_file(name_or_path, gui=gui)
