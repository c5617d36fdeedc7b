"""The codebook: one embedding per grid rotation, from one render per viewpoint.

PoseRBPF, "Offline codebook generation": the object is rendered from every viewpoint of the
grid at a fixed distance ``T_0``, cropped and scaled to the encoder's crop size; each crop is
rotated in-plane (:func:`~probrob.tracking.rotations.rotate_crop`) for every in-plane bin and
encoded, so the codebook has ``n_rotations`` rows while only ``n_views`` renders are needed.

Codebooks are cached as ``.npz`` (``allow_pickle=False``) keyed by object, grid and encoder
fingerprint, and checked on load.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.tracking.encoder import check_crops
from probrob.tracking.kernels import normalize_rows
from probrob.tracking.rotations import RotationGrid, rotate_crop

__all__ = ["CropEncoder", "Codebook", "inplane_crops", "build_codebook", "codebook_path", "RetrievalScores",
           "augmented_queries", "retrieval_scores"]

_FORMAT = "probrob-tracking-codebook-1"


class CropEncoder(Protocol):
    """What the codebook and the filter need of an encoder."""

    @property
    def fingerprint(self) -> str: ...

    @property
    def crop_shape(self) -> tuple[int, ...]: ...

    def encode(self, crops: ArrayLike) -> NDArray[np.float32]: ...


@dataclass(frozen=True, eq=False)
class Codebook:
    """Unit-length embeddings of every rotation of a grid, for one object and one encoder.

    Parameters
    ----------
    embeddings : array_like of shape (n_rotations, d)
        Row ``k`` is the embedding of grid rotation ``k``; stored float32, unit rows,
        read-only.
    grid : RotationGrid
    object_name : str
    encoder_fingerprint : str
        The encoder's ``fingerprint`` (crop embeddings must come from the same encoder).
    """

    embeddings: NDArray[np.float32]
    grid: RotationGrid
    object_name: str
    encoder_fingerprint: str

    def __post_init__(self) -> None:
        if not isinstance(self.grid, RotationGrid):
            raise ValueError(f"grid: expected a RotationGrid, got {type(self.grid).__name__}")
        e = np.asarray(self.embeddings, dtype=np.float32)
        if not (e.ndim == 2 and np.all(np.abs(np.linalg.norm(e, axis=1) - 1) < 1e-5)):
            e = normalize_rows(e, "embeddings")              # unit rows (kept if already)
        if e.shape[0] != self.grid.n_rotations:
            raise ValueError(f"embeddings: expected {self.grid.n_rotations} rows for "
                             f"{self.grid.key}, got {e.shape[0]}")
        for name in ("object_name", "encoder_fingerprint"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value:
                raise ValueError(f"{name}: expected a non-empty string, got {value!r}")
        e = np.ascontiguousarray(e)
        e.setflags(write=False)
        object.__setattr__(self, "embeddings", e)

    @property
    def n_rotations(self) -> int:
        return self.embeddings.shape[0]

    @property
    def embedding_dim(self) -> int:
        return self.embeddings.shape[1]

    @property
    def nbytes(self) -> int:
        """Memory of the embeddings in bytes (``n_rotations * d * 4``)."""
        return int(self.embeddings.nbytes)

    @property
    def key(self) -> str:
        """``"<object>__<grid>__<encoder>"``, the cache key."""
        return f"{self.object_name}__{self.grid.key}__{self.encoder_fingerprint}"

    def save(self, path: str | os.PathLike) -> Path:
        """Write ``path`` (``.npz``, no pickles); returns the path written."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        with open(p, "wb") as fh:
            np.savez(fh, format=np.array(_FORMAT), embeddings=self.embeddings,
                     step_deg=np.array(self.grid.step_deg),
                     object_name=np.array(self.object_name),
                     encoder_fingerprint=np.array(self.encoder_fingerprint))
        return p

    @classmethod
    def load(cls, path: str | os.PathLike, *, object_name: str, grid: RotationGrid,
             encoder_fingerprint: str | None = None) -> "Codebook":
        """Read a codebook and check that it is the one asked for.

        Raises
        ------
        ValueError
            If the file is not a probrob codebook, or was built for another object, grid or
            (when ``encoder_fingerprint`` is given) encoder.
        """
        with np.load(Path(path), allow_pickle=False) as data:
            if "format" not in data.files or str(data["format"]) != _FORMAT:
                raise ValueError(f"path: {path} is not a probrob tracking codebook")
            stored_object = str(data["object_name"])
            stored_grid = RotationGrid(float(data["step_deg"]))
            stored_encoder = str(data["encoder_fingerprint"])
            if stored_object != object_name:
                raise ValueError(f"object_name: the codebook {path} was built for "
                                 f"{stored_object!r}, not {object_name!r}")
            if stored_grid != grid:
                raise ValueError(f"grid: the codebook {path} was built for {stored_grid.key}, "
                                 f"not {grid.key}")
            if encoder_fingerprint is not None and stored_encoder != encoder_fingerprint:
                raise ValueError(f"encoder_fingerprint: the codebook {path} was built with "
                                 f"encoder {stored_encoder!r}, not {encoder_fingerprint!r}")
            embeddings = np.array(data["embeddings"], dtype=np.float32)
        return cls(embeddings, stored_grid, stored_object, stored_encoder)

    def check_matches(self, *, object_name: str | None = None, grid: RotationGrid | None = None,
                      encoder_fingerprint: str | None = None) -> None:
        """Raise ValueError if this codebook is not for ``object_name`` / ``grid`` / encoder."""
        if object_name is not None and object_name != self.object_name:
            raise ValueError(f"codebook: built for object {self.object_name!r}, "
                             f"not {object_name!r}")
        if grid is not None and grid != self.grid:
            raise ValueError(f"codebook: built for {self.grid.key}, not {grid.key}")
        if encoder_fingerprint is not None and encoder_fingerprint != self.encoder_fingerprint:
            raise ValueError(f"codebook: built with encoder {self.encoder_fingerprint!r}, "
                             f"not {encoder_fingerprint!r}")


def codebook_path(folder: str | os.PathLike, object_name: str, grid: RotationGrid,
                  encoder_fingerprint: str) -> Path:
    """``folder / "<object>__<grid>__<encoder>.npz"``, the cache file of a codebook."""
    return Path(folder) / f"{object_name}__{grid.key}__{encoder_fingerprint}.npz"


def inplane_crops(view_crops: ArrayLike, grid: RotationGrid) -> NDArray:
    """Every crop of ``view_crops`` turned to every in-plane bin of ``grid``.

    Row ``v * n_inplane + i`` is ``rotate_crop(view_crops[v], crop_angle(i))``: the crop of
    rotation index ``v * n_inplane + i`` when ``view_crops`` holds all viewpoints (what
    :func:`build_codebook` encodes, and the usual PCA training set).

    Parameters
    ----------
    view_crops : array_like of shape (n, h, w) or (n, h, w, 3)
    grid : RotationGrid

    Returns
    -------
    ndarray of shape (n * n_inplane, h, w) or (n * n_inplane, h, w, 3)
    """
    angles = grid.crop_angle_deg(np.arange(grid.n_inplane))
    return np.stack([rotate_crop(v, a) for v in view_crops for a in angles])


def build_codebook(view_crops: ArrayLike, grid: RotationGrid, encoder: CropEncoder,
                   object_name: str, *, batch_views: int = 256) -> Codebook:
    """Encode every grid rotation from one crop per viewpoint.

        c_{(e,a,i)} = f(rotate_crop(Z(e, a), crop_angle(i)))

    Parameters
    ----------
    view_crops : array_like of shape (n_views, h, w) or (n_views, h, w, 3)
        The render of viewpoint ``v = e * n_azimuth + a`` at in-plane angle 0, cropped to
        the encoder's crop shape, background 0.
    grid : RotationGrid
    encoder : CropEncoder
        A fitted encoder.
    object_name : str
    batch_views : int
        Viewpoints encoded per batch (memory: ``batch_views * n_inplane`` crops at once).

    Returns
    -------
    Codebook
    """
    crops = check_crops(view_crops, name="view_crops")
    if crops.shape[0] != grid.n_views:
        raise ValueError(f"view_crops: expected one crop per viewpoint ({grid.n_views} for "
                         f"{grid.key}), got {crops.shape[0]}")
    if tuple(crops.shape[1:]) != tuple(encoder.crop_shape):
        raise ValueError(f"view_crops: expected crops of the encoder's shape "
                         f"{tuple(encoder.crop_shape)}, got {crops.shape[1:]}")
    rows = []
    for start in range(0, grid.n_views, int(batch_views)):
        views = crops[start:start + int(batch_views)]
        rows.append(encoder.encode(inplane_crops(views, grid)))           # (views*n_ip, d)
    embeddings = np.concatenate(rows)                    # row (v * n_ip + i) = rotation index
    return Codebook(embeddings, grid, object_name, encoder.fingerprint)


# -- embedding robustness ----------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class RetrievalScores:
    """How well an encoder recognises augmented crops of known codebook rotations.

    Attributes
    ----------
    cosine : ndarray of shape (n,)
        ``f(Z_clean) . f(Z_augmented)``, the embedding's robustness to the augmentation.
    rank : ndarray of int, shape (n,)
        Rank of the true rotation's row among all codebook rows by similarity to the
        augmented crop's code (0: the best row; rows within 1e-6 of the truth's similarity,
        such as the identical crops of a pole view, tie with it).
    top1_error_deg : ndarray of shape (n,)
        Geodesic angle between the best row's rotation and the true one (a symmetric object
        can score a large angle on a correct look-alike).
    step_deg : float
        The grid's bin size.
    """

    cosine: NDArray[np.float64]
    rank: NDArray[np.intp]
    top1_error_deg: NDArray[np.float64]
    step_deg: float

    def summary(self) -> dict[str, float]:
        """Means and medians as plain floats (JSON-able)."""
        return {"cosine_mean": float(self.cosine.mean()),
                "cosine_median": float(np.median(self.cosine)),
                "rank_median": float(np.median(self.rank)),
                "rank_mean": float(self.rank.mean()),
                "top1_rate": float(np.mean(self.rank == 0)),
                "top1_error_median_deg": float(np.median(self.top1_error_deg)),
                "top1_within_2_bins_rate": float(np.mean(self.top1_error_deg
                                                         <= 2 * self.step_deg + 1e-6)),
                "n": int(self.rank.size)}


def augmented_queries(view_crops: ArrayLike, grid: RotationGrid, augmenter: Any, n: int,
                      rng: Any
                      ) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.intp]]:
    """``n`` random grid rotations as (clean crop, augmented crop, rotation index).

    The clean crop of rotation ``k = v * n_inplane + i`` is ``rotate_crop(view_crops[v],
    crop_angle(i))`` (the codebook's own crop); the augmented one is ``augmenter(clean)``.
    """
    from probrob.core.seeding import as_generator

    crops = check_crops(view_crops, name="view_crops")
    if crops.shape[0] != grid.n_views:
        raise ValueError(f"view_crops: expected {grid.n_views} crops for {grid.key}, got "
                         f"{crops.shape[0]}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: expected a positive int, got {n!r}")
    g = as_generator(rng)
    index = g.integers(0, grid.n_rotations, int(n))
    views, inplane = grid.view_index(index), grid.unravel(index)[2]
    clean = np.stack([rotate_crop(crops[v], float(grid.crop_angle_deg(i)))
                      for v, i in zip(views, inplane)])
    return clean, augmenter(clean, g), index.astype(np.intp)


def retrieval_scores(codebook: Codebook, encoder: CropEncoder, clean: ArrayLike,
                     augmented: ArrayLike, true_index: ArrayLike) -> RetrievalScores:
    """Cosine of clean vs augmented codes and the rank of the true row (see
    :class:`RetrievalScores`); ``codebook`` must be built with ``encoder``."""
    codebook.check_matches(encoder_fingerprint=encoder.fingerprint)
    idx = np.asarray(true_index, dtype=np.intp).reshape(-1)
    f_clean, f_aug = encoder.encode(clean), encoder.encode(augmented)
    if not (f_clean.shape[0] == f_aug.shape[0] == idx.size):
        raise ValueError(f"true_index: expected one index per crop ({f_aug.shape[0]}), got "
                         f"{idx.size}")
    if idx.size and (idx.min() < 0 or idx.max() >= codebook.n_rotations):
        raise ValueError(f"true_index: expected indices in [0, {codebook.n_rotations})")
    cosine = np.sum(f_clean * f_aug, axis=1, dtype=np.float64)          # f(Z) . f(Z~)
    sims = f_aug @ codebook.embeddings.T                                  # (n, n_rotations)
    true = sims[np.arange(idx.size), idx]
    rank = np.sum(sims > true[:, None] + 1e-6, axis=1)                   # rows better than truth
    best = np.argmax(sims, axis=1)
    err = (codebook.grid.rotations(best).inv() * codebook.grid.rotations(idx)).magnitude()
    return RetrievalScores(cosine, rank.astype(np.intp), np.degrees(err),
                           codebook.grid.step_deg)
