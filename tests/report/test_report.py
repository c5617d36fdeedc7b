"""probrob.report: the page is drawn from the document alone, offline, and draws what it says.

The figures are checked in the page's own packed JSON (what the browser will draw), so a
wrong step, a transposed map, a frustum looking the wrong way or a lost estimator fails here
without a browser; tests/report/test_browser.py then looks at the page in Chromium.
"""

from __future__ import annotations

import base64
import gzip
import json
import math
import re

import numpy as np
import pytest

from probrob.report import attach_scene, build_report, write_report_html
from probrob.report.beliefs import density_xy, map_viewer
from probrob.report.scene import flange_positions, frustum_lines
from probrob.report.slider import STEP_PREFIX, animated

MAX_BYTES = 5_000_000


def _figures(page: str) -> list[dict]:
    packed = re.search(r"id='figures'>([^<]+)</script>", page).group(1)
    return json.loads(gzip.decompress(base64.b64decode(packed)))


def test_corridor_page_is_offline_small_and_complete(lecture_doc):
    doc = attach_scene(dict(lecture_doc("corridor")))
    page = build_report(doc)
    assert len(page.encode()) < MAX_BYTES
    assert not re.search(r"<script[^>]+src=|<link[^>]+href=['\"]?https?:", page), "the page fetches something"
    text = re.sub(r"(id='(plotlyjs|figures)'>)[^<]+", r"\1", page)      # the packed data aside
    assert "cdn" not in text.lower() and "http" not in text
    for name in doc["estimators"]:                     # the table has every estimator and metric
        assert f"<td data-value='{name}'>{name}</td>" in page
    assert "final_position_error_m" in page and str(doc["run_seeds"][0]) in page
    assert doc["versions"]["numpy"] in page
    js = gzip.decompress(base64.b64decode(re.search(r"id='plotlyjs'>([^<]+)</script>", page).group(1)))
    from plotly.offline import get_plotlyjs

    assert js.decode() == get_plotlyjs()                # the whole plotly.js, inlined once
    figs = _figures(page)
    per_run = [f for f in figs if "each of" in f["layout"]["title"]["text"] and "error" in f["layout"]["title"]["text"]]
    assert len(per_run) == 1
    # one line per (estimator, run), values as in the document
    assert len(per_run[0]["data"]) == len(doc["estimators"]) * doc["runs"]
    grid_run1 = [t for t in per_run[0]["data"] if t["name"] == "grid"][1]
    np.testing.assert_allclose(grid_run1["y"], doc["traces"]["error"]["grid"][1], rtol=1e-5)


def test_belief_slider_frames_are_the_snapshot_steps(lecture_doc):
    doc = lecture_doc("corridor")
    fig = next(f for f in _figures(build_report(doc)) if f.get("frames"))
    steps = doc["traces"]["snapshot_steps"]
    assert [fr["name"] for fr in fig["frames"]] == [str(s) for s in steps]
    assert [s["label"] for s in fig["layout"]["sliders"][0]["steps"]] == [str(s) for s in steps]
    k = len(steps) // 2
    frame = fig["frames"][k]
    assert frame["layout"]["title"]["text"].endswith(f"{STEP_PREFIX}{steps[k]}")
    truth = next(t for t in frame["data"] if t["name"] == "truth")
    assert truth["x"][0] == pytest.approx(doc["traces"]["truth"][0][steps[k]][0], rel=1e-5)
    grid = next(t for t in frame["data"] if t["name"] == "grid")
    np.testing.assert_allclose(grid["y"], doc["traces"]["snapshots"]["grid"][k]["density"], rtol=1e-5)
    assert {b["label"] for b in fig["layout"]["updatemenus"][-1]["buttons"]} == {"play", "pause"}


def test_densities_integrate_to_one():
    x, y = density_xy({"kind": "gaussian", "mean": 2.0, "std": 0.3}, 0.0, 4.0)
    assert np.trapezoid(y, x) == pytest.approx(1.0, abs=1e-3)
    edges, dens = [0.0, 1.0, 3.0], [0.2, 0.4]
    x, y = density_xy({"kind": "particle", "edges": edges, "density": dens}, 0, 3)
    assert x == [0.0, 1.0, 1.0, 3.0] and y == [0.2, 0.2, 0.4, 0.4]    # a step per bin


def test_map_heatmap_puts_a_cell_where_its_centre_is():
    rows, cols = 3, 6
    mass = [0.0] * (rows * cols)
    mass[1 * cols + 4] = 1.0                          # row 1 (y), column 4 (x)
    doc = {"scenario": "localization", "scenario_info": {"map": {"rows": rows, "cols": cols,
                                                                 "cell_size_m": 1.0, "blocked": []}},
           "traces": {"snapshot_steps": [0], "snapshots": {"pomdp": [{"cell_mass": mass}]},
                      "truth": [[[4.4, 1.6, 0.0]]], "estimate_run0": {"pomdp": [[4.5, 1.5, 0.0]]}}}
    fig = map_viewer(doc)
    heat = fig["data"][0]
    z = np.asarray(heat["z"], dtype=float)
    r, c = np.unravel_index(np.argmax(z), z.shape)
    assert (heat["x"][c], heat["y"][r]) == (4.5, 1.5)
    assert fig["data"][-1]["x"] == [4.4] and fig["data"][-1]["y"] == [1.6]


def test_frustum_opens_along_the_optical_axis():
    # OpenCV camera frame: z forward. A camera at (1, 2, 3) looking along world +x.
    R = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=float)
    cam = {"rotation": R.tolist(), "position": [1.0, 2.0, 3.0], "far": 0.5, "hfov_deg": 90.0, "vfov_deg": 60.0}
    p = frustum_lines(cam)
    corners = p[~np.isnan(p).any(axis=1)]
    far = corners[np.abs(corners[:, 0] - 1.5) < 1e-9]
    assert len(far) >= 4
    np.testing.assert_allclose(np.ptp(far[:, 1]), 2 * 0.5 * math.tan(math.radians(45)), atol=1e-9)
    np.testing.assert_allclose(np.ptp(far[:, 2]), 2 * 0.5 * math.tan(math.radians(30)), atol=1e-9)


def test_flange_positions_are_the_forward_kinematics():
    from probrob.geometry import IRB120, forward_kinematics

    q = np.array([[0.0, 0.2, 0.2, 0.0, 1.17, 0.0], [0.3, -0.2, 0.4, 0.1, 0.5, -0.3]])
    got = flange_positions(q, "irb120")
    for row, p in zip(q, got):
        np.testing.assert_allclose(p, forward_kinematics(IRB120, row)[:3, 3], atol=1e-5)


def test_animated_refuses_mismatched_frames():
    with pytest.raises(ValueError, match="frames"):
        animated([], [[], []], [0], "t", {})


def test_report_needs_a_results_document():
    with pytest.raises(ValueError, match="doc"):
        build_report({"scenario": "corridor"})


def test_scene_has_the_worlds_cameras_and_the_run0_path(lecture_doc):
    doc = attach_scene(dict(lecture_doc("corridor")))
    scene = doc["scene"]
    from probrob.sim.worldfile import read_world_file

    spec = read_world_file(doc["world"])
    assert [c["name"] for c in scene["cameras"]] == [c.name for c in spec.cameras if c.mount in ("world", "base")]
    assert {b["name"] for b in scene["bodies"]} == {b.name for b in spec.bodies}
    truth = np.asarray(scene["trajectories"]["truth"])
    np.testing.assert_allclose(truth[:, 0], np.asarray(doc["traces"]["truth"][0])[:, 0])
    json.dumps(scene, allow_nan=False)                 # plain JSON


def test_report_command_rebuilds_the_compare_page(tmp_path):
    from click.testing import CliRunner

    from probrob.cli import main

    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["compare", "corridor", "--fast", "--runs", "2", "--out", str(out)])
    assert res.exit_code == 0, res.output
    first = (out / "report.html").read_bytes()
    assert b"scene" in (out / "results.json").read_bytes()
    res = CliRunner().invoke(main, ["report", str(out / "results.json"), "-o", str(tmp_path / "again.html")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "again.html").read_bytes() == first      # from the document alone
    res = CliRunner().invoke(main, ["report", str(tmp_path / "missing.json")])
    assert res.exit_code == 1 and res.output.startswith("probrob: error: results:")


def test_tracking_snapshot_keeps_the_heaviest_particles_and_marginals(lecture_doc):
    snap = lecture_doc("tracking")["traces"]["snapshots"]["multi_view"][-1]
    w = np.asarray(snap["particle_weights"])
    assert np.all(np.diff(w) <= 0) and len(snap["particles"]) == len(w)
    for angle in ("roll", "pitch", "yaw"):
        assert sum(snap["orientation"][angle]) == pytest.approx(1.0, abs=1e-6)
    fig = next(f for f in _figures(build_report(lecture_doc("tracking"))) if "particles" in f["layout"]["title"]["text"])
    cloud = fig["frames"][-1]["data"][0]
    np.testing.assert_allclose(cloud["x"], np.asarray(snap["particles"])[:, 0], rtol=1e-5)


def test_write_report_html_replaces_the_file(tmp_path, lecture_doc):
    path = tmp_path / "r" / "report.html"
    path.parent.mkdir()
    path.write_text("old")
    write_report_html(lecture_doc("corridor"), path)
    assert path.read_text().startswith("<!DOCTYPE html>") and not (tmp_path / "r" / "report.html.tmp").exists()


def test_rerun_panel_calls_run_with_the_controls_values():
    widgets = pytest.importorskip("ipywidgets")
    from probrob.report.notebook import rerun_panel

    seen, shown = [], []

    def run(n_particles, noise):
        seen.append((n_particles, noise))
        if noise < 0:
            raise ValueError("noise: expected >= 0")
        return {"scenario": "x", "estimators": {}, "n": n_particles}

    panel = rerun_panel(run, show=shown.append, n_particles=widgets.IntSlider(value=100, max=1000),
                        noise=widgets.FloatSlider(value=0.5, min=-1, max=1))
    panel.controls["n_particles"].value = 700
    assert panel.rerun()["n"] == 700 and seen == [(700, 0.5)] and shown[0]["n"] == 700
    panel.controls["noise"].value = -0.5
    with pytest.raises(ValueError, match="noise"):      # not swallowed by the output area
        panel.rerun()
    with pytest.raises(ValueError, match="controls"):
        rerun_panel(run)


def test_downsampled_cloud_is_an_even_subset_of_the_valid_points():
    from probrob.cooperative.kernels import depth_to_points
    from probrob.report.clouds import downsampled_cloud

    rng = np.random.default_rng(0)
    depth = rng.uniform(0.5, 3.0, size=(40, 50))
    depth[rng.random(depth.shape) < 0.3] = 0.0                  # holes
    K = np.array([[60.0, 0, 25], [0, 60.0, 20], [0, 0, 1]])
    pts = np.asarray(downsampled_cloud(depth, K, max_points=100))
    vertices, valid = depth_to_points(depth, K)
    full = vertices[valid]
    assert pts.shape == (100, 3) and np.all(pts[:, 2] > 0)
    d = np.linalg.norm(full[None, :, :] - pts[:, None, :], axis=2).min(axis=1)
    assert d.max() < 1e-3                                       # every kept point is a real one
    np.testing.assert_allclose(pts[0], full[0], atol=1e-3)
    np.testing.assert_allclose(pts[-1], full[-1], atol=1e-3)


def test_recovery_bars_are_the_per_fault_rates():
    from probrob.report.timeseries import per_fault_figure

    doc = {"estimators": {"none": {"per_fault": {"blur": {"success_rate": 0.0}, "dark": {"success_rate": 0.5}}},
                          "full": {"per_fault": {"blur": {"success_rate": 1.0}, "dark": {"success_rate": 0.75}}}}}
    fig = per_fault_figure(doc)
    assert [t["name"] for t in fig["data"]] == ["none", "full"]
    assert fig["data"][1]["x"] == ["blur", "dark"] and fig["data"][1]["y"] == [1.0, 0.75]
    assert per_fault_figure({"estimators": {"grid": {"metrics": {}}}}) is None


def test_a_failing_page_never_loses_the_results(tmp_path, lecture_doc, monkeypatch):
    import probrob.report as report

    def broken(doc, path):
        raise OSError("disk full")

    monkeypatch.setattr(report, "write_report_html", broken)
    with pytest.warns(RuntimeWarning, match="disk full"):
        assert report.add_report(dict(lecture_doc("corridor")), tmp_path) is None


def test_rerun_panel_hands_the_shown_outputs_to_its_area_in_one_update():
    widgets = pytest.importorskip("ipywidgets")
    from probrob.report.notebook import rerun_panel

    panel = rerun_panel(lambda n: {"n": n}, show=lambda doc: print("shown", doc["n"]),
                        n=widgets.IntSlider(value=3))
    panel.rerun()
    assert panel.output.outputs == ({"output_type": "stream", "name": "stdout", "text": "shown 3\n"},)
    panel.controls["n"].value = 4
    panel.rerun()                                       # the area shows the latest run only
    assert [o["text"] for o in panel.output.outputs] == ["shown 4\n"]


@pytest.fixture(scope="module")
def recovery_episode_doc():
    """One synthetic recovery episode (the part outside the expected image region: the camera
    moves once), full level only."""
    from probrob.experiments.recovery import LEVELS, run_scene

    ep = run_scene({"kind": "synthetic", "workpiece": "wedge", "name": "synthetic"}, ["wrong part"], 0,
                   {"full": LEVELS["full"]})
    return {"scenario": "recovery", "world": "synthetic", "estimators": {"full": {"metrics": {}}},
            "episodes": [ep]}


def test_recovery_viewer_steps_through_each_image_of_the_episode(recovery_episode_doc):
    from probrob.report.episodes import episode_steps
    from probrob.report.viewers3d import recovery_viewer

    doc = dict(recovery_episode_doc)
    full = doc["episodes"][0]["levels"]["full"]
    shown = episode_steps(doc)
    assert len(shown) == 1 and shown[0]["level"] == "full"
    steps = shown[0]["steps"]
    # the re-run is the comparison's episode, image for image
    assert len(steps) == shown[0]["n_images"] == full["n_images"] >= 2
    assert shown[0]["n_camera_moves"] == full["n_camera_moves"] >= 1
    assert steps[0]["next"].startswith("move camera") and steps[-1]["next"] == f"stop: {full['stop']}"
    assert np.linalg.norm(np.subtract(steps[1]["camera_mm"], steps[0]["camera_mm"])) > 50.0
    assert steps[0]["camera_mm"] == [0.0, 0.0, 0.0]
    assert all(s["image"].startswith("data:image/jpeg;base64,") for s in steps)
    assert steps[0]["image"] != steps[1]["image"]
    from probrob.recovery.synthetic import EXPECTED_FAULT, InjectedFault

    expected = EXPECTED_FAULT[InjectedFault("wrong part")].value
    assert expected in steps[0]["flagged"] and steps[-1]["reliable"] is True
    assert any(name == expected and faulty for name, _, _, faulty in steps[0]["indicators"])
    fig = recovery_viewer({**doc, "scene": {"episode_steps": shown}})
    assert [fr["name"] for fr in fig["frames"]] == [f"0.{k + 1}" for k in range(len(steps))]
    for k, fr in enumerate(fig["frames"]):
        assert fr["layout"]["images"][0]["source"] == steps[k]["image"]
        assert f"image {k + 1} of {len(steps)}" in fr["layout"]["title"]["text"]
        now = next(t for t in fr["data"] if t["name"] == "camera now")
        assert list(now["x"]) == [steps[k]["camera_mm"][0]]
        assert any(steps[k]["next"] in a["text"] for a in fr["layout"]["annotations"])
    page = build_report({**doc, "scene": {"episode_steps": shown}})
    assert steps[1]["image"] in json.dumps(_figures(page))


def test_team_clouds_are_placed_with_each_estimators_poses():
    from scipy.spatial.transform import Rotation

    from probrob.report.viewers3d import placed_clouds, team_viewer

    cloud = [[[0.0, 0.0, 1.0]], [[0.0, 0.0, 1.0]]]            # one point 1 m ahead of each camera
    true = [0.5, 0.0, 0.0, 0.0, 0.0, 0.0]
    est = [0.5, 0.1, 0.0, 0.0, float(np.pi / 2), 0.0]           # off by 0.1 m and turned 90 deg
    doc = {"scenario": "cooperative", "traces": {
        "snapshot_steps": [0], "truth": [[true + [1.0]]],
        "snapshots": {"icp": [{"pose_mean": est, "localized": [True], "parent": [-1, 0]}],
                      "lost": [{"pose_mean": est, "localized": [False], "parent": [-1, -1]}]}},
        "scene": {"team_clouds": {"points": [cloud]}}}
    fig = team_viewer(doc)
    traces = {t["name"]: t for t in fig["data"]}
    expected = Rotation.from_rotvec(est[3:]).apply([0.0, 0.0, 1.0]) + est[:3]
    icp = np.column_stack([traces["icp clouds"][a] for a in "xyz"])
    np.testing.assert_allclose(icp, [[0.0, 0.0, 1.0], expected], atol=1e-3)
    truth = np.column_stack([traces["clouds at the true poses"][a] for a in "xyz"])
    np.testing.assert_allclose(truth, [[0.0, 0.0, 1.0], [0.5, 0.0, 1.0]], atol=1e-3)
    lost = np.column_stack([traces["lost clouds"][a] for a in "xyz"])
    np.testing.assert_allclose(lost, [[0.0, 0.0, 1.0]], atol=1e-3)   # an unlocalized robot: no cloud
    assert traces["icp clouds"]["visible"] is True and traces["lost clouds"]["visible"] == "legendonly"
    assert traces["clouds at the true poses"]["visible"] == "legendonly"
    assert all("visible" not in t for fr in fig["frames"] for t in fr["data"])   # play keeps the toggles
    pts, owner = placed_clouds(np.array([true, est]), cloud)
    assert owner.tolist() == [0, 1] and pts.shape == (2, 3)


def test_recovery_viewer_reads_a_document_with_first_images_only():
    from probrob.report.viewers3d import recovery_viewer

    level = {"n_actions": 1, "n_camera_moves": 1, "n_images": 2, "success": True, "flagged": ["blur"],
             "stop": "reliable"}
    eps = [{"fault_set": fs, "scene_seed": 0, "levels": {"full": level}} for fs in ("none", "blur")]
    uris = ["data:image/png;base64,AAAA", "data:image/png;base64,BBBB"]
    fig = recovery_viewer({"scenario": "recovery", "episodes": eps, "scene": {"episode_images": uris}})
    assert [fr["layout"]["images"][0]["source"] for fr in fig["frames"]] == uris
    assert recovery_viewer({"scenario": "recovery", "episodes": eps})["frames"][1]["name"] == "1.1"
