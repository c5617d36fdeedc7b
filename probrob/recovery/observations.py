"""What a camera request gives: the image and everything known about how it was taken.

Blessing, Lanser and Zierl (Fig. 2): the robot guiding system moves the gripper camera to a
viewpoint and sets the camera; the object recognition unit gets the image. An
:class:`ImageObservation` is that image with the request it answers (camera settings,
viewpoint, processing parameters, first hypothesis), the calibrated camera matrix, the
camera pose as the robot knows it (arm kinematics and hand-eye calibration), the motion
stereo images with their known camera motions, the ground plane's normal where the robot
knows it, and the context the fault indicators compare with (expected region and distance).
Recognition runs on it afterwards (:func:`localise_observation`): inside the recovery
estimator's ``update``, or in :func:`observe` for a perception's localised view.

A :class:`Perception` takes such images: :meth:`Perception.capture` carries a request out
in the world; calling the perception also localises (the :class:`~probrob.recovery.planner.Observation`
the decision and the exercises use).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from probrob.core.se3 import check_rigid
from probrob.recovery.indicators import IndicatorContext
from probrob.recovery.localisation import Localisation, localise
from probrob.recovery.planner import Observation, PerceptionRequest
from probrob.recovery.recognition import ViewModel

__all__ = ["ImageObservation", "Perception", "localise_observation", "observe", "readonly_transform"]


@dataclass(frozen=True, eq=False)
class ImageObservation:
    """One image and how it was taken (see the module docstring).

    Attributes
    ----------
    image : array
        The (undistorted) grey image; a bad one (NaN, black, wrong size) is the indicators'
        business, not an error.
    K : ndarray of shape (3, 3) or None
        The calibrated camera matrix; None for a camera never calibrated.
    context : IndicatorContext
        Expected region and distance of the workpiece in this view.
    request : PerceptionRequest
        What was asked for: camera settings, viewpoint, motion stereo, processing, hypothesis.
    T_world_camera : ndarray of shape (4, 4)
        Where the robot puts the camera (its kinematics and hand-eye calibration, not the truth).
    extra_views : tuple of (ndarray of shape (4, 4), image)
        Motion stereo: ``(T_ci_c1, image_i)``, the known camera motion from this image's
        camera to the i-th further one, and that image.
    up : ndarray of shape (3,) or None
        The normal of the plane the part rests on, in the camera frame, where the robot
        guiding system gives it (the paper's a-priori knowledge of the ground plane).
    """

    image: object
    K: NDArray[np.float64] | None
    context: IndicatorContext
    request: PerceptionRequest
    T_world_camera: NDArray[np.float64]
    extra_views: tuple = ()
    up: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.context, IndicatorContext):
            raise ValueError(f"context: expected an IndicatorContext, got {type(self.context).__name__}")
        if not isinstance(self.request, PerceptionRequest):
            raise ValueError(f"request: expected a PerceptionRequest, got {type(self.request).__name__}")
        object.__setattr__(self, "T_world_camera", readonly_transform(self.T_world_camera, "T_world_camera"))
        views = tuple(self.extra_views)
        for i, view in enumerate(views):
            if not (isinstance(view, tuple) and len(view) == 2):
                raise ValueError(f"extra_views[{i}]: expected a (T_ci_c1, image) pair")
            check_rigid(view[0], f"extra_views[{i}][0]")
        object.__setattr__(self, "extra_views", views)


def readonly_transform(T: object, name: str) -> NDArray[np.float64]:
    """``T`` as a read-only copy of one rigid 4x4 transform, else ``ValueError`` naming ``name``."""
    out = np.array(check_rigid(T, name), dtype=np.float64)
    if out.shape != (4, 4):
        raise ValueError(f"{name}: expected one 4x4 transform, got shape {out.shape}")
    out.setflags(write=False)
    return out


def localise_observation(observation: ImageObservation, view_model: ViewModel) -> Localisation:
    """Recognition and localisation of ``view_model``'s object in the observation's image,
    with the request's preprocessing, interpretation and first hypothesis, its motion stereo
    images and ground plane (:func:`~probrob.recovery.localisation.localise`)."""
    if not isinstance(observation, ImageObservation):
        raise ValueError(f"observation: expected an ImageObservation, got {type(observation).__name__}")
    req = observation.request
    return localise(observation.image, observation.K, view_model, preprocessing=req.preprocessing,
                    interpretation=req.interpretation, first_hypothesis=req.first_hypothesis,
                    extra_views=observation.extra_views, up=observation.up)


def observe(observation: ImageObservation, view_model: ViewModel) -> Observation:
    """The localised view: the image, its localisation and its context."""
    return Observation(observation.image, localise_observation(observation, view_model), observation.context)


class Perception(Protocol):
    """The camera in the hand: takes a request out in the world and grabs the image.

    ``view_model`` is the workpiece the robot guiding system asked for. ``truth`` is the
    true ``T_camera_object`` of the last image where the world knows it (a simulation; for
    scoring only, never seen by an estimator or a policy).
    """

    view_model: ViewModel
    truth: NDArray[np.float64] | None

    def capture(self, request: PerceptionRequest) -> ImageObservation: ...

    def __call__(self, request: PerceptionRequest) -> Observation: ...
