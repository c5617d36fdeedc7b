"""Inputs of the multi-view filter: camera views, controls, the initial translation mixture.

Frames: the filter tracks ``T^{cr}_{o}``, the object in the *current robot camera frame*
(``cr_t``), as on the slides. A view's ``pose`` is ``T^{cr_t}_{c}``, the camera's pose in
that frame: the identity for the robot camera, ``(T^w_{cr_t})^-1 T^w_{ce}`` for a stationary
external camera (with the robot camera's pose from odometry). The control is the robot
camera's motion ``T^{cr_t}_{cr_{t-1}}`` (from odometry, noisy) and, optionally, the object's
``T^{o_{t-1}}_{o_t}``.

The dataclasses store what they are given; :func:`check_view`, :func:`check_control` and
:func:`check_prior` validate (the filter calls them before changing anything).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.se3 import check_rigid
from probrob.geometry.camera import check_camera_matrix, check_not_transposed

__all__ = ["CameraView", "MultiViewObservation", "CameraMotion", "TranslationPrior",
           "check_view", "check_observation", "check_control", "check_prior", "views_in_sight"]


@dataclass(frozen=True, eq=False)
class CameraView:
    """One camera's frame.

    Parameters
    ----------
    image : ndarray of shape (H, W) or (H, W, 3)
        Float in [0, 1] (grey or RGB, as the encoder was trained).
    intrinsics : ndarray of shape (3, 3)
        Pinhole camera matrix K.
    pose : ndarray of shape (4, 4)
        ``T^{cr_t}_{c}``: the camera in the current robot-camera frame.
    name : str
        Camera name (``"robot"``, ``"external_1"``, ...); the filter's ``cameras``
        parameter selects views by it.
    sees_object : bool
        Whether the object is in view (a detector's or the segmentation's answer).
    """

    image: Any
    intrinsics: Any
    pose: Any
    name: str = "robot"
    sees_object: bool = True


@dataclass(frozen=True, eq=False)
class MultiViewObservation:
    """The views of one time step (any number of cameras, the robot camera among them)."""

    views: tuple = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "views", tuple(self.views))


@dataclass(frozen=True, eq=False)
class CameraMotion:
    """The control of one step.

    Parameters
    ----------
    robot_motion : ndarray of shape (4, 4)
        ``T^{cr_t}_{cr_{t-1}}``, the robot camera's motion (odometry).
    object_motion : ndarray of shape (4, 4), optional
        ``T^{o_{t-1}}_{o_t}`` (identity: a static object).
    external_poses : mapping, optional
        ``{name: (T^{cr_{t-1}}_{ce}, T^{cr_t}_{ce})}`` per external camera: particles that
        originate from that camera are propagated through its chain
        (:func:`~probrob.tracking.kernels.propagate_external_camera`).
    """

    robot_motion: Any = field(default_factory=lambda: np.eye(4))
    object_motion: Any = None
    external_poses: Mapping[str, tuple] | None = None


@dataclass(frozen=True, eq=False)
class TranslationPrior:
    """The initial translation mixture, one Gaussian per camera that sees the object:

        P(T_0) = sum_i phi_i N(mu_i, Sigma_i)    (in the robot-camera frame)

    Parameters
    ----------
    means : array_like of shape (K, 3)
    covs : array_like of shape (K, 3, 3)
    weights : array_like of shape (K,), optional (uniform)
    names : tuple of str, optional
        The camera of each component (particles keep it as their origin).
    """

    means: Any
    covs: Any
    weights: Any = None
    names: tuple = ()

    @classmethod
    def from_detections(cls, centers: ArrayLike, stds_m: ArrayLike, names=()) -> "TranslationPrior":
        """One isotropic component per camera's detection (``centers`` (K, 3) in the
        robot-camera frame, ``stds_m`` (K,) metres)."""
        c = np.asarray(centers, dtype=np.float64).reshape(-1, 3)
        s = np.broadcast_to(np.asarray(stds_m, dtype=np.float64), (c.shape[0],))
        return cls(c, np.eye(3)[None] * (s ** 2)[:, None, None], None, tuple(names))

    @classmethod
    def from_pixels(cls, views, detections: Mapping[str, tuple], *, std_px: float = 5.0,
                    depth_std_m: float = 0.05) -> "TranslationPrior":
        """One component per camera that sees the object, from its detection.

        A detection ``(u, v, z)`` (pixel centre and depth guess) of camera c back-projects to
        ``t_c = z K^-1 (u, v, 1)``; the component is ``N(T^cr_c t_c, R Sigma_c R')`` with
        ``Sigma_c = diag((z std_px / f)^2, (z std_px / f)^2, depth_std_m^2)`` in camera c.

        Parameters
        ----------
        views : sequence of CameraView
        detections : mapping name -> (u, v, z)
            Views without a detection, or with ``sees_object`` False, give no component.
        """
        means, covs, names = [], [], []
        for k, view in enumerate(views):
            if view.name not in detections or not view.sees_object:
                continue
            _, K, T = check_view(view, k)
            u, v, z = (float(x) for x in detections[view.name])
            if not (np.isfinite([u, v, z]).all() and z > 0):
                raise ValueError(f"detections[{view.name!r}]: expected finite (u, v, z > 0), "
                                 f"got {(u, v, z)}")
            t_c = z * np.linalg.solve(K, [u, v, 1.0])                    # z K^-1 (u, v, 1)
            lateral = z * std_px / K[0, 0]
            S_c = np.diag([lateral ** 2, lateral ** 2, depth_std_m ** 2])
            R = T[:3, :3]
            means.append(R @ t_c + T[:3, 3])                             # T^cr_c t_c
            covs.append(R @ S_c @ R.T)
            names.append(view.name)
        if not means:
            raise ValueError("detections: no camera that sees the object has a detection")
        return cls(np.array(means), np.array(covs), None, tuple(names))


def check_view(view: Any, k: int, crop_channels: int | None = None
               ) -> tuple[NDArray[np.float32], NDArray[np.float64], NDArray[np.float64]]:
    """Validate ``views[k]``; returns ``(image, intrinsics, pose)`` as arrays."""
    if not isinstance(view, CameraView):
        raise ValueError(f"views[{k}]: expected a CameraView, got {type(view).__name__}")
    K = check_camera_matrix(view.intrinsics, f"views[{k}].intrinsics")
    if view.pose is None:
        raise ValueError(f"views[{k}].pose: missing (expected T^cr_c, a 4x4 rigid transform)")
    try:
        T = check_rigid(view.pose, f"views[{k}].pose")
    except ValueError as err:
        raise ValueError(f"views[{k}].pose: expected a rigid 4x4 transform ({err})") from None
    if T.shape != (4, 4):
        raise ValueError(f"views[{k}].pose: expected one 4x4 transform, got {T.shape}")
    img = np.asarray(view.image, dtype=np.float32) if view.image is not None else None
    if img is None or img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] != 3) \
            or min(img.shape[:2]) < 2:
        raise ValueError(f"views[{k}].image: expected an (H, W) or (H, W, 3) image, got "
                         f"{None if img is None else img.shape}")
    check_not_transposed(img.shape, K, f"views[{k}].image", f"views[{k}].intrinsics")
    if crop_channels is not None and (3 if img.ndim == 3 else 1) != crop_channels:
        raise ValueError(f"views[{k}].image: expected {crop_channels} channel(s) like the "
                         f"encoder's crops, got shape {img.shape}")
    if not np.all(np.isfinite(img)):
        raise ValueError(f"views[{k}].image: expected finite values, got NaN or inf")
    if not isinstance(view.sees_object, (bool, np.bool_)):
        raise ValueError(f"views[{k}].sees_object: expected a bool, got {view.sees_object!r}")
    return img, K, T


def check_observation(observation: Any) -> tuple:
    """The views of ``observation`` (a MultiViewObservation, a CameraView or a sequence of
    CameraViews) as a tuple; the views themselves are checked by :func:`check_view`."""
    if isinstance(observation, CameraView):
        return (observation,)
    if isinstance(observation, MultiViewObservation):
        views = observation.views
    elif isinstance(observation, (list, tuple)):
        views = tuple(observation)
    else:
        raise ValueError(f"observation: expected a MultiViewObservation, a CameraView or a "
                         f"sequence of CameraViews, got {type(observation).__name__}")
    if not views:
        raise ValueError("observation: expected at least one camera view (None means no "
                         "measurement)")
    return views


def views_in_sight(observation: Any, cameras: Any, crop_channels: int) -> list:
    """``(view, image, intrinsics, pose)`` of each view of ``observation`` that is among
    ``cameras`` (names; ``None``: any) and sees the object, every view checked first
    (:func:`check_view`)."""
    views = check_observation(observation)
    checked = [(v,) + check_view(v, k, crop_channels) for k, v in enumerate(views)]
    return [c for c in checked
            if (cameras is None or c[0].name in cameras) and bool(c[0].sees_object)]


def check_control(control: Any) -> tuple[NDArray[np.float64], NDArray[np.float64], dict]:
    """``(T^{cr_t}_{cr_{t-1}}, T^{o_{t-1}}_{o_t}, {name: (T_prev, T_now)})`` from a control
    (a CameraMotion, a 4x4 array or ``None`` for no motion)."""
    if control is None:
        return np.eye(4), np.eye(4), {}
    if not isinstance(control, CameraMotion):
        a = np.asarray(control) if not isinstance(control, str) else None
        if a is None or a.shape != (4, 4) or a.dtype.kind not in "fiu":
            raise ValueError(f"control: expected a CameraMotion or a 4x4 rigid transform "
                             f"T^cr_t_cr_t-1, got {control!r:.60}")
        control = CameraMotion(a)
    A = check_rigid(control.robot_motion, "control.robot_motion")
    B = np.eye(4) if control.object_motion is None else check_rigid(control.object_motion,
                                                                    "control.object_motion")
    if A.shape != (4, 4) or B.shape != (4, 4):
        raise ValueError("control: expected single 4x4 transforms")
    ext = {}
    for name, pair in dict(control.external_poses or {}).items():
        if not (isinstance(pair, (tuple, list)) and len(pair) == 2):
            raise ValueError(f"control.external_poses[{name!r}]: expected (T_prev, T_now)")
        ext[name] = (check_rigid(pair[0], f"control.external_poses[{name!r}][0]"),
                     check_rigid(pair[1], f"control.external_poses[{name!r}][1]"))
    return A, B, ext


def check_prior(prior: TranslationPrior) -> tuple[NDArray, NDArray, NDArray, tuple]:
    """``(means, covs, weights, names)`` of a translation prior, validated."""
    if not isinstance(prior, TranslationPrior):
        raise ValueError(f"prior: expected a TranslationPrior, got {type(prior).__name__}")
    mu = np.asarray(prior.means, dtype=np.float64)
    if mu.ndim != 2 or mu.shape[1] != 3 or mu.shape[0] == 0 or not np.all(np.isfinite(mu)):
        raise ValueError(f"prior.means: expected finite values of shape (K, 3), got {mu.shape}")
    K = mu.shape[0]
    S = np.asarray(prior.covs, dtype=np.float64)
    if S.shape != (K, 3, 3) or not np.all(np.isfinite(S)):
        raise ValueError(f"prior.covs: expected shape ({K}, 3, 3), got {S.shape}")
    if not np.allclose(S, np.swapaxes(S, 1, 2)) or np.any(np.linalg.eigvalsh(S) <= 0):
        raise ValueError("prior.covs: expected symmetric positive-definite covariances")
    w = np.full(K, 1.0 / K) if prior.weights is None else np.asarray(prior.weights, float)
    if w.shape != (K,) or np.any(~np.isfinite(w)) or np.any(w < 0) or not w.sum() > 0:
        raise ValueError(f"prior.weights: expected {K} non-negative weights with a positive sum")
    names = tuple(prior.names) if prior.names else tuple(f"camera_{i}" for i in range(K))
    if len(names) != K:
        raise ValueError(f"prior.names: expected {K} names, got {len(names)}")
    return mu, S, w / w.sum(), names
