"""The gripper camera of the recovery world: optics and sensor on top of pybullet's renderer.

pybullet's TinyRenderer draws an ideal pinhole image (flat Lambertian shading, no lens, no
sensor). This module turns it into what a CCD behind a real lens records, with the
parameters the recovery loop changes (:class:`probrob.recovery.planner.CameraSettings`:
exposure gain ``e``, f-number ``N``, focus distance ``d_f``):

1. **Scene radiance** ``L`` (grey levels at ``e = 1``, ``N = 4``): the TinyRenderer
   luminance (ambient + diffuse of the lamp) times the light level of the scene
   (``room_light``: 1 nominal, dim lights, a lens cap), plus a **Blinn-Phong specular**
   term on the bodies the world marks shiny (TinyRenderer has no per-body specular):

       S = k_s I 255 max(0, n . h)^alpha [n . l > 0],
       l = (p_lamp - P) / |p_lamp - P|,  v = -P / |P|,  h = (l + v) / |l + v|,

   P the camera-frame point of the pixel (from the rendered depth), n its surface normal
   (from the depth map's neighbours on the same body, :func:`normals_from_depth`), I the
   lamp intensity. It depends on the viewpoint: a camera move or a lower exposure removes
   a highlight.
2. **Lens distortion**: the ideal image is drawn with a pinhole ``K_render`` (supersampled,
   a margin wide enough for the barrel) and resampled onto the sensor grid of the true
   ``K``, ``dist`` (k1, k2, p1, p2, k3): sensor pixel m looks along the ray
   ``undistort(m; K, dist)`` (``cv2.undistortPoints``), which the ideal image shows at
   ``K_render r``. The supersampled sensor image is then area-averaged (anti-aliased).
3. **Defocus** (thin lens): a point at depth d, focus d_f, focal length f, aperture
   diameter ``A = f / N`` is imaged as a disc of diameter

       c = A f |d - d_f| / (d (d_f - f))     (on the sensor, metres; / pixel pitch -> px)

   (from the lens equation: the point focuses at v = f d / (d - f), the sensor sits at
   v_f = f d_f / (d_f - f), c = A |v - v_f| / v). Each pixel is blurred with the
   (anti-aliased) disc of its own depth's c: the image is filtered with discs of radii
   quantised to ``coc_step_px`` and every pixel takes the layer of its radius.
4. **Exposure and saturation**: ``g = clip(e (4 / N)^2 (L blurred), 0, 255)`` (the
   irradiance scales with the aperture area ``~ 1 / N^2``; nominal f/4).
5. **Sensor noise**: additive Gaussian read noise, then rounding to 8 bits.

The image is grey (uint8, shape (height, width)), like the paper's CCD.

References
----------
J. F. Blinn, "Models of light reflection for computer synthesized pictures", SIGGRAPH 1977;
M. Potmesil, I. Chakravarty, "A lens and aperture camera model for synthetic image
generation", SIGGRAPH 1981 (thin-lens circle of confusion); S. Blessing, S. Lanser,
C. Zierl, "Vision-based handling with a mobile robot", Fig. 6.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["LensModel", "circle_of_confusion", "exposure_image", "disc_kernel", "defocus",
           "blinn_phong_specular", "normals_from_depth", "render_intrinsics", "sensor_maps", "undistort_rays",
           "NOMINAL_APERTURE"]

#: f-number at which the radiance is given (exposure factor (4 / N)^2 = 1)
NOMINAL_APERTURE = 4.0


@dataclass(frozen=True)
class LensModel:
    """The lens and sensor of the gripper camera.

    Attributes
    ----------
    K : ndarray of shape (3, 3)
        True intrinsics of the (distorted) sensor image.
    dist : ndarray of shape (5,)
        True distortion ``(k1, k2, p1, p2, k3)``.
    image_size : (width, height)
    focal_length_m : float
        Focal length f (m); the pixel pitch is ``f / fx``.
    noise_std : float
        Read noise (grey levels).
    supersample : int
        Render at this many times the sensor resolution.
    coc_step_px : float
        Quantisation of the defocus disc radius (pixels).
    """

    K: NDArray[np.float64]
    dist: NDArray[np.float64]
    image_size: tuple[int, int]
    focal_length_m: float = 0.016
    noise_std: float = 1.5
    supersample: int = 2
    coc_step_px: float = 0.25

    def __post_init__(self):
        K = np.asarray(self.K, np.float64)
        if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
            raise ValueError(f"K: expected a finite (3, 3) camera matrix, got {self.K!r}")
        d = np.asarray(self.dist, np.float64).ravel()
        if d.shape != (5,) or not np.all(np.isfinite(d)):
            raise ValueError(f"dist: expected 5 finite coefficients, got {self.dist!r}")
        for name in ("focal_length_m", "coc_step_px"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name}: expected a finite number > 0, got {v!r}")
        if not (np.isfinite(self.noise_std) and self.noise_std >= 0):
            raise ValueError(f"noise_std: expected a finite number >= 0, got {self.noise_std!r}")
        if int(self.supersample) != self.supersample or self.supersample < 1:
            raise ValueError(f"supersample: expected an integer >= 1, got {self.supersample!r}")
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "dist", d)
        object.__setattr__(self, "image_size", (int(self.image_size[0]), int(self.image_size[1])))

    @property
    def pixel_pitch_m(self) -> float:
        """Sensor pixel size ``f / fx`` (m)."""
        return self.focal_length_m / float(self.K[0, 0])


def circle_of_confusion(depth: ArrayLike, focus: float, aperture: float, focal_length_m: float) -> NDArray[np.float64]:
    """Thin-lens blur disc diameter on the sensor (m), ``c = (f / N) f |d - d_f| / (d (d_f - f))``.

    Parameters
    ----------
    depth : array_like
        Object depths d (m), any shape; non-finite or non-positive depths give 0.
    focus : float
        Focus distance d_f (m), > f.
    aperture : float
        f-number N.
    focal_length_m : float
    """
    f = float(focal_length_m)
    if not (np.isfinite(focus) and focus > f):
        raise ValueError(f"focus: expected a distance > the focal length {f} m, got {focus!r}")
    if not (np.isfinite(aperture) and aperture > 0):
        raise ValueError(f"aperture: expected an f-number > 0, got {aperture!r}")
    d = np.asarray(depth, np.float64)
    ok = np.isfinite(d) & (d > f)
    ds = np.where(ok, d, 1.0)
    c = (f / aperture) * f * np.abs(ds - focus) / (ds * (focus - f))
    return np.where(ok, c, 0.0)


def exposure_image(radiance: ArrayLike, exposure: float, aperture: float) -> NDArray[np.float64]:
    """``clip(e (4 / N)^2 L, 0, 255)``: what the sensor integrates, saturating at 255."""
    L = np.asarray(radiance, np.float64)
    return np.clip(L * float(exposure) * (NOMINAL_APERTURE / float(aperture)) ** 2, 0.0, 255.0)


def disc_kernel(radius_px: float, oversample: int = 8) -> NDArray[np.float32]:
    """Normalised anti-aliased disc (pillbox) of ``radius_px``: area coverage per pixel."""
    r = float(radius_px)
    if r <= 0.5:
        k = np.zeros((1, 1), np.float32)
        k[0, 0] = 1.0
        return k
    n = int(np.ceil(r - 0.5))
    s = int(oversample)
    g = (np.arange(-n * s, (n + 1) * s) + 0.5) / s - 0.5           # sub-pixel centres
    X, Y = np.meshgrid(g, g)
    inside = (X ** 2 + Y ** 2 <= r * r).astype(np.float64)
    k = inside.reshape(2 * n + 1, s, 2 * n + 1, s).mean(axis=(1, 3))
    return (k / k.sum()).astype(np.float32)


def defocus(image: ArrayLike, coc_px: ArrayLike, step_px: float = 0.25) -> NDArray[np.float64]:
    """Blur every pixel with the disc of its own diameter ``coc_px`` (layered, see module).

    Radii ``coc / 2`` are rounded to multiples of ``step_px``; each radius present is one
    ``cv2.filter2D`` of the whole image with :func:`disc_kernel`, and every pixel takes the
    value of its layer. Radii up to half a pixel leave the pixel sharp.

    Parameters
    ----------
    image : array_like of shape (h, w), float
    coc_px : array_like of shape (h, w)
        Disc diameters (pixels).
    """
    img = np.asarray(image, np.float32)
    c = np.asarray(coc_px, np.float64)
    if c.shape != img.shape:
        raise ValueError(f"coc_px: expected shape {img.shape}, got {c.shape}")
    level = np.rint(0.5 * c / step_px).astype(np.int64)
    level[0.5 * c <= 0.5] = 0
    out = img.astype(np.float64).copy()
    for k in np.unique(level):
        if k == 0:
            continue
        kern = disc_kernel(k * step_px)
        layer = cv2.filter2D(img, -1, kern, borderType=cv2.BORDER_REPLICATE)
        m = level == k
        out[m] = layer[m]
    return out


def blinn_phong_specular(points: ArrayLike, normals: ArrayLike, light_position: ArrayLike, ks: ArrayLike,
                         shininess: ArrayLike, intensity: float = 1.0) -> NDArray[np.float64]:
    """``S = k_s I 255 max(0, n . h)^alpha [n . l > 0]`` per point (camera frame, camera at 0).

    Parameters
    ----------
    points : array_like of shape (..., 3)
        Surface points P in the camera frame (m).
    normals : array_like of shape (..., 3)
        Unit outward normals (NaN: no specular).
    light_position : array_like of shape (3,)
        The lamp in the camera frame.
    ks, shininess : array_like broadcastable to (...)
        Specular coefficient and Phong exponent alpha per point (0: matte).
    intensity : float
        Lamp intensity I (times the light level).

    Returns
    -------
    ndarray of shape (...)
        Grey levels at exposure 1, f/4.
    """
    P = np.asarray(points, np.float64)
    n = np.asarray(normals, np.float64)
    lp = np.asarray(light_position, np.float64).reshape(3)
    with np.errstate(invalid="ignore", divide="ignore"):
        l = lp - P
        l = l / np.linalg.norm(l, axis=-1, keepdims=True)
        v = -P / np.linalg.norm(P, axis=-1, keepdims=True)
        h = l + v
        h = h / np.linalg.norm(h, axis=-1, keepdims=True)
        nh = np.sum(n * h, axis=-1)
        nl = np.sum(n * l, axis=-1)
        s = np.asarray(ks, np.float64) * float(intensity) * 255.0 * np.clip(nh, 0.0, None) ** np.asarray(
            shininess, np.float64)
    s = np.where((nl > 0) & np.isfinite(s), s, 0.0)
    return s


def normals_from_depth(depth: ArrayLike, K: ArrayLike, labels: ArrayLike | None = None, step: int = 2,
                       mask: ArrayLike | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Camera-frame points and unit normals of a metric depth map (pinhole ``K``).

    ``P(u, v) = d [ (u - cx) / fx, (v - cy) / fy, 1 ]``; the normal is the normalised cross
    product of the central differences ``P(u + s, v) - P(u - s, v)`` and
    ``P(u, v + s) - P(u, v - s)``, turned towards the camera. NaN where a neighbour lies on
    another body (``labels``), across a crease (the one-sided differences disagree by more
    than 20 %), outside the image or outside ``mask``. Computed in float32 (normals to ~1e-5).

    Returns
    -------
    points, normals : ndarray of shape (h, w, 3)
    """
    D = np.asarray(depth, np.float32)
    K = np.asarray(K, np.float64)
    h, w = D.shape
    s = int(step)
    v, u = np.mgrid[0:h, 0:w].astype(np.float32)
    P = np.stack([(u - np.float32(K[0, 2])) / np.float32(K[0, 0]) * D,
                  (v - np.float32(K[1, 2])) / np.float32(K[1, 1]) * D, D], axis=-1)
    N = np.full(P.shape, np.nan, np.float32)
    c = P[s:h - s, s:w - s]
    pl, pr, pu, pd = P[s:h - s, :w - 2 * s], P[s:h - s, 2 * s:], P[:h - 2 * s, s:w - s], P[2 * s:, s:w - s]
    du, dv = pr - pl, pd - pu
    n = np.stack([du[..., 1] * dv[..., 2] - du[..., 2] * dv[..., 1],           # du x dv
                  du[..., 2] * dv[..., 0] - du[..., 0] * dv[..., 2],
                  du[..., 0] * dv[..., 1] - du[..., 1] * dv[..., 0]], axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        n /= np.sqrt(np.sum(n * n, axis=-1, keepdims=True))
    n *= np.where(np.sum(n * c, axis=-1, keepdims=True) > 0, -1, 1).astype(np.float32)   # n . P < 0
    sq = lambda x: np.sum(x * x, axis=-1)                                   # noqa: E731
    bad = (sq(pr - 2 * c + pl) > 0.04 * sq(du)) | (sq(pd - 2 * c + pu) > 0.04 * sq(dv))
    if labels is not None:
        L = np.asarray(labels)
        lc = L[s:h - s, s:w - s]
        bad |= ((L[s:h - s, :w - 2 * s] != lc) | (L[s:h - s, 2 * s:] != lc) | (L[:h - 2 * s, s:w - s] != lc)
                | (L[2 * s:, s:w - s] != lc))
    n[bad] = np.nan
    N[s:h - s, s:w - s] = n
    if mask is not None:
        N[~np.asarray(mask, bool)] = np.nan
    return P.astype(np.float64), N.astype(np.float64)


def undistort_rays(pixels: ArrayLike, K: ArrayLike, dist: ArrayLike) -> NDArray[np.float64]:
    """Normalised rays ``(x, y)`` (z = 1) of distorted pixels, shape (n, 2).

    ``cv2.undistortPoints`` iterated to 1e-12: the exact inverse of ``cv2.projectPoints``.
    """
    m = np.asarray(pixels, np.float64).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    return cv2.undistortPoints(m, np.asarray(K, np.float64), np.asarray(dist, np.float64), None, None, None,
                               crit).reshape(-1, 2)


def render_intrinsics(lens: LensModel) -> tuple[NDArray[np.float64], tuple[int, int]]:
    """The pinhole ``K_render`` and size of the ideal image that covers the distorted sensor.

    The ideal image has ``supersample`` times the sensor's focal length; its principal
    point and size are chosen so that the rays of every sensor border pixel fall inside
    (plus 4 px).
    """
    w, h = lens.image_size
    s = lens.supersample
    b = np.concatenate([np.stack([np.linspace(0, w - 1, 64), np.full(64, y)], 1) for y in (0, h - 1)]
                       + [np.stack([np.full(48, x), np.linspace(0, h - 1, 48)], 1) for x in (0, w - 1)])
    r = undistort_rays(b, lens.K, lens.dist)
    fx, fy = s * lens.K[0, 0], s * lens.K[1, 1]
    x0, x1 = fx * r[:, 0].min() - 4, fx * r[:, 0].max() + 4
    y0, y1 = fy * r[:, 1].min() - 4, fy * r[:, 1].max() + 4
    Kr = np.array([[fx, 0.0, -np.floor(x0)], [0.0, fy, -np.floor(y0)], [0.0, 0.0, 1.0]])
    return Kr, (int(np.ceil(x1 - np.floor(x0))) + 1, int(np.ceil(y1 - np.floor(y0))) + 1)


def sensor_maps(lens: LensModel, K_render: ArrayLike) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """``cv2.remap`` maps from the ideal image to the supersampled distorted sensor grid.

    Supersampled sensor pixel (i, j) is the sensor point ``m = ((i - (s - 1) / 2) / s,
    (j - (s - 1) / 2) / s)``; it looks along ``r = undistort(m; K, dist)``, drawn at
    ``K_render [r, 1]`` in the ideal image.
    """
    w, h = lens.image_size
    s = lens.supersample
    j, i = np.mgrid[0:h * s, 0:w * s].astype(np.float64)
    m = np.stack([(i.ravel() - (s - 1) / 2) / s, (j.ravel() - (s - 1) / 2) / s], axis=1)
    r = undistort_rays(m, lens.K, lens.dist)
    Kr = np.asarray(K_render, np.float64)
    mx = (Kr[0, 0] * r[:, 0] + Kr[0, 2]).reshape(h * s, w * s).astype(np.float32)
    my = (Kr[1, 1] * r[:, 1] + Kr[1, 2]).reshape(h * s, w * s).astype(np.float32)
    return mx, my
