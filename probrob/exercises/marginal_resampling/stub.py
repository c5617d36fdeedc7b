"""Exercise marginal_resampling: weigh the translation particles of the multi-view RBPF by
the marginals of their orientation histograms and resample them with Thrun's low-variance
sampler (Naik et al., ICRA 2022, slides "Re-sampling"; PoseRBPF, Deng et al., T-RO 2021,
eq. 9).

The Rao-Blackwellised belief is P(T, R | Z_1:t) = sum_m w_m delta(T - T_m) P_m(R): M
translation particles T_m, each with a histogram P_m over the N rotations of a grid. An
update brings, for every particle, the likelihood L_mj = P(R^j | T_m, Z_t) of every grid
rotation (the codebook likelihood). You write two functions.

1. ``update_histograms(prior, rotation_lik)`` -- Bayes' rule on every particle's
   histogram, and its normaliser, which is the particle's new weight::

       eta_m           = sum_j L_mj P_m(R^j)                  (the marginal, P(Z_t | T_m))
       P_m(R^j | Z_1:t) = L_mj P_m(R^j) / eta_m

   Return ``(posterior, marginals)``: posterior float32 of shape (M, N) whose rows sum to
   one, marginals float64 of shape (M,) (sum in float64). A particle with ``eta_m = 0``
   (its histogram and the observation disagree everywhere) keeps its prior histogram
   (renormalised) and marginal 0; when EVERY particle has ``eta_m = 0`` (or a marginal is
   not finite) raise ``ValueError``, as for shapes that differ. Do not change the inputs.

2. ``resample_by_marginals(marginals, rng)`` -- draw M particle indices, particle m with
   probability w_m = eta_m / sum_k eta_k, by the **low-variance** sampler (Thrun, Burgard &
   Fox, *Probabilistic Robotics*, 2005, Table 4.4): ONE uniform number and M pointers 1/M
   apart on the cumulative weights::

       r ~ U[0, 1/M)         (one draw: rng.random() / M)
       U_k = r + k / M,      k = 0..M-1
       index_k = the m with  c_{m-1} <= U_k < c_m,   c_m = w_0 + ... + w_m

   The marginals are products of many likelihoods and can be tiny (1e-200) or huge:
   normalise them first. Particle m is then kept floor(M w_m) or ceil(M w_m) times and a
   particle of marginal 0 never. Return sorted integer indices of shape (M,). Raise
   ``ValueError`` for marginals that are not a non-empty 1-D array of finite,
   non-negative numbers with a positive sum. Use only ``rng`` (an int seed, a
   ``SeedSequence`` or a ``Generator``: ``np.random.default_rng(rng)`` takes them all),
   never the global ``np.random`` state.

Why the marginal and not the best bin? A particle whose histogram is sure of a wrong
orientation explains the image worse than an undecided one, even at the same position:
eta_m averages the likelihood over the particle's own orientation belief.

What the tests check
--------------------
* the posterior against a per-particle loop of Bayes' rule, rows normalised, the marginals
  as float64 sums; a flat likelihood changes no histogram; a dead row keeps its prior;
* both functions against probrob's kernels (``probrob.tracking.kernels.update_histograms``
  and ``resample_by_marginals``);
* the indices: shape, sorted, floor/ceil counts, zero marginals never drawn, scaling the
  marginals by 1e-200 changes nothing, exactly one uniform draw, agreement with filterpy's
  ``systematic_resample`` given the same offset and with the library under the same seed;
* the chain: the particle with the matching histogram is kept most;
* inputs not changed; ``ValueError`` for bad input.

The grader imports both functions from your file (``resample_by_marginals`` is the one
``probrob exercise list`` names). Run ``probrob exercise check marginal_resampling DIR`` to
grade ``DIR/marginal_resampling.py``.
"""

import numpy as np


def update_histograms(prior, rotation_lik):
    """Bayes update of every particle's orientation histogram; the marginals are the weights.

    Parameters
    ----------
    prior : array_like of shape (M, N)
        P_m(R^j), rows summing to one.
    rotation_lik : array_like of shape (M, N)
        P(R^j | T_m, Z_t), non-negative.

    Returns
    -------
    posterior : ndarray of float32, shape (M, N)
    marginals : ndarray of float64, shape (M,)
    """
    raise NotImplementedError("write update_histograms (see the module docstring)")


def resample_by_marginals(marginals, rng):
    """Low-variance resampling of the translation particles weighted by their marginals.

    Parameters
    ----------
    marginals : array_like of shape (M,)
        eta_m, non-negative, not normalised.
    rng : int, numpy.random.SeedSequence or numpy.random.Generator
        Source of the single uniform draw.

    Returns
    -------
    ndarray of int, shape (M,)
        Sorted indices of the particles to keep.
    """
    raise NotImplementedError("write resample_by_marginals (see the module docstring)")
