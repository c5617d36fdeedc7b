"""Constructor parameters read back from attributes (scikit-learn's ``get_params``).

The shared base of :class:`~probrob.core.estimator.Estimator` and
:class:`~probrob.core.policy.Policy`: ``__init__`` stores every argument under its own
name, so the parameters can be read back, printed and used to build a fresh copy.
"""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np

__all__ = ["Parameterised"]


class Parameterised:
    """``get_params``, ``clone`` and ``repr`` from the ``__init__`` signature."""

    @classmethod
    def _param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        return [p.name for p in sig.parameters.values()
                if p.name != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]

    def get_params(self) -> dict[str, Any]:
        """The constructor arguments, read back from the attributes of the same name."""
        return {name: getattr(self, name) for name in self._param_names()}

    def clone(self):
        """A new, un-reset object of the same class with the same parameters."""
        return type(self)(**self.get_params())

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items()
                         if not isinstance(v, np.ndarray) or v.size <= 4)
        return f"{type(self).__name__}({args})"
