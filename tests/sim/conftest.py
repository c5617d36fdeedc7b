"""Shared fixtures of the probrob.sim tests: small world files written into tmp_path."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from probrob.sim.paths import worlds_dir


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


@pytest.fixture
def write_world(tmp_path):
    """Write a world file from TOML text (dedented) and return its path."""

    def write(text: str, name: str = "world.toml") -> Path:
        path = tmp_path / name
        path.write_text(textwrap.dedent(text))
        return path

    return write


@pytest.fixture
def corridor_text() -> str:
    """The packaged corridor world with its asset paths made absolute (to edit and rewrite)."""
    text = (worlds_dir() / "corridor.toml").read_text()
    robot = (worlds_dir() / "assets" / "mobile_base.urdf").as_posix()
    return text.replace('urdf = "assets/mobile_base.urdf"', f'urdf = "{robot}"')



@pytest.fixture(scope="module")
def corridor():
    """The packaged corridor scenario, reset once (shared by a test module; close at the end)."""
    from probrob.sim.corridor import CorridorScenario

    with CorridorScenario("corridor") as scenario:
        scenario.reset(0)
        yield scenario
