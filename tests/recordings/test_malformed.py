"""A malformed or incomplete recording is one error line naming the file and the field.

The recording here is written by :func:`probrob.recordings.layout.write_episode` from a
small hand-made episode (an RGB image, a depth image, a dataclass, an enum), then broken
one way per test. Every error is a :class:`RecordingError` (a ValueError) of one line
that names the file and, where there is one, the field; and nothing is returned.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from probrob.corridor.models import DoorObservation
from probrob.localization.states import Action
from probrob.recordings import Recording, RecordingError
from probrob.recordings.layout import FORMAT, VERSION, write_episode, write_json_file

N_STEPS = 3


def _write(root: Path, runs: int = 1, seed: int = 0) -> Path:
    from probrob.experiments.runner import scenario_seed

    rng = np.random.default_rng(0)
    seeds = np.random.SeedSequence(seed).spawn(runs)
    for run in range(runs):
        frames = [{"rgb": rng.integers(0, 256, (20, 24, 3), dtype=np.uint8),
                   "depth": rng.uniform(0.5, 2.0, (20, 24)).astype(np.float32),
                   "door": DoorObservation(True, 0.25)} for _ in range(N_STEPS + 1)]
        episode = {"first_observation": frames[0], "controls": [Action.FORWARD] * N_STEPS,
                   "observations": frames[1:], "truth": rng.normal(size=(N_STEPS + 1, 2))}
        log = {"values": {"length_m": 25.0, "doors": (2.5, 5.0)}, "calls": {}}
        write_episode(root, run, scenario_seed(seeds[run]), None, episode, log, 7,
                      {"kidnap_at": None}, {"x_range": [0.0, 25.0]}, ["grid"])
    write_json_file(root / "recording.json", {
        "format": FORMAT, "version": VERSION, "scenario": "corridor", "seed": seed, "runs": runs,
        "profile": "fast", "options": {}, "estimators": ["grid"],
        "episodes": [f"episode_{i:03d}" for i in range(runs)]})
    return root


@pytest.fixture
def rec(tmp_path) -> Path:
    return _write(tmp_path / "rec")


def _fails(root: Path, *fragments: str) -> str:
    with pytest.raises(RecordingError) as info:
        Recording(root).episode(0)
    text = str(info.value)
    assert "\n" not in text
    for f in fragments:
        assert f in text, f"{f!r} not in {text!r}"
    return text


def _edit(path: Path, fn) -> None:
    doc = json.loads(path.read_text())
    fn(doc)
    path.write_text(json.dumps(doc))


def test_a_whole_recording_reads_back_exactly(rec):
    ep = Recording(rec).episode(0)
    obs = ep["episode"]["observations"][1]
    assert obs["rgb"].dtype == np.uint8 and obs["rgb"].shape == (20, 24, 3)
    assert obs["depth"].dtype == np.float32 and obs["door"] == DoorObservation(True, 0.25)
    assert ep["episode"]["controls"] == [Action.FORWARD] * N_STEPS and ep["prior"] == 7
    assert ep["models"]["values"] == {"length_m": 25.0, "doors": (2.5, 5.0)}
    assert ep["context"] == {"kidnap_at": None} and ep["describe"] == {"x_range": [0.0, 25.0]}
    # the same draws as the writer's
    rng = np.random.default_rng(0)
    first_rgb = rng.integers(0, 256, (20, 24, 3), dtype=np.uint8)
    np.testing.assert_array_equal(ep["episode"]["first_observation"]["rgb"], first_rgb)


def test_missing_manifest(rec):
    (rec / "recording.json").unlink()
    with pytest.raises(RecordingError, match=r"recording\.json: missing file"):
        Recording(rec)


def test_manifest_field_of_the_wrong_type(rec):
    _edit(rec / "recording.json", lambda d: d.update(runs="one"))
    with pytest.raises(RecordingError, match=r"recording\.json: field runs: expected a JSON integer"):
        Recording(rec)


def test_manifest_of_another_format(rec):
    _edit(rec / "recording.json", lambda d: d.update(version=99))
    with pytest.raises(RecordingError, match=r"recording\.json: field version: expected 1"):
        Recording(rec)


def test_truncated_json(rec):
    p = rec / "episode_000" / "episode.json"
    p.write_text(p.read_text()[:200])
    _fails(rec, "episode.json", "not valid JSON")


def test_missing_field(rec):
    _edit(rec / "episode_000" / "episode.json", lambda d: d.pop("controls"))
    _fails(rec, "episode.json", "field controls missing")


def test_wrong_number_of_observations(rec):
    _edit(rec / "episode_000" / "episode.json", lambda d: d["observations"].pop())
    _fails(rec, "episode.json", "field observations", f"n_steps = {N_STEPS}")


def test_wrong_array_shape(rec):
    def grow(d):
        d["observations"][1]["$dict"]["depth"]["shape"] = [20, 25]
    _edit(rec / "episode_000" / "episode.json", grow)
    _fails(rec, "episode.json", "field observations[1].depth", "expected shape (20, 25)")


def test_wrong_array_dtype(rec):
    def retype(d):
        d["observations"][0]["$dict"]["depth"]["dtype"] = "float64"
    _edit(rec / "episode_000" / "episode.json", retype)
    _fails(rec, "field observations[0].depth", "float64", "float32")


def test_truncated_npz(rec):
    p = rec / "episode_000" / "episode.npz"
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    _fails(rec, "episode.npz", "unreadable arrays")


def test_npz_member_truncated_inside_the_zip(rec):
    """A zip whose .npy member is cut short (rewritten with half its bytes)."""
    p = rec / "episode_000" / "episode.npz"
    with zipfile.ZipFile(p) as z:
        members = {n: z.read(n) for n in z.namelist()}
    first = sorted(members)[0]
    members[first] = members[first][: len(members[first]) // 2]
    with zipfile.ZipFile(p, "w") as z:
        for n, data in members.items():
            z.writestr(n, data)
    _fails(rec, "episode.npz", "unreadable arrays")


def test_missing_array_in_the_npz(rec):
    def rename(d):
        d["first_observation"]["$dict"]["depth"]["$array"] = "a99999"
    _edit(rec / "episode_000" / "episode.json", rename)
    _fails(rec, "episode.npz", "a99999", "field first_observation.depth")


def test_missing_png(rec):
    png = sorted((rec / "episode_000" / "images").glob("*.png"))[0]
    png.unlink()
    _fails(rec, png.name, "missing file", "field first_observation.rgb")


def test_corrupt_png(rec):
    png = sorted((rec / "episode_000" / "images").glob("*.png"))[2]
    png.write_bytes(b"not a png")
    _fails(rec, png.name, "not a readable PNG", "field observations[1].rgb")


def test_a_class_outside_the_allow_list(rec):
    def evil(d):
        d["first_observation"]["$dict"]["door"]["$object"] = "os:system"
    _edit(rec / "episode_000" / "episode.json", evil)
    _fails(rec, "episode.json", "field first_observation.door", "os:system", "not one a recording may name")


def test_a_dataclass_field_it_does_not_have(rec):
    def extra(d):
        d["first_observation"]["$dict"]["door"]["fields"]["colour"] = "red"
    _edit(rec / "episode_000" / "episode.json", extra)
    _fails(rec, "episode.json", "field first_observation.door", "colour")


def test_an_unknown_enum_value(rec):
    def bad(d):
        d["controls"][0]["value"] = 42
    _edit(rec / "episode_000" / "episode.json", bad)
    _fails(rec, "episode.json", "field controls[0]", "42")


def test_missing_truth_file(rec):
    (rec / "episode_000" / "truth.npz").unlink()
    _fails(rec, "truth.npz", "missing file")


def test_truth_of_the_wrong_length(rec):
    def shorten(d):
        d.update(n_steps=2)
        d["controls"].pop()
        d["observations"].pop()
    _edit(rec / "episode_000" / "episode.json", shorten)
    _fails(rec, "truth.json", "field truth", "shape (3, truth_dim)")


def test_missing_models_folder(rec):
    import shutil

    shutil.rmtree(next((rec / "models").iterdir()))
    _fails(rec, "episode.json", "field models", "no models folder")


def test_an_episode_of_another_seed(rec):
    _edit(rec / "recording.json", lambda d: d.update(seed=5))
    _fails(rec, "episode.json", "field scenario_seed")


def test_the_files_read_without_probrob(rec):
    """The layout as docs/your_own_data.md describes it: json, numpy and a PNG reader."""
    import cv2

    folder = rec / "episode_000"
    doc = json.loads((folder / "episode.json").read_text())
    node = doc["observations"][0]["$dict"]
    with np.load(folder / "episode.npz", allow_pickle=False) as npz:
        depth = npz[node["depth"]["$array"]]
    rgb = cv2.cvtColor(cv2.imread(str(folder / node["rgb"]["$array"])), cv2.COLOR_BGR2RGB)
    ours = Recording(rec).episode(0)["episode"]["observations"][0]
    np.testing.assert_array_equal(rgb, ours["rgb"])
    np.testing.assert_array_equal(depth, ours["depth"])
    assert node["door"]["fields"] == {"door_visible": True, "offset": 0.25}
    with np.load(folder / "truth.npz", allow_pickle=False) as npz:
        truth = npz[json.loads((folder / "truth.json").read_text())["truth"]["$array"]]
    np.testing.assert_array_equal(truth, Recording(rec).episode(0)["episode"]["truth"])
