"""Checking the files a world names, before pybullet is asked to load them.

pybullet only prints a warning for a missing or unreadable mesh and loads the body without
it, and for a texture that is not an image it prints a warning and renders the body plain;
probrob refuses such a world up front, naming the path, the URDF and the world-file key.

What is checked: a URDF is well-formed XML whose root element is ``<robot>``; each mesh it
names exists and holds a mesh in a format pybullet reads (Wavefront OBJ with vertices and
faces, binary or ASCII STL with at least one facet, COLLADA); each texture (of a world body
or named in a URDF) exists and is an image pybullet's image loader (stb_image) reads, told
by its first bytes. A file's verdict is kept while its size and modification time stay the
same, so a world read once per run costs its asset checks once.
"""

from __future__ import annotations

import functools
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import cv2
import numpy as np

from probrob.core.errors import WorldError

_PACKAGE_PREFIX = "package://"

#: First bytes of the image formats stb_image reads (TGA has none: told by its suffix).
_IMAGE_MAGIC = {
    b"\x89PNG\r\n\x1a\n": "PNG", b"\xff\xd8\xff": "JPEG", b"BM": "BMP", b"GIF8": "GIF",
    b"8BPS": "PSD", b"#?RADIANCE": "HDR", b"#?RGBE": "HDR",
    b"P5": "PGM", b"P6": "PPM",
}
_DECODED_BY_OPENCV = ("PNG", "JPEG", "BMP", "PGM", "PPM")
_IMAGE_TEXT = "PNG, JPEG, BMP, TGA, GIF, PSD, HDR, PGM or PPM"
_OBJ_VERTEX = re.compile(rb"^[ \t]*v[ \t]+[-+.\deE]+[ \t]+[-+.\deE]+[ \t]+[-+.\deE]+", re.M)
_OBJ_FACE = re.compile(rb"^[ \t]*f[ \t]+\S+[ \t]+\S+[ \t]+\S+", re.M)


def _error(file: str | os.PathLike, key: str, message: str) -> WorldError:
    return WorldError(f"{os.fspath(file)}: key '{key}': {message}")


def check_file(path: Path, *, file: str | os.PathLike, key: str) -> None:
    """Raise :class:`WorldError` naming ``path``, ``file`` and ``key`` if ``path`` is not a file."""
    if not path.is_file():
        raise _error(file, key, f"asset not found: {path}")


def _stamp(path: Path) -> tuple[str, int, int]:
    st = path.stat()
    return str(path), st.st_size, st.st_mtime_ns


@functools.lru_cache(maxsize=1024)
def _image_problem(stamp: tuple[str, int, int]) -> str | None:
    """Why the file is not an image pybullet can read (None: it is one)."""
    path = Path(stamp[0])
    with path.open("rb") as fh:
        head = fh.read(16)
    kind = next((k for magic, k in _IMAGE_MAGIC.items() if head.startswith(magic)), None)
    if kind is None and path.suffix.lower() == ".tga" and stamp[1] > 18:
        kind = "TGA"
    if kind is None:
        return f"not an image ({_IMAGE_TEXT} expected)"
    if kind in _DECODED_BY_OPENCV:
        data = np.fromfile(path, dtype=np.uint8)
        level = cv2.utils.logging.getLogLevel()
        cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)   # the error is ours to say
        try:
            image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
        finally:
            cv2.utils.logging.setLogLevel(level)
        if image is None:
            return f"a {kind} file that does not decode (truncated or corrupt)"
    return None


@functools.lru_cache(maxsize=1024)
def _mesh_problem(stamp: tuple[str, int, int]) -> str | None:
    """Why the file is not a mesh pybullet can read (None: it is one)."""
    path, size = Path(stamp[0]), stamp[1]
    suffix = path.suffix.lower()
    data = path.read_bytes()
    if suffix == ".obj":
        if b"\0" in data[:4096] or not _OBJ_VERTEX.search(data) or not _OBJ_FACE.search(data):
            return "not a Wavefront OBJ mesh (expected 'v x y z' vertex and 'f ...' face lines)"
        return None
    if suffix == ".stl":
        if size >= 84 and size == 84 + 50 * int.from_bytes(data[80:84], "little") and size > 84:
            return None                                   # binary STL: header, count, facets
        if data.lstrip().startswith(b"solid") and b"facet" in data and b"vertex" in data:
            return None                                   # ASCII STL
        return "not an STL mesh (binary with at least one facet, or ASCII 'solid ... facet')"
    if suffix == ".dae":
        try:
            _, root = next(ET.iterparse(path, events=("start",)))
        except (ET.ParseError, StopIteration):
            return "not a COLLADA mesh (not well-formed XML)"
        if not root.tag.endswith("COLLADA"):
            return f"not a COLLADA mesh (root element <{root.tag}>)"
        return None
    return f"a mesh format pybullet does not read ({suffix or 'no suffix'}; expected .obj, .stl or .dae)"


def check_texture(path: Path, *, file: str | os.PathLike, key: str) -> None:
    """Raise :class:`WorldError` naming ``path``, ``file`` and ``key`` unless ``path`` is an
    image file pybullet can load as a texture."""
    check_file(path, file=file, key=key)
    problem = _image_problem(_stamp(path))
    if problem is not None:
        raise _error(file, key, f"texture {path}: {problem}")


def _mesh_candidates(filename: str, urdf_dir: Path) -> list[Path]:
    """Where pybullet would look for a mesh named in a URDF."""
    if filename.startswith("file://"):
        filename = filename[len("file://"):]
    if filename.startswith(_PACKAGE_PREFIX):
        rest = filename[len(_PACKAGE_PREFIX):]
        # pybullet strips "package://" and searches the URDF's folder and its parents.
        candidates = [urdf_dir / rest]
        candidates += [parent / rest for parent in list(urdf_dir.parents)[:3]]
        # ROS-style "package://<pkg>/<path>" with <pkg> a folder beside the URDF
        parts = Path(rest).parts
        if len(parts) > 1:
            candidates.append(urdf_dir / Path(*parts[1:]))
        return candidates
    path = Path(filename)
    return [path if path.is_absolute() else urdf_dir / path]


def _urdf_elements(urdf: Path) -> list[tuple[str, str, list[Path]]]:
    try:
        root = ET.parse(urdf).getroot()
    except ET.ParseError as err:
        raise WorldError(f"{urdf}: not a well-formed URDF: {err}") from None
    if root.tag != "robot":
        raise WorldError(f"{urdf}: not a URDF (root element <{root.tag}>, expected <robot>)")
    out = []
    for element in root.iter():
        if element.tag in ("mesh", "texture") and element.get("filename"):
            name = element.get("filename")
            out.append((element.tag, name, _mesh_candidates(name, urdf.parent)))
    return out


def urdf_asset_paths(urdf: Path) -> list[tuple[str, list[Path]]]:
    """Every mesh and texture file a URDF names, with the paths where each may be found.

    Returns
    -------
    list of (str, list of Path)
        The ``filename`` attribute as written and its candidate absolute paths.

    Raises
    ------
    probrob.core.WorldError
        The URDF is not well-formed XML, or its root element is not ``<robot>``.
    """
    return [(name, candidates) for _, name, candidates in _urdf_elements(urdf)]


def check_urdf_assets(urdf: Path, *, file: str | os.PathLike, key: str) -> None:
    """Check that ``urdf`` is a URDF and that every mesh/texture it names exists and is one.

    Raises
    ------
    probrob.core.WorldError
        Naming the world ``file``, the ``key``, and the URDF or the mesh or texture path.
    """
    check_file(urdf, file=file, key=key)
    try:
        elements = _urdf_elements(urdf)
    except WorldError as err:
        raise _error(file, key, str(err)) from None
    for tag, name, candidates in elements:
        found = next((c for c in candidates if c.is_file()), None)
        if found is None:
            raise _error(file, key, f"{tag} {name!r} named in {urdf} not found: "
                                    f"{candidates[0].resolve()}")
        stamp = _stamp(found)
        problem = _mesh_problem(stamp) if tag == "mesh" else _image_problem(stamp)
        if problem is not None:
            raise _error(file, key, f"{tag} {found.resolve()} named in {urdf}: {problem}")
