"""Next-best-view on the RBPF belief: entropies of known distributions, the batched expected
entropy against a per-hypothesis loop through the filter's kernels, views with a known best
answer, determinism and a filter left untouched."""

import types

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.stats import entropy as scipy_entropy
from scipy.stats import multivariate_normal

from probrob.tracking import (CameraMotion, Codebook, MultiViewRBPF, PCAEncoder, RBPFBelief,
                              RotationGrid, TranslationPrior, build_codebook)
from probrob.tracking import kernels as K
from probrob.tracking.entropy import belief_entropy, histogram_entropy, translation_entropy
from probrob.tracking.expected_entropy import (ObservationModel, embedding_noise_from_codes,
                                               expected_entropy, marginal_support,
                                               posterior_entropies, predicted_similarities,
                                               sample_hypotheses, translation_bandwidth)
from probrob.tracking.nbv import (FixedMovePolicy, NextBestView, RandomMovePolicy, StayPolicy,
                                  ViewCandidate, ViewChoice, change_frame, clone_filter)
from probrob.testing import CheckBeliefs, check_policy
from probrob.tracking.codebook import inplane_crops
from probrob.tracking.synthetic import approach_sequence, codebook_crops, look_at, molecule

GRID = RotationGrid(30.0)


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def _belief(translations, histograms, log_weights=None):
    M = len(translations)
    return RBPFBelief(translations, np.zeros(M) if log_weights is None else log_weights,
                      np.asarray(histograms, np.float32), np.zeros(M, int), GRID)


def _random_codebook(rng, d=16):
    return Codebook(rng.normal(size=(GRID.n_rotations, d)), GRID, "synthetic", "fake-1")


# -- entropies -----------------------------------------------------------------------------
def test_histogram_entropy_of_uniform_and_delta_and_against_scipy(rng):
    N = GRID.n_rotations
    np.testing.assert_allclose(histogram_entropy(np.ones(N)), np.log(N), rtol=1e-12)
    delta = np.zeros(N)
    delta[17] = 3.0
    assert histogram_entropy(delta) == 0.0
    p = rng.random(50) ** 4
    np.testing.assert_allclose(histogram_entropy(p), scipy_entropy(p), rtol=1e-12)
    for bad in (np.zeros(4), [-1.0, 2.0], [np.nan, 1.0], []):
        with pytest.raises(ValueError, match="p:"):
            histogram_entropy(bad)


def test_translation_entropy_is_the_discretised_gaussian_entropy(rng):
    t = rng.normal(size=(40, 3)) * [0.01, 0.02, 0.005] + [0, 0, 0.6]
    w = rng.random(40)
    delta = 2e-3
    cov = np.cov(t.T, aweights=w, bias=True) + np.eye(3) * delta ** 2 / 12
    expected = multivariate_normal(cov=cov).entropy() - 3 * np.log(delta)
    np.testing.assert_allclose(translation_entropy(t, w, resolution_m=delta), expected, rtol=1e-10)
    # one point: the entropy of the cube's own variance, finite
    one = translation_entropy(t[:1], resolution_m=delta)
    np.testing.assert_allclose(one, 1.5 * np.log(2 * np.pi * np.e / 12), rtol=1e-10)
    with pytest.raises(ValueError, match="weights"):
        translation_entropy(t, -w)


def test_belief_entropy_uniform_histograms_is_log_n(rng):
    t = rng.normal(size=(6, 3)) * 0.01
    b = _belief(t, np.full((6, GRID.n_rotations), 1.0 / GRID.n_rotations))
    H = belief_entropy(b)
    np.testing.assert_allclose(H.orientation, np.log(GRID.n_rotations), rtol=1e-6)
    np.testing.assert_allclose(H.translation, translation_entropy(t), rtol=1e-12)
    np.testing.assert_allclose(H.total, H.orientation + H.translation)


def test_embedding_noise_from_codes_recovers_the_noise_level(rng):
    c = rng.normal(size=(4000, 32))
    c /= np.linalg.norm(c, axis=1, keepdims=True)
    f = c + 0.05 * rng.normal(size=c.shape)
    # normalising f shrinks the noise's radial part a little: within 5 %
    np.testing.assert_allclose(embedding_noise_from_codes(f, c), 0.05, rtol=0.05)


# -- the expected entropy against a loop ----------------------------------------------------
def _loop_posterior_entropies(belief, q, g, sigma, resolution_m=1e-3):
    """Per hypothesis: the similarities particle by particle, then the filter's kernels."""
    out_r, out_t = [], []
    for s in range(q.shape[0]):
        sim = np.stack([g[s, m] * q[s] for m in range(belief.n)]).astype(np.float32)
        top = float(sim.max())
        if not top > 0:
            out_r.append(histogram_entropy(belief.marginal_histogram()))
            out_t.append(translation_entropy(belief.translations, belief.weights,
                                             resolution_m=resolution_m))
            continue
        log_lik = K.log_rotation_likelihood(sim, sigma, top).astype(np.float64)
        lik = np.exp(log_lik - log_lik.max(axis=1, keepdims=True))
        post = np.empty_like(lik)
        log_eta = np.empty(belief.n)
        for m in range(belief.n):
            num = lik[m] * belief.histograms[m]
            post[m] = num / num.sum()
            log_eta[m] = log_lik[m].max() + np.log(num.sum())
        log_w = belief.log_weights + log_eta
        w = np.exp(log_w - log_w.max())
        w /= w.sum()
        out_r.append(scipy_entropy(w @ post))
        out_t.append(translation_entropy(belief.translations, w, resolution_m=resolution_m))
    return np.array(out_r), np.array(out_t)


def test_batched_posterior_entropies_match_the_per_hypothesis_loop(rng):
    M, N = 7, GRID.n_rotations
    t = rng.normal(size=(M, 3)) * 0.02 + [0, 0, 0.5]
    h = rng.random((M, N)) ** 8
    h /= h.sum(axis=1, keepdims=True)
    belief = _belief(t, h, rng.normal(size=M))
    cb = _random_codebook(rng)
    model = ObservationModel(embedding_noise_std=0.05, crop_offset_scale=0.2)
    view = look_at([0.2, -0.1, 0.1], [0, 0, 0.5], up=[0, -1, 0])
    hyp = sample_hypotheses(belief, 9, rng)
    q, g = predicted_similarities(belief, cb, view, hyp, model, rng)
    g[4] = 0.0                                       # a hypothesis the camera cannot see
    got = posterior_entropies(belief, q, g, 0.05)
    want = _loop_posterior_entropies(belief, q, g, 0.05)
    np.testing.assert_allclose(got[0], want[0], atol=1e-4)
    np.testing.assert_allclose(got[1], want[1], atol=1e-6)
    assert got[0][4] == pytest.approx(histogram_entropy(belief.marginal_histogram()))
    assert np.ptp(got[0]) > 0.1                      # the hypotheses differ


def test_support_of_the_marginal_changes_the_expected_entropy_little(rng):
    M, N = 12, GRID.n_rotations
    t = rng.normal(size=(M, 3)) * 0.01 + [0, 0, 0.5]
    h = np.full((M, N), 1e-3 / N)
    equator = int(GRID.index(3, 0, 0))               # away from the poles' aliased bins
    for m in range(M):                               # each particle: a few peaked bins
        h[m, equator + rng.choice(40, 5, replace=False)] += rng.random(5)
    h /= h.sum(axis=1, keepdims=True)
    belief = _belief(t, h, rng.normal(size=M) * 0.5)
    J = marginal_support(belief, 0.999)
    assert 5 <= J.size < N // 4
    assert belief.marginal_histogram()[J].sum() >= 0.999
    cb, model = _random_codebook(rng), ObservationModel()
    full = expected_entropy(belief, cb, np.eye(4), model, n_hypotheses=12, rng=4)
    part = expected_entropy(belief, cb, np.eye(4), model, n_hypotheses=12, rng=4,
                            support_mass=0.999)
    np.testing.assert_allclose(part.orientation, full.orientation, atol=0.03)
    np.testing.assert_allclose(part.translation, full.translation, atol=0.01)
    assert marginal_support(belief, 1.0) is None
    with pytest.raises(ValueError, match="support"):
        posterior_entropies(belief, np.zeros((1, N)), np.zeros((1, M)), 0.05, support=[N])


def test_sample_hypotheses_follow_the_belief(rng):
    M, N = 3, GRID.n_rotations
    h = np.full((M, N), 1e-9)
    h[0, 5], h[1, 9], h[2, 11] = 1.0, 1.0, 1.0
    b = _belief(np.eye(3), h / h.sum(axis=1, keepdims=True), np.log([0.6, 0.3, 0.1]))
    hyp = sample_hypotheses(b, 4000, rng)
    np.testing.assert_array_equal(hyp.bins, np.array([5, 9, 11])[hyp.particles])
    np.testing.assert_allclose(np.bincount(hyp.particles, minlength=3) / 4000, [0.6, 0.3, 0.1],
                               atol=0.03)
    np.testing.assert_allclose(hyp.rotations, GRID.matrices(hyp.bins))
    # smoothed translations: the particles' kernel density (Scott's rule per axis)
    t = rng.normal(size=(3, 3)) * [0.01, 0.02, 0.04]
    b = _belief(t, h / h.sum(axis=1, keepdims=True), np.log([0.6, 0.3, 0.1]))
    hyp = sample_hypotheses(b, 4000, rng)
    offset = hyp.translations - t[hyp.particles]
    ess = 1 / np.sum(b.weights ** 2)
    sd = np.sqrt(np.diag(np.cov(t.T, aweights=b.weights, bias=True)))
    np.testing.assert_allclose(offset.std(axis=0), sd * ess ** (-1 / 7), rtol=0.08)
    np.testing.assert_allclose(translation_bandwidth(b), sd * ess ** (-1 / 7), rtol=1e-9)


def test_predicted_code_is_the_codebook_row_of_the_true_rotation_without_noise(rng):
    cb = _random_codebook(rng)
    k = int(GRID.index(3, 2, 4))
    h = np.full((1, GRID.n_rotations), 1e-12)
    h[0, k] = 1.0
    b = _belief([[0.0, 0.0, 0.5]], h)
    hyp = sample_hypotheses(b, 1, rng, smooth=False)
    q, g = predicted_similarities(b, cb, np.eye(4), hyp, ObservationModel(embedding_noise_std=0.0),
                                  rng)
    assert int(np.argmax(q[0])) == k and q[0, k] == pytest.approx(1.0, abs=1e-5)
    np.testing.assert_allclose(g, 1.0)


# -- known best views ------------------------------------------------------------------------
def _two_mode_problem(rng):
    """Bins k1, k2 (azimuth 0 and 180 deg at the equator) look the same from the current
    camera (equal codebook rows) and different after rolling the camera by 60 degrees."""
    e = rng.normal(size=(GRID.n_rotations, 16))
    k1, k2 = int(GRID.index(3, 0, 0)), int(GRID.index(3, 6, 0))
    e[k2] = e[k1]
    cb = Codebook(e, GRID, "synthetic", "fake-1")
    M = 10
    t = rng.normal(size=(M, 3)) * 0.001 + [0, 0, 0.5]
    h = np.full((M, GRID.n_rotations), 1e-7)
    h[:, [k1, k2]] = 0.5
    belief = _belief(t, h / h.sum(axis=1, keepdims=True))
    roll = np.eye(4)
    roll[:3, :3] = Rotation.from_euler("z", 60, degrees=True).as_matrix()
    return cb, belief, roll


def test_a_view_that_separates_two_modes_is_expected_to_remove_their_entropy(rng):
    cb, belief, roll = _two_mode_problem(rng)
    model = ObservationModel()
    same = expected_entropy(belief, cb, np.eye(4), model, n_hypotheses=16, rng=1).mean
    rolled = expected_entropy(belief, cb, roll, model, n_hypotheses=16, rng=1).mean
    assert same.orientation == pytest.approx(np.log(2), abs=0.05)
    assert rolled.orientation < 0.05
    np.testing.assert_allclose(rolled.translation, same.translation, atol=0.05)


def test_planner_picks_the_disambiguating_view(rng):
    cb, belief, roll = _two_mode_problem(rng)
    rbpf = types.SimpleNamespace(belief_=belief, codebook=cb, likelihood_sigma=0.05,
                                 crop_size_m=0.3)
    cands = [ViewCandidate("stay", np.eye(4)), ViewCandidate("roll", roll),
             ViewCandidate("stay_again", np.eye(4))]
    d = NextBestView(rbpf, cands, 16, predict=False).reset(rng=3).score(belief)
    assert d.best == 1 and d.scores[1].name == "roll"
    assert d.expected_reduction(1) > 0.6 > d.expected_reduction(0)
    # common random numbers: the two identical candidates score the same
    assert d.scores[0].expected == d.scores[2].expected


def test_a_side_view_resolves_depth_the_front_view_cannot(rng):
    """Particles spread along the optical axis with a known orientation: from the side,
    depth becomes a crop offset, so the translation entropy is expected to drop more."""
    cb = _random_codebook(rng)
    M = 25
    t = np.c_[rng.normal(size=(M, 2)) * 0.002, 0.5 + rng.normal(size=M) * 0.05]
    k = int(GRID.index(3, 1, 0))
    h = np.full((M, GRID.n_rotations), 1e-9)
    h[:, k] = 1.0
    belief = _belief(t, h / h.sum(axis=1, keepdims=True))
    side = look_at([0.5, 0.0, 0.5], [0.0, 0.0, 0.5], up=[0, -1, 0])
    model = ObservationModel()
    front = expected_entropy(belief, cb, np.eye(4), model, n_hypotheses=24, rng=2).mean
    beside = expected_entropy(belief, cb, side, model, n_hypotheses=24, rng=2).mean
    before = belief_entropy(belief)
    assert beside.translation < front.translation - 0.5
    assert front.translation < before.translation
    # the front view learns depth only from the crop's scale: insensitive to scale, it
    # learns only the (2 mm) lateral spread's little
    blind = ObservationModel(crop_zoom_scale=1e6)
    front_blind = expected_entropy(belief, cb, np.eye(4), blind, n_hypotheses=24, rng=2).mean
    np.testing.assert_allclose(front_blind.translation, before.translation, atol=0.3)
    assert front_blind.translation > front.translation + 0.3
    with pytest.raises(ValueError, match="crop_zoom_scale"):
        ObservationModel(crop_zoom_scale=0.0)


# -- with the real filter --------------------------------------------------------------------
@pytest.fixture(scope="module")
def tracked():
    grid = GRID
    crops = codebook_crops(molecule(), grid, (24, 24), crop_size_m=0.25)
    train = inplane_crops(crops, grid)[::4]
    encoder = PCAEncoder(16).fit(train, rng=0)
    cb = build_codebook(crops, grid, encoder, "molecule")
    seq = approach_sequence(molecule(), 3, rng=1)
    prior = TranslationPrior.from_detections([seq.truths[0][:3, 3]], [0.01], ("robot",))
    f = MultiViewRBPF(cb, encoder, cameras=("robot",), n_particles=15, crop_size_m=0.25)
    f.reset(prior, rng=5).update(seq.observations[0])
    f.step(seq.controls[1], seq.observations[1])
    return f


def _orbit(angle_deg, center):
    """The robot camera orbited about ``center`` (camera frame) by ``angle_deg`` about -y."""
    R = Rotation.from_euler("y", angle_deg, degrees=True).as_matrix()
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, center - R @ center
    return T


def test_scoring_leaves_the_filter_unchanged_and_is_deterministic(tracked):
    b = tracked.belief_
    state = tracked.rng_.bit_generator.state
    center = b.translation_mean()
    cands = [ViewCandidate("stay", np.eye(4))] + \
        [ViewCandidate(f"orbit{a}", _orbit(a, center)) for a in (-40, 40)]
    planner = NextBestView(tracked, cands, 6)
    d1 = planner.reset(rng=11).score(b)
    assert tracked.belief_ is b and tracked.rng_.bit_generator.state == state
    d2 = planner.reset(rng=11).score(b)
    d3 = planner.reset(rng=12).score(b)
    assert [s.expected for s in d1.scores] == [s.expected for s in d2.scores]
    assert [s.expected for s in d1.scores] != [s.expected for s in d3.scores]
    assert d1.best == int(np.argmin([s.expected.total for s in d1.scores]))
    assert d1.before == belief_entropy(b)
    for s in d1.scores:                               # an update never adds entropy on average
        assert s.expected.orientation <= s.predicted.orientation + 1e-6


def test_change_frame_equals_predicting_through_the_move(tracked):
    """Without translation noise, predicting a copy through a move is the same as predicting
    it in place and changing the frame (the planner's shortcut)."""
    move = _orbit(35.0, tracked.belief_.translation_mean())
    a, b = clone_filter(tracked), clone_filter(tracked)
    a.translation_noise_m = b.translation_noise_m = 0.0
    through = a.predict(CameraMotion(np.linalg.inv(move))).belief_
    shortcut = change_frame(b.predict(CameraMotion(np.eye(4))).belief_, np.linalg.inv(move))
    np.testing.assert_allclose(shortcut.translations, through.translations, atol=1e-12)
    np.testing.assert_allclose(shortcut.frame_left, through.frame_left, atol=1e-12)
    np.testing.assert_allclose(shortcut.frame_right, through.frame_right, atol=1e-12)
    np.testing.assert_array_equal(shortcut.histograms, through.histograms)
    np.testing.assert_allclose(shortcut.orientation().as_matrix(),
                               through.orientation().as_matrix(), atol=1e-9)


def test_planner_rejects_bad_candidates_and_beliefs(tracked):
    with pytest.raises(ValueError, match="candidates"):
        NextBestView(tracked, [], 4).reset()
    bent = np.eye(4)
    bent[0, 0] = 2.0
    with pytest.raises(ValueError, match=r"candidates\[0\].pose"):
        NextBestView(tracked, [ViewCandidate("bent", bent)], 4).reset()
    planner = NextBestView(tracked, [ViewCandidate("stay", np.eye(4))], 4).reset(rng=0)
    with pytest.raises(ValueError, match="belief"):
        planner.propose(types.SimpleNamespace())
    coarse = RotationGrid(45.0)                                     # not the codebook's grid
    other = RBPFBelief(np.zeros((3, 3)), np.zeros(3), np.full((3, coarse.n_rotations), 1.0, np.float32),
                       np.zeros(3, int), coarse)
    with pytest.raises(ValueError, match="codebook"):
        planner.propose(other)


# -- the policies ----------------------------------------------------------------------------
def _moves(tracked):
    center = tracked.belief_.translation_mean()
    return [ViewCandidate("stay", np.eye(4), {"azimuth_deg": 0.0})] + \
        [ViewCandidate(f"orbit{a}", _orbit(a, center), {"azimuth_deg": float(a)}) for a in (-40, 40, 80)]


def test_policies_pass_check_policy(tracked):
    cands = _moves(tracked)
    f = clone_filter(tracked)
    beliefs = [tracked.belief_, f.predict(CameraMotion(np.eye(4))).belief_]
    case = CheckBeliefs(beliefs, bad_beliefs=[None, np.zeros(6), beliefs[0].translations])
    for policy in (NextBestView(tracked, cands, 4), StayPolicy(cands),
                   FixedMovePolicy(cands, {"azimuth_deg": 40.0}), RandomMovePolicy(cands)):
        check_policy(policy, case)


def test_each_policy_chooses_its_move(tracked):
    cands = _moves(tracked)
    b = tracked.belief_
    planner = NextBestView(tracked, cands, 6)
    choice = planner.reset(rng=5).propose(b)
    decision = planner.reset(rng=5).score(b)
    assert isinstance(choice, ViewChoice) and choice.index == decision.best
    assert choice.candidate is cands[decision.best]
    assert [s.expected for s in choice.decision.scores] == [s.expected for s in decision.scores]
    assert StayPolicy(cands).reset().propose(b).index == 0
    assert FixedMovePolicy(cands, {"azimuth_deg": 80.0}).reset().propose(b).candidate.name == "orbit80"
    picks = {RandomMovePolicy(cands).reset(rng=s).propose(b).index for s in range(40)}
    assert picks == {1, 2, 3}                                       # every move, never "stay"
    with pytest.raises(ValueError, match="params"):
        FixedMovePolicy(cands, {"azimuth_deg": 10.0}).reset()
    with pytest.raises(ValueError, match="identity"):
        StayPolicy(cands[1:]).reset()
    with pytest.raises(ValueError, match="moves the camera"):
        RandomMovePolicy(cands[:1]).reset()
