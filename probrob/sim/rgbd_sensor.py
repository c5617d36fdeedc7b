"""A realistic time-of-flight RGB-D sensor (Kinect v2): the clean render in, degraded images out.

The TinyRenderer gives perfect geometry. :func:`degrade_rgbd` turns its depth and colour
into what a Kinect v2 delivers, one effect at a time, each from a published
characterisation of the sensor:

===============================  ==========================================================
effect                           model (parameter of :class:`RGBDSensorModel`)
===============================  ==========================================================
lateral noise                    each pixel reads the depth of a pixel displaced by
                                 ``N(0, lateral_std_px^2)`` in u and v, nearest pixel
                                 (Fankhauser et al. 2015, sec. V-B: lateral noise of the
                                 order of a pixel, nearly independent of the distance)
flying pixels                    at a depth edge (3 x 3 range above ``edge_jump_m``), with
                                 probability ``flying_pixel_prob``, a depth between the
                                 near and the far side, ``z_n + U(0, 1) (z_f - z_n)``: a ToF
                                 pixel mixes the returns of both surfaces (Sarbolandi,
                                 Lefloch and Kolb 2015, sec. 4.7 "mixed pixels")
axial noise                      ``sigma_z(z, theta) = a0 + a1 z + a2 z^2 +
                                 a3 z^1.5 theta^2 / (pi/2 - theta)^2`` (mm, z in m, theta
                                 the incidence angle; Fankhauser et al. 2015, eq. of
                                 sec. V-A), times ``axial_scale``
temperature drift                one depth offset per run, ``N(0, depth_bias_std_m^2)``
                                 (Lachat et al. 2015, sec. 3.1: the range drifts by
                                 millimetres while the sensor warms up)
depth quantisation               integer millimetres: ``z_q = q round(z / q)``,
                                 ``q = quantization_m`` (the Kinect v2 depth stream is
                                 uint16 mm; Lachat et al. 2015, sec. 2)
dropouts                         no return (depth 0) with probability
                                 ``dropout_prob + dark_dropout_prob * dark + glancing``:
                                 ``dark = max(0, 1 - L / dark_luminance)`` of the pixel's
                                 luminance L in [0, 1] (a dark surface reflects little IR),
                                 ``glancing`` rising from 0 at ``glancing_start_deg`` to 1 at
                                 ``glancing_end_deg`` (Sarbolandi et al. 2015, secs. 4.4
                                 and 4.6: low reflectivity and grazing angles lose the
                                 signal)
colour-depth misregistration     the depth is registered to the colour image (whose pixels,
                                 K and pose are the camera's) through an extrinsic that is
                                 off by a per-run rigid error (``misregistration_std_m``,
                                 ``misregistration_std_deg``): the registration of the two
                                 cameras is itself a calibration (Lachat et al. 2015,
                                 sec. 2.2); the colour stays sharp
===============================  ==========================================================

Per-run calibration errors (:func:`draw_calibration`): the intrinsics the user is told
(``fx, fy`` times ``1 + N(0, intrinsics_rel_std^2)``, ``cx, cy`` plus
``N(0, principal_point_std_px^2)``), and a hand-eye error, a rigid twist with
``N(0, hand_eye_std_m^2)`` per translation axis and ``N(0, hand_eye_std_deg^2)`` per
rotation axis, applied to the camera's mount transform the user is told. Rendering always
uses the true values.

Everything random is drawn from the ``rng`` given; the same seed gives the same images.

References
----------
P. Fankhauser, M. Bloesch, D. Rodriguez, R. Kaestner, M. Hutter, R. Siegwart, "Kinect v2
for Mobile Robot Navigation: Evaluation and Modeling", ICAR 2015.
H. Sarbolandi, D. Lefloch, A. Kolb, "Kinect range sensing: Structured-light versus
Time-of-Flight Kinect", Computer Vision and Image Understanding 139, 2015.
E. Lachat, H. Macher, T. Landes, P. Grussenmeyer, "Assessment and Calibration of a RGB-D
Camera (Kinect v2 Sensor) Towards a Potential Use for Close-Range 3D Modeling", Remote
Sensing 7(10), 2015.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import maximum_filter, minimum_filter
from scipy.spatial.transform import Rotation

from probrob.core.seeding import RNGLike, as_generator
from probrob.sim.schema import Field, check_table, world_error

__all__ = ["RGBDSensorModel", "Calibration", "degrade_rgbd", "draw_calibration",
           "axial_std", "incidence_angles", "dropout_probability", "depth_edges",
           "offset_transform", "SENSOR_FIELDS", "read_sensor_table"]


@dataclass(frozen=True)
class RGBDSensorModel:
    """Parameters of the realistic sensor (the ``[cameras.sensor]`` table of a world file).

    Defaults: a Kinect v2 as the module's references characterise it. Lengths in metres,
    angles in degrees, probabilities in [0, 1].
    """

    model: str = "kinect_v2"
    axial_coeffs_mm: tuple[float, float, float, float] = (1.5, -0.5, 0.3, 0.1)
    axial_scale: float = 1.0
    max_incidence_deg: float = 85.0
    lateral_std_px: float = 0.5
    edge_jump_m: float = 0.05
    flying_pixel_prob: float = 0.5
    depth_bias_std_m: float = 0.002
    quantization_m: float = 0.001
    dropout_prob: float = 0.002
    dark_dropout_prob: float = 0.2
    dark_luminance: float = 0.05
    glancing_start_deg: float = 70.0
    glancing_end_deg: float = 88.0
    misregistration_std_m: float = 0.002        # per run: the colour-depth registration
    misregistration_std_deg: float = 0.2
    intrinsics_rel_std: float = 0.0             # per run: fx, fy told (1 + e) times off
    principal_point_std_px: float = 0.0         # per run: cx, cy told off by this (px)
    hand_eye_std_m: float = 0.0                 # per run: the mount transform told, per axis
    hand_eye_std_deg: float = 0.0               # ... and per rotation axis

    def __post_init__(self) -> None:
        if self.model != "kinect_v2":
            raise ValueError(f"model: expected 'kinect_v2', got {self.model!r}")
        coeffs = tuple(self.axial_coeffs_mm)
        if len(coeffs) != 4 or not all(math.isfinite(c) for c in coeffs):
            raise ValueError(f"axial_coeffs_mm: expected 4 finite numbers [a0, a1, a2, a3], "
                             f"got {self.axial_coeffs_mm!r}")
        for f in fields(self):
            if f.name in ("model", "axial_coeffs_mm"):
                continue
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{f.name}: expected a finite number >= 0, got {value!r}")
        for name in ("flying_pixel_prob", "dropout_prob", "dark_dropout_prob"):
            if getattr(self, name) > 1:
                raise ValueError(f"{name}: expected a probability in [0, 1], got {getattr(self, name)}")
        if not 0 < self.max_incidence_deg < 90:
            raise ValueError(f"max_incidence_deg: expected an angle in (0, 90), got "
                             f"{self.max_incidence_deg}")
        if not self.glancing_start_deg < self.glancing_end_deg <= 90:
            raise ValueError(f"glancing_end_deg: expected glancing_start_deg < glancing_end_deg "
                             f"<= 90, got {self.glancing_start_deg} and {self.glancing_end_deg}")
        if self.quantization_m > 0.1:
            raise ValueError(f"quantization_m: expected a step of at most 0.1 m, got "
                             f"{self.quantization_m}")


#: The keys of a ``[cameras.sensor]`` table: the fields of :class:`RGBDSensorModel`.
SENSOR_FIELDS = {
    "model": Field("str", "kinect_v2", choices=("kinect_v2",)),
    "axial_coeffs_mm": Field("vector", RGBDSensorModel.axial_coeffs_mm, length=4),
    **{f.name: Field("float", f.default, minimum=0.0) for f in fields(RGBDSensorModel)
       if f.name not in ("model", "axial_coeffs_mm")},
}


def read_sensor_table(table: dict, where: str, file) -> RGBDSensorModel:
    """A ``[cameras.sensor]`` table as a model; a bad value is a WorldError naming the key."""
    values = check_table(table, SENSOR_FIELDS, where=where, file=file)
    try:
        return RGBDSensorModel(**values)
    except ValueError as err:            # a cross-key rule; its message starts with the key
        key, _, message = str(err).partition(": ")
        raise world_error(file, f"{where}.{key}", message) from None


@dataclass(frozen=True, eq=False)
class Calibration:
    """One run's calibration errors (:func:`draw_calibration`).

    Attributes
    ----------
    K_calibrated : ndarray of shape (3, 3)
        The intrinsics the user is told (the renders use the true ones).
    hand_eye_error : ndarray of shape (4, 4)
        ``E`` with ``T_mount_camera_told = T_mount_camera @ E``.
    registration_error : ndarray of shape (4, 4)
        Pose of the colour camera in the depth camera's frame as it really is, against the
        identity the registration assumes.
    depth_bias_m : float
        The run's depth offset (temperature drift).
    """

    K_calibrated: NDArray[np.float64]
    hand_eye_error: NDArray[np.float64]
    registration_error: NDArray[np.float64]
    depth_bias_m: float


def offset_transform(std_m: float, std_deg: float, rng: np.random.Generator) -> NDArray[np.float64]:
    """A random rigid error (4, 4): translation ``N(0, std_m^2 I)``, rotation vector
    ``N(0, std_deg^2 I)`` (degrees). Draws nothing when both are 0 (the identity)."""
    E = np.eye(4)
    if std_m > 0:
        E[:3, 3] = std_m * rng.standard_normal(3)
    if std_deg > 0:
        E[:3, :3] = Rotation.from_rotvec(np.deg2rad(std_deg) * rng.standard_normal(3)).as_matrix()
    return E


def draw_calibration(model: RGBDSensorModel, K: ArrayLike, rng: RNGLike = None) -> Calibration:
    """Draw one run's calibration errors (module docstring) for a camera with true ``K``."""
    rng = as_generator(rng)
    K_cal = np.array(K, dtype=np.float64, copy=True)
    if K_cal.shape != (3, 3):
        raise ValueError(f"K: expected shape (3, 3), got {K_cal.shape}")
    if model.intrinsics_rel_std > 0:
        K_cal[[0, 1], [0, 1]] *= 1.0 + model.intrinsics_rel_std * rng.standard_normal(2)
    if model.principal_point_std_px > 0:
        K_cal[[0, 1], [2, 2]] += model.principal_point_std_px * rng.standard_normal(2)
    hand_eye = offset_transform(model.hand_eye_std_m, model.hand_eye_std_deg, rng)
    registration = offset_transform(model.misregistration_std_m, model.misregistration_std_deg, rng)
    bias = float(model.depth_bias_std_m * rng.standard_normal()) if model.depth_bias_std_m > 0 else 0.0
    return Calibration(K_cal, hand_eye, registration, bias)


def axial_std(z: ArrayLike, theta: ArrayLike, model: RGBDSensorModel) -> NDArray[np.float64]:
    """``sigma_z(z, theta)`` in metres (Fankhauser et al. 2015, sec. V-A), times ``axial_scale``.

    ``a0 + a1 z + a2 z^2 + a3 z^1.5 theta^2 / (pi/2 - theta)^2`` mm, ``theta`` (rad) clipped
    to ``max_incidence_deg`` so the angle term stays finite.
    """
    z = np.asarray(z, dtype=np.float64)
    th = np.minimum(np.asarray(theta, dtype=np.float64), np.deg2rad(model.max_incidence_deg))
    a0, a1, a2, a3 = model.axial_coeffs_mm
    zz = np.maximum(z, 0.0)
    mm = a0 + a1 * zz + a2 * zz ** 2 + a3 * zz ** 1.5 * th ** 2 / (np.pi / 2 - th) ** 2
    return model.axial_scale * 1e-3 * np.maximum(mm, 0.0)


def _vertices(depth: NDArray[np.float64], K: NDArray[np.float64]) -> NDArray[np.float64]:
    h, w = depth.shape
    v, u = np.indices((h, w), dtype=np.float64)
    return np.stack([(u - K[0, 2]) * depth / K[0, 0], (v - K[1, 2]) * depth / K[1, 1], depth],
                    axis=-1)


def _smooth_side_difference(V: NDArray[np.float64], axis: int) -> NDArray[np.float64]:
    """Per pixel, the forward or the backward difference of ``V`` along ``axis``, whichever
    changes the depth less (so a depth edge does not tilt the normals beside it)."""
    d = np.diff(V, axis=axis)
    pad_front = [(0, 0)] * V.ndim
    pad_back = [(0, 0)] * V.ndim
    pad_front[axis], pad_back[axis] = (1, 0), (0, 1)
    backward = np.pad(d, pad_front, mode="edge")        # V(i) - V(i - 1)
    forward = np.pad(d, pad_back, mode="edge")          # V(i + 1) - V(i)
    take_forward = np.abs(forward[..., 2]) < np.abs(backward[..., 2])
    return np.where(take_forward[..., None], forward, backward)


def incidence_angles(depth: ArrayLike, K: ArrayLike) -> NDArray[np.float64]:
    """Angle (rad) between each pixel's viewing ray and its surface normal, shape (H, W).

    The normal is ``dV/du x dV/dv`` of the vertex map ``V = Z K^-1 (u, v, 1)``, each
    derivative the one-sided difference that changes the depth less (the surface on the
    pixel's own side of a depth edge). Pixels without depth give 0.
    """
    z = np.asarray(depth, dtype=np.float64)
    K = np.asarray(K, dtype=np.float64)
    ok = np.isfinite(z) & (z > 0)
    V = _vertices(np.where(ok, z, 0.0), K)
    n = np.cross(_smooth_side_difference(V, 1), _smooth_side_difference(V, 0))
    norm_n = np.linalg.norm(n, axis=-1)
    norm_v = np.linalg.norm(V, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = np.abs(np.sum(n * V, axis=-1)) / (norm_n * norm_v)
    theta = np.arccos(np.clip(np.nan_to_num(cos, nan=1.0), 0.0, 1.0))
    return np.where(ok, theta, 0.0)


def depth_edges(depth: ArrayLike, jump_m: float) -> tuple[NDArray[np.bool_], NDArray, NDArray]:
    """Pixels whose 3 x 3 neighbourhood spans more than ``jump_m`` of depth, with the
    neighbourhood's nearest and farthest depths (pixels without depth do not count)."""
    z = np.asarray(depth, dtype=np.float64)
    ok = np.isfinite(z) & (z > 0)
    z_near = minimum_filter(np.where(ok, z, np.inf), size=3, mode="nearest")
    z_far = maximum_filter(np.where(ok, z, -np.inf), size=3, mode="nearest")
    edge = ok & np.isfinite(z_near) & np.isfinite(z_far) & (z_far - z_near > jump_m)
    return edge, z_near, z_far


def dropout_probability(theta: ArrayLike, luminance: ArrayLike,
                        model: RGBDSensorModel) -> NDArray[np.float64]:
    """Probability of no return per pixel: base + dark surface + glancing angle, in [0, 1].

    ``p = dropout_prob + dark_dropout_prob max(0, 1 - L / dark_luminance) + g(theta)``,
    ``g`` the smoothstep from 0 at ``glancing_start_deg`` to 1 at ``glancing_end_deg``.
    """
    th = np.degrees(np.asarray(theta, dtype=np.float64))
    L = np.asarray(luminance, dtype=np.float64)
    dark = np.zeros_like(L) if model.dark_luminance == 0 else \
        np.clip(1.0 - L / model.dark_luminance, 0.0, 1.0)
    s = np.clip((th - model.glancing_start_deg)
                / (model.glancing_end_deg - model.glancing_start_deg), 0.0, 1.0)
    glancing = s * s * (3.0 - 2.0 * s)
    return np.clip(model.dropout_prob + model.dark_dropout_prob * dark + glancing, 0.0, 1.0)


def _misregister(depth: NDArray[np.float64], guide: NDArray[np.float64], K: NDArray[np.float64],
                 E: NDArray[np.float64]) -> NDArray[np.float64]:
    """Depth registered to the colour camera with a wrong extrinsic ``E`` (the colour camera's
    pose in the depth camera's frame, where the registration assumed the identity).

    For colour pixel ``x`` with point ``X_c = g(x) K^-1 x`` (``g`` the clean depth), the
    depth pixel is ``x_d = pi(K E X_c)`` (nearest) and ``z'(x) = z(x_d)``: the value is kept,
    as a driver's registration keeps the sensor's millimetres. Pixels without clean depth
    use the median depth for ``g``.
    """
    h, w = depth.shape
    ok = guide > 0
    g = np.where(ok, guide, np.median(guide[ok]) if ok.any() else 1.0)
    Xd = _vertices(g, K) @ E[:3, :3].T + E[:3, 3]                    # E X_c
    zd = np.maximum(Xd[..., 2], 1e-6)
    cols = np.clip(np.rint(K[0, 0] * Xd[..., 0] / zd + K[0, 2]), 0, w - 1).astype(np.intp)
    rows = np.clip(np.rint(K[1, 1] * Xd[..., 1] / zd + K[1, 2]), 0, h - 1).astype(np.intp)
    return depth[rows, cols]


def degrade_rgbd(depth: ArrayLike, rgb: ArrayLike, K: ArrayLike, model: RGBDSensorModel,
                 rng: RNGLike = None, *, calibration: Calibration | None = None,
                 theta: ArrayLike | None = None
                 ) -> tuple[NDArray[np.float32], NDArray[np.uint8]]:
    """The Kinect v2 effects of the module docstring applied to one clean frame.

    Parameters
    ----------
    depth : array_like of shape (H, W)
        Clean metric depth along the optical axis; 0, NaN or inf = no return (kept as 0).
    rgb : array_like of shape (H, W, 3), uint8
    K : array_like of shape (3, 3)
        The true intrinsics the frame was rendered with.
    model : RGBDSensorModel
    rng : int, SeedSequence or Generator
        Every random draw of the frame.
    calibration : Calibration, optional
        The run's calibration (its registration error and depth bias); default: one drawn
        from ``rng`` first.
    theta : array_like of shape (H, W), optional
        Incidence angles (rad); default: :func:`incidence_angles` of the clean depth.

    Returns
    -------
    depth : ndarray of shape (H, W), float32
        Degraded depth, 0 where there is no return.
    rgb : ndarray of shape (H, W, 3), uint8
        The colour (a copy: the depth is registered to it, with the calibration's error).
    """
    rng = as_generator(rng)
    z0 = np.asarray(depth, dtype=np.float64)
    colour = np.asarray(rgb)
    K = np.asarray(K, dtype=np.float64)
    if z0.ndim != 2:
        raise ValueError(f"depth: expected shape (H, W), got {z0.shape}")
    if colour.shape != z0.shape + (3,) or colour.dtype != np.uint8:
        raise ValueError(f"rgb: expected a uint8 array of shape {z0.shape + (3,)}, got "
                         f"{colour.dtype} {colour.shape}")
    if K.shape != (3, 3):
        raise ValueError(f"K: expected shape (3, 3), got {K.shape}")
    if not isinstance(model, RGBDSensorModel):
        raise ValueError(f"model: expected an RGBDSensorModel, got {type(model).__name__}")
    if calibration is None:
        calibration = draw_calibration(model, K, rng)
    ok0 = np.isfinite(z0) & (z0 > 0)
    z0 = np.where(ok0, z0, 0.0)
    theta = incidence_angles(z0, K) if theta is None else np.asarray(theta, dtype=np.float64)
    if theta.shape != z0.shape:
        raise ValueError(f"theta: expected shape {z0.shape}, got {theta.shape}")
    h, w = z0.shape
    # lateral noise: read the depth (and angle) of a displaced pixel, z(u + e_u, v + e_v)
    if model.lateral_std_px > 0:
        rows, cols = np.indices((h, w))
        rows = np.clip(rows + np.rint(model.lateral_std_px * rng.standard_normal((h, w))), 0, h - 1)
        cols = np.clip(cols + np.rint(model.lateral_std_px * rng.standard_normal((h, w))), 0, w - 1)
        rows, cols = rows.astype(np.intp), cols.astype(np.intp)
        z, theta = z0[rows, cols], theta[rows, cols]
    else:
        z = z0.copy()
    ok = z > 0
    # flying pixels: mixed returns between the near and the far side of a depth edge
    if model.flying_pixel_prob > 0:
        edge, z_near, z_far = depth_edges(z0, model.edge_jump_m)
        fly = edge & ok & (rng.random((h, w)) < model.flying_pixel_prob)
        mix = rng.random(int(fly.sum()))
        z[fly] = z_near[fly] + mix * (z_far[fly] - z_near[fly])
    # axial noise sigma_z(z, theta) and the run's temperature drift
    noise = axial_std(z, theta, model) * rng.standard_normal((h, w))
    z = np.where(ok, z + noise + calibration.depth_bias_m, 0.0)
    if model.quantization_m > 0:                                     # integer millimetres
        z = np.where(ok, model.quantization_m * np.rint(z / model.quantization_m), 0.0)
    # dropouts on dark and glancing surfaces
    luminance = (colour.astype(np.float64) @ np.array([0.299, 0.587, 0.114])) / 255.0
    p_drop = dropout_probability(theta, luminance, model)
    z[rng.random((h, w)) < p_drop] = 0.0
    z[z < 0] = 0.0
    if not np.array_equal(calibration.registration_error, np.eye(4)):
        z = _misregister(z, z0, K, calibration.registration_error)
    return z.astype(np.float32), colour.copy()
