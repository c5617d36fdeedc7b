"""Values as JSON nodes plus arrays: the encoding of everything a recording holds.

A value is written as a JSON *node*; its arrays go to an :class:`ArrayWriter` (one ``.npz``
per part of the recording, and lossless PNG files for 8-bit images) and the node names
them. Nothing is pickled: a node names a class only as ``"module:QualName"`` and the
decoder rebuilds it through its constructor, from an allow-list (probrob's dataclasses and
enums, the classes of :data:`INIT_ARGS` and :data:`SAVED`), never by importing arbitrary
code. Classes of ``probrob.sim`` (the simulator, which needs PyBullet) are refused, so a
recording replays without it.

Nodes (every other JSON value -- null, true/false, a number, a string -- is itself):

============================================  =============================================
``[node, ...]``                               a list
``{"$tuple": [node, ...]}``                   a tuple
``{"$dict": {"key": node, ...}}``             a dict with string keys
``{"$float": "nan" | "inf" | "-inf"}``        a non-finite float
``{"$scalar": dtype, "value": v}``            a numpy scalar (``float32``, ``int64``, ...)
``{"$array": name, "dtype", "shape"}``        an ndarray: ``name`` is a key of the part's
                                              ``.npz`` or a ``images/*.png`` path; an
                                              optional ``"stored_dtype"`` says the file holds
                                              it narrowed without loss (float64 as float32)
``{"$enum": "mod:Cls", "value": node}``       an Enum member, ``Cls(value)``
``{"$object": "mod:Cls", "fields": {...}}``   a dataclass (its ``init`` fields) or a class of
                                              :data:`INIT_ARGS`: ``Cls(**fields)``
``{"$sparse": "csr", ...}``                   a ``scipy.sparse.csr_matrix`` from its
                                              ``shape``, ``data``, ``indices``, ``indptr``
``{"$saved": "mod:Cls", "file": name}``       a fitted model of :data:`SAVED`, written by its
                                              own ``save(path)`` (``.npz``), read by
                                              ``Cls.load(path)``
============================================  =============================================

Floats are written by Python's ``repr`` (``json``), so they come back bit for bit.
"""

from __future__ import annotations

import dataclasses
import enum
import importlib
import json
import math
import zipfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

from probrob.core.errors import ProbrobError

#: Classes rebuilt as ``Cls(**fields)`` from these attributes (not dataclasses).
INIT_ARGS: dict[str, tuple[str, ...]] = {
    "probrob.localization.states:GridStateSpace": ("rows", "cols", "blocked", "cell_size"),
}
#: Fitted models written by their own ``save(path)`` and read by ``Cls.load(path)``.
SAVED: tuple[str, ...] = ("probrob.tracking.encoder:PCAEncoder",
                          "probrob.tracking.encoder:DenoisingAutoencoder")
#: Modules whose classes a recording never holds (they need the simulator).
REFUSED_PREFIX = "probrob.sim"
#: 8-bit images at least this many pixels go to PNG files, the rest to the ``.npz``.
PNG_MIN_PIXELS = 256


class RecordingError(ProbrobError, ValueError):
    """A recording is missing, malformed or incomplete; the message names the file and field."""


class NotRecordable(ValueError):
    """A value has a part that a recording cannot hold (the message says which and why)."""


def qualname(cls: type) -> str:
    return f"{cls.__module__}:{cls.__qualname__}"


# -- writing -----------------------------------------------------------------------------
class ArrayWriter:
    """Collects the arrays of one part of a recording, then writes them to ``folder``.

    ``stem`` names the part's ``.npz`` (``stem.npz``); 8-bit images go to
    ``images/<stem>_<n>.png`` (lossless; colour images as RGB).
    """

    def __init__(self, folder: Path, stem: str):
        self.folder, self.stem = Path(folder), stem
        self.arrays: dict[str, np.ndarray] = {}
        self.images: dict[str, np.ndarray] = {}
        self.saved: dict[str, Any] = {}

    def put(self, a: np.ndarray) -> dict:
        node = {"$array": "", "dtype": a.dtype.str if a.dtype.byteorder == ">" else a.dtype.name,
                "shape": list(a.shape)}
        if a.dtype == np.uint8 and a.ndim in (2, 3) and a.shape[0] * a.shape[1] >= PNG_MIN_PIXELS \
                and (a.ndim == 2 or a.shape[2] in (1, 3, 4)):
            name = f"images/{self.stem}_{len(self.images):05d}.png"
            self.images[name] = a
        else:
            name = f"a{len(self.arrays):05d}"
            if a.dtype == np.float64 and a.size and np.array_equal(
                    a.astype(np.float32).astype(np.float64), a, equal_nan=True):
                node["stored_dtype"] = "float32"          # the same numbers in half the bytes
                a = a.astype(np.float32)
            self.arrays[name] = np.ascontiguousarray(a)
        node["$array"] = name
        return node

    def put_saved(self, value: Any) -> str:
        name = f"{self.stem}_model_{len(self.saved):02d}.npz"
        self.saved[name] = value
        return name

    def write(self) -> list[str]:
        """Write the files; return their names relative to ``folder``."""
        import cv2

        self.folder.mkdir(parents=True, exist_ok=True)
        out = []
        if self.arrays:
            np.savez_compressed(self.folder / f"{self.stem}.npz", **self.arrays)
            out.append(f"{self.stem}.npz")
        for name, a in self.images.items():
            path = self.folder / name
            path.parent.mkdir(parents=True, exist_ok=True)
            img = cv2.cvtColor(a, cv2.COLOR_RGB2BGR) if a.ndim == 3 and a.shape[2] == 3 else \
                cv2.cvtColor(a, cv2.COLOR_RGBA2BGRA) if a.ndim == 3 and a.shape[2] == 4 else a
            ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 9])
            if not ok:
                raise OSError(f"{path}: PNG encoding failed")
            path.write_bytes(buf.tobytes())
            out.append(name)
        for name, value in self.saved.items():
            value.save(self.folder / name)
            out.append(name)
        return out


def encode(value: Any, store: ArrayWriter, where: str = "value") -> Any:
    """The JSON node of ``value``; its arrays go to ``store``.

    Raises
    ------
    NotRecordable
        If a part of ``value`` (named by its path from ``where``) is of a type a recording
        cannot hold.
    """
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, enum.Enum):
        return {"$enum": _allowed(type(value), where), "value": encode(value.value, store, where)}
    if isinstance(value, int) and type(value) is int:
        return value
    if type(value) is float:
        return value if math.isfinite(value) else {"$float": repr(value)}
    if isinstance(value, np.generic):
        return {"$scalar": value.dtype.name, "value": encode(value.item(), store, where)}
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "biuf":
            raise NotRecordable(f"{where}: an array of dtype {value.dtype} (expected bool, "
                                "integer or float)")
        return store.put(value)
    if isinstance(value, list):
        return [encode(v, store, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, tuple) and type(value) is tuple:
        return {"$tuple": [encode(v, store, f"{where}[{i}]") for i, v in enumerate(value)]}
    if isinstance(value, dict) and type(value) is dict:
        bad = [k for k in value if not isinstance(k, str)]
        if bad:
            raise NotRecordable(f"{where}: a dict with a key {bad[0]!r} (expected string keys)")
        return {"$dict": {k: encode(v, store, f"{where}.{k}") for k, v in value.items()}}
    return _encode_object(value, store, where)


def _encode_object(value: Any, store: ArrayWriter, where: str) -> dict:
    import scipy.sparse as sp

    cls = type(value)
    if sp.issparse(value) and value.format == "csr":
        return {"$sparse": "csr", "shape": list(value.shape),
                "data": store.put(value.data), "indices": store.put(value.indices),
                "indptr": store.put(value.indptr)}
    name = _allowed(cls, where)
    if name in SAVED:
        return {"$saved": name, "file": store.put_saved(value)}
    if name in INIT_ARGS:
        names = INIT_ARGS[name]
    elif dataclasses.is_dataclass(value):
        names = tuple(f.name for f in dataclasses.fields(value) if f.init)
    else:
        raise NotRecordable(f"{where}: a {name} (not a dataclass; a recording holds probrob's "
                            "dataclasses, enums, numbers, strings, arrays and containers)")
    return {"$object": name,
            "fields": {n: encode(getattr(value, n), store, f"{where}.{n}") for n in names}}


def _allowed(cls: type, where: str) -> str:
    name = qualname(cls)
    if not cls.__module__.startswith("probrob.") or "<locals>" in cls.__qualname__:
        raise NotRecordable(f"{where}: a {name} (a recording holds classes of probrob's "
                            "modules only)")
    if cls.__module__ == REFUSED_PREFIX or cls.__module__.startswith(REFUSED_PREFIX + "."):
        raise NotRecordable(f"{where}: a {name} (the simulator's objects need PyBullet)")
    return name


# -- reading -----------------------------------------------------------------------------
class ArrayReader:
    """The arrays of one part, read whole from ``folder`` (``stem.npz`` and the PNG files).

    Every problem is a :class:`RecordingError` naming the file (and, from :func:`decode`,
    the field).
    """

    def __init__(self, folder: Path, stem: str, required: bool):
        self.folder, self.stem = Path(folder), stem
        path = self.folder / f"{stem}.npz"
        self.arrays: dict[str, np.ndarray] = {}
        if path.is_file():
            try:
                with np.load(path, allow_pickle=False) as npz:
                    self.arrays = {k: npz[k] for k in npz.files}
            except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
                raise RecordingError(f"{path}: unreadable arrays ({_short(exc)})") from None
        elif required:
            raise RecordingError(f"{path}: missing file")

    def get(self, node: dict, where: str, label: str) -> np.ndarray:
        name = node.get("$array")
        dtype, shape = node.get("dtype"), node.get("shape")
        if not isinstance(name, str) or not isinstance(dtype, str) or not isinstance(shape, list):
            raise RecordingError(f"{label}: field {where}: expected an array node with "
                                 "'$array', 'dtype' and 'shape'")
        if name.startswith("images/"):
            a = self._png(name, where, label)
            stored = dtype
        else:
            if name not in self.arrays:
                raise RecordingError(f"{self.folder / (self.stem + '.npz')}: no array {name!r} "
                                     f"(field {where} of {label})")
            a = self.arrays[name]
            stored = node.get("stored_dtype", dtype)
        if a.dtype != np.dtype(stored) or list(a.shape) != shape:
            raise RecordingError(f"{label}: field {where}: expected shape {tuple(shape)} "
                                 f"{stored}, the file holds shape {a.shape} {a.dtype}")
        return a.astype(dtype) if stored != dtype else a

    def _png(self, name: str, where: str, label: str) -> np.ndarray:
        import cv2

        path = self.folder / name
        if not path.is_file():
            raise RecordingError(f"{path}: missing file (field {where} of {label})")
        img = cv2.imdecode(np.frombuffer(path.read_bytes(), np.uint8), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise RecordingError(f"{path}: not a readable PNG image (field {where} of {label})")
        if img.ndim == 3 and img.shape[2] == 3:
            return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
        if img.ndim == 3 and img.shape[2] == 4:
            return cv2.cvtColor(img, cv2.COLOR_BGRA2RGBA)
        return img


def _short(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def decode(node: Any, arrays: ArrayReader, label: str, where: str = "value") -> Any:
    """The value of ``node`` (arrays from ``arrays``); ``label`` names the JSON file in errors.

    Raises
    ------
    RecordingError
        Naming ``label`` and the field (``where`` and the path below it).
    """
    if node is None or isinstance(node, (bool, int, float, str)):
        return node
    if isinstance(node, list):
        return [decode(v, arrays, label, f"{where}[{i}]") for i, v in enumerate(node)]
    if not isinstance(node, dict) or len([k for k in node if k.startswith("$")]) != 1:
        raise RecordingError(f"{label}: field {where}: expected a value node, got {_brief(node)}")
    kind = next(k for k in node if k.startswith("$"))
    handler = _DECODERS.get(kind)
    if handler is None:
        raise RecordingError(f"{label}: field {where}: unknown node kind {kind!r}")
    try:
        return handler(node, arrays, label, where)
    except RecordingError:
        raise
    except (ValueError, TypeError, KeyError, AttributeError) as exc:
        raise RecordingError(f"{label}: field {where}: {_short(exc)}") from None


def _brief(node: Any) -> str:
    text = json.dumps(node)[:60]
    return text + ("..." if len(text) == 60 else "")


def _cls(name: Any, label: str, where: str, allowed: Callable[[type, str], bool]) -> type:
    if not isinstance(name, str) or ":" not in name:
        raise RecordingError(f"{label}: field {where}: expected a class as 'module:Name', got {name!r}")
    module, _, qual = name.partition(":")
    if not module.startswith("probrob.") or module.startswith(REFUSED_PREFIX):
        raise RecordingError(f"{label}: field {where}: class {name} is not one a recording may name")
    try:
        obj: Any = importlib.import_module(module)
        for part in qual.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError):
        raise RecordingError(f"{label}: field {where}: no class {name}") from None
    if not isinstance(obj, type) or not allowed(obj, name):
        raise RecordingError(f"{label}: field {where}: class {name} is not one a recording may name")
    return obj


def _fields(node: dict, key: str, kind: type, label: str, where: str) -> Any:
    value = node.get(key)
    if not isinstance(value, kind):
        raise RecordingError(f"{label}: field {where}.{key}: expected a JSON {kind.__name__}")
    return value


def _d_tuple(node, arrays, label, where):
    items = _fields(node, "$tuple", list, label, where)
    return tuple(decode(v, arrays, label, f"{where}[{i}]") for i, v in enumerate(items))


def _d_dict(node, arrays, label, where):
    items = _fields(node, "$dict", dict, label, where)
    return {k: decode(v, arrays, label, f"{where}.{k}") for k, v in items.items()}


def _d_float(node, arrays, label, where):
    text = node["$float"]
    if text not in ("nan", "inf", "-inf"):
        raise RecordingError(f"{label}: field {where}: expected 'nan', 'inf' or '-inf', got {text!r}")
    return float(text)


def _d_scalar(node, arrays, label, where):
    return np.dtype(node["$scalar"]).type(node["value"])


def _d_array(node, arrays, label, where):
    return arrays.get(node, where, label)


def _d_enum(node, arrays, label, where):
    cls = _cls(node["$enum"], label, where, lambda c, n: issubclass(c, enum.Enum))
    return cls(decode(node.get("value"), arrays, label, f"{where}.value"))


def _d_object(node, arrays, label, where):
    cls = _cls(node["$object"], label, where,
               lambda c, n: n in INIT_ARGS or dataclasses.is_dataclass(c))
    fields = {k: decode(v, arrays, label, f"{where}.{k}")
              for k, v in _fields(node, "fields", dict, label, where).items()}
    return cls(**fields)


def _d_sparse(node, arrays, label, where):
    import scipy.sparse as sp

    if node["$sparse"] != "csr":
        raise RecordingError(f"{label}: field {where}: expected a 'csr' matrix")
    parts = [arrays.get(_fields(node, k, dict, label, where), f"{where}.{k}", label)
             for k in ("data", "indices", "indptr")]
    return sp.csr_matrix(tuple(parts), shape=tuple(_fields(node, "shape", list, label, where)))


def _d_saved(node, arrays, label, where):
    cls = _cls(node["$saved"], label, where, lambda c, n: n in SAVED)
    path = arrays.folder / _fields(node, "file", str, label, where)
    if not path.is_file():
        raise RecordingError(f"{path}: missing file (field {where} of {label})")
    try:
        return cls.load(path)
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        raise RecordingError(f"{path}: unreadable model ({_short(exc)}; field {where} of {label})") from None


_DECODERS = {"$tuple": _d_tuple, "$dict": _d_dict, "$float": _d_float, "$scalar": _d_scalar,
             "$array": _d_array, "$enum": _d_enum, "$object": _d_object, "$sparse": _d_sparse,
             "$saved": _d_saved}
