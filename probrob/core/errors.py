"""Exceptions shared by every probrob layer."""

from __future__ import annotations


class ProbrobError(Exception):
    """Base class of probrob's own errors (bad input still raises :class:`ValueError`)."""


class NotResetError(ProbrobError, RuntimeError):
    """An estimator method that needs a belief was called before :meth:`Estimator.reset`."""


class WorldError(ProbrobError, ValueError):
    """A world file is missing, malformed or names an asset that does not exist."""


class ClosedError(ProbrobError, RuntimeError):
    """A world, camera or scenario was used after ``close()``."""


class PluginError(ProbrobError, ValueError):
    """A plug-in entry point (or a ``module:factory`` reference) could not be used.

    The message is one line naming the distribution, the entry-point group and the entry's
    name, then the problem; ``plugin``, ``group`` and ``name`` hold the first three.
    """

    def __init__(self, message: str, *, plugin: str = "", group: str = "", name: str = "") -> None:
        super().__init__(message)
        self.plugin, self.group, self.name = plugin, group, name


class LikelihoodUnderflowError(ProbrobError, ValueError):
    """An observation's likelihood is zero (in floating point) under the whole belief: no
    hypothesis explains it, so Bayes' rule has nothing to normalise (Thrun, Burgard, Fox,
    *Probabilistic Robotics*, Table 2.1: the normaliser eta would be the inverse of a zero
    sum).

    A filter may answer by widening its likelihood and trying again, or by skipping the
    update; a caller tells this case from bad input by its type, not by its message.
    """


class MissingExtraError(ProbrobError, ModuleNotFoundError):
    """A feature needs an optional dependency that is not installed.

    ``extra`` names the ``pip install "probrob[EXTRA]"`` that brings it (``"sim"`` for
    PyBullet's worlds). A :class:`ModuleNotFoundError`, so ``pytest.importorskip`` and
    ``except ImportError`` treat it as the missing module it is.
    """

    def __init__(self, message: str, *, extra: str, name: str | None = None) -> None:
        super().__init__(message, name=name)
        self.extra = extra

