"""Fixtures shared by more than one test folder (each folder's conftest seeds its own ``rng``)."""

from __future__ import annotations

import importlib.util

import pytest

from probrob.core.errors import MissingExtraError
from probrob.geometry.dh import IRB120

#: The example plug-in packages are installed and graded by ``tests/plugins``, never collected
#: here: their exercises' test files belong to the packages (and share basenames).
collect_ignore = ["plugin_package", "plugin_package_malformed"]

#: Without the ``sim`` extra (PyBullet), the world kernel's own tests are not collected, and a
#: test that reaches a rendering scenario is skipped with the reason the user would read.
HAVE_PYBULLET = importlib.util.find_spec("pybullet") is not None
if not HAVE_PYBULLET:
    collect_ignore.append("sim")


def pytest_collection_modifyitems(config, items):
    if not HAVE_PYBULLET:
        skip = pytest.mark.skip(reason="renders a PyBullet world: needs probrob[sim] (not installed)")
        for item in items:
            if item.get_closest_marker("sim") is not None:
                item.add_marker(skip)


def _skip_without_extra():
    """Turn a :class:`MissingExtraError` of a test (or of its fixtures) into a skip."""
    try:
        return (yield)
    except MissingExtraError as exc:
        if HAVE_PYBULLET:
            raise
        pytest.skip(f"needs probrob[{exc.extra}] (not installed)")


pytest_runtest_setup = pytest.hookimpl(wrapper=True)(lambda item: (yield from _skip_without_extra()))
pytest_runtest_call = pytest.hookimpl(wrapper=True)(lambda item: (yield from _skip_without_extra()))


@pytest.fixture
def random_q(rng):
    """Eight joint vectors drawn uniformly within the IRB 120's limits, shape (8, 6)."""
    return rng.uniform(IRB120.lower, IRB120.upper, size=(8, 6))
