"""The estimator conformance suite: small named checks every probrob estimator passes.

In the style of scikit-learn's ``sklearn.utils.estimator_checks`` and Gymnasium's
``check_env``; :func:`probrob.testing.check_estimator` runs them. Estimators take different
controls and observations, so the caller passes sample inputs in a
:class:`~probrob.testing.CheckEpisode`. Each check is a function
``check_xxx(estimator, episode)`` that works on fresh copies of ``estimator`` (rebuilt from
``get_params()``) and raises ``AssertionError`` -- only that, even when the estimator
raised something else on good input -- with a message naming the likely bug.

Tags
----
An estimator class may declare ``_probrob_tags`` (read with ``getattr``, defaults below):

``"deterministic": False``
    ``True`` for estimators that draw no random numbers (Kalman filters, grid filters):
    :func:`check_different_seeds_differ` is then not run.
``"xfail_checks": {}``
    ``{"check_name": "reason"}`` for known failures: skipped by :func:`check_estimator`,
    marked ``xfail`` by :func:`parametrize_with_checks`.
``"allow_nonfinite": ()``
    Names of observation fields whose NaN or inf values are data (``("depth",)``: "no
    depth at this pixel"): :func:`check_nonfinite_observations` does not probe them.

Examples
--------
>>> from probrob.testing import CheckEpisode, check_estimator  # doctest: +SKIP
>>> episode = CheckEpisode(controls=[0.5] * 6, observations=[1.0, None, 2.0, 2.4, None, 3.1],
...                        bad_controls=[float("nan")], bad_observations=[float("nan")])
>>> check_estimator(MyFilter(), episode)  # doctest: +SKIP
"""

from __future__ import annotations

import copy
import functools
import inspect
import random
from typing import Any, Callable, Sequence

import numpy as np

from probrob.core.errors import NotResetError
from probrob.core.estimator import Estimate, Estimator
from probrob.testing._compare import (equal_values, estimates_equal, first_difference, rng_state,
                                      same_seed_difference, snapshot)
from probrob.testing.episode import CheckEpisode, get_tags
from probrob.testing.probes import nonfinite_probes

__all__ = ["ALL_CHECKS"]  # and every check_* function

SEED_A, SEED_B = 20260, 4417


# -- helpers ------------------------------------------------------------------------------
def _name(estimator: Any) -> str:
    return type(estimator).__name__


def _fresh(estimator: Estimator) -> Estimator:
    """A new, un-reset estimator built from (a deep copy of) ``estimator.get_params()``."""
    try:
        params = estimator.get_params()
    except AttributeError as err:
        raise AssertionError(f"{_name(estimator)}.get_params() failed ({err}): __init__ must "
                             "store every argument under its own name") from err
    try:
        params = copy.deepcopy(params)
    except Exception:  # noqa: BLE001 - a model that cannot be deep-copied is shared
        pass
    return type(estimator)(**params)


def _run(est: Estimator, episode: CheckEpisode, rng: Any, start: int = 0,
         stop: int | None = None, reset: bool = True) -> list[Estimate]:
    if reset:
        est.reset(episode.prior, rng=rng)
    steps = range(start, episode.n_steps if stop is None else stop)
    return [est.step(episode.controls[t], episode.observations[t]) for t in steps]


def _first_difference(a: Sequence[Estimate], b: Sequence[Estimate]) -> int | None:
    return first_difference(a, b, estimates_equal)


def _reset_and_predict(estimator: Estimator, episode: CheckEpisode) -> Estimator:
    est = _fresh(estimator)
    _run(est, episode, SEED_A, stop=episode.n_steps // 2)
    return est.predict(episode.controls[episode.n_steps // 2])


def _global_random_states() -> tuple[Any, Any]:
    return np.random.get_state(), random.getstate()


def _same_global_states(before: tuple[Any, Any], after: tuple[Any, Any]) -> bool:
    (np_a, py_a), (np_b, py_b) = before, after
    return (np_a[0] == np_b[0] and np.array_equal(np_a[1], np_b[1])
            and tuple(np_a[2:]) == tuple(np_b[2:]) and py_a == py_b)


CheckFunction = Callable[["Estimator", "CheckEpisode"], None]


def _check(fn: CheckFunction) -> CheckFunction:
    """Turn an unexpected exception inside a check into an ``AssertionError`` naming it.

    A check fails with ``AssertionError`` only, so that a test can tell a broken rule from
    a broken check; the estimator's own exception is chained as the cause.
    """

    @functools.wraps(fn)
    def check(estimator: Estimator, episode: CheckEpisode) -> None:
        try:
            fn(estimator, episode)
        except AssertionError:
            raise
        except Exception as err:  # noqa: BLE001
            raise AssertionError(
                f"{fn.__name__}: {_name(estimator)} raised {type(err).__name__} on the sample "
                f"episode's good inputs: {err}") from err

    return check


# -- construction --------------------------------------------------------------------------
def _assert_stored(est: Estimator, name: str, value: Any, how: str) -> None:
    assert hasattr(est, name), (
        f"{_name(est)}.__init__ does not store its argument {name!r} as self.{name}: "
        "store every argument unchanged under its own name (scikit-learn convention)")
    stored = getattr(est, name)
    assert stored is value or (type(stored) is type(value) and equal_values(stored, value)), (
        f"{_name(est)}.__init__ changed its argument {name!r} {how} ({value!r} -> {stored!r}): "
        "store it as given and validate or convert it in reset()")


@_check
def check_init_stores_params(estimator: Estimator, episode: CheckEpisode) -> None:
    """Every ``__init__`` argument is stored unchanged under its own name (get_params trip)."""
    template = _fresh(estimator).get_params()
    signature = inspect.signature(type(estimator).__init__).parameters
    # 1. the defaults, passing only the arguments that have none
    required = {k: v for k, v in template.items()
                if signature[k].default is inspect.Parameter.empty}
    est = type(estimator)(**required)
    for name in template:
        default = signature[name].default
        value = required[name] if default is inspect.Parameter.empty else default
        _assert_stored(est, name, value, "given by default" if name not in required else "")
    # 2. get_params() fed back in
    passed = copy.copy(template)
    est = type(estimator)(**passed)
    for name, value in passed.items():
        _assert_stored(est, name, value, "read back from get_params()")
    round_trip = est.get_params()
    assert round_trip.keys() == passed.keys(), (
        f"{_name(est)}.get_params() keys {sorted(round_trip)} are not the __init__ arguments")


@_check
def check_init_sets_no_state(estimator: Estimator, episode: CheckEpisode) -> None:
    """After construction no ``*_`` attribute and no public non-parameter attribute exists."""
    est = _fresh(estimator)
    params = set(est._param_names())
    attrs = [k for k in vars(est) if not k.startswith("__")]
    trailing = sorted(k for k in attrs if k.endswith("_"))
    assert not trailing, (
        f"{_name(est)}.__init__ sets {trailing}: state ending in '_' is made by reset(), "
        "not by the constructor")
    extra = sorted(k for k in attrs if k not in params and not k.startswith("_"))
    assert not extra, (
        f"{_name(est)}.__init__ sets attributes that are not parameters: {extra}; "
        "__init__ only stores its arguments")


@_check
def check_init_draws_no_random_numbers(estimator: Estimator, episode: CheckEpisode) -> None:
    """Construction draws no random numbers and keeps no generator of its own."""
    before = _global_random_states()
    est = _fresh(estimator)
    assert _same_global_states(before, _global_random_states()), (
        f"{_name(est)}.__init__ changed the global np.random/random state: draw nothing in "
        "__init__, and only from self.rng_ (made by reset) later")
    params = set(est._param_names())
    for key, value in vars(est).items():
        if key in params:
            continue
        assert not isinstance(value, (np.random.Generator, np.random.RandomState,
                                      np.random.BitGenerator)), (
            f"{_name(est)}.__init__ makes a random generator (self.{key}): the generator "
            "comes from reset(prior, rng=...) as self.rng_")


# -- the loop ------------------------------------------------------------------------------
@_check
def check_not_reset_error(estimator: Estimator, episode: CheckEpisode) -> None:
    """``predict`` and ``update`` before ``reset`` raise ``probrob.core.NotResetError``."""
    for method, arg in (("predict", episode.controls[0]), ("update", episode.first_observation)):
        est = _fresh(estimator)
        try:
            getattr(est, method)(arg)
        except NotResetError:
            continue
        except Exception as err:
            raise AssertionError(
                f"{_name(est)}.{method}() before reset() raised {type(err).__name__}: {err}; "
                "expected probrob.core.NotResetError (call self._check_is_reset)") from err
        raise AssertionError(f"{_name(est)}.{method}() before reset() did not raise "
                             "NotResetError (does it reset itself silently?)")


@_check
def check_methods_return_self(estimator: Estimator, episode: CheckEpisode) -> None:
    """``reset``, ``predict`` and ``update`` return ``self`` (so calls chain)."""
    est = _fresh(estimator)
    out = est.reset(episode.prior, rng=SEED_A)
    assert out is est, f"{_name(est)}.reset() returned {out!r}, expected self"
    for t in range(episode.n_steps):
        out = est.predict(episode.controls[t])
        assert out is est, f"{_name(est)}.predict() returned {out!r}, expected self"
        out = est.update(episode.observations[t])
        what = "None" if episode.observations[t] is None else "observation"
        assert out is est, f"{_name(est)}.update({what}) returned {out!r}, expected self"


@_check
def check_step_returns_estimate(estimator: Estimator, episode: CheckEpisode) -> None:
    """``step`` returns an ``Estimate`` whose state has shape ``(state_dim,)``."""
    est = _fresh(estimator)
    dim = est.state_dim
    for t, e in enumerate(_run(est, episode, SEED_A)):
        assert isinstance(e, Estimate), (
            f"{_name(est)}.estimate() returned {type(e).__name__} at step {t}, expected "
            "probrob.core.Estimate")
        assert e.state.shape == (dim,), (
            f"{_name(est)}.estimate().state has shape {e.state.shape} at step {t}, expected "
            f"({dim},) from the class attribute state_dim")
        assert np.all(np.isfinite(e.state)), f"{_name(est)} estimated {e.state} at step {t}"
        if e.cov is not None:
            assert e.cov.shape == (dim, dim), (
                f"{_name(est)}.estimate().cov has shape {e.cov.shape}, expected ({dim}, {dim})")


@_check
def check_estimate_no_side_effects(estimator: Estimator, episode: CheckEpisode) -> None:
    """``estimate()`` changes nothing: belief_ and rng_ as they were, two calls equal.

    The run before it calls only predict and update, so that the snapshot is taken before
    the first ``estimate()``: a change that estimate() makes once and then repeats without
    effect (normalising the belief in place, say) would be in the snapshot otherwise.
    """
    est = _fresh(estimator)
    est.reset(episode.prior, rng=SEED_A)
    for t in range(episode.n_steps // 2 + 1):
        est.predict(episode.controls[t]).update(episode.observations[t])
    belief, belief_copy = est.belief_, snapshot(est.belief_)
    state = snapshot(rng_state(est.rng_))
    first = est.estimate()
    second = est.estimate()
    assert equal_values(rng_state(est.rng_), state), (
        f"{_name(est)}.estimate() drew from self.rng_: estimates take no random draws")
    assert est.belief_ is belief and equal_values(est.belief_, belief_copy), (
        f"{_name(est)}.estimate() changed belief_: it must have no side effects")
    assert estimates_equal(first, second), (
        f"{_name(est)}.estimate() gave two different answers in a row")


@_check
def check_update_none(estimator: Estimator, episode: CheckEpisode) -> None:
    """``update(None)`` (no measurement) leaves belief_ as it is."""
    est = _reset_and_predict(estimator, episode)
    belief, belief_copy = est.belief_, snapshot(est.belief_)
    est.update(None)
    assert est.belief_ is belief or equal_values(est.belief_, belief_copy), (
        f"{_name(est)}.update(None) changed belief_: None means no measurement")


@_check
def check_belief_normalized(estimator: Estimator, episode: CheckEpisode) -> None:
    """belief_ stays normalised (``is_normalized()``) with a finite mean through the episode."""
    est = _fresh(estimator)
    est.reset(episode.prior, rng=SEED_A)

    def ok(where: str) -> None:
        b = est.belief_
        assert b.is_normalized(), f"{_name(est)}: belief_ not normalised {where}"
        assert np.all(np.isfinite(b.mean())), f"{_name(est)}: belief_ mean not finite {where}"
        assert np.all(np.isfinite(b.cov())), f"{_name(est)}: belief_ cov not finite {where}"

    ok("after reset")
    for t in range(episode.n_steps):
        est.predict(episode.controls[t])
        ok(f"after predict at step {t}")
        est.update(episode.observations[t])
        ok(f"after update at step {t}")


@_check
def check_belief_not_mutated(estimator: Estimator, episode: CheckEpisode) -> None:
    """Beliefs are values: predict/update replace belief_, never change the old one in place."""
    est = _fresh(estimator)
    est.reset(episode.prior, rng=SEED_A)
    kept = []
    for t in range(episode.n_steps):
        kept.append((est.belief_, snapshot(est.belief_), est.estimate()))
        est.step(episode.controls[t], episode.observations[t])
    for t, (belief, belief_copy, _) in enumerate(kept):
        assert equal_values(belief, belief_copy), (
            f"{_name(est)} changed the belief of step {t} in place later: build a new belief "
            "in _predict/_update (Estimates keep a reference to it)")


# -- randomness ----------------------------------------------------------------------------
@_check
def check_same_seed_same_run(estimator: Estimator, episode: CheckEpisode) -> None:
    """Same seed (int, SeedSequence or Generator), bit-identical estimates."""
    bad = same_seed_difference(lambda rng: _run(_fresh(estimator), episode, rng), SEED_A, estimates_equal)
    assert bad is None, (
        f"{_name(estimator)}: two runs with the same seed ({bad[0]}) differ at step {bad[1]}: draw "
        "only from self.rng_ (not np.random, an unseeded default_rng or a class attribute)")


@_check
def check_reset_starts_over(estimator: Estimator, episode: CheckEpisode) -> None:
    """A second ``reset`` with the same seed repeats the first episode exactly."""
    est = _fresh(estimator)
    first = _run(est, episode, SEED_A)
    second = _run(est, episode, SEED_A)
    t = _first_difference(first, second)
    assert t is None, (
        f"{_name(est)}: the run after a second reset(rng=same seed) differs at step {t}: "
        "reset must rebuild all state (belief_, rng_, counters, caches)")


@_check
def check_different_seeds_differ(estimator: Estimator, episode: CheckEpisode) -> None:
    """A stochastic estimator's run depends on the seed (deterministic ones declare a tag)."""
    a = _run(_fresh(estimator), episode, SEED_A)
    b = _run(_fresh(estimator), episode, SEED_B)
    assert _first_difference(a, b) is not None, (
        f"{_name(estimator)}: runs with seeds {SEED_A} and {SEED_B} are identical: it ignores "
        "the rng given to reset (a fixed seed?); if it draws no random numbers at all, "
        "declare _probrob_tags = {'deterministic': True}")


@_check
def check_no_global_random_state(estimator: Estimator, episode: CheckEpisode) -> None:
    """A whole run leaves ``np.random``'s and ``random``'s global state untouched."""
    before = _global_random_states()
    est = _fresh(estimator)
    _run(est, episode, SEED_A)
    est.estimate()
    assert _same_global_states(before, _global_random_states()), (
        f"{_name(est)} used the global np.random or random state: draw from self.rng_")


@_check
def check_deepcopy_mid_run(estimator: Estimator, episode: CheckEpisode) -> None:
    """A ``copy.deepcopy`` taken mid-run continues exactly like the original, independently."""
    est = _fresh(estimator)
    half = episode.n_steps // 2
    _run(est, episode, SEED_A, stop=half)
    twin = copy.deepcopy(est)
    original = _run(est, episode, None, start=half, reset=False)
    copied = _run(twin, episode, None, start=half, reset=False)
    t = _first_difference(original, copied)
    assert t is None, (
        f"{_name(est)}: a deepcopy taken at step {half} diverges at step {half + t}: the copy "
        "shares state with the original (a generator or cache outside self?)")


@_check
def check_inputs_not_mutated(estimator: Estimator, episode: CheckEpisode) -> None:
    """A run leaves the prior, controls and observations it was given unchanged."""
    inputs = (episode.prior, episode.controls, episode.observations)
    before = snapshot(inputs)
    _run(_fresh(estimator), episode, SEED_A)
    for what, old, new in zip(("prior", "controls", "observations"), before, inputs):
        assert equal_values(old, new), f"{_name(estimator)} modified the {what} it was given"


# -- bad input -----------------------------------------------------------------------------
def _check_rejects(estimator: Estimator, episode: CheckEpisode, method: str,
                   bad_inputs: Sequence[Any]) -> None:
    for bad in bad_inputs:
        est = _reset_and_predict(estimator, episode)
        belief, belief_copy = est.belief_, snapshot(est.belief_)
        try:
            getattr(est, method)(bad)
        except ValueError:
            pass
        except Exception as err:
            raise AssertionError(
                f"{_name(est)}.{method}({bad!r}) raised {type(err).__name__}: {err}; bad input "
                "must raise ValueError naming the argument") from err
        else:
            raise AssertionError(f"{_name(est)}.{method}({bad!r}) accepted bad input: validate "
                                 "it and raise ValueError")
        assert est.belief_ is belief and equal_values(est.belief_, belief_copy), (
            f"{_name(est)}.{method}({bad!r}) raised ValueError after changing belief_: validate "
            "before changing anything")
        est.step(episode.controls[-1], episode.observations[-1])  # still usable


@_check
def check_bad_controls(estimator: Estimator, episode: CheckEpisode) -> None:
    """Each bad control makes ``predict`` raise ``ValueError`` and leaves belief_ unchanged."""
    _check_rejects(estimator, episode, "predict", episode.bad_controls)


@_check
def check_bad_observations(estimator: Estimator, episode: CheckEpisode) -> None:
    """Each bad observation makes ``update`` raise ``ValueError`` and leaves belief_ unchanged."""
    _check_rejects(estimator, episode, "update", episode.bad_observations)


@_check
def check_nonfinite_observations(estimator: Estimator, episode: CheckEpisode) -> None:
    """``update`` refuses a NaN or an inf in any numeric field of the sample observations
    (:func:`~probrob.testing.probes.nonfinite_probes`) and leaves belief_ unchanged."""
    probes = nonfinite_probes(episode.observations, get_tags(estimator)["allow_nonfinite"])
    est = _reset_and_predict(estimator, episode)
    belief, belief_copy = est.belief_, snapshot(est.belief_)
    for probe in probes:
        try:
            est.update(probe.observation)
        except ValueError:
            pass
        except Exception as err:
            raise AssertionError(
                f"{_name(est)}.update() raised {type(err).__name__} for a {probe.value} in "
                f"{probe.where}: {err}; bad input must raise ValueError naming it") from err
        else:
            raise AssertionError(
                f"{_name(est)}.update() accepted a {probe.value} in {probe.where} (one value "
                "of a sample observation changed): refuse non-finite input with ValueError, "
                "or name the field in _probrob_tags['allow_nonfinite'] if NaN/inf are data")
        assert est.belief_ is belief and equal_values(est.belief_, belief_copy), (
            f"{_name(est)}.update() raised ValueError for a {probe.value} in {probe.where} "
            "after changing belief_: validate before changing anything")


@_check
def check_log_prob(estimator: Estimator, episode: CheckEpisode) -> None:
    """``Estimate.log_prob(estimate.state)`` is a finite float or NaN, never an exception."""
    est = _fresh(estimator)
    for t, e in enumerate(_run(est, episode, SEED_A)):
        try:
            value = e.log_prob(e.state)
        except Exception as err:
            raise AssertionError(f"{_name(est)}: Estimate.log_prob(state) raised "
                                 f"{type(err).__name__} at step {t}: {err}") from err
        assert isinstance(value, (float, np.floating)), (
            f"{_name(est)}: log_prob returned {type(value).__name__}, expected float")
        assert np.isfinite(value) or np.isnan(value), (
            f"{_name(est)}: log_prob of its own estimate is {value} at step {t} "
            "(the estimate lies where the belief has no mass?)")


ALL_CHECKS: tuple[CheckFunction, ...] = (
    check_init_stores_params, check_init_sets_no_state, check_init_draws_no_random_numbers,
    check_not_reset_error, check_methods_return_self, check_step_returns_estimate,
    check_estimate_no_side_effects, check_update_none, check_belief_normalized,
    check_belief_not_mutated, check_same_seed_same_run, check_reset_starts_over,
    check_different_seeds_differ, check_no_global_random_state, check_deepcopy_mid_run,
    check_inputs_not_mutated, check_bad_controls, check_bad_observations,
    check_nonfinite_observations, check_log_prob,
)
