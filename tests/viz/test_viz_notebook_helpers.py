"""The drawing and table helpers the coursework notebooks import from probrob.viz.

Each helper draws into an Agg figure (``matplotlib.figure.Figure``, no pyplot); the tests
read back what was drawn (the artists' coordinates and colours, the table's text) and
compare it with values computed here by hand.
"""

from __future__ import annotations

import json
import subprocess
import sys

import matplotlib
import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.patches import Wedge
from scipy.spatial.transform import Rotation

import probrob.recovery as rc
from probrob.localization.states import GridStateSpace
from probrob.viz import shade_doors
from probrob.viz.figures import draw_landmarks
from probrob.viz.localization import draw_pose, draw_room, draw_state_values
from probrob.viz.notebook import markdown_table
from probrob.viz.recovery import draw_model_edges, episode_figure, episode_table


def _axes():
    return Figure().add_subplot()


def _x_extent(patch) -> tuple[float, float]:
    # the x range of an axvspan in data coordinates (a Rectangle or a Polygon, by version)
    x = patch.get_patch_transform().transform(patch.get_path().vertices)[:, 0]
    return float(x.min()), float(x.max())


# -- the corridor ---------------------------------------------------------------------------
def test_shade_doors_draws_one_band_per_door_around_its_centre():
    ax = _axes()
    bands = shade_doors(ax, [2.0, 7.5, 11.0], 0.9)
    assert len(bands) == 3 and all(b in ax.patches for b in bands)
    for band, centre in zip(bands, (2.0, 7.5, 11.0)):
        np.testing.assert_allclose(_x_extent(band), (centre - 0.45, centre + 0.45))
        assert band.get_zorder() == 0                   # behind the beliefs
    with pytest.raises(ValueError, match="door_width"):
        shade_doors(ax, [1.0], 0.0)


def test_draw_landmarks_shades_the_doors_the_document_describes():
    ax = _axes()
    draw_landmarks(ax, {"scenario_info": {"door_centers": [3.0, 8.0], "door_width": 1.2}})
    assert sorted(_x_extent(p) for p in ax.patches) == [pytest.approx((2.4, 3.6)),
                                                         pytest.approx((7.4, 8.6))]
    ax = _axes()
    draw_landmarks(ax, {"scenario_info": {"door_centers": [3.0]}})     # no width: no doors
    assert len(ax.patches) == 0


# -- the grid of states ---------------------------------------------------------------------
FLOOR_PLAN = {"rows": 2, "cols": 3, "cell_size_m": 1.0, "blocked": [],
              "footprints": [{"center": [0.5, 1.5], "size": [0.6, 0.2], "yaw": 0.0}]}


def test_draw_room_sets_metric_axes_around_the_grid():
    ax = _axes()
    draw_room(ax, FLOOR_PLAN)
    np.testing.assert_allclose(ax.get_xlim(), (-0.3, 3.3))
    np.testing.assert_allclose(ax.get_ylim(), (-0.3, 2.3))
    assert ax.get_aspect() == 1.0 and ax.get_xlabel() == "x (m)"
    furniture, grid = ax.collections
    corners = furniture.get_paths()[0].vertices[:4]
    np.testing.assert_allclose(np.sort(corners[:, 0]), [0.2, 0.2, 0.8, 0.8])
    np.testing.assert_allclose(np.sort(corners[:, 1]), [1.4, 1.4, 1.6, 1.6])
    assert len(grid.get_segments()) == (2 + 1) + (3 + 1)


def test_draw_state_values_one_wedge_per_state_in_its_cell_along_its_heading():
    space = GridStateSpace(2, 3, blocked=[(1, 2)], cell_size=0.5)
    values = np.linspace(-1.0, 3.0, space.n_states)
    ax = _axes()
    mappable = draw_state_values(ax, space, values, cmap="magma")
    wedges = [p for p in ax.patches if isinstance(p, Wedge)]
    assert len(wedges) == space.n_states == 5 * 8
    cmap = matplotlib.colormaps["magma"]
    for s, w in enumerate(wedges):
        x, y, heading = space.centers[s]
        np.testing.assert_allclose(w.center, (x, y))
        assert w.r == pytest.approx(0.45 * 0.5)
        np.testing.assert_allclose([w.theta1, w.theta2], np.degrees(heading) + np.array([-22.5, 22.5]))
        np.testing.assert_allclose(w.get_facecolor(), cmap((values[s] + 1.0) / 4.0))
    assert (mappable.norm.vmin, mappable.norm.vmax) == (-1.0, 3.0)
    # a given range clips: the lowest value takes the colour of vmin
    ax = _axes()
    draw_state_values(ax, space, values, vmin=0.0, vmax=1.0)
    np.testing.assert_allclose(ax.patches[0].get_facecolor(), matplotlib.colormaps["viridis"](0.0))
    with pytest.raises(ValueError, match=r"values: expected shape \(40,\)"):
        draw_state_values(ax, space, values[:-1])


def test_draw_pose_arrow_points_along_the_heading():
    ax = _axes()
    draw_pose(ax, (1.0, 2.0, np.pi / 2), color="blue", label="estimate")
    (dot,) = ax.get_lines()
    assert (dot.get_xdata()[0], dot.get_ydata()[0]) == (1.0, 2.0)
    assert dot.get_label() == "estimate" and dot.get_color() == "blue"
    (arrow,) = ax.texts
    np.testing.assert_allclose(arrow.xy, (1.0, 2.4), atol=1e-12)     # 0.4 m along +y
    np.testing.assert_allclose(arrow.xyann, (1.0, 2.0))
    with pytest.raises(ValueError, match="pose"):
        draw_pose(ax, (1.0, np.nan, 0.0))


# -- tables ---------------------------------------------------------------------------------
def test_markdown_table_rows_under_the_header():
    text = markdown_table(["a", "b"], [[1, "x|y"], ["2.50", None]])
    assert text.splitlines() == ["| a | b |", "|---|---|", "| 1 | x\\|y |", "| 2.50 | None |"]
    assert markdown_table(["only"], []) == "| only |\n|---|"
    with pytest.raises(ValueError, match=r"rows\[1\]: expected 2 cells"):
        markdown_table(["a", "b"], [[1, 2], [3]])
    with pytest.raises(ValueError, match="header"):
        markdown_table([], [])


def test_show_table_displays_the_markdown_in_ipython():
    # a real IPython shell in a child process (the test process keeps its own hooks)
    code = ("import json\n"
            "from traitlets.config import Config\n"
            "from IPython.core.interactiveshell import InteractiveShell\n"
            "from IPython.utils.capture import capture_output\n"
            "config = Config(); config.HistoryManager.enabled = False\n"
            "InteractiveShell.instance(config=config)\n"
            "from probrob.viz.notebook import show_table\n"
            "with capture_output() as cap:\n"
            "    show_table(['method', 'error'], [['icp', 1.5]])\n"
            "print(json.dumps([o.data for o in cap.outputs]))\n")
    pytest.importorskip("IPython")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    (shown,) = json.loads(out.stdout.strip().splitlines()[-1])
    assert shown["text/markdown"] == "| method | error |\n|---|---|\n| icp | 1.5 |"


# -- a recovery episode ---------------------------------------------------------------------
K = np.array([[800.0, 0.0, 320.0], [0.0, 800.0, 240.0], [0.0, 0.0, 1.0]])


def _project(T, points):
    p = points @ T[:3, :3].T + T[:3, 3]
    uv = p @ K.T
    return uv[:, :2] / uv[:, 2:]


def test_draw_model_edges_draws_only_the_top_face_of_a_box_seen_from_above():
    box = rc.box(0.12, 0.08, 0.05)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("x", np.pi).as_matrix()          # object z towards the camera
    T[:3, 3] = [0.01, -0.02, 0.5]
    ax = _axes()
    lines = draw_model_edges(ax, box, T, K, color="lime", linewidth=2)
    assert len(lines) == 4 and all(l.get_color() == "lime" for l in lines)
    top = box.vertices[box.vertices[:, 2] == 0.05]                     # the only face facing it
    expected = {tuple(np.round(uv, 6)) for uv in _project(T, top)}
    drawn = {tuple(np.round(xy, 6)) for l in lines for xy in l.get_xydata()}
    assert drawn == expected
    for l in lines:                                                    # each an edge of the face
        a, b = l.get_xydata()
        assert np.sum(np.isclose(a, b, atol=1e-9)) == 1                # axis-parallel in the image


@pytest.fixture(scope="module")
def blur_episode():
    vm = rc.build_view_model(rc.wedge())
    scene = rc.make_scene(vm, (rc.InjectedFault.BLUR,), rng=5)
    synthetic, log = rc.SyntheticPerception(scene), []

    class Recording:                           # the synthetic perception, its images kept
        view_model = synthetic.view_model

        def capture(self, request):
            log.append((request, synthetic.capture(request)))
            return log[-1][1]

    perception = Recording()

    outcome = rc.run_recovery(perception, scene.initial_request(), mode=rc.ErrorHandling.FULL)
    requests, observations = zip(*log)
    return vm, scene, requests, observations, outcome


def test_episode_table_one_row_per_image_with_the_next_action(blur_episode):
    _, _, requests, _, outcome = blur_episode
    lines = episode_table(requests, outcome).splitlines()
    assert lines[0] == "| image | request | decision | next action |"
    rows = [[c.strip() for c in line.strip("|").split(" | ")] for line in lines[2:]]
    assert len(rows) == len(requests) == len(outcome.decisions) >= 2
    for k, (row, req, d) in enumerate(zip(rows, requests, outcome.decisions)):
        assert row[0] == str(k)
        assert row[1] == (f"viewpoint {req.viewpoint}, focus {req.camera.focus:.2f} m, "
                          f"exposure x{req.camera.exposure:g}")
        assert row[2] == ("reliable" if d.reliable else ", ".join(f.value for f in d.faults))
    assert "blur" in rows[0][2]                                     # the injected fault, found
    assert rows[0][3] == f"{outcome.actions[0].operator.value}: {outcome.actions[0].detail}"
    assert rows[-1][2] == "reliable" and rows[-1][3] == "-"          # nothing after success
    with pytest.raises(ValueError, match="requests"):
        episode_table(requests[:-1], outcome)


def test_episode_figure_every_image_and_the_pose_once_reliable(blur_episode):
    vm, scene, _, observations, outcome = blur_episode
    fig = episode_figure(observations, outcome, vm.model, scene.K, max_cols=2)
    n = len(observations)
    axes = fig.axes
    assert len(axes) == 2 * ((n + 1) // 2)
    for k, (ax, obs, d) in enumerate(zip(axes, observations, outcome.decisions)):
        (image,) = ax.get_images()
        np.testing.assert_array_equal(image.get_array(), obs.image)
        verdict = "reliable" if d.reliable else ", ".join(f.value for f in d.faults)
        assert ax.get_title() == f"image {k}: {verdict}"
        edges = ax.get_lines()
        if d.reliable:
            segments, _ = rc.views.visible_edges(vm.model, outcome.T_camera_object)
            assert len(edges) == len(segments) > 0
            assert all(e.get_color() == "lime" for e in edges)
        else:
            assert len(edges) == 0
    for ax in axes[n:]:
        assert len(ax.get_images()) == 0 and not ax.axison
    with pytest.raises(ValueError, match="observations"):
        episode_figure(observations[1:], outcome, vm.model, scene.K)
