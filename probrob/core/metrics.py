"""Error metrics: RMS, the bias / standard-deviation split, angle and rotation errors, rates.

References
----------
*Eye-In-Hand Pose Estimation of Industrial Robots*, eqs. 3-6: RMS
error per component (3), RMS combined over scenarios or components (4), mean error (5) and
standard deviation (6).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.se3 import as_rotation

__all__ = ["rms", "combine_rms", "BiasStd", "bias_std_split", "wrap_angle", "angle_error",
           "rotation_angle_error", "as_rotation", "rate", "position_error", "summary"]


def _finite(values: ArrayLike, name: str, *, min_size: int = 1) -> NDArray[np.float64]:
    a = np.asarray(values, dtype=np.float64)
    if a.size < min_size:
        raise ValueError(f"{name}: expected at least {min_size} value(s), got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected finite values, got NaN or inf")
    return a


def rms(errors: ArrayLike, axis: int | tuple[int, ...] | None = None):
    """Root mean square  e_RMS = sqrt((1/n) sum_k e_k^2)  (eq. 3).

    Parameters
    ----------
    errors : array_like
        Errors ``estimate - truth``.
    axis : int or tuple of int, optional
        Axis to average over; all of them by default.

    Returns
    -------
    float or ndarray
        A float when the result is a scalar.
    """
    e = _finite(errors, "errors")
    out = np.sqrt(np.mean(e * e, axis=axis))
    return float(out) if np.ndim(out) == 0 else out


def combine_rms(rms_values: ArrayLike, counts: ArrayLike | None = None) -> float:
    """Combine RMS errors of parts into one:  sqrt(sum_x n_x RMS_x^2 / sum_x n_x)  (eq. 4).

    With ``counts`` the parts are scenarios of ``n_x`` samples each (the "Moves" column
    of the paper's Table I); without, equal counts (the "Joints" and "TR" rows, combining
    components). The result equals the RMS of all the pooled errors.
    """
    r = _finite(rms_values, "rms_values").reshape(-1)
    if np.any(r < 0):
        raise ValueError("rms_values: expected non-negative values")
    n = np.ones_like(r) if counts is None else _finite(counts, "counts").reshape(-1)
    if n.shape != r.shape or np.any(n < 0) or not n.sum() > 0:
        raise ValueError(f"counts: expected {r.size} non-negative counts with a positive sum, "
                         f"got {np.asarray(counts).tolist()}")
    return float(np.sqrt(np.sum(n * r * r) / np.sum(n)))


@dataclass(frozen=True)
class BiasStd:
    """RMS error split into bias and spread, per component.

    Attributes
    ----------
    rms : float or ndarray of shape (n_components,)
        e_RMS, eq. 3.
    bias : float or ndarray of shape (n_components,)
        Mean error e_mu, eq. 5 (signed).
    std : float or ndarray of shape (n_components,)
        Standard deviation e_sigma about the mean, eq. 6 (``ddof`` as requested).
    n_samples : int
        Number of samples per component.
    ddof : int
        Delta degrees of freedom of ``std``: ``rms^2 = bias^2 + std^2 (n - ddof) / n``.
    """

    rms: float | NDArray[np.float64]
    bias: float | NDArray[np.float64]
    std: float | NDArray[np.float64]
    n_samples: int
    ddof: int

    @property
    def combined_rms(self) -> float:
        """RMS over all components (eq. 4 with equal counts)."""
        return combine_rms(self.rms)


def bias_std_split(errors: ArrayLike, *, ddof: int = 1) -> BiasStd:
    """Split the RMS error into mean error (bias) and standard deviation (eqs. 3, 5, 6).

    e_mu = (1/n) sum_k e_k;  e_sigma = sqrt(1/(n - ddof) sum_k (e_k - e_mu)^2)

    Parameters
    ----------
    errors : array_like of shape (n_samples,) or (n_samples, n_components)
        Errors ``estimate - truth`` over time (rows), per component (columns).
    ddof : {1, 0}, default 1
        1 is the paper's eq. 6 (sample standard deviation); with 0,
        ``rms^2 == bias^2 + std^2`` exactly.

    Returns
    -------
    BiasStd
        Floats for 1-D input, arrays of shape (n_components,) for 2-D input.

    Examples
    --------
    >>> s = bias_std_split([1.0, 3.0], ddof=0)
    >>> s.bias, s.std, round(s.rms ** 2, 12)
    (2.0, 1.0, 5.0)
    """
    e = _finite(errors, "errors")
    if e.ndim not in (1, 2):
        raise ValueError(f"errors: expected shape (n_samples,) or (n_samples, n_components), "
                         f"got {e.shape}")
    if ddof not in (0, 1):
        raise ValueError(f"ddof: expected 0 or 1, got {ddof!r}")
    n = e.shape[0]
    if n <= ddof:
        raise ValueError(f"errors: expected more than {ddof} sample(s) for ddof={ddof}, got {n}")
    bias = e.mean(axis=0)                                        # eq. 5
    std = np.sqrt(np.sum((e - bias) ** 2, axis=0) / (n - ddof))  # eq. 6
    root_ms = np.sqrt(np.mean(e * e, axis=0))                    # eq. 3
    if e.ndim == 1:
        return BiasStd(float(root_ms), float(bias), float(std), n, ddof)
    return BiasStd(root_ms, bias, std, n, ddof)


def wrap_angle(angle: ArrayLike):
    """Wrap angles to (-pi, pi].

    Examples
    --------
    >>> float(wrap_angle(-np.pi)), float(wrap_angle(3 * np.pi / 2))
    (3.141592653589793, -1.5707963267948966)
    """
    a = np.asarray(angle, dtype=np.float64)
    out = np.pi - np.mod(np.pi - a, 2 * np.pi)          # in (-pi, pi] up to round-off
    out = np.where(out <= -np.pi, out + 2 * np.pi, out)  # mod can round up to 2 pi
    out = np.where((a > -np.pi) & (a <= np.pi), a, out)  # exact where nothing to wrap
    return float(out) if out.ndim == 0 else out


def angle_error(estimate: ArrayLike, truth: ArrayLike):
    """Signed smallest difference ``estimate - truth`` of angles, in (-pi, pi]."""
    a = np.asarray(estimate, dtype=np.float64)
    b = np.asarray(truth, dtype=np.float64)
    try:
        diff = a - b
    except ValueError:
        raise ValueError(f"estimate/truth: shapes {a.shape} and {b.shape} do not broadcast") \
            from None
    return wrap_angle(diff)


def rotation_angle_error(estimate, truth):
    """Geodesic angle between rotations,  theta = |log(R_est^-1 R_true)|  in [0, pi].

    Parameters
    ----------
    estimate, truth : Rotation, matrices or quaternions (see :func:`as_rotation`)
        Single or batches of equal length (or one of them single).

    Returns
    -------
    float or ndarray of shape (n,)
        Angle in radians.
    """
    r1 = as_rotation(estimate, "estimate")
    r2 = as_rotation(truth, "truth")
    if not (r1.single or r2.single) and len(r1) != len(r2):
        raise ValueError(f"estimate/truth: expected batches of equal length, got "
                         f"{len(r1)} and {len(r2)}")
    angle = (r1.inv() * r2).magnitude()
    return float(angle) if np.ndim(angle) == 0 else np.asarray(angle)


def rate(flags: ArrayLike) -> float:
    """Fraction of ``True`` in ``flags`` (a success rate, a bad-estimation rate).

    Raises
    ------
    ValueError
        On an empty input, or values other than booleans or 0/1.
    """
    f = np.asarray(flags)
    if f.size == 0:
        raise ValueError("flags: expected at least one flag, got an empty array "
                         "(a rate of nothing is undefined)")
    if f.dtype != np.bool_:
        if not np.issubdtype(f.dtype, np.number) or not np.all(np.isin(f, (0, 1))):
            raise ValueError("flags: expected booleans (or 0/1)")
        f = f.astype(bool)
    return float(np.mean(f))


def position_error(estimate: ArrayLike, truth: ArrayLike):
    """Euclidean distance per row,  |p_est - p_true|.

    Parameters
    ----------
    estimate, truth : array_like of shape (n, dim) or (dim,)

    Returns
    -------
    ndarray of shape (n,) or float
    """
    a = _finite(estimate, "estimate")
    b = _finite(truth, "truth")
    if a.shape != b.shape:
        raise ValueError(f"estimate/truth: expected equal shapes, got {a.shape} and {b.shape}")
    d = np.linalg.norm(np.atleast_1d(a - b), axis=-1)
    return float(d) if d.ndim == 0 else d


def summary(values: ArrayLike, *, ddof: int = 0) -> dict[str, float]:
    """``{"mean", "std", "median", "min", "max"}`` of ``values`` as plain floats (for JSON).

    ``std`` uses ``ddof`` (0, numpy's default, so that one run gives 0, not NaN).
    """
    v = _finite(values, "values").reshape(-1)
    if v.size <= ddof:
        raise ValueError(f"values: expected more than {ddof} value(s) for ddof={ddof}")
    return {"mean": float(v.mean()), "std": float(v.std(ddof=ddof)),
            "median": float(np.median(v)), "min": float(v.min()), "max": float(v.max())}
