"""A grid belief over poses ``(x, y, heading)`` whose heading is treated as an angle.

:class:`probrob.core.GridBelief` takes Euclidean distances and arithmetic means over all its
coordinates, which is wrong for a heading near the 0 / 2 pi seam (the mean of 10 deg and
350 deg is not 180 deg). :class:`PoseGridBelief` keeps the core class and its storage and
overrides the four methods that touch the heading.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core import GridBelief
from probrob.localization.jit import weighted_pose_cov


def wrap_angle(a: ArrayLike) -> NDArray[np.float64]:
    """Angles wrapped to ``[-pi, pi)``."""
    return (np.asarray(a, dtype=np.float64) + np.pi) % (2 * np.pi) - np.pi


@dataclass(frozen=True, eq=False)
class PoseGridBelief(GridBelief):
    """:class:`~probrob.core.GridBelief` over ``(x, y, heading)`` centres.

    Parameters
    ----------
    log_p : array_like of shape (n_states,)
    centers : array_like of shape (n_states, 3)
        ``(x, y, heading)``; heading in radians.
    cell_volume : float
        ``cell_size**2 * 2 pi / 8`` for the localization grids, so that :meth:`log_prob`
        is a density in (m^2 rad)^-1 like the particle and Gaussian beliefs'.
    recognized : int, default -1
        The state a recognition method chose inside this belief (``-1``: none; the point
        estimate is then the most probable state). Used by the pseudo-MDP method, whose
        belief is the motion-only prediction while its estimate is a recognised image.
    """

    recognized: int = -1

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.centers.shape[1] != 3:
            raise ValueError(f"centers: expected shape (n_states, 3), got {self.centers.shape}")
        if not -1 <= int(self.recognized) < self.log_p.shape[0]:
            raise ValueError(f"recognized: expected -1 or a state index, got {self.recognized}")
        object.__setattr__(self, "recognized", int(self.recognized))

    @classmethod
    def from_probabilities(cls, p: NDArray[np.float64], centers: NDArray[np.float64],
                           cell_volume: float, recognized: int = -1) -> "PoseGridBelief":
        """A belief from normalised probabilities, for the estimators' linear-space step.

        ``p`` (non-negative, summing to one) and ``centers`` (a read-only ``(n, 3)`` array,
        e.g. ``GridStateSpace.centers``) are trusted: the step that made ``p`` has checked
        it, and the belief is built without the normalisation pass and the checks of the
        constructor. ``log_p`` is computed on first use (one ``log`` per state), so a
        step whose estimate reads only ``p`` takes no logarithm.
        """
        self = object.__new__(cls)
        p = np.asarray(p, dtype=np.float64)
        p.setflags(write=False)
        for name, value in (("centers", centers), ("cell_volume", float(cell_volume)),
                            ("recognized", int(recognized)), ("_p", p),
                            ("_linear_", True)):
            object.__setattr__(self, name, value)
        return self

    def __getattr__(self, name: str):
        # only reached for attributes not set: ``log_p`` of a belief made by
        # :meth:`from_probabilities`, computed once from ``p``
        if name == "log_p" and "_p" in self.__dict__:
            with np.errstate(divide="ignore"):
                log_p = np.log(self.__dict__["_p"])
            log_p.setflags(write=False)
            object.__setattr__(self, "log_p", log_p)
            return log_p
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def p(self) -> NDArray[np.float64]:
        """Probabilities, shape (n_states,) (kept, not recomputed, when the belief has them)."""
        p = self.__dict__.get("_p")
        if p is None:
            p = np.exp(self.log_p)
            p.setflags(write=False)
            object.__setattr__(self, "_p", p)
        return p

    @property
    def _linear(self) -> bool:
        """Made by :meth:`from_probabilities` (``p`` is the primary form, ``log_p`` derived)."""
        return "_linear_" in self.__dict__

    def mass(self, state: int) -> float:
        """Probability of state index ``state`` (read from the belief's own form)."""
        return float(self.p[state] if self._linear else np.exp(self.log_p[state]))

    def map_index(self) -> int:
        """Index of the most probable state (the first of equals), in the belief's own form."""
        return int(np.argmax(self.p if self._linear else self.log_p))

    def log_prob(self, state: ArrayLike) -> float:
        """Log density at ``state``: log mass of its cell minus ``log(cell_volume)``."""
        if not self._linear:
            return super().log_prob(state)
        with np.errstate(divide="ignore"):
            return float(np.log(self.p[self.cell_index(state)]) - np.log(self.cell_volume))

    def point_index(self) -> int:
        """The recognised state if there is one, else the most probable state."""
        return self.recognized if self.recognized >= 0 else self.map_index()

    def mean(self) -> NDArray[np.float64]:
        """Weighted mean; the heading is the circular mean ``atan2(E sin, E cos)``."""
        p = self.p
        xy = p @ self.centers[:, :2]
        h = np.arctan2(p @ np.sin(self.centers[:, 2]), p @ np.cos(self.centers[:, 2]))
        return np.array([xy[0], xy[1], h % (2 * np.pi)])

    def cov(self) -> NDArray[np.float64]:
        """Covariance about :meth:`point_index`'s centre, heading differences wrapped.

        Taken about the point estimate (not the mean) because a multi-modal grid belief's
        mean can lie in a wall; the trace is then the mean squared error of the estimate
        under the belief.
        """
        i = self.point_index()
        if self._linear:                  # the estimators' fast path: one compiled pass
            return weighted_pose_cov(self.p, self.centers, i, 2 * np.pi)
        d = self.centers - self.centers[i]
        h = d[:, 2]                       # headings in [0, 2 pi): differences in (-2 pi, 2 pi)
        h[h >= np.pi] -= 2 * np.pi        # one shift wraps them (cheaper than a modulo)
        h[h < -np.pi] += 2 * np.pi
        return (self.p[:, None] * d).T @ d

    def cell_index(self, state: ArrayLike) -> int:
        """Index of the state nearest to ``state`` with the heading difference wrapped."""
        s = np.asarray(state, dtype=np.float64).reshape(-1)
        if s.shape != (3,) or not np.all(np.isfinite(s)):
            raise ValueError(f"state: expected a finite (x, y, heading), got {state!r}")
        d = self.centers - s
        d[:, 2] = wrap_angle(d[:, 2])
        return int(np.argmin(np.sum(d * d, axis=1)))
