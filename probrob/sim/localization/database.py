"""Database images of the localization worlds, the space models fit on them, and a disk cache.

The database (Gechter et al., Section 2) holds one grey image per state and camera, taken
at the state's centre under the training light. The test base (Section 6) is a second
database "with other lighting condition and shift position": the same states, each
shifted within its cell by a test-base offset, under any light.

Space models and transition models are cached as ``.npz`` files (no pickle) in
:func:`probrob.sim.cache.default_cache_dir`, keyed by a fingerprint of the world file, the files it names,
the camera and the pybullet version; a changed world file gives a new key, so a stale
model is never loaded.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.seeding import RNGLike, as_generator
from probrob.localization import (EigenspaceModel, GridStateSpace, SpaceModelInfo,
                                  TransitionModel, estimate_transitions, grey_from_rgb,
                                  make_fingerprint)
from probrob.sim.cache import cache_folder, cached, world_fingerprint_bytes
from probrob.sim.localization.config import LocalizationConfig, read_localization_config
from probrob.sim.localization.motion import sample_transitions
from probrob.sim.worldfile import LightSpec

LightLike = str | Mapping[str, Any] | LightSpec | None


def place_robot(world: Any, config: LocalizationConfig, pose: ArrayLike) -> None:
    """Put the robot at map-frame pose ``(x, y, heading)`` (world = map + grid origin)."""
    x, y, h = (float(v) for v in np.asarray(pose, dtype=np.float64).reshape(3))
    ox, oy = config.grid_origin_m
    world.robot(config.robot).set_planar_pose(ox + x, oy + y, h)


def light_settings(config: LocalizationConfig, light: LightLike) -> dict[str, Any] | None:
    """``World.set_light`` keywords for a light name, a mapping or a LightSpec (None: keep)."""
    if light is None:
        return None
    if isinstance(light, str):
        return config.light(light)
    if isinstance(light, LightSpec):
        return dataclasses.asdict(light)
    if isinstance(light, Mapping):
        return dict(light)
    raise ValueError(f"light: expected a light name, a mapping or a LightSpec, got {light!r}")


def render_database(world: Any, state_space: GridStateSpace | None = None,
                    light: LightLike = "training", offsets: ArrayLike | None = None,
                    rng: RNGLike = None, cameras: Sequence[str] | None = None
                    ) -> dict[str, NDArray[np.float32]]:
    """Render one grey image per state and camera.

    Parameters
    ----------
    world : World
        A world with a ``[localization]`` table.
    state_space : GridStateSpace, optional
        Default: the world's grid.
    light : str, mapping, LightSpec or None, default "training"
        A light of ``[localization.lights]``, explicit settings, or ``None`` for the
        world's current light. The world's light is restored afterwards.
    offsets : array_like of shape (n_states, 3), optional
        ``(dx, dy, dheading)`` added to each state's centre (the test base); ``None``:
        the centres.
    rng : seed or Generator
        Camera noise (the world file's noise model); an int gives the same images each time.
    cameras : sequence of str, optional
        Default: the forward and side cameras of ``[localization]``.

    Returns
    -------
    dict of str to ndarray of float32 of shape (n_states, height, width)
        BT.601 grey levels in [0, 255]. The robot is put back where it was.
    """
    config = read_localization_config(world.spec)
    space = state_space if state_space is not None else config.state_space()
    names = tuple(cameras) if cameras is not None else config.cameras
    cams = [world.camera(name) for name in names]
    poses = np.array(space.centers, dtype=np.float64)
    if offsets is not None:
        off = np.asarray(offsets, dtype=np.float64)
        if off.shape != poses.shape or not np.all(np.isfinite(off)):
            raise ValueError(f"offsets: expected finite offsets of shape {poses.shape}, got {off.shape}")
        poses = poses + off
    settings = light_settings(config, light)
    seeds = np.random.SeedSequence(as_generator(rng).integers(2 ** 63)).spawn(len(cams))
    robot = world.robot(config.robot)
    saved_pose, saved_light = robot.base_pose, world.light
    out = {name: np.empty((space.n_states, cam.height, cam.width), np.float32)
           for name, cam in zip(names, cams)}
    try:
        if settings is not None:
            world.set_light(**settings)
        for cam, seed in zip(cams, seeds):
            cam.reset(seed)
        for s in range(space.n_states):
            place_robot(world, config, poses[s])
            for name, cam in zip(names, cams):
                out[name][s] = grey_from_rgb(cam.render().rgb)
    finally:
        world.set_light(**dataclasses.asdict(saved_light))
        robot.set_base_pose(saved_pose)
    return out


def test_base_offsets(world: Any, rng: RNGLike = None) -> NDArray[np.float64]:
    """Offsets of the test base, shape (n_states, 3); ``rng`` defaults to ``[test_base] seed``."""
    config = read_localization_config(world.spec)
    gen = as_generator(config.test_base.seed if rng is None else rng)
    return config.test_base.draw(config.state_space().n_states, gen)


test_base_offsets.__test__ = False  # type: ignore[attr-defined]  # not a pytest test


def render_test_base(world: Any, light: LightLike = "training", seed: int | None = None,
                     cameras: Sequence[str] | None = None) -> dict[str, NDArray[np.float32]]:
    """The test base: every state shifted within its cell, under ``light``.

    ``seed`` (default ``[test_base] seed``) draws the offsets (:func:`test_base_offsets`)
    and, through a child seed, the camera noise; another seed gives another base (a
    calibration base, say, for thresholds and kernel scales, apart from the test base).
    Returns the same as :func:`render_database`.
    """
    config = read_localization_config(world.spec)
    root = np.random.SeedSequence(config.test_base.seed if seed is None else int(seed))
    offsets_seed, noise_seed = root.spawn(2)
    offsets = test_base_offsets(world, np.random.default_rng(offsets_seed))
    return render_database(world, light=light, offsets=offsets,
                           rng=np.random.default_rng(noise_seed), cameras=cameras)


def recognition_rate(model: EigenspaceModel, images: ArrayLike) -> float:
    """PCA alone: the fraction of states ``s`` whose image ``images[s]`` is nearest to ``s``.

    ``images`` has shape (n_states, height, width), one image per state in state order (a
    test base); the paper saw about 36 % under controlled light and 10 % under changed light.
    """
    im = np.asarray(images)
    if im.ndim != 3 or im.shape[0] != model.n_states:
        raise ValueError(f"images: expected one image per state, shape ({model.n_states}, h, w), "
                         f"got {im.shape}")
    W = model.project(im, "images")
    nearest = [int(np.argmin(model.distances_from_weights(w))) for w in W]
    return float(np.mean(np.array(nearest) == np.arange(model.n_states)))


def space_model_fingerprint(world: Any, camera: str) -> str:
    """:func:`probrob.localization.make_fingerprint` of the world (and its assets) and a camera.

    The camera part is its intrinsics ``K``, size, clipping planes, its pose on the mount
    and its noise model, so moving a camera on the robot changes the key as well.
    """
    cam = world.camera(camera)
    spec = cam.spec
    noise = dataclasses.astuple(spec.noise)
    camera_vector = np.concatenate([cam.K.ravel(), [cam.width, cam.height, cam.near, cam.far],
                                    cam.mount_from_camera.ravel(), noise])
    return make_fingerprint(world_fingerprint_bytes(world), camera_vector)


def build_space_model(world: Any, camera: str, n_components: int | None = None, *,
                      light: str = "training", seed: int = 0,
                      cache_dir: str | os.PathLike | None = None, use_cache: bool = True
                      ) -> EigenspaceModel:
    """Render the database of ``camera`` and fit the eigenspace model, cached on disk.

    Parameters
    ----------
    world : World
    camera : str
    n_components : int, optional
        Default: ``[localization] n_components``.
    light : str, default "training"
        The light of ``[localization.lights]`` the database is taken under.
    seed : int, default 0
        Camera noise of the database images.
    cache_dir : path-like, optional
        Default :func:`probrob.sim.cache.default_cache_dir`; the file is
        ``<world>-<camera>-<light>-k<n>-s<seed>-<fingerprint[:16]>.npz``.
    use_cache : bool, default True
        ``False`` always renders and fits (and writes nothing).

    Returns
    -------
    EigenspaceModel
        Its ``info`` names the world, the camera and the fingerprint
        (:func:`space_model_fingerprint`); check it with ``model.check_compatible``.
    """
    config = read_localization_config(world.spec)
    k = config.n_components if n_components is None else int(n_components)
    fingerprint = space_model_fingerprint(world, camera)
    info = SpaceModelInfo(world.name, camera, fingerprint)
    space = config.state_space()

    def build() -> EigenspaceModel:
        images = render_database(world, space, light=light, rng=seed, cameras=[camera])[camera]
        return EigenspaceModel.fit(images, np.arange(space.n_states), space.n_states, k, info=info)

    def load(path: Path) -> EigenspaceModel:
        model = EigenspaceModel.load(path)
        model.check_compatible(world.name, camera, fingerprint)
        if model.n_components != k or model.n_states != space.n_states:
            raise ValueError("cached model of another size")
        return model

    if not use_cache:
        return build()
    directory = cache_folder(cache_dir)
    path = directory / "localization" / f"{world.name}-{camera}-{light}-k{k}-s{seed}-{fingerprint[:16]}.npz"
    return cached(path, load, build, lambda m, tmp: m.save(tmp))


def build_transition_model(world: Any, n_per_state_action: int | None = None, *,
                           seed: int | None = None, alpha: float = 1.0,
                           cache_dir: str | os.PathLike | None = None, use_cache: bool = True
                           ) -> TransitionModel:
    """T[s'|s, a] estimated from executed moves (:func:`sample_transitions`), cached on disk.

    Defaults: ``[localization] transition_samples`` and ``transition_seed``.
    """
    config = read_localization_config(world.spec)
    n = config.transition_samples if n_per_state_action is None else int(n_per_state_action)
    seed = config.transition_seed if seed is None else int(seed)
    space = config.state_space()

    def build() -> TransitionModel:
        return estimate_transitions(space, sample_transitions(world, n, seed), alpha=alpha)

    if not use_cache:
        return build()
    key = hashlib.sha256(world_fingerprint_bytes(world) + f"{n}/{seed}/{alpha!r}".encode()).hexdigest()
    directory = cache_folder(cache_dir)
    path = directory / "localization" / f"{world.name}-transitions-n{n}-s{seed}-{key[:16]}.npz"
    return cached(path, lambda f: TransitionModel.load(f, space), build, lambda m, tmp: m.save(tmp))


def test_base_distances(world: Any, model: EigenspaceModel, light: str = "training",
                        seed: int | None = None, *, cache_dir: str | os.PathLike | None = None,
                        use_cache: bool = True) -> NDArray[np.float64]:
    """Eigenspace distances from each test-base image to every state, shape (n_states, n_states).

    Row ``s`` is ``d(.)`` of the image of state ``s`` shifted within its cell
    (:func:`render_test_base` with ``seed``) under ``light``: what
    :func:`probrob.localization.fit_temperature` and the neighbourhood thresholds are
    calibrated on (use a ``seed`` other than the test base's for a calibration base). The
    projected weights (n_states x n_components) are cached beside the space model.
    """
    camera = model.info.camera_name
    fingerprint = space_model_fingerprint(world, camera)
    model.check_compatible(world.name, camera, fingerprint)
    config = read_localization_config(world.spec)
    seed = config.test_base.seed if seed is None else int(seed)

    def build() -> NDArray[np.float32]:
        images = render_test_base(world, light, seed, cameras=[camera])[camera]
        return model.project(images, "images")

    if use_cache:
        directory = cache_folder(cache_dir)
        key = hashlib.sha256(model.weights.tobytes() + model.components.tobytes()).hexdigest()
        path = directory / "localization" / (f"{world.name}-{camera}-testbase-{light}-s{seed}-"
                                              f"{fingerprint[:12]}-{key[:12]}.npz")

        def load(f: Path) -> NDArray[np.float32]:
            with np.load(f, allow_pickle=False) as data:
                w = data["weights"]
            if w.shape != (model.n_states, model.n_components):
                raise ValueError("cached weights of another size")
            return w

        W = cached(path, load, build, lambda w, tmp: np.savez(tmp, weights=w))
    else:
        W = build()
    return np.stack([model.distances_from_weights(w) for w in W])


test_base_distances.__test__ = False  # type: ignore[attr-defined]  # not a pytest test
