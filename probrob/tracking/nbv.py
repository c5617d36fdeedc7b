"""Next-best-view: the camera move with the largest expected reduction of the belief's entropy.

Issue 6, "Beyond the paper": the controlled camera move of Blessing, Lanser and Zierl as a
next-best-view choice on the multi-view RBPF's belief (:class:`~probrob.tracking.RBPFBelief`).

Entropy of the belief ``P(T, R) = sum_m w_m delta(T - T_m) P_m(R)`` (nats):

* orientation: the discrete entropy of the marginal histogram over the grid's bins,
  ``H_R = -sum_j p_j log p_j``, ``p_j = sum_m w_m P_m(R_j)`` (uniform: ``log N``; one bin: 0);
* translation: the Gaussian fit of the weighted particles, discretised into cubes of side
  ``delta`` (``translation_resolution_m``, 1 mm) so that it is a number of nats like H_R:
  ``H_T = 1/2 log det(2 pi e Sigma) - 3 log delta``, with ``Sigma`` the weighted covariance
  plus ``delta^2 / 12`` (the cube's own variance; it keeps a collapsed cloud finite);
* the total ``H = H_R + H_T``, the planner's objective (both parts are reported).

Expected entropy after a candidate view v (a camera pose ``T^{cr}_{v}``): the filter is
copied and predicted through the move, so the belief is in the new camera's frame; S
hypotheses ``(T_s, R_s)`` are drawn from it (particle ``m_s ~ w``, bin ``k_s ~ P_{m_s}``);
each predicts the observation that camera would make, and the filter's Bayes update
(PoseRBPF eq. 9, the same kernels) is run on the belief for each; the posterior entropies
are averaged: ``E[H | v] = 1/S sum_s H(b | z_s(v))``.

The predicted observation is not rendered: it is the codebook embedding of the relative
rotation the hypothesis shows camera v (``c[nearest(R_ray' R^v_cr R_s)]``, the allocentric
correction of the filter), with the encoder's noise model ``f_s = normalize(c + sigma eps)``,
``eps ~ N(0, I_d)``; a particle ``m`` whose crop box in view v is off the hypothesis's by
``delta_sm`` crop sides and by a scale ``log(z_m / z_s)`` sees the similarity damped:

    s_{s,m,j} = exp(-d_sm) * f_s . c_v[j],
    d_sm^2 = |delta_sm|^2 / rho^2 + log^2(z_m / z_s) / rho_z^2

(an exponential, not a Gaussian: the best codebook similarity of shifted renders falls
like ``exp(-d / rho)`` with about the same rho for shifts of 2, 5 and 10 % of the crop,
where a Gaussian's width would double over that range).

Why not render: the planner scores tens of candidates times tens of hypotheses per
decision (a render and an encoding per pair would dominate), it stays pure (it runs on a
real robot's belief and codebook, without a simulator), and the codebook *is* the filter's
model of what each orientation looks like; the price is that the noise model (sigma, rho)
stands in for real crops (occlusion, lighting, clutter): the comparison reports expected
against realised reductions to show how far that holds.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from probrob.core.seeding import as_generator
from probrob.tracking.belief import RBPFBelief
from probrob.tracking.codebook import Codebook
from probrob.tracking.crops import ray_rotation
from probrob.tracking.observations import CameraMotion

__all__ = ["histogram_entropy", "translation_entropy", "BeliefEntropy", "belief_entropy",
           "ObservationModel", "Hypotheses", "translation_bandwidth", "sample_hypotheses",
           "predicted_similarities", "posterior_entropies", "marginal_support",
           "ExpectedEntropy", "expected_entropy", "ViewCandidate", "ViewScore", "NBVDecision",
           "NextBestView", "clone_filter", "change_frame", "embedding_noise_from_codes"]

TRANSLATION_RESOLUTION_M = 1e-3
_CHUNK_ELEMENTS = 1 << 22            # (hypotheses x particles x bins) per batch, float32


# -- entropies -----------------------------------------------------------------------------
def histogram_entropy(p: ArrayLike) -> float:
    """Discrete entropy of a histogram (normalised here), nats: ``-sum_j p_j log p_j``.

    ``0 log 0 = 0``. Uniform over N bins gives ``log N``, one bin 0.
    """
    a = np.asarray(p, dtype=np.float64).reshape(-1)
    if a.size == 0 or not np.all(np.isfinite(a)) or np.any(a < 0) or not a.sum() > 0:
        raise ValueError("p: expected a non-empty histogram of finite non-negative values "
                         "with a positive sum")
    a = a / a.sum()
    nz = a[a > 0]
    return float(-np.sum(nz * np.log(nz)))


def _histogram_entropies(p: NDArray) -> NDArray[np.float64]:
    """Row-wise :func:`histogram_entropy` of non-negative rows (S, N), no checks."""
    a = np.asarray(p, dtype=np.float64)
    a = a / a.sum(axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(a > 0, a * np.log(a), 0.0)
    return -t.sum(axis=1)


def translation_entropy(translations: ArrayLike, weights: ArrayLike | None = None, *,
                        resolution_m: float = TRANSLATION_RESOLUTION_M) -> float:
    """Entropy (nats) of the Gaussian fit of weighted translation particles, in cubes of
    side ``resolution_m``:

        H_T = 1/2 log det(2 pi e Sigma) - 3 log delta,   Sigma = Cov_w(T) + delta^2/12 I

    Parameters
    ----------
    translations : array_like of shape (M, 3)
    weights : array_like of shape (M,), optional
        Normalised here (uniform if omitted).
    resolution_m : float
        delta, metres.
    """
    if weights is not None and np.ndim(weights) != 1:
        raise ValueError(f"weights: expected shape (M,), got {np.shape(weights)}")
    return float(_translation_entropies(translations, weights, resolution_m)[0])


def _translation_entropies(translations: ArrayLike, weights: ArrayLike | None,
                           resolution_m: float) -> NDArray[np.float64]:
    t = np.asarray(translations, dtype=np.float64)
    if t.ndim != 2 or t.shape[1] != 3 or not np.all(np.isfinite(t)):
        raise ValueError(f"translations: expected finite values of shape (M, 3), got {t.shape}")
    if not (np.isfinite(resolution_m) and resolution_m > 0):
        raise ValueError(f"resolution_m: expected a positive length, got {resolution_m!r}")
    w = np.full(t.shape[0], 1.0 / t.shape[0]) if weights is None else \
        np.asarray(weights, dtype=np.float64)
    w = np.atleast_2d(w)
    if w.shape[1] != t.shape[0] or np.any(~np.isfinite(w)) or np.any(w < 0):
        raise ValueError(f"weights: expected {t.shape[0]} non-negative weights per row, got "
                         f"shape {np.shape(weights)}")
    w = w / w.sum(axis=1, keepdims=True)
    mean = w @ t                                                    # (S, 3)
    d = t[None] - mean[:, None]                                     # (S, M, 3)
    cov = np.einsum("sm,smi,smj->sij", w, d, d)                     # Cov_w(T)
    cov += np.eye(3) * resolution_m ** 2 / 12.0                     # + delta^2 / 12 I
    _, logdet = np.linalg.slogdet(2 * np.pi * np.e * cov)
    return 0.5 * logdet - 3.0 * np.log(resolution_m)


@dataclass(frozen=True)
class BeliefEntropy:
    """Entropy of a belief in nats: orientation (discrete), translation (Gaussian fit)."""

    orientation: float
    translation: float

    @property
    def total(self) -> float:
        return self.orientation + self.translation


def belief_entropy(belief: RBPFBelief, *, resolution_m: float = TRANSLATION_RESOLUTION_M
                   ) -> BeliefEntropy:
    """:class:`BeliefEntropy` of an :class:`RBPFBelief` (see the module docstring)."""
    if not isinstance(belief, RBPFBelief):
        raise ValueError(f"belief: expected an RBPFBelief, got {type(belief).__name__}")
    return BeliefEntropy(histogram_entropy(belief.marginal_histogram()),
                         translation_entropy(belief.translations, belief.weights,
                                             resolution_m=resolution_m))


# -- the predicted observation -------------------------------------------------------------
@dataclass(frozen=True)
class ObservationModel:
    """How a hypothesis's view is predicted and scored.

    Parameters
    ----------
    likelihood_sigma : float
        The filter's mapping width (PoseRBPF's Phi).
    crop_size_m : float
        The filter's crop side at the object.
    embedding_noise_std : float
        sigma: per-dimension noise of a crop's embedding about its codebook row (unit rows;
        :func:`embedding_noise_from_codes` estimates it).
    crop_offset_scale : float
        rho: crop misalignment, in crop sides, at which a particle's similarity drops to
        ``exp(-1)`` of the aligned one.
    crop_zoom_scale : float, optional
        rho_z: the same for a crop of the wrong scale, in ``log(z_m / z_s)`` (a particle at
        the wrong depth); ``None``: rho.
    """

    likelihood_sigma: float = 0.05
    crop_size_m: float = 0.3
    embedding_noise_std: float = 0.06
    crop_offset_scale: float = 0.25
    crop_zoom_scale: float | None = None

    def __post_init__(self) -> None:
        for name in ("likelihood_sigma", "crop_size_m", "crop_offset_scale"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name}: expected a positive number, got {v!r}")
        z = self.crop_zoom_scale
        if z is not None and not (np.isfinite(z) and z > 0):
            raise ValueError(f"crop_zoom_scale: expected None or a positive number, got {z!r}")
        if not (np.isfinite(self.embedding_noise_std) and self.embedding_noise_std >= 0):
            raise ValueError(f"embedding_noise_std: expected a number >= 0, got "
                             f"{self.embedding_noise_std!r}")

    @classmethod
    def from_filter(cls, rbpf: Any, **changes: float) -> "ObservationModel":
        """The filter's ``likelihood_sigma`` and ``crop_size_m``, plus ``changes``."""
        base = {"likelihood_sigma": float(rbpf.likelihood_sigma),
                "crop_size_m": float(rbpf.crop_size_m)}
        base.update(changes)
        return cls(**base)


def embedding_noise_from_codes(codes: ArrayLike, references: ArrayLike) -> float:
    """sigma of the encoder's noise model from crop embeddings and the codebook rows of
    their true orientations (both normalised here), ``sqrt(mean((f - c)^2))`` over rows and
    dimensions.

    Parameters
    ----------
    codes, references : array_like of shape (n, d)
    """
    f = np.asarray(codes, dtype=np.float64)
    c = np.asarray(references, dtype=np.float64)
    if f.ndim != 2 or f.shape != c.shape or f.shape[0] == 0:
        raise ValueError(f"codes, references: expected equal shapes (n, d), got {f.shape}, "
                         f"{c.shape}")
    f = f / np.linalg.norm(f, axis=1, keepdims=True)
    c = c / np.linalg.norm(c, axis=1, keepdims=True)
    return float(np.sqrt(np.mean((f - c) ** 2)))


@dataclass(frozen=True)
class Hypotheses:
    """S draws ``(T_s, R_s)`` from a belief: particle and bin indices, the translations
    (S, 3) and the orientations (S, 3, 3) the bins stand for (the belief's frame)."""

    particles: NDArray[np.intp]
    bins: NDArray[np.intp]
    translations: NDArray[np.float64]
    rotations: NDArray[np.float64]


def translation_bandwidth(belief: RBPFBelief) -> NDArray[np.float64]:
    """Per-axis kernel width (3,) of the translation particles, Scott's rule (d = 3):
    ``h = sd * ESS^(-1/7)``, at least 0.1 mm (as :meth:`RBPFBelief.log_prob` smooths)."""
    w = belief.weights
    ess = 1.0 / np.sum(w ** 2)
    sd = np.sqrt(np.maximum(np.diag(belief.translation_cov()), 0.0))
    return np.maximum(sd * ess ** (-1.0 / 7.0), 1e-4)


def sample_hypotheses(belief: RBPFBelief, n: int, rng: Any, *, smooth: bool = True
                      ) -> Hypotheses:
    """``m_s ~ w`` then ``k_s ~ P_{m_s}`` (inverse CDF), ``s = 1..n``; with ``smooth`` the
    translation is drawn from the particles' kernel density, ``T_s = T_{m_s} + h * eps``
    (:func:`translation_bandwidth`): the truth is not one of the particles, and a
    hypothesis placed exactly on one would favour it (and its copies) unduly."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n: expected an int >= 1, got {n!r}")
    g = as_generator(rng)
    w = belief.weights
    m = g.choice(belief.n, size=int(n), p=w / w.sum())              # m_s ~ w
    cdf = np.cumsum(belief.histograms[m].astype(np.float64), axis=1)
    u = g.random(int(n)) * cdf[:, -1]
    k = np.minimum([np.searchsorted(cdf[s], u[s], side="right") for s in range(int(n))],
                   belief.grid.n_rotations - 1).astype(np.intp)     # k_s ~ P_{m_s}
    t = belief.translations[m].copy()
    if smooth:
        t += translation_bandwidth(belief) * g.standard_normal(t.shape)  # T_s ~ KDE
    return Hypotheses(m.astype(np.intp), k, t, belief.bin_matrices(k))


def predicted_similarities(belief: RBPFBelief, codebook: Codebook, view_pose: ArrayLike,
                           hypotheses: Hypotheses, model: ObservationModel, rng: Any
                           ) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """The factors of ``s_{s,m,j} = g_{s,m} q_{s,j}`` for camera ``view_pose`` (``T^{cr}_{v}``).

        q_{s,j} = f_s . c[nearest(A R_j F_R)],  A = R_ray(mean)' R^v_cr F_L   (filter rows)
        f_s = normalize(c[nearest(R_ray(T_s)' R^v_cr R_s)] + sigma eps_s)   (predicted code)
        g_{s,m} = exp(-d_sm),  d_sm^2 = |uv_m - uv_s|^2 / rho^2 + log^2(z_m / z_s) / rho_z^2

    with ``uv`` the crop centre in crop sides (``x / z`` over ``crop_size_m / z_s``); a
    particle or hypothesis behind the camera gets ``g = 0``.

    Returns
    -------
    q : ndarray of float32, shape (S, n_rotations)
    g : ndarray of float32, shape (S, M)
    """
    T = np.asarray(view_pose, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"view_pose: expected a finite 4x4 transform T^cr_v, got {T.shape}")
    T_v_cr = np.linalg.inv(T)
    R_v = T_v_cr[:3, :3]
    g_rng = as_generator(rng)
    grid = codebook.grid
    p = belief.translations @ R_v.T + T_v_cr[:3, 3]                 # particles in view v
    A = ray_rotation(belief.weights @ p).T @ R_v @ belief.frame_left
    book = codebook.embeddings[grid.nearest_of_products(A, belief.frame_right)]  # c_v[j]
    ps = hypotheses.translations @ R_v.T + T_v_cr[:3, 3]            # T_s in view v
    seen = np.stack([ray_rotation(x).T @ R_v @ R for x, R in zip(ps, hypotheses.rotations)])
    c = codebook.embeddings[np.asarray(grid.nearest(seen)).reshape(-1)].astype(np.float64)
    f = c + model.embedding_noise_std * g_rng.standard_normal(c.shape)
    f /= np.linalg.norm(f, axis=1, keepdims=True)                   # f_s
    q = (f.astype(np.float32) @ book.T)                             # (S, N)
    zm, zs = p[:, 2], ps[:, 2]
    ok = (zm[None, :] > 1e-6) & (zs[:, None] > 1e-6)
    zm_safe, zs_safe = np.where(zm > 1e-6, zm, 1.0), np.where(zs > 1e-6, zs, 1.0)
    uv_m = p[:, :2] / zm_safe[:, None]
    uv_s = ps[:, :2] / zs_safe[:, None]
    side = model.crop_size_m / zs_safe                               # crop side, normalised
    rho_z = model.crop_offset_scale if model.crop_zoom_scale is None else model.crop_zoom_scale
    d2 = (np.sum((uv_m[None] - uv_s[:, None]) ** 2, axis=2) / side[:, None] ** 2
          / model.crop_offset_scale ** 2
          + np.log(zm_safe[None, :] / zs_safe[:, None]) ** 2 / rho_z ** 2)
    g = np.where(ok, np.exp(-np.sqrt(d2)), 0.0)
    return q.astype(np.float32), g.astype(np.float32)


def posterior_entropies(belief: RBPFBelief, q: ArrayLike, g: ArrayLike, sigma: float, *,
                        resolution_m: float = TRANSLATION_RESOLUTION_M,
                        support: ArrayLike | None = None
                        ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Orientation and translation entropy of the belief after the filter's update with each
    hypothetical observation ``s_{s,m,j} = g_{s,m} q_{s,j}`` (batched over s):

        log P(R_j | T_m, z_s) = -(s_smj / max s_s - 1)^2 / (2 sigma^2)     (Phi)
        P_m(R_j | z_s) ~ P(R_j | T_m, z_s) P_m(R_j),  eta_sm = sum_j (.)    (eq. 9)
        w_sm ~ w_m eta_sm,   p_s(j) = sum_m w_sm P_m(R_j | z_s)

    A hypothesis whose ``g`` row is all zero (the object not in front of the camera) leaves
    the belief as it is.

    ``support`` (bin indices) restricts the sums over j to those bins (``s_max`` stays the
    maximum over every bin): with the bins that hold all but a fraction ``eps`` of the
    marginal, the weights and the posterior change by at most about ``eps`` in mass, at a
    fraction of the cost (a peaked belief's 99.9 % lie in a few hundred of 24,624 bins).

    Returns
    -------
    h_orientation, h_translation : ndarray of shape (S,)
    """
    q = np.asarray(q, dtype=np.float32)
    g = np.asarray(g, dtype=np.float32)
    h = belief.histograms
    M, N = h.shape
    S = q.shape[0]
    if q.shape != (S, N) or g.shape != (S, M):
        raise ValueError(f"q, g: expected shapes ({S}, {N}) and ({S}, {M}), got {q.shape}, "
                         f"{g.shape}")
    top_all = g.max(axis=1) * q.max(axis=1)                              # max_mj g q (g >= 0)
    if support is not None:
        J = np.asarray(support)
        if J.ndim != 1 or J.dtype.kind not in "iu" or J.size == 0 or J.min() < 0 or J.max() >= N:
            raise ValueError(f"support: expected bin indices in [0, {N}), got {support!r:.60}")
        h, q = h[:, J], q[:, J]
        N = J.size
    h_rot, h_tr = np.empty(S), np.empty(S)
    prior = BeliefEntropy(histogram_entropy(belief.marginal_histogram()),
                          translation_entropy(belief.translations, belief.weights,
                                              resolution_m=resolution_m))
    chunk = max(1, _CHUNK_ELEMENTS // (M * N))
    scale = np.float32(-0.5 / sigma ** 2)
    for a in range(0, S, chunk):
        b = min(S, a + chunk)
        sim = g[a:b, :, None] * q[a:b, None, :]                          # s_smj (C, M, N)
        top = top_all[a:b]
        good = top > 0
        top_safe = np.where(good, top, 1.0).astype(np.float32)
        sim /= top_safe[:, None, None]
        sim -= 1.0
        np.square(sim, out=sim)
        sim *= scale                                                     # log Phi
        row_max = sim.max(axis=2, keepdims=True)
        np.exp(sim - row_max, out=sim)                                   # lik / its row max
        sim *= h[None]                                                   # P(R|T,z) P_m(R)
        eta = sim.sum(axis=2, dtype=np.float64)                          # eta_sm (scaled)
        with np.errstate(divide="ignore"):
            log_eta = row_max[..., 0].astype(np.float64) + np.log(eta)
        log_w = belief.log_weights[None] + log_eta
        log_w -= log_w.max(axis=1, keepdims=True)
        w = np.exp(log_w)
        w /= w.sum(axis=1, keepdims=True)                                # w_sm
        coef = (w / np.where(eta > 0, eta, 1.0)).astype(np.float32)
        marg = np.einsum("sm,smj->sj", coef, sim)                        # p_s(j)
        h_rot[a:b] = _histogram_entropies(marg)
        h_tr[a:b] = _translation_entropies(belief.translations, w, resolution_m)
        h_rot[a:b][~good] = prior.orientation
        h_tr[a:b][~good] = prior.translation
    return h_rot, h_tr


@dataclass(frozen=True)
class ExpectedEntropy:
    """Per-hypothesis posterior entropies (S,) and their means, nats."""

    orientation: NDArray[np.float64]
    translation: NDArray[np.float64]

    @property
    def mean(self) -> BeliefEntropy:
        return BeliefEntropy(float(np.mean(self.orientation)), float(np.mean(self.translation)))


def marginal_support(belief: RBPFBelief, mass: float) -> NDArray[np.intp] | None:
    """The fewest bins holding ``mass`` of the marginal histogram (``None`` if ``mass >= 1``)."""
    if not (0 < mass <= 1):
        raise ValueError(f"mass: expected a fraction in (0, 1], got {mass!r}")
    if mass >= 1:
        return None
    p = belief.marginal_histogram()
    order = np.argsort(-p, kind="stable")
    n = int(np.searchsorted(np.cumsum(p[order]), mass)) + 1
    return np.sort(order[:min(n, p.size)])


def expected_entropy(belief: RBPFBelief, codebook: Codebook, view_pose: ArrayLike,
                     model: ObservationModel, *, n_hypotheses: int = 32, rng: Any = 0,
                     resolution_m: float = TRANSLATION_RESOLUTION_M,
                     support_mass: float = 1.0) -> ExpectedEntropy:
    """``E[H(b | z(v))]`` over ``n_hypotheses`` draws from ``belief`` (module docstring);
    ``support_mass < 1`` sums over the bins holding that much of the marginal only
    (:func:`marginal_support`; the orientation entropies are then those of the posterior
    restricted to these bins)."""
    if not isinstance(belief, RBPFBelief):
        raise ValueError(f"belief: expected an RBPFBelief, got {type(belief).__name__}")
    codebook.check_matches(grid=belief.grid)
    g_rng = as_generator(rng)
    hyp = sample_hypotheses(belief, n_hypotheses, g_rng)
    q, g = predicted_similarities(belief, codebook, view_pose, hyp, model, g_rng)
    h_rot, h_tr = posterior_entropies(belief, q, g, model.likelihood_sigma,
                                      resolution_m=resolution_m,
                                      support=marginal_support(belief, support_mass))
    return ExpectedEntropy(h_rot, h_tr)


# -- the planner ---------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ViewCandidate:
    """A camera move: ``pose`` is ``T^{cr}_{v}``, the new robot-camera pose in the current
    robot-camera frame (identity: stay); ``params`` describes it (azimuth, ...)."""

    name: str
    pose: NDArray[np.float64]
    params: dict | None = None


@dataclass(frozen=True)
class ViewScore:
    """A candidate's expected posterior entropy (after predicting through the move)."""

    name: str
    expected: BeliefEntropy
    predicted: BeliefEntropy
    per_hypothesis: ExpectedEntropy


@dataclass(frozen=True)
class NBVDecision:
    """The scores of every candidate, the chosen one and the entropy before the move."""

    best: int
    scores: tuple
    before: BeliefEntropy

    def expected_reduction(self, index: int) -> float:
        """``H(b) - E[H | v]`` of candidate ``index`` (total, nats)."""
        return self.before.total - self.scores[index].expected.total


def change_frame(belief: RBPFBelief, T_new_old: ArrayLike) -> RBPFBelief:
    """The belief seen from a camera moved by ``T_new_old`` (``T^{new}_{old}``): the robot
    camera's motion model without its noise, ``T^{new}_o = T^{new}_{old} T^{old}_o``:

        t_m' = R t_m + p,   F_L' = R F_L,   E(R)' = R E(R)

    (bins keep their mass; their frame turns, as the filter's predict does it)."""
    T = np.asarray(T_new_old, dtype=np.float64)
    R, p = T[:3, :3], T[:3, 3]
    F_L = Rotation.from_matrix(R @ belief.frame_left).as_matrix()
    rotation = None
    if belief.rotation is not None:
        E_R = Rotation.from_quat(np.array(belief.rotation)).as_matrix()
        rotation = Rotation.from_matrix(R @ E_R).as_quat()
    return RBPFBelief(belief.translations @ R.T + p, belief.log_weights, belief.histograms,
                      belief.origins, belief.grid, belief.origin_names, rotation,
                      belief.observed, belief.info, F_L, belief.frame_right)


def clone_filter(rbpf: Any) -> Any:
    """A deep copy of a reset filter that shares its (read-only) codebook and encoder and
    leaves its work buffers behind: a hypothetical predict or update on the copy changes
    nothing of the original (its generator is copied too)."""
    memo = {id(rbpf.codebook): rbpf.codebook, id(rbpf.encoder): rbpf.encoder}
    scratch = getattr(rbpf, "_scratch", None)
    if isinstance(scratch, dict):
        memo[id(scratch)] = {}
    return copy.deepcopy(rbpf, memo)


class NextBestView:
    """Choose the camera move whose expected posterior entropy is lowest.

    Parameters
    ----------
    n_hypotheses : int
        S per candidate (the same draws for every candidate: common random numbers).
    embedding_noise_std, crop_offset_scale, crop_zoom_scale : float
        The :class:`ObservationModel`'s sigma, rho and rho_z (the filter gives sigma of Phi and
        the crop size).
    translation_resolution_m : float
        delta of the translation entropy.
    predict : bool
        Predict a copy of the filter first (the resampling, motion noise and histogram blur
        the real step adds; once, with no motion, then :func:`change_frame` into each
        candidate's frame: the same as predicting through each move, since the noise is
        isotropic), else score the views on the current belief.
    support_mass : float
        Sum over the bins holding this much of the (predicted) marginal only (1: all bins).
    """

    def __init__(self, n_hypotheses: int = 32, *, embedding_noise_std: float = 0.06,
                 crop_offset_scale: float = 0.25, crop_zoom_scale: float | None = None,
                 translation_resolution_m: float = TRANSLATION_RESOLUTION_M,
                 predict: bool = True, support_mass: float = 0.999):
        self.n_hypotheses = n_hypotheses
        self.embedding_noise_std = embedding_noise_std
        self.crop_offset_scale = crop_offset_scale
        self.crop_zoom_scale = crop_zoom_scale
        self.translation_resolution_m = translation_resolution_m
        self.predict = predict
        self.support_mass = support_mass

    def _candidates(self, candidates: Sequence[ViewCandidate]) -> list[ViewCandidate]:
        out = list(candidates)
        if not out or not all(isinstance(c, ViewCandidate) for c in out):
            raise ValueError("candidates: expected a non-empty sequence of ViewCandidate")
        for k, c in enumerate(out):
            T = np.asarray(c.pose, dtype=np.float64)
            if T.shape != (4, 4) or not np.all(np.isfinite(T)) or \
                    not np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-6):
                raise ValueError(f"candidates[{k}].pose: expected a rigid 4x4 transform")
        return out

    def score(self, rbpf: Any, candidates: Sequence[ViewCandidate], rng: Any = 0
              ) -> NBVDecision:
        """Score every candidate on a reset, updated filter (not changed).

        Returns
        -------
        NBVDecision
        """
        belief = getattr(rbpf, "belief_", None)
        if not isinstance(belief, RBPFBelief):
            raise ValueError("rbpf: expected a reset MultiViewRBPF (no belief_ yet)")
        cands = self._candidates(candidates)
        model = ObservationModel.from_filter(rbpf, embedding_noise_std=self.embedding_noise_std,
                                             crop_offset_scale=self.crop_offset_scale,
                                             crop_zoom_scale=self.crop_zoom_scale)
        seed = int(as_generator(rng).integers(1 << 62))
        res = self.translation_resolution_m
        before = belief_entropy(belief, resolution_m=res)
        scores = []
        if self.predict:
            f = clone_filter(rbpf)
            predicted = f.predict(CameraMotion(np.eye(4))).belief_      # resample, noise, blur
        for c in cands:
            pose = np.asarray(c.pose, dtype=np.float64)
            if self.predict:
                b, view = change_frame(predicted, np.linalg.inv(pose)), np.eye(4)   # T^v_cr
            else:
                b, view = belief, pose
            e = expected_entropy(b, rbpf.codebook, view, model, n_hypotheses=self.n_hypotheses,
                                 rng=seed, resolution_m=res, support_mass=self.support_mass)
            scores.append(ViewScore(c.name, e.mean, belief_entropy(b, resolution_m=res), e))
        best = int(np.argmin([s.expected.total for s in scores]))
        return NBVDecision(best, tuple(scores), before)
