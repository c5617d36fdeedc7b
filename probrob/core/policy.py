"""The policy interface: the choice of an action from a belief.

An estimator says what the robot believes; a policy says what to do about it: the next
camera move, camera setting or processing step (the recovery planner of Blessing, Lanser
and Zierl, "Vision-based handling with a mobile robot", sec. "Error-Handling"; the
next-best view on a particle filter's belief). The conventions follow
:class:`~probrob.core.estimator.Estimator`:

* ``__init__`` only stores its arguments, under the same names; state made later ends in ``_``.
* :meth:`Policy.reset` makes the generator (``rng_``) and returns ``self``.
* :meth:`Policy.propose` returns an action of the class's ``action_type`` for a belief. It
  is deterministic given the generator's state, never changes the belief, and rejects a
  belief it cannot act on with ``ValueError`` before drawing anything.

A subclass sets ``action_type`` and writes ``_propose`` (and ``_reset`` if it keeps state);
:func:`probrob.testing.check_policy` checks the rules.

Examples
--------
>>> import numpy as np
>>> from probrob.core import GaussianBelief
>>> class Toward(Policy):
...     action_type = float
...     def __init__(self, gain=0.5):
...         self.gain = gain
...     def _propose(self, belief):
...         if not isinstance(belief, GaussianBelief):
...             raise ValueError("belief: expected a GaussianBelief")
...         return float(-self.gain * belief.mean()[0])
>>> Toward().reset(rng=0).propose(GaussianBelief(np.array([2.0]), np.eye(1)))
-1.0
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from probrob.core.errors import NotResetError
from probrob.core.params import Parameterised
from probrob.core.seeding import RNGLike, as_generator

__all__ = ["Policy"]


class Policy(Parameterised):
    """Base class of every probrob policy.

    Class attributes a subclass sets
    --------------------------------
    action_type : type or tuple of types
        What :meth:`propose` returns (``isinstance(action, action_type)``).
    """

    action_type: ClassVar[type | tuple[type, ...]] = object

    def reset(self, *, rng: RNGLike = None) -> "Policy":
        """Start over: a new generator (int, ``SeedSequence`` or ``Generator``) and state."""
        generator = as_generator(rng)
        self._reset(generator)
        self.rng_ = generator
        return self

    def propose(self, belief: Any) -> Any:
        """The action for ``belief`` (validated first: ``ValueError`` names what is wrong)."""
        self._check_is_reset("propose")
        return self._propose(belief)

    # -- what a subclass writes ----------------------------------------------------------
    def _reset(self, rng: np.random.Generator) -> None:
        """Validate the parameters and make any state (nothing by default)."""

    def _propose(self, belief: Any) -> Any:
        """Return the action; raise ``ValueError`` for a bad belief before any draw."""
        raise NotImplementedError

    # -- helpers ------------------------------------------------------------------------
    def _check_is_reset(self, method: str) -> None:
        if not hasattr(self, "rng_"):
            raise NotResetError(f"{type(self).__name__}.{method}() called before reset()")
