"""A fake perception for the recovery loop: real images and real localisation, faults that
depend on the request (each disappears under the right operator)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probrob.core.se3 import invert
from probrob.geometry.camera import project_from_pose
from probrob.recovery.camera import look_at
from probrob.recovery.indicators import IndicatorContext
from probrob.recovery.observations import ImageObservation, observe
from probrob.recovery.planner import Observation, PerceptionRequest
from probrob.recovery.recognition import ViewModel
from probrob.recovery.render import add_noise, add_occluder, add_reflection, blur, render_model, scale_contrast

K = np.array([[800.0, 0.0, 322.0], [0.0, 805.0, 238.0], [0.0, 0.0, 1.0]])
SIZE = (640, 480)
TRUE_FOCUS = 0.7
#: camera positions around the object (object frame), one per viewpoint
EYES = np.array([[0.35, 0.2, 0.45], [0.2, -0.35, 0.45], [-0.3, 0.3, 0.4], [-0.1, -0.4, 0.5]])


@dataclass
class FakePerception:
    """Faults: ``reflection_views`` / ``occluded_views`` / ``wrong_part_views`` (viewpoints
    where the fault appears), ``blur_gain`` (sigma = gain |focus - 0.7|), ``contrast_gain``
    (image contrast = min(1, contrast_gain * exposure)), ``black_below`` (exposure below
    which the image is black), ``broken`` (NaN images)."""

    view_model: ViewModel
    reflection_views: tuple[int, ...] = ()
    occluded_views: tuple[int, ...] = ()
    wrong_part_views: tuple[int, ...] = ()
    blur_gain: float = 0.0
    contrast_gain: float = 1e9
    black_below: float = 0.0
    broken: bool = False
    raises: bool = False
    seed: int = 0
    eyes: tuple = tuple(map(tuple, EYES))
    calls: int = 0

    def pose(self, viewpoint: int) -> np.ndarray:
        m = self.view_model.model
        return invert(look_at(m.centre + np.asarray(self.eyes[viewpoint % len(self.eyes)]), m.centre, up=(0, 0, 1)))

    def capture(self, request: PerceptionRequest) -> ImageObservation:
        self.calls += 1
        if self.raises:
            raise RuntimeError("camera unplugged")
        m = self.view_model.model
        v = request.viewpoint
        T_expected = self.pose(v)
        T = T_expected.copy()
        if v in self.wrong_part_views:
            T[:3, 3] += [0.16, 0.0, 0.0]                       # the object is elsewhere
        uv, _ = project_from_pose(T_expected, K, m.vertices)
        lo, hi = uv.min(0) - 25, uv.max(0) + 25
        ctx = IndicatorContext(SIZE, (int(lo[0]), int(lo[1]), int(hi[0] - lo[0]), int(hi[1] - lo[1])),
                               float(T_expected[2, 3]))
        rng = np.random.default_rng(self.seed + 1000 * v + self.calls)
        img = render_model(m, T, K, SIZE)
        centre = project_from_pose(T, K, m.centre[None])[0][0]
        if v in self.reflection_views:
            img = add_reflection(img, centre + [10, -8], 24.0)
        if v in self.occluded_views:
            img = add_occluder(img, (int(centre[0]) - 80, int(centre[1]) - 120, 160, 125))
        img = blur(img, self.blur_gain * abs(request.camera.focus - TRUE_FOCUS))
        img = scale_contrast(img, min(1.0, self.contrast_gain * request.camera.exposure))
        if request.camera.exposure < self.black_below:
            img = (img * 0.02).astype(np.uint8)
        img = add_noise(img, 1.5, rng)
        if self.broken:
            img = np.full((480, 640), np.nan)
        extra = ()
        if request.motion_stereo:
            T2 = self.pose(v + 1)
            extra = ((T2 @ invert(T), render_model(m, T2 @ invert(T_expected) @ T, K, SIZE)),)
        self.truth = T
        return ImageObservation(img, K, ctx, request, invert(T_expected), extra)

    def __call__(self, request: PerceptionRequest) -> Observation:
        return observe(self.capture(request), self.view_model)
