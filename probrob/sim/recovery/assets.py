"""Assets of the recovery world written at run time into the cache directory.

* Workpieces: a :class:`probrob.recovery.PolyhedralModel` as a Wavefront OBJ with one
  normal per face (flat shading, sharp edges in TinyRenderer) and its faces triangulated by
  ear clipping (the L-block's faces are not convex).
* The calibration table: the :class:`probrob.recovery.CircleGrid` image
  (:func:`probrob.recovery.calibration.grid_image`) as a PNG texture on a quad whose
  vertices are in the **table frame** (mark (i, j) at ``(i s, j s, 0)``, z into the table:
  the printed face is seen from -z), so the body's pose is ``T_world_table``.

Files are named by a hash of their content and written once (same model, same file).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from probrob.recovery.calibration import CircleGrid, grid_image
from probrob.recovery.models import PolyhedralModel
from probrob.sim.cache import digest

__all__ = ["triangulate_polygon", "workpiece_obj", "write_workpiece_obj", "write_grid_table"]


def triangulate_polygon(points2d: NDArray[np.float64]) -> list[tuple[int, int, int]]:
    """Ear-clipping triangulation of a simple counter-clockwise polygon, shape (n, 2).

    An ear (i-1, i, i+1) is a convex corner (positive cross product) with no other vertex
    inside its triangle; it is cut off until three vertices remain.
    """
    P = np.asarray(points2d, np.float64)
    idx = list(range(len(P)))
    area2 = np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1])
    if area2 < 0:
        idx.reverse()
    tris = []

    def cross(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    guard = 0
    while len(idx) > 3 and guard < 10000:
        guard += 1
        n = len(idx)
        for k in range(n):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % n]
            a, b, c = P[i0], P[i1], P[i2]
            if cross(a, b, c) <= 1e-15:
                continue
            inside = False
            for j in idx:
                if j in (i0, i1, i2):
                    continue
                q = P[j]
                if cross(a, b, q) >= 0 and cross(b, c, q) >= 0 and cross(c, a, q) >= 0:
                    inside = True
                    break
            if not inside:
                tris.append((i0, i1, i2))
                del idx[k]
                break
        else:
            raise ValueError("points2d: expected a simple polygon (no ear found)")
    tris.append(tuple(idx))
    if area2 < 0:
        tris = [(a, c, b) for a, b, c in tris]
    return tris


def workpiece_obj(model: PolyhedralModel) -> str:
    """OBJ text of ``model``: per face its vertices, its outward normal, its triangles."""
    lines = [f"# probrob workpiece {model.name}", f"o {model.name}"]
    vcount = 0
    faces = []
    for k, loop in enumerate(model.faces):
        V = model.vertices[list(loop)]
        n = model.normals[k]
        u = V[1] - V[0]
        u /= np.linalg.norm(u)
        w = np.cross(n, u)
        tris = triangulate_polygon(np.column_stack([(V - V[0]) @ u, (V - V[0]) @ w]))
        for p in V:
            lines.append(f"v {p[0]:.9f} {p[1]:.9f} {p[2]:.9f}")
        lines.append(f"vn {n[0]:.9f} {n[1]:.9f} {n[2]:.9f}")
        faces += [f"f {vcount + a + 1}//{k + 1} {vcount + b + 1}//{k + 1} {vcount + c + 1}//{k + 1}"
                  for a, b, c in tris]
        vcount += len(V)
    return "\n".join(lines + faces) + "\n"


def write_workpiece_obj(model: PolyhedralModel, directory: Path) -> Path:
    """Write (once) and return ``directory/workpiece_<name>_<hash>.obj``."""
    text = workpiece_obj(model)
    path = Path(directory) / f"workpiece_{model.name}_{digest(text)}.obj"
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return path


def write_grid_table(grid: CircleGrid, directory: Path, pixels_per_metre: float = 4000.0) -> Path:
    """Write (once) the table's OBJ + MTL + PNG and return the OBJ path.

    The texture pixel x has its centre at table ``X = x / ppm - margin``
    (:func:`grid_image`), so texture coordinate 0 (the left edge of pixel 0) is at
    ``X = -(margin + 0.5 / ppm)`` and 1 at ``X = (w - 0.5) / ppm - margin``; row 0 (v = 1)
    is at the smallest Y.
    """
    key = digest(grid, float(pixels_per_metre))
    d = Path(directory)
    obj = d / f"grid_table_{key}.obj"
    if obj.is_file():
        return obj
    d.mkdir(parents=True, exist_ok=True)
    img, _ = grid_image(grid, pixels_per_metre)
    h, w = img.shape
    png = d / f"grid_table_{key}.png"
    cv2.imwrite(str(png), cv2.cvtColor(img, cv2.COLOR_GRAY2BGR))
    ppm, m = float(pixels_per_metre), grid.margin
    x0, x1 = -m - 0.5 / ppm, (w - 0.5) / ppm - m
    y0, y1 = -m - 0.5 / ppm, (h - 0.5) / ppm - m
    (d / f"grid_table_{key}.mtl").write_text(f"newmtl grid\nKa 1 1 1\nKd 1 1 1\nKs 0 0 0\nmap_Kd {png.name}\n")
    text = [f"mtllib grid_table_{key}.mtl", "o grid_table",
            f"v {x0:.9f} {y0:.9f} 0", f"v {x1:.9f} {y0:.9f} 0", f"v {x1:.9f} {y1:.9f} 0", f"v {x0:.9f} {y1:.9f} 0",
            "vt 0 1", "vt 1 1", "vt 1 0", "vt 0 0", "vn 0 0 -1", "usemtl grid",
            "f 1/1/1 3/3/1 2/2/1", "f 1/1/1 4/4/1 3/3/1", ""]
    tmp = obj.with_suffix(".tmp")
    tmp.write_text("\n".join(text))
    tmp.replace(obj)
    return obj
