"""Fast-mode results documents of each lecture, made once per session."""

from __future__ import annotations

import pytest

#: One scenario per lecture; runs=1, fast profile (seconds each, recovery about a minute).
LECTURES = ("corridor", "localization", "tracking", "arm", "cooperative", "recovery")
_DOCS: dict[str, dict] = {}


@pytest.fixture(scope="session")
def lecture_doc():
    """``lecture_doc(name)``: the fast comparison of ``name`` with runs=1, seed 0 (cached)."""
    from probrob.experiments import compare

    def get(name: str) -> dict:
        if name not in _DOCS:
            _DOCS[name] = compare(name, runs=1 if name != "corridor" else 3, seed=0, fast=True)
        return _DOCS[name]

    return get
