"""The public models of a scenario, as the estimator factories read them, and their replay.

An estimator factory ``make(scenario)`` reads public models off the live scenario: a map
and noise models (the corridor), a PCA eigenspace database and transition matrices (the
localization room), a board, calibrations and a DH table (the arm), an object's codebook
and encoder (tracking). Which attributes a factory reads is the factory's business, so the
recorder does not list them per scenario: it hands each selected factory a
:class:`ModelRecorder` in place of the scenario and keeps every attribute read and every
method call's result (with its arguments) as the factory saw them. An attribute whose
value a recording cannot hold (an object of the simulator) is not kept whole: the recorder
descends into it, so ``scenario.config.crop_size_m`` is kept as that number.

:class:`ReplayScenario` serves the same reads from the recording: the same factories,
unchanged, build the same estimators from it, without the simulator. A read the recording
does not hold (a factory that was not run at record time and reads something else) is a
one-line error naming it and how to record it.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from probrob.recordings.codec import ArrayWriter, NotRecordable, RecordingError, encode

#: Attributes never served by a replay (the runner's own, or the simulator's life cycle).
_NOT_MODELS = frozenset({"reset", "step", "close"})


def call_key(args: tuple, kwargs: Mapping[str, Any]) -> str:
    """The arguments of a recorded call as canonical JSON (how a replay finds its result;
    an array argument stands as the SHA-1 of its bytes)."""
    node = encode({"args": list(args), "kwargs": dict(kwargs)}, _NullWriter(), "arguments")
    return json.dumps(node, sort_keys=True)


class ModelRecorder:
    """Stands in for a live scenario while a factory runs; logs what the factory reads.

    :func:`recorded_reads` gives what was read: ``values`` maps a dotted path
    (``"corridor_map"``, ``"config.crop_size_m"``) to the value read; ``calls`` maps a
    dotted path to ``{call_key: result}``. (A function, not an attribute, so that no name
    of the scenario's is shadowed.)
    """

    def __init__(self, target: Any, path: str = "", log: dict | None = None):
        object.__setattr__(self, "_target", target)
        object.__setattr__(self, "_path", path)
        object.__setattr__(self, "_log", log if log is not None else {"values": {}, "calls": {}})

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name in _NOT_MODELS:
            raise AttributeError(name)
        value = getattr(self._target, name)
        path = self._path + name
        if callable(value) and not isinstance(value, type):
            return _RecordedMethod(value, path, self._log)
        if _recordable(value):
            self._log["values"][path] = value
            return value
        return ModelRecorder(value, path + ".", self._log)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"scenario: a factory may read the scenario's models, not set {name!r}")


def recorded_reads(recorder: ModelRecorder) -> dict:
    """``{"values": ..., "calls": ...}``: what the factories read through ``recorder``."""
    return object.__getattribute__(recorder, "_log")


class _RecordedMethod:
    def __init__(self, method: Any, path: str, log: dict):
        self.method, self.path, self.log = method, path, log

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        result = self.method(*args, **kwargs)
        try:
            key = call_key(args, kwargs)
            _probe(result, f"scenario.{self.path}(...)")
        except NotRecordable as exc:
            raise NotRecordable(f"record: a factory calls scenario.{self.path}(...): {exc}") from None
        self.log["calls"].setdefault(self.path, {})[key] = result
        return result


def _probe(value: Any, where: str) -> None:
    """Raise NotRecordable if ``value`` cannot be encoded (arrays are not copied)."""
    encode(value, _NullWriter(), where)


def _recordable(value: Any) -> bool:
    try:
        _probe(value, "value")
    except NotRecordable:
        return False
    return True


class _NullWriter(ArrayWriter):
    """An ArrayWriter that keeps nothing (asks whether a value can be encoded; keys calls)."""

    def __init__(self) -> None:
        super().__init__(Path("."), "null")

    def put(self, a: Any) -> dict:
        digest = hashlib.sha1(np.ascontiguousarray(a).tobytes()).hexdigest()
        return {"$array": digest, "dtype": str(a.dtype), "shape": list(a.shape)}

    def put_saved(self, value: Any) -> str:
        return ""


class MissingModel(RecordingError, AttributeError):
    """A factory reads a model the recording does not hold (``hasattr`` sees ``False``)."""


class ReplayScenario:
    """The public models of a recorded episode, read as a factory reads a live scenario.

    Parameters
    ----------
    scenario : str
        The scenario's name (for messages).
    values : mapping of str to object
        Dotted path -> value (:func:`recorded_reads` ``["values"]``, decoded).
    calls : mapping of str to mapping of str to object
        Dotted path -> ``{call_key: result}``.
    """

    def __init__(self, scenario: str, values: Mapping[str, Any], calls: Mapping[str, Mapping],
                 _prefix: str = ""):
        self._scenario, self._values, self._calls, self._prefix = scenario, values, calls, _prefix

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        path = self._prefix + name
        if path in self._values:
            return self._values[path]
        if path in self._calls:
            return _ReplayedMethod(self._scenario, path, self._calls[path])
        if any(p.startswith(path + ".") for p in (*self._values, *self._calls)):
            return ReplayScenario(self._scenario, self._values, self._calls, path + ".")
        raise MissingModel(f"scenario: the recording of {self._scenario!r} holds no "
                             f"scenario.{path} (record with the estimator that reads it: "
                             "probrob record ... -e NAME)")

    def __repr__(self) -> str:
        return f"ReplayScenario({self._scenario!r}, {len(self._values)} values, {len(self._calls)} methods)"

    def close(self) -> None:
        """Nothing to release (the Scenario protocol's ``close``)."""


class _ReplayedMethod:
    def __init__(self, scenario: str, path: str, results: Mapping[str, Any]):
        self.scenario, self.path, self.results = scenario, path, results

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        key = call_key(args, kwargs)
        if key not in self.results:
            raise RecordingError(f"scenario: the recording of {self.scenario!r} holds "
                                 f"scenario.{self.path} for other arguments only ({len(self.results)} "
                                 "recorded); record with the estimator that calls it: "
                                 "probrob record ... -e NAME")
        return self.results[key]
