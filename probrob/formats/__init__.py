"""probrob.formats: the field's recording formats in and out.

* TUM RGB-D (:mod:`~probrob.formats.tum`): sequences read and written
  (:mod:`~probrob.formats.tum_export` for the arm cell and the cooperative robots), the
  arm's SLAM front end run on one (:mod:`~probrob.formats.tum_run`) with ATE / RPE as evo
  computes them (:mod:`~probrob.formats.trajectory_metrics`).
* BOP (:mod:`~probrob.formats.bop`, meshes in :mod:`~probrob.formats.ply`): tracking
  episodes written as BOP scenes (:mod:`~probrob.formats.bop_export`), a BOP scene read and
  tracked by the RBPF with a codebook rendered from the model's mesh
  (:mod:`~probrob.formats.bop_run`), ADD / ADD-S as the BOP toolkit defines them
  (:mod:`~probrob.formats.pose_error`).

* ROS 1 and ROS 2 bags (:mod:`~probrob.formats.rosbag`, through ``rosbags``): corridor and
  tracking episodes written as bags and replayed through the Scenario protocol
  (:mod:`~probrob.formats.ros_episodes`, :mod:`~probrob.formats.ros_run`).

A malformed file is a :class:`~probrob.formats.errors.FormatError`: one line naming the
file and the field or line, raised before anything is returned.
"""

from probrob.formats.errors import FormatError

__all__ = ["FormatError"]
