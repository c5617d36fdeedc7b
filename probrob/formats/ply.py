"""Triangle meshes in PLY (ASCII or binary little-endian), the format of BOP's models.

The reader takes what BOP's ``inout.load_ply`` takes: a ``vertex`` element with ``x y z``
(optional ``nx ny nz``, ``red green blue``) and a ``face`` element whose
``vertex_indices`` (or ``vertex_index``) lists have three corners; other elements and
properties are skipped. The writer writes ASCII: ``x y z`` floats, ``red green blue``
uchar when colours are given, and ``property list uchar int vertex_indices``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.formats.errors import FormatError

__all__ = ["Mesh", "read_ply", "write_ply"]

_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
          "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
          "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
          "float64": "f8"}


@dataclass(frozen=True, eq=False)
class Mesh:
    """Vertices (n, 3), triangles (m, 3) of vertex indices, optional colours (n, 3) 0..255."""

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    colors: NDArray[np.uint8] | None = None

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=np.float64)
        f = np.asarray(self.faces, dtype=np.int64).reshape(-1, 3)
        if v.ndim != 2 or v.shape[1] != 3 or not np.all(np.isfinite(v)) or len(v) == 0:
            raise ValueError(f"vertices: expected finite (n, 3) points, got shape {v.shape}")
        if f.size and (f.min() < 0 or f.max() >= len(v)):
            raise ValueError(f"faces: expected indices in [0, {len(v)})")
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)
        if self.colors is not None:
            c = np.asarray(self.colors)
            if c.shape != v.shape:
                raise ValueError(f"colors: expected shape {v.shape}, got {c.shape}")
            object.__setattr__(self, "colors", np.clip(np.rint(c), 0, 255).astype(np.uint8))


def write_ply(path: str | os.PathLike, mesh: Mesh, *, comment: str = "") -> Path:
    """Write ``mesh`` as an ASCII PLY (``comment`` lines in the header)."""
    if not isinstance(mesh, Mesh):
        raise ValueError(f"mesh: expected a Mesh, got {type(mesh).__name__}")
    head = ["ply", "format ascii 1.0"] + [f"comment {c}" for c in comment.splitlines()]
    head += [f"element vertex {len(mesh.vertices)}", "property float x", "property float y",
             "property float z"]
    if mesh.colors is not None:
        head += ["property uchar red", "property uchar green", "property uchar blue"]
    head += [f"element face {len(mesh.faces)}", "property list uchar int vertex_indices",
             "end_header"]
    rows = []
    for k, v in enumerate(mesh.vertices):
        row = f"{v[0]:.9g} {v[1]:.9g} {v[2]:.9g}"
        if mesh.colors is not None:
            row += " {} {} {}".format(*mesh.colors[k])
        rows.append(row)
    rows += [f"3 {a} {b} {c}" for a, b, c in mesh.faces]
    path = Path(path)
    path.write_text("\n".join(head + rows) + "\n", encoding="ascii")
    return path


def _header(path: Path, data: bytes) -> tuple[str, list, int]:
    """(format, elements [(name, count, [(prop, type, list count type)])], body offset)."""
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise FormatError(path, "header", "expected 'ply' ... 'end_header'")
    nl = data.find(b"\n", end)
    lines = data[:end].decode("ascii", errors="replace").splitlines()
    fmt, elements = None, []
    for k, line in enumerate(lines, start=1):
        w = line.split()
        if not w or w[0] in ("ply", "comment", "obj_info"):
            continue
        if w[0] == "format":
            fmt = w[1] if len(w) > 1 else ""
        elif w[0] == "element" and len(w) == 3 and w[2].isdigit():
            elements.append((w[1], int(w[2]), []))
        elif w[0] == "property" and elements and len(w) == 3 and w[1] in _TYPES:
            elements[-1][2].append((w[2], _TYPES[w[1]], None))
        elif w[0] == "property" and elements and len(w) == 5 and w[1] == "list" \
                and w[2] in _TYPES and w[3] in _TYPES:
            elements[-1][2].append((w[4], _TYPES[w[3]], _TYPES[w[2]]))
        else:
            raise FormatError(path, f"header line {k}", f"cannot read {line!r}")
    if fmt not in ("ascii", "binary_little_endian"):
        raise FormatError(path, "format", f"expected ascii or binary_little_endian, got {fmt!r}")
    return fmt, elements, nl + 1


def read_ply(path: str | os.PathLike) -> Mesh:
    """Read a PLY mesh (see the module docstring).

    Raises
    ------
    FormatError
        No such file, a malformed header, no ``x y z``, a face that is not a triangle, a
        vertex index out of range, or a body shorter than the header says.
    """
    path = Path(path)
    if not path.is_file():
        raise FormatError(path, "file", "no such file")
    data = path.read_bytes()
    fmt, elements, offset = _header(path, data)
    tables: dict[str, dict[str, NDArray]] = {}
    tokens = data[offset:].split() if fmt == "ascii" else None
    pos = 0 if fmt == "ascii" else offset
    for name, count, props in elements:
        cols: dict[str, list] = {p[0]: [] for p in props}
        try:
            for _ in range(count):
                for prop, tp, list_tp in props:
                    if fmt == "ascii":
                        if list_tp is None:
                            cols[prop].append(float(tokens[pos]))
                            pos += 1
                        else:
                            n = int(tokens[pos])
                            cols[prop].append([float(x) for x in tokens[pos + 1:pos + 1 + n]])
                            pos += 1 + n
                    else:
                        if list_tp is None:
                            cols[prop].append(np.frombuffer(data, "<" + tp, 1, pos)[0])
                            pos += np.dtype(tp).itemsize
                        else:
                            n = int(np.frombuffer(data, "<" + list_tp, 1, pos)[0])
                            pos += np.dtype(list_tp).itemsize
                            cols[prop].append(np.frombuffer(data, "<" + tp, n, pos).tolist())
                            pos += n * np.dtype(tp).itemsize
        except (IndexError, ValueError):
            raise FormatError(path, f"element {name}", f"expected {count} entries as the header "
                                                       f"declares") from None
        tables[name] = cols
    vertex = tables.get("vertex", {})
    if not all(k in vertex for k in "xyz"):
        raise FormatError(path, "vertex", "expected properties x, y, z")
    v = np.column_stack([np.asarray(vertex[k], dtype=np.float64) for k in "xyz"])
    face = tables.get("face", {})
    corners = face.get("vertex_indices", face.get("vertex_index", []))
    if any(len(c) != 3 for c in corners):
        raise FormatError(path, "face", "expected triangles (3 vertex indices each)")
    f = np.asarray(corners, dtype=np.int64).reshape(-1, 3)
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        raise FormatError(path, "face", f"expected vertex indices in [0, {len(v)})")
    colors = None
    if all(k in vertex for k in ("red", "green", "blue")):
        colors = np.column_stack([vertex[k] for k in ("red", "green", "blue")])
    try:
        return Mesh(v, f, colors)
    except ValueError as err:
        raise FormatError(path, "vertex", str(err)) from None
