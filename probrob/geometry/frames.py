"""Poses moved by a twist in their own frame: a fixed offset, or a seeded random one.

``T exp(xi^)`` with ``xi = (rho, phi)`` (translation in m, then rotation vector in rad, the
twist order of :mod:`probrob.core.se3`) moves the pose T in its own frame. A fixed ``xi``
models a calibration error (a wrong board pose or hand-eye transform given to an estimator
while the simulation keeps the true one); ``xi ~ N(0, Sigma)`` a noisy pose measurement or
a perturbed initial guess.

References
----------
T. D. Barfoot, *State Estimation for Robotics*, Cambridge University Press, 2017, ch. 7
(perturbations on SE(3)).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.se3 import check_rigid, exp_se3
from probrob.core.seeding import RNGLike, as_generator

__all__ = ["offset_pose", "perturb_pose", "offset_at_magnitude"]


def offset_pose(T: ArrayLike, twist: ArrayLike) -> NDArray[np.float64]:
    """T exp(xi^): the pose T moved by ``twist`` = (rho, phi) (m, rad) in its own frame.

    Parameters
    ----------
    T : array_like of shape (4, 4)
    twist : array_like of shape (6,)

    Returns
    -------
    ndarray of shape (4, 4)
    """
    return check_rigid(T, "T") @ exp_se3(twist)


def _check_sizes(**sizes: float) -> None:
    """Each of ``sizes`` a finite number >= 0 (ValueError naming the first that is not)."""
    for name, v in sizes.items():
        if not (np.isfinite(v) and v >= 0):
            raise ValueError(f"{name}: expected a finite number >= 0, got {v!r}")


def perturb_pose(T: ArrayLike, translation_std: float, rotation_std: float,
                 rng: RNGLike) -> NDArray[np.float64]:
    """T exp(xi^) with xi ~ N(0, diag(translation_std^2 I, rotation_std^2 I)) (m, rad).

    Parameters
    ----------
    T : array_like of shape (4, 4)
    translation_std, rotation_std : float
        Standard deviations per axis (>= 0).
    rng : int, SeedSequence or Generator
        Source of the draw (required: same seed, same error).
    """
    _check_sizes(translation_std=translation_std, rotation_std=rotation_std)
    gen = as_generator(rng)
    xi = np.concatenate([gen.normal(0.0, translation_std, 3) if translation_std else np.zeros(3),
                         gen.normal(0.0, rotation_std, 3) if rotation_std else np.zeros(3)])
    return offset_pose(T, xi)


def offset_at_magnitude(T: ArrayLike, translation_m: float, rotation_rad: float,
                        rng: RNGLike) -> NDArray[np.float64]:
    """exp(xi^) T with |rho| = ``translation_m`` and |phi| = ``rotation_rad`` in random directions.

    A start of a known size for a registration (how far from the truth an alignment still
    converges): both directions uniform on the sphere, drawn from ``rng`` (translation
    first). The offset acts on the left, in the frame T maps into.

    Parameters
    ----------
    T : array_like of shape (4, 4)
    translation_m, rotation_rad : float
        Sizes of the offset (>= 0).
    rng : int, SeedSequence or Generator

    Returns
    -------
    ndarray of shape (4, 4)
    """
    _check_sizes(translation_m=translation_m, rotation_rad=rotation_rad)
    T = check_rigid(T, "T")
    gen = as_generator(rng)
    d, a = gen.normal(size=3), gen.normal(size=3)
    xi = np.r_[translation_m * d / np.linalg.norm(d), rotation_rad * a / np.linalg.norm(a)]
    return exp_se3(xi) @ T
