"""Kernels of the multi-view Rao-Blackwellised pose filter, in the papers' notation.

Naik, Iversen, Kramberger, Wilm, Krueger, "Multi-view object pose distribution tracking for
pre-grasp planning on mobile robots", ICRA 2022 (the slides), which
extends PoseRBPF (Deng, Mousavian, Xiang, Xia, Bretl, Fox, T-RO 37(5), 2021):

    P(T_t, R_t | Z_1:t) = P(T_t | Z_1:t) P(R_t | T_t, Z_1:t)

M translation particles T_m, each with a histogram P_m over the orientation grid
(:class:`~probrob.tracking.rotations.RotationGrid`). Notation: ``c`` codebook embeddings
(n_rotations, d), ``f`` crop embeddings (M, d), ``s`` cosine similarities (M, n_rotations),
``h`` histograms (M, n_rotations), ``w`` particle weights (M,).

Every kernel is a pure function of arrays; the classes in :mod:`~probrob.tracking.rbpf`
own the state. The expectations and the temporal fusion live in
:mod:`~probrob.tracking.expectations`, the in-cache histogram kernels the filter runs by
default (:func:`blur_histogram_into`, :func:`fused_bayes_rows`, :class:`MarginalAccumulator`,
:class:`BlurMethod`) in :mod:`~probrob.tracking.histograms`; both are re-exported here. The
whole-array kernels below are the readable forms the tests hold those against.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from scipy import ndimage

from probrob.core.errors import LikelihoodUnderflowError
from probrob.core.resampling import systematic_resample
from probrob.core.se3 import check_rigid
from probrob.tracking.histograms import (BlurMethod, MarginalAccumulator,  # noqa: F401
                                         blur_histogram_into, blur_work, fused_bayes_rows)
from probrob.tracking.expectations import (FusedOrientation, FusionCase,  # noqa: F401
                                           OrientationExpectation, TranslationExpectation,
                                           orientation_expectation, temporal_fusion,
                                           translation_expectation)

__all__ = [
    "normalize_rows", "cosine_similarity", "log_rotation_likelihood", "rotation_likelihood",
    "fuse_log_likelihoods", "observation_likelihood", "update_histograms", "bayes_rows", "gaussian_kernel",
    "blur_histograms", "BlurMethod", "blur_histogram_into", "blur_work", "fused_bayes_rows",
    "MarginalAccumulator", "resample_by_marginals", "TranslationExpectation",
    "translation_expectation", "OrientationExpectation", "orientation_expectation",
    "FusionCase", "FusedOrientation", "temporal_fusion", "propagate_robot_camera",
    "propagate_external_camera", "sample_mixture",
]


def normalize_rows(x: ArrayLike, name: str = "x") -> NDArray[np.float32]:
    """Rows scaled to unit length, float32 (``x / ||x||``); zero rows raise ValueError."""
    a = np.asarray(x, dtype=np.float32)
    a = a[None, :] if a.ndim == 1 else a
    if a.ndim != 2 or a.shape[1] == 0:
        raise ValueError(f"{name}: expected shape (n, d), got {np.shape(x)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected finite values, got NaN or inf")
    norm = np.linalg.norm(a, axis=1, keepdims=True)
    if np.any(norm == 0):
        raise ValueError(f"{name}: expected non-zero rows (an embedding of length 0)")
    return a / norm


def cosine_similarity(codes: ArrayLike, codebook: ArrayLike, *, codebook_normalized: bool = False,
                      out: NDArray[np.float32] | None = None) -> NDArray[np.float32]:
    """Cosine similarity of crop embeddings with every codebook entry (slides, "Observation
    likelihood"), one float32 matrix product:

        s_mj = f(Z_t(T_m)) . f(Z(R_c^j, T_0)) / (||f(Z_t(T_m))|| ||f(Z(R_c^j, T_0))||)

    Per entry this is the loop ``for m: for j: s[m, j] = f[m] @ c[j] / (|f[m]| |c[j]|)``.

    Parameters
    ----------
    codes : array_like of shape (M, d) or (d,)
        Crop embeddings f(Z_t(T_m)), one per particle.
    codebook : array_like of shape (n_rotations, d)
        Codebook embeddings c_j.
    codebook_normalized : bool
        ``True`` if the codebook rows already have unit length (a
        :class:`~probrob.tracking.codebook.Codebook`'s do): saves a pass over it.
    out : ndarray of float32, shape (M, n_rotations), optional
        Buffer for the result.

    Returns
    -------
    ndarray of float32, shape (M, n_rotations)
    """
    f = normalize_rows(codes, "codes")
    c = (np.asarray(codebook, dtype=np.float32) if codebook_normalized
         else normalize_rows(codebook, "codebook"))
    if c.ndim != 2 or c.shape[1] != f.shape[1]:
        raise ValueError(f"codebook: expected shape (n_rotations, {f.shape[1]}), got {c.shape}")
    return np.matmul(f, c.T, out=out)                       # s = f c' (unit rows)


def log_rotation_likelihood(similarity: NDArray[np.float32], sigma: float,
                            s_max: float | None = None, *, inplace: bool = False
                            ) -> NDArray[np.float32]:
    """log P(R_c^j | T_m, Z_t) from cosine similarities (PoseRBPF's mapping Phi).

        P(R^j | T, Z) = Phi(s_j) = exp(-(s_j / s_max - 1)^2 / (2 sigma^2))

    PoseRBPF's released code (``mat2pdf`` of ``s / max s``) uses a Gaussian kernel of the
    similarity divided by the best similarity of the frame, width ``sigma`` (0.05 while
    tracking, 0.1 at initialisation): an exponential with temperature ``2 sigma^2``. The
    constant 1 / (sqrt(2 pi) sigma) cancels in every normalisation and is left out.

    Parameters
    ----------
    similarity : ndarray of float32, shape (M, n_rotations)
    sigma : float
        Kernel width, > 0.
    s_max : float, optional
        The normalising similarity (default: the maximum of ``similarity``, > 0).
    inplace : bool
        Overwrite ``similarity`` (saves a (M, n_rotations) buffer on the full grid).
    """
    if not (np.isfinite(sigma) and sigma > 0):
        raise ValueError(f"sigma: expected a positive finite kernel width, got {sigma!r}")
    s = similarity if inplace else np.array(similarity, dtype=np.float32, copy=True)
    top = float(s.max()) if s_max is None else float(s_max)
    if not top > 0:
        raise LikelihoodUnderflowError(
            f"similarity: expected a positive best similarity, got {top:g} (every crop is "
            "orthogonal to the codebook: an all-zero likelihood)")
    s -= np.float32(top)                                     # s - s_max
    np.square(s, out=s)                                      # (s / s_max - 1)^2 s_max^2
    s *= np.float32(-0.5 / (sigma * top) ** 2)               # -(.)^2 / (2 sigma^2)
    return s


def rotation_likelihood(similarity: NDArray[np.float32], sigma: float,
                        s_max: float | None = None) -> NDArray[np.float32]:
    """P(R_c^j | T_m, Z_t) = exp(:func:`log_rotation_likelihood`), shape (M, n_rotations)."""
    return np.exp(log_rotation_likelihood(similarity, sigma, s_max))


def fuse_log_likelihoods(log_likelihoods) -> NDArray[np.float32]:
    """Multi-view fusion: the product over cameras, a sum in log space (slides, "Multi-view").

        P(1Z, 2Z, rZ | rT, rR) = prod_c P(cZ | rT, rR)

    Each camera's (M, n_rotations) term must already be indexed by the reference
    (robot-camera) orientation grid.
    """
    terms = list(log_likelihoods)
    if not terms:
        raise ValueError("log_likelihoods: expected at least one camera's term")
    shape = np.shape(terms[0])
    total = np.array(terms[0], dtype=np.float32, copy=True)
    for k, term in enumerate(terms[1:], start=1):
        if np.shape(term) != shape:
            raise ValueError(f"log_likelihoods[{k}]: expected shape {shape}, got {np.shape(term)}")
        total += term                                        # log prod = sum log
    return total


def observation_likelihood(rotation_lik: ArrayLike, prior: ArrayLike | None = None
                           ) -> NDArray[np.float64]:
    """P(Z_t | T_m) as the sum over the codebook (slides):

        P(Z_t | T_m) ~ sum_j P(R^j | T_m, Z_t) [ P_m(R^j) ]

    Without ``prior`` the plain sum of the slides; with the particle's histogram ``prior``
    the Rao-Blackwellised marginal that PoseRBPF uses as the particle weight.

    Raises
    ------
    LikelihoodUnderflowError
        If every particle's likelihood is zero (no orientation explains any crop).
    """
    lik = np.asarray(rotation_lik, dtype=np.float32)
    if lik.ndim != 2:
        raise ValueError(f"rotation_lik: expected shape (M, n_rotations), got {lik.shape}")
    if prior is None:
        total = lik.sum(axis=1, dtype=np.float64)
    else:
        h = np.asarray(prior, dtype=np.float32)
        if h.shape != lik.shape:
            raise ValueError(f"prior: expected shape {lik.shape}, got {h.shape}")
        total = np.einsum("mj,mj->m", lik, h, dtype=np.float64)
    if not np.all(np.isfinite(total)) or not np.any(total > 0):
        raise LikelihoodUnderflowError(
            "rotation_lik: all-zero likelihood (no particle's crop matches any codebook "
            "orientation); check the codebook, the crops and sigma")
    return total


def bayes_rows(prior: NDArray[np.float32], rotation_lik: NDArray[np.float32]
               ) -> NDArray[np.float64]:
    """:func:`update_histograms` in place and without the all-zero check (the filter checks
    once over every row): ``rotation_lik`` becomes the posterior, ``eta`` is returned."""
    post = np.multiply(rotation_lik, prior, out=rotation_lik)       # P(R|T,Z) P_m(R)
    eta = post.sum(axis=1, dtype=np.float64)                         # eta_m
    dead = ~(eta > 0)
    post /= np.where(dead, 1.0, eta)[:, None].astype(np.float32)
    if np.any(dead):
        post[dead] = prior[dead] / prior[dead].sum(axis=1, keepdims=True)
    return eta


def update_histograms(prior: ArrayLike, rotation_lik: ArrayLike, *, inplace: bool = False
                      ) -> tuple[NDArray[np.float32], NDArray[np.float64]]:
    """Bayes update of every particle's orientation histogram (PoseRBPF eq. 9):

        P_m(R | Z_1:t) = P(R | T_m, Z_t) P_m(R | Z_1:t-1) / eta_m,
        eta_m = sum_j P(R^j | T_m, Z_t) P_m(R^j)        (the marginal, P(Z_t | T_m))

    ``inplace=True`` writes the posterior into ``rotation_lik`` (a float32 array the caller
    owns), saving a (M, n_rotations) buffer on the full grid.

    Returns
    -------
    posterior : ndarray of float32, shape (M, n_rotations)
        Rows sum to one (a row with ``eta_m = 0`` is kept as the prior).
    marginals : ndarray of float64, shape (M,)
        ``eta_m``, the particles' new importance weights (up to a constant).
    """
    h = np.asarray(prior, dtype=np.float32)
    out = rotation_lik if inplace else None
    post = np.multiply(rotation_lik, h, out=out, dtype=np.float32)   # P(R|T,Z) P_m(R)
    eta = post.sum(axis=1, dtype=np.float64)                         # eta_m
    if not np.all(np.isfinite(eta)) or not np.any(eta > 0):
        raise LikelihoodUnderflowError(
            "rotation_lik: all-zero likelihood under every particle's histogram (the "
            "orientation belief and the observation disagree everywhere)")
    dead = eta <= 0
    safe = np.where(dead, 1.0, eta)
    post /= safe[:, None].astype(np.float32)
    if np.any(dead):
        post[dead] = h[dead] / h[dead].sum(axis=1, keepdims=True)
    return post, eta


def gaussian_kernel(sigma_bins: float, radius: int | None = None) -> NDArray[np.float32]:
    """A normalised 1-D Gaussian of ``sigma_bins`` bins, length ``2 radius + 1``
    (radius ``ceil(2 sigma)`` by default)."""
    if not (np.isfinite(sigma_bins) and sigma_bins > 0):
        raise ValueError(f"sigma_bins: expected a positive width in bins, got {sigma_bins!r}")
    r = int(np.ceil(2 * sigma_bins)) if radius is None else int(radius)
    x = np.arange(-r, r + 1, dtype=np.float64)
    k = np.exp(-0.5 * (x / sigma_bins) ** 2)
    return (k / k.sum()).astype(np.float32)


def blur_histograms(histograms: ArrayLike, kernel: ArrayLike, grid_shape: tuple[int, int, int],
                    *, out: NDArray[np.float32] | None = None,
                    scratch: NDArray[np.float32] | None = None, floor: float = 0.0,
                    method: BlurMethod = BlurMethod.NUMBA) -> NDArray[np.float32]:
    """Orientation motion noise: the histograms convolved with ``kernel`` along the three grid
    axes (PoseRBPF's 3-D Gaussian "rot_filter"), separable:

        h' = (1 - floor) (h *_e k *_a k *_i k) / sum(.) + floor / n_rotations

    wrapping around in azimuth and in-plane angle (periodic) and repeating the edge bin in
    elevation (the poles; PoseRBPF's replication padding). The direct loop it replaces,
    ``h'[e,a,i] = sum_{p,q,r} k_p k_q k_r h[clip(e+p), (a+q) % A, (i+r) % I]``, stands in
    the tests. Rows are renormalised (the repeated elevation edge does not keep mass), then
    ``floor`` of the mass is spread uniformly.

    Parameters
    ----------
    histograms : array_like of shape (M, n_rotations)
    kernel : array_like of shape (2 r + 1,)
        Odd length, non-negative, normalised (e.g. :func:`gaussian_kernel`).
    grid_shape : (n_elevation, n_azimuth, n_inplane)
    out, scratch : ndarray of float32, shape (M, n_rotations), optional
        Buffers for the result and (``NDIMAGE``) the intermediate pass (reused between
        steps, they save the page faults of fresh 77 MB arrays on the full grid); ``out``
        may not overlap ``histograms``.
    floor : float
        Fraction in [0, 1) of each row's mass spread uniformly after the blur.
    method : BlurMethod
        ``NUMBA`` (default), ``OPENCV``, ``OPENCV_PADDED`` or ``SHIFTED`` (numpy): one
        histogram at a time, in cache
        (:func:`~probrob.tracking.histograms.blur_histogram_into`); ``NDIMAGE``: three
        ``scipy.ndimage.correlate1d`` passes over every row at once. They agree to float32
        rounding (relative 1e-6).

    Returns
    -------
    ndarray of float32, shape (M, n_rotations)
        ``out`` if given.
    """
    k = np.asarray(kernel, dtype=np.float32).reshape(-1)
    if k.size % 2 != 1 or np.any(k < 0) or not np.all(np.isfinite(k)) or not k.sum() > 0:
        raise ValueError(f"kernel: expected an odd-length non-negative kernel, got {kernel!r}")
    h = np.ascontiguousarray(histograms, dtype=np.float32)
    n_e, n_a, n_i = grid_shape
    if h.ndim != 2 or h.shape[1] != n_e * n_a * n_i:
        raise ValueError(f"histograms: expected shape (M, {n_e * n_a * n_i}), got {h.shape}")
    if k.size // 2 >= min(n_a, n_i):
        raise ValueError(f"kernel: radius {k.size // 2} must be smaller than the grid axes")
    if not 0.0 <= floor < 1.0:
        raise ValueError(f"floor: expected a fraction in [0, 1), got {floor!r}")
    method = BlurMethod(method)
    result = np.empty(h.shape, np.float32) if out is None else out
    if method is not BlurMethod.NDIMAGE:
        work = None if method is BlurMethod.NUMBA else blur_work(grid_shape, k.size // 2)
        for m in range(h.shape[0]):
            blur_histogram_into(h[m], result[m], k, grid_shape, work, floor=floor,
                                method=method)
        return result
    shape4 = (h.shape[0], n_e, n_a, n_i)
    a = result.reshape(shape4)
    b = (np.empty(h.shape, np.float32) if scratch is None else scratch).reshape(shape4)
    ndimage.correlate1d(h.reshape(shape4), k, axis=1, mode="nearest", output=a)  # poles
    ndimage.correlate1d(a, k, axis=2, mode="wrap", output=b)                     # azimuth
    ndimage.correlate1d(b, k, axis=3, mode="wrap", output=a)                     # in-plane
    result /= result.sum(axis=1, keepdims=True)
    if floor:
        result *= np.float32(1.0 - floor)                                        # (1 - eps) h
        result += np.float32(floor / h.shape[1])                                 # + eps / N
    return result


def resample_by_marginals(marginals: ArrayLike, rng) -> NDArray[np.intp]:
    """Low-variance resampling of the translation particles weighted by the marginals of
    their histograms (slides, "Re-sampling"; Thrun et al. Table 4.4):

        w_m ~ eta_m = sum_j P_m(R^j | Z_1:t);   indices = systematic_resample(w)
    """
    return systematic_resample(marginals, rng)


def propagate_robot_camera(T_cr_o: ArrayLike, T_crt_crprev: ArrayLike,
                           T_oprev_ot: ArrayLike | None = None) -> NDArray[np.float64]:
    """Particles that originate from the robot camera (slides, "State transition"):

        T^{cr_t}_{o_t} = T^{cr_t}_{cr_{t-1}} . T^{cr_{t-1}}_{o_{t-1}} . T^{o_{t-1}}_{o_t}

    Parameters
    ----------
    T_cr_o : array_like of shape (4, 4) or (M, 4, 4)
    T_crt_crprev : array_like of shape (4, 4)
        The robot camera's motion (from odometry, noisy).
    T_oprev_ot : array_like of shape (4, 4), optional
        The object's own motion (identity for a static object).
    """
    A = check_rigid(T_crt_crprev, "T_crt_crprev")
    B = np.eye(4) if T_oprev_ot is None else check_rigid(T_oprev_ot, "T_oprev_ot")
    return A @ np.asarray(T_cr_o, dtype=np.float64) @ B


def propagate_external_camera(T_cr_o: ArrayLike, T_crprev_ce: ArrayLike, T_crt_ce: ArrayLike,
                              T_cet_ceprev: ArrayLike | None = None,
                              T_oprev_ot: ArrayLike | None = None) -> NDArray[np.float64]:
    """Particles that originate from an external camera (slides, "State transition"):

        T^{cr_t}_{o_t} = T^{cr_t}_{ce_t} . T^{ce_t}_{ce_{t-1}} . T^{ce_{t-1}}_{cr_{t-1}}
                         . T^{cr_{t-1}}_{o_{t-1}} . T^{o_{t-1}}_{o_t}

    ``T^{ce_t}_{ce_{t-1}}`` is the identity for a stationary external camera. With
    consistent poses this equals :func:`propagate_robot_camera` with
    ``T^{cr_t}_{cr_{t-1}} = T^{cr_t}_{ce} (T^{cr_{t-1}}_{ce})^-1``.
    """
    A = check_rigid(T_crt_ce, "T_crt_ce")
    C = np.eye(4) if T_cet_ceprev is None else check_rigid(T_cet_ceprev, "T_cet_ceprev")
    D = np.linalg.inv(check_rigid(T_crprev_ce, "T_crprev_ce"))       # T^{ce}_{cr_{t-1}}
    B = np.eye(4) if T_oprev_ot is None else check_rigid(T_oprev_ot, "T_oprev_ot")
    return A @ C @ D @ np.asarray(T_cr_o, dtype=np.float64) @ B


def sample_mixture(means: ArrayLike, covs: ArrayLike, weights: ArrayLike, n: int, rng
                   ) -> tuple[NDArray[np.float64], NDArray[np.intp]]:
    """n draws from the initial translation mixture, one component per camera (slides):

        P(T_0) = sum_{i=1}^K phi_i N(mu_i, Sigma_i)

    Component counts are the low-variance (systematic) allocation of ``n`` by ``phi``, so
    every camera with ``phi_i >= 1/n`` seeds particles.

    Returns
    -------
    samples : ndarray of shape (n, 3)
    component : ndarray of int, shape (n,)
        The camera each particle originates from.
    """
    mu = np.asarray(means, dtype=np.float64)
    S = np.asarray(covs, dtype=np.float64)
    K = mu.shape[0]
    comp = systematic_resample(weights, rng, n=n)            # i ~ phi (low variance)
    L = np.linalg.cholesky(S)                                # Sigma_i = L_i L_i'
    z = rng.standard_normal((n, mu.shape[1]))
    x = mu[comp] + np.einsum("nij,nj->ni", L[comp], z)       # mu_i + L_i z
    assert comp.max() < K
    return x, comp
