"""Recognition and localisation of one image: lines -> hypotheses -> verified, refined pose.

The pipeline of Blessing, Lanser, Zierl, sec. 2: extract the image lines, build the ranked
hypotheses, and verify them in rank order (starting at ``first_hypothesis``, which the
NEXT_HYPOTHESIS recovery operator advances; ``n_verify`` of them, then on, up to
``max_verify``, until one verifies with ``good_matched_fraction`` of the model matched, which
then joins them): a
hypothesis is verified when its refined pose
maps at least ``min_matched_fraction`` of the visible model edge length onto image lines
with an RMS line distance of at most ``max_rms_px``. Of the verified ones the best
(largest matched fraction, then smallest RMS) is returned. Never raises on a bad image: the
status says what went wrong.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.geometry.camera import check_camera_matrix
from probrob.recovery.images import check_image
from probrob.recovery.lines import Preprocessing, extract_lines
from probrob.recovery.models import face_flips
from probrob.recovery.pose import PoseResult, refine_pose
from probrob.recovery.regions import region_fit
from probrob.recovery.recognition import Hypothesis, Interpretation, ViewModel, generate_hypotheses

__all__ = ["LocalisationStatus", "Localisation", "localise"]


def _score(p: PoseResult) -> float:
    return p.matched_fraction + p.explained_fraction + sum(p.extra_matched_fractions)


class LocalisationStatus(Enum):
    OK = "ok"
    UNCALIBRATED = "camera not calibrated"
    BAD_IMAGE = "bad image"
    TOO_FEW_LINES = "too few image lines"
    NO_HYPOTHESIS = "no hypothesis"
    NOT_VERIFIED = "no hypothesis verified"


@dataclass(frozen=True)
class Localisation:
    """Result of :func:`localise`.

    Attributes
    ----------
    status : LocalisationStatus
    message : str
    lines : ndarray of shape (n, 2, 2)
        Extracted image lines (pixels).
    hypotheses : tuple of Hypothesis
        Ranked, best first.
    chosen : int
        Index of the verified hypothesis (-1 if none).
    pose : PoseResult or None
        The refined pose of the chosen hypothesis (or of the best tried one if none verified).
    rival : PoseResult or None
        The best other verified pose that differs from the chosen one by more than
        ``rival_adds_mm`` (mean closest-vertex distance, so symmetric equivalents are not
        rivals): an ambiguous interpretation.
    """

    status: LocalisationStatus
    message: str
    lines: NDArray[np.float64]
    hypotheses: tuple[Hypothesis, ...]
    chosen: int
    pose: PoseResult | None
    rival: PoseResult | None = None

    @property
    def score(self) -> float:
        """matched + explained fraction (+ the extra images' matched fractions) of the pose."""
        return 0.0 if self.pose is None else _score(self.pose)

    @property
    def ok(self) -> bool:
        return self.status is LocalisationStatus.OK

    @property
    def T_camera_object(self) -> NDArray[np.float64] | None:
        return None if self.pose is None else self.pose.T_camera_object


def localise(image, K: ArrayLike, view_model: ViewModel, *, preprocessing: Preprocessing = Preprocessing(),
             interpretation: Interpretation = Interpretation(), first_hypothesis: int = 0, n_verify: int = 3,
             max_verify: int = 8, good_matched_fraction: float = 0.9, min_matched_fraction: float = 0.6, max_rms_px: float = 1.5, min_explained_fraction: float = 0.6,
             rival_adds_mm: float = 5.0, extra_views=(), check_flips: bool = True,
             region_tie: float | None = 50.0, up: ArrayLike | None = None,
             max_tilt_deg: float = 8.0) -> Localisation:
    """Recognise and localise ``view_model``'s object in ``image`` (see the module docstring).

    ``K=None`` (a camera that was never calibrated) gives status UNCALIBRATED; an invalid
    matrix raises ``ValueError``. The image must be undistorted (or its lines, see
    :func:`probrob.recovery.lines.undistort_lines`).

    ``n_verify`` hypotheses are refined and verified in rank order from ``first_hypothesis``;
    when none of them verifies with a matched fraction of at least ``good_matched_fraction``,
    the following ones too, up to ``max_verify`` in all, until one does, and only that one
    joins the candidates.

    ``extra_views`` are ``(T_ci_c1, image_i)`` pairs for motion stereo: the lines of every
    further image join the refinement of each hypothesis.

    ``check_flips``: also refine the half-turned partners ``T F`` of the best candidate
    (:func:`probrob.recovery.models.face_flips`) and let them compete; a partner that
    verifies nearly as well becomes the rival (the ambiguity indicator's case).

    ``region_tie``: when several poses verify, :func:`probrob.recovery.regions.region_fit`
    compares their predicted face regions with the image's grey values; only those within
    ``region_tie`` (twice the log-likelihood ratio) of the best stay candidates and rivals,
    the others are ruled out. ``None``: lines only.

    ``up``: the normal of the plane the part rests on, in the camera frame (the robot
    guiding system knows it from the arm's pose), for the paper's a-priori knowledge of the
    ground plane: a pose whose object z axis is more than ``max_tilt_deg`` from ``up`` is
    implausible and not verified (nor a rival). This fixes two angular degrees of freedom
    and decides the wedge's face flips from one image, but tilted parts can no longer be
    localised; ``None`` (the default) allows any orientation.
    """
    empty = np.zeros((0, 2, 2))
    if K is None:
        return Localisation(LocalisationStatus.UNCALIBRATED, "camera not calibrated: no K", empty, (), -1, None)
    K = check_camera_matrix(K)
    if up is not None:
        up = np.asarray(up, np.float64).ravel()
        if up.shape != (3,) or not (np.all(np.isfinite(up)) and np.linalg.norm(up) > 0):
            raise ValueError(f"up: expected a finite non-zero 3-vector, got {up}")
        up = up / np.linalg.norm(up)
    cos_tilt = np.cos(np.radians(max_tilt_deg))
    chk = check_image(image)
    if not chk.ok:
        return Localisation(LocalisationStatus.BAD_IMAGE, chk.message, empty, (), -1, None)
    lines = extract_lines(image, preprocessing)
    if len(lines) < 3:
        return Localisation(LocalisationStatus.TOO_FEW_LINES, f"{len(lines)} image lines", lines, (), -1, None)
    hyps = generate_hypotheses(lines, K, view_model, interpretation)
    if len(hyps) <= first_hypothesis:
        return Localisation(LocalisationStatus.NO_HYPOTHESIS,
                            f"{len(hyps)} hypotheses, asked for number {first_hypothesis + 1}", lines, hyps, -1, None)
    others = []
    for T_ci_c1, im in extra_views:
        if check_image(im).ok:
            others.append((T_ci_c1, extract_lines(im, preprocessing)))
    def upright(p: PoseResult) -> bool:
        return up is None or float(p.T_camera_object[:3, 2] @ up) >= cos_tilt

    def passes(p: PoseResult) -> bool:
        return (upright(p) and p.success and p.matched_fraction >= min_matched_fraction and p.rms_px <= max_rms_px
                and p.explained_fraction >= min_explained_fraction
                and all(f >= min_matched_fraction for f in p.extra_matched_fractions))

    def good(p: PoseResult) -> bool:
        return passes(p) and p.matched_fraction >= good_matched_fraction

    # the first n_verify in rank order; then on, up to max_verify, while no verified pose
    # explains good_matched_fraction of the model (a rough pose from a view with another
    # thin side face refines into a local minimum that still verifies, at 0.7). Of those
    # further ones only a good one joins: when none is, the result is that of the first
    # n_verify (the best attempt the indicators see does not change)
    first = min(len(hyps), first_hypothesis + max(1, int(n_verify)))
    tried = [(k, refine_pose(view_model.model, lines, K, hyps[k].T_camera_object, extra_views=others))
             for k in range(first_hypothesis, first)]
    if not any(good(p) for _, p in tried):
        for k in range(first, min(len(hyps), first_hypothesis + int(max_verify))):
            p = refine_pose(view_model.model, lines, K, hyps[k].T_camera_object, extra_views=others)
            if good(p):
                tried.append((k, p))
                break

    # the face flips of the best candidate are verified against the same edges (a wedge seen
    # along its slope's normal fits the image nearly as well turned by 180 deg about it)
    flips = face_flips(view_model.model) if check_flips else np.zeros((0, 4, 4))
    good = [kp for kp in tried if passes(kp[1])] or [kp for kp in tried if kp[1].success]
    if len(flips) and good:
        k0, p0 = max(good, key=_rank)
        tried += [(k0, refine_pose(view_model.model, lines, K, p0.T_camera_object @ F, extra_views=others))
                  for F in flips]
    ok = [passes(p) for _, p in tried]
    rival_pool = [i for i, v in enumerate(ok) if v]
    if region_tie is not None:
        # the grey regions decide between poses the lines cannot tell apart (regions.py)
        pool = [i for i, (_, p) in enumerate(tried) if p.success and upright(p)]
        if len(pool) > 1 and any(ok[i] for i in pool):
            ev = _region_evidence(image, extra_views, view_model.model, K, [tried[i][1].T_camera_object for i in pool])
            rival_pool = [i for i, e in zip(pool, ev) if e <= region_tie]
            if not any(ok[i] for i in rival_pool):
                k, p = tried[rival_pool[0] if rival_pool else pool[int(np.argmin(ev))]]
                return Localisation(LocalisationStatus.NOT_VERIFIED, "the image regions contradict every "
                                    "verified pose", lines, hyps, -1, p)
            ok = [v and i in rival_pool for i, v in enumerate(ok)]
    if not any(ok):
        k, p = max(tried, key=lambda kp: (kp[1].matched_fraction, -kp[1].rms_px))
        return Localisation(LocalisationStatus.NOT_VERIFIED,
                            f"best matched fraction {p.matched_fraction:.2f}, rms {p.rms_px:.2f} px",
                            lines, hyps, -1, p)
    k, p = max((kp for kp, v in zip(tried, ok) if v), key=_rank)
    rivals = [tried[i][1] for i in rival_pool
              if _adds(view_model.model, tried[i][1].T_camera_object, p.T_camera_object) > rival_adds_mm]
    rival = max(rivals, key=_score) if rivals else None
    return Localisation(LocalisationStatus.OK, "ok", lines, hyps, k, p, rival)


def _rank(kp) -> tuple[float, float]:
    """Order of candidates: line score (to 2 decimals), then the smaller RMS."""
    return round(_score(kp[1]), 2), -kp[1].rms_px


def _region_evidence(image, extra_views, model, K, poses) -> NDArray[np.float64]:
    """Summed region evidence over the first and the extra images, 0 for the best pose."""
    total = np.zeros(len(poses))
    for T_ci_c1, im in [(np.eye(4), image), *extra_views]:
        if not check_image(im).ok:
            continue
        ev = region_fit(im, model, K, [T_ci_c1 @ T for T in poses]).evidence
        if np.any(np.isfinite(ev)):
            total += ev
    finite = np.isfinite(total)
    if not finite.any():                          # nothing in view anywhere: no evidence either way
        return np.zeros(len(poses))
    return np.where(finite, total - total[finite].min(), np.inf)


def _adds(model, Ta, Tb) -> float:
    """Mean closest-vertex distance (mm) of the model under two poses."""
    Pa = model.vertices @ Ta[:3, :3].T + Ta[:3, 3]
    Pb = model.vertices @ Tb[:3, :3].T + Tb[:3, 3]
    return float(1000 * np.linalg.norm(Pa[:, None] - Pb[None], axis=2).min(axis=1).mean())
