"""Calibration in the recovery world: the manipulator moves the gripper camera itself.

Blessing, Lanser, Zierl, sec. 2 (Figs. 3, 4a): the calibration table is mounted on the
robot, so the arm can move the camera to K viewpoints of it on its own:

1. viewpoints around the table centre (in the arm's base frame), planned with the NOMINAL
   hand-eye transform of the design drawing and reached by the closed-form IK
   (:func:`probrob.recovery.evaluation.calibration_viewpoints`);
2. one image per viewpoint (focus at the table distance) -> ``findCirclesGrid`` ->
   ``calibrateCamera`` (:func:`probrob.recovery.calibration.calibrate_intrinsics`): K, dist
   and the table pose ``T_camera_table,k`` of every used view;
3. the flange poses ``T_base_flange,k`` (forward kinematics, known) and those table poses
   -> ``calibrateHandEye`` by all five methods
   (:func:`probrob.recovery.handeye.calibrate_hand_eye`); the method with the smallest
   residual (no ground truth needed) gives the X the robot uses afterwards.

Everything is scored against the simulator's true K, dist and X
(:func:`~probrob.recovery.calibration.score_intrinsics`,
:func:`~probrob.recovery.handeye.score_hand_eye`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from probrob.core.se3 import invert
from probrob.core.seeding import RNGLike, as_generator
from probrob.geometry.dh import forward_kinematics
from probrob.recovery.calibration import IntrinsicsResult, IntrinsicsScore, calibrate_intrinsics, score_intrinsics
from probrob.recovery.evaluation import calibration_viewpoints
from probrob.recovery.handeye import HandEyeMethod, calibrate_hand_eye, score_hand_eye
from probrob.recovery.planner import CameraSettings
from probrob.sim.recovery.world import RecoveryWorld

__all__ = ["WorldCalibration", "calibrate_in_world"]


@dataclass(frozen=True, eq=False)
class WorldCalibration:
    """Result of :func:`calibrate_in_world`.

    Attributes
    ----------
    K : ndarray of shape (3, 3)
    dist : ndarray of shape (5,)
    T_flange_camera : ndarray of shape (4, 4)
        X of the chosen hand-eye method.
    method : HandEyeMethod
        The method with the smallest rotation residual among those that succeeded.
    intrinsics : IntrinsicsResult
    intrinsics_score : IntrinsicsScore
        Against the true K, dist.
    hand_eye : dict of HandEyeMethod -> HandEyeResult
    hand_eye_scores : dict of HandEyeMethod -> HandEyeScore
        Against the true X.
    q : ndarray of shape (n_views, 6)
        The joints of the viewpoints.
    """

    K: NDArray[np.float64]
    dist: NDArray[np.float64]
    T_flange_camera: NDArray[np.float64]
    method: HandEyeMethod
    intrinsics: IntrinsicsResult
    intrinsics_score: IntrinsicsScore
    hand_eye: dict
    hand_eye_scores: dict
    q: NDArray[np.float64]

    def summary(self) -> dict:
        """JSON-ready numbers: intrinsics errors (px), hand-eye errors per method (mm, deg)."""
        s = self.intrinsics_score
        return {"focal_error_px": s.focal_error_px, "principal_point_error_px": s.principal_point_error_px,
                "mapping_error_px": s.mapping_error_px, "rms_px": self.intrinsics.rms_px,
                "n_views_used": len(self.intrinsics.used_views), "hand_eye_method": self.method.name.lower(),
                "hand_eye": {m.name.lower(): {"translation_error_mm": e.translation_error_mm,
                                              "rotation_error_deg": e.rotation_error_deg}
                             for m, e in self.hand_eye_scores.items()}}


def calibrate_in_world(world: RecoveryWorld, n_views: int = 12, rng: RNGLike = None, *,
                       distance: tuple[float, float] = (0.42, 0.52), max_tilt_deg: float = 30.0,
                       max_roll_deg: float = 25.0, aperture: float = 4.0) -> WorldCalibration:
    """Internal and hand-eye calibration with the arm moving to ``n_views`` views of the table.

    Parameters
    ----------
    world : RecoveryWorld
        Its arm and platform are moved (the joints are left at the last view).
    n_views : int
        Viewpoints K (>= 4).
    rng : int, SeedSequence or Generator
        Viewpoints and sensor noise.
    distance, max_tilt_deg, max_roll_deg
        Of the viewpoints (see :func:`~probrob.recovery.evaluation.calibration_viewpoints`).
    aperture : float
        f-number of the calibration images (focus at each view's table distance).

    Raises
    ------
    ValueError
        Too few views, or the grid found in fewer than 4 of them.
    """
    if int(n_views) != n_views or n_views < 4:
        raise ValueError(f"n_views: expected an integer >= 4, got {n_views!r}")
    gen = as_generator(rng)
    T_arm = world.T_world_arm
    table_c = world.T_world_table @ np.append(world.grid.object_points.mean(axis=0), 1.0)
    centre_arm = (invert(T_arm) @ table_c)[:3]
    home = np.array([np.arctan2(centre_arm[1], centre_arm[0]), 0.25, 0.1, 0.0, 1.2, 0.0])
    q = calibration_viewpoints(int(n_views), world.T_flange_camera_nominal, centre_arm, dh=world.dh, home_q=home,
                               distance=distance, max_tilt_deg=max_tilt_deg, max_roll_deg=max_roll_deg, rng=gen)
    images, flanges = [], []
    for qk in q:
        world.set_joints(qk)
        d = float(np.linalg.norm(world.T_world_flange[:3, 3] - table_c[:3]))
        im = world.render(CameraSettings(exposure=1.0, aperture=aperture, focus=d), rng=gen)
        images.append(im.image)
        flanges.append(forward_kinematics(world.dh, qk))            # T_base_flange, known
    intr = calibrate_intrinsics(images, world.grid, min_views=4)
    used = list(intr.used_views)
    A = np.stack(flanges)[used]
    results = {m: calibrate_hand_eye(A, intr.T_camera_table, m) for m in HandEyeMethod}
    ok = [m for m, r in results.items() if r.ok] or list(results)
    best = min(ok, key=lambda m: (results[m].rotation_residual_deg, results[m].translation_residual_mm))
    scores = {m: score_hand_eye(r.T_flange_camera, world.T_flange_camera) for m, r in results.items()}
    return WorldCalibration(K=intr.K, dist=intr.dist, T_flange_camera=results[best].T_flange_camera, method=best,
                            intrinsics=intr,
                            intrinsics_score=score_intrinsics(intr.K, intr.dist, world.lens.K, world.lens.dist,
                                                              world.lens.image_size),
                            hand_eye=results, hand_eye_scores=scores, q=q)
