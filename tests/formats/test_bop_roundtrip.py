"""BOP round trips: a tracking episode exported, read back to the same ground truth and
observations, the RBPF on it equal to the live run, and the codebook built from the PLY."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from probrob.formats.bop import read_model, read_models_info, read_scene
from probrob.formats.bop_export import export_tracking_scenes
from probrob.formats.bop_run import run_scene, scene_episode
from probrob.tracking import RotationGrid

GRID = RotationGrid(30.0)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    from probrob.sim.tracking import TrackingScenario

    out = tmp_path_factory.mktemp("bop")
    (scene,) = export_tracking_scenes(out, seeds=[2], n_steps=3, object_name="duck")
    sc = TrackingScenario("tracking_table", "duck", n_steps=3, grid=GRID)
    obs, info = sc.reset(seed=2)
    live = {"obs": [obs], "info": [info], "controls": [], "prior": sc.prior}
    for _ in range(3):
        c, o, i = sc.step()
        live["controls"].append(c)
        live["obs"].append(o)
        live["info"].append(i)
    live["codebook"] = sc.codebook("pca")
    live["points"] = sc.model_points()
    sc.close()
    return out, scene, live


def test_export_reads_back_as_the_episode(exported):
    out, scene_dir, live = exported
    scene = read_scene(scene_dir)
    ep = scene_episode(scene)
    assert ep["cameras"] == ["robot", "external_1", "external_2"] and len(scene.im_ids) == 12
    np.testing.assert_allclose(ep["truth"], [i["truth"] for i in live["info"]], atol=1e-9)
    for mine, theirs in zip(ep["observations"], live["obs"]):
        for a, b in zip(mine.views, theirs.views):
            assert a.name == b.name and a.sees_object == b.sees_object
            np.testing.assert_array_equal(a.image, b.image)           # lossless PNG + mask
            np.testing.assert_allclose(a.pose, b.pose, atol=1e-9)
            np.testing.assert_array_equal(a.intrinsics, b.intrinsics)
    for mine, theirs in zip(ep["controls"], live["controls"]):
        np.testing.assert_allclose(mine.robot_motion, theirs.robot_motion, atol=1e-9)
        for name, (p0, p1) in theirs.external_poses.items():
            np.testing.assert_allclose(mine.external_poses[name][0], p0, atol=1e-9)
            np.testing.assert_allclose(mine.external_poses[name][1], p1, atol=1e-9)
    # the prior from depth rounded to 0.1 mm
    np.testing.assert_allclose(ep["prior"].means, live["prior"].means, atol=1e-4)
    info = scene.gt_info[0][0]
    assert 0 < info["px_count_visib"] <= info["px_count_all"]
    assert info["visib_fract"] == pytest.approx(info["px_count_visib"] / info["px_count_all"])
    # the model in mm, centred as the scenario's object frame
    mesh = read_model(out / "models", ep["obj_id"])
    np.testing.assert_allclose(mesh.vertices.min(0) + mesh.vertices.max(0), 0, atol=1e-6)
    assert read_models_info(out / "models" / "models_info.json")[1]["diameter"] > 50


def test_rbpf_on_the_scene_equals_the_live_run(exported):
    from probrob.experiments.tracking import TrackingRBPF, add_metrics

    _, scene_dir, live = exported
    res = run_scene(scene_dir, codebook=live["codebook"], n_particles=20, seed=4)
    for name, cams in (("multi_view", None), ("single_view", ("robot",))):
        f = TrackingRBPF(*live["codebook"], cameras=cams, n_particles=20, crop_size_m=0.3)
        f.reset(live["prior"], rng=4)
        states = [f.update(live["obs"][0]).estimate().state[:6]]
        for c, o in zip(live["controls"], live["obs"][1:]):
            states.append(f.step(c, o).state[:6])
        np.testing.assert_allclose(res[name]["states"], states, atol=2e-3)
        # the experiments' ADD agrees with the toolkit's (same formula, its own points)
        add_live, _ = add_metrics(states[-1], live["info"][-1]["truth"], live["points"])
        assert res[name]["add_final_mm"] == pytest.approx(add_live, rel=0.05, abs=1.0)


def test_codebook_from_the_ply_tracks(exported):
    _, scene_dir, _ = exported
    res = run_scene(scene_dir, step_deg=30.0, n_particles=20, n_train=400)
    for name in ("multi_view", "single_view"):
        adds = res[name]["adds_mm"]
        assert len(adds) == 4 and all(np.isfinite(adds))
        assert adds[-1] < 0.5 * res["diameter_mm"]                     # on the object, roughly
        assert all(s <= a + 1e-9 for s, a in zip(adds, res[name]["add_mm"]))


def test_scene_without_probrob_views_is_single_view(exported, tmp_path):
    """A scene from elsewhere: every image one step of one camera, moved by cam_R_w2c."""
    import shutil

    _, scene_dir, live = exported
    copy = tmp_path / "test" / "000000"
    shutil.copytree(scene_dir, copy)
    shutil.copytree(scene_dir.parents[1] / "models", tmp_path / "models")
    (copy / "probrob_views.json").unlink()
    res = run_scene(copy, codebook=live["codebook"], n_particles=10)
    assert "multi_view" not in res and res["n_steps"] == 12
    assert len(res["single_view"]["adds_mm"]) == 12
    assert np.all(np.isfinite(res["single_view"]["adds_mm"]))


def test_cli_bop(exported, tmp_path):
    from probrob.cli import main

    _, scene_dir, _ = exported
    r = CliRunner().invoke(main, ["formats", "bop-run", str(scene_dir), "--step-deg", "30",
                                  "--particles", "10", "--json", str(tmp_path / "r.json")])
    assert r.exit_code == 0, r.output
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["obj_id"] == 1 and len(doc["single_view"]["adds_mm"]) == 4
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "scene_camera.json").write_text("{}")
    bad = CliRunner().invoke(main, ["formats", "bop-run", str(tmp_path / "broken")])
    assert bad.exit_code == 1 and "scene_gt.json: file: no such file" in bad.output
