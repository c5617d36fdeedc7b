"""Synthetic RGB-D views of a textured plane with the ChArUco board (no simulator).

The plane z = 0 of the world carries a procedural texture (seeded random shapes, text and
shading) with the board of ``spec`` pasted at a known pose; a view is one homography warp
of the texture (as :func:`probrob.arm.charuco.render_board_view`),

    s [u, v, 1]' = K [r1 r2 t] [X, Y, 1]',

and its depth the plane's along each pixel's ray: with the plane n'p + d = 0 in the camera
frame (n = R e_z, d = -n't) and the ray p = lambda K^-1 [u, v, 1]' (z-component 1),
depth = lambda = -d / (n' K^-1 [u, v, 1]'). For the SLAM benchmark at any resolution and
for tests that need no PyBullet; the simulated cell is :mod:`probrob.sim.arm`.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.arm.charuco import CharucoSpec, board_image
from probrob.arm.slam.rgbd import RGBDFrame
from probrob.core.se3 import check_rigid, invert
from probrob.core.seeding import RNGLike, as_generator
from probrob.geometry.camera import check_camera_matrix, pixel_rays

__all__ = ["PlanarScene", "look_down_path"]


class PlanarScene:
    """A textured plane of ``extent_m`` x ``extent_m`` centred at the world origin.

    Parameters
    ----------
    spec : CharucoSpec
        The board; its frame is the world frame shifted by ``board_origin`` (board x, y
        along world x, y; board z = world z, so the printed face looks along -z; cameras
        look down from z < 0 ... see :func:`look_down_path`).
    board_origin : (float, float)
        The board's top-left corner in world (x, y) (m).
    extent_m : float
        Side of the plane (about; rounded to whole texels).
    pixels_per_square : int
        Texels per board square: the texture's scale is exactly
        ppm = pixels_per_square / square_length texels per metre.
    seed : int
    """

    def __init__(self, spec: CharucoSpec, board_origin=(-0.14, -0.1), *, extent_m: float = 1.2,
                 pixels_per_square: int = 64, seed: int = 0):
        self.spec = spec
        pps = int(pixels_per_square)
        self.ppm = pps / spec.square_length                    # texels per metre
        self.texels = int(round(extent_m * self.ppm))
        self.extent_m = self.texels / self.ppm
        self.texture = self._texture(np.random.default_rng(seed))
        board = board_image(spec, pps, 0.5)
        m = int(round(0.5 * pps))
        col = int(round((board_origin[0] + self.extent_m / 2) * self.ppm)) - m
        row = int(round((board_origin[1] + self.extent_m / 2) * self.ppm)) - m
        self.texture[row:row + board.shape[0], col:col + board.shape[1]] = board
        # exact board frame: the pasted board's (0, 0) corner in world coordinates
        x0 = (col + m - 0.5) / self.ppm - self.extent_m / 2 + 0.5 / self.ppm
        y0 = (row + m - 0.5) / self.ppm - self.extent_m / 2 + 0.5 / self.ppm
        self.T_world_board = np.eye(4)
        self.T_world_board[:2, 3] = (x0, y0)

    def _texture(self, rng: np.random.Generator) -> NDArray[np.uint8]:
        n = self.texels
        img = np.full((n, n), 150, np.uint8)
        for _ in range(int(0.2 * n)):
            g = int(rng.choice([20, 60, 100, 200, 235]))
            x, y = (int(v) for v in rng.integers(0, n, 2))
            r = int(rng.integers(n // 200 + 3, n // 30 + 6))
            kind = rng.integers(4)
            if kind == 0:
                cv2.circle(img, (x, y), r, g, -1, cv2.LINE_AA)
            elif kind == 1:
                cv2.rectangle(img, (x, y), (x + r, y + int(rng.integers(3, 2 * r))), g, -1)
            elif kind == 2:
                x2, y2 = x + int(rng.integers(-4 * r, 4 * r)), y + int(rng.integers(-4 * r, 4 * r))
                cv2.line(img, (x, y), (x2, y2), g, max(2, r // 6), cv2.LINE_AA)
            else:
                text = "".join(chr(c) for c in rng.integers(65, 91, 3))
                cv2.putText(img, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, r / 20, g, max(1, r // 8),
                            cv2.LINE_AA)
        return img

    def render(self, T_world_camera: ArrayLike, K: ArrayLike, image_size: tuple[int, int], *,
               pixel_std: float = 2.0, depth_std_m: float = 0.0015, rng: RNGLike = 0) -> RGBDFrame:
        """An RGB-D view (grey texture as RGB) with Gaussian pixel and depth noise."""
        T_cw = invert(check_rigid(T_world_camera, "T_world_camera"))
        K = check_camera_matrix(K)
        w, h = (int(v) for v in image_size)
        gen = as_generator(rng)
        half = self.extent_m / 2
        S = np.array([[1 / self.ppm, 0, 0.5 / self.ppm - half],       # texel -> (X, Y, 1)
                      [0, 1 / self.ppm, 0.5 / self.ppm - half], [0, 0, 1]])
        H = K @ np.column_stack([T_cw[:3, 0], T_cw[:3, 1], T_cw[:3, 3]]) @ S
        grey = cv2.warpPerspective(self.texture, H, (w, h), flags=cv2.INTER_LINEAR,
                                   borderMode=cv2.BORDER_CONSTANT, borderValue=90)
        noisy = grey.astype(np.float32) + np.float32(pixel_std) * gen.standard_normal((h, w), np.float32)
        rgb = np.repeat(np.clip(np.rint(noisy), 0, 255).astype(np.uint8)[..., None], 3, axis=2)
        n, d = T_cw[:3, 2], -T_cw[:3, 2] @ T_cw[:3, 3]             # plane n'p + d = 0
        u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        rays = pixel_rays(K, np.stack([u, v], axis=-1))                # K^-1 (u, v, 1)
        with np.errstate(divide="ignore"):
            depth = -d / (rays @ n)
        depth = np.where(depth > 0, depth, 0.0).astype(np.float32)
        depth += np.float32(depth_std_m) * gen.standard_normal((h, w), np.float32)
        return RGBDFrame(rgb, depth, K)


def look_down_path(n_frames: int, *, height_m: float = 0.45, step_m: float = 0.002,
                   wobble_rad: float = 0.05) -> NDArray[np.float64]:
    """Camera poses T_world_camera (n, 4, 4) looking at the plane from ``height_m``, moving
    ``step_m`` per frame along x with a slow wobble about the optical axis.

    The plane's printed face looks along -z, so the cameras sit at z = -height_m with their
    optical axis along +z.
    """
    from scipy.spatial.transform import Rotation

    k = np.arange(int(n_frames))
    T = np.broadcast_to(np.eye(4), (len(k), 4, 4)).copy()
    T[:, :3, :3] = Rotation.from_rotvec(np.outer(wobble_rad * np.sin(k / 15), [0, 0, 1])).as_matrix()
    T[:, 0, 3] = step_m * k - 0.5 * step_m * len(k)
    T[:, 2, 3] = -height_m
    return T
