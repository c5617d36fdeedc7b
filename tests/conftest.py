"""Fixtures shared by more than one test folder (each folder's conftest seeds its own ``rng``)."""

from __future__ import annotations

import pytest

from probrob.geometry.dh import IRB120

#: The example plug-in packages are installed and graded by ``tests/plugins``, never collected
#: here: their exercises' test files belong to the packages (and share basenames).
collect_ignore = ["plugin_package", "plugin_package_malformed"]


@pytest.fixture
def random_q(rng):
    """Eight joint vectors drawn uniformly within the IRB 120's limits, shape (8, 6)."""
    return rng.uniform(IRB120.lower, IRB120.upper, size=(8, 6))
