"""The recordings that ship with probrob: within budget, in the wheel, and not stale.

Each is replayed and its metrics checked against the ``metrics.json`` written beside it when
it was made (a change to an estimator, a kernel or the replay shows here); with PyBullet the
cheapest one is recorded again and compared with the shipped files, content for content (a
change to the simulator or the scenario shows there).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from probrob.recordings import compare_recorded, shipped
from probrob.recordings.shipped import (DATA_DIR, METRICS_FILE, SHIPPED, document_metrics,
                                        make_shipped, shipped_metrics)

BUDGET_BYTES = 20_000_000            # all shipped recordings together


def _files(root: Path) -> dict[str, Path]:
    return {p.relative_to(root).as_posix(): p for p in sorted(root.rglob("*")) if p.is_file()}


def test_the_shipped_recordings_are_those_listed_and_within_the_budget():
    assert sorted(p.name for p in DATA_DIR.iterdir() if p.is_dir()) == sorted(SHIPPED)
    total = sum(p.stat().st_size for p in DATA_DIR.rglob("*") if p.is_file())
    assert total <= BUDGET_BYTES, f"shipped recordings hold {total / 1e6:.1f} MB, budget 20 MB"
    for name, settings in SHIPPED.items():
        manifest = json.loads((shipped(name) / "recording.json").read_text(encoding="utf-8"))
        assert (manifest["scenario"], manifest["runs"], manifest["seed"], manifest["profile"]) == \
            (settings.scenario, settings.runs, settings.seed, "fast")
        assert (shipped(name) / METRICS_FILE).is_file()


def _numbers(node, where=""):
    """``{path: value}`` of every leaf of a JSON node."""
    if isinstance(node, dict):
        return {k: v for key in node for k, v in _numbers(node[key], f"{where}.{key}").items()}
    if isinstance(node, list):
        return {k: v for i, x in enumerate(node) for k, v in _numbers(x, f"{where}[{i}]").items()}
    return {where: node}


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_replaying_a_shipped_recording_gives_its_stored_metrics(name):
    settings = SHIPPED[name]
    doc = compare_recorded(settings.scenario, shipped(name), settings.estimators)
    ours, stored = _numbers(document_metrics(doc)), _numbers(shipped_metrics(name))
    assert sorted(ours) == sorted(stored)
    made_with = json.loads((shipped(name) / "recording.json").read_text(encoding="utf-8"))["versions"]
    import scipy

    if (np.__version__, scipy.__version__) == (made_with["numpy"], made_with["scipy"]):
        assert ours == stored                # bit for bit with the libraries it was made with
    else:                                    # another numpy / scipy: the last digits may move
        for path, value in stored.items():
            if isinstance(value, float):
                np.testing.assert_allclose(ours[path], value, rtol=1e-9, atol=1e-12, err_msg=path)
            else:
                assert ours[path] == value, path


def test_shipped_names_an_unknown_recording_in_one_error():
    with pytest.raises(ValueError, match=r"name: expected one of the shipped recordings .*'nope'"):
        shipped("nope")


def test_the_command_line_of_a_shipped_recording_says_its_settings():
    assert SHIPPED["cooperative"].command("out") == (
        "probrob record cooperative --runs 1 --seed 4 --fast -o datasets=coop_room --out out")
    assert "-e nearest,growing,pomdp,pomdp_2cam" in SHIPPED["localization-kidnap"].command("x")


def _content(path: Path):
    if path.suffix == ".npz":               # zip members carry their write time: compare arrays
        with np.load(path, allow_pickle=False) as npz:
            return {k: (npz[k].dtype.str, npz[k].shape, npz[k].tobytes()) for k in npz.files}
    if path.suffix == ".json":
        node = json.loads(path.read_text(encoding="utf-8"))
        if path.name == "recording.json":
            node.pop("versions")             # the interpreter's and libraries' versions
        return node
    return path.read_bytes()


@pytest.mark.sim
def test_recording_the_corridor_again_gives_the_shipped_files(tmp_path):
    made = make_shipped("corridor", tmp_path / "corridor")
    ours, theirs = _files(made), _files(shipped("corridor"))
    assert sorted(ours) == sorted(theirs)
    stale = [rel for rel in ours if _content(ours[rel]) != _content(theirs[rel])]
    assert stale == [], f"regenerate: python -m probrob.recordings.shipped corridor ({stale})"


def test_playback_steps_through_the_recorded_episode_with_its_models():
    from probrob.recordings import EpisodePlayback, Recording

    recorded = Recording(shipped("corridor")).episode(1)["episode"]
    seen = []
    playback = EpisodePlayback(shipped("corridor"), run=1, info=lambda x, t: (seen.append(t), {"x": x[0]})[1])
    first, info = playback.reset()
    assert first == recorded["first_observation"] and info["t"] == 0
    np.testing.assert_array_equal(info["truth"], recorded["truth"][0])
    assert playback.n_steps == len(recorded["controls"]) > 0
    for t in range(1, playback.n_steps + 1):
        control, observation, info = playback.step()
        np.testing.assert_array_equal(control, recorded["controls"][t - 1])
        assert observation == recorded["observations"][t - 1]
        assert info["t"] == t and info["x"] == recorded["truth"][t][0]
    assert seen == list(range(playback.n_steps + 1))
    with pytest.raises(RuntimeError, match="all played"):
        playback.step()
    assert playback.corridor_map.length > 0              # a recorded public model
    with pytest.raises(AttributeError, match="holds no scenario.camera_K"):
        playback.camera_K
    with pytest.raises(ValueError, match=r"run: expected an episode index in \[0, 2\)"):
        EpisodePlayback(shipped("corridor"), run=2)


def test_compare_or_replay_replays_the_shipped_recording_with_the_live_metrics(monkeypatch, capsys):
    from probrob.viz import notebook

    monkeypatch.setattr(notebook, "have_sim", lambda: False)      # as on a Python without PyBullet
    replayed = notebook.compare_or_replay("corridor", runs=2, seed=3, jobs=1, profile="fast")
    assert "PyBullet is not installed: 'corridor' replays the recording shipped" in capsys.readouterr().out
    assert document_metrics(replayed) == shipped_metrics("corridor")
    pytest.importorskip("pybullet")
    monkeypatch.setattr(notebook, "have_sim", lambda: True)
    live = notebook.compare_or_replay("corridor", runs=2, seed=3, jobs=1, profile="fast")
    assert capsys.readouterr().out == ""
    assert document_metrics(live) == document_metrics(replayed)
