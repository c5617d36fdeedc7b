"""The results document: JSON in and out, and equality that ignores timing.

A comparison (:func:`probrob.experiments.compare`) produces one document::

    {"scenario": "corridor", "world": ".../corridor.toml", "seed": 0, "runs": 20,
     "n_steps": 200, "fast": false,          # whether the profile was "fast"
     "profile": "full", "options": {...},    # the profile's name, the options as JSON
     "versions": {"probrob": ..., "numpy": ..., "scipy": ..., "pybullet": ...,
                  "filterpy": ..., "python": ...},
     "run_seeds": [...],                     # scenario.reset(seed=...) of each run
     "scenario_info": {...} | null,          # public facts for figures (map, landmarks)
     "estimators": {name: {"metrics": {metric: {"mean", "std", "median", "runs": [...]}},
                           "timing": {"step_ms_median", "step_ms_p90"}}},
     "traces": {"steps": [0..n_steps], "error_label": str,
                "truth": [run][step][dim],
                "error": {name: [run][step]}, "spread": {name: [run][step]},
                "estimate_run0": {name: [step][state_dim]},
                "snapshot_steps": [...], "snapshots": {name: [snapshot, ...]}}}

Every table and figure is drawn from this document alone. JSON holds only numbers,
strings, lists and dicts (no pickle); NaN and infinities are written as ``null``.
Timing is measured wall time and differs between runs of the same comparison, so
:func:`metrics_equal` leaves it (and ``versions``) out.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from probrob.experiments.outputs import write_text_atomic

#: Top-level keys that describe the machine or the clock rather than the results, and
#: ``scene``: the world's 3-D drawing that ``probrob compare`` adds for report.html.
NON_RESULT_KEYS = ("versions", "scene")


def to_jsonable(obj: Any) -> Any:
    """``obj`` with numpy scalars and arrays turned into Python numbers and lists.

    Non-finite floats become ``None`` (JSON has no NaN). Raises ``ValueError`` for any
    other type, so a document can never need pickle.
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if obj is None or isinstance(obj, (str, bool, np.bool_)):
        return bool(obj) if isinstance(obj, np.bool_) else obj
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    raise ValueError(f"doc: expected only numbers, strings, lists and dicts, got {type(obj).__name__}")


def dumps(doc: Any, indent: int = 1) -> str:
    """JSON text with one key per line and every list of plain values on one line.

    ``json.dumps(indent=...)`` would put each number of the traces on its own line; this
    keeps the structure readable and the arrays compact.
    """
    def enc(obj: Any, level: int) -> str:
        pad, inner = " " * (indent * level), " " * (indent * (level + 1))
        if isinstance(obj, dict):
            if not obj:
                return "{}"
            items = [f"{inner}{json.dumps(k)}: {enc(v, level + 1)}" for k, v in obj.items()]
            return "{\n" + ",\n".join(items) + "\n" + pad + "}"
        if isinstance(obj, list) and any(isinstance(v, dict) for v in obj):
            return "[\n" + ",\n".join(inner + enc(v, level + 1) for v in obj) + "\n" + pad + "]"
        return json.dumps(obj, separators=(",", ":"), allow_nan=False)

    return enc(doc, 0)


def write_json(doc: dict, path: str | os.PathLike) -> Path:
    """Write ``doc`` to ``path`` as JSON (parent directories are created).

    The text goes to a temporary file in the same folder, renamed over ``path`` when
    complete (:func:`probrob.experiments.outputs.write_text_atomic`): ``path`` is never
    half-written, even if the process is killed.
    """
    return write_text_atomic(path, dumps(to_jsonable(doc)) + "\n")


def read_json(path: str | os.PathLike) -> dict:
    """Read a results document written by :func:`write_json`.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If it is not a JSON object with at least ``scenario`` and ``estimators``.
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"path: {path} is not valid JSON ({exc})") from None
    if not isinstance(doc, dict) or "scenario" not in doc or "estimators" not in doc:
        raise ValueError(f"path: {path} is not a probrob results document "
                         "(expected an object with 'scenario' and 'estimators')")
    return doc


def strip_timing(doc: dict) -> dict:
    """A JSON-able copy of ``doc`` without ``timing``, ``versions`` and ``scene`` (what is
    compared)."""
    clean = to_jsonable(doc)
    for key in NON_RESULT_KEYS:
        clean.pop(key, None)
    for entry in clean.get("estimators", {}).values():
        entry.pop("timing", None)
    return clean


def metrics_equal(doc_a: dict, doc_b: dict) -> bool:
    """Whether two documents hold the same results, bit for bit, timing aside.

    Compares everything but ``estimators.*.timing``, ``versions`` and the drawing's
    ``scene`` after the same JSON
    normalisation (so a document read back from disk equals the one written, and NaN
    equals NaN).
    """
    return strip_timing(doc_a) == strip_timing(doc_b)


def diff_results(doc_a: dict, doc_b: dict) -> list[str]:
    """Paths (``estimators.grid.metrics.rms...``) where two documents differ, timing aside."""
    out: list[str] = []

    def walk(a: Any, b: Any, where: str) -> None:
        if isinstance(a, dict) and isinstance(b, dict):
            for k in sorted(set(a) | set(b)):
                walk(a.get(k), b.get(k), f"{where}.{k}" if where else k)
        elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
            for i, (x, y) in enumerate(zip(a, b)):
                walk(x, y, f"{where}[{i}]")
        elif a != b:
            out.append(where)

    walk(strip_timing(doc_a), strip_timing(doc_b), "")
    return out
