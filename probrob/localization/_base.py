"""What the six localization methods share: observations, priors, point estimates."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from probrob.core import Estimate, Estimator, GridBelief
from probrob.localization.beliefs import PoseGridBelief
from probrob.localization.space_model import EigenspaceModel, check_images
from probrob.localization.states import Action, GridStateSpace
from probrob.localization.transitions import TransitionModel

# Mass a known start state or a recognised state gets; the rest is spread over all states,
# so that no state has probability exactly zero (a later observation can still find it).
KNOWN_STATE_MASS = 1.0 - 1e-9


@dataclass(frozen=True, eq=False)
class CameraImages:
    """One observation: the grey image of the forward camera and, optionally, of the side
    camera (perpendicular to the direction of travel, Section 5).

    Estimators also accept a bare array (the forward image) or a tuple of one or two arrays.
    Images are what a robot delivers; the estimators compute the eigenspace distances with
    their space model.
    """

    forward: NDArray
    side: NDArray | None = None

    @classmethod
    def coerce(cls, observation: Any) -> "CameraImages":
        """``observation`` as CameraImages; a side image is checked here (a grey image of
        finite pixels) also for the estimators that do not use it, the forward one by the
        space model it is compared with."""
        if isinstance(observation, cls):
            images = observation
        elif isinstance(observation, np.ndarray):
            images = cls(observation)
        elif isinstance(observation, tuple) and len(observation) in (1, 2):
            images = cls(*observation)
        else:
            raise ValueError("observation: expected CameraImages, a grey image array or a tuple "
                             f"(forward, side), got {type(observation).__name__}")
        if images.side is not None:
            shape = np.shape(images.side)
            if len(shape) != 2:
                raise ValueError(f"observation.side: expected a grey image (H, W), got shape {shape}")
            check_images(images.side, shape, "observation.side")
        return images


class GridLocalizer(Estimator):
    """Base of the localization estimators; state ``(x, y, heading)``, heading an angle.

    Subclasses store ``state_space`` and ``space_model`` (and ``transitions`` where used).
    ``reset(prior)`` accepts ``None`` (uniform: position unknown), a state index or a pose
    ``(x, y, heading)`` (known start: near-one-hot), or a ``GridBelief`` over the states.
    """

    state_dim = 3
    angular_dims = (2,)
    _probrob_tags = {"deterministic": True}   # no random draws: the rng is not used

    state_space: GridStateSpace
    space_model: EigenspaceModel

    # -- checks -------------------------------------------------------------------------
    def _check_models(self) -> None:
        if not isinstance(self.state_space, GridStateSpace):
            raise ValueError(f"state_space: expected a GridStateSpace, got {self.state_space!r}")
        n = self.state_space.n_states
        for name in ("space_model", "side_space_model"):
            m = getattr(self, name, None)
            if m is None and name == "side_space_model":
                continue
            if not isinstance(m, EigenspaceModel) or m.n_states != n:
                raise ValueError(f"{name}: expected an EigenspaceModel over {n} states, got "
                                 f"{getattr(m, 'n_states', type(m).__name__)}")
        t = getattr(self, "transitions", None)
        if t is not None and (not isinstance(t, TransitionModel)
                              or not t.state_space.same_as(self.state_space)):
            raise ValueError("transitions: expected a TransitionModel over this state_space")

    def _action(self, control: Any) -> Action:
        return Action.parse(control, "control")

    def _distances(self, image: NDArray, name: str = "observation.forward",
                   model: EigenspaceModel | None = None) -> NDArray[np.float64]:
        return (model or self.space_model).distances(image, name)

    # -- beliefs ------------------------------------------------------------------------
    @property
    def _cell_volume(self) -> float:
        return self.state_space.cell_size ** 2 * 2 * np.pi / self.state_space.n_orientations

    def _belief(self, log_p: NDArray[np.float64], recognized: int = -1) -> PoseGridBelief:
        return PoseGridBelief(log_p, self.state_space.centers, self._cell_volume, recognized)

    def _belief_from_p(self, p: NDArray[np.float64]) -> PoseGridBelief:
        """The belief of normalised probabilities ``p`` (a linear-space step's output)."""
        return PoseGridBelief.from_probabilities(p, self.state_space.centers, self._cell_volume)

    def _concentrated(self, state: int) -> PoseGridBelief:
        """Near-one-hot belief on ``state`` (a known start or a recognised image)."""
        n = self.state_space.n_states
        log_p = np.full(n, np.log((1 - KNOWN_STATE_MASS) / max(n - 1, 1)))
        log_p[state] = np.log(KNOWN_STATE_MASS)
        return self._belief(log_p)

    def _reset(self, prior: Any, rng: np.random.Generator) -> PoseGridBelief:
        self._check_models()
        n = self.state_space.n_states
        if prior is None:
            return self._belief(np.full(n, -np.log(n)))
        if isinstance(prior, GridBelief):
            if prior.log_p.shape != (n,):
                raise ValueError(f"prior: expected a GridBelief over {n} states, got "
                                 f"{prior.log_p.shape[0]}")
            return self._belief(np.array(prior.log_p))
        if isinstance(prior, (int, np.integer)) and not isinstance(prior, bool):
            return self._concentrated(self.state_space.check_state(prior, "prior"))
        try:
            pose = np.asarray(prior, dtype=np.float64)
        except (TypeError, ValueError):
            pose = None
        if pose is not None and pose.shape == (3,):
            return self._concentrated(self.state_space.nearest_state(pose, "prior"))
        raise ValueError("prior: expected None, a state index, a pose (x, y, heading) or a "
                         f"GridBelief over {n} states, got {prior!r}")

    def _known_state(self) -> int | None:
        """The last estimate when the belief is concentrated on it (> 1/2), else None."""
        b = self.belief_
        i = b.point_index()
        return i if b.log_p[i] > np.log(0.5) else None

    # -- estimate -----------------------------------------------------------------------
    def estimate(self) -> Estimate:
        """The recognised (or most probable) state's ``(x, y, heading)``.

        ``cov`` is taken about that state with heading differences wrapped; ``spread`` is
        the root of its trace. ``info``: ``state_index``, ``probability`` (its mass).
        """
        self._check_is_reset("estimate")
        b = self.belief_
        i = b.point_index()
        cov = b.cov()
        return Estimate(state=self.state_space.centers[i], cov=cov,
                        spread=float(np.sqrt(max(np.trace(cov), 0.0))), belief=b,
                        info={"state_index": i, "probability": b.mass(i)})
