"""The space model of Gechter et al. (Section 2): an eigenspace of the database images.

Every image is grey-level, of one size, and normalised before anything else::

    x = (g - mean(g)) / || g - mean(g) ||          (zero mean, unit norm per image)

The paper asks for "homogenous images in term of size and gray level range"; the
zero-mean unit-norm normalisation is the usual way to get it for appearance-based
localization (Murase and Nayar; Pourraz and Crowley, the paper's [1]) and makes the
eigenspace distance insensitive to a global change of brightness and contrast.

PCA of the normalised database gives the mean image ``m`` (``n_pixels``), the eigenvectors
``V`` (``n_components x n_pixels``) and one weight vector per database image::

    w = (x - m) @ V.T                               (projection into the eigenspace)

Recognition projects the unknown image and compares weight vectors; the distance to a state
is the smallest Euclidean distance to that state's database vectors::

    d(s) = min_{j : state(j) = s} || w - w_j ||
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from os import PathLike

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.decomposition import PCA

from probrob.localization.jit import eigenspace_distances as _distances_to_database

_FORMAT = "probrob.localization.EigenspaceModel/1"
_IMAGE_DTYPES = (np.uint8, np.uint16, np.float32, np.float64)


def grey_from_rgb(image: ArrayLike) -> NDArray[np.float32]:
    """ITU-R BT.601 luma ``0.299 R + 0.587 G + 0.114 B`` of an (H, W, 3|4) image, float32."""
    im = np.asarray(image)
    if im.ndim != 3 or im.shape[2] not in (3, 4):
        raise ValueError(f"image: expected an RGB(A) array of shape (H, W, 3|4), got {im.shape}")
    return (im[..., :3].astype(np.float32) @ np.array([0.299, 0.587, 0.114], np.float32))


def make_fingerprint(world_bytes: bytes, intrinsics: ArrayLike) -> str:
    """SHA-256 (hex) of a world file's bytes and a camera's intrinsics (as float64)."""
    if not isinstance(world_bytes, (bytes, bytearray)):
        raise ValueError(f"world_bytes: expected bytes, got {type(world_bytes).__name__}")
    k = np.ascontiguousarray(np.asarray(intrinsics, dtype=np.float64))
    h = hashlib.sha256()
    h.update(bytes(world_bytes))
    h.update(str(k.shape).encode())
    h.update(k.tobytes())
    return h.hexdigest()


def check_images(images: ArrayLike, image_shape: tuple[int, int], name: str = "image"
                 ) -> NDArray[np.float32]:
    """Validate a grey image or a stack of them; return shape (n, n_pixels) float32.

    Raises
    ------
    ValueError
        Wrong shape (e.g. an RGB image), a dtype other than uint8/uint16/float32/float64,
        NaN or infinite pixels, or a constant image (it has no normalised form).
    """
    im = np.asarray(images)
    if im.dtype not in _IMAGE_DTYPES:
        raise ValueError(f"{name}: expected a grey image of dtype uint8, uint16, float32 or "
                         f"float64, got {im.dtype}")
    if im.shape == tuple(image_shape):
        im = im[None]
    if im.ndim != 3 or im.shape[1:] != tuple(image_shape):
        raise ValueError(f"{name}: expected a grey image of shape {tuple(image_shape)} (or a "
                         f"stack (n, {image_shape[0]}, {image_shape[1]})), got {im.shape}")
    x = im.reshape(im.shape[0], -1).astype(np.float32)
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name}: expected finite pixel values, got NaN or inf")
    return x


def normalize_images(x: NDArray[np.float32], name: str = "image") -> NDArray[np.float32]:
    """Zero mean, unit norm per row: ``(g - mean(g)) / ||g - mean(g)||``, shape (n, n_pixels)."""
    x = x - x.mean(axis=1, keepdims=True)
    norm = np.sqrt(np.einsum("ij,ij->i", x, x))
    if np.any(norm <= 1e-6 * np.sqrt(x.shape[1])):
        raise ValueError(f"{name}: expected an image with some contrast, got a constant image")
    return x / norm[:, None]


@dataclass(frozen=True, eq=False)
class SpaceModelInfo:
    """What a space model was built for (checked before it is used).

    Attributes
    ----------
    world_name, camera_name : str
    fingerprint : str
        :func:`make_fingerprint` of the world file and camera intrinsics ("" if unknown).
    """

    world_name: str = ""
    camera_name: str = ""
    fingerprint: str = ""


@dataclass(frozen=True, eq=False)
class EigenspaceModel:
    """Mean image, eigenvectors and database weight vectors (the paper's "space model").

    Build it with :meth:`fit` (batch PCA) or with
    :class:`~probrob.localization.incremental.IncrementalEigenspaceBuilder`.

    Attributes
    ----------
    image_shape : tuple of int
        ``(height, width)`` of the grey images.
    mean_image : ndarray of float32 of shape (n_pixels,)
        ``m``, mean of the normalised database images.
    components : ndarray of float32 of shape (n_components, n_pixels)
        ``V``, orthonormal eigenvectors (rows), by decreasing eigenvalue.
    weights : ndarray of float32 of shape (n_images, n_components)
        ``w_j``, database weight vectors, sorted by state.
    image_states : ndarray of int of shape (n_images,)
        State of each database vector (sorted).
    n_states : int
        Number of states; a state without a database image has distance ``inf``.
    info : SpaceModelInfo
    """

    image_shape: tuple[int, int]
    mean_image: NDArray[np.float32]
    components: NDArray[np.float32]
    weights: NDArray[np.float32]
    image_states: NDArray[np.int64]
    n_states: int
    info: SpaceModelInfo = field(default_factory=SpaceModelInfo)

    def __post_init__(self) -> None:
        shape = tuple(int(v) for v in self.image_shape)
        n_pix = int(np.prod(shape))
        m = np.ascontiguousarray(self.mean_image, dtype=np.float32).reshape(-1)
        V = np.ascontiguousarray(self.components, dtype=np.float32)
        W = np.asarray(self.weights, dtype=np.float32)
        st = np.asarray(self.image_states, dtype=np.int64).reshape(-1)
        if len(shape) != 2 or m.shape != (n_pix,) or V.ndim != 2 or V.shape[1] != n_pix:
            raise ValueError(f"mean_image/components: expected ({n_pix},) and (k, {n_pix}) for "
                             f"images of shape {shape}, got {m.shape}, {V.shape}")
        if W.shape != (st.size, V.shape[0]):
            raise ValueError(f"weights: expected shape ({st.size}, {V.shape[0]}), got {W.shape}")
        if st.size == 0 or st.min() < 0 or st.max() >= self.n_states:
            raise ValueError(f"image_states: expected state indices in [0, {self.n_states})")
        order = np.argsort(st, kind="stable")
        st, W = st[order], np.ascontiguousarray(W[order])
        starts = np.flatnonzero(np.r_[True, st[1:] != st[:-1]])
        for name, value in (("image_shape", shape), ("mean_image", m), ("components", V),
                            ("weights", W), ("image_states", st), ("_starts", starts),
                            ("_seen", st[starts]), ("n_states", int(self.n_states)),
                            # m @ V.T, so that projecting is one matmul: w = x V^T - m V^T
                            ("_mean_weights", (m @ V.T).astype(np.float32)),
                            ("_components_t", np.ascontiguousarray(V.T)),
                            ("_one_per_state", bool(st.size == self.n_states
                                                    and starts.size == self.n_states))):
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
            object.__setattr__(self, name, value)

    def __repr__(self) -> str:
        return (f"EigenspaceModel(image_shape={self.image_shape}, n_components="
                f"{self.n_components}, n_images={self.image_states.size}, n_states="
                f"{self.n_states}, world={self.info.world_name!r}, camera={self.info.camera_name!r})")

    # -- building ---------------------------------------------------------------------
    @classmethod
    def fit(cls, images: ArrayLike, image_states: ArrayLike, n_states: int,
            n_components: int, *, info: SpaceModelInfo | None = None) -> "EigenspaceModel":
        """PCA (scikit-learn) of a database of grey images.

        Parameters
        ----------
        images : array_like of shape (n_images, height, width)
            One or several images per state (uint8/uint16/float32/float64).
        image_states : array_like of int of shape (n_images,)
        n_states : int
        n_components : int
            Eigenvectors kept (``<= min(n_images, n_pixels)``).
        info : SpaceModelInfo, optional

        Notes
        -----
        The exact (``svd_solver="full"``) PCA is used: deterministic, no random draws.
        """
        im = np.asarray(images)
        if im.ndim != 3:
            raise ValueError(f"images: expected shape (n_images, height, width), got {im.shape}")
        x = normalize_images(check_images(im, im.shape[1:], "images"), "images")
        st = np.asarray(image_states).reshape(-1)
        if st.shape != (x.shape[0],) or not np.issubdtype(st.dtype, np.integer):
            raise ValueError(f"image_states: expected {x.shape[0]} integer state indices, "
                             f"got shape {st.shape} dtype {st.dtype}")
        if not 1 <= n_components <= min(x.shape):
            raise ValueError(f"n_components: expected 1..{min(x.shape)}, got {n_components}")
        pca = PCA(n_components=n_components, svd_solver="full").fit(x)
        V = pca.components_.astype(np.float32)
        m = pca.mean_.astype(np.float32)
        return cls(im.shape[1:], m, V, (x - m) @ V.T, st, n_states, info or SpaceModelInfo())

    # -- recognition ------------------------------------------------------------------
    @property
    def n_components(self) -> int:
        return self.components.shape[0]

    def project(self, image: ArrayLike, name: str = "image") -> NDArray[np.float32]:
        """Weight vector(s) ``w = (x - m) V^T`` of normalised image(s).

        Parameters
        ----------
        image : array_like of shape (height, width) or (n, height, width)

        Returns
        -------
        ndarray of float32 of shape (n_components,) or (n, n_components)
        """
        single = np.shape(image) == self.image_shape
        x = normalize_images(check_images(image, self.image_shape, name), name)
        w = x @ self._components_t - self._mean_weights
        return w[0] if single else w

    def reconstruct(self, weights: ArrayLike) -> NDArray[np.float32]:
        """Normalised image(s) ``m + w V`` from weight vector(s), shape (..., height, width)."""
        w = np.asarray(weights, dtype=np.float32)
        if w.shape[-1] != self.n_components:
            raise ValueError(f"weights: expected last axis {self.n_components}, got {w.shape}")
        return (self.mean_image + w @ self.components).reshape(*w.shape[:-1], *self.image_shape)

    def distances_from_weights(self, w: ArrayLike) -> NDArray[np.float64]:
        """``d(s) = min_j ||w - w_j||`` over each state's vectors, shape (n_states,).

        States without a database image get ``inf``.
        """
        w = np.asarray(w, dtype=np.float32).reshape(-1)
        if w.shape != (self.n_components,) or not np.all(np.isfinite(w)):
            raise ValueError(f"w: expected {self.n_components} finite weights, got {w.shape}")
        # ||w - w_j||, one compiled pass (the numpy form: sqrt(einsum((W - w)^2)), same bits)
        d_img = _distances_to_database(self.weights, np.ascontiguousarray(w),
                                     np.empty(self.weights.shape[0], dtype=np.float32))
        if self._one_per_state:
            return d_img.astype(np.float64)
        out = np.full(self.n_states, np.inf)
        out[self._seen] = np.minimum.reduceat(d_img, self._starts)
        return out

    def distances(self, image: ArrayLike, name: str = "image") -> NDArray[np.float64]:
        """Eigenspace distance from one ``image`` (shape ``image_shape``) to every state,
        shape (n_states,). A stack of images is refused before any is projected."""
        shape = np.shape(image)
        if shape not in (self.image_shape, (1, *self.image_shape)):
            raise ValueError(f"{name}: expected one grey image of shape {self.image_shape}, "
                             f"got shape {shape}")
        return self.distances_from_weights(self.project(image, name))

    def leave_one_out_distances(self) -> NDArray[np.float64]:
        """Distances from each database vector to every state, that vector left out.

        Returns
        -------
        ndarray of shape (n_images, n_states)
            Row ``j`` is ``d(s)`` for database image ``j`` with ``w_j`` removed from the
            database; a state whose only image is ``j`` gets ``inf`` there.
        """
        W = self.weights.astype(np.float64)
        sq = np.sum(W * W, axis=1)
        D = np.sqrt(np.maximum(sq[:, None] + sq[None, :] - 2 * W @ W.T, 0.0))
        np.fill_diagonal(D, np.inf)
        out = np.full((W.shape[0], self.n_states), np.inf)
        out[:, self._seen] = np.minimum.reduceat(D, self._starts, axis=1)
        return out

    # -- files and compatibility ---------------------------------------------------------
    def check_compatible(self, world_name: str, camera_name: str,
                         fingerprint: str | None = None) -> None:
        """Raise ``ValueError`` unless the model was built for this world and camera."""
        for what, mine, theirs in (("world_name", self.info.world_name, world_name),
                                   ("camera_name", self.info.camera_name, camera_name)):
            if mine != theirs:
                raise ValueError(f"{what}: the space model was built for {mine!r}, got {theirs!r}")
        if fingerprint is not None and self.info.fingerprint != fingerprint:
            raise ValueError(f"fingerprint: the space model was built from world/camera "
                             f"{self.info.fingerprint[:12]!r}..., got {fingerprint[:12]!r}...; "
                             "the world file or the camera intrinsics changed, rebuild it")

    def save(self, path: str | PathLike) -> None:
        """Write an ``.npz`` (no pickled objects) with the metadata."""
        np.savez(path, format=np.array(_FORMAT), image_shape=np.array(self.image_shape),
                 mean_image=self.mean_image, components=self.components, weights=self.weights,
                 image_states=self.image_states, n_states=np.array(self.n_states),
                 world_name=np.array(self.info.world_name),
                 camera_name=np.array(self.info.camera_name),
                 fingerprint=np.array(self.info.fingerprint))

    @classmethod
    def load(cls, path: str | PathLike) -> "EigenspaceModel":
        """Read a file written by :meth:`save` (``ValueError`` if it is something else)."""
        with np.load(path, allow_pickle=False) as f:
            if "format" not in f or str(f["format"]) != _FORMAT:
                raise ValueError(f"path: {path} is not a {_FORMAT} file")
            info = SpaceModelInfo(str(f["world_name"]), str(f["camera_name"]),
                                  str(f["fingerprint"]))
            return cls(tuple(int(v) for v in f["image_shape"]), f["mean_image"],
                       f["components"], f["weights"], f["image_states"], int(f["n_states"]),
                       info)


def eigenspace_distances(image: ArrayLike, mean_image: ArrayLike, components: ArrayLike,
                         weights: ArrayLike, image_states: ArrayLike, n_states: int
                         ) -> NDArray[np.float64]:
    """Eigenspace distance of one image to every state, from the model's arrays (Gechter
    et al., section 2): the pure-array form of :meth:`EigenspaceModel.distances`.

    ``d(s) = min_{j: state(j) = s} || (x - m) V^T - w_j ||``, shape (n_states,).

    Parameters
    ----------
    image : array_like of shape (height, width) or (n_pixels,)
        Grey image (not yet normalised).
    mean_image : array_like of shape (n_pixels,)
    components : array_like of shape (n_components, n_pixels)
    weights : array_like of shape (n_images, n_components)
    image_states : array_like of int of shape (n_images,)
    n_states : int

    Returns
    -------
    ndarray of shape (n_states,)
        ``inf`` for a state without a database image.
    """
    V = np.asarray(components)
    im = np.asarray(image)
    if V.ndim != 2:
        raise ValueError(f"components: expected shape (n_components, n_pixels), got {V.shape}")
    if im.ndim not in (1, 2) or im.size != V.shape[1]:
        raise ValueError(f"image: expected {V.shape[1]} pixels as (height, width) or "
                         f"(n_pixels,), got shape {im.shape}")
    W = np.asarray(weights, dtype=np.float64)
    for name, value in (("mean_image", mean_image), ("components", V), ("weights", W)):
        if not np.all(np.isfinite(np.asarray(value, dtype=np.float64))):
            raise ValueError(f"{name}: expected finite values, got NaN or inf")
    st = np.asarray(image_states)
    if st.ndim != 1 or not np.issubdtype(st.dtype, np.integer):
        raise ValueError(f"image_states: expected a 1-D array of int, got {st.dtype} {st.shape}")
    shape = im.shape if im.ndim == 2 else (1, im.size)
    model = EigenspaceModel(shape, mean_image, V, W, st, int(n_states))
    return model.distances(im.reshape(shape))
