"""The policy conformance suite: small named checks every probrob policy passes.

The counterpart of :mod:`probrob.testing.checks` for :class:`~probrob.core.policy.Policy`;
:func:`~probrob.testing.suite.check_policy` runs them. Policies act on different beliefs, so the caller passes
sample beliefs in a :class:`CheckBeliefs`. Each check ``check_xxx(policy, case)`` works on
fresh copies of ``policy`` (rebuilt from ``get_params()``) and fails with
``AssertionError`` only, with a message naming the likely bug. A policy may declare
``_probrob_tags = {"xfail_checks": {"check_name": "reason"}}`` for known failures.

Examples
--------
>>> from probrob.testing import CheckBeliefs, check_policy  # doctest: +SKIP
>>> check_policy(MyPolicy(), CheckBeliefs(beliefs=[b0, b1], bad_beliefs=["belief"]))  # doctest: +SKIP
"""

from __future__ import annotations

import copy
import functools
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from probrob.core.errors import NotResetError
from probrob.core.policy import Policy
from probrob.testing._compare import equal_values, first_difference, rng_state, same_seed_difference, snapshot
from probrob.testing import checks as estimator_checks
from probrob.testing.checks import SEED_A, _fresh, _global_random_states, _name, _same_global_states

__all__ = ["CheckBeliefs", "ALL_POLICY_CHECKS"]


@dataclass(frozen=True)
class CheckBeliefs:
    """Sample beliefs the checks feed a policy.

    Parameters
    ----------
    beliefs : sequence
        Beliefs ``propose`` must act on, proposed in this order after one ``reset``
        (at least one).
    bad_beliefs : sequence, optional
        Beliefs ``propose`` must reject with ``ValueError`` (wrong type, no observation
        yet, ...); their check runs only when some are given.
    """

    beliefs: Sequence[Any]
    bad_beliefs: Sequence[Any] = ()

    def __post_init__(self) -> None:
        for name in ("beliefs", "bad_beliefs"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if not self.beliefs:
            raise ValueError("beliefs: expected at least one belief")


CheckFunction = Callable[[Policy, CheckBeliefs], None]


def _check(fn: CheckFunction) -> CheckFunction:
    """An unexpected exception inside a check becomes an ``AssertionError`` naming it."""

    @functools.wraps(fn)
    def check(policy: Policy, case: CheckBeliefs) -> None:
        try:
            fn(policy, case)
        except AssertionError:
            raise
        except Exception as err:  # noqa: BLE001
            raise AssertionError(f"{fn.__name__}: {_name(policy)} raised {type(err).__name__} on "
                                 f"the sample beliefs: {err}") from err

    return check


def _proposals(policy: Policy, case: CheckBeliefs, rng: Any, reset: bool = True,
               start: int = 0) -> list[Any]:
    if reset:
        policy.reset(rng=rng)
    return [policy.propose(b) for b in case.beliefs[start:]]


def _construction_check(fn: Callable) -> CheckFunction:
    """An estimator check of ``__init__`` alone (it reads no episode), for policies."""

    @functools.wraps(fn)
    def check(policy: Policy, case: CheckBeliefs) -> None:
        fn(policy, None)

    return check


check_init_stores_params = _construction_check(estimator_checks.check_init_stores_params)
check_init_sets_no_state = _construction_check(estimator_checks.check_init_sets_no_state)
check_init_draws_no_random_numbers = _construction_check(estimator_checks.check_init_draws_no_random_numbers)


@_check
def check_propose_before_reset(policy: Policy, case: CheckBeliefs) -> None:
    """``propose`` before ``reset`` raises ``probrob.core.NotResetError``."""
    p = _fresh(policy)
    try:
        p.propose(case.beliefs[0])
    except NotResetError:
        return
    except Exception as err:
        raise AssertionError(f"{_name(p)}.propose() before reset() raised {type(err).__name__}: "
                             f"{err}; expected NotResetError (do not override propose)") from err
    raise AssertionError(f"{_name(p)}.propose() before reset() did not raise NotResetError")


@_check
def check_reset_returns_self(policy: Policy, case: CheckBeliefs) -> None:
    """``reset`` returns ``self`` (so ``policy.reset(rng=0).propose(b)`` chains)."""
    p = _fresh(policy)
    out = p.reset(rng=SEED_A)
    assert out is p, f"{_name(p)}.reset() returned {out!r}, expected self"


@_check
def check_action_type(policy: Policy, case: CheckBeliefs) -> None:
    """Every proposal is an instance of the class's declared ``action_type``."""
    p = _fresh(policy)
    kind = type(p).action_type
    for t, action in enumerate(_proposals(p, case, SEED_A)):
        assert isinstance(action, kind), (
            f"{_name(p)}.propose(beliefs[{t}]) returned {type(action).__name__}, but the class "
            f"declares action_type = {kind!r}")


@_check
def check_same_seed_same_actions(policy: Policy, case: CheckBeliefs) -> None:
    """Same seed (int, SeedSequence or Generator), the same actions, bit for bit."""
    bad = same_seed_difference(lambda rng: _proposals(_fresh(policy), case, rng), SEED_A)
    assert bad is None, (
        f"{_name(policy)}: two runs with the same seed ({bad[0]}) propose different actions for "
        f"beliefs[{bad[1]}]: draw only from self.rng_ (not np.random or an unseeded generator)")


@_check
def check_reset_starts_over(policy: Policy, case: CheckBeliefs) -> None:
    """A second ``reset`` with the same seed proposes the first run's actions again."""
    p = _fresh(policy)
    first = _proposals(p, case, SEED_A)
    second = _proposals(p, case, SEED_A)
    t = first_difference(first, second)
    assert t is None, (f"{_name(p)}: after a second reset(rng=same seed) the proposal for "
                       f"beliefs[{t}] differs: reset must rebuild all state")


@_check
def check_belief_not_mutated(policy: Policy, case: CheckBeliefs) -> None:
    """``propose`` leaves the beliefs it is given exactly as they were."""
    before = snapshot(case.beliefs)
    _proposals(_fresh(policy), case, SEED_A)
    for t, (old, new) in enumerate(zip(before, case.beliefs)):
        assert equal_values(old, new), (f"{_name(policy)}.propose() changed beliefs[{t}]: a policy "
                                        "reads the belief, it never edits it")


@_check
def check_bad_beliefs(policy: Policy, case: CheckBeliefs) -> None:
    """Each bad belief raises ``ValueError`` before any draw; the policy stays usable."""
    for bad in case.bad_beliefs:
        p = _fresh(policy).reset(rng=SEED_A)
        state = snapshot(rng_state(p.rng_))
        try:
            p.propose(bad)
        except ValueError:
            pass
        except Exception as err:
            raise AssertionError(f"{_name(p)}.propose({bad!r:.80}) raised {type(err).__name__}: "
                                 f"{err}; a bad belief must raise ValueError naming it") from err
        else:
            raise AssertionError(f"{_name(p)}.propose({bad!r:.80}) accepted a bad belief: "
                                 "validate it and raise ValueError")
        assert equal_values(rng_state(p.rng_), state), (
            f"{_name(p)}.propose({bad!r:.80}) drew from self.rng_ before rejecting the belief: "
            "validate first")
        p.propose(case.beliefs[0])                                   # still usable


@_check
def check_no_global_random_state(policy: Policy, case: CheckBeliefs) -> None:
    """Proposing leaves ``np.random``'s and ``random``'s global state untouched."""
    before = _global_random_states()
    _proposals(_fresh(policy), case, SEED_A)
    assert _same_global_states(before, _global_random_states()), (
        f"{_name(policy)} used the global np.random or random state: draw from self.rng_")


@_check
def check_deepcopy_mid_run(policy: Policy, case: CheckBeliefs) -> None:
    """A ``copy.deepcopy`` taken after the first proposal proposes like the original."""
    p = _fresh(policy)
    _proposals(p, CheckBeliefs(case.beliefs[:1]), SEED_A)
    twin = copy.deepcopy(p)
    t = first_difference(_proposals(p, case, None, reset=False, start=1),
                          _proposals(twin, case, None, reset=False, start=1))
    assert t is None, (f"{_name(p)}: a deepcopy diverges at beliefs[{1 + (t or 0)}]: the copy shares "
                       "state with the original (a generator or cache outside self?)")


ALL_POLICY_CHECKS: tuple[CheckFunction, ...] = (
    check_init_stores_params, check_init_sets_no_state, check_init_draws_no_random_numbers,
    check_propose_before_reset, check_reset_returns_self, check_action_type,
    check_same_seed_same_actions, check_reset_starts_over, check_belief_not_mutated,
    check_bad_beliefs, check_no_global_random_state, check_deepcopy_mid_run,
)
