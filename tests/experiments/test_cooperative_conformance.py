"""The cooperative localizer on rendered team observations: the conformance suite and the
static/moved motions (the episode is rendered in PyBullet, so this file needs probrob[sim])."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pybullet", reason="the episode is rendered: needs probrob[sim]")

from probrob.cooperative.estimator import CooperativeLocalizer, TeamMotion, TeamObservation  # noqa: E402
from probrob.testing import CheckEpisode, parametrize_with_checks  # noqa: E402


# -- conformance ------------------------------------------------------------------------------
def _episode() -> CheckEpisode:
    from probrob.sim.cooperative import CooperativeScenario

    scenario = CooperativeScenario("coop_room", n_snapshots=2, max_robots=3)
    obs0, _ = scenario.reset(seed=11)
    _, obs1, _ = scenario.step()
    scenario.close()
    one_robot = TeamObservation(obs0.rgb[:1], obs0.depth[:1], obs0.K[:1])
    wrong_rgb = TeamObservation((obs0.rgb[0][:, :100],) + obs0.rgb[1:], obs0.depth, obs0.K)
    bad_K = TeamObservation(obs0.rgb, obs0.depth, (-np.eye(3),) + obs0.K[1:])
    return CheckEpisode(
        controls=[TeamMotion.STATIC, TeamMotion.STATIC, TeamMotion.MOVED],
        observations=[obs0, None, obs1],
        bad_controls=["jump", 3.0, None],
        bad_observations=[one_robot, wrong_rgb, bad_K, "frames"])


@parametrize_with_checks([(CooperativeLocalizer(3, "bidirectional"), _episode())])
def test_cooperative_localizer_conforms(estimator, check):
    check(estimator)


def test_moved_forgets_the_poses_and_static_keeps_them():
    episode = _episode()
    est = CooperativeLocalizer(3, "none").reset(rng=1)
    est.update(episode.observations[0])
    kept = est.predict(TeamMotion.STATIC).estimate().state
    assert kept[12] == 1.0
    forgotten = est.predict("moved").estimate()
    np.testing.assert_array_equal(forgotten.state, 0.0)
    assert forgotten.spread > 10.0
    assert np.isfinite(forgotten.log_prob(np.zeros(12)))
