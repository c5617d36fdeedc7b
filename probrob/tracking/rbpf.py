"""Multi-view Rao-Blackwellised particle filter over object pose: the equations.

Naik, Iversen, Kramberger, Wilm, Krueger, "Multi-view object pose distribution tracking for
pre-grasp planning on mobile robots" (ICRA 2022) extends PoseRBPF (Deng, Mousavian, Xiang,
Xia, Bretl, Fox, T-RO 37(5), 2021) with external cameras. M translation particles T_m in the
robot-camera frame, each with a histogram P_m over the orientation grid:

    P(T_t, R_t | Z_1:t) = P(T_t | Z_1:t) P(R_t | T_t, Z_1:t) ~ sum_m w_m delta(T - T_m) P_m(R)

    resample    m' ~ w (low variance), w_m ~ eta_m (the marginal of P_m)
    propagate   T^cr_t_o_t = T^cr_t_cr_t-1 T^cr_t-1_o_t-1 T^o_t-1_o_t + N(0, s^2 I) (robot
                camera; from an external camera through T^cr_t_ce T^ce_cr_t-1 instead)
                P^-_m(R) = (1 - eps) (P_m' * k)(R) / sum + eps / N     (orientation noise)
    likelihood  P(cZ | T_m, R^j) = Phi(s^c_mj) = exp(-(s^c_mj / s^c_max - 1)^2 / (2 sigma^2)),
                s^c_mj = cos(f(cZ_t(T_m)), f(Z(R^j, T_0)))    (camera c's crop vs codebook)
    fusion      P(1Z, 2Z, rZ | T_m, R^j) = prod_c P(cZ | T_m, R^j)
    Bayes       P_m(R^j) = P(Z | T_m, R^j) P^-_m(R^j) / eta_m,   eta_m = P(Z | T_m)
    estimate    R_t = sum_m w_m P_m(R): E(R_t) from its L best bins, fused with the
                propagated E(R_t-1); E(T_t) Henze-Zirkler switched (mean or best particle)

The kernels are :mod:`~probrob.tracking.kernels`; how the steps run fast on the full grid
(threads, cached lookups, reused buffers, compiled kernels) is :mod:`~probrob.tracking.engine`.
The single-view PoseRBPF baseline is the same filter with ``cameras=("robot",)``.
"""

from __future__ import annotations

from numbers import Real
from typing import Any, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from probrob.core.errors import LikelihoodUnderflowError
from probrob.core.estimator import Estimate, Estimator
from probrob.core.resampling import systematic_resample
from probrob.core.weights import normalize_log_weights
from probrob.tracking import kernels as K
from probrob.tracking.belief import RBPFBelief
from probrob.tracking.codebook import Codebook
from probrob.tracking.crops import crop_at, crop_boxes, ray_rotation
from probrob.tracking.engine import KernelPath, RBPFEngine
from probrob.tracking.observations import (TranslationPrior, check_control, check_prior,
                                           views_in_sight)

__all__ = ["MultiViewRBPF", "KernelPath", "LikelihoodUnderflowError"]


class MultiViewRBPF(Estimator):
    """Multi-view RBPF object pose tracker; state ``(t, rotvec)`` of ``T^{cr}_{o}``.

    Parameters
    ----------
    codebook : Codebook
        Embeddings of every grid rotation for the tracked object.
    encoder : CropEncoder
        The fitted encoder the codebook was built with (same ``fingerprint``).
    cameras : sequence of str, optional
        Names of the views to use (``None``: every view; ``("robot",)``: the single-view
        PoseRBPF baseline, same code path).
    n_particles : int
        M.
    crop_size_m : float
        Side of the crop in metres at the object (as in the codebook renders).
    likelihood_sigma : float
        Width sigma of PoseRBPF's mapping Phi of cosine similarity to likelihood (0.05).
    translation_noise_m : float
        Standard deviation of the translation motion noise per step and axis.
    rotation_noise_bins : float
        Standard deviation, in bins, of the Gaussian that blurs the histograms per step.
    histogram_floor : float
        eps: fraction of each histogram's mass spread uniformly after the blur (keeps every
        orientation possible; PoseRBPF clamps at 1e-5).
    n_best_orientations : int
        L of the orientation expectation.
    a_prev, p_thres, r_thresh_deg : float
        The temporal fusion's a_{t-1} (a_t = 1 - a_prev), and the fraction of the L best bins
        within ``r_thresh_deg`` of the propagated previous estimate above which it is fused.
    normality_alpha : float
        Level of the Henze-Zirkler tests.
    default_prior_std_m : float
        With ``reset(prior=None)``: one Gaussian of this spread 1 m ahead of the robot camera.
    kernel_path : KernelPath
        ``IN_CACHE`` (default, fast) or ``WHOLE_ARRAY`` (the reference it is tested against).
    underflow_widening : sequence of float or None
        When the fused likelihood is zero under every particle
        (:class:`LikelihoodUnderflowError`), the update is tried again with
        ``likelihood_sigma`` times each factor in turn (default twice and four times:
        PoseRBPF initialises with twice its tracking width); if every width underflows, the
        update is skipped (the belief stays the predicted one). ``None``: no retry, the
        error is raised and the belief left as it was.

    Attributes
    ----------
    n_widened_, n_skipped_ : int
        Updates since ``reset`` that needed a wider likelihood / were skipped; also in
        ``estimate().info`` as ``widened_updates`` and ``skipped_updates``.
    timings_ : dict of str to float
        Milliseconds spent in the last predict and update by stage (``resample_ms``,
        ``blur_ms``, ``crop_encode_ms``, ``lookup_ms``, ``scoring_ms``, ``update_ms``,
        ``expectation_ms``), for ``probrob bench tracking``.
    """

    state_dim = 6
    angular_dims = (3, 4, 5)

    def __init__(self, codebook: Codebook, encoder: Any, *, cameras: Sequence[str] | None = None,
                 n_particles: int = 100, crop_size_m: float = 0.3, likelihood_sigma: float = 0.05,
                 translation_noise_m: float = 0.005, rotation_noise_bins: float = 0.7,
                 histogram_floor: float = 1e-3, n_best_orientations: int = 20,
                 a_prev: float = 0.5, p_thres: float = 0.5, r_thresh_deg: float = 15.0,
                 normality_alpha: float = 0.05, default_prior_std_m: float = 0.1,
                 kernel_path: KernelPath = KernelPath.IN_CACHE,
                 underflow_widening: Sequence[float] | None = (2.0, 4.0)):
        self.codebook = codebook
        self.encoder = encoder
        self.cameras = cameras
        self.n_particles = n_particles
        self.crop_size_m = crop_size_m
        self.likelihood_sigma = likelihood_sigma
        self.translation_noise_m = translation_noise_m
        self.rotation_noise_bins = rotation_noise_bins
        self.histogram_floor = histogram_floor
        self.n_best_orientations = n_best_orientations
        self.a_prev = a_prev
        self.p_thres = p_thres
        self.r_thresh_deg = r_thresh_deg
        self.normality_alpha = normality_alpha
        self.default_prior_std_m = default_prior_std_m
        self.kernel_path = kernel_path
        self.underflow_widening = underflow_widening

    @property
    def timings_(self) -> dict[str, float]:
        """Stage times of the last predict and update (kept by the engine)."""
        return self._engine.timings

    # -- reset -------------------------------------------------------------------------------
    def _check_params(self) -> None:
        if not isinstance(self.codebook, Codebook):
            raise ValueError(f"codebook: expected a Codebook, got {type(self.codebook).__name__}")
        self.codebook.check_matches(encoder_fingerprint=self.encoder.fingerprint)
        n = self.n_particles
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 5:
            raise ValueError(f"n_particles: expected an integer >= 5, got {n!r}")
        for name in ("crop_size_m", "likelihood_sigma", "rotation_noise_bins"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name}: expected a positive number, got {v!r}")
        if not (0 <= self.histogram_floor < 1 and self.translation_noise_m >= 0):
            raise ValueError("histogram_floor / translation_noise_m: expected 0 <= floor < 1 "
                             "and a non-negative noise")
        if not isinstance(self.kernel_path, KernelPath):
            raise ValueError(f"kernel_path: expected a KernelPath, got {self.kernel_path!r}")
        if self.cameras is not None and (isinstance(self.cameras, str) or not self.cameras):
            raise ValueError(f"cameras: expected None or a non-empty sequence of names, got "
                             f"{self.cameras!r}")
        w = self.underflow_widening
        if w is not None and (isinstance(w, str) or not np.iterable(w) or not all(
                isinstance(f, Real) and np.isfinite(f) and f > 0 for f in w)):
            raise ValueError(f"underflow_widening: expected None or a sequence of positive "
                             f"factors, got {w!r}")

    def _reset(self, prior: Any, rng: np.random.Generator) -> RBPFBelief:
        self._check_params()
        if prior is None:
            prior = TranslationPrior.from_detections([[0.0, 0.0, 1.0]],
                                                     [self.default_prior_std_m], ("robot",))
        mu, S, w, names = check_prior(prior)
        grid = self.codebook.grid
        kernel = K.gaussian_kernel(self.rotation_noise_bins)   # k: motion noise, in bins
        if kernel.size // 2 >= min(grid.n_azimuth, grid.n_inplane):
            raise ValueError(f"rotation_noise_bins: {self.rotation_noise_bins!r} gives a blur "
                             f"radius of {kernel.size // 2} bins, expected fewer than "
                             f"the grid's {min(grid.n_azimuth, grid.n_inplane)}")
        self._engine = RBPFEngine(self.codebook, self.n_particles, kernel,
                                  self.histogram_floor, self.kernel_path)
        self.n_widened_ = self.n_skipped_ = 0
        M = int(self.n_particles)
        t, origin = K.sample_mixture(mu, S, w, M, rng)        # T_0 ~ sum_i phi_i N(mu_i, S_i)
        h = np.full((M, grid.n_rotations), 1.0 / grid.n_rotations, dtype=np.float32)
        return RBPFBelief(t, np.zeros(M), h, origin, grid, names, None, False,
                          {"observed": False})                # P_m(R) uniform

    # -- predict -----------------------------------------------------------------------------
    def _predict(self, control: Any) -> RBPFBelief:
        A, B, external = check_control(control)                # T^cr_t_cr_t-1, T^o_t-1_o_t
        b: RBPFBelief = self.belief_
        rng, E = self.rng_, self._engine
        with E.part("predict"):
            with E.stage("resample_ms"):
                idx = systematic_resample(b.weights, rng)      # low-variance, w_m ~ eta_m
                R_prev = b.orientation().as_matrix()
                T = np.tile(np.eye(4), (b.n, 1, 1))
                T[:, :3, :3] = R_prev
                T[:, :3, 3] = b.translations[idx]
                moved = K.propagate_robot_camera(T, A, B)      # T^cr_t_cr_t-1 T T^o_t-1_o_t
                origins = b.origins[idx]
                for name, (T_prev, T_now) in external.items():  # T^cr_t_ce T^ce_cr_t-1 T ..
                    if name in b.origin_names:
                        sel = origins == b.origin_names.index(name)
                        moved[sel] = K.propagate_external_camera(T[sel], T_prev, T_now, None, B)
                t = moved[:, :3, 3] + rng.normal(0.0, self.translation_noise_m, (b.n, 3))
            # histogram transport by R' = R_A R R_B: bin k now stands for F_L R_k F_R, with
            # F_L = R_A F_L and F_R = F_R R_B (exact; a nearest-bin gather would round every
            # small step away); the lookups of the update fold the frames in
            F_L = Rotation.from_matrix(A[:3, :3] @ b.frame_left).as_matrix()
            F_R = Rotation.from_matrix(b.frame_right @ B[:3, :3]).as_matrix()
            h = E.blur_offspring(b.histograms, idx)            # (1-eps) P_idx *k / sum + eps/N
        rotation = None                                        # E(R-bar) = R_A E(R_t-1) R_B
        if b.rotation is not None:
            rotation = Rotation.from_matrix(A[:3, :3] @ R_prev @ B[:3, :3]).as_quat()
        info = {**b.info, "n_resampled_unique": int(np.unique(idx).size)}
        return RBPFBelief(t, np.zeros(b.n), h, origins, b.grid, b.origin_names, rotation,
                          b.observed, info, F_L, F_R)

    # -- update ------------------------------------------------------------------------------
    def _camera(self, b: RBPFBelief, image, K_cam, T_cr_c) -> tuple[np.ndarray, np.ndarray]:
        """Camera c's crop codes f(cZ_t(T_m)) (M, d) and the rotation A_c that maps bins to
        the codebook rows it sees: R^c_o = R_ray' R^c_cr (F_L R_j F_R) (allocentric)."""
        T_c_cr = np.linalg.inv(T_cr_c)
        p = b.translations @ T_c_cr[:3, :3].T + T_c_cr[:3, 3]      # T_m in camera c
        centers, sides = crop_boxes(K_cam, p, self.crop_size_m)
        crops = crop_at(image, centers, sides, self.encoder.crop_shape[:2])   # Z_t(T_m)
        A = ray_rotation(b.weights @ p).T @ T_c_cr[:3, :3] @ b.frame_left
        return self.encoder.encode(crops), A

    def _update(self, observation: Any) -> RBPFBelief:
        views = views_in_sight(observation, self.cameras,          # validates every view
                               3 if len(self.encoder.crop_shape) == 3 else 1)
        b: RBPFBelief = self.belief_
        if not views:                                              # nobody sees the object
            return RBPFBelief(b.translations, b.log_weights, b.histograms, b.origins, b.grid,
                              b.origin_names, b.rotation, False,
                              {"observed": False, "cameras_used": ()}, b.frame_left,
                              b.frame_right)
        names = tuple(v.name for v, *_ in views)
        with self._engine.part("update"):
            with self._engine.stage("crop_encode_ms"):
                cameras = [self._camera(b, img, Kc, T) for _, img, Kc, T in views]
            factors = (1.0, *(self.underflow_widening or ()))
            for k, factor in enumerate(factors):
                try:
                    belief = self._posterior(b, cameras, names, self.likelihood_sigma * factor)
                except LikelihoodUnderflowError:
                    if self.underflow_widening is None:
                        raise
                    continue
                self.n_widened_ += k > 0
                return belief
        self.n_skipped_ += 1                          # every width underflows: skip the update
        return b

    def _posterior(self, b: RBPFBelief, cameras: list, names: tuple, sigma: float
                   ) -> RBPFBelief:
        """Likelihood of every camera's crops, fused, the Bayes update of each histogram, the
        new weights and the orientation expectation, with Phi of width ``sigma``."""
        E = self._engine
        sims, row_max = E.similarities([f for f, _ in cameras], [A for _, A in cameras],
                                       b.frame_right)              # s^c_mj = cos(f^c_m, c_j)
        if not all(np.all(np.isfinite(r)) for r in row_max):
            raise ValueError("observation: NaN or inf cosine similarities (the crops' "
                             "embeddings or the codebook are not finite)")
        s_max = [float(r.max()) for r in row_max]                  # s^c_max of the frame
        if not all(top > 0 for top in s_max):
            raise LikelihoodUnderflowError(
                f"observation: all-zero likelihood: the best cosine similarity of a camera's "
                f"crops with the codebook is {min(s_max):g} (expected > 0); check the "
                "codebook, the crops and the encoder")
        # P(cZ | T_m, R^j) = Phi(s^c_mj) = exp(-(s^c_mj / s^c_max - 1)^2 / (2 sigma^2)),
        # P(1Z, 2Z, rZ | T_m, R^j) = prod_c P(cZ | T_m, R^j)                (the fusion)
        # P_m(R^j) = P(Z | T_m, R^j) P_m^-(R^j) / eta_m,  eta_m = sum_j (..) = P(Z | T_m)
        post, log_eta, marginal = E.fused_bayes(b.histograms, b.log_weights, sims, row_max,
                                                sigma, s_max)
        if np.any(np.isnan(log_eta)) or not np.any(np.isfinite(log_eta)):
            raise LikelihoodUnderflowError(
                f"observation: all-zero likelihood under every particle's histogram (no "
                f"particle's crops match the codebook at likelihood_sigma {sigma:g})")
        log_w, _ = normalize_log_weights(b.log_weights + log_eta)  # w_m ~ w^-_m eta_m
        with E.stage("expectation_ms"):
            if marginal is None:                                   # R_t = sum_m w_m P_m(R)
                marginal = (np.exp(log_w).astype(np.float32) @ post).astype(np.float64)
                marginal /= marginal.sum()
            mats = b.bins                                          # R_j of bin j: F_L R_j F_R
            expectation = K.orientation_expectation(marginal, mats, self.n_best_orientations,
                                                    alpha=self.normality_alpha,
                                                    cell_rad=b.grid.step_rad)   # L best bins
            previous = None if b.rotation is None else Rotation.from_quat(np.array(b.rotation))
            fused = K.temporal_fusion(expectation, mats, previous, a_prev=self.a_prev,
                                      r_thresh=np.deg2rad(self.r_thresh_deg),
                                      p_thres=self.p_thres)  # a_t-1 E(R-bar) + a_t E(R_t)
            info = {"observed": True, "cameras_used": names,
                    "n_resampled_unique": b.info.get("n_resampled_unique", b.n),
                    "orientation_unimodal": expectation.unimodal,
                    "orientation_p_value": expectation.p_value, "fusion_case": fused.case.name,
                    "consistent_fraction": fused.consistent_fraction}
            belief = RBPFBelief(b.translations, log_w, post, b.origins, b.grid, b.origin_names,
                                fused.rotation.as_quat(), True, info, b.frame_left,
                                b.frame_right)
            belief._set_marginal(marginal)                         # estimate() reuses it
        return belief

    # -- estimate ----------------------------------------------------------------------------
    def estimate(self) -> Estimate:
        """E(T_t) (Henze-Zirkler switched) and the fused E(R_t), as ``(t, rotvec)``."""
        self._check_is_reset("estimate")
        b: RBPFBelief = self.belief_
        tr = K.translation_expectation(b.translations, b.weights, alpha=self.normality_alpha)
        R = b.orientation()
        cov = np.zeros((6, 6))
        cov[:3, :3] = b.translation_cov()
        cov[3:, 3:] = b.orientation_cov(R)
        info = dict(b.info)
        info.update({"translation_unimodal": tr.unimodal, "translation_p_value": tr.p_value,
                     "translation_spread_m": float(np.sqrt(np.trace(cov[:3, :3]))),
                     "orientation_spread_deg": float(np.rad2deg(np.sqrt(np.trace(cov[3:, 3:])))),
                     "widened_updates": self.n_widened_, "skipped_updates": self.n_skipped_})
        return Estimate(np.concatenate([tr.value, R.as_rotvec()]), cov,
                        float(np.sqrt(max(np.trace(cov), 0.0))), b, info)
