"""The sample inputs the conformance checks feed an estimator, and estimator tags."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

__all__ = ["CheckEpisode", "DEFAULT_TAGS", "get_tags"]

DEFAULT_TAGS: dict[str, Any] = {"deterministic": False, "xfail_checks": {}, "allow_nonfinite": ()}


@dataclass(frozen=True)
class CheckEpisode:
    """Sample inputs the checks feed an estimator.

    Parameters
    ----------
    controls : sequence
        One control per step, of whatever type the estimator's ``predict`` takes.
    observations : sequence
        One observation per step (``None`` for "no measurement"); same length as
        ``controls``. At least one must not be ``None``.
    prior : object, optional
        Passed to ``reset`` (``None``: the estimator's default prior).
    bad_controls, bad_observations : sequence, optional
        Inputs that ``predict`` / ``update`` must reject with ``ValueError`` (NaN, wrong
        shape, unknown action, ...). Their checks run only when some are given.
    """

    controls: Sequence[Any]
    observations: Sequence[Any]
    prior: Any = None
    bad_controls: Sequence[Any] = ()
    bad_observations: Sequence[Any] = ()

    def __post_init__(self) -> None:
        for name in ("controls", "observations", "bad_controls", "bad_observations"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if len(self.controls) != len(self.observations):
            raise ValueError(f"observations: expected one per control ({len(self.controls)}), "
                             f"got {len(self.observations)}")
        if len(self.controls) < 2:
            raise ValueError(f"controls: expected at least 2 steps, got {len(self.controls)}")
        if all(o is None for o in self.observations):
            raise ValueError("observations: expected at least one that is not None")

    @property
    def n_steps(self) -> int:
        return len(self.controls)

    @property
    def first_observation(self) -> Any:
        return next(o for o in self.observations if o is not None)


def get_tags(estimator: Any) -> dict[str, Any]:
    """The estimator's ``_probrob_tags`` merged over :data:`DEFAULT_TAGS`."""
    return {**DEFAULT_TAGS, **(getattr(estimator, "_probrob_tags", None) or {})}
