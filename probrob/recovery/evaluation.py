"""Synthetic experiments of the pure layer: calibration chain, hand-eye methods, recognition.

These are the numbers the simulated world of the next layer must reproduce (and the
baselines ``probrob compare recovery`` reports next to its episodes):

* :func:`calibration_chain`: an IRB 120 with a camera on its flange views a fixed circle
  grid from known joint configurations; the views are rendered with lens distortion and
  noise, the internal parameters calibrated from them, and the table poses found on the way
  feed the hand-eye calibration of every method. Scored against the true K, dist and X.
* :func:`recognition_trials`: random poses of a workpiece, rendered, localised, scored.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from probrob.core.se3 import compose, invert, make_transform
from probrob.core.seeding import RNGLike, as_generator
from probrob.geometry.analytic_ik import analytic_ik
from probrob.geometry.dh import IRB120, DHTable, forward_kinematics
from probrob.recovery.calibration import (CircleGrid, IntrinsicsScore, calibrate_intrinsics, render_grid_view,
                                          score_intrinsics)
from probrob.recovery.camera import look_at
from probrob.recovery.handeye import HOME_Q, HandEyeMethod, HandEyeScore, calibrate_hand_eye, score_hand_eye
from probrob.recovery.localisation import LocalisationStatus, localise
from probrob.recovery.pose import PoseError, pose_error
from probrob.recovery.recognition import ViewModel
from probrob.recovery.render import add_noise, render_model
from probrob.recovery.views import view_pose

__all__ = ["CalibrationChainResult", "calibration_chain", "calibration_viewpoints", "DEFAULT_TABLE_CENTRE", "RecognitionTrials", "recognition_trials",
           "DEFAULT_K", "DEFAULT_DIST", "DEFAULT_X"]

DEFAULT_K = np.array([[800.0, 0.0, 322.0], [0.0, 805.0, 238.0], [0.0, 0.0, 1.0]])
DEFAULT_DIST = np.array([-0.15, 0.08, 0.001, -0.0005, 0.0])
#: camera on the flange: 4 cm off the axis, 6 cm out, looking along the flange z, turned 90 deg
DEFAULT_X = make_transform(Rotation.from_euler("xyz", [0.03, -0.05, np.pi / 2]), [0.04, -0.02, 0.06])


@dataclass(frozen=True)
class CalibrationChainResult:
    """Scores of the calibration chain.

    Attributes
    ----------
    intrinsics : IntrinsicsScore
    rms_px : float
        Reprojection RMS of the multiview calibration.
    n_views_used : int
    hand_eye : dict of HandEyeMethod -> HandEyeScore
    """

    intrinsics: IntrinsicsScore
    rms_px: float
    n_views_used: int
    hand_eye: dict[HandEyeMethod, HandEyeScore]


#: the calibration table: centre 0.4 m in front of the IRB 120, on the floor, its z axis down
#: (OpenCV's convention: the target's z points away from a camera that sees it)
DEFAULT_TABLE_CENTRE = np.array([0.4, 0.0, 0.0])


def calibration_viewpoints(n_views: int, T_flange_camera: ArrayLike, table_centre: ArrayLike, *,
                           dh: DHTable = IRB120, home_q: ArrayLike = HOME_Q, distance: tuple[float, float] = (0.45, 0.55),
                           max_tilt_deg: float = 35.0, max_roll_deg: float = 30.0, rng: RNGLike = None,
                           max_draws: int = 1000) -> NDArray[np.float64]:
    """Joint configurations from which the camera looks at the table centre.

    Camera positions ``centre + r (sin a cos b, sin a sin b, cos a)``, ``a <= max_tilt``,
    looking at the centre, rolled by ``U(-max_roll, max_roll)``; the flange pose
    ``T_base_camera X^-1`` is solved in closed form (:func:`probrob.geometry.analytic_ik`) and the
    solution nearest ``home_q`` kept. Unreachable draws are redrawn (at most ``max_draws``).

    Returns
    -------
    ndarray of shape (n_views, n_joints)
    """
    gen = as_generator(rng)
    X = np.asarray(T_flange_camera, float)
    c = np.asarray(table_centre, float)
    qs = []
    for _ in range(int(max_draws)):
        if len(qs) == n_views:
            break
        a, b = np.radians(gen.uniform(0, max_tilt_deg)), gen.uniform(0, 2 * np.pi)
        eye = c + gen.uniform(*distance) * np.array([np.sin(a) * np.cos(b), np.sin(a) * np.sin(b), np.cos(a)])
        T_bc = look_at(eye, c, up=(0.0, 1.0, 0.0)) @ make_transform(
            Rotation.from_euler("z", gen.uniform(-max_roll_deg, max_roll_deg), degrees=True))
        sols = analytic_ik(dh, T_bc @ invert(X))
        if len(sols):
            qs.append(sols[np.argmin(np.abs(sols - np.asarray(home_q)).sum(axis=1))])
    if len(qs) < n_views:
        raise ValueError(f"n_views: only {len(qs)} reachable viewpoints in {max_draws} draws")
    return np.array(qs)


def calibration_chain(n_views: int = 12, *, noise_std: float = 2.0, grid: CircleGrid = CircleGrid(),
                      K: ArrayLike = DEFAULT_K, dist: ArrayLike = DEFAULT_DIST,
                      T_flange_camera: ArrayLike = DEFAULT_X, dh: DHTable = IRB120,
                      table_centre: ArrayLike = DEFAULT_TABLE_CENTRE, image_size=(640, 480),
                      rng: RNGLike = None) -> CalibrationChainResult:
    """Internal and hand-eye calibration from rendered views after known arm moves.

    The manipulator moves to :func:`calibration_viewpoints`; each view of the fixed table
    ``T_camera_table,k = (FK(q_k) X)^-1 T_base_table`` is rendered with distortion and noise;
    :func:`calibrate_intrinsics` finds K, dist and the table poses, which with the flange
    poses FK(q_k) give X by every hand-eye method.
    """
    gen = as_generator(rng)
    X = np.asarray(T_flange_camera, float)
    c = grid.object_points.mean(axis=0)
    T_bt = make_transform(Rotation.from_euler("x", np.pi), table_centre) @ make_transform(None, -c)
    q = calibration_viewpoints(int(n_views), X, table_centre, dh=dh, rng=gen)
    A = forward_kinematics(dh, q)
    B = compose(invert(compose(A, X)), T_bt)                    # T_camera_table,k (truth)
    images = [render_grid_view(grid, b, K, dist, image_size, noise_std=noise_std, rng=gen) for b in B]
    intr = calibrate_intrinsics(images, grid)
    used = list(intr.used_views)
    he = {m: score_hand_eye(calibrate_hand_eye(A[used], intr.T_camera_table, m).T_flange_camera, X)
          for m in HandEyeMethod}
    return CalibrationChainResult(score_intrinsics(intr.K, intr.dist, K, dist, image_size), intr.rms_px,
                                  len(used), he)


@dataclass(frozen=True)
class RecognitionTrials:
    """Recognition accuracy on rendered images.

    Attributes
    ----------
    n_trials : int
    status : dict of str -> int
        Count of every :class:`LocalisationStatus` name.
    errors : tuple of PoseError
        Of the trials with a verified pose.
    success_rate : float
        Fraction of all trials with a verified pose within ``tolerance_mm`` (ADD-S, the
        mean closest-vertex distance, fair to symmetric parts).
    median_adds_mm : float
    """

    n_trials: int
    status: dict[str, int]
    errors: tuple[PoseError, ...]
    success_rate: float
    median_adds_mm: float


def recognition_trials(view_model: ViewModel, n_trials: int = 20, *, K: ArrayLike = DEFAULT_K,
                       distance: tuple[float, float] = (0.45, 0.8), noise_std: float = 2.0,
                       min_elevation_deg: float = 20.0, tolerance_mm: float = 5.0, image_size=(640, 480),
                       rng: RNGLike = None) -> RecognitionTrials:
    """Random views from the upper hemisphere (elevation >= ``min_elevation_deg``), any roll,
    the object up to 5 cm off the optical axis; render, add noise, :func:`localise`."""
    gen = as_generator(rng)
    m = view_model.model
    status: dict[str, int] = {s.name: 0 for s in LocalisationStatus}
    errors, ok = [], 0
    for _ in range(int(n_trials)):
        az = gen.uniform(0, 2 * np.pi)
        el = np.radians(gen.uniform(min_elevation_deg, 85.0))
        d = [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)]
        T = view_pose(m, d, gen.uniform(*distance), roll=gen.uniform(-np.pi, np.pi))
        T[:2, 3] += gen.uniform(-0.05, 0.05, 2)
        img = add_noise(render_model(m, T, K, image_size), noise_std, gen)
        loc = localise(img, K, view_model)
        status[loc.status.name] += 1
        if loc.ok:
            e = pose_error(loc.T_camera_object, T, m)
            errors.append(e)
            ok += e.adds_mm <= tolerance_mm
    med = float(np.median([e.adds_mm for e in errors])) if errors else float("nan")
    return RecognitionTrials(int(n_trials), status, tuple(errors), ok / max(int(n_trials), 1), med)
