"""Seeding: every random draw in probrob goes through an explicit ``numpy.random.Generator``.

Follows SPEC 7 (``rng=`` keyword): ``None``, an ``int``, a ``SeedSequence`` or a
``Generator`` are accepted; the global ``np.random`` state is never read or written.
"""

from __future__ import annotations

import numbers

import numpy as np

RNGLike = int | np.integer | np.random.SeedSequence | np.random.Generator | None


def as_generator(rng: RNGLike = None) -> np.random.Generator:
    """Return a ``Generator`` for ``rng``.

    A ``Generator`` is returned as is (the caller shares its stream); an ``int`` or a
    ``SeedSequence`` seeds a new PCG64 generator; ``None`` gives fresh OS entropy.

    Examples
    --------
    >>> a = as_generator(3).normal(); b = as_generator(3).normal()
    >>> a == b
    True
    """
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or isinstance(rng, np.random.SeedSequence):
        return np.random.default_rng(rng)
    if isinstance(rng, numbers.Integral) and not isinstance(rng, bool):
        if int(rng) < 0:
            raise ValueError(f"rng: expected a non-negative integer seed, got {rng}")
        return np.random.default_rng(int(rng))
    raise ValueError(
        "rng: expected None, a non-negative int, a numpy SeedSequence or a numpy Generator, "
        f"got {type(rng).__name__}"
    )


def child_seeds(seed: int | np.integer | np.random.SeedSequence | None, n: int
                ) -> list[np.random.SeedSequence]:
    """``n`` independent child seed sequences of ``seed``, the same however often it is called.

    For an ``int`` (or ``None``: fresh OS entropy) the children are those of
    ``SeedSequence(seed).spawn(n)``. Unlike ``SeedSequence.spawn`` this does not advance the
    parent's spawn counter, so a ``SeedSequence`` passed twice to a scenario's ``reset``
    gives the same episode twice (Gymnasium's ``reset(seed=...)`` contract).

    Examples
    --------
    >>> root = np.random.SeedSequence(3)
    >>> [c.spawn_key for c in child_seeds(root, 2)] == [c.spawn_key for c in child_seeds(root, 2)]
    True
    """
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 0:
        raise ValueError(f"n: expected a non-negative number of children, got {n!r}")
    if isinstance(seed, np.random.SeedSequence):
        root = seed
    elif seed is None or (isinstance(seed, numbers.Integral) and not isinstance(seed, bool) and seed >= 0):
        root = np.random.SeedSequence(None if seed is None else int(seed))
    else:
        raise ValueError(f"seed: expected None, a non-negative int or a SeedSequence, got {seed!r}")
    return [np.random.SeedSequence(root.entropy, spawn_key=(*root.spawn_key, i), pool_size=root.pool_size)
            for i in range(int(n))]
