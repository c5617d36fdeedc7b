"""MultiViewRBPF: conformance, bad input, predict-only frames, convergence on a synthetic
approach (multi-view vs single-view through the same code path)."""

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.core import LikelihoodUnderflowError
from probrob.testing import CheckEpisode, parametrize_with_checks
from probrob.tracking import (CameraMotion, MultiViewObservation, MultiViewRBPF,
                              PCAEncoder, RotationGrid, TranslationPrior, build_codebook)
from probrob.tracking.codebook import inplane_crops
from probrob.tracking.synthetic import approach_sequence, codebook_crops, molecule


def _model(step_deg, crop_shape, n_components):
    grid = RotationGrid(step_deg)
    crops = codebook_crops(molecule(), grid, crop_shape, crop_size_m=0.25)
    train = inplane_crops(crops, grid)
    train = train[:: max(1, len(train) // 3000)]
    encoder = PCAEncoder(n_components).fit(train, rng=0)
    return build_codebook(crops, grid, encoder, "molecule"), encoder


CODEBOOK30, ENCODER30 = _model(30.0, (24, 24), 16)
SEQ = approach_sequence(molecule(), 6, rng=1, odometry_std_m=0.002)
PRIOR = TranslationPrior.from_detections([SEQ.truths[0][:3, 3] + [0.01, 0, 0]], [0.01],
                                         ("robot",))


def _episode() -> CheckEpisode:
    obs = list(SEQ.observations)
    obs[2] = None                                                   # no measurement
    hidden = tuple(dataclasses.replace(v, sees_object=False) for v in obs[4].views)
    obs[4] = MultiViewObservation(hidden)                           # nobody sees the object
    view = SEQ.observations[0].views[0]
    bent = np.eye(4)
    bent[0, 0] = 2.0
    return CheckEpisode(
        controls=list(SEQ.controls), observations=obs, prior=PRIOR,
        bad_controls=[np.full((4, 4), np.nan), "forward", np.diag([1.0, 1.0, 2.0, 1.0]),
                      CameraMotion(np.eye(4), object_motion=bent)],
        bad_observations=["frame", np.zeros(3),
                          MultiViewObservation((dataclasses.replace(view, intrinsics=None),)),
                          MultiViewObservation((dataclasses.replace(view, pose=None),)),
                          MultiViewObservation((dataclasses.replace(view, pose=bent),)),
                          MultiViewObservation((dataclasses.replace(view, image=view.image * np.nan),)),
                          MultiViewObservation((dataclasses.replace(view, image=view.image.T),)),
                          MultiViewObservation(())])


ESTIMATORS = [MultiViewRBPF(CODEBOOK30, ENCODER30, n_particles=30, crop_size_m=0.25),
              MultiViewRBPF(CODEBOOK30, ENCODER30, cameras=("robot",), n_particles=30,
                            crop_size_m=0.25)]


@parametrize_with_checks([(est, _episode()) for est in ESTIMATORS])
def test_multiview_rbpf_conforms(estimator, check):
    check(estimator)


def test_frame_without_the_object_is_predict_only():
    f = MultiViewRBPF(CODEBOOK30, ENCODER30, n_particles=30, crop_size_m=0.25)
    f.reset(PRIOR, rng=0)
    f.step(SEQ.controls[0], SEQ.observations[0])
    before = f.belief_
    hidden = MultiViewObservation(tuple(dataclasses.replace(v, sees_object=False)
                                        for v in SEQ.observations[1].views))
    e = f.update(hidden).estimate()
    assert e.info["observed"] is False and e.info["cameras_used"] == ()
    np.testing.assert_array_equal(f.belief_.histograms, before.histograms)
    np.testing.assert_array_equal(f.belief_.log_weights, before.log_weights)
    # the single-view baseline ignores external views: robot hidden -> predict only
    g = MultiViewRBPF(CODEBOOK30, ENCODER30, cameras=("robot",), n_particles=30,
                      crop_size_m=0.25)
    g.reset(PRIOR, rng=0)
    robot_hidden = (dataclasses.replace(SEQ.observations[0].views[0], sees_object=False),
                    SEQ.observations[0].views[1])
    assert g.update(MultiViewObservation(robot_hidden)).estimate().info["observed"] is False
    assert f.update(MultiViewObservation(robot_hidden)).estimate().info["cameras_used"] == (
        "external_1",)


def test_bad_parameters_and_mismatched_codebook():
    with pytest.raises(ValueError, match="n_particles"):
        MultiViewRBPF(CODEBOOK30, ENCODER30, n_particles=2).reset(PRIOR, rng=0)
    other = PCAEncoder(8).fit(np.random.default_rng(0).uniform(size=(40, 24, 24)), rng=0)
    with pytest.raises(ValueError, match="encoder"):
        MultiViewRBPF(CODEBOOK30, other).reset(PRIOR, rng=0)
    with pytest.raises(ValueError, match="prior"):
        MultiViewRBPF(CODEBOOK30, ENCODER30).reset("somewhere", rng=0)
    with pytest.raises(ValueError, match="covs"):
        MultiViewRBPF(CODEBOOK30, ENCODER30).reset(
            TranslationPrior([[0, 0, 1.0]], -np.eye(3)[None]), rng=0)


def test_initialisation_is_a_mixture_one_component_per_camera():
    prior = TranslationPrior.from_detections([[0, 0, 0.8], [0.1, 0, 0.9]], [0.005, 0.005],
                                             ("robot", "external_1"))
    f = MultiViewRBPF(CODEBOOK30, ENCODER30, n_particles=40).reset(prior, rng=3)
    b = f.belief_
    assert b.origin_names == ("robot", "external_1")
    assert np.bincount(b.origins).tolist() == [20, 20]
    np.testing.assert_allclose(b.translations[b.origins == 1].mean(0), [0.1, 0, 0.9], atol=4e-3)
    np.testing.assert_allclose(b.histograms.sum(1), 1.0, rtol=1e-5)   # uniform orientations


def test_belief_log_prob_of_true_orientation():
    f = MultiViewRBPF(CODEBOOK30, ENCODER30, n_particles=30, crop_size_m=0.25)
    f.reset(PRIOR, rng=0)
    truth = Rotation.from_matrix(SEQ.truths[0][:3, :3])
    assert f.belief_.orientation_log_prob(truth) == pytest.approx(0.0, abs=1e-4)  # uniform
    f.step(SEQ.controls[0], SEQ.observations[0])
    assert f.belief_.orientation_log_prob(truth) > 0.5                # better than uniform


def _errors(filter_, seq):
    out = []
    for k in range(len(seq.controls)):
        e = filter_.step(seq.controls[k], seq.observations[k])
        T = seq.truths[k]
        out.append((np.linalg.norm(e.state[:3] - T[:3, 3]),
                    np.rad2deg((Rotation.from_rotvec(np.array(e.state[3:])).inv()
                                * Rotation.from_matrix(T[:3, :3])).magnitude())))
    return np.array(out)


def test_rbpf_converges_on_a_synthetic_approach():
    """From a 2 cm prior both converge; the external camera makes it converge at once (the
    paper's faster convergence), the robot camera alone takes a few steps."""
    codebook, encoder = _model(10.0, (32, 32), 48)
    seq = approach_sequence(molecule(), 8, rng=0)
    prior = TranslationPrior.from_detections([seq.truths[0][:3, 3] + [0.02, 0, 0]], [0.02],
                                             ("robot",))
    kw = dict(n_particles=100, crop_size_m=0.25, translation_noise_m=0.003)
    multi = _errors(MultiViewRBPF(codebook, encoder, **kw).reset(prior, rng=0), seq)
    single = _errors(MultiViewRBPF(codebook, encoder, cameras=("robot",), **kw)
                     .reset(prior, rng=0), seq)
    assert np.all(multi[:, 0] < 0.01) and np.all(multi[:, 1] < 15.0)   # 1 cm, 15 deg
    assert np.all(single[-3:, 0] < 0.02) and np.all(single[-3:, 1] < 15.0)
    assert single[0, 1] > 45.0                              # one view: not yet at step 0
    assert multi[:, 1].mean() < single[:, 1].mean()


class _ConstantEncoder:
    """Every crop has the same embedding: a codebook pointing the other way never matches."""

    fingerprint = "constant-1"
    crop_shape = (24, 24)

    def encode(self, crops):
        return np.tile(np.array([[1.0, 0.0, 0.0]], np.float32), (len(crops), 1))


def test_all_zero_likelihood_is_a_typed_error_without_widening_and_changes_nothing():
    grid = RotationGrid(30.0)
    book = np.tile([[-1.0, 0.0, 0.0]], (grid.n_rotations, 1))
    from probrob.tracking import Codebook
    f = MultiViewRBPF(Codebook(book, grid, "molecule", "constant-1"), _ConstantEncoder(),
                      n_particles=10, crop_size_m=0.25, underflow_widening=None)
    f.reset(PRIOR, rng=0)
    before = f.belief_
    with pytest.raises(LikelihoodUnderflowError, match="best cosine similarity"):
        f.update(SEQ.observations[0])
    assert f.belief_ is before and f.n_skipped_ == 0
    skipping = MultiViewRBPF(f.codebook, f.encoder, n_particles=10, crop_size_m=0.25)
    skipping.reset(PRIOR, rng=0)
    before = skipping.belief_
    info = skipping.update(SEQ.observations[0]).estimate().info   # widening cannot help:
    assert skipping.belief_ is before                             # skipped, counted
    assert (info["widened_updates"], info["skipped_updates"]) == (0, 1)


def test_external_chain_matches_robot_chain_when_poses_agree():
    """Particles from an external camera propagated through its chain land where the robot
    camera's chain puts them when the poses are consistent (same seed, same draws)."""
    prior = TranslationPrior.from_detections([[0, 0, 0.8], [0.02, 0, 0.8]], [0.005, 0.005],
                                             ("robot", "external_1"))
    from probrob.core.se3 import make_transform
    T_w_ce = make_transform(Rotation.from_rotvec([0.3, -0.2, 0.1]), [0.5, 0.4, 0.3])
    T_w_cr0 = make_transform(None, [0, 0, 0])
    T_w_cr1 = make_transform(Rotation.from_rotvec([0, 0.05, 0]), [0.02, 0, 0.03])
    inv = np.linalg.inv
    motion = inv(T_w_cr1) @ T_w_cr0
    plain = MultiViewRBPF(CODEBOOK30, ENCODER30, n_particles=20).reset(prior, rng=4)
    chained = MultiViewRBPF(CODEBOOK30, ENCODER30, n_particles=20).reset(prior, rng=4)
    plain.predict(CameraMotion(motion))
    chained.predict(CameraMotion(motion, external_poses={
        "external_1": (inv(T_w_cr0) @ T_w_ce, inv(T_w_cr1) @ T_w_ce)}))
    np.testing.assert_allclose(chained.belief_.translations, plain.belief_.translations,
                               atol=1e-12)
    assert set(chained.belief_.origins.tolist()) == {0, 1}


def test_package_is_pure():
    import subprocess
    import sys
    code = ("import sys, probrob.tracking, probrob.tracking.bench; "
            "print('pybullet' in sys.modules or 'matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_prior_from_pixel_detections_back_projects_into_the_robot_frame():
    from probrob.geometry.camera import project
    views = SEQ.observations[0].views
    truth = SEQ.truths[0][:3, 3]
    detections = {}
    for v in views:
        T_c_cr = np.linalg.inv(v.pose)
        t_c = T_c_cr[:3, :3] @ truth + T_c_cr[:3, 3]
        u, w = project(v.intrinsics, t_c)[0]
        detections[v.name] = (u, w, t_c[2])
    prior = TranslationPrior.from_pixels(views, detections)
    assert prior.names == ("robot", "external_1")
    np.testing.assert_allclose(prior.means, [truth, truth], atol=1e-5)
    f = MultiViewRBPF(CODEBOOK30, ENCODER30, n_particles=20).reset(prior, rng=0)
    assert np.bincount(f.belief_.origins).tolist() == [10, 10]
    with pytest.raises(ValueError, match="detection"):
        TranslationPrior.from_pixels(views, {})


def test_small_camera_rotations_accumulate_in_the_histograms():
    """Ten rotations of 0.3 bin each move the orientation belief by 3 bins (they are kept as
    pending motion until they reach half a bin, not rounded away)."""
    from probrob.tracking import RBPFBelief
    grid = CODEBOOK30.grid
    f = MultiViewRBPF(CODEBOOK30, ENCODER30, n_particles=10, translation_noise_m=0.0,
                      rotation_noise_bins=0.3).reset(PRIOR, rng=0)
    k0 = int(grid.index(3, 2, 5))
    h = np.full((10, grid.n_rotations), 1e-6, np.float32)
    h[:, k0] = 1.0
    h /= h.sum(1, keepdims=True)
    b = f.belief_
    f.belief_ = RBPFBelief(b.translations, b.log_weights, h, b.origins, grid, b.origin_names)
    step = Rotation.from_rotvec([0.0, 0.3 * grid.step_rad, 0.0])
    motion = np.eye(4)
    motion[:3, :3] = step.as_matrix()
    for _ in range(10):
        f.predict(CameraMotion(motion))
    expected = Rotation.from_rotvec([0.0, 3.0 * grid.step_rad, 0.0]) * grid.rotations(k0)
    err = (f.belief_.orientation().inv() * expected).magnitude()
    assert np.rad2deg(err) < 0.75 * grid.step_deg


def test_sharp_likelihood_does_not_underflow():
    """With a sharp kernel the product over cameras underflows float32 unless each particle's
    row is scaled by its best bin first (this raised "all-zero likelihood" before)."""
    kw = dict(n_particles=30, crop_size_m=0.25)
    sharp = MultiViewRBPF(CODEBOOK30, ENCODER30, likelihood_sigma=0.005, **kw).reset(PRIOR, rng=0)
    sharp.step(SEQ.controls[0], SEQ.observations[0])
    assert np.all(np.isfinite(sharp.belief_.log_weights)) and sharp.belief_.is_normalized()


def test_work_does_not_grow_with_the_control_magnitude():
    """The filter's arrays are (n_particles, n_rotations) and (n_particles, crop): a robot
    motion of 1e9 m (crops of less than a pixel) allocates no more than a 1 cm one."""
    import tracemalloc

    def peak_bytes(translation_m):
        f = MultiViewRBPF(CODEBOOK30, ENCODER30, n_particles=30, crop_size_m=0.25)
        f.reset(PRIOR, rng=0)
        motion = np.eye(4)
        motion[0, 3] = translation_m
        tracemalloc.start()
        e = f.step(CameraMotion(motion), SEQ.observations[0])
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert np.all(np.isfinite(e.state)) and f.belief_.is_normalized()
        return peak

    peak_bytes(0.01)                                              # caches, imports
    assert peak_bytes(1e9) < 1.5 * peak_bytes(0.01) + 1e6


def test_a_transposed_view_is_refused_naming_the_shape():
    """The crops are cut about pi(K t): a 160 x 120 image for a camera whose principal point
    (79.5, 59.5) makes it 120 x 160 would be cropped in the wrong places."""
    f = MultiViewRBPF(CODEBOOK30, ENCODER30, n_particles=30, crop_size_m=0.25).reset(PRIOR, rng=0)
    before = f.belief_
    views = SEQ.observations[0].views
    turned = MultiViewObservation((views[0], dataclasses.replace(views[1], image=views[1].image.T)))
    with pytest.raises(ValueError, match=r"views\[1\]\.image: expected an image of about 120 x "
                                         r"160 pixels .*transposed"):
        f.update(turned)
    assert f.belief_ is before
