"""A tiny object rendered by numpy, for tests and for teaching without PyBullet.

The object is a few grey balls of different sizes placed without symmetry, drawn as shaded
discs into a pinhole image, far to near. Enough to
build a codebook, train an encoder and run the filter end to end in a second.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.geometry.camera import project
from probrob.tracking.crops import crop_at, crop_boxes
from probrob.tracking.rotations import RotationGrid

__all__ = ["BallObject", "molecule", "render", "intrinsics", "look_at", "codebook_crops",
           "Sequence", "approach_sequence"]


@dataclass(frozen=True)
class BallObject:
    """Balls with centres (n, 3) in the object frame, radii (n,) (metres), grey levels (n,)."""

    centers: NDArray[np.float64]
    radii: NDArray[np.float64]
    shades: NDArray[np.float64]
    name: str = "molecule"


def molecule() -> BallObject:
    """Six balls of different sizes and shades placed without symmetry (about 14 cm across)."""
    centers = np.array([[0.0, 0.0, 0.0], [0.06, 0.0, 0.0], [0.0, 0.04, 0.0], [0.0, 0.0, 0.03],
                        [-0.04, -0.03, 0.01], [0.03, 0.03, -0.03]])
    radii = np.array([0.025, 0.018, 0.014, 0.011, 0.016, 0.009])
    shades = np.array([0.55, 1.0, 0.3, 0.8, 0.7, 0.45])
    return BallObject(centers, radii, shades)


def intrinsics(width: int = 160, height: int = 120, fov_deg: float = 60.0) -> NDArray[np.float64]:
    """A pinhole K with the given horizontal field of view, principal point at the centre."""
    f = 0.5 * width / np.tan(0.5 * np.deg2rad(fov_deg))
    return np.array([[f, 0, (width - 1) / 2], [0, f, (height - 1) / 2], [0, 0, 1.0]])


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0, 0, 1)) -> NDArray[np.float64]:
    """``T^w_c`` of an OpenCV camera at ``eye`` looking at ``target`` (image down = -up)."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, -up)
    if np.linalg.norm(x) < 1e-9:
        x = np.cross(z, [1.0, 0, 0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], 1)
    T[:3, 3] = eye
    return T


def render(obj: BallObject, T_c_o: ArrayLike, K: NDArray[np.float64], size: tuple[int, int]
           ) -> NDArray[np.float32]:
    """Grey image (H, W) of ``obj`` at ``T_c_o`` (object in camera), background 0.

    Each ball is a disc of radius ``f r / z`` about its projected centre, shaded darker
    towards its rim (``shade * (1 - 0.5 rho^2)``), drawn far to near so nearer balls win.
    """
    T = np.asarray(T_c_o, dtype=np.float64)
    p = obj.centers @ T[:3, :3].T + T[:3, 3]
    H, W = int(size[0]), int(size[1])
    img = np.zeros((H, W), dtype=np.float32)
    v, u = np.mgrid[0:H, 0:W]
    f = 0.5 * (K[0, 0] + K[1, 1])
    for k in np.argsort(-p[:, 2]):
        if p[k, 2] <= 1e-3:
            continue
        uc, vc = project(K, p[k])[0]
        r = f * obj.radii[k] / p[k, 2]
        rho2 = ((u - uc) ** 2 + (v - vc) ** 2) / r ** 2
        disc = rho2 <= 1.0
        img[disc] = (obj.shades[k] * (1.0 - 0.5 * rho2[disc])).astype(np.float32)
    return img


def codebook_crops(obj: BallObject, grid: RotationGrid, crop_shape: tuple[int, int], *,
                   distance_m: float = 0.5, crop_size_m: float = 0.3,
                   image_size: tuple[int, int] = (120, 160)) -> NDArray[np.float32]:
    """One crop per viewpoint of ``grid`` (in-plane 0) at ``distance_m`` on the optical axis.

    Returns
    -------
    ndarray of float32, shape (n_views, h, w)
    """
    K = intrinsics(image_size[1], image_size[0])
    views = grid.matrices(grid.index(*np.divmod(np.arange(grid.n_views), grid.n_azimuth), 0))
    t = np.array([0.0, 0.0, distance_m])
    center, side = crop_boxes(K, t[None], crop_size_m)
    out = np.empty((grid.n_views,) + tuple(crop_shape), dtype=np.float32)
    for v, R in enumerate(views):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, t
        out[v] = crop_at(render(obj, T, K, image_size), center, side, crop_shape)[0]
    return out


@dataclass(frozen=True)
class Sequence:
    """A synthetic approach: controls, observations and the truth ``T^{cr_t}_{o}`` per step."""

    controls: tuple
    observations: tuple
    truths: tuple
    intrinsics: NDArray[np.float64]


def approach_sequence(obj: BallObject, n_steps: int = 10, *, rng=0,
                      object_rotation: ArrayLike = (20.0, -30.0, 50.0),
                      start: ArrayLike = (-0.9, 0.1, 0.25), stop: ArrayLike = (-0.45, 0.05, 0.2),
                      external_eyes: ArrayLike = ((0.5, 0.4, 0.3),),
                      odometry_std_m: float = 0.0, image_size: tuple[int, int] = (120, 160)
                      ) -> Sequence:
    """The robot camera moves from ``start`` to ``stop`` looking at the object (at the world
    origin, Euler ``xyz`` angles ``object_rotation`` in degrees); external cameras at
    ``external_eyes`` look at it too. Controls are ``T^{cr_t}_{cr_{t-1}}`` with Gaussian
    odometry noise of ``odometry_std_m`` per axis; view poses use the noisy robot pose, as a
    robot that knows its camera only through odometry would.
    """
    from scipy.spatial.transform import Rotation

    from probrob.tracking.observations import CameraMotion, CameraView, MultiViewObservation

    g = np.random.default_rng(rng)
    K = intrinsics(image_size[1], image_size[0])
    T_w_o = np.eye(4)
    T_w_o[:3, :3] = Rotation.from_euler("xyz", object_rotation, degrees=True).as_matrix()
    eyes = np.linspace(np.asarray(start, float), np.asarray(stop, float), n_steps)
    externals = [look_at(e, [0, 0, 0]) for e in np.asarray(external_eyes, float).reshape(-1, 3)]
    controls, observations, truths = [], [], []
    T_prev = T_prev_est = None
    for k in range(n_steps):
        T_w_cr = look_at(eyes[k] + np.array([0.0, 0.0, 0.0]), [0.0, 0.0, 0.0])
        T_cr_w = np.linalg.inv(T_w_cr)
        if T_prev is None:
            motion, T_w_cr_est = np.eye(4), T_w_cr
        else:
            motion = T_cr_w @ T_prev
            motion[:3, 3] += g.normal(0.0, odometry_std_m, 3)
            T_w_cr_est = T_prev_est @ np.linalg.inv(motion)
        views = [CameraView(render(obj, T_cr_w @ T_w_o, K, image_size), K, np.eye(4), "robot")]
        for n, T_w_ce in enumerate(externals):
            views.append(CameraView(render(obj, np.linalg.inv(T_w_ce) @ T_w_o, K, image_size), K,
                                    np.linalg.inv(T_w_cr_est) @ T_w_ce, f"external_{n + 1}"))
        controls.append(CameraMotion(motion))
        observations.append(MultiViewObservation(tuple(views)))
        truths.append(T_cr_w @ T_w_o)
        T_prev, T_prev_est = T_w_cr, T_w_cr_est
    return Sequence(tuple(controls), tuple(observations), tuple(truths), K)
