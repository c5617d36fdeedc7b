"""Relative pose refinement by ICP on two depth views (Wang et al. 2015, Algorithm 1).

:class:`BidirectionalICP` is the paper's method: samples on both depth images, projective
association ("project and walk", 3x3, nearest neighbour) in both directions, bidirectional
weights and a point-to-plane Gauss-Newton update with the six motion generators.
:class:`ForwardICP` is the same with the forward direction only (samples on Z_a matched in
Z_b); :class:`~probrob.cooperative.point_to_point.PointToPointICP` replaces the update by a
Kabsch fit. All three share the loop of :class:`ProjectiveICP` (tolerance, maximum
iterations, divergence detection) and return an :class:`ICPResult`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import Enum
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.cooperative.frames import DepthFrame
from probrob.cooperative.kernels import (bidirectional_weights, free_space_violations,
                                         gauss_newton_step, point_to_plane_jacobian,
                                         point_to_plane_residuals,
                                         sample_pixels)
from probrob.cooperative.jit import fast_projective_associate
from probrob.core.se3 import check_rigid, exp_se3
from probrob.core.seeding import RNGLike, as_generator

__all__ = ["ICPReason", "ICPResult", "Correspondences", "ProjectiveICP", "BidirectionalICP",
           "ForwardICP", "associate_direction"]


class ICPReason(str, Enum):
    """Why an ICP run stopped."""

    CONVERGED = "converged"                 # the update fell below both tolerances
    MAX_ITERATIONS = "max_iterations"       # still moving after max_iterations updates
    TOO_FEW_CORRESPONDENCES = "too_few_correspondences"   # no usable overlap at some pose
    DEGENERATE = "degenerate"               # J'WJ singular: the scene does not fix all 6 DoF
    DIVERGED = "diverged"                   # moved beyond max_correction, or residual grew
    INCONSISTENT = "inconsistent"           # stopped, but the views contradict each other


@dataclass(frozen=True, eq=False)
class ICPResult:
    """Outcome of one alignment.

    Attributes
    ----------
    T : ndarray of shape (4, 4) or None
        Estimated M_ab (pose of camera b in camera a's frame). ``None`` when the run failed
        (too few correspondences, degenerate, diverged): no made-up pose. After
        ``MAX_ITERATIONS`` it is the last estimate, with ``converged`` False.
    converged : bool
    iterations : int
        Updates applied.
    rms_residual : float
        Weighted RMS residual (metres) of the last correspondences at the final pose:
        point-to-plane, or point-to-point for the Kabsch variant; NaN if there were none.
    n_correspondences : int
        Accepted correspondences of the last iteration (both directions where used).
    overlap : float
        Fraction of the last iteration's samples that found a correspondence.
    reason : ICPReason
    rms_history : tuple of float
        RMS residual before each update.
    free_space_violation : float
        At the final pose, the larger over both directions of the fraction of points the
        other camera looked through (see
        :func:`~probrob.cooperative.kernels.free_space_violations`); above
        ``max_free_space_violation`` the run is ``INCONSISTENT`` (a false minimum). NaN
        when the run stopped earlier.
    """

    T: NDArray[np.float64] | None
    converged: bool
    iterations: int
    rms_residual: float
    n_correspondences: int
    overlap: float
    reason: ICPReason
    rms_history: tuple[float, ...] = ()
    free_space_violation: float = np.nan

    def __repr__(self) -> str:
        t = "None" if self.T is None else np.array2string(self.T[:3, 3], precision=4)
        return (f"ICPResult(reason={self.reason.value}, iterations={self.iterations}, "
                f"rms_residual={self.rms_residual:.3g} m, n_correspondences="
                f"{self.n_correspondences}, overlap={self.overlap:.2f}, t={t})")


@dataclass(frozen=True, eq=False)
class Correspondences:
    """Matched pairs in one or both directions, all expressed for the model r = n.(M q - p).

    Attributes
    ----------
    p : ndarray of shape (m, 3)
        Points on Z_a (camera a's frame).
    q : ndarray of shape (m, 3)
        Points on Z_b (camera b's frame).
    n : ndarray of shape (m, 3)
        Plane normal in a's frame: n_a(p) for samples of b, R n_b(q) for samples of a.
    x : ndarray of shape (m, 3)
        The point the update moves, for the Jacobian (M q, or p for samples of a).
    w : ndarray of shape (m,)
        Weights.
    n_samples : int
        Samples drawn (the overlap denominator).
    """

    p: NDArray[np.float64]
    q: NDArray[np.float64]
    n: NDArray[np.float64]
    x: NDArray[np.float64]
    w: NDArray[np.float64]
    n_samples: int

    @property
    def size(self) -> int:
        return len(self.w)

    @staticmethod
    def concatenate(parts: list["Correspondences"]) -> "Correspondences":
        return Correspondences(*(np.concatenate([getattr(c, f) for c in parts])
                                 for f in ("p", "q", "n", "x", "w")),
                               n_samples=sum(c.n_samples for c in parts))


def _inverse(M: NDArray) -> NDArray:
    """M^-1 = [[R', -R' t], [0, 1]] of a pose the loop has kept rigid (checked once at the
    start, then only multiplied by exp(alpha.G)): :func:`~probrob.core.se3.invert`'s
    arithmetic, the same bits, without its rigidity test on every call."""
    Rt = M[:3, :3].T
    out = np.zeros((4, 4))
    out[:3, :3] = Rt
    out[:3, 3] = -np.einsum("...ij,...j->...i", Rt, M[:3, 3])
    out[3, 3] = 1.0
    return out


def associate_direction(source: DepthFrame, target: DepthFrame, T_target_source: NDArray,
                        rng: np.random.Generator, *, n_samples: int, max_distance: float,
                        max_normal_angle_deg: float, walk_steps: int,
                        associate: Callable = fast_projective_associate
                        ) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float64]]:
    """Sample ``source``, move the samples into ``target`` and match them there (steps 5-7).

    ``associate`` has the signature of
    :func:`~probrob.cooperative.kernels.projective_associate` (a student's kernel fits).

    Returns the flat source pixels, the flat target pixels (-1 if unmatched) and the
    distances (inf if unmatched), each of shape (n_samples,).
    """
    i = sample_pixels(source.valid, n_samples, rng, source.valid_pixels)
    R, t = T_target_source[:3, :3], T_target_source[:3, 3]
    x = np.take(source.vertices.reshape(-1, 3), i, axis=0) @ R.T + t     # M x, target frame
    nx = np.take(source.normals.reshape(-1, 3), i, axis=0) @ R.T
    j, d = associate(x, nx, target.vertices, target.normals, target.valid, target.K,
                     max_distance=max_distance, max_normal_angle_deg=max_normal_angle_deg,
                     walk_steps=walk_steps)
    return i, j, d


class ProjectiveICP(ABC):
    """The ICP loop; subclasses choose the correspondences and the update.

    Parameters
    ----------
    n_samples : int
        Points sampled per depth image and iteration (Algorithm 1, steps 5-6).
    max_iterations : int
    translation_tol : float
        Metres; converged when an update moves less than this ...
    rotation_tol_deg : float
        ... and rotates less than this.
    max_distance : float
        Metres; correspondences farther apart are rejected (the final threshold).
    initial_max_distance : float
        Metres; the threshold of the first iteration, halved each iteration down to
        ``max_distance`` (coarse to fine: a start rotated by a few degrees moves far points
        by more than ``max_distance``, and rejecting them all at once lets ICP slide into
        a false minimum). Convergence is only declared at the final threshold.
    max_normal_angle_deg : float
        Correspondences whose normals differ more are rejected.
    walk_steps : int
        Steps of the 3x3 walk after projecting.
    min_correspondences : int
        Fewer accepted pairs than this stops the run (``TOO_FEW_CORRESPONDENCES``).
    max_correction_m, max_correction_deg : float
        Moving farther than this from the initial pose is divergence (``DIVERGED``).
    divergence_factor : float
        The residual above ``divergence_factor * max(best residual, 1 mm)`` for three
        updates in a row is divergence.
    convergence_chi2 : float or None
        Also converged when the update is within the noise of the estimate:
        alpha' (J'WJ) alpha / s^2 < convergence_chi2 (chi-square, 6 dof; 16.8 is its 99 %
        quantile), s^2 = sum w (r - J alpha)^2 / (m - 6). Resampling every iteration makes
        the estimate jitter by about its own standard error, so without this test noisy
        data would only stop at ``max_iterations``. Only for Gauss-Newton updates.
    max_free_space_violation : float or None
        A stopped run whose final pose makes more than this fraction of one view's points
        lie in the other camera's free space (by more than ``free_space_margin`` metres) is
        reported ``INCONSISTENT`` with no pose: ICP slid into a false minimum.
    free_space_margin : float
    associate : callable or None
        The association kernel, with the signature of
        :func:`~probrob.cooperative.kernels.projective_associate`; a student's kernel can
        be plugged in here. The default is its compiled form
        (:func:`~probrob.cooperative.jit.fast_projective_associate`, the same results).
    gauss_newton_update : callable or None
        The update kernel of the point-to-plane variants, with the signature of
        :func:`~probrob.cooperative.kernels.point_to_plane_update` (the default); unused
        by the Kabsch variant.
    """

    def __init__(self, *, n_samples: int = 1500, max_iterations: int = 30,
                 translation_tol: float = 2e-4, rotation_tol_deg: float = 0.01,
                 max_distance: float = 0.1, initial_max_distance: float = 0.4,
                 max_normal_angle_deg: float = 30.0,
                 walk_steps: int = 3, min_correspondences: int = 50,
                 max_correction_m: float = 0.5, max_correction_deg: float = 30.0,
                 divergence_factor: float = 2.0, convergence_chi2: float | None = 16.8,
                 max_free_space_violation: float | None = 0.1,
                 free_space_margin: float = 0.05, associate: Callable | None = None,
                 gauss_newton_update: Callable | None = None) -> None:
        self.n_samples = n_samples
        self.max_iterations = max_iterations
        self.translation_tol = translation_tol
        self.rotation_tol_deg = rotation_tol_deg
        self.max_distance = max_distance
        self.initial_max_distance = initial_max_distance
        self.max_normal_angle_deg = max_normal_angle_deg
        self.walk_steps = walk_steps
        self.min_correspondences = min_correspondences
        self.max_correction_m = max_correction_m
        self.max_correction_deg = max_correction_deg
        self.divergence_factor = divergence_factor
        self.convergence_chi2 = convergence_chi2
        self.max_free_space_violation = max_free_space_violation
        self.free_space_margin = free_space_margin
        self.associate = associate
        self.gauss_newton_update = gauss_newton_update

    # -- what subclasses write -------------------------------------------------------------
    @abstractmethod
    def correspondences(self, frame_a: DepthFrame, frame_b: DepthFrame, M: NDArray,
                        rng: np.random.Generator, max_distance: float) -> Correspondences:
        """Pairs at the current M_ab closer than ``max_distance`` (Algorithm 1, steps 4-8)."""

    @abstractmethod
    def update(self, c: Correspondences, M: NDArray) -> NDArray | None:
        """The new M_ab from the pairs (step 9), or None if the problem is degenerate."""

    def within_noise(self, c: Correspondences, M: NDArray) -> bool:
        """Whether the update at M is within the estimate's noise (see ``convergence_chi2``)."""
        return False

    def residual_rms(self, c: Correspondences, M: NDArray) -> float:
        """Weighted RMS point-to-plane residual sqrt(sum w r^2 / sum w)."""
        r = point_to_plane_residuals(M, c.p, c.q, c.n)
        return float(np.sqrt(np.sum(c.w * r * r) / np.sum(c.w)))

    # -- helpers ---------------------------------------------------------------------------
    def _direction(self, source: DepthFrame, target: DepthFrame, T_target_source: NDArray,
                   rng: np.random.Generator, max_distance: float):
        return associate_direction(source, target, T_target_source, rng,
                                   n_samples=self.n_samples, max_distance=max_distance,
                                   max_normal_angle_deg=self.max_normal_angle_deg,
                                   walk_steps=self.walk_steps,
                                   associate=self.associate or fast_projective_associate)

    def _a_to_b(self, frame_a: DepthFrame, frame_b: DepthFrame, M: NDArray,
                rng: np.random.Generator, max_distance: float) -> Correspondences:
        """Samples S_a matched in Z_b: C_b = {q_j}, plane of b rotated into a, x = p."""
        i, j, d = self._direction(frame_a, frame_b, _inverse(M), rng, max_distance)
        ok = j >= 0
        p = np.take(frame_a.vertices.reshape(-1, 3), i[ok], axis=0)
        q = np.take(frame_b.vertices.reshape(-1, 3), j[ok], axis=0)
        n = np.take(frame_b.normals.reshape(-1, 3), j[ok], axis=0) @ M[:3, :3].T        # R n_b
        w = bidirectional_weights(d[ok], p[:, 2], q[:, 2], max_distance)
        return Correspondences(p, q, n, p, w, len(i))

    def _b_to_a(self, frame_a: DepthFrame, frame_b: DepthFrame, M: NDArray,
                rng: np.random.Generator, max_distance: float) -> Correspondences:
        """Samples S_b matched in Z_a: C_a = {p_i}, plane of a, x = M q."""
        j, i, d = self._direction(frame_b, frame_a, M, rng, max_distance)
        ok = i >= 0
        q = np.take(frame_b.vertices.reshape(-1, 3), j[ok], axis=0)
        p = np.take(frame_a.vertices.reshape(-1, 3), i[ok], axis=0)
        n = np.take(frame_a.normals.reshape(-1, 3), i[ok], axis=0)
        w = bidirectional_weights(d[ok], p[:, 2], q[:, 2], max_distance)
        return Correspondences(p, q, n, q @ M[:3, :3].T + M[:3, 3], w, len(j))

    def _check(self, frame_a, frame_b, T_init) -> NDArray:
        for name, f in (("frame_a", frame_a), ("frame_b", frame_b)):
            if not isinstance(f, DepthFrame):
                raise ValueError(f"{name}: expected a DepthFrame (DepthFrame.from_depth), got "
                                 f"{type(f).__name__}")
        if self.n_samples < 1 or self.max_iterations < 1 or self.walk_steps < 1:
            raise ValueError("n_samples/max_iterations/walk_steps: expected positive integers, "
                             f"got {self.n_samples}, {self.max_iterations}, {self.walk_steps}")
        if not (self.max_distance > 0 and self.translation_tol > 0 and self.rotation_tol_deg > 0):
            raise ValueError("max_distance/translation_tol/rotation_tol_deg: expected positive "
                             "values")
        if not self.initial_max_distance >= self.max_distance:
            raise ValueError(f"initial_max_distance: expected >= max_distance "
                             f"({self.max_distance}), got {self.initial_max_distance}")
        if self.min_correspondences < 6:
            raise ValueError(f"min_correspondences: expected at least 6 (six unknowns), got "
                             f"{self.min_correspondences}")
        return check_rigid(np.asarray(T_init, dtype=np.float64), "T_init").copy()

    @staticmethod
    def _motion(D: NDArray) -> tuple[float, float]:
        """Translation (m) and rotation angle (deg) of a transform."""
        c = np.clip((np.trace(D[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)
        return float(np.linalg.norm(D[:3, 3])), float(np.degrees(np.arccos(c)))

    # -- the loop --------------------------------------------------------------------------
    def align(self, frame_a: DepthFrame, frame_b: DepthFrame, T_init: ArrayLike,
              rng: RNGLike) -> ICPResult:
        """Refine M_ab from ``T_init`` (Algorithm 1, steps 2-10).

        Parameters
        ----------
        frame_a, frame_b : DepthFrame
            The two views Z_a, Z_b.
        T_init : array_like of shape (4, 4)
            Initial M_ab (pose of b in a's camera frame), e.g. from RANSAC.
        rng : int, SeedSequence or Generator
            Drives the sampling (required); same seed, same result.
        """
        M = self._check(frame_a, frame_b, T_init)
        T0_inv = _inverse(M)
        gen = as_generator(rng)
        history: list[float] = []
        best, rising = np.inf, 0

        def fail(reason, c=None):
            n = 0 if c is None else c.size
            return ICPResult(None, False, len(history), history[-1] if n and history else np.nan, n,
                             0.0 if c is None else n / max(c.n_samples, 1), reason,
                             tuple(history))

        for k in range(self.max_iterations):
            d_max = max(self.max_distance, self.initial_max_distance * 0.5 ** k)  # coarse-fine
            c = self.correspondences(frame_a, frame_b, M, gen, d_max)
            if c.size < self.min_correspondences or not np.sum(c.w) > 0:
                return fail(ICPReason.TOO_FEW_CORRESPONDENCES, c)
            rms = self.residual_rms(c, M)
            history.append(rms)
            M_new = self.update(c, M)
            if M_new is None or not np.all(np.isfinite(M_new)):
                return fail(ICPReason.DEGENERATE, c)
            step_t, step_r = self._motion(M_new @ _inverse(M))
            M_prev, M = M, M_new
            tot_t, tot_r = self._motion(M @ T0_inv)
            rising = rising + 1 if rms > self.divergence_factor * max(best, 1e-3) else 0
            best = min(best, rms)
            if tot_t > self.max_correction_m or tot_r > self.max_correction_deg or rising >= 3:
                return fail(ICPReason.DIVERGED, c)
            if d_max == self.max_distance and (
                    (step_t < self.translation_tol and step_r < self.rotation_tol_deg)
                    or self.within_noise(c, M_prev)):
                return self._finish(frame_a, frame_b, M, c, history, ICPReason.CONVERGED)
        return self._finish(frame_a, frame_b, M, c, history, ICPReason.MAX_ITERATIONS)

    def free_space_violation(self, frame_a: DepthFrame, frame_b: DepthFrame, M: NDArray,
                             stride: int = 4) -> float:
        """max(f_ab, f_ba): fractions of each view's points (every ``stride``-th pixel) in
        the other camera's free space at M_ab."""
        fractions = []
        for src, dst, T in ((frame_a, frame_b, _inverse(M)), (frame_b, frame_a, M)):
            sub = np.zeros(src.shape, dtype=bool)
            sub[::stride, ::stride] = True
            i = np.flatnonzero(src.valid & sub)
            x = np.take(src.vertices.reshape(-1, 3), i, axis=0) @ T[:3, :3].T + T[:3, 3]
            bad, checked = free_space_violations(x, dst.vertices, dst.valid, dst.K,
                                                 self.free_space_margin)
            fractions.append(bad.sum() / max(checked.sum(), 1))
        return float(max(fractions))

    def _finish(self, frame_a, frame_b, M, c, history, reason) -> ICPResult:
        """Statistics of the last correspondences at the final M (the last step is small)."""
        rms = self.residual_rms(c, M)
        overlap = c.size / max(c.n_samples, 1)
        violation = self.free_space_violation(frame_a, frame_b, M)
        if self.max_free_space_violation is not None and violation > self.max_free_space_violation:
            return ICPResult(None, False, len(history), rms, c.size, overlap,
                             ICPReason.INCONSISTENT, tuple(history), violation)
        M.setflags(write=False)
        return ICPResult(M, reason is ICPReason.CONVERGED, len(history), rms, c.size, overlap,
                         reason, tuple(history), violation)


class _PointToPlaneGN:
    """Step 9 as a point-to-plane Gauss-Newton update: M <- exp(sum alpha_k G_k) M.

    The loop asks for the residual, the update and the noise test at the same pair (c, M);
    r, J and alpha are computed once per pair (``_terms``), with the operations of
    :func:`~probrob.cooperative.kernels.point_to_plane_update`, so the results are the same.
    """

    def _terms(self, c: Correspondences, M: NDArray) -> dict:
        memo = getattr(self, "_terms_", None)
        if memo is not None and memo[0] is c and memo[1] is M:
            return memo[2]
        terms = {"r": point_to_plane_residuals(M, c.p, c.q, c.n)}     # r_i = n_i.(M q_i - p_i)
        self._terms_ = (c, M, terms)
        return terms

    def _step(self, c: Correspondences, M: NDArray):
        terms = self._terms(c, M)
        if "alpha" not in terms:
            terms["J"] = point_to_plane_jacobian(c.x, c.n)
            terms["alpha"] = gauss_newton_step(terms["J"], terms["r"], c.w)
        return terms["r"], terms["J"], terms["alpha"]

    def residual_rms(self, c: Correspondences, M: NDArray) -> float:
        """Weighted RMS point-to-plane residual sqrt(sum w r^2 / sum w)."""
        r = self._terms(c, M)["r"]
        return float(np.sqrt(np.sum(c.w * r * r) / np.sum(c.w)))

    def update(self, c: Correspondences, M: NDArray) -> NDArray | None:
        if self.gauss_newton_update is not None:                        # a plugged-in kernel
            return self.gauss_newton_update(M, c.p, c.q, c.n, c.x, c.w)
        alpha = self._step(c, M)[2]             # point_to_plane_update, r and J shared
        return None if alpha is None else exp_se3(alpha) @ M            # M <- exp(a.G) M

    def within_noise(self, c: Correspondences, M: NDArray) -> bool:
        """alpha' (J'WJ) alpha / s^2 < convergence_chi2 (the step is within the noise)."""
        if self.convergence_chi2 is None or c.size <= 6:
            return False
        r, J, alpha = self._step(c, M)
        if alpha is None:
            return False
        fit = r + J @ alpha                                            # r - J(-alpha)
        s2 = np.sum(c.w * fit * fit) / (c.size - 6)                    # sigma^2 estimate
        A_alpha = (J * c.w[:, None]).T @ (J @ alpha)                   # (J'WJ) alpha
        return bool(alpha @ A_alpha < self.convergence_chi2 * s2)


class BidirectionalICP(_PointToPlaneGN, ProjectiveICP):
    """The paper's refinement: both directions, bidirectional weights, point-to-plane GN.

    E(M_ab) = sum_{S_a -> C_b} w r^2 + sum_{S_b -> C_a} w r^2,  r = n . (M_ab q - p).

    References
    ----------
    X. Wang, Y. A. Şekercioğlu, T. Drummond, "Vision-Based Cooperative Pose Estimation for
    Localization in Multi-Robot Systems Equipped with RGB-D Cameras", Robotics 4(1), 2015,
    Section 3.5, Algorithm 1.

    Examples
    --------
    >>> result = BidirectionalICP().align(frame_a, frame_b, T_init, rng=0)  # doctest: +SKIP
    >>> result.T if result.converged else result.reason                     # doctest: +SKIP
    """

    def correspondences(self, frame_a, frame_b, M, rng, max_distance) -> Correspondences:
        return Correspondences.concatenate([self._a_to_b(frame_a, frame_b, M, rng, max_distance),
                                            self._b_to_a(frame_a, frame_b, M, rng, max_distance)])


class ForwardICP(_PointToPlaneGN, ProjectiveICP):
    """Baseline: the forward direction only (samples on Z_a matched in Z_b), point-to-plane GN."""

    def correspondences(self, frame_a, frame_b, M, rng, max_distance) -> Correspondences:
        return self._a_to_b(frame_a, frame_b, M, rng, max_distance)
