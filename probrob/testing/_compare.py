"""Exact comparison of estimator state for the conformance checks.

The checks ask "is this bit for bit what it was?" of beliefs, generators, estimates and
the caller's inputs, which may be arrays, dataclasses, plain objects or containers of them.
"""

from __future__ import annotations

import copy
import dataclasses
from typing import Any

import numpy as np

from probrob.core.estimator import Estimate


def snapshot(obj: Any) -> Any:
    """A deep copy to compare against later with :func:`equal_values`."""
    return copy.deepcopy(obj)


def rng_state(generator: Any) -> Any:
    """The bit generator state of a ``numpy.random.Generator`` (None for anything else)."""
    bit_generator = getattr(generator, "bit_generator", None)
    return None if bit_generator is None else bit_generator.state


def _arrays_equal(a: np.ndarray, b: np.ndarray, seen: set) -> bool:
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype == object:
        return all(_equal(x, y, seen) for x, y in zip(a.ravel(), b.ravel()))
    return bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))


def _equal(a: Any, b: Any, seen: set) -> bool:
    if a is b:
        return True
    key = (id(a), id(b))
    if key in seen:  # a cycle: decided where it started
        return True
    seen.add(key)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (isinstance(a, np.ndarray) and isinstance(b, np.ndarray)
                and _arrays_equal(a, b, seen))
    if type(a) is not type(b):
        return False
    if isinstance(a, (float, np.floating, complex, np.complexfloating)):
        return bool(a == b or (np.isnan(a) and np.isnan(b)))
    if isinstance(a, np.random.Generator):
        return _equal(rng_state(a), rng_state(b), seen)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_equal(x, y, seen) for x, y in zip(a, b))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k], seen) for k in a)
    if dataclasses.is_dataclass(a):
        return all(_equal(getattr(a, f.name), getattr(b, f.name), seen)
                   for f in dataclasses.fields(a))
    if hasattr(a, "__dict__") and not isinstance(a, type) and not callable(a):
        return _equal(vars(a), vars(b), seen)
    try:
        return bool(a == b)
    except Exception:  # noqa: BLE001 - objects that cannot say
        return False


def equal_values(a: Any, b: Any) -> bool:
    """Whether ``a`` and ``b`` hold the same values, bit for bit (NaN equals NaN).

    Arrays must agree in shape, dtype and every element; dataclasses, plain objects, lists,
    tuples and dicts are compared member by member; generators by their state.
    """
    return _equal(a, b, set())


def estimates_equal(a: Any, b: Any) -> bool:
    """Whether two estimates agree bit for bit in state, covariance and spread."""
    if not (isinstance(a, Estimate) and isinstance(b, Estimate)):
        return equal_values(a, b)
    if (a.cov is None) != (b.cov is None):
        return False
    return (equal_values(a.state, b.state)
            and (a.cov is None or equal_values(a.cov, b.cov))
            and equal_values(float(a.spread), float(b.spread)))


def first_difference(a: Any, b: Any, equal: Any = equal_values) -> int | None:
    """The first index where two runs (sequences of results) differ by ``equal``, else None
    (the shorter length when one run is a prefix of the other)."""
    for t, (x, y) in enumerate(zip(a, b)):
        if not equal(x, y):
            return t
    return None if len(a) == len(b) else min(len(a), len(b))


def same_seed_difference(run: Any, seed: int, equal: Any = equal_values) -> tuple[str, int] | None:
    """``run(rng)`` with ``seed`` as an int, then again as an int, a ``SeedSequence`` and a
    ``Generator``: the first ``(how, index)`` where a run differs from the first, else None."""
    first = run(seed)
    for how, rng in (("int again", seed), ("SeedSequence", np.random.SeedSequence(seed)),
                     ("Generator", np.random.default_rng(seed))):
        t = first_difference(first, run(rng), equal)
        if t is not None:
            return how, t
    return None
