"""The estimator interface every probrob filter follows.

Conventions (scikit-learn and filterpy):

* ``__init__`` only stores its arguments, under the same names; state made later ends in ``_``.
* :meth:`Estimator.reset` makes the belief (``belief_``) and the generator (``rng_``).
* :meth:`Estimator.predict` applies a control, :meth:`Estimator.update` a measurement
  (``None`` means no measurement), both return ``self``.
* :meth:`Estimator.estimate` has no side effects and draws no random numbers.
* :meth:`Estimator.step` is predict, update, estimate; subclasses do not override it.

A subclass writes ``_reset``, ``_predict``, ``_update`` and ``estimate``. It validates its
input *before* changing anything, so that a ``ValueError`` leaves the belief as it was.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar, Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from probrob.core.beliefs import Belief
from probrob.core.errors import NotResetError
from probrob.core.params import Parameterised
from probrob.core.seeding import RNGLike, as_generator


@dataclass(frozen=True, eq=False)
class Estimate:
    """A point estimate with its uncertainty.

    Attributes
    ----------
    state : ndarray of shape (state_dim,)
        The point estimate (mean, MAP cell, ... as the estimator defines it).
    cov : ndarray of shape (state_dim, state_dim) or None
        Its covariance where the belief gives one.
    spread : float
        A scalar uncertainty in state units (root of the covariance trace unless the
        estimator documents otherwise).
    belief : Belief or None
        The belief the estimate was taken from, for :meth:`log_prob`. Beliefs are
        immutable, so this is a reference, not a copy.
    info : mapping
        Estimator-specific extras (mode chosen, number of hypotheses, ...).
    """

    state: NDArray[np.float64]
    cov: NDArray[np.float64] | None = None
    spread: float = float("nan")
    belief: Belief | None = field(default=None, repr=False)
    info: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        s = np.array(self.state, dtype=np.float64).reshape(-1)
        s.setflags(write=False)
        object.__setattr__(self, "state", s)
        if self.cov is not None:
            c = np.array(self.cov, dtype=np.float64)
            c.setflags(write=False)
            object.__setattr__(self, "cov", c)

    def log_prob(self, truth: ArrayLike) -> float:
        """Log density of the belief at ``truth`` (NaN when there is no belief)."""
        if self.belief is None:
            return float("nan")
        return self.belief.log_prob(truth)


class Estimator(Parameterised):
    """Base class of every probrob estimator.

    ``get_params()``, ``clone()`` and ``repr`` come from
    :class:`~probrob.core.params.Parameterised`.

    Class attributes a subclass sets
    --------------------------------
    state_dim : int
        Length of the state vector that :meth:`estimate` returns.
    angular_dims : tuple of int
        Indices of state components that are angles (for angle-aware metrics).
    """

    state_dim: ClassVar[int] = 1
    angular_dims: ClassVar[tuple[int, ...]] = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "step" in cls.__dict__:
            raise TypeError(f"{cls.__name__} overrides Estimator.step; write _predict/_update")

    # -- the loop ----------------------------------------------------------------------
    def reset(self, prior: Any = None, *, rng: RNGLike = None) -> "Estimator":
        """Start a new episode from ``prior`` (the estimator's default prior if ``None``)."""
        generator = as_generator(rng)
        belief = self._reset(prior, generator)
        self.rng_ = generator
        self.belief_ = belief
        self.n_predicts_ = 0
        self.n_updates_ = 0
        return self

    def predict(self, control: Any) -> "Estimator":
        """Propagate the belief through the motion model with ``control``."""
        self._check_is_reset("predict")
        self.belief_ = self._predict(control)
        self.n_predicts_ += 1
        return self

    def update(self, observation: Any) -> "Estimator":
        """Condition the belief on ``observation``; ``None`` leaves it as it is."""
        self._check_is_reset("update")
        if observation is None:
            return self
        self.belief_ = self._update(observation)
        self.n_updates_ += 1
        return self

    def step(self, control: Any, observation: Any) -> Estimate:
        """``predict(control)``, then ``update(observation)``, then ``estimate()``."""
        return self.predict(control).update(observation).estimate()

    def estimate(self) -> Estimate:
        """The current point estimate; no side effects, no random draws."""
        raise NotImplementedError

    # -- what a subclass writes ----------------------------------------------------------
    def _reset(self, prior: Any, rng: np.random.Generator) -> Belief:
        """Return the initial belief (validate ``prior`` first)."""
        raise NotImplementedError

    def _predict(self, control: Any) -> Belief:
        """Return the predicted belief; do not change ``self`` except ``self.rng_`` draws."""
        raise NotImplementedError

    def _update(self, observation: Any) -> Belief:
        """Return the posterior belief; raise ``ValueError`` before changing anything."""
        raise NotImplementedError

    # -- helpers ------------------------------------------------------------------------
    def _check_is_reset(self, method: str) -> None:
        if not hasattr(self, "belief_"):
            raise NotResetError(f"{type(self).__name__}.{method}() called before reset()")
