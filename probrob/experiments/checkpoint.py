"""Saved runs: every finished run of a comparison on disk as it finishes, and resuming from them.

A comparison given a runs folder (``compare(..., runs_dir=...)``; ``probrob compare --out
DIR`` uses ``DIR/runs``) writes there

- ``comparison.json``: what the comparison is (scenario, estimators, seed, runs, world,
  options, profile, belief frames, package versions), written before the first run;
- ``run-0007.json``: the record of run (task) 7, written as soon as it finishes, through a
  temporary file and a rename (:func:`probrob.experiments.outputs.atomic_path`). A scenario
  whose ``run`` hook calls the parallel executor more than once gets ``call2-run-0007.json``
  and so on for the later calls.

``resume=True`` reads ``comparison.json``, refuses a different comparison with one line
naming what differs, loads the finished runs and runs only the others (a folder without
``comparison.json`` has nothing to resume: the comparison starts afresh). A run file that is
not a complete record is an error naming the file (the writer renames only complete
files, so such a file was damaged after it was written: delete it to run it again).

Records are JSON written by a lossless codec (:func:`encode`, :func:`decode`): numpy arrays
keep their dtype and shape, tuples stay tuples, NaN and infinities survive, and floats are
written with ``repr`` (exact). The document built from loaded runs therefore equals, bit for
bit, the one an uninterrupted comparison builds; the executor sends every record through
the codec whenever runs are saved, so both paths build from the same values. No pickle.
"""

from __future__ import annotations

import contextlib
import contextvars
import json
import math
import re
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from probrob.experiments.outputs import TMP_MARK, write_text_atomic

_TAG = "__probrob__"
FORMAT = 1
COMPARISON_FILE = "comparison.json"
_RUN_FILE = re.compile(r"^(?:call(\d+)-)?run-(\d{4,})\.json$")


# -- the codec ----------------------------------------------------------------------------
def _array(a: np.ndarray) -> dict:
    if a.dtype.kind not in "biufU":
        raise ValueError(f"run record: cannot save an array of dtype {a.dtype} "
                         "(expected booleans, integers, floats or text)")
    flat = a.ravel().tolist()
    out = {_TAG: "ndarray", "dtype": a.dtype.str, "shape": list(a.shape), "v": flat}
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        out["v"] = [x if math.isfinite(x) else repr(x) for x in flat]
        out["nonfinite"] = True
    return out


def encode(obj: Any) -> Any:
    """``obj`` as JSON values that :func:`decode` turns back into an equal object of the same types.

    Accepts None, bool, int, float (NaN and infinities too), str, lists, tuples, dicts,
    numpy arrays of booleans, numbers or text and numpy scalars.

    Raises
    ------
    ValueError
        For anything else (named by type): a record that cannot be saved exactly is not saved.
    """
    if isinstance(obj, np.ndarray):
        return _array(obj)
    if isinstance(obj, np.generic):
        return {_TAG: "scalar", "dtype": obj.dtype.str, "v": _array(np.asarray(obj))["v"][0]}
    if obj is None or isinstance(obj, (bool, str, int)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else {_TAG: "float", "v": repr(obj)}
    if isinstance(obj, list):
        return [encode(v) for v in obj]
    if isinstance(obj, tuple):
        return {_TAG: "tuple", "v": [encode(v) for v in obj]}
    if isinstance(obj, dict):
        if _TAG not in obj and all(isinstance(k, str) for k in obj):
            return {k: encode(v) for k, v in obj.items()}
        return {_TAG: "dict", "v": [[encode(k), encode(v)] for k, v in obj.items()]}
    raise ValueError(f"run record: cannot save a {type(obj).__name__} (expected numbers, text, "
                     "lists, tuples, dicts and numpy arrays)")


def decode(obj: Any) -> Any:
    """The object :func:`encode` was given."""
    if isinstance(obj, list):
        return [decode(v) for v in obj]
    if not isinstance(obj, dict):
        return obj
    kind = obj.get(_TAG)
    if kind is None:
        return {k: decode(v) for k, v in obj.items()}
    if kind in ("ndarray", "scalar"):
        values = obj["v"] if kind == "ndarray" else [obj["v"]]
        if obj.get("nonfinite") or kind == "scalar":
            values = [float(v) if isinstance(v, str) else v for v in values]
        arr = np.array(values, dtype=np.dtype(obj["dtype"]))
        return arr.reshape(obj["shape"]) if kind == "ndarray" else arr[0]
    if kind == "float":
        return float(obj["v"])
    if kind == "tuple":
        return tuple(decode(v) for v in obj["v"])
    if kind == "dict":
        return {decode(k): decode(v) for k, v in obj["v"]}
    raise ValueError(f"run record: unknown tag {kind!r}")


def roundtrip(obj: Any) -> Any:
    """``decode(encode(obj))`` through JSON text (what a saved and loaded record is)."""
    return decode(json.loads(json.dumps(encode(obj), allow_nan=False)))


# -- the store ----------------------------------------------------------------------------
def task_name(fn: Any) -> str:
    """``module:qualname`` of a task's function (what a run file says it is a run of)."""
    fn = getattr(fn, "func", fn)          # functools.partial
    return f"{getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', type(fn).__name__)}"


def _describe(value: Any) -> str:
    text = json.dumps(value, sort_keys=True)
    return text if len(text) <= 60 else text[:57] + "..."


class RunStore:
    """The runs folder of one comparison (module docstring).

    Parameters
    ----------
    folder : path
        Where ``comparison.json`` and the run files go (created if missing).
    comparison : dict
        JSON values saying what the comparison is; ``resume`` refuses a folder whose
        ``comparison.json`` differs in any key.
    resume : bool
        Keep and load the runs already in ``folder`` (else they are deleted first).
    """

    def __init__(self, folder: Any, comparison: dict[str, Any], resume: bool = False) -> None:
        self.folder = Path(folder)
        self.comparison = json.loads(json.dumps(comparison))
        self.resume = bool(resume)
        self._calls = 0
        self._open()

    def _open(self) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        for tmp in self.folder.glob(f".*{TMP_MARK}*"):        # a write cut short by a kill
            tmp.unlink(missing_ok=True)
        saved = self.folder / COMPARISON_FILE
        if self.resume and saved.exists():
            self._check_same(saved)
            return
        for p in self.folder.iterdir():
            if _RUN_FILE.match(p.name):
                p.unlink()
        write_text_atomic(saved, json.dumps({"format": FORMAT, **self.comparison}, indent=1) + "\n")

    def _check_same(self, saved: Path) -> None:
        try:
            there = json.loads(saved.read_text(encoding="utf-8"))
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"resume: {saved} is not a saved comparison ({exc}); "
                             "delete the folder to start again") from None
        there.pop("format", None)
        keys = list(dict.fromkeys([*self.comparison, *there]))
        differ = [k for k in keys if self.comparison.get(k) != there.get(k)]
        if differ:
            shown = "; ".join(f"{k} {_describe(there.get(k))} there, {_describe(self.comparison.get(k))} here"
                              for k in differ)
            raise ValueError(f"resume: the runs in {self.folder} are of another comparison ({shown}); "
                             "run without --resume to start again")

    def next_call(self) -> str:
        """The file-name prefix of the next executor call of this comparison."""
        self._calls += 1
        return "" if self._calls == 1 else f"call{self._calls}-"

    def path(self, prefix: str, index: int) -> Path:
        return self.folder / f"{prefix}run-{index:04d}.json"

    def load(self, prefix: str, names: list[str]) -> dict[int, Any]:
        """The saved records of this call, ``index -> record`` (``names[i]`` is task i's function).

        Raises
        ------
        ValueError
            Naming the file: not a complete record, a record of another task, or an index
            beyond ``len(names)``.
        """
        if not self.resume:
            return {}
        calls = 1 if not prefix else int(prefix[4:-1])
        out: dict[int, Any] = {}
        for p in sorted(self.folder.iterdir()):
            m = _RUN_FILE.match(p.name)
            if not m or int(m.group(1) or 1) != calls:
                continue
            index = int(m.group(2))
            out[index] = self._read(p, index, names)
        return out

    def _read(self, p: Path, index: int, names: list[str]) -> Any:
        hint = "delete it to run it again"
        try:
            saved = json.loads(p.read_text(encoding="utf-8"))
            ok = isinstance(saved, dict) and saved.get("format") == FORMAT and "record" in saved
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ValueError(f"resume: {p} is not a complete run record ({exc}); {hint}") from None
        if not ok:
            raise ValueError(f"resume: {p} is not a run record of probrob (format {FORMAT}); {hint}")
        if index >= len(names) or saved.get("index") != index or saved.get("task") != names[index]:
            raise ValueError(f"resume: {p} holds {saved.get('task')} #{saved.get('index')}, expected "
                             f"{names[index] if index < len(names) else 'no task'} #{index}; {hint}")
        try:
            return decode(saved["record"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"resume: {p} is not a complete run record ({exc}); {hint}") from None

    def save(self, prefix: str, index: int, name: str, record: Any) -> Any:
        """Write ``record`` as run ``index`` of task ``name``; return it as it reads back."""
        encoded = encode(record)
        text = json.dumps({"format": FORMAT, "index": index, "task": name, "record": encoded},
                          allow_nan=False, separators=(",", ":"))
        write_text_atomic(self.path(prefix, index), text + "\n")
        return decode(json.loads(text)["record"])


_STORE: contextvars.ContextVar[RunStore | None] = contextvars.ContextVar("probrob_run_store", default=None)


@contextlib.contextmanager
def using_store(store: RunStore | None) -> Iterator[RunStore | None]:
    """Within the block, the parallel executor saves to (and resumes from) ``store``."""
    token = _STORE.set(store)
    try:
        yield store
    finally:
        _STORE.reset(token)


def active_store() -> RunStore | None:
    """The store of the comparison running in this context (None: runs are not saved)."""
    return _STORE.get()
