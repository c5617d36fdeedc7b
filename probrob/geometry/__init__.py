"""probrob.geometry: the maths two or more lectures share, below the capability packages.

* Kinematics of serial arms in standard DH parameters (:mod:`~probrob.geometry.dh`): tables
  (the IRB 120, xArm 6, KUKA iiwa), forward kinematics and link frames; their geometric
  Jacobian (:mod:`~probrob.geometry.jacobian`); the closed-form IK of a spherical-wrist
  6R arm (:mod:`~probrob.geometry.analytic_ik`); a URDF of any table for the simulation
  (:mod:`~probrob.geometry.urdf`). The eye-in-hand lecture's Levenberg-Marquardt IK, its
  estimators and SLAM stay in :mod:`probrob.arm`.
* Poses moved by a fixed or random twist (:mod:`~probrob.geometry.frames`).
* The pinhole camera (:mod:`~probrob.geometry.camera`): one intrinsics check, projection
  and pixel rays.

numpy and scipy only (and :mod:`probrob.core`): no OpenCV, no pybullet, no matplotlib. A
capability package imports this layer, never another capability package.
"""

from probrob.geometry.analytic_ik import analytic_ik
from probrob.geometry.camera import (check_camera_matrix, intrinsics_parts, pixel_rays, project,
                                     project_from_pose)
from probrob.geometry.dh import (DH_TABLES, IRB120, KUKA_IIWA, XARM6, DHTable, dh_transforms,
                                 forward_kinematics, link_frames, within_limits)
from probrob.geometry.frames import offset_pose, perturb_pose
from probrob.geometry.jacobian import geometric_jacobian, jacobian_from_frames, numerical_jacobian
from probrob.geometry.urdf import dh_to_urdf

__all__ = [
    "DHTable", "IRB120", "XARM6", "KUKA_IIWA", "DH_TABLES", "dh_transforms", "forward_kinematics",
    "link_frames", "within_limits",
    "geometric_jacobian", "jacobian_from_frames", "numerical_jacobian", "analytic_ik", "dh_to_urdf",
    "offset_pose", "perturb_pose",
    "check_camera_matrix", "intrinsics_parts", "project", "project_from_pose", "pixel_rays",
]
