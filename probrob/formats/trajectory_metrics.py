"""Absolute and relative trajectory errors, computed as the evo package computes them.

* **Association** (evo's ``sync.associate_trajectories``, nearest time): each pose of the
  trajectory with fewer poses is paired with the nearest-in-time pose of the other within
  ``max_diff`` (default 0.01 s, evo's), poses without a partner are dropped.
* **ATE** (``evo_ape tum groundtruth.txt estimate.txt --align``): the estimate's positions
  are aligned to the reference's by the least-squares rigid motion (Umeyama, "Least-squares
  estimation of transformation parameters between two point patterns", IEEE PAMI 13(4),
  1991, eqs. 34-43, scale fixed to 1), then

      e_i = || t_ref,i - (R t_est,i + t) ||,    ATE = sqrt(mean_i e_i^2)

* **RPE** (``evo_rpe tum ... --delta 1 --delta_unit f``, translation part): for each pair of
  consecutive associated poses,

      E_i = (Q_i^-1 Q_{i+1})^-1 (P_i^-1 P_{i+1}),    e_i = || trans(E_i) ||,

  Q the reference and P the estimate (Sturm et al., "A benchmark for the evaluation of
  RGB-D SLAM systems", IROS 2012, eq. 2), RPE = sqrt(mean_i e_i^2).

Only numpy: a test holds every figure against evo's own API on the same files.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from probrob.core.se3 import invert
from probrob.formats.tum import Trajectory

__all__ = ["TrajectoryErrors", "associate_trajectories", "umeyama_alignment", "ate", "rpe",
           "trajectory_errors", "EVO_MAX_DIFF"]

#: evo's default largest time difference of an associated pose pair (s).
EVO_MAX_DIFF = 0.01


def _nearest(stamps_1: NDArray, stamps_2: NDArray, max_diff: float) -> tuple[list, list]:
    """evo's ``matching_time_indices``: for each stamp of 1 the nearest of 2 within
    ``max_diff`` (a tie goes to the earlier one); 2 must be sorted."""
    out_1, out_2 = [], []
    for i, s in enumerate(stamps_1):
        if s < stamps_2[0] - max_diff or s > stamps_2[-1] + max_diff:
            continue
        j = min(int(np.searchsorted(stamps_2, s, side="right")), len(stamps_2) - 1)
        ub = stamps_2[j] - s
        lb = s - stamps_2[j - 1] if j > 0 else np.inf
        if ub <= max_diff and ub < lb:
            best = j
        elif lb <= max_diff and lb <= ub:
            best = j - 1
        else:
            continue
        out_1.append(i)
        out_2.append(best)
    return out_1, out_2


def associate_trajectories(reference: Trajectory, estimate: Trajectory, *,
                           max_diff: float = EVO_MAX_DIFF) -> tuple[Trajectory, Trajectory]:
    """The two trajectories reduced to their associated poses, in the same order.

    Raises
    ------
    ValueError
        No pose of one is within ``max_diff`` of a pose of the other.
    """
    second_longer = len(estimate) > len(reference)
    short, long = (reference, estimate) if second_longer else (estimate, reference)
    i_short, i_long = _nearest(short.timestamps, long.timestamps, float(max_diff))
    if not i_short:
        raise ValueError(f"estimate: no timestamp within {max_diff} s of the reference's")
    short = Trajectory(short.timestamps[i_short], short.poses[i_short])
    long = Trajectory(long.timestamps[i_long], long.poses[i_long])
    return (short, long) if second_longer else (long, short)


def umeyama_alignment(x: NDArray, y: NDArray) -> tuple[NDArray, NDArray]:
    """``(R, t)`` minimising sum_i || y_i - (R x_i + t) ||^2, points as rows (n, 3).

    Umeyama (1991): mu_x, mu_y the means (eqs. 34, 35), Sigma_xy = 1/n sum (y - mu_y)(x -
    mu_x)' (eq. 38) = U D V', S = diag(1, 1, det(U) det(V)) (eq. 43), R = U S V' (eq. 40),
    t = mu_y - R mu_x (eq. 41).
    """
    x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if x.shape != y.shape or x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"x, y: expected two (n, 3) arrays of points, got {x.shape}, {y.shape}")
    mu_x, mu_y = x.mean(axis=0), y.mean(axis=0)
    cov = (y - mu_y).T @ (x - mu_x) / len(x)                           # eq. 38
    U, d, Vt = np.linalg.svd(cov)
    if np.count_nonzero(d > np.finfo(d.dtype).eps) < 2:
        raise ValueError("x: degenerate (collinear) positions, no unique alignment")
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:                       # eq. 43
        S[2, 2] = -1
    R = U @ S @ Vt                                                     # eq. 40
    return R, mu_y - R @ mu_x                                          # eq. 41


def _rms(e: NDArray) -> float:
    return float(np.sqrt(np.mean(np.square(e))))


def ate(reference: Trajectory, estimate: Trajectory) -> NDArray[np.float64]:
    """Per-pose position errors (m) after the rigid alignment; the two already associated."""
    if len(reference) != len(estimate):
        raise ValueError("estimate: expected as many poses as the reference (associate first)")
    R, t = umeyama_alignment(estimate.positions, reference.positions)
    aligned = estimate.positions @ R.T + t
    return np.linalg.norm(aligned - reference.positions, axis=1)


def rpe(reference: Trajectory, estimate: Trajectory, delta: int = 1) -> NDArray[np.float64]:
    """Per-pair translation errors (m) of the relative motions over ``delta`` poses."""
    if len(reference) != len(estimate):
        raise ValueError("estimate: expected as many poses as the reference (associate first)")
    Q, P = reference.poses, estimate.poses
    i = np.arange(0, len(Q), int(delta))
    i, j = i[:-1], i[1:]
    Q_rel = invert(Q[i]) @ Q[j]                                        # Q_i^-1 Q_j
    P_rel = invert(P[i]) @ P[j]                                        # P_i^-1 P_j
    E = invert(Q_rel) @ P_rel
    return np.linalg.norm(E[:, :3, 3], axis=1)


@dataclass(frozen=True)
class TrajectoryErrors:
    """ATE and RPE (m, RMSE as evo reports them) and how many poses / pairs they cover."""

    ate_rmse_m: float
    ate_mean_m: float
    ate_max_m: float
    rpe_rmse_m: float
    rpe_mean_m: float
    n_poses: int
    n_pairs: int

    def as_dict(self) -> dict[str, float]:
        return dict(self.__dict__)


def trajectory_errors(reference: Trajectory, estimate: Trajectory, *,
                      max_diff: float = EVO_MAX_DIFF) -> TrajectoryErrors:
    """Associate, then ATE (aligned) and RPE (delta 1 frame, translation)."""
    ref, est = associate_trajectories(reference, estimate, max_diff=max_diff)
    if len(ref) < 3:
        raise ValueError(f"estimate: expected at least 3 poses associated with the reference, "
                         f"got {len(ref)}")
    e_ate, e_rpe = ate(ref, est), rpe(ref, est)
    return TrajectoryErrors(_rms(e_ate), float(e_ate.mean()), float(e_ate.max()), _rms(e_rpe),
                            float(e_rpe.mean()), len(ref), len(e_rpe))
