"""Input checks shared by the corridor estimators (validate before changing any state)."""

from __future__ import annotations

import numpy as np

from probrob.core.beliefs import GaussianBelief
from probrob.corridor.models import CorridorMap, DetectorModel, DoorObservation, OdometryNoise


#: An odometry reading may exceed the corridor's length by this many standard deviations of
#: the odometry noise of a move of that length (see :func:`max_displacement`).
ODOMETRY_SIGMAS = 6.0


def max_displacement(corridor_map: CorridorMap, odometry_noise: OdometryNoise) -> float:
    """The largest odometry reading (metres, either sign) the corridor model allows.

    No move inside the corridor is longer than the corridor, ``L``; the reading of such a
    move is within ``ODOMETRY_SIGMAS`` standard deviations of its noise,
    ``sqrt(odometry_noise.variance(L))``. A larger reading is not a displacement of this
    model (a unit mix-up, a corrupted log) and would make the grid filter's motion kernel
    as long as the reading.
    """
    length = corridor_map.length
    return float(length + ODOMETRY_SIGMAS * np.sqrt(odometry_noise.variance(length)))


def check_control(control, limit: float | None = None) -> float:
    """The odometry reading as a float; ``control`` is an array of shape (1,) (metres).

    ``limit``: the largest magnitude accepted (:func:`max_displacement` of the estimator's
    models), else ``ValueError`` naming it.
    """
    u = np.asarray(control, dtype=np.float64) if not isinstance(control, str) else None
    if u is None or u.shape not in ((1,), ()):
        raise ValueError(f"control: expected the odometry displacement as an array of shape (1,), "
                         f"got {control!r}")
    if not np.isfinite(u).all():
        raise ValueError(f"control: expected a finite displacement, got {control!r}")
    value = float(u.reshape(-1)[0])
    if limit is not None and abs(value) > limit:
        raise ValueError(f"control: expected an odometry displacement of at most {limit:.6g} m "
                         f"in magnitude (the corridor's length plus {ODOMETRY_SIGMAS:g} standard "
                         f"deviations of its odometry noise), got {value!r}")
    return value


def check_observation(observation) -> DoorObservation:
    if not isinstance(observation, DoorObservation):
        raise ValueError("observation: expected a probrob.corridor.DoorObservation or None, got "
                         f"{type(observation).__name__}")
    return observation


def check_models(corridor_map, odometry_noise, detector_model) -> None:
    for name, value, kind in (("corridor_map", corridor_map, CorridorMap),
                              ("odometry_noise", odometry_noise, OdometryNoise),
                              ("detector_model", detector_model, DetectorModel)):
        if not isinstance(value, kind):
            raise ValueError(f"{name}: expected a {kind.__name__}, got {type(value).__name__}")


def check_gaussian_prior(prior) -> GaussianBelief:
    if not isinstance(prior, GaussianBelief) or prior.dim != 1:
        raise ValueError("prior: expected None or a 1-D probrob.core.GaussianBelief, got "
                         f"{type(prior).__name__}")
    return prior
