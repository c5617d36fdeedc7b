"""The multi-view and single-view RBPF (:class:`~probrob.tracking.MultiViewRBPF`) on a BOP
scene, with a codebook built from the model's PLY mesh, and ADD / ADD-S.

Steps and cameras: with probrob's ``probrob_views.json`` (see
:mod:`probrob.formats.bop_export`) each step is a list of image ids, one per camera; without
it every image is one step of a single camera. The camera poses the filter needs
(``T^{cr_t}_c`` and the odometry ``T^{cr_t}_{cr_{t-1}}``) come from ``cam_R_w2c`` /
``cam_t_w2c``: with W_c = T^c_w of each image,

    T^{cr_t}_c = W_{cr_t} W_c^-1,    T^{cr_t}_{cr_{t-1}} = W_{cr_t} W_{cr_{t-1}}^-1.

Observation: each view's grey image (mean of RGB / 255) with every pixel outside the
object's ``mask_visib`` set to 0, as the tracking scenario gives it; ``sees_object`` when
the mask has ``min_object_pixels``. Prior: the scenario's first detection (mask centroid,
median depth + 3 cm) per camera at step 0.

Codebook: the mesh is rendered with pybullet's TinyRenderer (a temporary OBJ with per-vertex
normals, in the mean vertex colour, in a private DIRECT client) from every viewpoint of the
grid, as the tracking world renders its URDF models
(:func:`~probrob.sim.tracking.codebook.render_body_crops`), and a PCA encoder is fitted as
:func:`~probrob.sim.tracking.codebook.object_codebook` fits it. A BOP model is one colour
per vertex (or a texture) where probrob's world renders the URDF's texture, so this
codebook is not the scenario's own; :func:`run_scene` takes a ready ``codebook`` too.

ADD / ADD-S (mm) of every step's estimate against ``scene_gt`` of the robot camera, over
the model's vertices (:mod:`probrob.formats.pose_error`).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from probrob.formats.bop import BopScene, read_model, read_scene
from probrob.formats.errors import FormatError
from probrob.formats.ply import Mesh
from probrob.formats.pose_error import add, adi, points_diameter
from probrob.formats.tracking_views import first_prior, masked_view

__all__ = ["scene_episode", "mesh_codebook", "run_scene", "write_obj"]


def write_obj(path: str | os.PathLike, mesh: Mesh) -> Path:
    """The mesh as a Wavefront OBJ with area-weighted vertex normals (for pybullet)."""
    v, f = mesh.vertices, mesh.faces
    n = np.zeros_like(v)
    face_n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    for k in range(3):
        np.add.at(n, f[:, k], face_n)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    lines = [f"v {a:.9g} {b:.9g} {c:.9g}" for a, b, c in v]
    lines += [f"vn {a:.6g} {b:.6g} {c:.6g}" for a, b, c in n]
    lines += [f"f {a + 1}//{a + 1} {b + 1}//{b + 1} {c + 1}//{c + 1}" for a, b, c in f]
    path = Path(path)
    path.write_text("\n".join(lines) + "\n", encoding="ascii")
    return path


def mesh_codebook(mesh: Mesh, grid: Any, name: str, *, distance_m: float = 0.6,
                  crop_size_m: float = 0.3, crop_pixels: int = 32, light: Any = None,
                  seed: int = 0, n_train: int = 3000) -> tuple[Any, Any]:
    """Codebook and PCA encoder of a mesh (metres, object frame at its origin), rendered
    with pybullet (module docstring)."""
    import pybullet as p

    from probrob.sim.tracking.codebook import fit_pca_codebook, render_body_crops
    from probrob.sim.worldfile import LightSpec

    colour = (np.full(3, 200.0) if mesh.colors is None else mesh.colors.mean(axis=0)) / 255
    with tempfile.TemporaryDirectory() as tmp:
        obj = write_obj(Path(tmp) / "model.obj", mesh)

        def load(c: int) -> int:
            shape = p.createVisualShape(p.GEOM_MESH, fileName=str(obj),
                                        rgbaColor=[*colour, 1.0], physicsClientId=c)
            return p.createMultiBody(0, -1, shape, physicsClientId=c)

        views = render_body_crops(load, grid, distance_m=distance_m, crop_size_m=crop_size_m,
                                  crop_pixels=crop_pixels, light=light or LightSpec())
    return fit_pca_codebook(views, grid, name, seed=seed, n_train=n_train)


def _steps(scene: BopScene) -> tuple[list[list[int]], list[str], str]:
    extra = scene.extra
    if not extra:
        return [[i] for i in scene.im_ids], ["camera"], "camera"
    path = scene.root / "probrob_views.json"
    views, cams = extra.get("views"), extra.get("cameras")
    if not isinstance(views, list) or not isinstance(cams, list) \
            or extra.get("robot_camera") not in cams:
        raise FormatError(path, "views", "expected views, cameras and robot_camera")
    for k, ids in enumerate(views):
        if not isinstance(ids, list) or len(ids) != len(cams) \
                or any(i not in scene.cameras for i in ids):
            raise FormatError(path, f"views[{k}]", f"expected {len(cams)} image ids of "
                                                   f"scene_camera.json")
    return views, cams, extra["robot_camera"]


def _annotation(scene: BopScene, im_id: int, obj_id: int) -> int:
    for k, a in enumerate(scene.annotations.get(im_id, [])):
        if a.obj_id == obj_id:
            return k
    raise FormatError(scene.root / "scene_gt.json", str(im_id), f"no annotation of obj_id "
                                                                f"{obj_id}")


def scene_episode(scene: BopScene, obj_id: int | None = None) -> dict[str, Any]:
    """The scene as the tracking scenario's episode: ``observations`` (one
    MultiViewObservation per step), ``controls`` (CameraMotion per step after the first),
    ``truth`` (n_steps, 6) ``(t, rotvec)`` of T^{cr_t}_o, ``prior`` (TranslationPrior),
    ``obj_id``, ``robot_camera``."""
    from probrob.tracking import CameraMotion, MultiViewObservation

    steps, cams, robot = _steps(scene)
    if obj_id is None:
        obj_id = scene.extra.get("obj_id") or scene.annotations[steps[0][0]][0].obj_id
    obj_id = int(obj_id)
    min_px = int(scene.extra.get("min_object_pixels", 30))
    W = {}
    for ids in steps:
        for i in ids:
            T = scene.cameras[i].T_camera_world
            if T is None and len(cams) > 1:
                raise FormatError(scene.root / "scene_camera.json", f"{i}.cam_R_w2c",
                                  "missing (a multi-view step needs every camera's pose)")
            W[i] = np.eye(4) if T is None else T
    observations, controls, truth, first = [], [], [], {}
    r = cams.index(robot)
    for t, ids in enumerate(steps):
        views = []
        for name, i in zip(cams, ids):
            mask = scene.mask_visib(i, _annotation(scene, i, obj_id))
            views.append(masked_view(scene.rgb(i), mask, scene.cameras[i].K,
                                     W[ids[r]] @ np.linalg.inv(W[i]), name, min_px))
            if t == 0:
                first[name] = (mask, scene.depth(i))
        observations.append(MultiViewObservation(tuple(views)))
        T_co = scene.annotations[ids[r]][_annotation(scene, ids[r], obj_id)].T_camera_object
        truth.append(np.r_[T_co[:3, 3], Rotation.from_matrix(T_co[:3, :3]).as_rotvec()])
        if t > 0:
            prev = steps[t - 1][r]
            ext = {name: (W[prev] @ np.linalg.inv(W[i]), W[ids[r]] @ np.linalg.inv(W[i]))
                   for name, i in zip(cams, ids) if name != robot}
            controls.append(CameraMotion(W[ids[r]] @ np.linalg.inv(W[prev]), None, ext))
    prior = first_prior(observations[0].views, first, min_px)
    if prior is None:
        raise FormatError(scene.root / "mask_visib", "step 0", f"obj_id {obj_id} is seen by "
                                                               f"no camera at the first step")
    return {"observations": observations, "controls": controls, "truth": np.array(truth),
            "prior": prior, "obj_id": obj_id, "robot_camera": robot, "cameras": cams}


def run_scene(scene: BopScene | str | os.PathLike, *, models_dir: str | os.PathLike | None = None,
              obj_id: int | None = None, codebook: tuple[Any, Any] | None = None,
              n_particles: int = 20, step_deg: float = 15.0, seed: int = 0,
              n_train: int = 3000, crop_size_m: float | None = None) -> dict[str, Any]:
    """Track the scene's object with the multi-view and the single-view RBPF.

    Parameters
    ----------
    scene : BopScene or path
    models_dir : path, optional
        Default: ``models/`` two levels above the scene (``<data set>/<split>/<scene>``).
    codebook : (Codebook, encoder), optional
        Default: built from the model's PLY (:func:`mesh_codebook`) on a ``step_deg`` grid,
        the encoder fitted on ``n_train`` augmented crops.
    crop_size_m : float, optional
        The crop side at the object (default: ``probrob_views.json``'s, else 0.3 m; a
        scene from elsewhere may want about 1.5 times its object's diameter).

    Returns
    -------
    dict
        Per estimator: ``add_mm`` and ``adds_mm`` per step, their final values, and the
        ``states`` (n_steps, 6) ``(t, rotvec)``; ``obj_id``, ``diameter_mm``.
    """
    from probrob.experiments.tracking import TrackingRBPF
    from probrob.tracking import RotationGrid

    scene = scene if isinstance(scene, BopScene) else read_scene(scene)
    ep = scene_episode(scene, obj_id)
    models = Path(models_dir) if models_dir is not None else scene.root.parents[1] / "models"
    mesh = read_model(models, ep["obj_id"])
    extra = scene.extra
    crop = float(extra.get("crop_size_m", 0.3) if crop_size_m is None else crop_size_m)
    if not crop > 0:
        raise ValueError(f"crop_size_m: expected a positive length (m), got {crop_size_m!r}")
    if codebook is None:
        from probrob.sim.worldfile import LightSpec

        light = LightSpec(**extra["light"]) if "light" in extra else None
        codebook = mesh_codebook(mesh, RotationGrid(step_deg), f"obj_{ep['obj_id']:06d}",
                                 distance_m=float(extra.get("codebook_distance_m", 0.6)),
                                 crop_size_m=crop, crop_pixels=int(extra.get("crop_pixels", 32)),
                                 light=light, seed=seed, n_train=n_train)
    points = 1000.0 * mesh.vertices
    out: dict[str, Any] = {"scene": str(scene.root), "obj_id": ep["obj_id"],
                           "n_steps": len(ep["observations"]),
                           "diameter_mm": points_diameter(points)}
    estimators = {"multi_view": None, "single_view": (ep["robot_camera"],)}
    for name, cameras in estimators.items():
        if name == "multi_view" and len(ep["cameras"]) == 1:
            continue
        f = TrackingRBPF(codebook[0], codebook[1], cameras=cameras, n_particles=n_particles,
                         crop_size_m=crop)
        f.reset(ep["prior"], rng=seed)
        states = [f.update(ep["observations"][0]).estimate().state[:6]]
        for control, obs in zip(ep["controls"], ep["observations"][1:]):
            states.append(f.step(control, obs).state[:6])
        s = np.array(states)
        errs = [(add(Rotation.from_rotvec(e[3:]).as_matrix(), 1000 * e[:3],
                     Rotation.from_rotvec(g[3:]).as_matrix(), 1000 * g[:3], points),
                 adi(Rotation.from_rotvec(e[3:]).as_matrix(), 1000 * e[:3],
                     Rotation.from_rotvec(g[3:]).as_matrix(), 1000 * g[:3], points))
                for e, g in zip(s, ep["truth"])]
        out[name] = {"add_mm": [a for a, _ in errs], "adds_mm": [b for _, b in errs],
                     "add_final_mm": errs[-1][0], "adds_final_mm": errs[-1][1],
                     "states": s.tolist()}
    return out
