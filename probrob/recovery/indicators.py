"""Fault indicators (Blessing, Lanser, Zierl, "Error-Handling", Figs. 6 and 7).

Each indicator is a pure function of the image (and, where it needs one, of the recognition
result and the context known to the robot guiding system) and returns an
:class:`IndicatorResult`: the measured value, the threshold, the verdict and a message. A
bad image (not an array, wrong shape / dtype / size, NaN, black, saturated) gives a
BAD_IMAGE verdict before any OpenCV call.

Measures (g the grey image in the region of interest):

* reflections: area of the largest connected blob with g >= ``saturation_level`` (px);
  faulty when >= ``reflection_area_px``;
* blur, edge step sharpness (the default, ``EDGE_STEP``): at the strong edge pixels
  (|grad g| >= max(0.5 p99.5, 4 grey levels per pixel)) that are gradient maxima across
  the edge (non-maximum suppression in the gradient direction n), the median of
  ``|grad g(p)| / (max_k g(p + k n) - min_k g(p - k n))``, k = 0..5 px (bilinear): the
  gradient over the height of the step that edge itself makes. A sharp step gives about
  0.5, a step blurred by a Gaussian of sigma > 1 px about ``1 / (sigma sqrt(2 pi))``:
  invariant to contrast, gain, to how much of the region the part fills and to the scene's
  edge profile (a thin dark side face between a bright top face and the floor is two sharp
  steps, not one step of the whole range). ``BlurMeasure.EDGE_SHARPNESS`` normalises by the
  range of the 11 x 11 window instead, which such profiles pull down (0.19-0.29 in sharp
  overview views of the PyBullet cell). Alternatives: the normalised variance of the
  Laplacian ``var(lap g) / var(g)`` or the gradient energy ``mean(|grad g|^2) / var(g)``;
  faulty when below the threshold;
* contrast: ``p99(g) - p1(g)`` grey levels (a part filling only a few per cent of the
  region still counts); faulty when below ``min_contrast``;
* wrong image part: fraction of the image line length whose midpoints lie in the
  expected region; faulty when below ``min_in_region``;
* hidden object: fraction of the visible model edge length matched by the refined pose;
  faulty when below ``min_matched_fraction``;
* implausible distance: ``|z - z_expected|`` of the object (m); faulty above the tolerance
  (the context's, for a viewpoint that covers a wider area, else the threshold);
* unstable pose: largest 1-sigma rotation (deg) of the pose covariance; faulty above
  ``max_rotation_sd_deg`` (the far, coplanar case: move the camera, motion stereo);
* ambiguous interpretation: score of the best verified rival pose (not a symmetric
  equivalent) over the chosen one's; faulty at ``max_rival_ratio`` or above (a second view
  decides).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from numbers import Real

import cv2
import numpy as np
from numpy.typing import NDArray

from probrob.recovery.images import as_grey, check_image
from probrob.recovery.localisation import Localisation

__all__ = ["FaultKind", "IndicatorResult", "Thresholds", "IndicatorContext", "BlurMeasure",
           "reflection_indicator", "blur_indicator", "contrast_indicator", "wrong_part_indicator",
           "hidden_object_indicator", "distance_indicator", "stability_indicator", "ambiguity_indicator",
           "image_indicator",
           "run_indicators", "laplacian_variance", "gradient_energy", "edge_sharpness", "edge_step_sharpness",
           "EdgeStepMeasure", "EDGE_STEP"]


class FaultKind(Enum):
    BAD_IMAGE = "bad image"
    REFLECTION = "reflection"
    BLUR = "blur"
    CONTRAST = "contrast"
    WRONG_IMAGE_PART = "wrong image part"
    HIDDEN_OBJECT = "hidden object"
    IMPLAUSIBLE_DISTANCE = "implausible distance"
    UNSTABLE_POSE = "unstable pose"
    NOT_RECOGNISED = "not recognised"
    UNCALIBRATED = "camera not calibrated"
    AMBIGUOUS = "ambiguous interpretation"


class BlurMeasure(Enum):
    EDGE_SHARPNESS = "edge sharpness"
    LAPLACIAN_VARIANCE = "laplacian variance"
    GRADIENT_ENERGY = "gradient energy"


@dataclass(frozen=True)
class IndicatorResult:
    """One indicator's outcome: ``faulty`` is the verdict of ``value`` against ``threshold``."""

    fault: FaultKind
    value: float
    threshold: float
    faulty: bool
    message: str


@dataclass(frozen=True)
class Thresholds:
    """Thresholds of all indicators (see the module docstring)."""

    saturation_level: float = 250.0
    reflection_area_px: float = 40.0
    min_edge_sharpness: float = 0.3
    min_sharpness: float = 0.06
    min_gradient_energy: float = 0.02
    min_contrast: float = 60.0
    min_in_region: float = 0.7
    min_matched_fraction: float = 0.65
    distance_tolerance: float = 0.1
    max_rotation_sd_deg: float = 2.0
    max_rival_ratio: float = 0.9


@dataclass(frozen=True)
class IndicatorContext:
    """What the robot guiding system knows beforehand.

    Attributes
    ----------
    image_size : (width, height)
    expected_region : (x, y, width, height) or None
        Where the object should appear (pixels); None: the whole image.
    expected_distance : float or None
        Expected depth z of the object centre (m).
    distance_tolerance : float or None
        How far the depth may be from ``expected_distance`` from this viewpoint (m): the
        position's uncertainty seen along the line of sight (an overview of a wider area
        allows more); None: ``Thresholds.distance_tolerance``.
    """

    image_size: tuple[int, int] = (640, 480)
    expected_region: tuple[int, int, int, int] | None = None
    expected_distance: float | None = None
    distance_tolerance: float | None = None

    def __post_init__(self) -> None:
        for name in ("expected_distance", "distance_tolerance"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, Real)
                                      or not (math.isfinite(value) and value > 0)):
                raise ValueError(f"{name}: expected None or a positive finite distance in "
                                 f"metres, got {value!r}")


def _bad(fault: FaultKind, message: str, threshold: float) -> IndicatorResult:
    return IndicatorResult(FaultKind.BAD_IMAGE, float("nan"), threshold, True, f"{fault.value}: {message}")


def _roi(g: NDArray[np.uint8], region) -> NDArray[np.uint8]:
    if region is None:
        return g
    x, y, w, h = (int(v) for v in region)
    x0, y0 = max(x, 0), max(y, 0)
    x1, y1 = min(x + w, g.shape[1]), min(y + h, g.shape[0])
    return g[y0:y1, x0:x1] if (x1 - x0 >= 3 and y1 - y0 >= 3) else g


def _grey(image, ctx: IndicatorContext | None, fault: FaultKind, threshold: float):
    chk = check_image(image, None if ctx is None else ctx.image_size)
    if not chk.ok:
        return None, _bad(fault, chk.message, threshold)
    return _roi(as_grey(image), None if ctx is None else ctx.expected_region), None


def reflection_indicator(image, ctx: IndicatorContext | None = None, th: Thresholds = Thresholds()) -> IndicatorResult:
    """Largest saturated blob (px) in the region (connected components, 8-neighbourhood)."""
    g, bad = _grey(image, ctx, FaultKind.REFLECTION, th.reflection_area_px)
    if bad:
        return bad
    mask = (g >= th.saturation_level).astype(np.uint8)
    n, _, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    area = float(stats[1:, cv2.CC_STAT_AREA].max()) if n > 1 else 0.0
    faulty = area >= th.reflection_area_px
    return IndicatorResult(FaultKind.REFLECTION, area, th.reflection_area_px, faulty,
                           f"largest saturated blob {area:.0f} px")


def laplacian_variance(g: NDArray[np.uint8]) -> float:
    """var(lap g) / var(g), lap the 3x3 Laplacian [[0, 1, 0], [1, -4, 1], [0, 1, 0]] (inner pixels)."""
    f = g.astype(np.float64)
    lap = cv2.Laplacian(f, cv2.CV_64F, ksize=1)[1:-1, 1:-1]
    v = f.var()
    return float(lap.var() / v) if v > 1e-9 else 0.0


def gradient_energy(g: NDArray[np.uint8]) -> float:
    """mean(|grad g|^2) / var(g) with central differences (inner pixels)."""
    f = g.astype(np.float64)
    gx = 0.5 * (f[1:-1, 2:] - f[1:-1, :-2])
    gy = 0.5 * (f[2:, 1:-1] - f[:-2, 1:-1])
    v = f.var()
    return float(np.mean(gx ** 2 + gy ** 2) / v) if v > 1e-9 else 0.0


def edge_sharpness(g: NDArray[np.uint8]) -> float:
    """median over strong edge pixels of |grad g| / (local range in 11 x 11); 0 without edges."""
    f = g.astype(np.float64)
    gx = 0.5 * (f[1:-1, 2:] - f[1:-1, :-2])
    gy = 0.5 * (f[2:, 1:-1] - f[:-2, 1:-1])
    mag = np.hypot(gx, gy)
    if mag.size == 0:
        return 0.0
    kernel = np.ones((11, 11), np.uint8)
    rng_local = (cv2.dilate(g, kernel) - cv2.erode(g, kernel)).astype(np.float64)[1:-1, 1:-1]
    strong = (mag >= max(0.5 * np.percentile(mag, 99.5), 4.0)) & (rng_local > 0)
    if not strong.any():
        return 0.0
    return float(np.median(mag[strong] / rng_local[strong]))


#: (dy, dx) of the neighbour along the gradient direction, per 45 deg sector of its angle in [0, pi)
_NMS_OFFSETS = np.array([[0, 1], [1, 1], [1, 0], [1, -1]])


def edge_step_sharpness(g: NDArray[np.uint8], reach: int = 5) -> float:
    """Median over the edge maxima of |grad g| / (height of the step across the edge); 0 without edges.

    Parameters
    ----------
    g : ndarray of shape (h, w), uint8
    reach : int
        How far (px) the step is followed on each side of the edge pixel.

    Notes
    -----
    With central differences ``grad g`` on the inner pixels p, strong pixels
    ``|grad g| >= max(0.5 p99.5, 4)`` that are not below either neighbour along the gradient
    direction (4 sectors), ``n = grad g / |grad g|``::

        s(p) = |grad g(p)| / (max_{k=0..reach} g(p + k n) - min_{k=0..reach} g(p - k n))

    (bilinear samples, border replicated), and the value is the median of s. A step of
    height h: |grad g| = h / 2 sharp, h / (sigma sqrt(2 pi)) blurred by a Gaussian of sigma
    px (sigma > 1, sigma << reach); the step height is h whatever lies beyond the next
    edge.
    """
    f = g.astype(np.float64)
    gx = 0.5 * (f[1:-1, 2:] - f[1:-1, :-2])
    gy = 0.5 * (f[2:, 1:-1] - f[:-2, 1:-1])
    mag = np.hypot(gx, gy)
    if mag.size == 0:
        return 0.0
    yy, xx = np.nonzero(mag >= max(0.5 * np.percentile(mag, 99.5), 4.0))
    m = np.pad(mag, 1)
    sector = np.round(np.mod(np.arctan2(gy[yy, xx], gx[yy, xx]), np.pi) / (np.pi / 4)).astype(int) % 4
    dy, dx = _NMS_OFFSETS[sector, 0], _NMS_OFFSETS[sector, 1]
    v = mag[yy, xx]
    keep = (v >= m[yy + 1 + dy, xx + 1 + dx]) & (v >= m[yy + 1 - dy, xx + 1 - dx])
    yy, xx, v = yy[keep], xx[keep], v[keep]
    if len(v) == 0:
        return 0.0
    k = np.arange(int(reach) + 1, dtype=np.float64)
    nx, ny = (gx[yy, xx] / v)[:, None] * k, (gy[yy, xx] / v)[:, None] * k
    px, py = (xx + 1.0)[:, None], (yy + 1.0)[:, None]              # image coordinates of the inner pixel
    f32 = f.astype(np.float32)

    def sample(x, y):
        return cv2.remap(f32, x.astype(np.float32), y.astype(np.float32), cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE).astype(np.float64)

    step = sample(px + nx, py + ny).max(axis=1) - sample(px - nx, py - ny).min(axis=1)
    ok = step > 0
    return float(np.median(v[ok] / step[ok])) if ok.any() else 0.0


@dataclass(frozen=True)
class EdgeStepMeasure:
    """The edge step sharpness (:func:`edge_step_sharpness`) as a blur measure: the default one.

    Not a :class:`BlurMeasure` member: those are the three classic measures of the blur
    exercise. ``reach``: how far (px) the step is followed on each side of the edge.
    """

    reach: int = 5
    value: str = "edge step sharpness"


#: the default blur measure of :func:`blur_indicator` and :func:`run_indicators`
EDGE_STEP = EdgeStepMeasure()


def blur_indicator(image, ctx: IndicatorContext | None = None, th: Thresholds = Thresholds(),
                   measure: BlurMeasure | EdgeStepMeasure = EDGE_STEP) -> IndicatorResult:
    """Sharpness of the region; faulty (blurred) below the threshold.

    The default, :data:`EDGE_STEP` (:func:`edge_step_sharpness`, threshold
    ``min_edge_sharpness``), measures the edge width itself, whatever the scene's edge
    profile. ``EDGE_SHARPNESS`` is the same ratio over the 11 x 11 window's range (lower
    where edges of different height lie close together); the gradient energy falls steadily
    with the blur but also with the share of the region that is flat; the Laplacian variance
    is sensitive to slight blur but levels off at the noise floor (20 sigma_n^2 / var g)
    once the edges are gone.
    """
    if isinstance(measure, EdgeStepMeasure):
        if not (isinstance(measure.reach, (int, np.integer)) and measure.reach >= 1):
            raise ValueError(f"measure.reach: expected an int >= 1, got {measure.reach!r}")
        thr = th.min_edge_sharpness
    elif isinstance(measure, BlurMeasure):
        thr = {BlurMeasure.EDGE_SHARPNESS: th.min_edge_sharpness, BlurMeasure.LAPLACIAN_VARIANCE: th.min_sharpness,
               BlurMeasure.GRADIENT_ENERGY: th.min_gradient_energy}[measure]
    else:
        raise ValueError(f"measure: expected a BlurMeasure or EdgeStepMeasure, got {measure!r}")
    g, bad = _grey(image, ctx, FaultKind.BLUR, thr)
    if bad:
        return bad
    if isinstance(measure, EdgeStepMeasure):
        v = edge_step_sharpness(g, measure.reach)
    else:
        v = {BlurMeasure.EDGE_SHARPNESS: edge_sharpness, BlurMeasure.LAPLACIAN_VARIANCE: laplacian_variance,
             BlurMeasure.GRADIENT_ENERGY: gradient_energy}[measure](g)
    return IndicatorResult(FaultKind.BLUR, v, thr, v < thr, f"{measure.value} {v:.3f}")


def contrast_indicator(image, ctx: IndicatorContext | None = None, th: Thresholds = Thresholds()) -> IndicatorResult:
    """p99 - p1 of the grey values in the region; faulty below ``min_contrast``."""
    g, bad = _grey(image, ctx, FaultKind.CONTRAST, th.min_contrast)
    if bad:
        return bad
    p1, p99 = np.percentile(g, [1, 99])
    c = float(p99 - p1)
    return IndicatorResult(FaultKind.CONTRAST, c, th.min_contrast, c < th.min_contrast,
                           f"contrast p99 - p1 = {c:.0f} grey levels")


def wrong_part_indicator(lines: NDArray[np.float64], ctx: IndicatorContext,
                         th: Thresholds = Thresholds()) -> IndicatorResult:
    """Fraction of the image line length with midpoints in the expected region.

    Without lines nothing says the part is elsewhere (value NaN, not faulty): the hidden
    object and recognition indicators report that case.
    """
    L = np.asarray(lines, np.float64).reshape(-1, 2, 2)
    if ctx.expected_region is None or len(L) == 0:
        value = 1.0 if ctx.expected_region is None else float("nan")
        return IndicatorResult(FaultKind.WRONG_IMAGE_PART, value, th.min_in_region, False,
                               "no expected region" if ctx.expected_region is None else "no image lines")
    x, y, w, h = ctx.expected_region
    m = L.mean(axis=1)
    length = np.linalg.norm(L[:, 1] - L[:, 0], axis=1)
    inside = (m[:, 0] >= x) & (m[:, 0] < x + w) & (m[:, 1] >= y) & (m[:, 1] < y + h)
    f = float(length[inside].sum() / length.sum())
    return IndicatorResult(FaultKind.WRONG_IMAGE_PART, f, th.min_in_region, f < th.min_in_region,
                           f"{f:.0%} of the line length in the expected region")


def hidden_object_indicator(loc: Localisation, th: Thresholds = Thresholds()) -> IndicatorResult:
    """Matched fraction of the visible model edges (0 without a pose)."""
    f = 0.0 if loc.pose is None else float(loc.pose.matched_fraction)
    return IndicatorResult(FaultKind.HIDDEN_OBJECT, f, th.min_matched_fraction, f < th.min_matched_fraction,
                           f"{f:.0%} of the visible model edges matched")


def distance_indicator(loc: Localisation, ctx: IndicatorContext, th: Thresholds = Thresholds()) -> IndicatorResult:
    """|z - z_expected| of the object origin (m); not faulty without an expectation or a pose."""
    T = loc.T_camera_object
    tol = th.distance_tolerance if ctx.distance_tolerance is None else float(ctx.distance_tolerance)
    if ctx.expected_distance is None or T is None:
        return IndicatorResult(FaultKind.IMPLAUSIBLE_DISTANCE, 0.0, tol, False,
                               "no expected distance" if T is not None else "no pose")
    dz = float(abs(T[2, 3] - ctx.expected_distance))
    return IndicatorResult(FaultKind.IMPLAUSIBLE_DISTANCE, dz, tol, dz > tol,
                           f"distance {T[2, 3]:.3f} m, expected {ctx.expected_distance:.3f} m")


def stability_indicator(loc: Localisation, th: Thresholds = Thresholds()) -> IndicatorResult:
    """Largest 1-sigma rotation of the pose covariance (deg); not faulty without a pose."""
    if loc.pose is None:
        return IndicatorResult(FaultKind.UNSTABLE_POSE, 0.0, th.max_rotation_sd_deg, False, "no pose")
    d = np.diag(loc.pose.covariance)[3:]
    ok = np.all(np.isfinite(d)) and np.all(d >= 0)                # negative: a broken covariance
    sd = float(np.degrees(np.sqrt(d.max()))) if ok else float("inf")
    return IndicatorResult(FaultKind.UNSTABLE_POSE, sd, th.max_rotation_sd_deg, sd > th.max_rotation_sd_deg,
                           f"rotation sd {sd:.2f} deg")


def ambiguity_indicator(loc: Localisation, th: Thresholds = Thresholds()) -> IndicatorResult:
    """Rival score / chosen score (0 without a rival)."""
    r = 0.0 if (loc.rival is None or loc.score <= 0) else float(
        (loc.rival.matched_fraction + loc.rival.explained_fraction + sum(loc.rival.extra_matched_fractions))
        / loc.score)
    return IndicatorResult(FaultKind.AMBIGUOUS, r, th.max_rival_ratio, r >= th.max_rival_ratio,
                           f"rival interpretation scores {r:.0%} of the chosen one")


def image_indicator(image, ctx: IndicatorContext | None = None) -> IndicatorResult:
    """The image check itself as an indicator (value 1 if analysable, else 0)."""
    chk = check_image(image, None if ctx is None else ctx.image_size)
    return IndicatorResult(FaultKind.BAD_IMAGE, float(chk.ok), 1.0, not chk.ok, chk.message)


def run_indicators(image, loc: Localisation, ctx: IndicatorContext,
                   th: Thresholds = Thresholds()) -> tuple[IndicatorResult, ...]:
    """All indicators on one image and its localisation (BAD_IMAGE alone if the image is bad)."""
    first = image_indicator(image, ctx)
    if first.faulty:
        return (first,)
    return (first, reflection_indicator(image, ctx, th), blur_indicator(image, ctx, th),
            contrast_indicator(image, ctx, th), wrong_part_indicator(loc.lines, ctx, th),
            hidden_object_indicator(loc, th), distance_indicator(loc, ctx, th), stability_indicator(loc, th),
            ambiguity_indicator(loc, th))
