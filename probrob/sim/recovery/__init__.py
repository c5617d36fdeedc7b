"""The vision fault recovery lecture in PyBullet (Blessing, Lanser & Zierl).

* :mod:`~probrob.sim.recovery.world`: :class:`RecoveryWorld`, the mobile manipulator's cell
  (its ``[recovery]`` table: :mod:`~probrob.sim.recovery.config`; run-time assets:
  :mod:`~probrob.sim.recovery.assets`);
* :mod:`~probrob.sim.recovery.camera`: the CCD camera model (specular, distortion,
  defocus, exposure, noise);
* :mod:`~probrob.sim.recovery.calibration`: calibrating the camera and the hand-eye
  transform in the world;
* :mod:`~probrob.sim.recovery.perception`: the recovery loop's perception over the world,
  and :func:`make_perception_factory` / :func:`calibration_scores`, which
  ``probrob compare recovery`` calls.
"""

from probrob.sim.recovery.calibration import WorldCalibration, calibrate_in_world
from probrob.sim.recovery.perception import (EpisodeConfig, RecoveryEpisode, SimPerceptionFactory,
                                             SimRecoveryPerception, calibration_scores,
                                             close_perception_factories, make_episode,
                                             make_perception_factory)
from probrob.sim.recovery.world import RecoveryWorld, SimImage

__all__ = ["RecoveryWorld", "SimImage", "WorldCalibration", "calibrate_in_world", "EpisodeConfig",
           "RecoveryEpisode", "make_episode", "SimRecoveryPerception", "SimPerceptionFactory",
           "make_perception_factory", "close_perception_factories", "calibration_scores"]
