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


class DocsBuild:
    """One ``sphinx-build -W --keep-going -b html`` of a copy of ``docs/``: its exit code,
    its output and the built folder."""

    def __init__(self, returncode: int, output: str, html):
        self.returncode, self.output, self.html = returncode, output, html


@pytest.fixture(scope="session")
def docs_build(tmp_path_factory) -> DocsBuild:
    """The documentation built once per test session, for every test that reads it.

    Under pytest-xdist the workers share it: the first to ask builds (under a lock) in the
    run's common temporary folder, the others wait and read the result. The build runs on a
    copy of ``docs/`` so the autosummary pages it generates do not land in the checkout.
    """
    import fcntl
    import json
    import os
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    pytest.importorskip("sphinx")
    pytest.importorskip("myst_nb")
    pytest.importorskip("latex2mathml", reason="the docs extra's latex2mathml typesets the math "
                        "(docs/_ext/mathml.py)")
    root = Path(__file__).resolve().parents[1]
    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    folder, done = shared / "docs_build", shared / "docs_build.json"
    with open(shared / "docs_build.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.is_file():
            shutil.rmtree(folder, ignore_errors=True)
            src = folder / "docs"
            shutil.copytree(root / "docs", src, ignore=shutil.ignore_patterns("_build", "generated"))
            env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(root), os.environ.get("PYTHONPATH")]))}
            proc = subprocess.run(
                [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", str(src),
                 str(folder / "html")], capture_output=True, text=True, env=env, timeout=900)
            done.write_text(json.dumps({"returncode": proc.returncode,
                                        "output": proc.stdout[-4000:] + "\n" + proc.stderr[-4000:]}))
        record = json.loads(done.read_text())
    return DocsBuild(record["returncode"], record["output"], folder / "html")
