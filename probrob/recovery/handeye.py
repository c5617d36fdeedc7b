"""Hand-eye calibration from known manipulator moves (Blessing, Lanser, Zierl, sec. 2, Fig. 4a).

The camera sits on the flange at the unknown pose ``X = T_flange_camera`` (the paper's
``(R_C, T_C)``). For every view k the manipulator reports ``T_base_flange,k`` (forward
kinematics) and the camera sees the calibration table at ``T_camera_table,k`` (the external
parameters of :func:`probrob.recovery.calibration.calibrate_intrinsics`). The table is fixed
in the base frame, so for two views j, k

    A_jk X = X B_jk,   A_jk = T_base_flange,j^-1 T_base_flange,k,
                       B_jk = T_camera_table,j T_camera_table,k^-1,

which OpenCV's ``calibrateHandEye`` solves by five methods: Tsai-Lenz, Park-Martin and
Horaud-Dornaika (rotation first, then translation) and Andreff, Daniilidis (both at once).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from probrob.core.se3 import check_rigid, compose, invert, make_transform
from probrob.core.seeding import RNGLike, as_generator
from probrob.geometry.dh import IRB120, DHTable, forward_kinematics
from probrob.geometry.frames import perturb_pose

__all__ = ["HandEyeMethod", "HandEyeResult", "HandEyeScore", "HandEyeData", "calibrate_hand_eye", "score_hand_eye",
           "synthetic_hand_eye_data", "compare_hand_eye_methods", "hand_eye_residual"]


class HandEyeMethod(Enum):
    """The solvers of ``cv2.calibrateHandEye``."""

    TSAI = cv2.CALIB_HAND_EYE_TSAI
    PARK = cv2.CALIB_HAND_EYE_PARK
    HORAUD = cv2.CALIB_HAND_EYE_HORAUD
    ANDREFF = cv2.CALIB_HAND_EYE_ANDREFF
    DANIILIDIS = cv2.CALIB_HAND_EYE_DANIILIDIS


def _check_poses(T, name: str) -> NDArray[np.float64]:
    a = np.asarray(T, dtype=np.float64)
    if a.ndim != 3 or a.shape[1:] != (4, 4):
        raise ValueError(f"{name}: expected shape (n, 4, 4), got {a.shape}")
    return check_rigid(a, name)


@dataclass(frozen=True)
class HandEyeResult:
    """An estimated ``X = T_flange_camera`` and how well it closes ``A_jk X = X B_jk``.

    Attributes
    ----------
    T_flange_camera : ndarray of shape (4, 4)
    method : HandEyeMethod
    rotation_residual_deg, translation_residual_mm : float
        Mean over consecutive view pairs of the angle and the translation of
        ``(A_jk X)^-1 X B_jk`` (zero for perfect data).
    ok : bool
        False when the solver failed (OpenCV's Tsai-Lenz returns the identity when the
        motions rotate too little) or the residuals exceed the limits.
    """

    T_flange_camera: NDArray[np.float64]
    method: HandEyeMethod
    rotation_residual_deg: float
    translation_residual_mm: float
    ok: bool


def calibrate_hand_eye(T_base_flange: ArrayLike, T_camera_table: ArrayLike,
                       method: HandEyeMethod = HandEyeMethod.TSAI, *, max_rotation_residual_deg: float = 1.0,
                       max_translation_residual_mm: float = 10.0) -> HandEyeResult:
    """``X = T_flange_camera`` from n >= 3 views (``cv2.calibrateHandEye``).

    Parameters
    ----------
    T_base_flange : array_like of shape (n, 4, 4)
        Flange poses in the base frame (OpenCV's gripper2base).
    T_camera_table : array_like of shape (n, 4, 4)
        Table poses in the camera frame (OpenCV's target2cam).
    method : HandEyeMethod
    max_rotation_residual_deg, max_translation_residual_mm : float
        Limits of the residuals for ``ok``.

    Returns
    -------
    HandEyeResult
    """
    if not isinstance(method, HandEyeMethod):
        raise ValueError(f"method: expected a HandEyeMethod, got {method!r}")
    A = _check_poses(T_base_flange, "T_base_flange")
    B = _check_poses(T_camera_table, "T_camera_table")
    if len(A) != len(B) or len(A) < 3:
        raise ValueError(f"T_base_flange, T_camera_table: expected the same number n >= 3 of "
                         f"poses, got {len(A)} and {len(B)}")
    R, t = cv2.calibrateHandEye(list(A[:, :3, :3]), list(A[:, :3, 3:]), list(B[:, :3, :3]),
                                list(B[:, :3, 3:]), method=method.value)
    R = np.asarray(R, float)
    failed = bool(np.allclose(R, np.eye(3)) and np.allclose(t, 0.0))      # OpenCV's failure value
    X = make_transform(Rotation.from_matrix(R).as_matrix(), np.ravel(t))    # re-orthonormalised
    A_jk = compose(invert(A[:-1]), A[1:])                                   # A_j^-1 A_k
    B_jk = compose(B[:-1], invert(B[1:]))                                   # B_j B_k^-1
    E = compose(invert(compose(A_jk, X)), X, B_jk)                          # (A X)^-1 X B
    rot = float(np.degrees(Rotation.from_matrix(E[:, :3, :3]).magnitude().mean()))
    trans = float(1000 * np.linalg.norm(E[:, :3, 3], axis=1).mean())
    ok = (not failed) and rot <= max_rotation_residual_deg and trans <= max_translation_residual_mm
    return HandEyeResult(X, method, rot, trans, ok)


def hand_eye_residual(X: ArrayLike, T_base_flange: ArrayLike, T_camera_table: ArrayLike) -> NDArray[np.float64]:
    """Spread of the implied table pose ``T_base_table,k = T_base_flange,k X T_camera_table,k``.

    A consistent X gives the same table pose for every view. Returns the per-view
    translation distance (m) to their mean, shape (n,), a check that needs no ground truth.
    """
    X = check_rigid(X, "X")
    A = _check_poses(T_base_flange, "T_base_flange")
    B = _check_poses(T_camera_table, "T_camera_table")
    T_bt = compose(A, X, B)
    p = T_bt[:, :3, 3]
    return np.linalg.norm(p - p.mean(axis=0), axis=1)


@dataclass(frozen=True)
class HandEyeScore:
    """Error of an estimated ``X`` against the true one: ``E = X_true^-1 X_est``.

    Attributes
    ----------
    rotation_error_deg : float
        Angle of the rotation of E.
    translation_error_mm : float
        |t_est - t_true| in millimetres.
    """

    rotation_error_deg: float
    translation_error_mm: float


def score_hand_eye(X_est: ArrayLike, X_true: ArrayLike) -> HandEyeScore:
    """See :class:`HandEyeScore`."""
    Xe, Xt = check_rigid(X_est, "X_est"), check_rigid(X_true, "X_true")
    E = invert(Xt) @ Xe
    angle = np.degrees(Rotation.from_matrix(E[:3, :3]).magnitude())
    return HandEyeScore(rotation_error_deg=float(angle),
                        translation_error_mm=float(1000 * np.linalg.norm(Xe[:3, 3] - Xt[:3, 3])))


@dataclass(frozen=True)
class HandEyeData:
    """Synthetic hand-eye views: joints, flange poses, (noisy) table poses and the truth."""

    q: NDArray[np.float64]
    T_base_flange: NDArray[np.float64]
    T_camera_table: NDArray[np.float64]
    T_flange_camera: NDArray[np.float64]
    T_base_table: NDArray[np.float64]


#: a head-down pose of the IRB 120 in front of its base (flange about 0.37 m above the floor)
HOME_Q = np.array([0.0, 0.25, 0.1, 0.0, 1.2, 0.0])


def synthetic_hand_eye_data(n_views: int, T_flange_camera: ArrayLike, T_base_table: ArrayLike, *,
                            dh: DHTable = IRB120, home_q: ArrayLike = HOME_Q, joint_spread: float = 0.25,
                            translation_std: float = 0.0, rotation_std: float = 0.0,
                            rng: RNGLike = None) -> HandEyeData:
    """Views of a fixed table from a camera on the flange after known manipulator moves.

    The joints are ``q_k = home_q + U(-joint_spread, joint_spread)`` (rad), the flange pose
    is their forward kinematics, and the table is seen at
    ``T_camera_table,k = (T_base_flange,k X)^-1 T_base_table`` perturbed by
    ``exp(xi^)``, ``xi ~ N(0, diag(translation_std^2 I, rotation_std^2 I))`` (the error of
    the external parameters from the circle grid).
    """
    n = int(n_views)
    if n < 3:
        raise ValueError(f"n_views: expected at least 3, got {n_views}")
    X = check_rigid(T_flange_camera, "T_flange_camera")
    Tbt = check_rigid(T_base_table, "T_base_table")
    gen = as_generator(rng)
    q = np.asarray(home_q, float) + gen.uniform(-joint_spread, joint_spread, (n, dh.n_joints))
    A = forward_kinematics(dh, q)
    B = compose(invert(compose(A, X)), Tbt)
    B = np.stack([perturb_pose(b, translation_std, rotation_std, gen) for b in B])
    return HandEyeData(q=q, T_base_flange=A, T_camera_table=B, T_flange_camera=X, T_base_table=Tbt)


def compare_hand_eye_methods(data: HandEyeData,
                             methods=tuple(HandEyeMethod)) -> dict[HandEyeMethod, HandEyeScore]:
    """Score every method on the same views, ``{method: HandEyeScore}``."""
    return {m: score_hand_eye(calibrate_hand_eye(data.T_base_flange, data.T_camera_table, m).T_flange_camera,
                              data.T_flange_camera) for m in methods}
