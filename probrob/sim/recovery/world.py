"""The mobile manipulator world of the vision fault recovery (Blessing, Lanser & Zierl, *Vision-based handling with a mobile robot*).

``worlds/recovery_cell.toml``: a kinematic mobile platform (box and wheels) carrying an
IRB 120 (``worlds/assets/irb120.urdf``, :func:`probrob.geometry.urdf.dh_to_urdf`) with a CCD
camera in the gripper at a true hand-eye transform ``X = T_flange_camera`` the estimators
never see, a calibration table with circular marks on a bracket of the platform, a toolbox
with polyhedral workpieces on a bench, one lamp and shiny surfaces; occluders are placed
by the episodes.

Example
-------
>>> from probrob.recovery import CameraSettings, box
>>> with RecoveryWorld("recovery_cell") as world:               # doctest: +SKIP
...     world.place_part(box(), make_transform(None, world.part_expected))
...     world.move_camera_to(look_at(eye, world.part_expected))
...     image = world.render(CameraSettings(focus=0.55), rng=0).image

The ``[recovery]`` table (all keys but the workpieces and shiny lists required)::

    arm, camera, platform_group            names in the world file
    dist                                   true lens distortion (k1, k2, p1, p2, k3)
    focal_length_mm, noise_std, supersample
    hand_eye_nominal_position, _rpy        the design drawing's X (planning before calibration)
    grid_cols, grid_rows, grid_spacing, grid_radius, grid_margin
    calibration_table_centre, calibration_table_yaw_deg
    part_expected, part_color, part_specular, part_shininess
    lamp_body, lamp_intensity, room_light, ring_light (the gripper's ring light, default 0)
    workpiece                              the target (a key of WORKPIECES; default "box")
    [[recovery.shiny]]       body, specular, shininess
    [[recovery.workpieces]]  model (a key of probrob.recovery.WORKPIECES), position, yaw_deg, color

Rendering: see :mod:`probrob.sim.recovery.camera` (specular, distortion, defocus,
exposure, noise).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import cv2
import numpy as np
import pybullet as p
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from probrob.core.errors import ClosedError, WorldError
from probrob.core.se3 import check_rigid, invert, make_transform
from probrob.core.seeding import RNGLike, as_generator
from probrob.geometry.analytic_ik import analytic_ik
from probrob.geometry.dh import IRB120, forward_kinematics
from probrob.recovery.calibration import CircleGrid
from probrob.recovery.models import WORKPIECES, PolyhedralModel
from probrob.recovery.planner import CameraSettings
from probrob.sim.camera import depth_from_zbuffer, projection_matrix_from_K, view_matrix_from_pose
from probrob.sim.cache import cache_folder
from probrob.sim.loading import load_texture, mesh_visual_shape
from probrob.sim.recovery.assets import write_grid_table, write_workpiece_obj
from probrob.sim.recovery.camera import (LensModel, blinn_phong_specular, circle_of_confusion, defocus,
                                        exposure_image, normals_from_depth, render_intrinsics, sensor_maps)
from probrob.sim.recovery.config import read_recovery_table
from probrob.sim.transforms import pose_matrix, pose_parts
from probrob.sim.world import World

__all__ = ["RecoveryWorld", "SimImage"]

@dataclass(frozen=True, eq=False)
class SimImage:
    """One gripper-camera image.

    Attributes
    ----------
    image : ndarray of shape (height, width), uint8
        The distorted sensor image (grey).
    T_world_camera : ndarray of shape (4, 4)
        True camera pose (ground truth).
    T_world_flange : ndarray of shape (4, 4)
        Flange pose from the joints and the platform pose (what the robot knows).
    depth : ndarray of shape (height, width)
        Metric depth on the sensor grid (m).
    """

    image: NDArray[np.uint8]
    T_world_camera: NDArray[np.float64]
    T_world_flange: NDArray[np.float64]
    depth: NDArray[np.float64]


def _planar(x: float, y: float, yaw: float) -> NDArray[np.float64]:
    return make_transform(Rotation.from_euler("z", yaw), [x, y, 0.0])


class RecoveryWorld:
    """The recovery cell in one pybullet client (DIRECT unless ``gui``); close it.

    Parameters
    ----------
    world : str or path-like
        A world name (``"recovery_cell"``) or a world file with a ``[recovery]`` table.
    cache_dir : path-like, optional
        Where the workpiece meshes and the table texture are written
        (default :func:`probrob.sim.cache.default_cache_dir` / ``recovery``).
    gui : bool

    Attributes
    ----------
    lens : LensModel
        The TRUE intrinsics, distortion and optics (scoring only).
    T_flange_camera : ndarray of shape (4, 4)
        The TRUE hand-eye transform (scoring only).
    T_flange_camera_nominal : ndarray of shape (4, 4)
        The design value (what the robot plans with before calibrating).
    grid : CircleGrid
    dh : DHTable
        IRB 120.
    part_expected : ndarray of shape (3,)
        Where the robot guiding system expects the workpiece (world).
    lamp_position, default_lamp_position : ndarray of shape (3,)
        The lamp now and as the world file hangs it.
    lamp_intensity, room_light, transmission : float
        Lamp intensity, light level of the whole cell (1 nominal) and lens transmission.
    """

    def __init__(self, world: str | os.PathLike = "recovery_cell", *, cache_dir: str | os.PathLike | None = None,
                 gui: bool = False) -> None:
        spec, cfg, shiny, pieces = read_recovery_table(world)
        path = spec.path
        cam = {c.name: c for c in spec.cameras}[cfg["camera"]]
        self.path = path
        self.cfg = cfg
        self.dh = IRB120
        self._cache = cache_folder(cache_dir, "recovery")
        try:
            self.grid = CircleGrid(cfg["grid_cols"], cfg["grid_rows"], cfg["grid_spacing"], cfg["grid_radius"],
                                   cfg["grid_margin"])
            self.lens = LensModel(cam.K, np.append(cfg["dist"], [0.0] * (5 - len(cfg["dist"]))),
                                  (cam.width, cam.height), focal_length_m=cfg["focal_length_mm"] / 1000.0,
                                  noise_std=cfg["noise_std"], supersample=cfg["supersample"])
        except ValueError as err:
            raise WorldError(f"{path}: [recovery]: {err}") from None
        self.near, self.far = cam.near, cam.far
        self.T_flange_camera = pose_matrix(cam.position, cam.orientation)
        self.T_flange_camera_nominal = make_transform(Rotation.from_euler("xyz", cfg["hand_eye_nominal_rpy"]),
                                                      cfg["hand_eye_nominal_position"])
        self.part_expected = np.array(cfg["part_expected"])
        self.workpiece = cfg["workpiece"]
        self._light_spec = spec.light
        self.lamp_position = np.array(next(b.position for b in spec.bodies if b.name == cfg["lamp_body"]))
        self.default_lamp_position = self.lamp_position.copy()
        self.lamp_intensity = cfg["lamp_intensity"]
        self.room_light = cfg["room_light"]
        self.ring_light = cfg["ring_light"]
        self.transmission = 1.0
        self.K_render, self.render_size = render_intrinsics(self.lens)
        self._maps = sensor_maps(self.lens, self.K_render)
        self.world = World(spec, gui=gui)
        try:
            self._setup(spec, cfg, shiny, pieces)
        except BaseException:
            self.world.close()
            raise

    # -- building -------------------------------------------------------------------------
    def _setup(self, spec, cfg, shiny, pieces) -> None:
        w = self.world
        c = w.client
        self.robot = w.robots[cfg["arm"]]
        self.camera = w.cameras[cfg["camera"]]
        self._T_platform = np.eye(4)                    # platform frame at the file's pose
        self._platform_bodies = {}
        for b in spec.bodies:
            if b.group == cfg["platform_group"]:
                self._platform_bodies[w.bodies[b.name]] = b.pose
        self._T_platform_arm = self.robot.base_pose
        yaw = np.radians(cfg["calibration_table_yaw_deg"])
        R = Rotation.from_euler("z", yaw) * Rotation.from_euler("x", np.pi)        # printed face up, z down
        centre = self.grid.object_points.mean(axis=0)
        self._T_platform_table = make_transform(R, np.asarray(cfg["calibration_table_centre"]) - R.apply(centre))
        obj = write_grid_table(self.grid, self._cache)
        vis = mesh_visual_shape(obj, physicsClientId=c)
        pos, orn = pose_parts(self._T_platform_table)
        self.table_body = p.createMultiBody(0, -1, vis, pos, orn, physicsClientId=c)
        tex = load_texture(obj.with_suffix(".png"), physicsClientId=c)
        p.changeVisualShape(self.table_body, -1, textureUniqueId=tex, rgbaColor=[1, 1, 1, 1], physicsClientId=c)
        self._platform_bodies[self.table_body] = self._T_platform_table
        self.lamp_body = w.bodies[cfg["lamp_body"]]
        self._shiny = {w.bodies[s["body"]]: (s["specular"], s["shininess"]) for s in shiny}
        self.workpieces = []
        for piece in pieces:
            T = make_transform(Rotation.from_euler("z", np.radians(piece["yaw_deg"])), piece["position"])
            self.workpieces.append(self._add_model(WORKPIECES[piece["model"]](), T, piece["color"]))
        self.part_body: int | None = None
        self.part_model: PolyhedralModel | None = None
        self.T_world_part: NDArray[np.float64] | None = None
        self.occluder_body: int | None = None
        self.q = np.array([0.0, 0.0, 0.0, 0.0, np.pi / 2, 0.0])
        self.set_joints(self.q)

    def _add_model(self, model: PolyhedralModel, T_world: NDArray[np.float64], color) -> int:
        c = self.world.client
        obj = write_workpiece_obj(model, self._cache)
        vis = mesh_visual_shape(obj, rgbaColor=[*color, 1.0], physicsClientId=c)
        pos, orn = pose_parts(T_world)
        return p.createMultiBody(0, -1, vis, pos, orn, physicsClientId=c)

    # -- state ----------------------------------------------------------------------------
    @property
    def client(self) -> int:
        return self.world.client

    @property
    def T_world_platform(self) -> NDArray[np.float64]:
        """The platform frame (pose in the plane) in the world, shape (4, 4)."""
        return self._T_platform.copy()

    @property
    def T_world_arm(self) -> NDArray[np.float64]:
        """The arm's base frame (DH frame 0) in the world."""
        return self._T_platform @ self._T_platform_arm

    @property
    def T_world_table(self) -> NDArray[np.float64]:
        """The calibration table frame in the world (ground truth of the mount)."""
        return self._T_platform @ self._T_platform_table

    def set_platform_pose(self, x: float, y: float, yaw: float = 0.0) -> None:
        """Drive the platform (kinematically) to ``(x, y, yaw)``: arm, bracket and table follow."""
        for name, v in (("x", x), ("y", y), ("yaw", yaw)):
            if not np.isfinite(v):
                raise ValueError(f"{name}: expected a finite number, got {v!r}")
        c = self.world.client
        self._T_platform = _planar(x, y, yaw)
        for body, T in self._platform_bodies.items():
            pos, orn = pose_parts(self._T_platform @ T)
            p.resetBasePositionAndOrientation(body, pos, orn, physicsClientId=c)
        self.robot.set_base_pose(self._T_platform @ self._T_platform_arm)

    def set_joints(self, q: ArrayLike) -> None:
        """Set the arm's joints (rad), shape (6,)."""
        q = np.asarray(q, np.float64)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q: expected 6 finite joint angles, got {q!r}")
        self.robot.set_joint_positions(dict(zip(self.dh.names, q)))
        self.q = q.copy()

    @property
    def T_world_flange(self) -> NDArray[np.float64]:
        """Flange pose from the platform pose and FK of the joints (what the robot knows)."""
        return self.T_world_arm @ forward_kinematics(self.dh, self.q)

    @property
    def T_world_camera(self) -> NDArray[np.float64]:
        """TRUE camera pose (pybullet's flange link and the true X)."""
        return self.camera.pose

    def solve_camera_pose(self, T_world_camera: ArrayLike, T_flange_camera: ArrayLike | None = None,
                          q_near: ArrayLike | None = None) -> NDArray[np.float64] | None:
        """Joints (analytic IK, nearest ``q_near``) that put the camera at ``T_world_camera``
        if the hand-eye transform were ``T_flange_camera`` (default: the nominal one); None if
        unreachable from the current platform pose."""
        X = self.T_flange_camera_nominal if T_flange_camera is None else check_rigid(T_flange_camera,
                                                                                      "T_flange_camera")
        T = invert(self.T_world_arm) @ check_rigid(T_world_camera, "T_world_camera") @ invert(X)
        sols = analytic_ik(self.dh, T)
        if len(sols) == 0:
            return None
        ref = self.q if q_near is None else np.asarray(q_near, np.float64)
        return sols[np.argmin(np.abs(sols - ref).sum(axis=1))]

    def move_camera_to(self, T_world_camera: ArrayLike, T_flange_camera: ArrayLike | None = None, *,
                       allow_base_moves: bool = True) -> bool:
        """Move the arm (and the platform if needed) so the planned camera is at the pose.

        Tries the current platform pose, then platform moves back along its heading
        (0.1 .. 0.4 m) and sideways (+-0.1 m); returns False (nothing changed) if none reaches.
        """
        q = self.solve_camera_pose(T_world_camera, T_flange_camera)
        if q is None and allow_base_moves:
            T0 = self._T_platform.copy()
            yaw = float(np.arctan2(T0[1, 0], T0[0, 0]))
            fwd, left = T0[:3, 0], T0[:3, 1]
            for back in (0.1, 0.2, 0.3, 0.4):
                for side in (0.0, 0.1, -0.1):
                    pos = T0[:3, 3] - back * fwd + side * left
                    self.set_platform_pose(pos[0], pos[1], yaw)
                    q = self.solve_camera_pose(T_world_camera, T_flange_camera)
                    if q is not None:
                        break
                if q is not None:
                    break
            if q is None:
                self.set_platform_pose(T0[0, 3], T0[1, 3], yaw)
        if q is None:
            return False
        self.set_joints(q)
        return True

    # -- scene ----------------------------------------------------------------------------
    def place_part(self, model: PolyhedralModel, T_world_object: ArrayLike, *, color=None,
                   specular: float | None = None, shininess: float | None = None) -> int:
        """Put the target workpiece at ``T_world_object`` (replacing the previous one)."""
        T = check_rigid(T_world_object, "T_world_object")
        if not isinstance(model, PolyhedralModel):
            raise ValueError(f"model: expected a PolyhedralModel, got {type(model).__name__}")
        self.remove_part()
        col = self.cfg["part_color"] if color is None else color
        self.part_body = self._add_model(model, T, col)
        self.part_model = model
        self.T_world_part = T.copy()
        ks = self.cfg["part_specular"] if specular is None else float(specular)
        al = self.cfg["part_shininess"] if shininess is None else float(shininess)
        self._shiny[self.part_body] = (ks, al)
        return self.part_body

    def remove_part(self) -> None:
        if self.part_body is not None:
            p.removeBody(self.part_body, physicsClientId=self.world.client)
            self._shiny.pop(self.part_body, None)
            self.part_body = self.part_model = self.T_world_part = None

    def place_occluder(self, T_world_occluder: ArrayLike, size: ArrayLike, color=(0.45, 0.45, 0.47)) -> int:
        """A box occluder (full extents ``size``) at ``T_world_occluder`` (replacing one)."""
        T = check_rigid(T_world_occluder, "T_world_occluder")
        s = np.asarray(size, np.float64)
        if s.shape != (3,) or not np.all(s > 0):
            raise ValueError(f"size: expected 3 positive extents, got {size!r}")
        self.remove_occluder()
        c = self.world.client
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=(s / 2).tolist(), rgbaColor=[*color, 1.0],
                                  physicsClientId=c)
        pos, orn = pose_parts(T)
        self.occluder_body = p.createMultiBody(0, -1, vis, pos, orn, physicsClientId=c)
        return self.occluder_body

    def remove_occluder(self) -> None:
        if self.occluder_body is not None:
            p.removeBody(self.occluder_body, physicsClientId=self.world.client)
            self.occluder_body = None

    def set_lighting(self, *, lamp_position: ArrayLike | None = None, lamp_intensity: float | None = None,
                     room_light: float | None = None, transmission: float | None = None) -> None:
        """Move / dim the lamp, dim the room, or cap the lens (transmission); all-or-nothing."""
        vals = {}
        if lamp_position is not None:
            lp = np.asarray(lamp_position, np.float64)
            if lp.shape != (3,) or not np.all(np.isfinite(lp)):
                raise ValueError(f"lamp_position: expected 3 finite numbers, got {lamp_position!r}")
            vals["lamp_position"] = lp
        for name, v in (("lamp_intensity", lamp_intensity), ("room_light", room_light),
                        ("transmission", transmission)):
            if v is not None:
                if not (np.isfinite(v) and v >= 0):
                    raise ValueError(f"{name}: expected a finite number >= 0, got {v!r}")
                vals[name] = float(v)
        for k, v in vals.items():
            setattr(self, k, v)
        if "lamp_position" in vals:
            pos, orn = pose_parts(make_transform(None, self.lamp_position))
            p.resetBasePositionAndOrientation(self.lamp_body, pos, orn, physicsClientId=self.world.client)

    # -- rendering ------------------------------------------------------------------------
    def _ideal(self, T_wc):
        """TinyRenderer: luminance (float), depth (m), body ids on the ideal pinhole grid."""
        W, H = self.render_size
        light = self._light_spec
        ldir = self._light_direction()
        proj = projection_matrix_from_K(self.K_render, W, H, self.near, self.far).T.ravel().tolist()
        view = view_matrix_from_pose(T_wc).T.ravel().tolist()
        _, _, rgba, zb, seg = p.getCameraImage(
            W, H, viewMatrix=view, projectionMatrix=proj, lightDirection=ldir.tolist(),
            lightColor=list(light.color), lightDistance=light.distance, shadow=int(light.shadow),
            lightAmbientCoeff=light.ambient, lightDiffuseCoeff=light.diffuse, lightSpecularCoeff=0.0,
            renderer=p.ER_TINY_RENDERER, physicsClientId=self.world.client)
        rgb = np.asarray(rgba, np.uint8).reshape(H, W, 4)[..., :3].astype(np.float32)
        grey = rgb @ np.array([0.299, 0.587, 0.114], np.float32)
        depth = depth_from_zbuffer(np.asarray(zb, np.float32).reshape(H, W), self.near, self.far).astype(np.float64)
        seg = np.asarray(seg, np.int32).reshape(H, W)
        return grey, depth, seg

    def _shading(self, grey, depth, seg, T_wc):
        """Radiance (grey levels at e = 1, f/4) on the ideal grid: lamp + ring light + specular.

        TinyRenderer shades ``albedo (a + d max(0, n . l))`` with the lamp's direction l; the
        gripper's ring light (at the camera) adds ``k_ring max(0, n . v)`` to that factor,
        so ``L = room_light grey (1 + k_ring max(0, n . v) / (a + d max(0, n . l)))`` with
        n from the depth map (crease pixels take their neighbours' factor), plus the
        Blinn-Phong term of the lamp on the shiny bodies.
        """
        P, N = normals_from_depth(depth, self.K_render, seg)
        R_cw = T_wc[:3, :3].T
        ldir = R_cw @ self._light_direction()
        with np.errstate(invalid="ignore", divide="ignore"):
            v = -P / np.linalg.norm(P, axis=-1, keepdims=True)
            nv = np.clip(np.sum(N * v, axis=-1), 0.0, None)
            nl = np.clip(N @ ldir, 0.0, None)
            a, d = self._light_spec.ambient, self._light_spec.diffuse
            F = self.ring_light * nv / np.maximum(a + d * nl, 1e-6)
        ok = np.isfinite(F)
        if not ok.all():
            num = cv2.boxFilter(np.where(ok, F, 0.0), -1, (7, 7), normalize=False)
            den = cv2.boxFilter(ok.astype(np.float64), -1, (7, 7), normalize=False)
            F = np.where(ok, F, np.where(den > 0, num / np.maximum(den, 1), 0.0))
        L = self.room_light * grey * (1.0 + F)
        return L + self.specular_image(P, N, seg, T_wc)

    def specular_image(self, P: NDArray[np.float64], N: NDArray[np.float64], seg: NDArray[np.int32],
                       T_world_camera: NDArray[np.float64]) -> NDArray[np.float64]:
        """Blinn-Phong term of the lamp (grey levels) on the shiny bodies' pixels.

        ``P``, ``N``: camera-frame points and normals (:func:`normals_from_depth`), ``seg``:
        body ids, all on the same grid.
        """
        S = np.zeros(seg.shape)
        mask = np.isin(seg, list(self._shiny))
        if not mask.any():
            return S
        r, c = np.nonzero(mask)
        ks = np.zeros(len(r))
        al = np.ones(len(r))
        body = seg[r, c]
        for b, (k, a) in self._shiny.items():
            m = body == b
            ks[m], al[m] = k, a
        lamp_c = invert(T_world_camera) @ np.append(self.lamp_position, 1.0)
        S[r, c] = blinn_phong_specular(P[r, c], N[r, c], lamp_c[:3], ks, al, self.lamp_intensity * self.room_light)
        return S

    def _light_direction(self) -> NDArray[np.float64]:
        """TinyRenderer's directional light: from the expected workpiece towards the lamp."""
        ldir = self.lamp_position - self.part_expected
        return ldir / np.linalg.norm(ldir)

    def render(self, settings: CameraSettings = CameraSettings(), rng: RNGLike = None) -> SimImage:
        """The gripper camera's grey image now (see :mod:`probrob.sim.recovery.camera`).

        Parameters
        ----------
        settings : CameraSettings
            Exposure gain, f-number, focus distance (m).
        rng : int, SeedSequence or Generator
            Sensor noise.
        """
        if not isinstance(settings, CameraSettings):
            raise ValueError(f"settings: expected a CameraSettings, got {type(settings).__name__}")
        if not settings.focus > self.lens.focal_length_m:
            raise ValueError(f"settings.focus: expected more than the focal length "
                             f"{self.lens.focal_length_m} m, got {settings.focus}")
        gen = as_generator(rng)
        T_wc = self.T_world_camera
        grey, depth, seg = self._ideal(T_wc)
        L = self._shading(grey, depth, seg, T_wc)                                # radiance at e = 1, f/4
        L *= self.transmission
        mx, my = self._maps
        w, h = self.lens.image_size
        Ls = cv2.remap(L.astype(np.float32), mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        Ds = cv2.remap(depth.astype(np.float32), mx, my, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
        L1 = cv2.resize(Ls, (w, h), interpolation=cv2.INTER_AREA).astype(np.float64)
        D1 = cv2.resize(Ds, (w, h), interpolation=cv2.INTER_AREA).astype(np.float64)
        coc = circle_of_confusion(D1, settings.focus, settings.aperture, self.lens.focal_length_m)
        blurred = defocus(L1, coc / self.lens.pixel_pitch_m, self.lens.coc_step_px)
        g = exposure_image(blurred, settings.exposure, settings.aperture)
        if self.lens.noise_std > 0:
            g = g + gen.normal(0.0, self.lens.noise_std, g.shape)
        img = np.clip(np.rint(g), 0, 255).astype(np.uint8)
        return SimImage(img, T_wc, self.T_world_flange, D1)

    # -- lifetime -------------------------------------------------------------------------
    def close(self) -> None:
        """Disconnect the physics client (safe twice)."""
        self.world.close()

    @property
    def closed(self) -> bool:
        return self.world.closed

    def __enter__(self) -> "RecoveryWorld":
        if self.world.closed:
            raise ClosedError(f"recovery world {self.path} was closed")
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"RecoveryWorld({str(self.path)!r}, {'closed' if self.closed else 'open'})"

