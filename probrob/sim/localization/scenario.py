"""The grid POMDP localization scenario (Gechter, Thomas & Charpillet): a robot patrols a room.

The world file's ``[localization]`` table (see ``worlds/pca_room.toml`` and
:mod:`probrob.sim.localization.config`) gives the grid, the moves, the actuator noise, the
test-base offsets and the lights. An episode::

    scenario = LocalizationScenario("pca_room", light="changed", kidnap_at=30)
    observation, info = scenario.reset(seed=3)        # CameraImages(forward, side), grey
    for t in range(scenario.n_steps):
        control, observation, info = scenario.step()   # control: an Action
    info["truth"], info["state_index"]                 # never given to the estimators

The models the estimators need are public on the scenario: ``state_space``,
:meth:`LocalizationScenario.transition_model` (T estimated from executed moves) and
:meth:`LocalizationScenario.space_model` (the eigenspace of a camera's database, always
under the training light); both are cached on disk (:mod:`probrob.sim.localization.database`).

Seeding: ``reset(seed)`` derives independent child streams (start, policy, actuator noise,
test-base offsets, kidnapping, camera noise); the camera noise of step ``t`` has its own
child seed, so rendering anything else between steps (a database, say) leaves the episode
as it was. Same world file and seed give the same episode, bit for bit.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from probrob.localization import Action, CameraImages, EigenspaceModel, TransitionModel, grey_from_rgb
from probrob.localization.states import nearest_states
from probrob.sim.localization.config import LocalizationConfig, PoseModel, read_localization_config
from probrob.sim.localization.database import (build_space_model, build_transition_model, light_settings,
                                               place_robot, recognition_rate, render_test_base,
                                               space_model_fingerprint, test_base_distances)
from probrob.sim.localization.motion import PyBulletExecutor
from probrob.sim.scenario import ScenarioBase, check_count
from probrob.sim.world import World
from probrob.sim.worldfile import WorldSpec

__all__ = ["LocalizationScenario"]

_STREAMS = ("start", "policy", "actuator", "offset", "kidnap", "camera")


class LocalizationScenario(ScenarioBase):
    """Episodes of a robot with a forward and a side camera patrolling a grid of states.

    Parameters
    ----------
    world : str, path-like or World, default "pca_room"
        A world name (``worlds/<name>.toml``), a path, or an open :class:`World` (not closed
        by :meth:`close` then) with a ``[localization]`` table.
    n_steps : int, optional
        Default ``[localization] n_steps``.
    light : str, default "training"
        The light of ``[localization.lights]`` the episode's images are taken under
        (``"changed"``: the lighting experiment). The databases always use "training".
    kidnap_at : int, optional
        At this step (1-based), after the move, the robot is teleported to a random other
        state; ``info["kidnapped"]`` is True at that step only.
    pose_model : PoseModel or str, optional
        Default ``[localization] pose_model``.
    cache_dir : path-like, optional
        Where the space and transition models are cached (default
        :func:`~probrob.sim.cache.default_cache_dir`).
    gui : bool, default False

    Attributes
    ----------
    name : str
        ``"localization"``.
    config : LocalizationConfig
    state_space : GridStateSpace
    actions : tuple of Action
    side_heading_offset : int
        For :class:`probrob.localization.TwoCameraPOMDPLocalizer` without a side database.
    world : World
    world_path : str
    announced_start : int or None
        The state the robot was told it starts in, set by :meth:`reset` (``None`` before):
        a public fact like "the robot leaves its dock here", for methods that start from a
        known position (``reset(prior=scenario.announced_start)``). The robot really starts
        there (the state's centre plus a test-base offset); it is not read from ``info``.
    """

    name = table = "localization"
    config_class = LocalizationConfig

    def __init__(self, world: Any = "pca_room", *, n_steps: int | None = None,
                 light: str = "training", kidnap_at: int | None = None,
                 pose_model: PoseModel | str | None = None,
                 cache_dir: str | os.PathLike | None = None, gui: bool = False) -> None:
        n_steps = check_count("n_steps", n_steps, 0, optional=True)
        self.kidnap_at = check_count("kidnap_at", kidnap_at, 1, optional=True)
        if isinstance(world, World):
            spec = world.spec
            self.world_path, self.config = str(spec.path), self.read_config(spec)
        else:
            spec = self._load(world)
        config = self.config
        light_settings(config, light)                      # ValueError for an unknown light
        self.pose_model = PoseModel(pose_model) if pose_model is not None else config.pose_model
        self.state_space = config.state_space()
        self.actions = config.actions
        self.side_heading_offset = config.side_heading_offset
        self.n_steps = config.n_steps if n_steps is None else n_steps
        self.light = light
        self.cache_dir = cache_dir
        if isinstance(world, World):
            self.world, self._owns_world = world, False      # not closed by close()
        else:
            self._open_world(spec, gui=gui)
        self.executor = PyBulletExecutor(self.world, config)
        self._pose: np.ndarray | None = None
        self.announced_start: int | None = None

    @classmethod
    def read_config(cls, spec: WorldSpec, **extra: Any) -> LocalizationConfig:
        """The ``[localization]`` table (:func:`~probrob.sim.localization.config.read_localization_config`)."""
        return read_localization_config(spec)

    # -- models for the estimators ------------------------------------------------------
    def space_model(self, camera: str | None = None, n_components: int | None = None) -> EigenspaceModel:
        """The eigenspace model of ``camera``'s database (training light, cell centres).

        Default: the forward camera, ``[localization] n_components``; built once, then read
        from the disk cache.
        """
        name = self.config.forward_camera if camera is None else camera
        model = build_space_model(self.world, name, n_components, cache_dir=self.cache_dir)
        model.check_compatible(self.world.name, name, space_model_fingerprint(self.world, name))
        return model

    def transition_model(self) -> TransitionModel:
        """T[s'|s, a] estimated from ``transition_samples`` executed moves per (s, a)."""
        return build_transition_model(self.world, cache_dir=self.cache_dir)

    def recognition_rate(self, light: str = "training", camera: str | None = None) -> float:
        """PCA-alone recognition rate on the test base under ``light`` (see
        :func:`~probrob.sim.localization.database.recognition_rate`)."""
        name = self.config.forward_camera if camera is None else camera
        images = render_test_base(self.world, light, cameras=[name])[name]
        return recognition_rate(self.space_model(name), images)

    def calibration_distances(self, light: str = "training", seed: int = 123,
                              camera: str | None = None) -> np.ndarray:
        """Distances of a calibration base (shifted positions, its own ``seed``) to every
        state, shape (n_states, n_states): fit kernel scales and thresholds on these, not on
        the episodes (:func:`~probrob.sim.localization.database.test_base_distances`)."""
        return test_base_distances(self.world, self.space_model(camera), light, seed,
                                   cache_dir=self.cache_dir)

    def map_description(self) -> dict[str, Any]:
        """The map for figures, JSON-ready: the grid and the floor plan in the map frame.

        Returns
        -------
        dict
            ``rows``, ``cols``, ``cell_size_m``, ``blocked`` (list of [row, col]),
            ``side_heading_offset`` and ``footprints``: one ``{"name", "group", "center",
            "size", "yaw"}`` per box body standing on the floor (walls, furniture, desks;
            not the floor, the ceiling, glare patches or wall posters), centre and size in
            metres in the map frame, yaw in radians.
        """
        ox, oy = self.config.grid_origin_m
        footprints = []
        for body in self.world.spec.bodies:
            if body.kind != "box" or body.group in ("floor", "ceiling", "reflection", "lamp"):
                continue
            if body.position[2] - body.size[2] / 2 > 0.05 or min(body.size[:2]) < 0.03:
                continue                                     # hangs on a wall, or a thin panel
            x, y, z, w = body.orientation
            yaw = float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
            footprints.append({"name": body.name, "group": body.group,
                               "center": [body.position[0] - ox, body.position[1] - oy],
                               "size": [body.size[0], body.size[1]], "yaw": yaw})
        return {"rows": self.state_space.rows, "cols": self.state_space.cols,
                "cell_size_m": self.state_space.cell_size,
                "blocked": [list(map(int, rc)) for rc in np.argwhere(self.state_space.blocked)],
                "side_heading_offset": self.side_heading_offset, "footprints": footprints}

    # -- episode ------------------------------------------------------------------------
    def _state(self) -> int:
        return int(nearest_states(self.state_space, self._pose[None])[0])

    def _shifted_centre(self, state: int) -> np.ndarray:
        pose = self.state_space.centers[state] + self.config.test_base.draw(1, self._rng["offset"])[0]
        pose[2] %= 2 * np.pi
        return pose

    def _observe(self) -> CameraImages:
        place_robot(self.world, self.config, self._pose)
        step_seed = np.random.SeedSequence(self._camera_seed.entropy,
                                           spawn_key=(*self._camera_seed.spawn_key, self._t))
        images = []
        for cam_seed, name in zip(step_seed.spawn(len(self.config.cameras)), self.config.cameras):
            camera = self.world.camera(name)
            camera.reset(cam_seed)
            images.append(grey_from_rgb(camera.render().rgb))
        return CameraImages(*images)

    def _info(self, kidnapped: bool = False) -> dict[str, Any]:
        return {"truth": self._pose.copy(), "state_index": self._state(), "t": self._t,
                "kidnapped": kidnapped}

    def reset(self, seed: int | np.random.SeedSequence | None = None) -> tuple[CameraImages, dict]:
        """Start an episode at a random state (its centre plus a test-base offset).

        The start state is published as :attr:`announced_start`.

        Returns
        -------
        observation : CameraImages
            Grey float32 images of the forward and (if any) side camera.
        info : dict
            ``"truth"``: ndarray (3,) true ``(x, y, heading)`` in the map frame;
            ``"state_index"``: the nearest state; ``"t"``: 0; ``"kidnapped"``: False.
        """
        seeds = self._begin_episode(seed, len(_STREAMS))
        self._rng = {name: np.random.default_rng(s) for name, s in zip(_STREAMS, seeds)}
        self._camera_seed = seeds[_STREAMS.index("camera")]
        self.world.set_light(**light_settings(self.config, self.light))
        start = int(self._rng["start"].integers(self.state_space.n_states))
        self._pose = self._shifted_centre(start)
        self.announced_start = start
        return self._observe(), self._info()

    def _choose_action(self, state: int) -> Action:
        rng = self._rng["policy"]
        turns = [a for a in self.actions if a is not Action.FORWARD]
        can_forward = Action.FORWARD in self.actions and \
            self.state_space.successor(state, Action.FORWARD) != state
        if can_forward and (not turns or rng.random() < self.config.p_forward):
            return Action.FORWARD
        if not turns:
            return Action.FORWARD
        return turns[int(rng.integers(len(turns)))]

    def step(self) -> tuple[Action, CameraImages, dict]:
        """Choose a move, execute it with actuator noise, render both cameras.

        Returns
        -------
        control : Action
            The move commanded (not what happened).
        observation : CameraImages
        info : dict
            ``"truth"``, ``"state_index"``, ``"t"`` (1, 2, ...), ``"kidnapped"``.
        """
        self._advance(bounded=False)           # a patrol may run past n_steps
        action = self._choose_action(self._state())
        pose = self.executor.execute(self._pose, action, self._rng["actuator"])
        if self.pose_model is PoseModel.GRID:
            pose = self._shifted_centre(int(nearest_states(self.state_space, pose[None])[0]))
        self._pose = pose
        kidnapped = self.kidnap_at is not None and self._t == self.kidnap_at
        if kidnapped:
            here = self._state()
            other = int(self._rng["kidnap"].integers(self.state_space.n_states - 1))
            self._pose = self._shifted_centre(other + (other >= here))
        return action, self._observe(), self._info(kidnapped)

    def _repr_fields(self) -> dict[str, Any]:
        return {"n_steps": self.n_steps, "light": self.light, "kidnap_at": self.kidnap_at}
