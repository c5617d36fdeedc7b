"""The fast (in-cache) kernel path of MultiViewRBPF against the whole-array reference path,
offspring sharing their blurred parent, stage timings, and the filter's bad-input cases."""

import dataclasses

import numpy as np
import pytest

from probrob.tracking import (Codebook, MultiViewObservation, MultiViewRBPF, PCAEncoder,
                              RBPFBelief, RotationGrid, TranslationPrior, build_codebook)
from probrob.tracking import kernels as K
from probrob.tracking.rbpf import KernelPath
from probrob.tracking.codebook import inplane_crops
from probrob.tracking.synthetic import approach_sequence, codebook_crops, molecule


def _model(step_deg, crop_shape, n_components):
    grid = RotationGrid(step_deg)
    crops = codebook_crops(molecule(), grid, crop_shape, crop_size_m=0.25)
    train = inplane_crops(crops, grid)
    train = train[:: max(1, len(train) // 3000)]
    encoder = PCAEncoder(n_components).fit(train, rng=0)
    return build_codebook(crops, grid, encoder, "molecule"), encoder


CODEBOOK, ENCODER = _model(15.0, (24, 24), 24)
SEQ = approach_sequence(molecule(), 6, rng=2, odometry_std_m=0.002)
PRIOR = TranslationPrior.from_detections([SEQ.truths[0][:3, 3] + [0.01, 0, 0]], [0.015],
                                         ("robot",))


def _run(path, cameras=None, n=40):
    f = MultiViewRBPF(CODEBOOK, ENCODER, cameras=cameras, n_particles=n, crop_size_m=0.25,
                      kernel_path=path).reset(PRIOR, rng=5)
    out = []
    for control, obs in zip(SEQ.controls, SEQ.observations):
        e = f.step(control, obs)
        out.append((e.state, f.belief_.histograms.copy(), f.belief_.log_weights.copy(),
                    e.info.get("fusion_case")))
    return out


@pytest.mark.parametrize("cameras", [None, ("robot",)])
def test_fast_path_equals_whole_array_reference_on_a_seeded_episode(cameras):
    """Same seed, same episode: the two kernel paths give the same filter to float32
    rounding (histograms 1e-6 relative to their peak, log-weights 1e-4, states 1e-6)."""
    fast, ref = _run(KernelPath.IN_CACHE, cameras), _run(KernelPath.WHOLE_ARRAY, cameras)
    for (s1, h1, w1, c1), (s2, h2, w2, c2) in zip(fast, ref):
        np.testing.assert_allclose(h1, h2, rtol=0, atol=1e-6 * h2.max())
        np.testing.assert_allclose(w1, w2, atol=1e-4)
        np.testing.assert_allclose(s1, s2, atol=1e-6)
        assert c1 == c2


def test_offspring_share_their_parents_blurred_histogram():
    f = MultiViewRBPF(CODEBOOK, ENCODER, n_particles=30, crop_size_m=0.25).reset(PRIOR, rng=1)
    f.step(SEQ.controls[0], SEQ.observations[0])
    before = f.belief_
    parents = K.resample_by_marginals(before.weights, np.random.default_rng(7))
    got = f._engine.blur_offspring(before.histograms, parents)
    want = K.blur_histograms(before.histograms[parents], f._engine.kernel, CODEBOOK.grid.shape,
                             floor=f.histogram_floor, method=K.BlurMethod.NDIMAGE)
    np.testing.assert_allclose(got, want, rtol=2e-5, atol=1e-10)
    shuffled = parents[::-1].copy()                          # offspring not sorted by parent
    np.testing.assert_allclose(f._engine.blur_offspring(before.histograms, shuffled), want[::-1],
                               rtol=2e-5, atol=1e-10)
    for p in np.unique(parents):
        rows = got[parents == p]
        np.testing.assert_array_equal(rows, np.broadcast_to(rows[0], rows.shape))


def test_stage_timings_are_recorded():
    f = MultiViewRBPF(CODEBOOK, ENCODER, n_particles=20, crop_size_m=0.25).reset(PRIOR, rng=1)
    f.step(SEQ.controls[0], SEQ.observations[0])
    f.step(SEQ.controls[1], SEQ.observations[1])
    assert {"resample_ms", "blur_ms", "crop_encode_ms", "lookup_ms", "scoring_ms",
            "update_ms", "expectation_ms"} <= set(f.timings_)
    assert all(v >= 0 for v in f.timings_.values())
    with pytest.raises(ValueError, match="kernel_path"):
        MultiViewRBPF(CODEBOOK, ENCODER, kernel_path="fast").reset(PRIOR, rng=0)


def test_cached_marginal_equals_the_weighted_sum():
    f = MultiViewRBPF(CODEBOOK, ENCODER, n_particles=20, crop_size_m=0.25).reset(PRIOR, rng=1)
    f.step(SEQ.controls[0], SEQ.observations[0])
    b = f.belief_
    want = (b.weights[:, None] * b.histograms.astype(np.float64)).sum(axis=0)
    np.testing.assert_allclose(b.marginal_histogram(), want / want.sum(), rtol=1e-5, atol=1e-12)
    fresh = RBPFBelief(b.translations, b.log_weights, b.histograms, b.origins, b.grid)
    np.testing.assert_allclose(fresh.marginal_histogram(), b.marginal_histogram(), rtol=1e-5)
    with pytest.raises(ValueError):
        b.marginal_histogram()[0] = 1.0                      # read-only: shared by callers


def test_nan_weights_name_the_argument():
    b = MultiViewRBPF(CODEBOOK, ENCODER, n_particles=10).reset(PRIOR, rng=0).belief_
    bad = b.log_weights.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match="log_weights"):
        RBPFBelief(b.translations, bad, b.histograms, b.origins, b.grid)


class _NaNEncoder:
    fingerprint = ENCODER.fingerprint
    crop_shape = ENCODER.crop_shape

    def encode(self, crops):
        z = ENCODER.encode(crops)
        z[0, 0] = np.nan
        return z


def test_nan_similarities_are_a_clear_error_and_change_nothing():
    f = MultiViewRBPF(CODEBOOK, _NaNEncoder(), n_particles=10, crop_size_m=0.25)
    f.reset(PRIOR, rng=0)
    before = f.belief_
    with pytest.raises(ValueError, match="codes|NaN"):
        f.update(SEQ.observations[0])
    assert f.belief_ is before


@pytest.mark.parametrize("path", list(KernelPath))
def test_unseen_object_is_predict_only_on_both_paths(path):
    f = MultiViewRBPF(CODEBOOK, ENCODER, n_particles=20, crop_size_m=0.25,
                      kernel_path=path).reset(PRIOR, rng=0)
    f.step(SEQ.controls[0], SEQ.observations[0])
    hidden = MultiViewObservation(tuple(dataclasses.replace(v, sees_object=False)
                                        for v in SEQ.observations[1].views))
    before = f.belief_
    e = f.step(SEQ.controls[1], hidden)
    assert e.info["observed"] is False and e.info["cameras_used"] == ()
    np.testing.assert_array_equal(f.belief_.log_weights, np.full(20, -np.log(20)))
    assert not np.shares_memory(f.belief_.histograms, before.histograms)


def test_blur_wider_than_the_grid_is_refused_at_reset():
    with pytest.raises(ValueError, match="rotation_noise_bins"):
        MultiViewRBPF(CODEBOOK, ENCODER, rotation_noise_bins=40.0).reset(PRIOR, rng=0)


def test_recycled_arrays_never_change_a_belief_someone_holds():
    f = MultiViewRBPF(CODEBOOK, ENCODER, n_particles=20, crop_size_m=0.25).reset(PRIOR, rng=3)
    held, copies = [], []
    for k, (control, obs) in enumerate(zip(SEQ.controls, SEQ.observations)):
        e = f.step(control, obs)
        if k % 2 == 0:                                       # keep every other estimate
            held.append(e)
            copies.append(e.belief.histograms.copy())
    for e, c in zip(held, copies):
        np.testing.assert_array_equal(e.belief.histograms, c)
    view = f.belief_.histograms[3]                           # a view keeps its base alive
    before = view.copy()
    for control, obs in zip(SEQ.controls[:3], SEQ.observations[:3]):
        f.step(control, obs)
    np.testing.assert_array_equal(view, before)
    assert len(f._engine._pool) <= 4
