"""The multi-view object pose tracking lecture in PyBullet (Naik et al., ICRA 2022).

* :mod:`~probrob.sim.tracking.scenario`: :class:`TrackingScenario`, a robot camera
  approaching an object on a table while two external cameras watch;
* :mod:`~probrob.sim.tracking.codebook`: renders of an object model from every viewpoint
  of a rotation grid, the encoders and codebooks fit on them (cached on disk);
* :mod:`~probrob.sim.tracking.nbv`: camera moves for the next-best-view comparison.
"""

from probrob.sim.tracking.codebook import (DAE_AUGMENTER, DAE_FAST_OPTIONS, DAE_OPTIONS, DAE_TRAIN,
                                           PCA_AUGMENTER, EncoderKind, make_encoder, model_center,
                                           model_fingerprint, model_points, object_codebook,
                                           render_view_crops, render_body_crops, fit_pca_codebook)
from probrob.sim.tracking.scenario import (TrackingConfig, TrackingScenario, camera_look_at, detect,
                                           read_tracking_config)

__all__ = ["TrackingConfig", "TrackingScenario", "read_tracking_config", "render_view_crops",
           "object_codebook", "model_points", "model_center", "detect", "EncoderKind",
           "make_encoder", "DAE_OPTIONS", "DAE_FAST_OPTIONS", "DAE_AUGMENTER", "DAE_TRAIN",
           "camera_look_at", "model_fingerprint", "PCA_AUGMENTER", "render_body_crops",
           "fit_pca_codebook"]
