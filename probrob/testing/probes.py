"""Non-finite probes derived from an estimator's own sample observations.

:func:`nonfinite_probes` finds the numeric fields of the sample observations (float arrays
and float scalars, inside dataclasses, tuples, lists and dicts, a few levels deep) and
builds, for each, a copy of the observation with one NaN and one with one inf in it: inputs
``update`` must refuse with ``ValueError`` whatever the episode lists as bad (Bayes' rule
multiplied by a NaN likelihood gives a NaN belief, silently). A dataclass that refuses the
value when it is rebuilt (its ``__post_init__`` checks) needs no probe: the estimator can
never receive it.

Fields whose NaN or inf values are data, not errors (the "no depth here" of an RGB-D view),
are named in the estimator's ``"allow_nonfinite"`` tag and left alone.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, Iterator, Sequence

import numpy as np

__all__ = ["Probe", "nonfinite_probes"]

#: Nesting levels searched for numeric fields, and numeric fields probed per episode.
MAX_DEPTH = 4
MAX_FIELDS = 12


@dataclasses.dataclass(frozen=True, eq=False)
class Probe:
    """One corrupted copy of a sample observation.

    Attributes
    ----------
    where : str
        The field, as a path from the observation (``observation.views[0].image``).
    value : float
        The non-finite value written into it (NaN or inf).
    observation : object
        The sample observation with that one value changed.
    """

    where: str
    value: float
    observation: Any

    def __repr__(self) -> str:
        return f"<{self.where} with a {self.value}>"


def _is_float_scalar(x: Any) -> bool:
    return isinstance(x, (float, np.floating)) and not isinstance(x, bool)


def _leaves(obj: Any, path: str, names: tuple[str, ...], depth: int, allow: frozenset
            ) -> Iterator[tuple[str, tuple[str, ...], Any]]:
    """``(path, field names on the way, leaf)`` of every float array and float scalar."""
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "fc" and obj.size:
            yield path, names, obj
        return
    if _is_float_scalar(obj):
        yield path, names, obj
        return
    if depth >= MAX_DEPTH:
        return
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            if f.init and f.name not in allow:
                yield from _leaves(getattr(obj, f.name), f"{path}.{f.name}", names + (f.name,),
                                   depth + 1, allow)
    elif isinstance(obj, (tuple, list)):
        for i, item in enumerate(obj):
            yield from _leaves(item, f"{path}[{i}]", names + (i,), depth + 1, allow)
    elif isinstance(obj, dict):
        for key, item in obj.items():
            if key not in allow:
                yield from _leaves(item, f"{path}[{key!r}]", names + (key,), depth + 1, allow)


def _replaced(obj: Any, keys: tuple, make: Callable[[Any], Any]) -> Any:
    """``obj`` with the leaf at ``keys`` replaced by ``make(leaf)`` (containers rebuilt)."""
    if not keys:
        return make(obj)
    key, rest = keys[0], keys[1:]
    if dataclasses.is_dataclass(obj):
        return dataclasses.replace(obj, **{key: _replaced(getattr(obj, key), rest, make)})
    if isinstance(obj, dict):
        return {**obj, key: _replaced(obj[key], rest, make)}
    items = list(obj)
    items[key] = _replaced(items[key], rest, make)
    if isinstance(obj, list):
        return items
    return tuple(items) if type(obj) is tuple else type(obj)(*items)    # or a named tuple


def _with_value(leaf: Any, value: float) -> Any:
    if isinstance(leaf, np.ndarray):
        out = np.array(leaf, copy=True)
        out.reshape(-1)[out.size // 2] = value               # one element, in the middle
        return out
    return type(leaf)(value)


def nonfinite_probes(observations: Sequence[Any], allow_nonfinite: Sequence[str] = ()
                     ) -> list[Probe]:
    """A NaN and an inf probe for each numeric field of the sample observations.

    Parameters
    ----------
    observations : sequence
        The sample observations (``None`` entries are skipped); each field path is probed
        once, in the first observation that has a float value there.
    allow_nonfinite : sequence of str
        Field names (at any level) whose non-finite values are data: not probed.

    Returns
    -------
    list of Probe
        At most ``2 * MAX_FIELDS``; none for a field whose type refuses the value itself.
    """
    allow = frozenset(allow_nonfinite)
    seen: set[str] = set()
    probes: list[Probe] = []
    for obs in observations:
        if obs is None:
            continue
        for where, keys, _ in _leaves(obs, "observation", (), 0, allow):
            if where in seen or len(seen) >= MAX_FIELDS:
                continue
            seen.add(where)
            for value in (float("nan"), float("inf")):
                try:
                    bad = _replaced(obs, keys, lambda leaf, v=value: _with_value(leaf, v))
                except (ValueError, TypeError):               # the type refuses it itself
                    continue
                probes.append(Probe(where, value, bad))
    return probes
