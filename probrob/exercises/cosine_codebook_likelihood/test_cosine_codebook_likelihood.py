"""Grading tests of the cosine_codebook_likelihood exercise.

Run by ``probrob exercise check cosine_codebook_likelihood DIR`` (the student's
``DIR/cosine_codebook_likelihood.py``) and by CI on the reference. ``exercise_impl`` is the
student's (or the library's) ``rotation_likelihood``; its two companions,
``cosine_similarity`` and ``observation_likelihood``, are taken from the same module (for
the reference: :mod:`probrob.tracking.kernels`). Each is held to its formula written out
here, to probrob's kernel, to scipy's cosine distance and to a synthetic object whose true
orientation and position are known.
"""


import numpy as np
import pytest
from scipy.spatial.distance import cdist
from scipy.spatial.transform import Rotation

from probrob.tracking import PCAEncoder, RotationGrid, build_codebook, rotate_crop
from probrob.tracking import kernels as library
from probrob.tracking.crops import crop_at, crop_boxes
from probrob.tracking.synthetic import codebook_crops, intrinsics, molecule, render

SIGMA = 0.05


@pytest.fixture
def rotation_likelihood(exercise_impl):
    return exercise_impl


@pytest.fixture
def cosine_similarity(exercise_companion):
    return exercise_companion("cosine_similarity")


@pytest.fixture
def observation_likelihood(exercise_companion):
    return exercise_companion("observation_likelihood")


@pytest.fixture
def rng():
    return np.random.default_rng(20220523)


GRID = RotationGrid(30.0)
CROP = (24, 24)
CROP_SIZE_M = 0.3


@pytest.fixture(scope="module")
def model():
    """A PCA codebook of the synthetic molecule on the 30 degree grid (1,008 rotations)."""
    crops = codebook_crops(molecule(), GRID, CROP, crop_size_m=CROP_SIZE_M)
    angles = GRID.crop_angle_deg(np.arange(GRID.n_inplane))
    train = np.stack([rotate_crop(c, a) for c in crops for a in angles])
    encoder = PCAEncoder(16).fit(train, rng=0)
    return build_codebook(crops, GRID, encoder, "molecule"), encoder


def _scene(R_co, distance=0.6, shape=(120, 160)):
    K = intrinsics(shape[1], shape[0])
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R_co, (0.0, 0.0, distance)
    return render(molecule(), T, K, shape), K, T[:3, 3]


def _codes(encoder, image, K, points):
    centers, sides = crop_boxes(K, np.asarray(points, float), CROP_SIZE_M)
    return encoder.encode(crop_at(image, centers, sides, CROP))


# -- 1. cosine similarity ---------------------------------------------------------------------
def test_cosine_similarity_matches_loop_and_scipy(cosine_similarity, rng):
    f = rng.normal(size=(7, 12))
    c = rng.normal(size=(40, 12))
    s = np.asarray(cosine_similarity(f, c))
    assert s.shape == (7, 40), f"expected shape (M, N) = (7, 40), got {s.shape}"
    loop = np.array([[fm @ cj / (np.linalg.norm(fm) * np.linalg.norm(cj)) for cj in c]
                     for fm in f])
    np.testing.assert_allclose(s, loop, atol=1e-5)
    np.testing.assert_allclose(s, 1.0 - cdist(f, c, "cosine"), atol=1e-5)
    np.testing.assert_allclose(s, library.cosine_similarity(f, c), atol=1e-5)


def test_cosine_similarity_scale_invariant_and_bounded(cosine_similarity, rng):
    f = rng.normal(size=(5, 8))
    c = rng.normal(size=(30, 8))
    s = np.asarray(cosine_similarity(f, c))
    scaled = np.asarray(cosine_similarity(f * rng.uniform(0.1, 10, (5, 1)),
                                          c * rng.uniform(0.1, 10, (30, 1))))
    np.testing.assert_allclose(scaled, s, atol=1e-5)
    assert np.all(np.abs(s) <= 1 + 1e-5), "a cosine similarity lies in [-1, 1]"
    same = np.asarray(cosine_similarity(3.0 * c[4], c))
    assert same.shape == (1, 30), "a 1-D code is one particle: shape (1, N)"
    np.testing.assert_allclose(same[0, 4], 1.0, atol=1e-5)
    assert int(np.argmax(same)) == 4


def test_cosine_similarity_bad_input(cosine_similarity, rng):
    f, c = rng.normal(size=(3, 6)), rng.normal(size=(10, 6))
    f0 = f.copy()
    f0[1] = 0.0
    with pytest.raises(ValueError):
        cosine_similarity(f0, c)                      # a code of length 0
    with pytest.raises(ValueError):
        cosine_similarity(f, rng.normal(size=(10, 5)))  # widths differ


# -- 2. the mapping Phi -----------------------------------------------------------------------
def test_rotation_likelihood_formula(rotation_likelihood, rng):
    s = rng.uniform(-0.2, 0.95, size=(6, 50)).astype(np.float32)
    lik = np.asarray(rotation_likelihood(s, SIGMA))
    assert lik.shape == s.shape and lik.dtype == np.float32
    top = s.max()
    expected = np.exp(-(s.astype(np.float64) / top - 1.0) ** 2 / (2 * SIGMA ** 2))
    np.testing.assert_allclose(lik, expected, rtol=1e-4, atol=1e-30)
    np.testing.assert_allclose(lik, library.rotation_likelihood(s, SIGMA), rtol=1e-4,
                               atol=1e-30)


def test_rotation_likelihood_peak_and_monotone(rotation_likelihood, rng):
    s = np.sort(rng.uniform(0.3, 0.9, size=(1, 200))).astype(np.float32)
    lik = np.asarray(rotation_likelihood(s, 0.2))
    np.testing.assert_allclose(lik.max(), 1.0, atol=1e-6)
    assert int(np.argmax(lik)) == 199, "the best similarity of the frame gets likelihood 1"
    assert np.all(np.diff(lik[0]) >= -1e-7), "the likelihood grows with the similarity"
    wide, narrow = rotation_likelihood(s, 0.4), rotation_likelihood(s, 0.1)
    assert np.all(np.asarray(wide) >= np.asarray(narrow) - 1e-7), "a wider kernel forgives more"


def test_rotation_likelihood_given_s_max(rotation_likelihood, rng):
    s = rng.uniform(0.0, 0.6, size=(4, 30)).astype(np.float32)
    lik = np.asarray(rotation_likelihood(s, 0.1, 0.8))
    expected = np.exp(-(s.astype(np.float64) / 0.8 - 1.0) ** 2 / (2 * 0.1 ** 2))
    np.testing.assert_allclose(lik, expected, rtol=1e-4, atol=1e-30)
    assert lik.max() < 1.0 - 1e-3, "with s_max above every similarity nothing reaches 1"
    np.testing.assert_allclose(lik, library.rotation_likelihood(s, 0.1, 0.8), rtol=1e-4,
                               atol=1e-30)


def test_rotation_likelihood_bad_input_and_no_side_effects(rotation_likelihood, rng):
    s = rng.uniform(0.1, 0.9, size=(3, 10)).astype(np.float32)
    s0 = s.copy()
    rotation_likelihood(s, SIGMA)
    np.testing.assert_array_equal(s, s0, err_msg="the similarities were changed in place")
    for sigma in (0.0, -0.1, np.nan, np.inf):
        with pytest.raises(ValueError):
            rotation_likelihood(s, sigma)
    with pytest.raises(ValueError):
        rotation_likelihood(-s, SIGMA)                # every crop orthogonal or opposite
    with pytest.raises(ValueError):
        rotation_likelihood(s, SIGMA, 0.0)


# -- 3. the sum over the codebook ---------------------------------------------------------------
def test_observation_likelihood_sums(observation_likelihood, rng):
    lik = rng.random((8, 300)).astype(np.float32)
    h = rng.dirichlet(np.full(300, 0.5), size=8).astype(np.float32)
    plain = np.asarray(observation_likelihood(lik))
    assert plain.shape == (8,) and plain.dtype == np.float64
    np.testing.assert_allclose(plain, lik.astype(np.float64).sum(axis=1), rtol=1e-6)
    marginal = np.asarray(observation_likelihood(lik, h))
    np.testing.assert_allclose(marginal, (lik.astype(np.float64) * h).sum(axis=1), rtol=1e-5)
    np.testing.assert_allclose(marginal, library.observation_likelihood(lik, h), rtol=1e-5)
    uniform = np.full_like(lik, 1.0 / 300)
    np.testing.assert_allclose(observation_likelihood(lik, uniform), plain / 300, rtol=1e-5)


def test_observation_likelihood_bad_input(observation_likelihood, rng):
    lik = rng.random((4, 20)).astype(np.float32)
    with pytest.raises(ValueError):
        observation_likelihood(np.zeros((4, 20), np.float32))       # all-zero likelihood
    with pytest.raises(ValueError):
        observation_likelihood(lik, np.full((4, 21), 1 / 21))       # prior of another shape
    with pytest.raises(ValueError):
        observation_likelihood(lik[0])                              # not (M, N)
    lik0 = lik.copy()
    observation_likelihood(lik)
    np.testing.assert_array_equal(lik, lik0)


# -- the chain on a synthetic object ---------------------------------------------------------------
def test_most_likely_rotation_is_the_truth(cosine_similarity, rotation_likelihood, model):
    codebook, encoder = model
    R_true = Rotation.from_euler("xyz", [20.0, -35.0, 60.0], degrees=True)
    image, K, t = _scene(R_true.as_matrix())
    s = cosine_similarity(_codes(encoder, image, K, t[None]), codebook.embeddings)
    lik = np.asarray(rotation_likelihood(s, SIGMA))
    best = int(np.argmax(lik[0]))
    angle = np.degrees((R_true.inv() * GRID.rotations(best)).magnitude())
    assert angle < 1.5 * GRID.step_deg, (
        f"the most likely grid rotation is {angle:.0f} deg from the truth")
    np.testing.assert_allclose(lik[0, best], 1.0, atol=1e-6)


def test_true_position_explains_the_image_best(cosine_similarity, rotation_likelihood,
                                               observation_likelihood, model):
    codebook, encoder = model
    image, K, t = _scene(Rotation.from_euler("xyz", [-40.0, 10.0, 100.0],
                                             degrees=True).as_matrix())
    shifts = np.array([[0, 0, 0], [0.04, 0, 0], [0, -0.05, 0], [0.06, 0.06, 0], [0, 0, 0.3]])
    s = cosine_similarity(_codes(encoder, image, K, t + shifts), codebook.embeddings)
    weights = np.asarray(observation_likelihood(rotation_likelihood(s, SIGMA)))
    assert int(np.argmax(weights)) == 0, (
        f"P(Z | T) of the true position {weights[0]:.3g} is not the largest: {weights}")
    np.testing.assert_allclose(
        weights, library.observation_likelihood(library.rotation_likelihood(
            library.cosine_similarity(_codes(encoder, image, K, t + shifts),
                                      codebook.embeddings), SIGMA)), rtol=1e-3)
