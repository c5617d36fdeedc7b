"""Crop encoders: crops of a fixed size -> unit-length embeddings.

PoseRBPF (and Naik et al.) use an augmented (de-noising) auto-encoder trained on renders of
the object with random noise, light changes, occlusion and background clutter, and take the
bottleneck code as the embedding (Sundermeyer et al., "Implicit 3D orientation learning for
6D object detection from RGB images", ECCV 2018). :class:`DenoisingAutoencoder` does this
with scikit-learn's ``MLPRegressor`` (inputs: augmented crops, targets: the clean crops);
:class:`PCAEncoder` is the simpler linear option. Both return float32 embeddings of unit
length, and a ``fingerprint`` that names the fitted weights (a codebook is keyed by it).

Crops are float arrays in [0, 1] of shape (n, h, w) (grey) or (n, h, w, 3) (RGB); the
background is 0.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.decomposition import PCA
from sklearn.neural_network import MLPRegressor

from probrob.core.seeding import RNGLike, as_generator
from probrob.tracking.kernels import normalize_rows
from probrob.tracking.threads import one_blas_thread

__all__ = ["CropAugmenter", "PCAEncoder", "DenoisingAutoencoder", "check_crops"]


def check_crops(crops: ArrayLike, crop_shape: tuple[int, ...] | None = None,
                name: str = "crops") -> NDArray[np.float32]:
    """``crops`` as float32 (n, h, w[, 3]); a single crop gets a leading axis."""
    a = np.asarray(crops, dtype=np.float32)
    if crop_shape is not None and a.shape == tuple(crop_shape):
        a = a[None]
    if a.ndim not in (3, 4) or (a.ndim == 4 and a.shape[3] != 3) or a.shape[0] == 0:
        raise ValueError(f"{name}: expected shape (n, h, w) or (n, h, w, 3), got {a.shape}")
    if crop_shape is not None and a.shape[1:] != tuple(crop_shape):
        raise ValueError(f"{name}: expected crops of shape {tuple(crop_shape)}, got {a.shape[1:]}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected finite values, got NaN or inf")
    return a


@dataclass(frozen=True)
class CropAugmenter:
    """Random augmentations of clean renders (the de-noising auto-encoder's inputs).

    Parameters
    ----------
    noise_std : float
        Additive Gaussian pixel noise.
    gain_range, bias_range : (float, float)
        Light changes: ``x' = gain x + bias`` per crop (per channel for RGB).
    occlusion_prob : float
        Probability that a crop gets one occluding rectangle of random grey value.
    occlusion_max_fraction : float
        Largest side of an occluder as a fraction of the crop side.
    clutter_prob : float
        Probability that the background (pixels equal to 0) is replaced by clutter: a
        random smooth pattern (a few random rectangles).
    shift_fraction : float
        Crop misalignment: a random shift of up to this fraction of the side per axis.
    scale_range : (float, float)
        Crop misalignment: a random zoom about the centre (the AAE's "random translations
        and scalings", so that the code tolerates an imperfect crop).
    """

    noise_std: float = 0.05
    gain_range: tuple[float, float] = (0.6, 1.4)
    bias_range: tuple[float, float] = (-0.15, 0.15)
    occlusion_prob: float = 0.5
    occlusion_max_fraction: float = 0.4
    clutter_prob: float = 0.5
    shift_fraction: float = 0.0
    scale_range: tuple[float, float] = (1.0, 1.0)

    def __call__(self, crops: ArrayLike, rng: RNGLike) -> NDArray[np.float32]:
        """Augmented copies of ``crops`` (n, h, w[, 3]), clipped to [0, 1]; draws from ``rng``."""
        g = as_generator(rng)
        x = check_crops(crops).copy()
        n, h, w = x.shape[:3]
        if self.shift_fraction > 0 or tuple(self.scale_range) != (1.0, 1.0):
            for k in range(n):                               # x' = s (x - c) + c + d
                zoom = g.uniform(*self.scale_range)
                d = g.uniform(-self.shift_fraction, self.shift_fraction, 2) * (w, h)
                M = np.array([[zoom, 0.0, (1 - zoom) * (w - 1) / 2 + d[0]],
                              [0.0, zoom, (1 - zoom) * (h - 1) / 2 + d[1]]])
                x[k] = cv2.warpAffine(x[k], M, (w, h), flags=cv2.INTER_LINEAR,
                                      borderMode=cv2.BORDER_CONSTANT, borderValue=0.0
                                      ).reshape(x.shape[1:])
        shape = (n, 1, 1) if x.ndim == 3 else (n, 1, 1, 3)
        background = (x == 0) if x.ndim == 3 else np.all(x == 0, axis=3)
        # background clutter: random rectangles of random grey level behind the object
        for k in np.flatnonzero(g.random(n) < self.clutter_prob):
            clutter = np.full((h, w), g.uniform(0, 0.6), dtype=np.float32)
            for _ in range(int(g.integers(2, 6))):
                y0, x0 = g.integers(0, h), g.integers(0, w)
                y1, x1 = y0 + g.integers(2, h // 2 + 2), x0 + g.integers(2, w // 2 + 2)
                clutter[y0:y1, x0:x1] = g.uniform(0, 1)
            if x.ndim == 3:
                x[k][background[k]] = clutter[background[k]]
            else:
                x[k][background[k]] = clutter[background[k]][:, None] * g.uniform(0.7, 1.0, 3)
        # light: gain and bias per crop
        gain = g.uniform(*self.gain_range, size=shape).astype(np.float32)
        bias = g.uniform(*self.bias_range, size=shape).astype(np.float32)
        x = gain * x + bias                                              # x' = gain x + bias
        # occlusion: one rectangle
        side = max(1, int(self.occlusion_max_fraction * min(h, w)))
        for k in np.flatnonzero(g.random(n) < self.occlusion_prob):
            oh, ow = g.integers(1, side + 1, size=2)
            y0, x0 = g.integers(0, h - oh + 1), g.integers(0, w - ow + 1)
            x[k, y0:y0 + oh, x0:x0 + ow] = g.uniform(0, 1)
        x = x + g.normal(0.0, self.noise_std, size=x.shape).astype(np.float32)
        return np.clip(x, 0.0, 1.0).astype(np.float32)


def _fingerprint(kind: str, *arrays: NDArray) -> str:
    h = hashlib.sha1(kind.encode())
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=np.float32).tobytes())
    return f"{kind}-{h.hexdigest()[:16]}"


class PCAEncoder:
    """Linear encoder: the first ``n_components`` principal components of the crops.

        f(Z) = W' (vec Z - mean) / ||W' (vec Z - mean)||

    Parameters
    ----------
    n_components : int
        Embedding size d.

    Attributes (after :meth:`fit` or :meth:`load`)
    ---------------------------------------------
    pca_ : sklearn.decomposition.PCA
        Fitted, or rebuilt from the saved arrays by :meth:`load` (``transform`` works).
    crop_shape_ : tuple
    fingerprint_ : str
        ``"pca<d>-<sha1 of W and mean as float32>"``.
    """

    def __init__(self, n_components: int = 64):
        self.n_components = n_components

    @property
    def cache_key(self) -> str:
        """The settings as a file-name part (the fitted encoder's cache key; the
        ``fingerprint`` names the fitted weights themselves; ``blas1``: fitted on one BLAS
        thread)."""
        d = self.n_components
        if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or d < 1:
            raise ValueError(f"n_components: expected an int >= 1, got {d!r}")
        return f"pca{int(d)}-blas1"

    def fit(self, crops: ArrayLike, rng: RNGLike = 0) -> "PCAEncoder":
        """Fit on (clean or augmented) crops, (n, h, w[, 3]); ``rng`` seeds the solver."""
        x = check_crops(crops)
        d = int(self.n_components)
        if d < 1 or d > min(x.shape[0], int(np.prod(x.shape[1:]))):
            raise ValueError(f"n_components: expected 1..min(n_crops, n_pixels), got {d}")
        seed = int(as_generator(rng).integers(2**31 - 1))
        pca = PCA(n_components=d, svd_solver="randomized" if d < 0.8 * min(x.shape[0],
                  np.prod(x.shape[1:])) else "full", random_state=seed)
        with one_blas_thread():             # same sums, so same fit, whatever the thread count
            pca.fit(x.reshape(x.shape[0], -1))
        self._set_pca(pca, tuple(x.shape[1:]))
        return self

    def _set_pca(self, pca: PCA, crop_shape: tuple[int, ...]) -> None:
        # one memory layout whether fitted or loaded: BLAS sums in a layout-dependent order,
        # and a loaded encoder must give the fitted one's embeddings bit for bit
        pca.components_ = np.ascontiguousarray(pca.components_)
        self.pca_ = pca
        self.crop_shape_ = tuple(int(s) for s in crop_shape)
        self._W = np.ascontiguousarray(pca.components_.T, dtype=np.float32)  # (pixels, d)
        self._mean = pca.mean_.astype(np.float32)
        self.fingerprint_ = _fingerprint(f"pca{pca.n_components_}", self._W, self._mean)

    @property
    def embedding_dim(self) -> int:
        return int(self.n_components)

    @property
    def fingerprint(self) -> str:
        return self._fitted().fingerprint_

    @property
    def crop_shape(self) -> tuple[int, ...]:
        return self._fitted().crop_shape_

    def _fitted(self) -> "PCAEncoder":
        if not hasattr(self, "pca_"):
            raise ValueError("encoder: not fitted; call fit(crops) first")
        return self

    def encode(self, crops: ArrayLike) -> NDArray[np.float32]:
        """Unit-length embeddings of shape (n, d), float32."""
        x = check_crops(crops, self._fitted().crop_shape_)
        z = (x.reshape(x.shape[0], -1) - self._mean) @ self._W          # W'(z - mean)
        return _unit(z)


    # -- fitted state on disk ------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> Path:
        """Write the fitted PCA (every float64 array of ``pca_``) to ``path`` (``.npz``, no
        pickles); :meth:`load` gives bit-identical embeddings."""
        self._fitted()
        p, pca = Path(path), self.pca_
        p.parent.mkdir(parents=True, exist_ok=True)
        arrays = {a: np.asarray(getattr(pca, a)) for a in _PCA_ARRAYS}
        with open(p, "wb") as fh:
            np.savez(fh, format=np.array(_PCA_FORMAT), n_components=np.array(pca.n_components_),
                     svd_solver=np.array(str(pca.svd_solver)),
                     random_state=np.array(-1 if pca.random_state is None
                                           else int(pca.random_state)),
                     crop_shape=np.array(self.crop_shape_),
                     fingerprint=np.array(self.fingerprint_), **arrays)
        return p

    @classmethod
    def load(cls, path: str | os.PathLike) -> "PCAEncoder":
        """Read an encoder written by :meth:`save`; raises ValueError if ``path`` is not a
        probrob PCA encoder file or its arrays do not match its stored fingerprint."""
        with np.load(Path(path), allow_pickle=False) as d:
            if "format" not in d.files or str(d["format"]) != _PCA_FORMAT:
                raise ValueError(f"path: {path} is not a probrob PCA encoder file")
            n = int(d["n_components"])
            seed = int(d["random_state"])
            pca = PCA(n_components=n, svd_solver=str(d["svd_solver"]),
                      random_state=None if seed < 0 else seed)
            for a in _PCA_ARRAYS:                   # the attributes fit() sets, as fitted
                v = np.array(d[a])
                setattr(pca, a, v if v.ndim else v.item())
            pca.n_components_ = n
            crop_shape = tuple(int(s) for s in d["crop_shape"])
            stored = str(d["fingerprint"])
        if pca.components_.shape != (n, int(np.prod(crop_shape))):
            raise ValueError(f"path: {path} holds components of shape "
                             f"{pca.components_.shape}, expected ({n}, {np.prod(crop_shape)})")
        enc = cls(n)
        enc._set_pca(pca, crop_shape)
        if enc.fingerprint_ != stored:
            raise ValueError(f"path: the arrays in {path} do not match its fingerprint "
                             f"{stored!r} (got {enc.fingerprint_!r})")
        return enc


_PCA_FORMAT = "probrob-tracking-pca-1"
#: What PCA.fit leaves on the estimator (besides n_components_), saved as fitted.
_PCA_ARRAYS = ("components_", "mean_", "explained_variance_", "explained_variance_ratio_",
               "singular_values_", "noise_variance_", "n_samples_", "n_features_in_")


def _unit(z: NDArray[np.float32]) -> NDArray[np.float32]:
    norm = np.linalg.norm(z, axis=1, keepdims=True)
    z = np.where(norm > 0, z, np.float32(1.0))                           # no zero rows
    return normalize_rows(z, "embeddings")


_DAE_FORMAT = "probrob-tracking-dae-1"


class DenoisingAutoencoder:
    """De-noising auto-encoder: an ``MLPRegressor`` from augmented crops to clean crops, the
    bottleneck (smallest hidden layer) as the embedding.

    Forward pass to the bottleneck b with the fitted weights ``coefs_`` / ``intercepts_``::

        a_0 = vec(Z);  a_k = act(a_{k-1} W_k + b_k),  k = 1..b;
        f(Z) = (a_b - mu) / ||a_b - mu||      (mu: mean code of the training crops if
                                               ``center``, else 0)

    and on to the output (the de-noised crop) with the identity as the last activation.
    Training (Sundermeyer et al. 2018, "augmented auto-encoder"): inputs are
    ``augmenter(Z)`` (noise, light, occlusion, clutter, misalignment), targets the clean
    ``Z``, so the code has to ignore what the augmentations change.

    Parameters
    ----------
    hidden_layer_sizes : tuple of int
        e.g. ``(256, 64, 256)``; the smallest layer is the bottleneck.
    augmenter : CropAugmenter
        Draws the augmented inputs.
    n_augmented : int
        Augmented copies of each clean crop in the training set.
    max_iter : int
        Adam epochs.
    activation : str
        ``"relu"`` or ``"tanh"`` (scikit-learn's names).
    alpha : float
        L2 penalty.
    center : bool
        Subtract the mean bottleneck code of the training crops before normalising (the
        cosine similarities then spread over [-1, 1] as PCA's do, instead of crowding near
        1 for non-negative ReLU codes).
    learning_rate_init : float
        Adam's step size.
    tol : float
        Training stops early when the loss improves by less than this for 10 epochs
        (scikit-learn's ``tol``; 0 trains all ``max_iter`` epochs while the loss falls).

    Attributes (after :meth:`fit` or :meth:`load`)
    ---------------------------------------------
    coefs_, intercepts_ : list of float32 arrays (every layer, as ``MLPRegressor``'s)
    bottleneck_ : int
        Index of the bottleneck layer in ``coefs_``.
    code_mean_ : ndarray of shape (d,)
    crop_shape_ : tuple
    fingerprint_ : str
        ``"dae<d>-<sha1 of the encoding weights and mu>"``.
    mlp_ : MLPRegressor
        Only after :meth:`fit` (a loaded encoder has none; :meth:`reconstruct` needs none).
    """

    def __init__(self, hidden_layer_sizes: tuple[int, ...] = (256, 64, 256),
                 augmenter: CropAugmenter = CropAugmenter(), n_augmented: int = 4,
                 max_iter: int = 60, activation: str = "relu", alpha: float = 1e-4, *,
                 center: bool = False, learning_rate_init: float = 1e-3, tol: float = 1e-4):
        self.hidden_layer_sizes = hidden_layer_sizes
        self.augmenter = augmenter
        self.n_augmented = n_augmented
        self.max_iter = max_iter
        self.activation = activation
        self.alpha = alpha
        self.center = center
        self.learning_rate_init = learning_rate_init
        self.tol = tol

    def _sizes(self) -> tuple[int, ...]:
        if self.activation not in ("relu", "tanh"):
            raise ValueError(f"activation: expected 'relu' or 'tanh', got {self.activation!r}")
        try:
            sizes = tuple(int(s) for s in self.hidden_layer_sizes)
        except (TypeError, ValueError):
            sizes = ()
        if not sizes or min(sizes) < 1:
            raise ValueError(f"hidden_layer_sizes: expected positive layer sizes, got "
                             f"{self.hidden_layer_sizes!r}")
        return sizes

    @property
    def cache_key(self) -> str:
        """The training settings as a file-name part (the weights' cache key; the
        ``fingerprint`` names the weights themselves)."""
        sizes = self._sizes()
        aug = hashlib.sha1(repr(self.augmenter).encode()).hexdigest()[:8]
        return (f"dae{'x'.join(map(str, sizes))}-{self.activation}-c{int(bool(self.center))}"
                f"-a{float(self.alpha):g}-lr{float(self.learning_rate_init):g}"
                f"-tol{float(self.tol):g}"
                f"-n{int(self.n_augmented)}-it{int(self.max_iter)}-aug{aug}")

    def fit(self, crops: ArrayLike, rng: RNGLike = 0) -> "DenoisingAutoencoder":
        """Train on clean crops (n, h, w[, 3]): inputs augmented by ``augmenter`` from ``rng``."""
        import warnings

        from sklearn.exceptions import ConvergenceWarning

        sizes = self._sizes()
        g = as_generator(rng)
        clean = check_crops(crops)
        reps = max(1, int(self.n_augmented))
        targets = np.concatenate([clean] * reps).reshape(reps * clean.shape[0], -1)
        inputs = np.concatenate([self.augmenter(clean, g) for _ in range(reps)])
        inputs = inputs.reshape(targets.shape)
        mlp = MLPRegressor(hidden_layer_sizes=sizes, activation=self.activation,
                           alpha=self.alpha, max_iter=int(self.max_iter),
                           learning_rate_init=float(self.learning_rate_init),
                           tol=float(self.tol), batch_size=min(256, targets.shape[0]),
                           random_state=int(g.integers(2**31 - 1)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            mlp.fit(inputs, targets)
        self.mlp_ = mlp
        self._set_weights(mlp.coefs_, mlp.intercepts_, tuple(clean.shape[1:]), None)
        if self.center:                                   # mu = mean code of the clean crops
            self._set_weights(self.coefs_, self.intercepts_, self.crop_shape_,
                              self._codes(clean.reshape(clean.shape[0], -1)).mean(axis=0))
        return self

    def _set_weights(self, coefs, intercepts, crop_shape, code_mean) -> None:
        self.coefs_ = [np.ascontiguousarray(W, dtype=np.float32) for W in coefs]
        self.intercepts_ = [np.ascontiguousarray(b, dtype=np.float32) for b in intercepts]
        self.crop_shape_ = tuple(int(s) for s in crop_shape)
        self.bottleneck_ = int(np.argmin([W.shape[1] for W in self.coefs_[:-1]]))
        d = self.coefs_[self.bottleneck_].shape[1]
        self.code_mean_ = (np.zeros(d, np.float32) if code_mean is None
                           else np.asarray(code_mean, dtype=np.float32).reshape(d))
        arrays = [a for wb in zip(self.coefs_[:self.bottleneck_ + 1],
                                  self.intercepts_[:self.bottleneck_ + 1]) for a in wb]
        self.fingerprint_ = _fingerprint(f"dae{d}", *arrays, self.code_mean_)

    @property
    def embedding_dim(self) -> int:
        if hasattr(self, "coefs_"):
            return int(self.coefs_[self.bottleneck_].shape[1])
        return int(min(self._sizes()))

    @property
    def fingerprint(self) -> str:
        return self._fitted().fingerprint_

    @property
    def crop_shape(self) -> tuple[int, ...]:
        return self._fitted().crop_shape_

    def _fitted(self) -> "DenoisingAutoencoder":
        if not hasattr(self, "fingerprint_"):
            raise ValueError("encoder: not fitted; call fit(crops) or load(path) first")
        return self

    def _act(self, a: NDArray[np.float32]) -> NDArray[np.float32]:
        return np.maximum(a, 0, out=a) if self.activation == "relu" else np.tanh(a, out=a)

    def _codes(self, a: NDArray[np.float32]) -> NDArray[np.float32]:
        for W, b in zip(self.coefs_[:self.bottleneck_ + 1],
                        self.intercepts_[:self.bottleneck_ + 1]):
            a = self._act(a @ W + b)                                     # a_k = act(a W + b)
        return a

    def encode(self, crops: ArrayLike) -> NDArray[np.float32]:
        """Bottleneck codes of shape (n, d), centred if ``center``, unit length, float32."""
        x = check_crops(crops, self._fitted().crop_shape_)
        return _unit(self._codes(x.reshape(x.shape[0], -1)) - self.code_mean_)

    def reconstruct(self, crops: ArrayLike) -> NDArray[np.float32]:
        """The decoder's output (the de-noised crops), shape as ``crops``."""
        x = check_crops(crops, self._fitted().crop_shape_)
        a = x.reshape(x.shape[0], -1)
        last = len(self.coefs_) - 1
        for k, (W, b) in enumerate(zip(self.coefs_, self.intercepts_)):
            a = a @ W + b
            a = a if k == last else self._act(a)                         # identity output
        return a.reshape(x.shape).astype(np.float32)

    # -- weights on disk -----------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> Path:
        """Write the settings and every layer's weights to ``path`` (``.npz``, no pickles)."""
        self._fitted()
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        arrays = {f"W{k}": W for k, W in enumerate(self.coefs_)}
        arrays.update({f"b{k}": b for k, b in enumerate(self.intercepts_)})
        aug = {f: getattr(self.augmenter, f) for f in self.augmenter.__dataclass_fields__}
        with open(p, "wb") as fh:
            np.savez(fh, format=np.array(_DAE_FORMAT), n_layers=np.array(len(self.coefs_)),
                     hidden_layer_sizes=np.array(self._sizes()),
                     activation=np.array(self.activation), alpha=np.array(float(self.alpha)),
                     n_augmented=np.array(int(self.n_augmented)),
                     max_iter=np.array(int(self.max_iter)), center=np.array(bool(self.center)),
                     learning_rate_init=np.array(float(self.learning_rate_init)),
                     tol=np.array(float(self.tol)),
                     augmenter=np.array(json.dumps(aug)), crop_shape=np.array(self.crop_shape_),
                     code_mean=self.code_mean_, fingerprint=np.array(self.fingerprint_),
                     **arrays)
        return p

    @classmethod
    def load(cls, path: str | os.PathLike) -> "DenoisingAutoencoder":
        """Read weights written by :meth:`save`; raises ValueError if ``path`` is not a
        probrob DAE file or its weights do not match its stored fingerprint."""
        with np.load(Path(path), allow_pickle=False) as d:
            if "format" not in d.files or str(d["format"]) != _DAE_FORMAT:
                raise ValueError(f"path: {path} is not a probrob de-noising auto-encoder file")
            aug = {k: tuple(v) if isinstance(v, list) else v
                   for k, v in json.loads(str(d["augmenter"])).items()}
            enc = cls(tuple(int(s) for s in d["hidden_layer_sizes"]), CropAugmenter(**aug),
                      int(d["n_augmented"]), int(d["max_iter"]), str(d["activation"]),
                      float(d["alpha"]), center=bool(d["center"]),
                      learning_rate_init=float(d["learning_rate_init"]), tol=float(d["tol"]))
            n = int(d["n_layers"])
            enc._set_weights([d[f"W{k}"] for k in range(n)], [d[f"b{k}"] for k in range(n)],
                             tuple(int(s) for s in d["crop_shape"]), d["code_mean"])
            stored = str(d["fingerprint"])
        if enc.fingerprint_ != stored:
            raise ValueError(f"path: the weights in {path} do not match its fingerprint "
                             f"{stored!r} (got {enc.fingerprint_!r})")
        return enc
