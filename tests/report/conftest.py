"""Fast-mode results documents of each lecture, made once per session."""

from __future__ import annotations

import pytest

#: One scenario per lecture; runs=1, fast profile (seconds each).
LECTURES = ("corridor", "localization", "tracking", "arm", "cooperative", "recovery")
_DOCS: dict[str, dict] = {}


@pytest.fixture(scope="session")
def lecture_doc():
    """``lecture_doc(name)``: the fast comparison of ``name`` with runs=1, seed 0 (cached;
    recovery: :func:`short_recovery`)."""
    from probrob.experiments import compare

    def get(name: str) -> dict:
        if name == "recovery" and name not in _DOCS:
            _DOCS[name] = short_recovery()
        if name not in _DOCS:
            _DOCS[name] = compare(name, runs=1 if name != "corridor" else 3, seed=0, fast=True)
        return _DOCS[name]

    return get


#: The recovery fault sets of the report tests: a clean scene, one the camera moves away from
#: and one that is refocused (the page re-runs each shown episode image by image).
RECOVERY_FAULT_SETS = ((), ("reflection",), ("blur",))


def short_recovery() -> dict:
    """The fast recovery comparison on :data:`RECOVERY_FAULT_SETS`, without the calibration
    stage (what the viewers draw; the full fast comparison takes minutes on a loaded machine)."""
    from probrob.experiments import get_scenario
    from probrob.experiments.recovery import RECOVERY_PROFILES, RecoveryOptions, run_recovery_comparison

    return run_recovery_comparison(get_scenario("recovery"), runs=1, seed=0, jobs=1, world=None,
                                   options=RecoveryOptions(), profile=RECOVERY_PROFILES["fast"],
                                   fault_sets=RECOVERY_FAULT_SETS, calibration=False)
