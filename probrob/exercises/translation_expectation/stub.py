"""Exercise translation_expectation: the point estimate of the translation particles, the
weighted mean when they form one cluster and the best particle when they do not (Naik et
al., ICRA 2022, slides "Translation expectation").

After an update the tracker holds M translation particles T_m (metres, the object in the
robot camera's frame) with weights w_m. Their weighted mean is the natural estimate -- as
long as the cloud is one blob. When the particles split between two hypotheses (the
robot camera and an external camera disagree about the object's depth, say), the mean lies
between them, where no particle is: the paper then takes the particle of largest weight::

    E(T_t) = sum_m w_m T_m          if P(T_t) is unimodal
           = T_{argmax_m w_m}       otherwise

and calls the cloud unimodal when the Henze-Zirkler test does not reject multivariate
normality (Henze & Zirkler 1990; ``probrob.core.stats.henze_zirkler`` computes it, use it).
The test needs an unweighted sample of P(T_t); draw it **deterministically** (an estimate
makes no random draws) with the low-variance pointers of Thrun, Burgard & Fox,
*Probabilistic Robotics*, 2005, Table 4.4, at the fixed offset 1/2::

    w_m   <- w_m / sum_k w_k
    U_k   = (k + 1/2) / M,                 k = 0..M-1
    pick_k = the m with c_{m-1} <= U_k < c_m,    c_m = w_0 + ... + w_m   (at most M - 1)
    sample = T[pick]                        shape (M, 3)

(``np.searchsorted(np.cumsum(w), U, side="right")``, clipped to M - 1.) Then:

* if the sample holds fewer than d + 2 = 5 distinct particles, or its scatter matrix
  (sample - mean)' (sample - mean) has rank below 3 (all on a plane or a line), the test
  cannot run: call the cloud unimodal with p-value 1.0;
* else p = henze_zirkler(sample).p_value, unimodal if ``p > alpha``.

Return ``TranslationExpectation(value, unimodal, p_value)`` (import the dataclass from
``probrob.tracking.kernels``; ``value`` float64 of shape (3,): the weighted mean, or a copy
of the best particle). Raise ``ValueError`` when ``particles`` is not 2-D or ``weights``
is not of shape (M,). Do not change the inputs.

What the tests check
--------------------
* one Gaussian blob: unimodal, the weighted mean (not the plain mean), the p-value of
  ``pingouin.multivariate_normality`` on the same sample;
* two clusters: multimodal, exactly the particle of largest weight;
* weights that are multiples of 1/M: the sample is each particle repeated ``M w_m`` times;
* the branch follows ``p > alpha``; degenerate clouds are unimodal with p 1;
* scaling the weights changes nothing; no random draws; agreement with probrob's kernel
  ``probrob.tracking.kernels.translation_expectation``;
* ``ValueError`` for bad shapes.

Run ``probrob exercise check translation_expectation DIR`` to grade
``DIR/translation_expectation.py``.
"""

import numpy as np

from probrob.core.stats import henze_zirkler  # noqa: F401  (use it)
from probrob.tracking.kernels import TranslationExpectation  # noqa: F401  (return one)


def translation_expectation(particles, weights, *, alpha=0.05):
    """E(T_t): the weighted mean if Henze-Zirkler finds the particles unimodal, else the
    particle of largest weight.

    Parameters
    ----------
    particles : array_like of shape (M, 3)
        T_m.
    weights : array_like of shape (M,)
        w_m, non-negative, not necessarily normalised.
    alpha : float
        Level of the normality test.

    Returns
    -------
    TranslationExpectation
        ``value`` (3,), ``unimodal`` (bool), ``p_value`` (float).
    """
    raise NotImplementedError("write translation_expectation (see the module docstring)")
