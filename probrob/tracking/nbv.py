"""Next-best view as a Policy: the camera move with the lowest expected posterior entropy.

Blessing, Lanser and Zierl ("Vision-based handling with a mobile robot", sec.
"Error-Handling") move the camera in the hand to clear a fault or to make a pose more
accurate; here the move is chosen on the belief of the multi-view RBPF (Naik et al.): of
the candidate moves, the one whose expected posterior entropy
(:func:`~probrob.tracking.expected_entropy.expected_entropy`; the entropies in
:mod:`probrob.tracking.entropy`) is lowest. :class:`NextBestView` is a
:class:`~probrob.core.policy.Policy`, ``propose(belief) -> ViewChoice``, and so are the
comparison's baselines: :class:`StayPolicy` (look again from where the camera is),
:class:`FixedMovePolicy` (a move chosen beforehand by its description, e.g. an orbit of 30
degrees) and :class:`RandomMovePolicy` (a seeded random move).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from probrob.core.estimator import Estimator
from probrob.core.policy import Policy
from probrob.tracking.belief import RBPFBelief
from probrob.tracking.entropy import TRANSLATION_RESOLUTION_M, BeliefEntropy, belief_entropy
from probrob.tracking.expected_entropy import ExpectedEntropy, ObservationModel, expected_entropy
from probrob.tracking.observations import CameraMotion

__all__ = ["ViewCandidate", "FIXED_MOVE", "CLOSER_MOVE", "ViewScore", "NBVDecision", "ViewChoice", "change_frame", "clone_filter",
           "find_candidate", "NextBestView", "StayPolicy", "FixedMovePolicy", "RandomMovePolicy"]

#: The fixed move of the comparison: an orbit of 30 degrees about the estimated object
#: (the ``params`` of a candidate of ``probrob.sim.tracking.nbv.orbit_candidates``).
FIXED_MOVE = {"azimuth_deg": 30.0, "elevation_deg": 0.0, "distance_scale": 1.0}
#: A second fixed move: straight towards the estimated object, to three quarters the distance.
CLOSER_MOVE = {"azimuth_deg": 0.0, "elevation_deg": 0.0, "distance_scale": 0.75}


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


@dataclass(frozen=True, eq=False)
class ViewChoice:
    """A policy's camera move: the candidate's index, the candidate, and the scores behind
    the choice (:class:`NextBestView`; None for a baseline that scores nothing)."""

    index: int
    candidate: ViewCandidate
    decision: NBVDecision | None = None


def _is_stay(c: ViewCandidate) -> bool:
    return bool(np.allclose(c.pose, np.eye(4), rtol=0.0, atol=1e-12))


def find_candidate(candidates: Sequence[ViewCandidate], params: Mapping[str, float]) -> int:
    """Index of the first candidate whose ``params`` match ``params`` (``np.isclose``)."""
    matches = [k for k, c in enumerate(candidates)
               if c.params is not None and all(np.isclose(c.params.get(key, np.nan), v) for key, v in params.items())]
    if not matches:
        raise ValueError(f"params: no candidate with {dict(params)}")
    return matches[0]


class _CandidatePolicy(Policy):
    """A choice among fixed candidate moves of an RBPF's robot camera."""

    action_type = ViewChoice

    def __init__(self, candidates: Sequence[ViewCandidate]):
        self.candidates = candidates

    def _reset(self, rng: np.random.Generator) -> None:
        out = list(self.candidates)
        if not out or not all(isinstance(c, ViewCandidate) for c in out):
            raise ValueError("candidates: expected a non-empty sequence of ViewCandidate")
        for k, c in enumerate(out):
            T = np.asarray(c.pose, dtype=np.float64)
            if T.shape != (4, 4) or not np.all(np.isfinite(T)) or \
                    not np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-6):
                raise ValueError(f"candidates[{k}].pose: expected a rigid 4x4 transform")
        self.candidates_ = tuple(out)

    @staticmethod
    def _check_belief(belief: Any) -> RBPFBelief:
        if not isinstance(belief, RBPFBelief):
            raise ValueError(f"belief: expected an RBPFBelief, got {type(belief).__name__}")
        return belief

    def _choice(self, index: int, decision: NBVDecision | None = None) -> ViewChoice:
        return ViewChoice(int(index), self.candidates_[index], decision)


class NextBestView(_CandidatePolicy):
    """Choose the candidate move whose expected posterior entropy is lowest.

    Parameters
    ----------
    estimator : MultiViewRBPF
        The (reset) filter whose belief is planned on: its ``codebook``,
        ``likelihood_sigma`` and ``crop_size_m`` are the observation model, and with
        ``predict`` a copy of it predicts the belief.
    candidates : sequence of ViewCandidate
        The moves to choose from (``pose`` = ``T^{cr}_{v}``).
    n_hypotheses : int
        S per candidate (the same draws for every candidate: common random numbers).
    embedding_noise_std, crop_offset_scale, crop_zoom_scale : float
        The :class:`~probrob.tracking.expected_entropy.ObservationModel`'s sigma, rho and rho_z.
    translation_resolution_m : float
        delta of the translation entropy.
    predict : bool
        Predict the belief first with a copy of the filter (the resampling, motion noise and
        histogram blur the real step adds; once, with no motion, then :func:`change_frame`
        into each candidate's frame: the same as predicting through each move, since the
        noise is isotropic), else score the views on the belief as it is. The copy draws
        from a copy of the filter's generator: the draws the filter's own next step will
        make (common random numbers between the plan and its execution).
    support_mass : float
        Sum over the bins holding this much of the (predicted) marginal only (1: all bins).

    Notes
    -----
    ``propose`` draws one seed from ``rng_`` for the hypotheses of all candidates.
    """

    def __init__(self, estimator: Estimator, candidates: Sequence[ViewCandidate], n_hypotheses: int = 32, *,
                 embedding_noise_std: float = 0.06, crop_offset_scale: float = 0.25,
                 crop_zoom_scale: float | None = None,
                 translation_resolution_m: float = TRANSLATION_RESOLUTION_M, predict: bool = True,
                 support_mass: float = 0.999):
        self.estimator = estimator
        self.candidates = candidates
        self.n_hypotheses = n_hypotheses
        self.embedding_noise_std = embedding_noise_std
        self.crop_offset_scale = crop_offset_scale
        self.crop_zoom_scale = crop_zoom_scale
        self.translation_resolution_m = translation_resolution_m
        self.predict = predict
        self.support_mass = support_mass

    def _reset(self, rng: np.random.Generator) -> None:
        super()._reset(rng)
        self.model_ = ObservationModel.from_filter(self.estimator, embedding_noise_std=self.embedding_noise_std,
                                                   crop_offset_scale=self.crop_offset_scale,
                                                   crop_zoom_scale=self.crop_zoom_scale)

    def score(self, belief: RBPFBelief) -> NBVDecision:
        """Every candidate's expected posterior entropy on ``belief`` (not changed)."""
        self._check_is_reset("score")
        b0 = self._check_belief(belief)
        codebook = self.estimator.codebook
        codebook.check_matches(grid=b0.grid)
        seed = int(self.rng_.integers(1 << 62))
        res = self.translation_resolution_m
        before = belief_entropy(b0, resolution_m=res)
        if self.predict:
            f = clone_filter(self.estimator)
            f.belief_ = b0                                        # the belief to plan on
            predicted = f.predict(CameraMotion(np.eye(4))).belief_      # resample, noise, blur
        scores = []
        for c in self.candidates_:
            pose = np.asarray(c.pose, dtype=np.float64)
            if self.predict:
                b, view = change_frame(predicted, np.linalg.inv(pose)), np.eye(4)   # T^v_cr
            else:
                b, view = b0, pose
            e = expected_entropy(b, codebook, view, self.model_, n_hypotheses=self.n_hypotheses,
                                 rng=seed, resolution_m=res, support_mass=self.support_mass)
            scores.append(ViewScore(c.name, e.mean, belief_entropy(b, resolution_m=res), e))
        best = int(np.argmin([s.expected.total for s in scores]))
        return NBVDecision(best, tuple(scores), before)

    def _propose(self, belief: Any) -> ViewChoice:
        d = self.score(belief)
        return self._choice(d.best, d)


class StayPolicy(_CandidatePolicy):
    """No move: the first candidate whose pose is the identity (look again from here)."""

    def _reset(self, rng: np.random.Generator) -> None:
        super()._reset(rng)
        stay = [k for k, c in enumerate(self.candidates_) if _is_stay(c)]
        if not stay:
            raise ValueError("candidates: expected one whose pose is the identity (stay)")
        self.index_ = stay[0]

    def _propose(self, belief: Any) -> ViewChoice:
        self._check_belief(belief)
        return self._choice(self.index_)


class FixedMovePolicy(_CandidatePolicy):
    """A move chosen beforehand, by its description (:func:`find_candidate`).

    Parameters
    ----------
    candidates : sequence of ViewCandidate
    move : mapping of str to float
        The candidate's ``params`` to look for, e.g. ``{"azimuth_deg": 30.0,
        "elevation_deg": 0.0, "distance_scale": 1.0}``.
    """

    def __init__(self, candidates: Sequence[ViewCandidate], move: Mapping[str, float]):
        self.candidates = candidates
        self.move = move

    def _reset(self, rng: np.random.Generator) -> None:
        super()._reset(rng)
        self.index_ = find_candidate(self.candidates_, self.move)

    def _propose(self, belief: Any) -> ViewChoice:
        self._check_belief(belief)
        return self._choice(self.index_)


class RandomMovePolicy(_CandidatePolicy):
    """A random move: one of the candidates that move the camera, uniformly (one draw)."""

    def _reset(self, rng: np.random.Generator) -> None:
        super()._reset(rng)
        self.moves_ = tuple(k for k, c in enumerate(self.candidates_) if not _is_stay(c))
        if not self.moves_:
            raise ValueError("candidates: expected at least one that moves the camera")

    def _propose(self, belief: Any) -> ViewChoice:
        self._check_belief(belief)
        return self._choice(self.moves_[int(self.rng_.integers(len(self.moves_)))])
