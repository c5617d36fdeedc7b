"""Exercise error_split: the RMS error of a joint or TCP estimate, split into bias and spread.

*Eye-In-Hand Pose Estimation of Industrial Robots* (sec. IV) scores the
camera-based joint estimates f_hat_k against the encoders f_k, k = 1 .. n, with

    e_k     = f_hat_k - f_k
    e_RMS   = sqrt( (1/n) sum_k e_k^2 )                         (3)
    e_mu    = (1/n) sum_k e_k                                   (5)   the bias (signed)
    e_sigma = sqrt( 1/(n - 1) sum_k (e_k - e_mu)^2 )            (6)   the spread

per component (each joint, each TCP axis): ``errors`` has one row per sample and one column
per component. The three are tied by

    e_RMS^2 = e_mu^2 + e_sigma^2 (n - 1) / n

so the RMS error is the bias and the spread together. The split is what tells a calibration
error from noise: a wrong marker pose or camera-to-flange transform adds a constant offset
to every sample (bias), while image noise and tracking jitter are zero-mean (spread). A
Gaussian estimator that is consistent (Thrun, Burgard & Fox, *Probabilistic Robotics*, 2005,
sec. 3.2: the Kalman filter's posterior mean is unbiased when the models are right) has no
bias; a bias in the results means a model, here a calibration, is wrong.

``scale`` is a unit factor applied to the errors first (1e3: metres to mm, radians to mrad).

Return a ``probrob.core.metrics.BiasStd(rms, bias, std, n_samples, ddof=1)``: floats for a
1-D ``errors``, arrays of shape (n_components,) for 2-D.

What the tests check
--------------------
* agreement with probrob's ``probrob.arm.metrics.error_split`` and with numpy
  (``np.mean``, ``np.std(ddof=1)``) and a per-sample loop;
* the identity above; ``scale`` scales all three; a constant error is all bias;
* floats for 1-D input, shape (n_components,) for 2-D; the input is not changed;
* ``ValueError`` for NaN or inf, for a 0-D or 3-D input, and for a single sample (eq. 6
  divides by n - 1).

Run ``probrob exercise check error_split DIR`` to grade your file ``DIR/error_split.py``.
"""

import numpy as np

from probrob.core.metrics import BiasStd


def error_split(errors, scale=1.0):
    """RMS (eq. 3), mean error (eq. 5) and standard deviation (eq. 6) per component.

    Parameters
    ----------
    errors : array_like of shape (n_samples,) or (n_samples, n_components)
        Errors f_hat_k - f_k, one row per sample.
    scale : float
        Unit factor applied to the errors first.

    Returns
    -------
    BiasStd
        ``rms``, ``bias``, ``std`` (floats or arrays of shape (n_components,)),
        ``n_samples`` and ``ddof=1``.

    Raises
    ------
    ValueError
        If ``errors`` holds NaN or inf, is not 1-D or 2-D, or has fewer than 2 samples.
    """
    raise NotImplementedError("write error_split (see the module docstring)")
