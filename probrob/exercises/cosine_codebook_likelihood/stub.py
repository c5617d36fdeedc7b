"""Exercise cosine_codebook_likelihood: the codebook likelihood of the multi-view RBPF
(Naik et al., ICRA 2022, slides "Observation likelihood"; PoseRBPF, Deng et al., T-RO 2021).

The tracker keeps M translation particles T_m, each with a histogram over the N rotations
R^j of an orientation grid. The **codebook** holds one embedding c_j = f(Z(R^j, T_0)) per
grid rotation: the auto-encoder's code of the object rendered at orientation R^j. For a
particle, the filter crops the camera image about the particle's projection and encodes the
crop, f_m = f(Z_t(T_m)). You write the three lines of the observation model.

1. ``cosine_similarity(codes, codebook)`` -- every crop code against every codebook row::

       s_mj = f_m . c_j / (||f_m|| ||c_j||)          shape (M, N), float32

   One matrix product of the row-normalised arrays (no loop). A zero row (a code of length
   0) and a codebook whose width differs from the codes' raise ``ValueError``; a 1-D
   ``codes`` is one particle (M = 1).

2. ``rotation_likelihood(similarity, sigma, s_max=None)`` -- the paper's mapping Phi of a
   similarity to P(R^j | T_m, Z_t). PoseRBPF's released code divides by the best similarity
   of the frame and applies a Gaussian kernel of width ``sigma``::

       P(R^j | T_m, Z_t) = Phi(s_mj) = exp( -(s_mj / s_max - 1)^2 / (2 sigma^2) )

   with ``s_max`` the largest similarity of the whole (M, N) array when not given (the
   constant 1 / (sqrt(2 pi) sigma) cancels in every normalisation: leave it out). The best
   orientation of the frame gets likelihood 1; a similarity far below ``s_max`` gets almost
   0. ``sigma`` must be positive and finite, and ``s_max`` (given or found) positive --
   a frame in which every crop is orthogonal to the codebook is an all-zero likelihood:
   ``ValueError`` in both cases. Return float32 of the shape of ``similarity``; do not
   change the input.

3. ``observation_likelihood(rotation_lik, prior=None)`` -- the likelihood of the crop given
   the translation alone, the sum over the codebook (slides)::

       P(Z_t | T_m) ~ sum_j P(R^j | T_m, Z_t)                    (prior None)
       P(Z_t | T_m) ~ sum_j P(R^j | T_m, Z_t) P_m(R^j)           (prior: the histograms)

   The second form is the Rao-Blackwellised marginal that weighs particle m: the
   observation averaged over the particle's own orientation belief. Sum in float64.
   Raise ``ValueError`` for a ``rotation_lik`` that is not 2-D, a ``prior`` of another
   shape, and when every particle's sum is zero (no orientation explains any crop).

This is the importance weight of a particle filter, w_m ~ p(z_t | x_t^[m]) (Thrun, Burgard
& Fox, *Probabilistic Robotics*, 2005, Table 4.3, line 5), with the orientation summed out
analytically: that is what Rao-Blackwellisation buys.

What the tests check
--------------------
* cosine similarity against a per-pair loop and ``1 - scipy.spatial.distance.cdist(...,
  "cosine")``; invariance to scaling rows; 1 for a code equal to a codebook row;
* the mapping against its formula, its maximum 1 at ``s_max``, monotone in s, the given
  ``s_max`` used, sigma's effect on the width;
* the sums against ``numpy`` in float64, with and without the histograms;
* all three against probrob's kernels (``probrob.tracking.kernels``);
* the chain on a synthetic object: the most likely grid rotation of a rendered crop is
  within a bin of the truth, and the particle at the true position explains the image
  better than displaced ones;
* inputs not changed; ``ValueError`` for the bad inputs above.

The grader imports all three functions from your file (``rotation_likelihood`` is the one
``probrob exercise list`` names). Run ``probrob exercise check cosine_codebook_likelihood
DIR`` to grade ``DIR/cosine_codebook_likelihood.py``.
"""

import numpy as np


def cosine_similarity(codes, codebook):
    """Cosine similarity of crop codes with every codebook row.

    Parameters
    ----------
    codes : array_like of shape (M, d) or (d,)
        Crop embeddings f(Z_t(T_m)).
    codebook : array_like of shape (N, d)
        Codebook embeddings c_j.

    Returns
    -------
    ndarray of float32, shape (M, N)
    """
    raise NotImplementedError("write cosine_similarity (see the module docstring)")


def rotation_likelihood(similarity, sigma, s_max=None):
    """P(R^j | T_m, Z_t) = exp(-(s / s_max - 1)^2 / (2 sigma^2)).

    Parameters
    ----------
    similarity : array_like of shape (M, N)
    sigma : float
        Kernel width, > 0.
    s_max : float, optional
        Normalising similarity (default: the maximum of ``similarity``); must be > 0.

    Returns
    -------
    ndarray of float32, shape (M, N)
    """
    raise NotImplementedError("write rotation_likelihood (see the module docstring)")


def observation_likelihood(rotation_lik, prior=None):
    """P(Z_t | T_m) as the sum over the codebook, optionally weighted by the histograms.

    Parameters
    ----------
    rotation_lik : array_like of shape (M, N)
    prior : array_like of shape (M, N), optional
        The particles' orientation histograms P_m(R^j).

    Returns
    -------
    ndarray of float64, shape (M,)
    """
    raise NotImplementedError("write observation_likelihood (see the module docstring)")
