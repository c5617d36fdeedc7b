"""CooperativeLocalizer keeps what it knows: a view without usable depth, or a robot the
scheme cannot place, never costs the team a pose it had."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from probrob.cooperative import CooperativeLocalizer, TeamMotion, TeamObservation
from probrob.cooperative.synthetic import TEAM_CAMERAS, default_room, intrinsics, look_at, render
from probrob.core.se3 import invert, pose_to_vector

N = 4                                                   # robots 0..3 see each other


@pytest.fixture(scope="module")
def views():
    K = intrinsics()
    return [render(default_room(), look_at(e, t), K) for e, t in TEAM_CAMERAS]


def _observation(views, robots=range(N), depth=None):
    """The team's views of ``robots``; ``depth`` replaces some depth images by index."""
    depth = depth or {}
    vs = [views[r] for r in robots]
    return TeamObservation(tuple(v.rgb for v in vs),
                           tuple(depth.get(i, v.depth) for i, v in enumerate(vs)),
                           tuple(v.K for v in vs))


def _truth(views, i):
    return pose_to_vector(invert(views[0].T_world_camera) @ views[i].T_world_camera)


@pytest.fixture(scope="module")
def localized(views):
    est = CooperativeLocalizer(N, "none").reset(rng=0)
    e = est.update(_observation(views)).estimate()
    assert e.info["localized"] == (True, True, True) and e.info["update_skipped"] is None
    for i in range(1, N):
        np.testing.assert_allclose(e.state[6 * (i - 1):6 * i], _truth(views, i), atol=0.05)
    return est


@pytest.mark.parametrize("bad", ["zeros", "inf", "nan"])
def test_a_view_without_depth_leaves_its_robot_where_it_was(views, localized, bad):
    est = _copy(localized)
    before, cov_before = est.estimate(), est.belief_.cov_[6:12, 6:12].copy()
    depth = np.full_like(views[2].depth, {"zeros": 0.0, "inf": np.inf, "nan": np.nan}[bad])
    e = est.predict(TeamMotion.STATIC).update(_observation(views, depth={2: depth})).estimate()
    assert e.info["unusable_views"] == (2,) and e.info["update_skipped"] is None
    assert e.info["localized"] == (True, True, True)          # robot 2 kept, not forgotten
    np.testing.assert_array_equal(e.state[6:12], before.state[6:12])
    for i in (1, 3):                                            # the others placed again
        np.testing.assert_allclose(e.state[6 * (i - 1):6 * i], _truth(views, i), atol=0.05)
    np.testing.assert_array_equal(est.belief_.cov_[6:12, 6:12], cov_before)


def test_a_robot_the_scheme_cannot_place_keeps_its_last_pose(views, localized):
    """Robot 2's view replaced by one facing the other way (no overlap, usable depth): the
    tree does not reach it, and its pose from the last update stands (the team is static)."""
    est = _copy(localized)
    before = est.estimate()
    e = est.predict("static").update(_observation(views, robots=(0, 1, 4, 3))).estimate()
    assert e.info["unusable_views"] == () and e.info["parent"][2] == before.info["parent"][2]
    np.testing.assert_array_equal(e.state[6:12], before.state[6:12])
    assert e.info["localized"][1]


@pytest.mark.parametrize("case, message", [
    ("reference", "reference robot 0"), ("all_but_one", "fewer than two views")])
def test_without_the_reference_view_the_update_is_predict_only(views, localized, case, message):
    est = _copy(localized)
    before = est.estimate()
    if case == "reference":
        depth = {0: np.full_like(views[0].depth, np.inf)}
    else:                                                       # empty images, all zero
        depth = {1: np.zeros((0, 0)), 2: np.zeros_like(views[2].depth), 3: np.zeros((0, 0))}
    obs = _observation(views, depth=depth)
    if case == "all_but_one":
        obs = TeamObservation(tuple(np.zeros((0, 0, 3), np.uint8) if i in (1, 3) else r
                                    for i, r in enumerate(obs.rgb)), obs.depth, obs.K)
    result = est.result_
    e = est.predict(TeamMotion.STATIC).update(obs).estimate()
    assert message in e.info["update_skipped"] and e.info["unusable_views"]
    np.testing.assert_array_equal(e.state, before.state)
    np.testing.assert_array_equal(est.belief_.cov_, localized.belief_.cov_)
    assert est.result_ is result and est.n_updates_ == localized.n_updates_ + 1
    # the flags describe one update: a static predict clears them, a move forgets all
    cleared = est.predict(TeamMotion.STATIC).estimate()
    assert cleared.info["update_skipped"] is None and cleared.info["unusable_views"] == ()
    np.testing.assert_array_equal(cleared.state, before.state)
    assert est.predict(TeamMotion.MOVED).estimate().info["localized"] == (False,) * (N - 1)


def _copy(est):
    return copy.deepcopy(est)
