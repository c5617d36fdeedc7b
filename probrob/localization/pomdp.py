"""Methods 5 and 6: the POMDP localizer with one and with two cameras (Sections 4-5).

    B_t(s) = K * O(s) * sum_{s'} T(s, s', a) B_{t-1}(s')               (eq. 1)
    O(s) ~ 1 / d(s)                                                     (eq. 3)
    two cameras: O(s) ~ (1 / d_1(s)) * (1 / d_2(s))                     (Section 5)

Beyond the paper, ``kernel`` chooses another link from distance to likelihood (Gaussian or
softmax, with a scale fit by :func:`~probrob.localization.kernels.fit_temperature`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from probrob.localization._base import CameraImages, GridLocalizer
from probrob.localization.beliefs import PoseGridBelief
from probrob.localization.jit import scale_normalise
from probrob.localization.kernels import (ObservationKernel, belief_predict_linear,
                                          observation_likelihood)
from probrob.localization.space_model import EigenspaceModel
from probrob.localization.states import GridStateSpace
from probrob.localization.transitions import TransitionModel


class POMDPLocalizer(GridLocalizer):
    """Grid POMDP with the forward camera (eq. 3 by default).

    Parameters
    ----------
    state_space : GridStateSpace
    transitions : TransitionModel
    space_model : EigenspaceModel
    kernel : ObservationKernel, default INVERSE
    kernel_scale : float, optional
        sigma (GAUSSIAN) or tau (SOFTMAX); required for those.

    References
    ----------
    Gechter, Thomas, Charpillet, Section 4 ("Second step"), eqs. 1 and 3.
    """

    def __init__(self, state_space: GridStateSpace, transitions: TransitionModel,
                 space_model: EigenspaceModel,
                 kernel: ObservationKernel = ObservationKernel.INVERSE,
                 kernel_scale: float | None = None) -> None:
        self.state_space = state_space
        self.transitions = transitions
        self.space_model = space_model
        self.kernel = kernel
        self.kernel_scale = kernel_scale

    def _reset(self, prior: Any, rng: np.random.Generator) -> PoseGridBelief:
        if not isinstance(self.kernel, ObservationKernel):
            raise ValueError(f"kernel: expected an ObservationKernel, got {self.kernel!r}")
        if self.kernel is not ObservationKernel.INVERSE and not (
                self.kernel_scale is not None and np.isfinite(self.kernel_scale)
                and self.kernel_scale > 0):
            raise ValueError(f"kernel_scale: expected a positive scale for {self.kernel.value}, "
                             f"got {self.kernel_scale}")
        return super()._reset(prior, rng)

    def _predict(self, control: Any) -> PoseGridBelief:
        T = self.transitions.fast_matrix(self._action(control))
        return self._belief_from_p(belief_predict_linear(self.belief_.p, T))  # sum_{s'} T B

    def _likelihood(self, observation: Any) -> np.ndarray:
        """O(s) up to a constant factor (linear space)."""
        obs = CameraImages.coerce(observation)
        return observation_likelihood(self._distances(obs.forward), self.kernel,
                                      self.kernel_scale)

    def _update(self, observation: Any) -> PoseGridBelief:
        o = self._likelihood(observation)                               # O(s)
        post = np.array(self.belief_.p)
        if not scale_normalise(post, o, True) > 0:                      # K O(s) prior(s)
            raise ValueError("observation: zero likelihood for every state the prior allows")
        return self._belief_from_p(post)


class TwoCameraPOMDPLocalizer(POMDPLocalizer):
    """Grid POMDP with a forward and a side camera: the product of both likelihoods.

    Parameters
    ----------
    state_space, transitions, space_model, kernel, kernel_scale
        As :class:`POMDPLocalizer` (``space_model`` is the forward camera's database).
    side_space_model : EigenspaceModel, optional
        The side camera's own database. If omitted, the forward database is reused, as
        the paper does ("the database is still adapted"): the side camera at
        ``(cell, h)`` is compared with the forward images of ``(cell, h + side_heading_offset)``.
    side_heading_offset : int, default 2
        Orientation steps (45 deg each, counter-clockwise) from the forward to the side
        camera's axis: 2 for a camera looking left, -2 (or 6) for one looking right.

    References
    ----------
    Gechter, Thomas, Charpillet, Section 5 and Figure 2.
    """

    def __init__(self, state_space: GridStateSpace, transitions: TransitionModel,
                 space_model: EigenspaceModel,
                 side_space_model: EigenspaceModel | None = None,
                 side_heading_offset: int = 2,
                 kernel: ObservationKernel = ObservationKernel.INVERSE,
                 kernel_scale: float | None = None) -> None:
        super().__init__(state_space, transitions, space_model, kernel, kernel_scale)
        self.side_space_model = side_space_model
        self.side_heading_offset = side_heading_offset

    def _reset(self, prior: Any, rng: np.random.Generator) -> PoseGridBelief:
        if isinstance(self.side_heading_offset, bool) or not isinstance(
                self.side_heading_offset, (int, np.integer)):
            raise ValueError("side_heading_offset: expected an integer number of 45 deg steps, "
                             f"got {self.side_heading_offset!r}")
        return super()._reset(prior, rng)

    def _likelihood(self, observation: Any) -> np.ndarray:
        obs = CameraImages.coerce(observation)
        if obs.side is None:
            raise ValueError("observation: expected two images (forward, side), got only the "
                             "forward one")
        d1 = self._distances(obs.forward)
        if self.side_space_model is not None:
            d2 = self._distances(obs.side, "observation.side", self.side_space_model)
        else:
            d2 = self._distances(obs.side, "observation.side")[
                self.state_space.rotated(self.side_heading_offset)]
        return (observation_likelihood(d1, self.kernel, self.kernel_scale)       # O_1(s)
                * observation_likelihood(d2, self.kernel, self.kernel_scale))    # * O_2(s)
