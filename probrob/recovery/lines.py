"""Image line extraction (the recognition's image features) with OpenCV.

Two detectors: the LSD line segment detector (``cv2.createLineSegmentDetector``; removed
from OpenCV 3.4.6-3.4.15 and 4.1.0-4.5.3 over a licence conflict, restored in 4.5.4 by
opencv/opencv#20797, present in the 5.1 used here; a build without it falls back to HOUGH)
on the grey image, and Canny edges followed by the probabilistic Hough
transform (``cv2.HoughLinesP``). Both can fragment an edge, so collinear pieces are merged:
two segments merge when their directions differ by less than ``merge_angle``, both
endpoints of one lie within ``merge_distance`` of the other's line and the gap between them
is below ``merge_gap``; the merged segment spans the extreme projections on the longer
one's direction.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import cv2
import numpy as np
from numpy.typing import NDArray

from probrob.geometry.camera import check_camera_matrix
from probrob.recovery.images import as_grey, check_image

__all__ = ["LineDetector", "Preprocessing", "extract_lines", "merge_collinear", "segment_lengths", "undistort_lines"]


class LineDetector(Enum):
    LSD = "lsd"
    HOUGH = "hough"


@dataclass(frozen=True)
class Preprocessing:
    """Parameters of the image preprocessing (the ADAPT_PREPROCESSING operator changes them).

    Attributes
    ----------
    detector : LineDetector
    smoothing_sigma : float
        Gaussian pre-smoothing (pixels, 0 = none).
    canny_low, canny_high : float
        Hysteresis thresholds (HOUGH only).
    min_length_px : float
        Shortest segment kept (after merging).
    merge_angle_deg, merge_distance_px, merge_gap_px : float
        Collinear merging, see the module docstring.
    """

    detector: LineDetector = LineDetector.LSD
    smoothing_sigma: float = 0.0
    canny_low: float = 40.0
    canny_high: float = 120.0
    min_length_px: float = 15.0
    merge_angle_deg: float = 3.0
    merge_distance_px: float = 2.0
    merge_gap_px: float = 12.0

    def __post_init__(self):
        if not isinstance(self.detector, LineDetector):
            raise ValueError(f"detector: expected a LineDetector, got {self.detector!r}")
        for name in ("smoothing_sigma", "canny_low", "canny_high", "min_length_px", "merge_angle_deg",
                     "merge_distance_px", "merge_gap_px"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: expected a finite number >= 0, got {v!r}")


def segment_lengths(lines: NDArray[np.float64]) -> NDArray[np.float64]:
    """|b - a| of segments of shape (n, 2, 2)."""
    return np.linalg.norm(lines[:, 1] - lines[:, 0], axis=1)


def extract_lines(image, params: Preprocessing = Preprocessing()) -> NDArray[np.float64]:
    """Line segments of an image, shape (n, 2, 2) (endpoints in pixels, longest first).

    Raises
    ------
    ValueError
        If the image is not analysable (see :func:`probrob.recovery.images.check_image`);
        a black or saturated image simply yields no lines.
    """
    chk = check_image(image)
    if not chk.ok and chk.problem.name not in ("BLACK", "SATURATED"):
        raise ValueError(chk.message)
    g = as_grey(image)
    if params.smoothing_sigma > 0:
        g = cv2.GaussianBlur(g, (0, 0), params.smoothing_sigma)
    found = None
    use_hough = params.detector is LineDetector.HOUGH
    if not use_hough:
        try:
            found = cv2.createLineSegmentDetector().detect(g)[0]
        except cv2.error:                                   # an OpenCV build without LSD
            use_hough = True
    if use_hough:
        edges = cv2.Canny(g, params.canny_low, params.canny_high, L2gradient=True)
        found = cv2.HoughLinesP(edges, 1, np.pi / 360, 20, minLineLength=max(5.0, params.min_length_px / 2),
                                maxLineGap=3)
    if found is None or len(found) == 0:
        return np.zeros((0, 2, 2))
    lines = merge_collinear(found.reshape(-1, 2, 2).astype(np.float64), params.merge_angle_deg,
                            params.merge_distance_px, params.merge_gap_px)
    lines = lines[segment_lengths(lines) >= params.min_length_px]
    return lines[np.argsort(-segment_lengths(lines), kind="stable")]


def merge_collinear(lines: NDArray[np.float64], angle_deg: float = 3.0, distance_px: float = 2.0,
                    gap_px: float = 12.0) -> NDArray[np.float64]:
    """Merge collinear fragments (see the module docstring), shape (n, 2, 2) -> (m, 2, 2)."""
    segs = [s for s in np.asarray(lines, np.float64)]
    cos_tol = np.cos(np.radians(angle_deg))
    merged = True
    while merged and len(segs) > 1:
        merged = False
        segs.sort(key=lambda s: -np.linalg.norm(s[1] - s[0]))
        for i in range(len(segs)):
            a = segs[i]
            d = a[1] - a[0]
            L = np.linalg.norm(d)
            if L < 1e-9:
                continue
            d = d / L
            nrm = np.array([-d[1], d[0]])
            for j in range(i + 1, len(segs)):
                b = segs[j]
                db = b[1] - b[0]
                Lb = np.linalg.norm(db)
                if Lb < 1e-9 or abs(d @ db) / Lb < cos_tol:
                    continue
                if np.abs((b - a[0]) @ nrm).max() > distance_px:
                    continue
                tb = (b - a[0]) @ d                                   # positions along a
                gap = max(tb.min() - L, -tb.max(), 0.0)
                if gap > gap_px:
                    continue
                lo, hi = min(0.0, tb.min()), max(L, tb.max())
                segs[i] = np.stack([a[0] + lo * d, a[0] + hi * d])
                del segs[j]
                merged = True
                break
            if merged:
                break
    return np.array(segs, np.float64).reshape(-1, 2, 2)


def undistort_lines(lines, K, dist) -> NDArray[np.float64]:
    """Segment endpoints of a distorted image mapped to the ideal pinhole image of K.

    ``cv2.undistortPoints(m, K, dist, P=K)``: the ray of each endpoint under the lens model,
    imaged again without distortion. Lines stay straight only approximately (the segment
    between the endpoints is not re-sampled), which is enough for short image segments.
    """
    K = check_camera_matrix(K)
    d = np.asarray(dist, np.float64).ravel()
    L = np.asarray(lines, np.float64).reshape(-1, 1, 2)
    if len(L) == 0:
        return np.zeros((0, 2, 2))
    return cv2.undistortPoints(L, K, d, P=K).reshape(-1, 2, 2).astype(np.float64)
