"""Plug-ins installed the way a user installs them: pip, into a folder of their own.

``plugin_site`` pip-installs ``tests/plugin_package`` (probrob-plugin-demo: an estimator, a
scenario with its world, an exercise, one entry whose module fails to import) and
``tests/plugin_package_malformed`` (an entry point of every wrong kind) into a temporary
folder, once per session; the build backend comes from the package index. ``run_probrob``
runs ``python -m probrob`` in a subprocess with ``PYTHONPATH=<site>:<this checkout>``, so
the installed distributions' entry points are found and probrob is this checkout's.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = (ROOT / "tests" / "plugin_package", ROOT / "tests" / "plugin_package_malformed")


@pytest.fixture(scope="session")
def plugin_site(tmp_path_factory) -> Path:
    site = tmp_path_factory.mktemp("plugin_site")
    proc = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target",
                           str(site), *map(str, PACKAGES)], capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        pytest.fail(f"pip install of the plug-in packages failed: {proc.stderr[-2000:]}")
    return site


@pytest.fixture(scope="session")
def plugin_env(plugin_site) -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(plugin_site), str(ROOT)]),
                PYTHONWARNINGS="ignore")


@pytest.fixture
def run_probrob(plugin_env, tmp_path):
    """``run_probrob(*args)``: ``python -m probrob ARGS`` with the plug-ins installed, in tmp_path."""
    def run(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "probrob", *args], cwd=tmp_path, env=plugin_env,
                              capture_output=True, text=True, timeout=timeout)
    return run
