"""probrob.testing: the estimator and policy conformance suites and the exercise pytest plugin.

* :func:`check_estimator` runs (or, with ``generate_only=True``, yields) small named checks
  that every probrob estimator must pass, in the style of scikit-learn's
  ``check_estimator`` and Gymnasium's ``check_env``; :class:`CheckEpisode` holds the sample
  controls and observations the checks feed it.
* :func:`check_policy` does the same for a policy (the choice of an action from a belief),
  on the sample beliefs of a :class:`CheckBeliefs`.
* :func:`parametrize_with_checks` turns them into a ``pytest.mark.parametrize`` decorator.
* :mod:`probrob.testing.plugin` is the pytest plugin the exercises are graded with
  (``--probrob-impl=student|reference``, ``--probrob-student-dir``).

The names are imported lazily, so that loading the pytest plugin (which imports this
package) stays cheap for test runs that never use them.
"""

from __future__ import annotations

import importlib
from typing import Any

_HOMES = {
    "CheckEpisode": "probrob.testing.episode",
    "get_tags": "probrob.testing.episode",
    "check_estimator": "probrob.testing.suite",
    "parametrize_with_checks": "probrob.testing.suite",
    "ALL_CHECKS": "probrob.testing.checks",
    "CheckBeliefs": "probrob.testing.policy_checks",
    "check_policy": "probrob.testing.suite",
    "ALL_POLICY_CHECKS": "probrob.testing.policy_checks",
}
__all__ = list(_HOMES)


def __getattr__(name: str) -> Any:
    if name in _HOMES:
        return getattr(importlib.import_module(_HOMES[name]), name)
    raise AttributeError(f"module 'probrob.testing' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + __all__)
