"""The BOP format of object pose data sets (Hodan et al., "BOP: Benchmark for 6D object
pose estimation", ECCV 2018; the toolkit's ``docs/bop_datasets_format.md``), read with
checks and written.

A data set::

    models/models_info.json     # {obj_id: {diameter, min_x.., size_x.., symmetries_*}} (mm)
    models/obj_000001.ply       # the mesh in mm
    test/000000/                # a scene
      scene_camera.json         # {im_id: {cam_K (9, row-major), depth_scale, cam_R_w2c (9),
                                #          cam_t_w2c (mm)}}  (the pose optional)
      scene_gt.json             # {im_id: [{obj_id, cam_R_m2c (9), cam_t_m2c (mm)}, ...]}
      scene_gt_info.json        # {im_id: [{bbox_obj, bbox_visib, px_count_all,
                                #           px_count_valid, px_count_visib, visib_fract}]}
      rgb/000000.png  depth/000000.png  mask/  mask_visib/000000_000000.png

Depth in mm is the 16-bit PNG's value times ``depth_scale``; a mask's name is
``{im_id:06d}_{gt_idx:06d}.png``, gt_idx the annotation's index in ``scene_gt[im_id]``.
Boxes are ``[x, y, width, height]`` (``[-1, -1, -1, -1]`` for no pixel). probrob works in
metres: the readers convert.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from probrob.formats.errors import FormatError
from probrob.formats.ply import Mesh, read_ply

__all__ = ["BopCamera", "BopAnnotation", "BopScene", "read_scene", "read_models_info",
           "read_model", "write_bop_json", "image_name", "mask_name", "bbox"]


def image_name(im_id: int, ext: str = ".png") -> str:
    """``{im_id:06d}.png``."""
    return f"{int(im_id):06d}{ext}"


def mask_name(im_id: int, gt_idx: int) -> str:
    """``{im_id:06d}_{gt_idx:06d}.png``."""
    return f"{int(im_id):06d}_{int(gt_idx):06d}.png"


def bbox(mask: NDArray) -> list[int]:
    """``[x, y, width, height]`` of a mask's pixels (``[-1, -1, -1, -1]`` if none)."""
    v, u = np.nonzero(mask)
    if u.size == 0:
        return [-1, -1, -1, -1]
    return [int(u.min()), int(v.min()), int(u.max() - u.min() + 1), int(v.max() - v.min() + 1)]


def write_bop_json(path: str | os.PathLike, content: dict) -> Path:
    """Write ``content`` as the toolkit's ``save_json`` does: keys sorted, one per line."""
    path = Path(path)
    items = sorted(content.items(), key=lambda kv: int(kv[0]) if str(kv[0]).isdigit() else kv[0])
    body = ",\n".join(f'  "{k}": {json.dumps(v, sort_keys=True)}' for k, v in items)
    path.write_text("{\n" + body + "\n}", encoding="utf-8")
    return path


def _load_json(path: Path) -> dict:
    if not path.is_file():
        raise FormatError(path, "file", "no such file")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as err:
        raise FormatError(path, f"line {err.lineno}", f"not JSON ({err.msg})") from None
    if not isinstance(doc, dict):
        raise FormatError(path, "file", "expected a JSON object keyed by id")
    out = {}
    for k, v in doc.items():
        if not str(k).lstrip("-").isdigit():
            raise FormatError(path, repr(k), "expected an integer id as key")
        out[int(k)] = v
    return out


def _numbers(path: Path, where: str, entry: Any, key: str, n: int) -> NDArray[np.float64]:
    if not isinstance(entry, dict) or key not in entry:
        raise FormatError(path, f"{where}.{key}", "missing")
    try:
        a = np.array(entry[key], dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.size != n or not np.all(np.isfinite(a)):
        raise FormatError(path, f"{where}.{key}", f"expected {n} finite numbers")
    return a


def _rotation(path: Path, where: str, entry: Any, key: str) -> NDArray[np.float64]:
    R = _numbers(path, where, entry, key, 9).reshape(3, 3)
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-4 or np.linalg.det(R) < 0:
        raise FormatError(path, f"{where}.{key}", "expected a rotation matrix (row-major 9)")
    return R


@dataclass(frozen=True, eq=False)
class BopCamera:
    """One image's camera: K, depth_scale (mm per PNG unit), T_camera_world (m) or None."""

    K: NDArray[np.float64]
    depth_scale: float
    T_camera_world: NDArray[np.float64] | None


@dataclass(frozen=True, eq=False)
class BopAnnotation:
    """One object instance in one image: obj_id and T_camera_object (m)."""

    obj_id: int
    T_camera_object: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class BopScene:
    """A checked BOP scene folder.

    Attributes
    ----------
    root : Path
    im_ids : tuple of int
        Sorted image ids (those of ``scene_camera.json``).
    cameras : dict im_id -> BopCamera
    annotations : dict im_id -> list of BopAnnotation
    gt_info : dict im_id -> list of dict, or None
    extra : dict
        ``probrob_views.json`` (empty without one).
    """

    root: Path
    im_ids: tuple[int, ...]
    cameras: dict[int, BopCamera]
    annotations: dict[int, list[BopAnnotation]]
    gt_info: dict[int, list[dict]] | None
    extra: dict = field(default_factory=dict)

    def rgb(self, im_id: int) -> NDArray[np.uint8]:
        """Colour image (h, w, 3) uint8, RGB."""
        path = self._image("rgb", im_id)
        raw = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if raw is None:
            raise FormatError(path, "file", "not an image")
        return cv2.cvtColor(raw, cv2.COLOR_BGR2RGB)

    def depth(self, im_id: int) -> NDArray[np.float32]:
        """Depth (m), NaN where the PNG is 0."""
        path = self._image("depth", im_id)
        raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if raw is None or raw.dtype != np.uint16 or raw.ndim != 2:
            raise FormatError(path, "depth", "expected a one-channel 16-bit PNG, got "
                              + ("no image" if raw is None else f"{raw.dtype} {raw.shape}"))
        z = raw.astype(np.float32) * np.float32(self.cameras[im_id].depth_scale / 1000.0)
        z[raw == 0] = np.nan
        return z

    def mask_visib(self, im_id: int, gt_idx: int) -> NDArray[np.bool_]:
        """The visible-part mask of annotation ``gt_idx`` of image ``im_id``."""
        path = self.root / "mask_visib" / mask_name(im_id, gt_idx)
        raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED) if path.is_file() else None
        if raw is None or raw.ndim != 2:
            raise FormatError(path, "file", "expected a one-channel mask PNG")
        return raw > 0

    def _image(self, folder: str, im_id: int) -> Path:
        for ext in (".png", ".jpg", ".tif"):
            p = self.root / folder / image_name(im_id, ext)
            if p.is_file():
                return p
        raise FormatError(self.root / folder / image_name(im_id), "file", "no such image")


def read_scene(root: str | os.PathLike, *, need_images: tuple[str, ...] = ("rgb", "depth")
               ) -> BopScene:
    """Read and check a BOP scene folder (every JSON entry; that each image and visible
    mask exists), nothing returned half-read.

    Raises
    ------
    FormatError
        Naming the file and the field (``scene_gt.json: 3[0].cam_t_m2c``).
    """
    root = Path(root)
    if not root.is_dir():
        raise FormatError(root, "folder", "no such scene folder")
    p_cam, p_gt = root / "scene_camera.json", root / "scene_gt.json"
    cameras = {}
    for im_id, entry in _load_json(p_cam).items():
        K = _numbers(p_cam, str(im_id), entry, "cam_K", 9).reshape(3, 3)
        if K[0, 0] <= 0 or K[1, 1] <= 0:
            raise FormatError(p_cam, f"{im_id}.cam_K", "expected positive focal lengths")
        scale = entry.get("depth_scale", 1.0)
        if not isinstance(scale, (int, float)) or not scale > 0:
            raise FormatError(p_cam, f"{im_id}.depth_scale", f"expected a positive number, "
                                                            f"got {scale!r}")
        T = None
        if "cam_R_w2c" in entry or "cam_t_w2c" in entry:
            T = np.eye(4)
            T[:3, :3] = _rotation(p_cam, str(im_id), entry, "cam_R_w2c")
            T[:3, 3] = _numbers(p_cam, str(im_id), entry, "cam_t_w2c", 3) / 1000.0
        cameras[im_id] = BopCamera(K, float(scale), T)
    annotations = {}
    for im_id, entries in _load_json(p_gt).items():
        if im_id not in cameras:
            raise FormatError(p_gt, str(im_id), "image id not in scene_camera.json")
        if not isinstance(entries, list):
            raise FormatError(p_gt, str(im_id), "expected a list of annotations")
        anns = []
        for k, e in enumerate(entries):
            where = f"{im_id}[{k}]"
            T = np.eye(4)
            T[:3, :3] = _rotation(p_gt, where, e, "cam_R_m2c")
            T[:3, 3] = _numbers(p_gt, where, e, "cam_t_m2c", 3) / 1000.0
            if not isinstance(e.get("obj_id"), int) or e["obj_id"] < 1:
                raise FormatError(p_gt, f"{where}.obj_id", "expected a positive integer")
            anns.append(BopAnnotation(e["obj_id"], T))
            if not (root / "mask_visib" / mask_name(im_id, k)).is_file():
                raise FormatError(root / "mask_visib" / mask_name(im_id, k), "file",
                                  "no such mask")
        annotations[im_id] = anns
    p_info = root / "scene_gt_info.json"
    gt_info = None
    if p_info.exists():
        gt_info = _load_json(p_info)
        for im_id, anns in annotations.items():
            infos = gt_info.get(im_id)
            if not isinstance(infos, list) or len(infos) != len(anns):
                raise FormatError(p_info, str(im_id), f"expected {len(anns)} entries as in "
                                                      f"scene_gt.json")
            for k, info in enumerate(infos):
                for key in ("bbox_obj", "bbox_visib"):
                    _numbers(p_info, f"{im_id}[{k}]", info, key, 4)
                for key in ("px_count_all", "px_count_valid", "px_count_visib", "visib_fract"):
                    _numbers(p_info, f"{im_id}[{k}]", info, key, 1)
    extra = {}
    if (root / "probrob_views.json").exists():
        try:
            extra = json.loads((root / "probrob_views.json").read_text(encoding="utf-8"))
        except json.JSONDecodeError as err:
            raise FormatError(root / "probrob_views.json", f"line {err.lineno}", err.msg) from None
    scene = BopScene(root, tuple(sorted(cameras)), cameras, annotations, gt_info, extra)
    for im_id in scene.im_ids:
        for folder in need_images:
            scene._image(folder, im_id)
    return scene


def read_models_info(path: str | os.PathLike) -> dict[int, dict]:
    """``models_info.json``, each entry checked for ``diameter`` (mm) and its symmetries'
    shapes (``symmetries_discrete``: 16 numbers each, ``symmetries_continuous``: ``axis``
    and ``offset``)."""
    path = Path(path)
    info = _load_json(path)
    for obj_id, e in info.items():
        d = _numbers(path, str(obj_id), e, "diameter", 1)
        if d[0] <= 0:
            raise FormatError(path, f"{obj_id}.diameter", "expected a positive length (mm)")
        for k, s in enumerate(e.get("symmetries_discrete", [])):
            _numbers(path, f"{obj_id}.symmetries_discrete[{k}]", {"m": s}, "m", 16)
        for k, s in enumerate(e.get("symmetries_continuous", [])):
            _numbers(path, f"{obj_id}.symmetries_continuous[{k}]", s, "axis", 3)
            _numbers(path, f"{obj_id}.symmetries_continuous[{k}]", s, "offset", 3)
    return info


def read_model(models_dir: str | os.PathLike, obj_id: int) -> Mesh:
    """``models/obj_{obj_id:06d}.ply`` in metres (BOP stores mm)."""
    mesh = read_ply(Path(models_dir) / f"obj_{int(obj_id):06d}.ply")
    return Mesh(mesh.vertices / 1000.0, mesh.faces, mesh.colors)
