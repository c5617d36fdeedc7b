"""A synthetic perception with injected faults: the closed loop without a simulator.

It implements the :class:`~probrob.recovery.observations.Perception` protocol on images rendered
by :mod:`probrob.recovery.render`, with a simple camera and the paper's disturbances
(Fig. 6), each tied to the physics that clears it:

* REFLECTION: a specular highlight on the part, seen from the initial viewpoint only (it
  moves with the viewpoint), so bright that only exposure x0.25 or a move removes it;
* BLUR: the focus starts ``focus_error`` m off the object distance; defocus blur
  ``sigma = blur_per_metre |focus - d|`` pixels;
* LOW_LIGHT: scene brightness x0.3 (low contrast), DARK: x0.03 (a black image); the image
  is ``clip(brightness * exposure * render)``;
* WRONG_PART: the part lies ``wrong_part_offset`` m from where it is expected; from the
  overview viewpoints (>= 1, farther away) the expected region and the distance tolerance
  cover that uncertainty (``overview_margin``);
* OCCLUSION: an untextured occluder in front of half the part, from viewpoint 0 only.

The same scene seed gives the same images for the same requests. The PyBullet world of the
simulation layer replaces this with rendered lights, specular surfaces and occluders, and
keeps the protocol.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from probrob.core.se3 import invert, make_transform
from probrob.core.seeding import RNGLike, as_generator
from probrob.geometry.camera import project_from_pose
from probrob.recovery.camera import look_at
from probrob.recovery.indicators import FaultKind, IndicatorContext, Thresholds
from probrob.recovery.observations import ImageObservation, observe
from probrob.recovery.planner import CameraSettings, Observation, PerceptionRequest
from probrob.recovery.recognition import ViewModel
from probrob.recovery.render import add_noise, add_occluder, blur, render_model

__all__ = ["InjectedFault", "EXPECTED_FAULT", "SyntheticScene", "SyntheticPerception", "make_scene"]


class InjectedFault(Enum):
    REFLECTION = "reflection"
    BLUR = "blur"
    LOW_LIGHT = "low light"
    DARK = "dark"
    WRONG_PART = "wrong part"
    OCCLUSION = "occlusion"


#: the indicator that should fire for each injected fault
EXPECTED_FAULT = {InjectedFault.REFLECTION: FaultKind.REFLECTION, InjectedFault.BLUR: FaultKind.BLUR,
                  InjectedFault.LOW_LIGHT: FaultKind.CONTRAST, InjectedFault.DARK: FaultKind.BAD_IMAGE,
                  InjectedFault.WRONG_PART: FaultKind.WRONG_IMAGE_PART,
                  InjectedFault.OCCLUSION: FaultKind.HIDDEN_OBJECT}


@dataclass(frozen=True)
class SyntheticScene:
    """One episode's world: the part's true and expected pose, viewpoints, faults.

    Attributes
    ----------
    view_model : ViewModel
    K : ndarray of shape (3, 3)
    T_world_object : ndarray of shape (4, 4)
        True pose of the part on the table (world z up).
    T_world_expected : ndarray of shape (4, 4)
        Where the robot guiding system expects it.
    T_world_cameras : ndarray of shape (n_viewpoints, 4, 4)
        The candidate camera poses (0: the initial one).
    faults : frozenset of InjectedFault
    focus_error : float
        Initial focus minus the object distance (m), BLUR only.
    seed : int
    """

    view_model: ViewModel
    K: NDArray[np.float64]
    T_world_object: NDArray[np.float64]
    T_world_expected: NDArray[np.float64]
    T_world_cameras: NDArray[np.float64]
    faults: frozenset
    focus_error: float
    seed: int
    image_size: tuple[int, int] = (640, 480)
    noise_std: float = 1.5
    blur_per_metre: float = 10.0
    wrong_part_offset: float = 0.15
    overview_margin: float = 0.2

    def initial_request(self) -> PerceptionRequest:
        """The request the robot guiding system starts with (focus at the expected distance)."""
        d = float(np.linalg.norm(self.T_world_cameras[0, :3, 3] - self.T_world_expected[:3, 3]))
        return PerceptionRequest(camera=CameraSettings(focus=d + self.focus_error))


def make_scene(view_model: ViewModel, faults=(), *, K=None, rng: RNGLike = None) -> SyntheticScene:
    """A random scene: the part with a random yaw near the table centre, four viewpoints.

    Viewpoint 0 looks at the expected position from 0.55 m at 50-65 deg elevation; viewpoints
    1-3 are overview positions 0.8 m away at other azimuths.
    """
    gen = as_generator(rng)
    seed = int(gen.integers(2 ** 31))
    K = np.array([[800.0, 0, 322], [0, 805, 238], [0, 0, 1]]) if K is None else np.asarray(K, float)
    faults = frozenset(InjectedFault(f) for f in faults)
    expected = make_transform(None, [0.0, 0.0, 0.0])
    yaw = gen.uniform(-np.pi, np.pi)
    true = make_transform(Rotation.from_euler("z", yaw), [*gen.uniform(-0.02, 0.02, 2), 0.0])
    if InjectedFault.WRONG_PART in faults:
        a = gen.uniform(0, 2 * np.pi)
        true[:3, 3] += SyntheticScene.wrong_part_offset * np.array([np.cos(a), np.sin(a), 0.0])
    centre = view_model.model.centre
    az0 = gen.uniform(0, 2 * np.pi)
    cams = []
    for k in range(4):
        el = np.radians(gen.uniform(50, 65)) if k == 0 else np.radians(gen.uniform(55, 70))
        r = 0.55 if k == 0 else 0.8
        az = az0 + k * np.pi / 2
        eye = centre + r * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        cams.append(look_at(eye, centre))
    focus_error = float(gen.choice([-0.2, 0.2])) if InjectedFault.BLUR in faults else 0.0
    return SyntheticScene(view_model, K, true, expected, np.stack(cams), faults, focus_error, seed)


class SyntheticPerception:
    """The :class:`~probrob.recovery.observations.Perception` of a :class:`SyntheticScene`.

    Stores the scene only; ``calls`` counts the images taken, ``truth`` is the true
    ``T_camera_object`` of the last one (for scoring, never seen by the loop).
    ``ground_plane``: tell the localisation the table's normal (``localise(up=...)``, the
    paper's a-priori knowledge of the ground plane: parts rest upright).
    """

    def __init__(self, scene: SyntheticScene, ground_plane: bool = True):
        self.scene = scene
        self.ground_plane = ground_plane
        self.calls = 0
        self.truth: NDArray[np.float64] | None = None

    def _image(self, request: PerceptionRequest, viewpoint: int, T_co: NDArray[np.float64], gen) -> NDArray:
        sc = self.scene
        m = sc.view_model.model
        img = render_model(m, T_co, sc.K, sc.image_size).astype(np.float64)
        centre = project_from_pose(T_co, sc.K, m.centre[None])[0][0]
        if InjectedFault.REFLECTION in sc.faults and viewpoint == 0:
            h, w = img.shape
            v, u = np.mgrid[0:h, 0:w]
            c = centre + gen.uniform(-12, 12, 2)
            r2 = (u - c[0]) ** 2 + (v - c[1]) ** 2
            img += 900.0 * np.exp(-r2 / (2 * 9.0 ** 2))          # very bright specular lobe
        if InjectedFault.OCCLUSION in sc.faults and viewpoint == 0:
            uv, _ = project_from_pose(T_co, sc.K, m.vertices)
            lo, hi = uv.min(0), uv.max(0)
            half = gen.integers(2)
            x0 = lo[0] if half == 0 else 0.5 * (lo[0] + hi[0])
            img = add_occluder(np.clip(img, 0, 255), (x0 - 10, lo[1] - 10, 0.5 * (hi[0] - lo[0]) + 20,
                                                      hi[1] - lo[1] + 20), level=90).astype(np.float64)
        bright = 0.3 if InjectedFault.LOW_LIGHT in sc.faults else 0.03 if InjectedFault.DARK in sc.faults else 1.0
        img = img * bright * request.camera.exposure
        d = float(T_co[2, 3])
        sigma = sc.blur_per_metre * abs(request.camera.focus - d) if viewpoint == 0 else 0.0
        img = blur(np.clip(np.rint(img), 0, 255).astype(np.uint8), sigma)
        return add_noise(img, sc.noise_std, gen)

    def _context(self, viewpoint: int, T_wc: NDArray[np.float64]) -> IndicatorContext:
        sc = self.scene
        m = sc.view_model.model
        T_ce = invert(T_wc) @ sc.T_world_expected
        pad = 0.0 if viewpoint == 0 else sc.overview_margin
        V = m.vertices
        lo, hi = V.min(0) - [pad, pad, 0], V.max(0) + [pad, pad, 0]
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        uv, _ = project_from_pose(T_ce, sc.K, corners)
        a, b = uv.min(0) - 40, uv.max(0) + 40
        # the overview covers the part displaced by up to overview_margin: so may its depth
        tol = None if viewpoint == 0 else Thresholds().distance_tolerance + pad
        return IndicatorContext(sc.image_size, (int(a[0]), int(a[1]), int(b[0] - a[0]), int(b[1] - a[1])),
                                float((T_ce @ np.append(m.centre, 1.0))[2]), tol)

    @property
    def view_model(self) -> ViewModel:
        """The scene's workpiece."""
        return self.scene.view_model

    def capture(self, request: PerceptionRequest) -> ImageObservation:
        """The image for ``request`` and how it was taken (the camera pose is the scene's
        candidate viewpoint, known exactly)."""
        sc = self.scene
        gen = np.random.default_rng([sc.seed, self.calls])
        self.calls += 1
        v = int(request.viewpoint) % len(sc.T_world_cameras)
        T_wc = sc.T_world_cameras[v]
        T_co = invert(T_wc) @ sc.T_world_object
        img = self._image(request, v, T_co, gen)
        extra = ()
        if request.motion_stereo:
            v2 = (v + 1) % len(sc.T_world_cameras)
            T2 = invert(sc.T_world_cameras[v2]) @ sc.T_world_object
            extra = ((T2 @ invert(T_co), self._image(request, v2, T2, gen)),)
        up = invert(T_wc)[:3, :3] @ np.array([0.0, 0.0, 1.0])     # the table's normal, camera frame
        self.truth = T_co
        return ImageObservation(img, sc.K, self._context(v, T_wc), request, T_wc, extra,
                                up if self.ground_plane else None)

    def __call__(self, request: PerceptionRequest) -> Observation:
        """:meth:`capture` and its localisation."""
        return observe(self.capture(request), self.view_model)
