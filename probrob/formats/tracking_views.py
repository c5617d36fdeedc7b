"""What the tracking scenario hands the RBPF, rebuilt from recorded images: a camera's
masked grey view and the first step's translation prior (shared by the BOP and ROS
readers)."""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

__all__ = ["masked_view", "first_prior"]


def masked_view(rgb: NDArray[np.uint8], mask: NDArray[np.bool_], K: NDArray, pose: NDArray,
                name: str, min_pixels: int) -> Any:
    """The :class:`~probrob.tracking.CameraView` the tracking scenario makes of one render:
    the grey image (mean of RGB / 255) with every pixel outside ``mask`` set to 0, seeing
    the object when the mask has ``min_pixels``."""
    from probrob.tracking import CameraView

    grey = np.asarray(rgb).astype(np.float32).mean(axis=2) / 255.0
    grey[~mask] = 0.0
    return CameraView(grey, np.array(K, dtype=np.float64), np.asarray(pose, dtype=np.float64),
                      name, bool(mask.sum() >= min_pixels))


def first_prior(views: Any, masks_depths: Mapping[str, tuple], min_pixels: int) -> Any:
    """The scenario's prior: one Gaussian per camera whose mask at step 0 has
    ``min_pixels`` (its centroid and median depth + 3 cm,
    :func:`probrob.sim.tracking.detect`); None when no camera sees the object."""
    from probrob.sim.tracking.scenario import detect
    from probrob.tracking import TranslationPrior

    found = {}
    for name, (mask, depth) in masks_depths.items():
        d = detect(mask, np.nan_to_num(np.asarray(depth), nan=0.0), min_pixels)   # dtype kept
        if d is not None:
            found[name] = d
    if not found:
        return None
    return TranslationPrior.from_pixels(views, found, std_px=6.0, depth_std_m=0.05)
