"""The expected entropy of the RBPF's belief after a view (Blessing, Lanser and Zierl's
controlled camera move, as a next-best-view choice on the belief of Naik et al.'s
multi-view RBPF; the filter's Bayes update is PoseRBPF's, Deng et al., eq. 9).

Expected entropy after a candidate view v (a camera pose ``T^{cr}_{v}``): the belief is in
the new camera's frame; S hypotheses ``(T_s, R_s)`` are drawn from it (particle
``m_s ~ w``, bin ``k_s ~ P_{m_s}``); each predicts the observation that camera would make,
and the filter's Bayes update is run on the belief for each; the posterior entropies
(:mod:`probrob.tracking.entropy`) are averaged: ``E[H | v] = 1/S sum_s H(b | z_s(v))``.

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

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.seeding import as_generator
from probrob.tracking.belief import RBPFBelief
from probrob.tracking.codebook import Codebook
from probrob.tracking.crops import ray_rotation
from probrob.tracking.entropy import (TRANSLATION_RESOLUTION_M, BeliefEntropy, _histogram_entropies,
                                      _translation_entropies, histogram_entropy, translation_entropy)

__all__ = ["ObservationModel", "embedding_noise_from_codes", "Hypotheses", "translation_bandwidth",
           "sample_hypotheses", "predicted_similarities", "posterior_entropies", "ExpectedEntropy",
           "marginal_support", "expected_entropy"]

_CHUNK_ELEMENTS = 1 << 22            # (hypotheses x particles x bins) per batch, float32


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
