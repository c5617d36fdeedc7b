"""Methods 5 and 6: the POMDP localizer with one and with two cameras (Sections 4-5).

    B_t(s) = K * O(s) * sum_{s'} T(s, s', a) B_{t-1}(s')               (eq. 1)
    O(s) ~ 1 / d(s)                                                     (eq. 3)
    two cameras: O(s) ~ (1 / d_1(s)) * (1 / d_2(s))                     (Section 5)

Beyond the paper, ``kernel`` chooses another link from distance to likelihood (Gaussian or
softmax, with a scale fit by :func:`~probrob.localization.kernels.fit_temperature`), and
``kidnap_probability`` ``eps`` mixes a uniform belief into every prediction,

    B^-_t(s) = (1 - eps) sum_{s'} T(s, s', a) B_{t-1}(s') + eps / |S|

the transition model of a robot that may be carried anywhere (Thrun, Burgard & Fox,
*Probabilistic Robotics*, Section 8.3.5, the kidnapped robot problem; Fox, Burgard & Thrun,
"Markov localization for mobile robots in dynamic environments", JAIR 1999, Section 2.6).
The paper's robot "even if it is totally lost in the environment, can be located in few
steps" (Section 4): with ``eps = 0`` a belief that was sure of a state for a long time
gives every other state ``1e-9`` or less, and an observation likelihood that is only mildly
peaked needs many steps to overcome that.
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
    kidnap_probability : float, default 0
        ``eps`` in [0, 1): the prior probability per step that the robot was carried to
        a state the moves do not explain; the prediction is mixed with ``eps`` of a uniform
        belief (module docstring). 0 is the paper's filter.
    kidnap_on_surprise : bool, default False
        Mix only when the observation is a surprise: when the predicted belief explains it
        worse than a uniform belief would, ``sum_s B^-(s) O(s) < mean_s O(s)`` (a
        re-localisation trigger, like the growing neighbourhood's "the robot estimates its
        state is not sure enough", Section 3, without its threshold).

    References
    ----------
    Gechter, Thomas, Charpillet, Section 4 ("Second step"), eqs. 1 and 3.
    """

    def __init__(self, state_space: GridStateSpace, transitions: TransitionModel,
                 space_model: EigenspaceModel,
                 kernel: ObservationKernel = ObservationKernel.INVERSE,
                 kernel_scale: float | None = None, kidnap_probability: float = 0.0,
                 kidnap_on_surprise: bool = False) -> None:
        self.state_space = state_space
        self.transitions = transitions
        self.space_model = space_model
        self.kernel = kernel
        self.kernel_scale = kernel_scale
        self.kidnap_probability = kidnap_probability
        self.kidnap_on_surprise = kidnap_on_surprise

    def _reset(self, prior: Any, rng: np.random.Generator) -> PoseGridBelief:
        if not isinstance(self.kernel, ObservationKernel):
            raise ValueError(f"kernel: expected an ObservationKernel, got {self.kernel!r}")
        if self.kernel is not ObservationKernel.INVERSE and not (
                self.kernel_scale is not None and np.isfinite(self.kernel_scale)
                and self.kernel_scale > 0):
            raise ValueError(f"kernel_scale: expected a positive scale for {self.kernel.value}, "
                             f"got {self.kernel_scale}")
        eps = self.kidnap_probability
        if isinstance(eps, bool) or not isinstance(eps, (int, float, np.floating)) \
                or not 0.0 <= eps < 1.0:
            raise ValueError(f"kidnap_probability: expected a number in [0, 1), got {eps!r}")
        if not isinstance(self.kidnap_on_surprise, (bool, np.bool_)):
            raise ValueError(f"kidnap_on_surprise: expected a bool, got {self.kidnap_on_surprise!r}")
        return super()._reset(prior, rng)

    def _mixed(self, p: np.ndarray) -> np.ndarray:
        """``(1 - eps) p + eps / n`` (normalised if ``p`` is)."""
        eps = float(self.kidnap_probability)
        return (1.0 - eps) * p + eps / p.size

    def _predict(self, control: Any) -> PoseGridBelief:
        T = self.transitions.fast_matrix(self._action(control))
        p = belief_predict_linear(self.belief_.p, T)                    # sum_{s'} T B
        if self.kidnap_probability > 0 and not self.kidnap_on_surprise:
            p = self._mixed(p)
        return self._belief_from_p(p)

    def _likelihood(self, observation: Any) -> np.ndarray:
        """O(s) up to a constant factor (linear space)."""
        obs = CameraImages.coerce(observation)
        return observation_likelihood(self._distances(obs.forward), self.kernel,
                                      self.kernel_scale)

    def _update(self, observation: Any) -> PoseGridBelief:
        o = self._likelihood(observation)                               # O(s)
        post = np.array(self.belief_.p)
        if self.kidnap_probability > 0 and self.kidnap_on_surprise and post @ o < o.mean():
            post = self._mixed(post)                                    # a surprise
        if not scale_normalise(post, o, True) > 0:                      # K O(s) prior(s)
            raise ValueError("observation: zero likelihood for every state the prior allows")
        return self._belief_from_p(post)


class TwoCameraPOMDPLocalizer(POMDPLocalizer):
    """Grid POMDP with a forward and a side camera: the product of both likelihoods.

    Parameters
    ----------
    state_space, transitions, space_model, kernel, kernel_scale, kidnap_probability, kidnap_on_surprise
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
                 kernel_scale: float | None = None, kidnap_probability: float = 0.0,
                 kidnap_on_surprise: bool = False) -> None:
        super().__init__(state_space, transitions, space_model, kernel, kernel_scale,
                         kidnap_probability, kidnap_on_surprise)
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
