"""probrob.geometry: the maths two or more lectures share, below the capability packages.

* The pinhole camera (:mod:`~probrob.geometry.camera`): one intrinsics check, projection and
  pixel rays.

numpy and scipy only (and :mod:`probrob.core`): no OpenCV, no pybullet, no matplotlib. A
capability package imports this layer, never another capability package.
"""

from probrob.geometry.camera import (check_camera_matrix, intrinsics_parts, pixel_rays, project,
                                     project_from_pose)

__all__ = ["check_camera_matrix", "intrinsics_parts", "project", "project_from_pose", "pixel_rays"]
