"""Codebooks of the tracking scenario's objects: object models, renders, encoders, cache.

Split from :mod:`probrob.sim.tracking` (which re-exports every public name here).

Object frame: the tracked frame ``o`` is the body's URDF frame moved to the centre of its
visual mesh's bounding box (:func:`model_center`; axes unchanged); :func:`model_points`
are mesh vertices in that frame (ADD / ADD-S).

Codebooks: :func:`render_view_crops` renders the object model alone (its URDF and scale
from the world file, in a private pybullet client) from every viewpoint of a
:class:`~probrob.tracking.RotationGrid` at ``codebook_distance_m`` on the optical axis,
crops ``crop_size_m`` about the object origin's projection (as the filter crops about a
particle) to ``crop_pixels``; in-plane rotations are crop rotations
(:func:`~probrob.tracking.build_codebook`). :func:`object_codebook` fits the encoder --
a :class:`~probrob.tracking.PCAEncoder` on augmented renders (``encoder="pca"``, the
default) or a :class:`~probrob.tracking.DenoisingAutoencoder` trained from augmented to
clean renders (``encoder="dae"``, PoseRBPF's choice, :data:`DAE_OPTIONS`) -- and caches
renders, the fitted encoder (PCA arrays or DAE weights) and codebook (``.npz``, no
pickles) under ``default_cache_dir() / "tracking"`` keyed by object, grid, encoder
settings / fingerprint, seed, ``n_train`` and a fingerprint of the world and model files,
so PCA and DAE codebooks coexist.
"""

from __future__ import annotations

import time
from enum import Enum
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pybullet as p
from scipy.spatial.transform import Rotation

from probrob.sim.assets import urdf_asset_paths
from probrob.sim.loading import load_urdf
from probrob.sim.camera import projection_matrix_from_K, view_matrix_from_pose
from probrob.sim.cache import cache_folder, cached, digest
from probrob.tracking import (COARSE_GRID, Codebook, CropAugmenter, DenoisingAutoencoder,
                              PCAEncoder, RotationGrid, build_codebook, codebook_path)
from probrob.tracking.crops import crop_at

__all__ = ["render_view_crops", "render_body_crops", "fit_pca_codebook", "object_codebook", "model_points", "model_center",
           "model_fingerprint", "EncoderKind", "make_encoder", "DAE_OPTIONS",
           "DAE_FAST_OPTIONS", "DAE_AUGMENTER", "DAE_TRAIN", "PCA_AUGMENTER"]


# -- object models ---------------------------------------------------------------------------
def _body(spec: Any, name: str) -> Any:
    for b in spec.bodies:
        if b.name == name:
            return b
    raise ValueError(f"object: expected one of the world's bodies, got {name!r}")


def model_fingerprint(spec: Any, name: str, *extra: Any) -> str:
    """sha1 of the body's URDF and the files it names, its scale and ``extra`` (16 hex)."""
    body = _body(spec, name)
    assets = [next((c.read_bytes() for c in candidates if c.is_file()), b"")
              for _, candidates in urdf_asset_paths(Path(body.urdf))]
    return digest(Path(body.urdf).read_bytes(), *assets, (float(body.scale), *extra))


def _mesh_vertices(spec: Any, name: str) -> np.ndarray:
    """Every vertex (n, 3) of the body's OBJ visual meshes in its URDF frame, scaled."""
    body = _body(spec, name)
    c = p.connect(p.DIRECT)
    try:
        b = load_urdf(body.urdf, globalScaling=body.scale, physicsClientId=c)
        pts = []
        for shape in p.getVisualShapeData(b, physicsClientId=c):
            scale, mesh, pos, quat = shape[3], shape[4].decode(), shape[5], shape[6]
            if not mesh.endswith(".obj"):
                continue
            with open(mesh) as fh:
                v = np.array([[float(x) for x in line.split()[1:4]] for line in fh
                              if line.startswith("v ")])
            pts.append(Rotation.from_quat(quat).apply(v * np.asarray(scale)) + pos)
    finally:
        p.disconnect(c)
    if not pts:
        raise ValueError(f"object: {name!r} has no OBJ visual mesh")
    return np.concatenate(pts)


def model_center(spec: Any, name: str) -> np.ndarray:
    """Centre (3,) of the bounding box of the body's visual mesh, in its URDF frame.

    The tracked object frame ``o`` is the URDF frame moved to this centre (axes kept), as
    pose data sets centre their models: crops about the projected origin then frame the
    object, and a detection's centroid is near the origin.
    """
    v = _mesh_vertices(spec, name)
    return 0.5 * (v.min(axis=0) + v.max(axis=0))


def model_points(spec: Any, name: str, n_max: int = 500) -> np.ndarray:
    """Vertices (n, 3) of the body's visual meshes in the object frame (centred, see
    :func:`model_center`), for ADD / ADD-S; at most ``n_max``, evenly subsampled."""
    v = _mesh_vertices(spec, name)
    v = v - 0.5 * (v.min(axis=0) + v.max(axis=0))
    return v[np.linspace(0, len(v) - 1, min(n_max, len(v))).astype(int)]


def render_view_crops(spec: Any, name: str, grid: RotationGrid, *, distance_m: float,
                      crop_size_m: float, crop_pixels: int) -> np.ndarray:
    """Grey crops (n_views, crop_pixels, crop_pixels) in [0, 1], background 0, of the object
    alone seen from every viewpoint of ``grid`` (in-plane 0): ``T^c_o = (R_co, (0, 0, d))``
    with ``o`` the centred object frame (:func:`model_center`).

    The render is ``2 crop_pixels`` square with ``f = 2 crop_pixels d / crop_size_m``, so the
    whole image is the crop of side ``crop_size_m``; the light comes from above and behind
    the camera (fixed in the camera frame).
    """
    body = _body(spec, name)
    center = model_center(spec, name)

    def load(c: int) -> int:                            # object centre at the origin
        return load_urdf(body.urdf, (-center).tolist(), globalScaling=body.scale,
                         useFixedBase=True, physicsClientId=c)

    return render_body_crops(load, grid, distance_m=distance_m, crop_size_m=crop_size_m,
                             crop_pixels=crop_pixels, light=spec.light)


def render_body_crops(load: Callable[[int], int], grid: RotationGrid, *, distance_m: float,
                      crop_size_m: float, crop_pixels: int, light: Any) -> np.ndarray:
    """The renders of :func:`render_view_crops` of the body that ``load(client)`` puts in a
    private DIRECT client (returning its id), its object frame at the origin; ``light`` is
    a world's light spec (``color``, ``distance``, ``ambient``, ``diffuse``,
    ``specular``)."""
    S = 2 * int(crop_pixels)
    f = S * distance_m / crop_size_m
    K = np.array([[f, 0, (S - 1) / 2], [0, f, (S - 1) / 2], [0, 0, 1.0]])
    proj = projection_matrix_from_K(K, S, S, 0.05, distance_m + 2.0).T.ravel().tolist()
    e, a = np.divmod(np.arange(grid.n_views), grid.n_azimuth)
    R_co = grid.matrices(grid.index(e, a, 0))
    c = p.connect(p.DIRECT)
    out = np.empty((grid.n_views, crop_pixels, crop_pixels), dtype=np.float32)
    try:
        b = load(c)
        for v in range(grid.n_views):
            T_co = np.eye(4)
            T_co[:3, :3], T_co[:3, 3] = R_co[v], (0.0, 0.0, distance_m)
            T_oc = np.linalg.inv(T_co)                  # camera in the object (= world) frame
            d_light = T_oc[:3, :3] @ np.array([0.3, -1.0, -1.0])
            _, _, rgba, _, seg = p.getCameraImage(
                S, S, viewMatrix=view_matrix_from_pose(T_oc).T.ravel().tolist(),
                projectionMatrix=proj, lightDirection=d_light.tolist(),
                lightColor=list(light.color), lightDistance=light.distance, shadow=0,
                lightAmbientCoeff=light.ambient, lightDiffuseCoeff=light.diffuse,
                lightSpecularCoeff=light.specular, renderer=p.ER_TINY_RENDERER,
                physicsClientId=c)
            grey = np.asarray(rgba, np.float32).reshape(S, S, 4)[..., :3].mean(axis=2) / 255
            grey[np.asarray(seg).reshape(S, S) != b] = 0.0
            out[v] = crop_at(grey, [[(S - 1) / 2, (S - 1) / 2]], [S], (crop_pixels,) * 2)[0]
    finally:
        p.disconnect(c)
    return out


def _rotated_views(views: np.ndarray, grid: RotationGrid, n: int, g: np.random.Generator
                   ) -> np.ndarray:
    """``n`` clean crops: random views turned to random in-plane bins."""
    from probrob.tracking import rotate_crop

    pick = g.integers(0, views.shape[0], n)
    angles = grid.crop_angle_deg(g.integers(0, grid.n_inplane, n))
    return np.stack([rotate_crop(views[k], a) for k, a in zip(pick, angles)])


#: The PCA encoder's training augmentations: light pixel noise, light changes, occlusion
#: and crop misalignment (no clutter); part of the fitted PCA's cache key.
PCA_AUGMENTER = CropAugmenter(noise_std=0.03, occlusion_prob=0.3, clutter_prob=0.0,
                              shift_fraction=0.05, scale_range=(0.9, 1.1))


def _training_crops(views: np.ndarray, grid: RotationGrid, n: int, rng: Any) -> np.ndarray:
    """PCA's training set: the views and ``n`` augmented crops (random views at random
    in-plane bins, misaligned a little, :data:`PCA_AUGMENTER`)."""
    g = np.random.default_rng(rng)
    rotated = _rotated_views(views, grid, n, g)
    return np.concatenate([views, PCA_AUGMENTER(rotated, g)])


def fit_pca_codebook(views: np.ndarray, grid: RotationGrid, name: str, *,
                     n_components: int = 64, n_train: int = 3000, seed: int = 0
                     ) -> tuple[Codebook, PCAEncoder]:
    """A PCA encoder fitted as :func:`object_codebook` fits it (the views and ``n_train``
    augmented crops, :data:`PCA_AUGMENTER`) and the codebook of ``views``, uncached."""
    enc = make_encoder(EncoderKind.PCA, n_components=n_components)
    enc = enc.fit(_training_crops(views, grid, int(n_train), seed), rng=seed)
    return build_codebook(views, grid, enc, name), enc


class EncoderKind(str, Enum):
    """The crop encoder of a codebook: PCA (linear, the default) or the de-noising
    auto-encoder of PoseRBPF / Sundermeyer et al. (scikit-learn MLP, bottleneck code)."""

    PCA = "pca"
    DAE = "dae"


#: The de-noising auto-encoder's training augmentations: pixel noise, light changes,
#: occlusion, background clutter and crop misalignment (the filter crops about particles).
DAE_AUGMENTER = CropAugmenter(noise_std=0.05, gain_range=(0.6, 1.4), bias_range=(-0.15, 0.15),
                              occlusion_prob=0.5, occlusion_max_fraction=0.4, clutter_prob=0.5,
                              shift_fraction=0.05, scale_range=(0.9, 1.1))
#: Options of :class:`~probrob.tracking.DenoisingAutoencoder` for the 10 degree grid
#: (about a minute of training per object on 2 cores), and a small one for CI (seconds).
DAE_OPTIONS = {"hidden_layer_sizes": (256, 64, 256), "activation": "tanh", "center": True,
               "max_iter": 40, "n_augmented": 2, "tol": 0.0, "augmenter": DAE_AUGMENTER}
DAE_FAST_OPTIONS = {"hidden_layer_sizes": (128, 32, 128), "activation": "tanh", "center": True,
                    "max_iter": 12, "n_augmented": 2, "tol": 0.0, "augmenter": DAE_AUGMENTER}
#: Clean crops (besides the views) the auto-encoder trains on, per setting.
DAE_TRAIN = {"full": 2000, "fast": 600}


def make_encoder(kind: Any = EncoderKind.PCA, options: dict | None = None, *,
                 n_components: int = 64) -> PCAEncoder | DenoisingAutoencoder:
    """An unfitted encoder of ``kind`` (``"pca"`` / ``"dae"``); ``options`` go to its
    constructor (DAE default: :data:`DAE_OPTIONS`)."""
    try:
        kind = EncoderKind(kind)
    except ValueError:
        raise ValueError(f"encoder: expected one of {[k.value for k in EncoderKind]}, got "
                         f"{kind!r}") from None
    if options is not None and not isinstance(options, dict):
        raise ValueError(f"encoder_options: expected a dict or None, got {options!r}")
    try:
        if kind is EncoderKind.PCA:
            return PCAEncoder(**({"n_components": n_components} | dict(options or {})))
        return DenoisingAutoencoder(**(DAE_OPTIONS | dict(options or {})))
    except TypeError as err:
        raise ValueError(f"encoder_options: {err}") from None


def _pca_loader(n_components: int, views: np.ndarray):
    """:meth:`PCAEncoder.load` that refuses (ValueError: refit) a file of other settings."""
    def load(path: Path) -> PCAEncoder:
        enc = PCAEncoder.load(path)
        if enc.n_components != int(n_components) or enc.crop_shape != views.shape[1:]:
            raise ValueError(f"path: {path} holds a PCA of {enc.n_components} components on "
                             f"crops {enc.crop_shape}, expected {n_components} on "
                             f"{views.shape[1:]}")
        return enc
    return load


def object_codebook(spec: Any, name: str, grid: RotationGrid = COARSE_GRID, *,
                    crop_size_m: float = 0.3, distance_m: float = 0.6, crop_pixels: int = 32,
                    n_components: int = 64, n_train: int | None = None, seed: int = 0,
                    cache_dir: str | Path | None = None, encoder: Any = EncoderKind.PCA,
                    encoder_options: dict | None = None
                    ) -> tuple[Codebook, PCAEncoder | DenoisingAutoencoder, dict]:
    """Codebook and fitted encoder of world body ``name`` on ``grid`` (cached).

    Cache files under ``cache_dir`` (default ``default_cache_dir() / "tracking"``), all
    ``.npz`` without pickles:

    * ``renders__<object>__<grid>__<model>.npz`` -- the view crops (``model``: a sha1 of
      the URDF and mesh files, scale, crop and light settings);
    * ``encoder__<object>__<grid>__<model>__<settings>__s<seed>n<n_train>.npz`` -- the
      trained auto-encoder's weights (DAE);
    * ``pca_encoder__<object>__<grid>__<model>__<settings>__s<seed>n<n_train>.npz`` -- the
      fitted PCA's arrays (``settings``: components and a hash of :data:`PCA_AUGMENTER`);
      a cache without it (older probrob) fits and saves it, and the loaded encoder gives
      the fitted one's embeddings bit for bit;
    * ``<object>__<grid>__<encoder fingerprint>.npz`` -- the codebook
      (:func:`~probrob.tracking.codebook_path`), so PCA and DAE codebooks coexist.

    Parameters
    ----------
    encoder : EncoderKind or str
        ``"pca"`` (default) or ``"dae"``.
    encoder_options : dict, optional
        Constructor arguments of the encoder (DAE: merged over :data:`DAE_OPTIONS`).
    n_train : int, optional
        Extra training crops (random views at random in-plane bins); default 3000 for PCA
        (augmented here), ``DAE_TRAIN["full"]`` for the DAE (clean; it augments them).

    Returns
    -------
    codebook : Codebook
    encoder : PCAEncoder or DenoisingAutoencoder
    info : dict
        ``render_s``, ``encoder_s``, ``codebook_s`` (0 when cached), ``cached`` flags,
        ``encoder`` (kind), ``codebook_bytes``.
    """
    if not isinstance(grid, RotationGrid):
        raise ValueError(f"grid: expected a RotationGrid, got {type(grid).__name__}")
    enc = make_encoder(encoder, encoder_options, n_components=n_components)
    kind = EncoderKind.PCA if isinstance(enc, PCAEncoder) else EncoderKind.DAE
    if n_train is None:
        n_train = 3000 if kind is EncoderKind.PCA else DAE_TRAIN["full"]
    folder = cache_folder(cache_dir, "tracking")
    key = model_fingerprint(spec, name, "centred", crop_size_m, distance_m, crop_pixels,
                            tuple(spec.light.__dict__.values()))
    info: dict[str, Any] = {"object": name, "grid": grid.key, "encoder": kind.value}
    t0 = time.perf_counter()
    built = []

    def render() -> np.ndarray:
        built.append("renders")
        return render_view_crops(spec, name, grid, distance_m=distance_m,
                                 crop_size_m=crop_size_m, crop_pixels=crop_pixels)

    def load_views(path: Path) -> np.ndarray:
        with np.load(path, allow_pickle=False) as d:
            return np.array(d["crops"], dtype=np.float32)

    def save_views(v: np.ndarray, path: Path) -> None:
        with open(path, "wb") as fh:
            np.savez(fh, crops=v)

    views = cached(folder / f"renders__{name}__{grid.key}__{key}.npz", load_views, render,
                    save_views)
    info["render_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    if kind is EncoderKind.PCA:
        def train() -> PCAEncoder:
            built.append("encoder")
            return enc.fit(_training_crops(views, grid, int(n_train), seed), rng=seed)

        aug = digest(PCA_AUGMENTER)[:8]
        prefix, settings = "pca_encoder", f"{enc.cache_key}-aug{aug}"
        load = _pca_loader(enc.n_components, views)
    else:
        def train() -> DenoisingAutoencoder:
            built.append("encoder")
            g = np.random.default_rng(seed)
            clean = np.concatenate([views, _rotated_views(views, grid, int(n_train), g)])
            return enc.fit(clean, rng=g)

        prefix, settings, load = "encoder", enc.cache_key, DenoisingAutoencoder.load
    enc = cached(folder / f"{prefix}__{name}__{grid.key}__{key}__{settings}"
                           f"__s{seed}n{int(n_train)}.npz", load, train, lambda e, f: e.save(f))
    info["encoder_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()

    def build() -> Codebook:
        built.append("codebook")
        return build_codebook(views, grid, enc, name)

    path = codebook_path(folder, name, grid, enc.fingerprint)
    codebook = cached(path, lambda f: Codebook.load(f, object_name=name, grid=grid,
                                                     encoder_fingerprint=enc.fingerprint),
                       build, lambda cb, f: cb.save(f))
    info["codebook_s"] = time.perf_counter() - t0
    info["codebook_bytes"] = codebook.nbytes
    info["cached"] = {"renders": "renders" not in built, "codebook": "codebook" not in built,
                      "encoder": "encoder" not in built}
    return codebook, enc, info
