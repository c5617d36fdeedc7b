"""Recognition and localisation of one image: lines -> hypotheses -> verified, refined pose.

The pipeline of Blessing, Lanser, Zierl, sec. 2: extract the image lines, build the ranked
hypotheses, and verify them in rank order (starting at ``first_hypothesis``, which the
NEXT_HYPOTHESIS recovery operator advances): a hypothesis is verified when its refined pose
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

from probrob.recovery.camera import check_camera_matrix
from probrob.recovery.images import check_image
from probrob.recovery.lines import Preprocessing, extract_lines
from probrob.recovery.models import face_flips
from probrob.recovery.pose import PoseResult, refine_pose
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
             min_matched_fraction: float = 0.6, max_rms_px: float = 1.5, min_explained_fraction: float = 0.6,
             rival_adds_mm: float = 5.0, extra_views=(), check_flips: bool = False) -> Localisation:
    """Recognise and localise ``view_model``'s object in ``image`` (see the module docstring).

    ``K=None`` (a camera that was never calibrated) gives status UNCALIBRATED; an invalid
    matrix raises ``ValueError``. The image must be undistorted (or its lines, see
    :func:`probrob.recovery.lines.undistort_lines`).

    ``extra_views`` are ``(T_ci_c1, image_i)`` pairs for motion stereo: the lines of every
    further image join the refinement of each hypothesis.

    ``check_flips``: also refine the half-turned partners ``T F`` of the best candidate
    (:func:`probrob.recovery.models.face_flips`) and let them compete; a partner that
    verifies nearly as well becomes the rival (the ambiguity indicator's case).
    """
    empty = np.zeros((0, 2, 2))
    if K is None:
        return Localisation(LocalisationStatus.UNCALIBRATED, "camera not calibrated: no K", empty, (), -1, None)
    K = check_camera_matrix(K)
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
    tried = []
    for k in range(first_hypothesis, min(len(hyps), first_hypothesis + max(1, int(n_verify)))):
        p = refine_pose(view_model.model, lines, K, hyps[k].T_camera_object, extra_views=others)
        tried.append((k, p))
    def passes(p: PoseResult) -> bool:
        return (p.success and p.matched_fraction >= min_matched_fraction and p.rms_px <= max_rms_px
                and p.explained_fraction >= min_explained_fraction
                and all(f >= min_matched_fraction for f in p.extra_matched_fractions))

    verified = [(k, p) for k, p in tried if passes(p)]
    # the face flips of the best candidate are verified against the same edges (a wedge seen
    # along its slope's normal fits the image nearly as well turned by 180 deg about it)
    flips = face_flips(view_model.model) if check_flips else np.zeros((0, 4, 4))
    if len(flips):
        pool = verified or [kp for kp in tried if kp[1].success]
        if pool:
            k0, p0 = max(pool, key=lambda kp: (round(_score(kp[1]), 2), -kp[1].rms_px))
            for F in flips:
                q = refine_pose(view_model.model, lines, K, p0.T_camera_object @ F, extra_views=others)
                tried.append((k0, q))
                if passes(q):
                    verified.append((k0, q))
    if not verified:
        k, p = max(tried, key=lambda kp: (kp[1].matched_fraction, -kp[1].rms_px))
        return Localisation(LocalisationStatus.NOT_VERIFIED,
                            f"best matched fraction {p.matched_fraction:.2f}, rms {p.rms_px:.2f} px",
                            lines, hyps, -1, p)
    k, p = max(verified, key=lambda kp: (round(_score(kp[1]), 2), -kp[1].rms_px))
    rivals = [q for _, q in verified if _adds(view_model.model, q.T_camera_object, p.T_camera_object) > rival_adds_mm]
    rival = max(rivals, key=_score) if rivals else None
    return Localisation(LocalisationStatus.OK, "ok", lines, hyps, k, p, rival)


def _adds(model, Ta, Tb) -> float:
    """Mean closest-vertex distance (mm) of the model under two poses."""
    Pa = model.vertices @ Ta[:3, :3].T + Ta[:3, 3]
    Pb = model.vertices @ Tb[:3, :3].T + Tb[:3, 3]
    return float(1000 * np.linalg.norm(Pa[:, None] - Pb[None], axis=2).min(axis=1).mean())
