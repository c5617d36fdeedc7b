"""Tests of probrob.testing.check_policy: correct toy policies pass, each broken rule is caught.

Two correct policies on a 1-D Gaussian belief over a position x: a deterministic one that
steps towards the target (``-gain * mean``) and a stochastic one that samples a position
from the belief and steps towards that (Thompson sampling). Each broken variant below
derives from one of them and breaks one rule of the Policy contract; the matching check
must reject it.
"""

from __future__ import annotations

import copy
import functools

import numpy as np
import pytest

from probrob.core import GaussianBelief, NotResetError, Policy
from probrob.testing import ALL_POLICY_CHECKS, CheckBeliefs, check_policy
from probrob.testing import policy_checks as checks_module
from probrob.testing._compare import equal_values


def _gaussian(belief):
    if not isinstance(belief, GaussianBelief) or belief.dim != 1:
        raise ValueError(f"belief: expected a 1-D GaussianBelief, got {belief!r:.60}")
    return belief


class StepTowardsTarget(Policy):
    """u = -gain * E[x], clipped to +-max_step."""

    action_type = float

    def __init__(self, gain=0.5, max_step=1.0):
        self.gain = gain
        self.max_step = max_step

    def _propose(self, belief):
        b = _gaussian(belief)
        return float(np.clip(-self.gain * b.mean_[0], -self.max_step, self.max_step))


class ThompsonStep(Policy):
    """u = -gain * x_s, x_s ~ N(mean, cov): one draw per proposal."""

    action_type = float

    def __init__(self, gain=0.5):
        self.gain = gain

    def _draw(self, b):
        return self.rng_.normal(b.mean_[0], np.sqrt(b.cov_[0, 0]))

    def _propose(self, belief):
        b = _gaussian(belief)
        return float(-self.gain * self._draw(b))


BELIEFS = CheckBeliefs(
    beliefs=[GaussianBelief(np.array([m]), np.array([[v]])) for m, v in
             ((2.0, 1.0), (1.2, 0.5), (0.4, 0.2), (-0.1, 0.05))],
    bad_beliefs=[np.array([2.0]), "x", GaussianBelief(np.zeros(2), np.eye(2)), None])


@pytest.mark.parametrize("policy", [StepTowardsTarget(), ThompsonStep()], ids=type)
def test_correct_toys_pass(policy):
    assert check_policy(policy, BELIEFS) is None


# -- broken variants, one rule each -------------------------------------------------------------
class InitScalesArg(StepTowardsTarget):
    def __init__(self, gain=0.5, max_step=1.0):
        super().__init__(2 * gain, max_step)


class InitSetsState(StepTowardsTarget):
    def __init__(self, gain=0.5, max_step=1.0):
        super().__init__(gain, max_step)
        self.history_ = []


class InitMakesGenerator(ThompsonStep):
    def __init__(self, gain=0.5):
        super().__init__(gain)
        self._own = np.random.default_rng(0)


class SkipsResetCheck(StepTowardsTarget):
    def propose(self, belief):
        return self._propose(belief)


class ResetReturnsNone(StepTowardsTarget):
    def reset(self, *, rng=None):
        super().reset(rng=rng)


class ReturnsArray(StepTowardsTarget):
    def _propose(self, belief):
        return np.array([super()._propose(belief)])


class UnseededGenerator(ThompsonStep):
    def _draw(self, b):
        return np.random.default_rng().normal(b.mean_[0], np.sqrt(b.cov_[0, 0]))


class GlobalRandomJitter(StepTowardsTarget):
    def _propose(self, belief):
        return super()._propose(belief) + 0.0 * np.random.random()


class CountsWithoutReset(StepTowardsTarget):
    """Halves its step on every call, and reset does not restore the count."""

    def _propose(self, belief):
        self._calls = getattr(self, "_calls", 0) + 1
        return super()._propose(belief) / self._calls


class InflatesBelief(StepTowardsTarget):
    def _propose(self, belief):
        object.__setattr__(belief, "cov_", belief.cov_ * 2)
        return super()._propose(belief)


class AcceptsAnything(StepTowardsTarget):
    def _propose(self, belief):
        return float(-self.gain * np.ravel(getattr(belief, "mean_", [0.0]))[0])


class DrawsBeforeValidating(ThompsonStep):
    def _propose(self, belief):
        self.rng_.random()
        return super()._propose(belief)


class TypeErrorOnBadBelief(StepTowardsTarget):
    def _propose(self, belief):
        if not isinstance(belief, GaussianBelief):
            raise TypeError("not a belief")
        return super()._propose(belief)


class SharesClassGenerator(ThompsonStep):
    _shared = None

    def _reset(self, rng):
        type(self)._shared = rng

    def _draw(self, b):
        return type(self)._shared.normal(b.mean_[0], np.sqrt(b.cov_[0, 0]))


BROKEN = [
    (InitScalesArg, "check_init_stores_params"),
    (InitSetsState, "check_init_sets_no_state"),
    (InitMakesGenerator, "check_init_draws_no_random_numbers"),
    (SkipsResetCheck, "check_propose_before_reset"),
    (ResetReturnsNone, "check_reset_returns_self"),
    (ReturnsArray, "check_action_type"),
    (UnseededGenerator, "check_same_seed_same_actions"),
    (GlobalRandomJitter, "check_no_global_random_state"),
    (CountsWithoutReset, "check_reset_starts_over"),
    (InflatesBelief, "check_belief_not_mutated"),
    (AcceptsAnything, "check_bad_beliefs"),
    (DrawsBeforeValidating, "check_bad_beliefs"),
    (TypeErrorOnBadBelief, "check_bad_beliefs"),
    (SharesClassGenerator, "check_deepcopy_mid_run"),
]


def _fresh_beliefs():
    """A deep copy: a broken variant may change the beliefs it is given."""
    return copy.deepcopy(BELIEFS)


@pytest.mark.parametrize("broken_class, check_name", BROKEN, ids=[f"{c.__name__}-{n}" for c, n in BROKEN])
def test_broken_variant_is_rejected(broken_class, check_name):
    check = getattr(checks_module, check_name)
    with pytest.raises(AssertionError) as info:
        check(broken_class(), _fresh_beliefs())
    message = str(info.value)
    assert type(info.value) is AssertionError
    assert "good inputs" not in message and "sample beliefs" not in message, \
        f"rejected for a crash, not for its rule: {message}"
    assert broken_class.__name__ in message, message


@pytest.mark.parametrize("check_name", sorted({n for _, n in BROKEN}))
def test_matching_check_passes_on_the_correct_toys(check_name):
    """So a rejection above is the broken rule's doing, not a check that always fails."""
    check = getattr(checks_module, check_name)
    check(StepTowardsTarget(), _fresh_beliefs())
    check(ThompsonStep(), _fresh_beliefs())


def test_every_check_has_a_broken_variant():
    assert {n for _, n in BROKEN} == {c.__name__ for c in ALL_POLICY_CHECKS}


def test_check_policy_lists_every_failure_and_skips_xfail():
    with pytest.raises(AssertionError) as info:
        check_policy(UnseededGenerator(), _fresh_beliefs())
    message = str(info.value)
    assert message.startswith("UnseededGenerator failed") and "check_same_seed_same_actions" in message
    assert "check_bad_beliefs" not in message

    class KnownFailure(UnseededGenerator):
        _probrob_tags = {"xfail_checks": {"check_same_seed_same_actions": "a demo",
                                          "check_reset_starts_over": "a demo",
                                          "check_deepcopy_mid_run": "a demo"}}

    assert check_policy(KnownFailure(), _fresh_beliefs()) is None


def test_generate_only_yields_named_partials_and_bad_belief_check_needs_bad_beliefs():
    pairs = list(check_policy(ThompsonStep(), BELIEFS, generate_only=True))
    assert [c.func.__name__ for _, c in pairs] == [c.__name__ for c in ALL_POLICY_CHECKS]
    policy, check = pairs[0]
    assert isinstance(check, functools.partial) and isinstance(policy, ThompsonStep)
    check(policy)
    names = [c.func.__name__ for _, c in
             check_policy(ThompsonStep(), CheckBeliefs(BELIEFS.beliefs), generate_only=True)]
    assert "check_bad_beliefs" not in names
    with pytest.raises(ValueError, match="beliefs"):
        CheckBeliefs([])
    with pytest.raises(ValueError, match="case"):
        check_policy(ThompsonStep(), BELIEFS.beliefs)


def test_the_base_class():
    p = ThompsonStep(gain=0.25)
    assert p.get_params() == {"gain": 0.25} and repr(p) == "ThompsonStep(gain=0.25)"
    q = p.clone()
    assert type(q) is ThompsonStep and q.get_params() == p.get_params() and q is not p
    with pytest.raises(NotResetError, match="before reset"):
        p.propose(BELIEFS.beliefs[0])
    a = p.reset(rng=3).propose(BELIEFS.beliefs[0])
    b = p.reset(rng=np.random.default_rng(3)).propose(BELIEFS.beliefs[0])
    assert a == b
    assert not hasattr(q, "rng_")
    before = copy.deepcopy(vars(p))
    check_policy(p, BELIEFS)                        # the template is left alone
    assert equal_values(vars(p), before)
