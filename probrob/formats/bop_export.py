"""Tracking episodes written as BOP scenes, and the tracking world's objects as BOP models.

:func:`export_tracking_scenes` runs :class:`~probrob.sim.tracking.TrackingScenario` and writes,
per episode, ``test/{scene:06d}/`` in the layout of :mod:`probrob.formats.bop`:

* one image per camera and step, ``im_id = step * n_cameras + camera index``: ``rgb/`` (the
  render), ``depth/`` (``depth_scale`` 0.1: 0.1 mm per unit, 0 beyond 6.55 m or where none),
  ``mask_visib/`` (the segmentation of the tracked object), ``mask/`` (its whole silhouette:
  the model's triangles rasterised at the true pose, joined with the visible mask);
* ``scene_camera.json``: K and ``cam_R_w2c`` / ``cam_t_w2c``, the camera pose as the robot
  knows it -- the external cameras' calibrated poses and, for the robot camera, its noisy
  odometry (what the filter is given; the truth is in ``scene_gt.json``);
* ``scene_gt_info.json``'s ``bbox_obj`` and ``px_count_all`` from ``mask`` (so clipped to
  the image, where the toolkit's renderer sees beyond it), ``px_count_valid`` the
  silhouette's pixels with depth;
* ``scene_gt.json``: the tracked object (``obj_id`` = its index in the world's
  ``[tracking] objects`` + 1) in every image, at its true pose (the other objects are not
  annotated);
* ``probrob_views.json``: which image ids make each step and which camera each is, the
  robot camera's name and the world's crop and detection settings (a reader without it
  treats each image as one single-view step).

:func:`export_models` writes ``models/obj_{id:06d}.ply`` (mm, the object frame of the
scenario: the URDF frame moved to the visual mesh's bounding-box centre) with the mesh's
colour (the URDF's ``rgba`` times the mean of its texture, if any) on every vertex, and
``models_info.json`` (diameter, bounding box; the symmetries are left out: the world file
does not state them).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Iterable

import cv2
import numpy as np

from probrob.formats.bop import bbox, image_name, mask_name, write_bop_json
from probrob.formats.ply import Mesh, write_ply
from probrob.formats.pose_error import model_info

__all__ = ["urdf_mesh", "export_models", "export_tracking_scenes", "BOP_DEPTH_SCALE",
           "silhouette"]

#: mm per depth-PNG unit of the exported scenes.
BOP_DEPTH_SCALE = 0.1


def _obj_file(path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Vertices (n, 3), triangles (polygons fanned) and the mean texture colour (or None)
    of a Wavefront OBJ file."""
    v, f, texture = [], [], None
    folder = Path(path).parent
    with open(path) as fh:
        for line in fh:
            w = line.split()
            if not w:
                continue
            if w[0] == "v":
                v.append([float(x) for x in w[1:4]])
            elif w[0] == "f":
                idx = [int(c.split("/")[0]) for c in w[1:]]
                idx = [i - 1 if i > 0 else len(v) + i for i in idx]
                f += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
            elif w[0] == "mtllib" and (folder / w[1]).is_file():
                for m in (folder / w[1]).read_text().splitlines():
                    if m.strip().startswith("map_Kd") and (folder / m.split()[-1]).is_file():
                        img = cv2.imread(str(folder / m.split()[-1]), cv2.IMREAD_COLOR)
                        if img is not None:
                            texture = img.reshape(-1, 3)[:, ::-1].mean(axis=0) / 255.0
    return np.array(v, dtype=np.float64), np.array(f, dtype=np.int64), texture


def urdf_mesh(spec: Any, name: str) -> Mesh:
    """The world body's OBJ visual meshes as one mesh in the scenario's object frame (m),
    every vertex coloured with the shape's colour."""
    import pybullet as p
    from scipy.spatial.transform import Rotation

    from probrob.sim.tracking.codebook import _body, model_center

    body = _body(spec, name)
    center = model_center(spec, name)
    c = p.connect(p.DIRECT)
    parts, faces, colors, n = [], [], [], 0
    try:
        b = p.loadURDF(str(body.urdf), globalScaling=body.scale, physicsClientId=c)
        for shape in p.getVisualShapeData(b, physicsClientId=c):
            scale, mesh, pos, quat, rgba = shape[3], shape[4].decode(), shape[5], shape[6], shape[7]
            if not mesh.endswith(".obj"):
                continue
            v, f, texture = _obj_file(mesh)
            colour = np.asarray(rgba[:3]) * (1.0 if texture is None else texture)
            parts.append(Rotation.from_quat(quat).apply(v * np.asarray(scale)) + pos - center)
            faces.append(f + n)
            colors.append(np.tile(255 * colour, (len(v), 1)))
            n += len(v)
    finally:
        p.disconnect(c)
    if not parts:
        raise ValueError(f"object: {name!r} has no OBJ visual mesh")
    return Mesh(np.concatenate(parts), np.concatenate(faces), np.concatenate(colors))


def export_models(models_dir: str | os.PathLike, spec: Any, objects: Iterable[str]) -> Path:
    """``obj_{k+1:06d}.ply`` (mm) for the k-th of ``objects`` and ``models_info.json``."""
    folder = Path(models_dir)
    folder.mkdir(parents=True, exist_ok=True)
    info = {}
    for k, name in enumerate(objects):
        mesh = urdf_mesh(spec, name)
        mm = Mesh(1000.0 * mesh.vertices, mesh.faces, mesh.colors)
        write_ply(folder / f"obj_{k + 1:06d}.ply", mm, comment=f"probrob model of {name} (mm)")
        info[k + 1] = model_info(mm.vertices)
    write_bop_json(folder / "models_info.json", info)
    return folder


def silhouette(mesh: Mesh, T_camera_object: np.ndarray, K: np.ndarray,
               shape: tuple[int, int]) -> np.ndarray:
    """The mesh's pixels (h, w) bool at a pose: its triangles in front of the camera filled."""
    X = mesh.vertices @ T_camera_object[:3, :3].T + T_camera_object[:3, 3]
    z = X[:, 2]
    uv = (X @ np.asarray(K).T)[:, :2] / np.where(z > 1e-6, z, 1.0)[:, None]
    out = np.zeros(shape, np.uint8)
    front = np.all(z[mesh.faces] > 1e-6, axis=1)
    tri = np.rint(uv[mesh.faces[front]] * 16).astype(np.int32)       # 4 fractional bits
    for t in tri:
        cv2.fillConvexPoly(out, t, 1, lineType=cv2.LINE_8, shift=4)
    return out.astype(bool)


def _write_image_set(root: Path, im_id: int, frame: Any, mask: np.ndarray,
                     full: np.ndarray) -> dict:
    """rgb, depth, masks of one image; returns its scene_gt_info entry."""
    cv2.imwrite(str(root / "rgb" / image_name(im_id)), cv2.cvtColor(frame.rgb, cv2.COLOR_RGB2BGR))
    z = np.asarray(frame.depth, dtype=np.float64)
    v = np.rint(np.where(np.isfinite(z), z, 0.0) * 1000.0 / BOP_DEPTH_SCALE)
    v[(v <= 0) | (v > 65535)] = 0
    cv2.imwrite(str(root / "depth" / image_name(im_id)), v.astype(np.uint16))
    cv2.imwrite(str(root / "mask_visib" / mask_name(im_id, 0)), 255 * mask.astype(np.uint8))
    cv2.imwrite(str(root / "mask" / mask_name(im_id, 0)), 255 * full.astype(np.uint8))
    n_all, n_vis = int(full.sum()), int(mask.sum())
    return {"bbox_obj": bbox(full), "bbox_visib": bbox(mask), "px_count_all": n_all,
            "px_count_valid": int((full & (v > 0)).sum()), "px_count_visib": n_vis,
            "visib_fract": n_vis / n_all if n_all else 0.0}


def _pose_entry(T: np.ndarray, R_key: str, t_key: str) -> dict:
    return {R_key: T[:3, :3].reshape(-1).tolist(), t_key: (1000.0 * T[:3, 3]).tolist()}


def export_tracking_scenes(out: str | os.PathLike, *, world: str = "tracking_table",
                           seeds: Iterable[int] = (0,), n_steps: int = 4,
                           object_name: str | None = None, split: str = "test") -> list[Path]:
    """One BOP scene per seed (``out/<split>/{k:06d}``) and the models (``out/models``).

    Returns
    -------
    list of Path
        The scene folders.
    """
    from probrob.sim.tracking import TrackingScenario

    scenario = TrackingScenario(world, object_name, n_steps=n_steps)
    objects = scenario.config.objects
    export_models(Path(out) / "models", scenario.spec, objects)
    folders = []
    try:
        for k, seed in enumerate(seeds):
            folders.append(_export_episode(scenario, Path(out) / split / f"{k:06d}", seed))
    finally:
        scenario.close()
    return folders


def _export_episode(scenario: Any, root: Path, seed: int) -> Path:
    from probrob.formats.bop import read_model

    for folder in ("rgb", "depth", "mask", "mask_visib"):
        (root / folder).mkdir(parents=True, exist_ok=True)
    _, info = scenario.reset(seed=seed)
    obj_id = scenario.config.objects.index(scenario.object_name) + 1
    mesh = read_model(root.parents[1] / "models", obj_id)
    cams, robot = scenario.cameras, scenario.config.robot_camera
    body = scenario.world.bodies[scenario.object_name]
    scene_camera, scene_gt, scene_info, views = {}, {}, {}, []
    for t in range(scenario.n_steps + 1):
        if t > 0:
            _, _, info = scenario.step()
        ids = []
        for c, name in enumerate(cams):
            im_id = t * len(cams) + c
            cam = scenario.world.camera(name)
            frame = scenario.rendered_[name]
            T_wc = info["T_world_camera"] if name == robot else cam.pose
            T_known = info["T_world_camera_odometry"] if name == robot else cam.pose
            T_co = np.linalg.inv(T_wc) @ scenario.T_world_object
            mask = frame.seg == body
            full = silhouette(mesh, T_co, cam.K, mask.shape) | mask
            scene_info[im_id] = [_write_image_set(root, im_id, frame, mask, full)]
            scene_camera[im_id] = {"cam_K": np.asarray(cam.K).reshape(-1).tolist(),
                                   "depth_scale": BOP_DEPTH_SCALE,
                                   **_pose_entry(np.linalg.inv(T_known), "cam_R_w2c",
                                                 "cam_t_w2c")}
            scene_gt[im_id] = [{"obj_id": obj_id, **_pose_entry(T_co, "cam_R_m2c", "cam_t_m2c")}]
            ids.append(im_id)
        views.append(ids)
    write_bop_json(root / "scene_camera.json", scene_camera)
    write_bop_json(root / "scene_gt.json", scene_gt)
    write_bop_json(root / "scene_gt_info.json", scene_info)
    c = scenario.config
    extra = {"cameras": list(cams), "robot_camera": robot, "views": views, "obj_id": obj_id,
             "object": scenario.object_name, "seed": int(seed),
             "min_object_pixels": c.min_object_pixels, "crop_size_m": c.crop_size_m,
             "codebook_distance_m": c.codebook_distance_m, "crop_pixels": c.crop_pixels,
             "light": dict(scenario.spec.light.__dict__),
             "note": "cam_R_w2c / cam_t_w2c of the robot camera are its odometry"}
    (root / "probrob_views.json").write_text(json.dumps(extra, indent=1) + "\n", encoding="utf-8")
    return root
