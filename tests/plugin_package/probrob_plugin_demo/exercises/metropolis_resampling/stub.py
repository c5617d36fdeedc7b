"""Metropolis resampling (Murray, Lee & Jacob, "Parallel resampling in the particle filter",
2016, Algorithm 3).

Write ``metropolis_resample(weights, rng, n_iterations=32, *, n=None)``: for every offspring
i = 0 .. n-1 (n = N, the number of particles, when None) run a chain that starts at
k = i mod N and, n_iterations times,

    draw j uniformly from {0, ..., N-1} and u ~ U[0, 1];
    if u <= w_j / w_k:  k = j

then offspring i is particle k. Return the n indices as an integer array.

Draw every random number from ``rng`` (``numpy.random.default_rng(rng)`` accepts an int, a
SeedSequence or a Generator). Raise ``ValueError`` for weights that are not a non-empty 1-D
array of finite, non-negative values with a positive sum, for ``n_iterations < 1`` and for
``n < 0``. (probrob's particle filter calls it as ``resampler(weights, rng, n=...)``.)

The tests check the shape and range of the indices, that a particle of weight zero is never
chosen, that the counts follow the weights, that the same seed gives the same draw, and the
errors; not one particular random stream.
"""

import numpy as np


def metropolis_resample(weights, rng, n_iterations=32, *, n=None):
    raise NotImplementedError("write the Metropolis resampler")
