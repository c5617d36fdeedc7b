"""The TUM RGB-D benchmark's file formats, read and written without the benchmark's tools.

A sequence is a folder (Sturm et al., "A benchmark for the evaluation of RGB-D SLAM
systems", IROS 2012, and the benchmark's "File formats" page)::

    rgb.txt            # "timestamp filename" per line, '#' comments
    depth.txt          # the same for the depth images
    groundtruth.txt    # "timestamp tx ty tz qx qy qz qw" (optional)
    rgb/<t>.png        # 8-bit colour
    depth/<t>.png      # 16-bit, depth (m) = value / 5000, 0 = no depth

The ground-truth pose is the colour camera's optical centre and orientation in the world
(the camera frame is the optical one: x right, y down, z forward), the quaternion
scalar-last. The benchmark stores no intrinsics in the sequence: they are given per camera
(:data:`TUM_INTRINSICS`); probrob's exporter writes them to ``camera.json`` beside
``rgb.txt`` (``K``, ``width``, ``height``, ``depth_scale`` and, for the arm cell, the
ChArUco board and its pose).

Colour and depth come at their own timestamps; :func:`associate` pairs them as the
benchmark's ``associate.py`` does (every pair closer than ``max_difference``, the closest
first, each timestamp used once).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from probrob.formats.errors import FormatError
from probrob.geometry.camera import check_camera_matrix

__all__ = ["DEPTH_SCALE", "MAX_DIFFERENCE", "TUM_INTRINSICS", "Trajectory", "TumSequence",
           "read_file_list", "write_file_list", "associate", "read_trajectory",
           "write_trajectory", "read_depth_png", "write_depth_png", "read_rgb_png",
           "write_rgb_png", "read_sequence", "read_camera_json", "camera_matrix"]

#: Depth PNG value per metre.
DEPTH_SCALE = 5000.0
#: ``associate.py``'s default largest time difference of a colour-depth pair (s).
MAX_DIFFERENCE = 0.02
#: The benchmark's published intrinsics (fx, fy, cx, cy) of its Kinects (the fr1 camera
#: also has radial distortion, which probrob does not model) and ROS's default.
TUM_INTRINSICS = {"fr1": (517.3, 516.5, 318.6, 255.3), "fr2": (520.9, 521.0, 325.1, 249.7),
                  "fr3": (535.4, 539.2, 320.1, 247.6), "ros": (525.0, 525.0, 319.5, 239.5)}


def camera_matrix(fx: float, fy: float, cx: float, cy: float) -> NDArray[np.float64]:
    """K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]."""
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


# -- text files ------------------------------------------------------------------------------
def _lines(path: Path) -> list[tuple[int, list[str]]]:
    """(line number, fields) of every line that is neither empty nor a '#' comment; commas
    and tabs separate as spaces do (as in ``associate.py``)."""
    if not path.is_file():
        raise FormatError(path, "file", "no such file")
    out = []
    text = path.read_text(encoding="utf-8", errors="replace")
    for k, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        out.append((k, line.replace(",", " ").replace("\t", " ").split()))
    return out


def _timestamp(path: Path, k: int, text: str) -> float:
    try:
        t = float(text)
    except ValueError:
        raise FormatError(path, f"line {k}", f"expected a timestamp, got {text!r}") from None
    if not np.isfinite(t):
        raise FormatError(path, f"line {k}", f"expected a finite timestamp, got {text!r}")
    return t


def read_file_list(path: str | os.PathLike) -> list[tuple[float, str]]:
    """``(timestamp, filename)`` of every line of an ``rgb.txt`` / ``depth.txt``, in order.

    Raises
    ------
    FormatError
        A line without a timestamp and a file name, or a timestamp that repeats.
    """
    path = Path(path)
    out, seen = [], set()
    for k, fields in _lines(path):
        if len(fields) != 2:
            raise FormatError(path, f"line {k}", f"expected 'timestamp filename', got "
                                                 f"{len(fields)} fields")
        t = _timestamp(path, k, fields[0])
        if t in seen:
            raise FormatError(path, f"line {k}", f"timestamp {fields[0]} repeats")
        seen.add(t)
        out.append((t, fields[1]))
    return out


def write_file_list(path: str | os.PathLike, entries: Sequence[tuple[float, str]],
                    header: str) -> Path:
    """Write ``# header`` and one ``"%.6f filename"`` line per entry."""
    path = Path(path)
    lines = [f"# {line}" for line in header.splitlines()]
    lines += [f"{t:.6f} {name}" for t, name in entries]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def associate(first: Sequence[float], second: Sequence[float], *, offset: float = 0.0,
              max_difference: float = MAX_DIFFERENCE) -> list[tuple[int, int]]:
    """Index pairs ``(i, j)`` of ``first[i]`` and ``second[j]``, as ``associate.py`` pairs them.

    Every pair with ``|first[i] - (second[j] + offset)| < max_difference`` is a candidate;
    candidates are taken closest first, each index at most once; the pairs are returned in
    the order of ``first``.
    """
    a = np.asarray(first, dtype=np.float64).reshape(-1)
    b = np.asarray(second, dtype=np.float64).reshape(-1) + float(offset)
    if not max_difference > 0:
        raise ValueError(f"max_difference: expected a positive number (s), got {max_difference!r}")
    diff = np.abs(a[:, None] - b[None, :])
    i, j = np.nonzero(diff < max_difference)
    order = np.lexsort((b[j], a[i], diff[i, j]))          # sorted (diff, a, b) as associate.py
    used_a, used_b, pairs = set(), set(), []
    for k in order:
        if i[k] not in used_a and j[k] not in used_b:
            used_a.add(i[k])
            used_b.add(j[k])
            pairs.append((int(i[k]), int(j[k])))
    return sorted(pairs, key=lambda p: (a[p[0]], p[0]))


# -- trajectories ----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Trajectory:
    """Timestamped poses (T_world_camera).

    Attributes
    ----------
    timestamps : ndarray of shape (n,)
    poses : ndarray of shape (n, 4, 4)
    """

    timestamps: NDArray[np.float64]
    poses: NDArray[np.float64]

    def __post_init__(self) -> None:
        t = np.asarray(self.timestamps, dtype=np.float64).reshape(-1)
        T = np.asarray(self.poses, dtype=np.float64)
        if T.shape != (t.size, 4, 4):
            raise ValueError(f"poses: expected shape ({t.size}, 4, 4), got {T.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(T))):
            raise ValueError("timestamps / poses: expected finite values")
        object.__setattr__(self, "timestamps", t)
        object.__setattr__(self, "poses", T)

    def __len__(self) -> int:
        return int(self.timestamps.size)

    @property
    def positions(self) -> NDArray[np.float64]:
        """Translations, shape (n, 3)."""
        return self.poses[:, :3, 3]


def read_trajectory(path: str | os.PathLike) -> Trajectory:
    """A ``groundtruth.txt`` (or an estimate in the same format): ``timestamp tx ty tz qx qy
    qz qw`` per line, the quaternion normalised.

    Raises
    ------
    FormatError
        A line with other than 8 numbers, a zero quaternion, a repeated timestamp, or no pose.
    """
    path = Path(path)
    rows = []
    for k, fields in _lines(path):
        if len(fields) != 8:
            raise FormatError(path, f"line {k}", f"expected 8 numbers 'timestamp tx ty tz qx qy "
                                                 f"qz qw', got {len(fields)} fields")
        t = _timestamp(path, k, fields[0])
        try:
            v = np.array([float(x) for x in fields[1:]])
        except ValueError:
            raise FormatError(path, f"line {k}", "expected numbers tx ty tz qx qy qz qw") from None
        if not np.all(np.isfinite(v)) or np.linalg.norm(v[3:]) < 1e-12:
            raise FormatError(path, f"line {k}", "expected finite numbers and a non-zero "
                                                 "quaternion")
        if rows and t <= rows[-1][0]:
            raise FormatError(path, f"line {k}", f"expected increasing timestamps, got "
                                                 f"{fields[0]} after {rows[-1][0]:.6f}")
        rows.append((t, v))
    if not rows:
        raise FormatError(path, "file", "expected at least one pose line")
    v = np.array([r[1] for r in rows])
    T = np.tile(np.eye(4), (len(rows), 1, 1))
    T[:, :3, :3] = Rotation.from_quat(v[:, 3:]).as_matrix()
    T[:, :3, 3] = v[:, :3]
    return Trajectory(np.array([r[0] for r in rows]), T)


def write_trajectory(path: str | os.PathLike, trajectory: Trajectory, *,
                     header: str = "timestamp tx ty tz qx qy qz qw") -> Path:
    """Write ``trajectory`` as ``timestamp tx ty tz qx qy qz qw`` lines (``%.17g`` numbers,
    so the file reads back to the same floats)."""
    if not isinstance(trajectory, Trajectory):
        raise ValueError(f"trajectory: expected a Trajectory, got {type(trajectory).__name__}")
    path = Path(path)
    q = Rotation.from_matrix(trajectory.poses[:, :3, :3]).as_quat()
    lines = [f"# {line}" for line in header.splitlines()]
    for t, p, qq in zip(trajectory.timestamps, trajectory.positions, q):
        lines.append(f"{t:.6f} " + " ".join(f"{x:.17g}" for x in (*p, *qq)))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


# -- images ----------------------------------------------------------------------------------
def read_depth_png(path: str | os.PathLike, scale: float = DEPTH_SCALE) -> NDArray[np.float32]:
    """A 16-bit depth PNG in metres (value / ``scale``), NaN where the value is 0."""
    path = Path(path)
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED) if path.is_file() else None
    if raw is None:
        raise FormatError(path, "file", "no such file or not an image")
    if raw.dtype != np.uint16 or raw.ndim != 2:
        raise FormatError(path, "depth", f"expected a one-channel 16-bit PNG, got {raw.dtype} "
                                         f"with shape {raw.shape}")
    depth = raw.astype(np.float32) / np.float32(scale)
    depth[raw == 0] = np.nan
    return depth


def write_depth_png(path: str | os.PathLike, depth: ArrayLike,
                    scale: float = DEPTH_SCALE) -> Path:
    """Write metric depth as a 16-bit PNG, ``round(z scale)``; 0 where ``z`` is not finite,
    not positive, or beyond 65535 / ``scale``."""
    z = np.asarray(depth, dtype=np.float64)
    if z.ndim != 2:
        raise ValueError(f"depth: expected an (h, w) image, got shape {z.shape}")
    v = np.rint(np.where(np.isfinite(z), z, 0.0) * scale)
    v[(v <= 0) | (v > 65535)] = 0
    path = Path(path)
    if not cv2.imwrite(str(path), v.astype(np.uint16)):
        raise OSError(f"{path}: could not write the depth PNG")
    return path


def read_rgb_png(path: str | os.PathLike) -> NDArray[np.uint8]:
    """An 8-bit colour image, RGB order, shape (h, w, 3)."""
    path = Path(path)
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED) if path.is_file() else None
    if raw is None:
        raise FormatError(path, "file", "no such file or not an image")
    if raw.dtype != np.uint8 or raw.ndim != 3 or raw.shape[2] not in (3, 4):
        raise FormatError(path, "rgb", f"expected an 8-bit colour image, got {raw.dtype} with "
                                       f"shape {raw.shape}")
    return np.ascontiguousarray(cv2.cvtColor(raw[..., :3], cv2.COLOR_BGR2RGB))


def write_rgb_png(path: str | os.PathLike, rgb: ArrayLike) -> Path:
    """Write an (h, w, 3) uint8 RGB image as PNG."""
    a = np.asarray(rgb)
    if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
        raise ValueError(f"rgb: expected an (h, w, 3) uint8 image, got {a.dtype} {a.shape}")
    path = Path(path)
    if not cv2.imwrite(str(path), cv2.cvtColor(np.ascontiguousarray(a), cv2.COLOR_RGB2BGR)):
        raise OSError(f"{path}: could not write the colour PNG")
    return path


# -- a whole sequence ------------------------------------------------------------------------
def read_camera_json(path: str | os.PathLike) -> dict[str, Any]:
    """probrob's ``camera.json``: ``K`` (3 x 3), ``width``, ``height``, ``depth_scale`` and
    optional extras (``board``, ``T_base_board``), checked."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as err:
        raise FormatError(path, "file", f"expected a JSON object ({err})") from None
    if not isinstance(doc, dict):
        raise FormatError(path, "file", "expected a JSON object")
    for key in ("K", "width", "height"):
        if key not in doc:
            raise FormatError(path, key, "missing")
    try:
        K = np.array(doc["K"], dtype=np.float64)
    except (TypeError, ValueError):
        K = None
    if K is None or K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 \
            or K[1, 1] <= 0:
        raise FormatError(path, "K", "expected a 3 x 3 camera matrix with positive fx, fy")
    out = dict(doc)
    out["K"] = K
    for key in ("width", "height"):
        if not isinstance(doc[key], int) or doc[key] < 1:
            raise FormatError(path, key, f"expected a positive integer, got {doc[key]!r}")
    scale = doc.get("depth_scale", DEPTH_SCALE)
    if not isinstance(scale, (int, float)) or not scale > 0:
        raise FormatError(path, "depth_scale", f"expected a positive number, got {scale!r}")
    out["depth_scale"] = float(scale)
    return out


@dataclass(frozen=True, eq=False)
class TumSequence:
    """A checked TUM RGB-D sequence: associated frames, ground truth, camera.

    Attributes
    ----------
    root : Path
    timestamps : ndarray of shape (n,)
        The colour image's timestamp of every associated frame.
    rgb_files, depth_files : tuple of Path
        The frame's images (each exists).
    groundtruth : Trajectory or None
    K : ndarray of shape (3, 3)
    depth_scale : float
    camera : dict
        ``camera.json`` (empty without one).
    """

    root: Path
    timestamps: NDArray[np.float64]
    rgb_files: tuple[Path, ...]
    depth_files: tuple[Path, ...]
    groundtruth: Trajectory | None
    K: NDArray[np.float64]
    depth_scale: float
    camera: dict

    def __len__(self) -> int:
        return int(self.timestamps.size)

    def load(self) -> tuple[list[NDArray[np.uint8]], list[NDArray[np.float32]]]:
        """All colour and depth images (each checked before any is returned)."""
        rgbs = [read_rgb_png(p) for p in self.rgb_files]
        depths = [read_depth_png(p, self.depth_scale) for p in self.depth_files]
        for rp, dp, rgb, d in zip(self.rgb_files, self.depth_files, rgbs, depths):
            if d.shape != rgb.shape[:2]:
                raise FormatError(dp, "depth", f"expected the shape of {rp.name} "
                                               f"{rgb.shape[:2]}, got {d.shape}")
        return rgbs, depths


def read_sequence(root: str | os.PathLike, *, K: ArrayLike | None = None,
                  max_difference: float = MAX_DIFFERENCE) -> TumSequence:
    """Check a TUM sequence folder and associate its colour and depth images.

    Parameters
    ----------
    root : path
        The folder with ``rgb.txt`` and ``depth.txt`` (``groundtruth.txt`` optional).
    K : array_like of shape (3, 3), optional
        The camera matrix (e.g. ``camera_matrix(*TUM_INTRINSICS["fr1"])``); default the
        folder's ``camera.json``.
    max_difference : float
        Largest colour-depth time difference of a pair (s).

    Raises
    ------
    FormatError
        A malformed list, trajectory or ``camera.json``, a listed image that does not
        exist, no camera matrix, or no colour image with a depth image in time.
    """
    root = Path(root)
    if not root.is_dir():
        raise FormatError(root, "folder", "no such sequence folder")
    rgb = read_file_list(root / "rgb.txt")
    depth = read_file_list(root / "depth.txt")
    for name, entries in (("rgb.txt", rgb), ("depth.txt", depth)):
        for t, f in entries:
            if not (root / f).is_file():
                raise FormatError(root / name, f"timestamp {t:.6f}", f"no such image {f}")
    gt_path = root / "groundtruth.txt"
    groundtruth = read_trajectory(gt_path) if gt_path.exists() else None
    cam_path = root / "camera.json"
    camera = read_camera_json(cam_path) if cam_path.exists() else {}
    if K is None:
        if not camera:
            raise FormatError(cam_path, "file", "no camera.json: give the camera matrix K "
                                                "(e.g. TUM_INTRINSICS['fr1'])")
        K = camera["K"]
    K = check_camera_matrix(K)
    pairs = associate([t for t, _ in rgb], [t for t, _ in depth], max_difference=max_difference)
    if not pairs:
        raise FormatError(root / "depth.txt", "timestamps", f"no depth image within "
                                                            f"{max_difference} s of a colour image")
    return TumSequence(root, np.array([rgb[i][0] for i, _ in pairs]),
                       tuple(root / rgb[i][1] for i, _ in pairs),
                       tuple(root / depth[j][1] for _, j in pairs), groundtruth, K,
                       float(camera.get("depth_scale", DEPTH_SCALE)), camera)
