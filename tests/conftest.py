"""Fixtures shared by more than one test folder (each folder's conftest seeds its own ``rng``)."""

from __future__ import annotations

import pytest

from probrob.geometry.dh import IRB120


@pytest.fixture
def random_q(rng):
    """Eight joint vectors drawn uniformly within the IRB 120's limits, shape (8, 6)."""
    return rng.uniform(IRB120.lower, IRB120.upper, size=(8, 6))
