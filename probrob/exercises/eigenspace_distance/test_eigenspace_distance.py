"""Grading tests of the eigenspace_distance exercise.

Run by ``probrob exercise check eigenspace_distance DIR`` (the student's
``DIR/eigenspace_distance.py``) and by CI on the reference. ``exercise_impl`` is the function
under test; it is held to the library's :class:`probrob.localization.EigenspaceModel` and to a
per-image loop written below.
"""

import numpy as np
import pytest

from probrob.localization import EigenspaceModel

SHAPE = (12, 16)                       # small images: 192 pixels
N_PIX = SHAPE[0] * SHAPE[1]
RTOL, ATOL = 1e-4, 2e-5                # float32 round-off of the library


@pytest.fixture
def distances(exercise_impl):
    return exercise_impl


@pytest.fixture
def rng():
    return np.random.default_rng(20260301)


def _scene_images(rng, n):
    """Smooth random grey images in [0, 255] (a blurred random field per image)."""
    coarse = rng.uniform(0, 255, (n, 4, 4))
    images = np.kron(coarse, np.ones((3, 4)))                     # (n, 12, 16)
    return np.clip(images + rng.normal(0, 8, images.shape), 0, 255)


def _normalise(g):
    g = np.asarray(g, dtype=np.float64).ravel()
    x = g - g.mean()
    return x / np.sqrt(np.sum(x * x))


def _random_database(rng, n_states, k, images_per_state=2):
    """Random orthonormal V (not a PCA), random m and w_j, shuffled repeated states."""
    V = np.linalg.qr(rng.normal(size=(N_PIX, k)))[0].T            # (k, n_pix), orthonormal rows
    m = rng.normal(0, 0.01, N_PIX)
    states = np.repeat(np.arange(n_states), images_per_state)
    rng.shuffle(states)
    W = rng.normal(0, 0.3, (states.size, k))
    return m, V, W, states


def _loop_distances(image, m, V, W, states, n_states):
    """The equations written out: normalise, project, one distance per database image, min."""
    x = _normalise(image)
    w = [float(np.dot(x - m, V[i])) for i in range(V.shape[0])]  # w_i = (x - m) . v_i
    d = [np.inf] * n_states
    for j in range(W.shape[0]):
        dist = np.sqrt(sum((w[i] - W[j, i]) ** 2 for i in range(len(w))))
        d[states[j]] = min(d[states[j]], dist)
    return np.array(d)


def _pca_model(rng, n_states=9, k=6):
    images = _scene_images(rng, n_states)
    return EigenspaceModel.fit(images, np.arange(n_states), n_states, k), images


def _args(model):
    return (model.mean_image, model.components, model.weights, model.image_states,
            model.n_states)


def test_shape_and_range(distances, rng):
    model, _ = _pca_model(rng)
    d = np.asarray(distances(_scene_images(rng, 1)[0], *_args(model)))
    assert d.shape == (model.n_states,), f"expected shape ({model.n_states},), got {d.shape}"
    assert np.all(np.isfinite(d)) and np.all(d >= 0), f"expected finite distances >= 0, got {d}"


def test_agrees_with_library_eigenspace_model(distances, rng):
    for n_states, k in ((9, 6), (20, 3), (5, 5)):
        model, _ = _pca_model(rng, n_states, k)
        for query in _scene_images(rng, 4):
            np.testing.assert_allclose(distances(query, *_args(model)), model.distances(query),
                                       rtol=RTOL, atol=ATOL)


def test_agrees_with_per_image_loop(distances, rng):
    for _ in range(5):
        m, V, W, states = _random_database(rng, n_states=7, k=5, images_per_state=3)
        query = _scene_images(rng, 1)[0]
        np.testing.assert_allclose(distances(query, m, V, W, states, 7),
                                   _loop_distances(query, m, V, W, states, 7),
                                   rtol=RTOL, atol=ATOL)


def test_database_image_is_at_distance_zero_from_its_state(distances, rng):
    model, images = _pca_model(rng, 9, 6)
    for s, image in enumerate(images):
        d = np.asarray(distances(image, *_args(model)))
        assert int(np.argmin(d)) == s, f"database image {s} is nearest to state {np.argmin(d)}"
        np.testing.assert_allclose(d[s], 0.0, atol=1e-4,
                                   err_msg="w = (x - m) V^T of a database image is its w_j")


def test_complete_basis_gives_the_distance_between_normalised_images(distances, rng):
    """With V a complete orthonormal basis, ||w - w_j|| = ||x - x_j||: the projection keeps
    distances, and the mean image cancels."""
    V = np.linalg.qr(rng.normal(size=(N_PIX, N_PIX)))[0].T
    db = _scene_images(rng, 6)
    m = np.mean([_normalise(g) for g in db], axis=0)
    W = np.stack([(_normalise(g) - m) @ V.T for g in db])
    query = _scene_images(rng, 1)[0]
    expected = [np.linalg.norm(_normalise(query) - _normalise(g)) for g in db]
    np.testing.assert_allclose(distances(query, m, V, W, np.arange(6), 6), expected,
                               rtol=RTOL, atol=ATOL)


def test_brightness_and_contrast_do_not_change_the_distances(distances, rng):
    model, _ = _pca_model(rng)
    query = _scene_images(rng, 1)[0]
    d = distances(query, *_args(model))
    for gain, offset in ((2.0, 0.0), (0.3, 40.0), (1.0, -100.0)):
        np.testing.assert_allclose(distances(gain * query + offset, *_args(model)), d,
                                   rtol=RTOL, atol=ATOL,
                                   err_msg="normalise the image first: x = (g - mean) / norm")


def test_states_without_images_and_several_images_per_state(distances, rng):
    m, V, W, states = _random_database(rng, n_states=4, k=5, images_per_state=2)
    query = _scene_images(rng, 1)[0]
    d = np.asarray(distances(query, m, V, W, states, 6))      # states 4 and 5 have no image
    assert d.shape == (6,)
    assert np.all(np.isinf(d[4:])) and np.all(np.isfinite(d[:4])), (
        f"states without a database image must get inf, got {d}")
    w = (_normalise(query) - m) @ V.T
    for s in range(4):
        rows = np.flatnonzero(states == s)
        np.testing.assert_allclose(d[s], min(np.linalg.norm(w - W[j]) for j in rows),
                                   rtol=RTOL, atol=ATOL, err_msg="d(s) is the minimum over s's images")


def test_order_of_database_rows_does_not_matter(distances, rng):
    m, V, W, states = _random_database(rng, n_states=5, k=4, images_per_state=3)
    query = _scene_images(rng, 1)[0]
    perm = rng.permutation(states.size)
    np.testing.assert_allclose(distances(query, m, V, W[perm], states[perm], 5),
                               distances(query, m, V, W, states, 5), rtol=RTOL, atol=ATOL)


def test_uint8_flat_and_list_images(distances, rng):
    model, _ = _pca_model(rng)
    query = np.round(_scene_images(rng, 1)[0]).astype(np.uint8)
    d = distances(query, *_args(model))
    np.testing.assert_allclose(d, model.distances(query), rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(distances(query.ravel(), *_args(model)), d, rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(distances(query.astype(float).tolist(), *_args(model)), d,
                               rtol=RTOL, atol=ATOL)


def test_inputs_not_changed(distances, rng):
    m, V, W, states = _random_database(rng, n_states=5, k=4)
    query = _scene_images(rng, 1)[0]
    copies = [a.copy() for a in (query, m, V, W, states)]
    distances(query, m, V, W, states, 5)
    for before, after, name in zip(copies, (query, m, V, W, states),
                                   ("image", "mean_image", "components", "weights", "image_states")):
        np.testing.assert_array_equal(after, before, err_msg=f"{name} was modified in place")


def _bad_cases():
    rng = np.random.default_rng(7)
    m, V, W, states = _random_database(rng, n_states=5, k=4)
    good = _scene_images(rng, 1)[0]
    nan_image = good.copy()
    nan_image[3, 4] = np.nan
    nan_w = W.copy()
    nan_w[1, 2] = np.nan
    return {
        "nan-pixel": (nan_image, m, V, W, states, 5),
        "constant-image": (np.full(SHAPE, 7.0), m, V, W, states, 5),
        "wrong-size-image": (good[:, :-1], m, V, W, states, 5),
        "rgb-image": (np.stack([good] * 3, axis=-1), m, V, W, states, 5),
        "mean-of-other-size": (good, m[:-1], V, W, states, 5),
        "weights-of-other-k": (good, m, V, W[:, :-1], states, 5),
        "nan-weights": (good, m, V, nan_w, states, 5),
        "states-of-other-length": (good, m, V, W, states[:-1], 5),
        "state-out-of-range": (good, m, V, W, states, 3),
        "negative-state": (good, m, V, W, np.where(states == 0, -1, states), 5),
    }


BAD = _bad_cases()


@pytest.mark.parametrize("case", list(BAD), ids=list(BAD))
def test_bad_input_raises_value_error(distances, case):
    with pytest.raises(ValueError):
        distances(*BAD[case])
