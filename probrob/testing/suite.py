"""Running the conformance checks: :func:`check_estimator`, :func:`check_policy` and
:func:`parametrize_with_checks`."""

from __future__ import annotations

import functools
from typing import Callable, Iterator, Sequence

from probrob.core.estimator import Estimator
from probrob.core.policy import Policy
from probrob.testing.checks import (ALL_CHECKS, check_bad_controls, check_bad_observations,
                                    check_different_seeds_differ, check_nonfinite_observations)
from probrob.testing.episode import CheckEpisode, get_tags
from probrob.testing.probes import nonfinite_probes
from probrob.testing.policy_checks import ALL_POLICY_CHECKS, CheckBeliefs, check_bad_beliefs

__all__ = ["check_estimator", "check_policy", "parametrize_with_checks"]


def _name(estimator: object) -> str:
    return type(estimator).__name__


def _applicable(estimator: Estimator, episode: CheckEpisode) -> Iterator[Callable]:
    tags = get_tags(estimator)
    for check in ALL_CHECKS:
        if check is check_different_seeds_differ and tags["deterministic"]:
            continue
        if check is check_bad_controls and not episode.bad_controls:
            continue
        if check is check_bad_observations and not episode.bad_observations:
            continue
        if check is check_nonfinite_observations and not nonfinite_probes(
                episode.observations, tags["allow_nonfinite"]):
            continue
        yield check


def check_estimator(estimator: Estimator, episode: CheckEpisode, *,
                    generate_only: bool = False):
    """Run every applicable check on ``estimator`` with the sample inputs of ``episode``.

    Parameters
    ----------
    estimator : Estimator
        Used as a template: every check rebuilds fresh copies from ``get_params()``.
    episode : CheckEpisode
    generate_only : bool, default False
        If True, return a generator of ``(estimator, check)`` pairs, ``check`` being a
        callable ``check(estimator)`` (a ``functools.partial`` of the named check function,
        so ``check.func.__name__`` is its name), and run nothing.

    Raises
    ------
    AssertionError
        Listing every failed check with its message (the first failure is chained). Checks
        named in the estimator's ``_probrob_tags["xfail_checks"]`` are skipped.
    """
    if not isinstance(episode, CheckEpisode):
        raise ValueError(f"episode: expected a CheckEpisode, got {type(episode).__name__}")
    if generate_only:
        return ((estimator, functools.partial(check, episode=episode))
                for check in _applicable(estimator, episode))
    _run_checks(estimator, _applicable(estimator, episode), episode)
    return None


def _run_checks(target: object, checks: Iterator[Callable], sample: object) -> None:
    """Run ``check(target, sample)`` for each check not in the target's ``xfail_checks``;
    one ``AssertionError`` listing every failure (the first chained)."""
    xfail = get_tags(target)["xfail_checks"]
    failures: list[tuple[str, BaseException]] = []
    for check in checks:
        if check.__name__ in xfail:
            continue
        try:
            check(target, sample)
        except AssertionError as err:  # every check fails with AssertionError only
            failures.append((check.__name__, err))
    if failures:
        # under pytest the asserts are rewritten and append "\nassert ..." introspection
        lines = "\n".join(f"- {name}: {str(err).split(chr(10) + 'assert ')[0]}"
                          for name, err in failures)
        raise AssertionError(f"{_name(target)} failed {len(failures)} check(s):\n{lines}") \
            from failures[0][1]


def check_policy(policy: Policy, case: CheckBeliefs, *, generate_only: bool = False):
    """:func:`check_estimator` for a policy: every applicable check of
    :mod:`probrob.testing.policy_checks` on ``policy`` (a template the checks copy from
    ``get_params()``) with the sample beliefs of ``case``, a
    :class:`~probrob.testing.policy_checks.CheckBeliefs`; ``generate_only`` and the
    ``xfail_checks`` tag work as they do there.
    """
    if not isinstance(case, CheckBeliefs):
        raise ValueError(f"case: expected a CheckBeliefs, got {type(case).__name__}")
    checks = [c for c in ALL_POLICY_CHECKS if c is not check_bad_beliefs or case.bad_beliefs]
    if generate_only:
        return ((policy, functools.partial(check, case=case)) for check in checks)
    _run_checks(policy, iter(checks), case)
    return None


def parametrize_with_checks(estimators_and_episodes: Sequence[tuple[Estimator, CheckEpisode]]):
    """A ``pytest.mark.parametrize("estimator, check", ...)`` over every applicable check.

    Test ids read ``GridBayesFilter-check_update_none``; checks in ``xfail_checks`` are
    marked ``xfail``.

    Examples
    --------
    >>> @parametrize_with_checks([(GridBayesFilter(...), episode)])  # doctest: +SKIP
    ... def test_conformance(estimator, check):
    ...     check(estimator)
    """
    import pytest

    params = []
    for estimator, episode in estimators_and_episodes:
        xfail = get_tags(estimator)["xfail_checks"]
        for est, check in check_estimator(estimator, episode, generate_only=True):
            name = check.func.__name__
            marks = [pytest.mark.xfail(reason=xfail[name], strict=False)] if name in xfail else []
            params.append(pytest.param(est, check, id=f"{_name(est)}-{name}", marks=marks))
    return pytest.mark.parametrize("estimator, check", params)
