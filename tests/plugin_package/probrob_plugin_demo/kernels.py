"""Metropolis resampling (Murray, Lee & Jacob, "Parallel resampling in the particle filter",
J. Comput. Graph. Stat. 25(3), 2016, Algorithm 3).

Each offspring runs its own short Metropolis chain over the particle indices, started at
its own index: propose j uniformly, accept with probability min(1, w_j / w_k). No
cumulative sum, so no collective operation over the weights: the chains are independent.
With ``n_iterations`` large enough for the chain to mix, index i is chosen with probability
w_i; fewer iterations bias the draw towards the starting index.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core import as_generator, check_weights


def metropolis_resample(weights: ArrayLike, rng, n_iterations: int = 32, *,
                        n: int | None = None) -> NDArray[np.intp]:
    """Indices of the resampled particles, one Metropolis chain per offspring.

    Parameters
    ----------
    weights : array_like of shape (n_particles,)
        Non-negative, not necessarily normalised.
    rng : int, SeedSequence or Generator
    n_iterations : int, default 32
        Steps B of each chain (Murray et al., Algorithm 3).
    n : int, optional
        Number of offspring (default ``n_particles``); chain i starts at ``i mod n_particles``.

    Returns
    -------
    ndarray of int, shape (n,)

    Raises
    ------
    ValueError
        Weights that are not a non-empty 1-D array of finite non-negative values with a
        positive sum, ``n_iterations`` < 1 or ``n`` < 0.
    """
    w = check_weights(weights)
    if isinstance(n_iterations, bool) or not isinstance(n_iterations, (int, np.integer)) or n_iterations < 1:
        raise ValueError(f"n_iterations: expected a positive int, got {n_iterations!r}")
    m = w.size if n is None else n
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 0:
        raise ValueError(f"n: expected a non-negative int or None, got {n!r}")
    gen = as_generator(rng)
    k = np.arange(m) % w.size                           # k <- i: each chain starts at its own index
    for _ in range(int(n_iterations)):
        j = gen.integers(0, w.size, size=m)             # j ~ U{1..N}
        u = gen.random(m)                               # u ~ U[0, 1]
        accept = u * w[k] <= w[j]                       # u <= w_j / w_k, without dividing by 0
        k = np.where(accept, j, k)
    return k.astype(np.intp)
