import numpy as np
import pytest

from probrob.core import GridBelief
from probrob.localization import (ACTIONS, GrowingNeighbourhoodLocalizer,
                                  NearestImageLocalizer, ObservationKernel, POMDPLocalizer,
                                  PseudoMDPLocalizer, StaticNeighbourhoodLocalizer,
                                  TwoCameraPOMDPLocalizer, fit_temperature)
from probrob.localization.kernels import (belief_predict, belief_update, observation_inverse,
                                          two_camera_log_likelihood)


def all_estimators(w):
    return {
        "nearest": NearestImageLocalizer(w.space, w.model),
        "static": StaticNeighbourhoodLocalizer(w.space, w.model),
        "growing": GrowingNeighbourhoodLocalizer(w.space, w.model, threshold=0.6),
        "pseudo_mdp": PseudoMDPLocalizer(w.space, w.transitions, w.model),
        "pomdp": POMDPLocalizer(w.space, w.transitions, w.model),
        "pomdp_2cam": TwoCameraPOMDPLocalizer(w.space, w.transitions, w.model),
    }


def episode(w, rng, n):
    """(action, (forward, side) images, true state) per step of a noisy random walk."""
    s = int(rng.integers(w.space.n_states))
    side_of = w.space.rotated(2)                       # the side camera looks 90 deg left
    out = []
    for _ in range(n):
        a = ACTIONS[rng.choice(3, p=[0.6, 0.2, 0.2])]
        s = int(w.executor.sample([s], a, rng)[0])
        out.append((a, (w.observe(s, rng), w.observe(int(side_of[s]), rng)), s))
    return s, out


def teleports(space, states):
    r, c = space.rows_of[states], space.cols_of[states]
    return int(np.sum(np.maximum(np.abs(np.diff(r)), np.abs(np.diff(c))) > 1))


def test_pomdp_localizes_while_nearest_image_teleports(world):
    """End to end on the synthetic image world, from a uniform prior, three episodes."""
    burn_in, n = 15, 60
    errors, jumps = {}, {}
    fit_rng = np.random.default_rng(99)            # a "test base": other light, same states
    base = [(s, world.observe(s, fit_rng)) for s in range(world.space.n_states)]
    fit = fit_temperature(np.stack([world.model.distances(x) for _, x in base]),
                          np.array([s for s, _ in base]))
    for seed in range(3):
        rng = np.random.default_rng(seed)
        _, steps = episode(world, rng, n)
        ests = {k: e for k, e in all_estimators(world).items()
                if k in ("nearest", "pomdp", "pomdp_2cam")}
        ests["pomdp_softmax"] = POMDPLocalizer(world.space, world.transitions, world.model,
                                               ObservationKernel.SOFTMAX, fit.scale)
        for k, e in ests.items():
            e.reset()
            idx = np.array([e.step(a, obs).info["state_index"] for a, obs, _ in steps])
            truth = np.array([s for _, _, s in steps])
            errors[k] = errors.get(k, 0) + np.sum(idx[burn_in:] != truth[burn_in:])
            jumps[k] = jumps.get(k, 0) + teleports(world.space, idx[burn_in:])
    rate = {k: v / (3 * (n - burn_in)) for k, v in errors.items()}
    # the paper's teleportation: nearest image jumps across the map, the POMDP does not
    assert jumps["nearest"] >= 30 and jumps["pomdp"] <= jumps["nearest"] / 4
    assert jumps["pomdp_2cam"] <= jumps["nearest"] / 4
    # bad estimation rates: nearest ~0.5 here; two cameras beat it and beat one camera
    assert rate["nearest"] > 0.35
    assert rate["pomdp_2cam"] < rate["pomdp"] and rate["pomdp_2cam"] < 0.75 * rate["nearest"]
    # a softmax kernel with a fitted temperature localizes almost always
    assert rate["pomdp_softmax"] < 0.05


def test_pomdp_step_is_the_kernels(world, rng):
    est = POMDPLocalizer(world.space, world.transitions, world.model).reset()
    two = TwoCameraPOMDPLocalizer(world.space, world.transitions, world.model).reset()
    _, steps = episode(world, rng, 3)
    log_b = est.belief_.log_p
    for a, (f, side), _ in steps:
        prior = belief_predict(log_b, world.transitions.matrix(a))
        log_b = belief_update(prior, observation_inverse(world.model.distances(f)))
        est.step(a, (f, side))
        np.testing.assert_allclose(est.belief_.p, np.exp(log_b), atol=1e-12)
    # two cameras: product of the inverses, the side read off the rotated database
    b0 = two.belief_.log_p
    a, (f, side), _ = steps[0]
    d1 = world.model.distances(f)
    d2 = world.model.distances(side)[world.space.rotated(2)]
    expect = belief_update(belief_predict(b0, world.transitions.matrix(a)),
                           two_camera_log_likelihood(observation_inverse(d1), observation_inverse(d2)))
    two.step(a, (f, side))
    np.testing.assert_allclose(two.belief_.p, np.exp(expect), atol=1e-12)
    # with its own side database, the side distances are read off it directly (no rotation)
    same = TwoCameraPOMDPLocalizer(world.space, world.transitions, world.model,
                                   side_space_model=world.model).reset()
    same.step(a, (f, side))
    d2_direct = world.model.distances(side)
    expect2 = belief_update(belief_predict(b0, world.transitions.matrix(a)),
                            observation_inverse(d1) + observation_inverse(d2_direct))
    np.testing.assert_allclose(same.belief_.p, np.exp(expect2), atol=1e-12)


def test_static_neighbourhood_forces_recognition_inside(world, rng):
    start = int(rng.integers(world.space.n_states))
    _, steps = episode(world, rng, 20)
    est = StaticNeighbourhoodLocalizer(world.space, world.model).reset(prior=start)
    prev = start
    for a, obs, _ in steps:
        i = est.step(a, obs).info["state_index"]
        assert i in world.space.neighbourhood(prev)
        d = world.model.distances(obs[0])
        assert d[i] == d[world.space.neighbourhood(prev)].min()
        prev = i


def test_growing_neighbourhood_limits(world, rng):
    """threshold huge: the static method; threshold tiny: the nearest image."""
    start = int(rng.integers(world.space.n_states))
    _, steps = episode(world, rng, 25)
    runs = {}
    for name, est in (("static", StaticNeighbourhoodLocalizer(world.space, world.model)),
                      ("grow_inf", GrowingNeighbourhoodLocalizer(world.space, world.model, 1e9)),
                      ("nearest", NearestImageLocalizer(world.space, world.model)),
                      ("grow_0", GrowingNeighbourhoodLocalizer(world.space, world.model, 1e-9))):
        est.reset(prior=start)
        runs[name] = [est.step(a, obs).info["state_index"] for a, obs, _ in steps]
    assert runs["static"] == runs["grow_inf"]
    assert runs["nearest"] == runs["grow_0"]
    assert runs["static"] != runs["nearest"]


def test_pseudo_mdp_belief_follows_moves_only(world, rng):
    _, steps = episode(world, rng, 8)
    start = steps[0][2]
    est = PseudoMDPLocalizer(world.space, world.transitions, world.model, threshold=0.05)
    est.reset(prior=start)
    log_b = est.belief_.log_p
    for a, obs, truth in steps[1:]:
        e = est.step(a, obs)
        log_b = belief_predict(log_b, world.transitions.matrix(a))         # eq. 2, no images
        np.testing.assert_allclose(est.belief_.p, np.exp(log_b), atol=1e-12)
        cand = np.flatnonzero(log_b >= log_b.max() + np.log(0.05))
        d = world.model.distances(obs[0])
        assert e.info["state_index"] == cand[np.argmin(d[cand])]
    # threshold 1e-12 over a spread belief: the whole map, i.e. the nearest image
    wide = PseudoMDPLocalizer(world.space, world.transitions, world.model, threshold=1e-300)
    wide.reset()
    a, obs, _ = steps[1]
    assert wide.step(a, obs).info["state_index"] == np.argmin(world.model.distances(obs[0]))


def test_priors(world):
    est = POMDPLocalizer(world.space, world.transitions, world.model)
    s = world.space.index(1, 2, 3)
    for prior in (s, world.space.centers[s] + [0.2, -0.3, 0.1]):
        e = est.reset(prior=prior).estimate()
        assert e.info["state_index"] == s and e.info["probability"] > 0.999
    gb = GridBelief(np.log(np.arange(1, world.space.n_states + 1.0)), world.space.centers)
    assert est.reset(prior=gb).estimate().info["state_index"] == world.space.n_states - 1
    assert est.reset().belief_.p.max() == pytest.approx(1 / world.space.n_states)
    for bad in ("here", world.space.n_states, np.zeros(4), GridBelief([0.0, 0.0], [[0.], [1.]])):
        with pytest.raises(ValueError, match="prior"):
            est.reset(prior=bad)


def test_estimate_and_log_prob(world, rng):
    est = POMDPLocalizer(world.space, world.transitions, world.model).reset()
    _, steps = episode(world, rng, 10)
    for a, obs, _ in steps:
        e = est.step(a, obs)
    i = e.info["state_index"]
    np.testing.assert_allclose(e.state, world.space.centers[i])
    assert e.cov.shape == (3, 3) and e.spread == pytest.approx(np.sqrt(np.trace(e.cov)))
    cell_volume = 2 * np.pi / 8
    assert e.log_prob(e.state) == pytest.approx(np.log(e.info["probability"] / cell_volume))


def test_bad_inputs_leave_the_belief_unchanged(world, rng):
    _, steps = episode(world, rng, 2)
    good_a, good_obs, _ = steps[0]
    f = good_obs[0]
    bad_observations = {
        "shape": (f[:, :-1], "observation.forward"),
        "rgb": (np.stack([f] * 3, axis=-1), "shape"),
        "stack": (np.stack([f] * 64), r"observation\.forward: expected one grey image"),
        "nan": (np.where(np.arange(f.size).reshape(f.shape) == 5, np.nan, f), "NaN"),
        "dtype": (f.astype(np.int32), "dtype"),
        "type": ("an image", "observation"),
    }
    for name, est in all_estimators(world).items():
        est.reset()
        est.step(good_a, good_obs)
        before = est.belief_
        with pytest.raises(ValueError, match="control"):
            est.predict("backward")
        for bad, match in bad_observations.values():
            with pytest.raises(ValueError, match=match):
                est.update(bad if isinstance(bad, str) else (bad, good_obs[1]))
        assert est.belief_ is before, name
    two = TwoCameraPOMDPLocalizer(world.space, world.transitions, world.model).reset()
    before = two.belief_
    with pytest.raises(ValueError, match="two images"):
        two.update(f)
    with pytest.raises(ValueError, match="observation.side"):
        two.update((f, f[:-1]))
    assert two.belief_ is before


def test_bad_parameters_raise_at_reset(world):
    w = world
    for est, match in ((POMDPLocalizer(w.space, w.transitions, w.model, ObservationKernel.SOFTMAX), "kernel_scale"),
                       (POMDPLocalizer(w.space, w.transitions, w.model, "inverse"), "kernel"),
                       (GrowingNeighbourhoodLocalizer(w.space, w.model, -1.0), "threshold"),
                       (PseudoMDPLocalizer(w.space, w.transitions, w.model, 2.0), "threshold"),
                       (TwoCameraPOMDPLocalizer(w.space, w.transitions, w.model, side_heading_offset=1.5), "side_heading_offset"),
                       (NearestImageLocalizer(w.space, "model"), "space_model")):
        with pytest.raises(ValueError, match=match):
            est.reset()


def test_conformance_suite(world, rng):
    testing = pytest.importorskip("probrob.testing")
    _, steps = episode(world, rng, 6)
    f = steps[0][1][0]
    ep = testing.CheckEpisode(
        controls=[a for a, _, _ in steps],
        observations=[obs if t != 2 else None for t, (_, obs, _) in enumerate(steps)],
        bad_controls=["backward", 3, None],
        bad_observations=[f[:, :-1], np.full(f.shape, np.nan, np.float32), "image"])
    for name, est in all_estimators(world).items():
        testing.check_estimator(est, ep)
    known = testing.CheckEpisode(controls=ep.controls, observations=ep.observations,
                                 prior=steps[0][2])
    for name in ("static", "growing", "pseudo_mdp"):
        testing.check_estimator(all_estimators(world)[name], known)


def test_kidnap_probability_mixes_a_uniform_belief_into_the_prediction(world, rng):
    from probrob.localization.kernels import mix_uniform

    lb = np.log(np.array([0.7, 0.2, 0.1, 0.0]) + 1e-300)
    np.testing.assert_allclose(np.exp(mix_uniform(lb, 0.2)), 0.8 * np.exp(lb) + 0.05)
    np.testing.assert_array_equal(mix_uniform(lb, 0.0), lb)
    _, steps = episode(world, rng, 12)
    kidnapped = POMDPLocalizer(world.space, world.transitions, world.model, kidnap_probability=0.05)
    paper = POMDPLocalizer(world.space, world.transitions, world.model)
    start = steps[0][2]
    for est in (kidnapped, paper):
        est.reset(prior=start)
        est.predict(steps[1][0])
    n = world.space.n_states
    assert np.exp(kidnapped.belief_.log_p).min() >= 0.05 / n * (1 - 1e-9)       # no state below eps / n
    assert np.exp(paper.belief_.log_p).min() < 1e-9
    np.testing.assert_allclose(np.exp(kidnapped.belief_.log_p),
                               0.95 * np.exp(paper.belief_.log_p) + 0.05 / n, rtol=1e-9)
    for bad in (-0.1, 1.0, "0.1", True):
        with pytest.raises(ValueError, match="kidnap_probability"):
            POMDPLocalizer(world.space, world.transitions, world.model, kidnap_probability=bad).reset()


def test_kidnap_on_surprise_mixes_only_when_the_belief_explains_the_image_worse_than_uniform(world, rng):
    _, steps = episode(world, rng, 3)
    start, (a, obs, s1) = steps[0][2], steps[1]
    base = [(s, world.observe(s, np.random.default_rng(99))) for s in range(world.space.n_states)]
    fit = fit_temperature(np.stack([world.model.distances(x) for _, x in base]),
                          np.array([s for s, _ in base]))
    args = (world.space, world.transitions, world.model, ObservationKernel.SOFTMAX, fit.scale)
    paper = POMDPLocalizer(*args)
    always = POMDPLocalizer(*args, kidnap_probability=0.05)
    surprise = POMDPLocalizer(*args, kidnap_probability=0.05, kidnap_on_surprise=True)
    for est in (paper, always, surprise):
        est.reset(prior=start)
        est.step(a, obs)                                   # where the moves say: no surprise
    np.testing.assert_array_equal(surprise.belief_.log_p, paper.belief_.log_p)
    assert not np.allclose(always.belief_.log_p, paper.belief_.log_p)
    far = int(np.argmax(world.space.rows_of != world.space.rows_of[s1]))   # carried away
    image = (world.observe(far, rng), world.observe(int(world.space.rotated(2)[far]), rng))
    for est in (paper, surprise):
        est.step(a, image)
    assert surprise.belief_.log_p[far] > paper.belief_.log_p[far] + 5
    with pytest.raises(ValueError, match="kidnap_on_surprise"):
        POMDPLocalizer(*args, kidnap_on_surprise="yes").reset()
