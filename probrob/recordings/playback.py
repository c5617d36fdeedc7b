"""One recorded episode played back through the Scenario protocol, with its public models.

:class:`EpisodePlayback` stands in for a live scenario where a notebook or a script steps an
episode by hand (``reset``, then ``step`` until ``n_steps``) and reads the scenario's public
models (``scenario.board``, ``scenario.space_model()``): the observations and controls are
the recorded ones, the models those the recording holds
(:class:`~probrob.recordings.models.ReplayScenario`), and ``info["truth"]`` the recorded truth.
It imports neither PyBullet nor :mod:`probrob.sim`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import numpy as np

from probrob.recordings.replay import Recording

__all__ = ["EpisodePlayback"]


class EpisodePlayback:
    """Episode ``run`` of the recording in ``root``, as ``reset()`` / ``step()`` return it live.

    Parameters
    ----------
    root : path-like
        A recording folder (:func:`probrob.recordings.record`, or
        :func:`probrob.recordings.shipped`).
    run : int
        Which episode.
    info : callable, optional
        ``info(truth, t) -> dict``: entries to add to each step's ``info`` besides ``"truth"``
        (row ``t`` of the recorded truth) and ``"t"``, for what the live scenario reports
        beside the truth (a state index, a pose derived from the joints).

    Attributes
    ----------
    n_steps : int
        The recorded steps after the first observation.
    prior, context, describe :
        What the comparison reset every estimator with, what its metrics read, and the
        scenario's public facts (as recorded; ``None`` where the scenario has none).

    Any other attribute is the recorded public model of that name (``MissingModel``, an
    ``AttributeError``, names one the recording does not hold).
    """

    def __init__(self, root: str | Path, run: int = 0,
                 info: Callable[[np.ndarray, int], dict] | None = None):
        recording = Recording(root)
        if not isinstance(run, (int, np.integer)) or not 0 <= run < len(recording):
            raise ValueError(f"run: expected an episode index in [0, {len(recording)}), got {run!r}")
        if info is not None and not callable(info):
            raise ValueError(f"info: expected a callable info(truth, t) -> dict, got {info!r}")
        recorded = recording.episode(int(run))
        self._models = recording.scenario(int(run))
        self._episode = recorded["episode"]
        self._info = info
        self._t: int | None = None
        self.n_steps = len(self._episode["controls"])
        self.prior, self.context = recorded["prior"], recorded["context"]
        self.describe = recorded["describe"]
        self.root, self.run = Path(root), int(run)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        return getattr(self._models, name)

    def __repr__(self) -> str:
        return (f"EpisodePlayback({str(self.root)!r}, run={self.run}: "
                f"{self._models._scenario!r}, {self.n_steps} steps)")

    def _step_info(self, t: int) -> dict:
        truth = self._episode["truth"][t]
        extra = self._info(truth, t) if self._info is not None else {}
        return {"truth": truth, "t": t, **extra}

    def reset(self, seed: Any = None) -> tuple[Any, dict]:
        """The recorded first observation and its info (``seed`` is ignored: the episode is
        the recorded one)."""
        self._t = 0
        return self._episode["first_observation"], self._step_info(0)

    def step(self) -> tuple[Any, Any, dict]:
        """The next recorded ``(control, observation, info)``."""
        if self._t is None:
            raise RuntimeError("step: call reset() first")
        if self._t >= self.n_steps:
            raise RuntimeError(f"step: the recorded episode has {self.n_steps} steps, all played")
        self._t += 1
        t = self._t
        return self._episode["controls"][t - 1], self._episode["observations"][t - 1], self._step_info(t)

    def close(self) -> None:
        """Nothing to release (the Scenario protocol's ``close``)."""
