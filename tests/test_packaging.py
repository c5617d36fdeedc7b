"""The wheel carries worlds/ and probrob runs from it, from any directory (non-editable)."""

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(ROOT)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.fail(f"pip wheel failed: {proc.stderr[-2000:]}")
    (whl,) = out.glob("probrob-*.whl")
    return whl


def test_wheel_ships_worlds_exercises_and_assets(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "probrob/worlds/corridor.toml" in names
    assert "probrob/worlds/assets/mobile_base.urdf" in names
    assert "probrob/data/recordings/corridor/recording.json" in names      # the shipped recordings
    assert "probrob/data/recordings/arm/episode_000/episode.npz" in names
    for world in (ROOT / "worlds").glob("*.toml"):
        assert f"probrob/worlds/{world.name}" in names
    assert any(n.startswith("probrob/exercises/bayes_update/") and n.endswith("stub.py") for n in names)
    for metadata in (ROOT / "probrob" / "exercises").glob("*/exercise.toml"):   # the catalog's source
        assert f"probrob/exercises/{metadata.parent.name}/exercise.toml" in names


@pytest.mark.sim
def test_installed_wheel_runs_a_comparison_from_another_directory(wheel, tmp_path):
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site), str(wheel)],
                   check=True, capture_output=True)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = dict(os.environ, PYTHONPATH=str(site))
    where = subprocess.run([sys.executable, "-c", "import probrob, probrob.sim.paths as p; "
                            "print(probrob.__file__); print(p.worlds_dir())"],
                           cwd=work, env=env, capture_output=True, text=True, check=True).stdout.split()
    assert where[0].startswith(str(site)) and where[1].startswith(str(site))
    proc = subprocess.run([sys.executable, "-m", "probrob", "compare", "corridor", "--runs", "1", "--fast",
                           "--no-figures", "--json", "r.json", "--out", "out"],
                          cwd=work, env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    doc = json.loads((work / "r.json").read_text())
    assert doc["world"].startswith(str(site))
    assert set(doc["estimators"]) == {"grid", "particle", "kalman"}
