"""The files of a recording, written and read whole (see ``docs/your_own_data.md``).

::

    DIR/recording.json              what was recorded: scenario, seed, runs, profile, options
    DIR/episode_000/episode.json    what the estimators receive: first observation, controls,
                                    observations, prior (JSON nodes, probrob.recordings.codec)
    DIR/episode_000/episode.npz     their arrays; images/episode_*.png their 8-bit images
    DIR/episode_000/truth.json      what only the metrics see: truth, metrics context, facts
    DIR/episode_000/truth.npz
    DIR/models/<digest>/models.json what the estimator factories read off the scenario
    DIR/models/<digest>/models.npz  (shared by the episodes whose models are the same)

Reading checks every file and field before returning and raises
:class:`~probrob.recordings.codec.RecordingError` (one line: the file, the field, what was
expected) at the first problem, so a caller gets a whole episode or nothing.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from probrob.recordings.codec import ArrayReader, ArrayWriter, RecordingError, decode, encode

FORMAT = "probrob-recording"
VERSION = 1
MANIFEST = "recording.json"
MANIFEST_FIELDS = {"format": str, "version": int, "scenario": str, "seed": int, "runs": int,
                   "profile": str, "options": dict, "episodes": list, "estimators": list}


def episode_name(run: int) -> str:
    return f"episode_{run:03d}"


# -- JSON files ----------------------------------------------------------------------------
def write_json_file(path: Path, doc: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n", encoding="utf-8")


def read_json_file(path: Path, fields: dict[str, type]) -> dict:
    """The JSON object in ``path`` with ``fields`` (name -> JSON type) checked."""
    if not path.is_file():
        raise RecordingError(f"{path}: missing file")
    try:
        doc = json.loads(path.read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        why = f"{exc.msg} at line {exc.lineno}" if isinstance(exc, json.JSONDecodeError) else "not UTF-8"
        raise RecordingError(f"{path}: not valid JSON ({why})") from None
    if not isinstance(doc, dict):
        raise RecordingError(f"{path}: expected a JSON object")
    for name, kind in fields.items():
        if name not in doc:
            raise RecordingError(f"{path}: field {name} missing")
        value = doc[name]
        ok = isinstance(value, kind) and not (kind is int and isinstance(value, bool))
        if not ok and kind is not object:
            raise RecordingError(f"{path}: field {name}: expected a JSON {_json_type(kind)}, "
                                 f"got {type(value).__name__}")
    return doc


def _json_type(kind: type) -> str:
    return {str: "string", int: "integer", dict: "object", list: "array"}.get(kind, kind.__name__)


# -- writing an episode --------------------------------------------------------------------
def write_episode(out: Path, run: int, seed: int, world_path: str | None, episode: dict,
                  models_log: dict, prior: Any, context: Any, describe: Any,
                  estimators: list[str], extra: Any = None, extra_truth: Any = None) -> dict[str, Any]:
    """Write one episode (and its models, unless the same are there) under ``out``.

    ``extra`` and ``extra_truth`` are what a closed-loop scenario's recorder keeps besides
    the episode (``episode.json`` and ``truth.json`` field ``extra``).
    Returns ``{"folder", "models"}``: the episode's folder name and its models' folder.
    """
    folder = out / episode_name(run)
    inputs = ArrayWriter(folder, "episode")
    doc = {"run": run, "scenario_seed": seed, "n_steps": len(episode["controls"]),
           "world_path": world_path,
           "first_observation": encode(episode["first_observation"], inputs, "first_observation"),
           "controls": [encode(c, inputs, f"controls[{i}]") for i, c in enumerate(episode["controls"])],
           "observations": [encode(o, inputs, f"observations[{i}]")
                            for i, o in enumerate(episode["observations"])]}
    doc["prior"] = encode(prior, inputs, "prior")
    doc["extra"] = encode(extra, inputs, "extra")
    models = _write_models(out, models_log, estimators)
    doc["models"] = models
    truth = ArrayWriter(folder, "truth")
    truth_doc = {"truth": encode(np.asarray(episode["truth"], dtype=np.float64), truth, "truth"),
                 "metrics_context": encode(context, truth, "metrics_context"),
                 "describe": describe, "extra": encode(extra_truth, truth, "extra")}
    inputs.write()
    write_json_file(folder / "episode.json", doc)
    truth.write()
    write_json_file(folder / "truth.json", truth_doc)
    return {"folder": folder.name, "models": models}


def _write_models(out: Path, log: dict, estimators: list[str]) -> str:
    tmp = out / "models" / f".tmp-{os.getpid()}-{id(log):x}"
    store = ArrayWriter(tmp, "models")
    doc = {"estimators": list(estimators),
           "values": {p: encode(v, store, f"scenario.{p}") for p, v in log["values"].items()},
           "calls": {p: [{"arguments": json.loads(k), "result": encode(r, store, f"scenario.{p}()")}
                         for k, r in results.items()] for p, results in log["calls"].items()}}
    store.write()
    write_json_file(tmp / "models.json", doc)
    target = out / "models" / _digest(tmp)
    if target.is_dir():
        shutil.rmtree(tmp)
    else:
        try:
            tmp.rename(target)
        except OSError:                 # another worker wrote the same models first
            shutil.rmtree(tmp, ignore_errors=True)
    return f"models/{target.name}"


def _digest(folder: Path) -> str:
    """SHA-1 of a folder's content (an ``.npz``'s members, not its zip timestamps), 16 hex."""
    h = hashlib.sha1()
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        h.update(path.relative_to(folder).as_posix().encode())
        if path.suffix == ".npz":
            with zipfile.ZipFile(path) as z:
                for name in sorted(z.namelist()):
                    h.update(name.encode())
                    h.update(z.read(name))
        else:
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


# -- reading -------------------------------------------------------------------------------
def read_manifest(root: Path) -> dict:
    path = Path(root) / MANIFEST
    if not Path(root).is_dir():
        raise RecordingError(f"{root}: no such recording folder")
    doc = read_json_file(path, MANIFEST_FIELDS)
    if doc["format"] != FORMAT:
        raise RecordingError(f"{path}: field format: expected {FORMAT!r}, got {doc['format']!r}")
    if doc["version"] != VERSION:
        raise RecordingError(f"{path}: field version: expected {VERSION}, got {doc['version']}")
    if len(doc["episodes"]) != doc["runs"] or not all(isinstance(e, str) for e in doc["episodes"]):
        raise RecordingError(f"{path}: field episodes: expected {doc['runs']} folder names (runs)")
    return doc


_EPISODE_FIELDS = {"run": int, "scenario_seed": int, "n_steps": int, "first_observation": object,
                   "controls": list, "observations": list, "prior": object, "models": str}
_TRUTH_FIELDS = {"truth": dict, "metrics_context": object, "describe": object}
_MODELS_FIELDS = {"estimators": list, "values": dict, "calls": dict}


def read_episode(root: Path, name: str) -> dict[str, Any]:
    """Episode ``name`` of the recording in ``root``, every file read and checked.

    Returns
    -------
    dict
        ``run``, ``scenario_seed``, ``world_path``, ``episode`` (``first_observation``,
        ``controls``, ``observations``, ``truth``: as :func:`~probrob.experiments.runner.record_episode`
        returns them), ``models`` (``estimators``, ``values``, ``calls`` for
        :class:`~probrob.recordings.models.ReplayScenario`), ``prior``, ``context`` and
        ``describe``, and ``extra`` / ``extra_truth`` (None but for closed-loop recordings).
    """
    folder = Path(root) / name
    path = folder / "episode.json"
    doc = read_json_file(path, _EPISODE_FIELDS)
    n = doc["n_steps"]
    for key in ("controls", "observations"):
        if len(doc[key]) != n:
            raise RecordingError(f"{path}: field {key}: expected n_steps = {n} entries, "
                                 f"got {len(doc[key])}")
    inputs = ArrayReader(folder, "episode", required=False)
    episode = {"first_observation": decode(doc["first_observation"], inputs, str(path), "first_observation"),
               "controls": [decode(c, inputs, str(path), f"controls[{i}]") for i, c in enumerate(doc["controls"])],
               "observations": [decode(o, inputs, str(path), f"observations[{i}]")
                                for i, o in enumerate(doc["observations"])]}
    prior = decode(doc["prior"], inputs, str(path), "prior")
    extra = decode(doc.get("extra"), inputs, str(path), "extra")
    tpath = folder / "truth.json"
    tdoc = read_json_file(tpath, _TRUTH_FIELDS)
    tarrays = ArrayReader(folder, "truth", required=True)
    truth = decode(tdoc["truth"], tarrays, str(tpath), "truth")
    if not isinstance(truth, np.ndarray) or truth.ndim != 2 or truth.shape[0] != n + 1 \
            or truth.dtype != np.float64:
        raise RecordingError(f"{tpath}: field truth: expected a float64 array of shape "
                             f"({n + 1}, truth_dim), got {getattr(truth, 'shape', type(truth))}")
    episode["truth"] = truth
    context = decode(tdoc["metrics_context"], tarrays, str(tpath), "metrics_context")
    models = read_models(Path(root), doc["models"], str(path))
    return {"run": doc["run"], "scenario_seed": doc["scenario_seed"],
            "world_path": doc.get("world_path"), "episode": episode, "models": models,
            "prior": prior, "context": context, "describe": tdoc["describe"], "extra": extra,
            "extra_truth": decode(tdoc.get("extra"), tarrays, str(tpath), "extra")}


def read_models(root: Path, name: str, referrer: str) -> dict[str, Any]:
    folder = root / name
    if not name.startswith("models/") or not folder.is_dir():
        raise RecordingError(f"{referrer}: field models: no models folder {name!r} in {root}")
    path = folder / "models.json"
    doc = read_json_file(path, _MODELS_FIELDS)
    arrays = ArrayReader(folder, "models", required=False)
    label = str(path)
    values = {p: decode(v, arrays, label, f"values.{p}") for p, v in doc["values"].items()}
    calls: dict[str, dict[str, Any]] = {}
    for p, entries in doc["calls"].items():
        if not isinstance(entries, list) or not all(
                isinstance(e, dict) and {"arguments", "result"} <= set(e) for e in entries):
            raise RecordingError(f"{path}: field calls.{p}: expected a list of "
                                 "{'arguments', 'result'} objects")
        calls[p] = {json.dumps(e["arguments"], sort_keys=True):
                    decode(e["result"], arrays, label, f"calls.{p}[{i}].result")
                    for i, e in enumerate(entries)}
    return {"estimators": [str(e) for e in doc["estimators"]], "values": values, "calls": calls}
