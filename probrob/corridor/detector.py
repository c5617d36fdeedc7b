"""The corridor's door detector: an RGB image in, a :class:`DoorObservation` out.

numpy and OpenCV only (no pybullet): the same detector runs on rendered and real images.

Algorithm
---------
1. Door mask: pixels whose HSV hue is within ``hue_tol_deg`` of the door colour's hue, with
   saturation >= ``min_saturation`` and value >= ``min_value`` (``cv2.inRange``; the hue
   range wraps around red).
2. ``door_visible``: the fraction of door pixels in the centre column(s) (the columns
   around ``cx``, i.e. where the optical axis meets the wall) is >= ``min_center_fraction``.
3. ``offset``: if visible, the connected component of the mask with most pixels in the
   centre column(s) is the door; if it does not touch the left or right image border, its
   centroid column ``u`` gives ``offset = (u - cx) * wall_distance_m / fx`` metres, the door
   centre's position along the camera's x axis relative to the optical axis
   (``door_x - camera_x`` when the camera's x axis points along world +x).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.corridor.models import DoorObservation
from probrob.geometry.camera import check_camera_matrix, check_image_size


def _check_rgb(rgb: object) -> NDArray[np.uint8]:
    if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        shape = getattr(rgb, "shape", None)
        dtype = getattr(rgb, "dtype", type(rgb).__name__)
        raise ValueError(f"rgb: expected a uint8 array of shape (H, W, 3), got {dtype} of shape {shape}")
    if rgb.shape[0] < 1 or rgb.shape[1] < 1:
        raise ValueError(f"rgb: expected a non-empty image, got shape {rgb.shape}")
    return rgb


def door_mask(rgb: NDArray[np.uint8], door_color: ArrayLike, hue_tol_deg: float,
              min_saturation: float = 0.35, min_value: float = 0.08) -> NDArray[np.bool_]:
    """Boolean mask (H, W) of pixels of the door's colour (hue band, enough saturation/value).

    Parameters
    ----------
    rgb : ndarray of shape (H, W, 3), uint8
    door_color : sequence of 3 floats in [0, 1]
        The door's RGB colour; only its hue is used.
    hue_tol_deg : float
        Half-width of the hue band, degrees (0-180).
    min_saturation, min_value : float in [0, 1]
    """
    rgb = _check_rgb(rgb)
    color = np.asarray(door_color, dtype=float)
    if color.shape != (3,) or np.any(color < 0) or np.any(color > 1):
        raise ValueError(f"door_color: expected 3 numbers in [0, 1], got {door_color!r}")
    if not 0 <= hue_tol_deg < 180:
        raise ValueError(f"hue_tol_deg: expected a number in [0, 180), got {hue_tol_deg}")
    swatch = np.clip(np.rint(color * 255), 0, 255).astype(np.uint8).reshape(1, 1, 3)
    hue = int(cv2.cvtColor(swatch, cv2.COLOR_RGB2HSV)[0, 0, 0])   # OpenCV hue: degrees / 2
    hsv = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)
    tol = hue_tol_deg / 2.0
    s_min = int(math.ceil(255 * min_saturation))
    v_min = int(math.ceil(255 * min_value))
    lo, hi = hue - tol, hue + tol
    bands = [(max(lo, 0), min(hi, 179))]
    if lo < 0:
        bands.append((180 + lo, 179))
    if hi > 179:
        bands.append((0, hi - 180))
    mask = np.zeros(rgb.shape[:2], dtype=np.uint8)
    for a, b in bands:
        lower = np.array([int(math.ceil(a)), s_min, v_min], dtype=np.uint8)
        upper = np.array([int(math.floor(b)), 255, 255], dtype=np.uint8)
        mask |= cv2.inRange(hsv, lower, upper)
    return mask > 0


@dataclass(frozen=True)
class DoorDetector:
    """Colour-threshold door detector for a side-looking camera.

    Parameters
    ----------
    camera_K : ndarray of shape (3, 3)
        Intrinsics of the camera (``fx = K[0, 0]``, ``cx = K[0, 2]``).
    wall_distance_m : float
        Distance from the camera centre to the door plane along the optical axis.
    door_color : tuple of 3 floats in [0, 1]
        RGB colour of the doors (hue is what matters).
    hue_tol_deg : float, default 12
        Half-width of the accepted hue band, degrees.
    min_saturation, min_value : float, default 0.35, 0.08
    min_center_fraction : float, default 0.5
        Fraction of door pixels in the centre column above which a door is "visible".

    Examples
    --------
    >>> import numpy as np
    >>> K = np.array([[76.3, 0, 63.5], [0, 76.3, 47.5], [0, 0, 1]])
    >>> det = DoorDetector(K, wall_distance_m=1.17, door_color=(0.55, 0.33, 0.15))
    >>> det.detect(np.full((96, 128, 3), 200, np.uint8))
    DoorObservation(door_visible=False, offset=None)
    """

    camera_K: NDArray[np.float64]
    wall_distance_m: float
    door_color: tuple[float, float, float]
    hue_tol_deg: float = 12.0
    min_saturation: float = 0.35
    min_value: float = 0.08
    min_center_fraction: float = 0.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "camera_K", check_camera_matrix(self.camera_K, "camera_K"))
        if not (math.isfinite(self.wall_distance_m) and self.wall_distance_m > 0):
            raise ValueError(f"wall_distance_m: expected a positive distance, got {self.wall_distance_m}")
        object.__setattr__(self, "door_color", tuple(float(c) for c in self.door_color))
        if not 0 < self.min_center_fraction <= 1:
            raise ValueError(f"min_center_fraction: expected a number in (0, 1], got {self.min_center_fraction}")
        for name in ("min_saturation", "min_value"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"{name}: expected a number in [0, 1], got {getattr(self, name)}")
        door_mask(np.zeros((1, 1, 3), np.uint8), self.door_color, self.hue_tol_deg)  # checks both

    def mask(self, rgb: NDArray[np.uint8]) -> NDArray[np.bool_]:
        """Door-colour mask of shape (H, W)."""
        return door_mask(rgb, self.door_color, self.hue_tol_deg, self.min_saturation, self.min_value)

    def check_image(self, rgb: object) -> NDArray[np.uint8]:
        """``rgb`` if it is a uint8 (H, W, 3) image of this camera, else ``ValueError``: its
        centre must be ``camera_K``'s principal point, up to
        :data:`~probrob.geometry.camera.PRINCIPAL_POINT_TOLERANCE` of its size (a
        transposed image is not)."""
        rgb = _check_rgb(rgb)
        check_image_size(rgb.shape, self.camera_K, "rgb", "camera_K")
        return rgb

    def center_columns(self, width: int) -> NDArray[np.intp]:
        """Image columns nearest ``cx`` (two when ``cx`` falls half-way between columns)."""
        cx = float(self.camera_K[0, 2])
        cols = np.unique([math.floor(cx + 1e-9), math.ceil(cx - 1e-9)])
        if cols[0] < 0 or cols[-1] >= width:
            raise ValueError(f"rgb: image width {width} does not contain the principal point cx={cx}")
        return cols.astype(np.intp)

    def detect(self, rgb: NDArray[np.uint8]) -> DoorObservation:
        """Detect the door on the optical axis and, if whole in view, its offset (metres).

        Parameters
        ----------
        rgb : ndarray of shape (H, W, 3), uint8
            An image of the camera of ``camera_K`` (see :meth:`check_image`).

        Returns
        -------
        DoorObservation
        """
        mask = self.mask(self.check_image(rgb))
        height, width = mask.shape
        cols = self.center_columns(width)
        centre_fraction = float(mask[:, cols].mean())           # door pixels on the optical axis
        if centre_fraction < self.min_center_fraction:
            return DoorObservation(door_visible=False)
        n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
        counts = np.bincount(labels[:, cols].ravel(), minlength=n)
        counts[0] = 0                                           # label 0 is the background
        door = int(np.argmax(counts))
        left, bbox_width = stats[door, cv2.CC_STAT_LEFT], stats[door, cv2.CC_STAT_WIDTH]
        if left == 0 or left + bbox_width == width:              # cut by the image border
            return DoorObservation(door_visible=True)
        u = float(centroids[door, 0])
        fx, cx = self.camera_K[0, 0], self.camera_K[0, 2]
        return DoorObservation(door_visible=True, offset=(u - cx) * self.wall_distance_m / fx)


def detect_door(rgb: NDArray[np.uint8], camera_K: ArrayLike, wall_distance_m: float,
                door_color: ArrayLike, tol: float = 12.0, **options: float) -> DoorObservation:
    """Functional form of :meth:`DoorDetector.detect` (``tol`` is the hue tolerance, degrees)."""
    return DoorDetector(np.asarray(camera_K, dtype=float), float(wall_distance_m),
                        tuple(np.asarray(door_color, dtype=float)), hue_tol_deg=tol, **options).detect(rgb)
